<!--
  The alignment scene: the vehicle parked on ground that turns with the Earth.

  The world frame is inertial; at t = 0 it coincides with the local ENU frame of the site
  (x east, y north, z up).  The body `earth` carries the ground and turns about the polar axis
  through the site, (0, cos(lat), sin(lat)) in ENU, at the WGS-84 Earth rate.

  The Earth is a mocap body: MuJoCo treats it as infinitely heavy and moves it along a prescribed
  path, which is exactly the physics of a planet against a 2 t car (the real Earth's polar inertia,
  8e37 kg m^2, cannot be given to a hinge: it wrecks the constraint solver's precision).  The run
  loop sets its orientation at every physics step from the simulated time, so its rate is exact
  over any run, and nothing the vehicle does can change it.  The vehicle follows the turning
  ground only through its parking hold, so its gyro sees the Earth rate because it really turns.
  Gravity (WGS-84 normal gravity at the latitude) is turned with the Earth by the run loop.

  Truth sensors measure the IMU and the chassis relative to the Earth body, i.e. in local ENU.  For
  the two velocity sensors only the Earth's axes count: MuJoCo gives a mocap body no velocity, so
  they read inertial velocities resolved in ENU (at rest, the Earth's rotation).
-->
<mujoco model="alignment_scene">
  <compiler angle="radian"/>
  <option timestep="0.001" integrator="implicitfast" gravity="0 0 -9.80665"/>
  <include file="vehicle.xml"/>

  <visual>
    <global offwidth="1280" offheight="720"/>
  </visual>

  <worldbody>
    <light name="sun" pos="0 0 30" dir="0 0 -1" directional="true"/>
    <body name="earth" mocap="true">
      <geom name="ground" type="box" size="40 40 0.5" pos="0 0 -0.5" contype="0" conaffinity="0"
            rgba="0.35 0.45 0.3 1"/>
    </body>
  </worldbody>

  <sensor>
    <framequat name="imu_quat_n" objtype="site" objname="imu" reftype="xbody" refname="earth"/>
    <framequat name="chassis_quat_n" objtype="xbody" objname="chassis" reftype="xbody" refname="earth"/>
    <framepos name="chassis_pos_n" objtype="xbody" objname="chassis" reftype="xbody" refname="earth"/>
    <framelinvel name="chassis_linvel_n" objtype="xbody" objname="chassis" reftype="xbody" refname="earth"/>
    <frameangvel name="chassis_angvel_n" objtype="xbody" objname="chassis" reftype="xbody" refname="earth"/>
  </sensor>
</mujoco>
