"""Disturbances as physics: engine, wind, boarding, slams, cargo, tremor; scenarios and stillness truth.

References: the engine model's firing frequency, closed forms of the suspension (static tilt under a
seated mass, roll-mode frequency), and the scenario file rules.
"""

import math

import numpy as np
import pytest
from scipy.signal import welch

from ins_testbed.envs.testbed import disturbances as D
from ins_testbed.envs.testbed.scenarios import list_presets, load_scenario
from ins_testbed.envs.testbed.sim import ParkedVehicle
from ins_testbed.models import frames
from ins_testbed.models.scene import Site

SUSP = ("susp_fl", "susp_fr", "susp_rl", "susp_rr")


def _suspension(tb):
    m = tb.model
    k = m.jnt_stiffness[m.joint("susp_fl").id]
    c = m.dof_damping[m.joint("susp_fl").dofadr[0]]
    wheel = m.body_pos[m.body("wheel_fl").id]
    return k, c, abs(wheel[0]), abs(wheel[1]), wheel[2]


def _peak(x, fs, lo, hi):
    f, p = welch(x - x.mean(axis=0), fs=fs, nperseg=4096, axis=0)
    band = (f >= lo) & (f <= hi)
    p = p.sum(axis=1) if p.ndim > 1 else p
    return f[band][np.argmax(p[band])]


def test_engine_idle_spectra_show_firing_order_and_harmonic():
    sc = load_scenario("engine-idle", 62.0)
    eng = sc.disturbances[0]
    tb = ParkedVehicle(Site(lat_deg=50, azimuth_deg=20), disturbances=sc.disturbances)
    rec = tb.run(60.0, settle=2.0)
    fs = 1 / rec.dt_out
    for x in (rec.rate, rec.specific_force):
        assert abs(_peak(x, fs, 5, 45) - eng.firing_hz) < 0.5
        assert abs(_peak(x, fs, 45, 95) - 2 * eng.firing_hz) < 0.5
    # Idle vibration is real motion, but small: tens of mg at most, no net rotation.
    assert np.std(rec.specific_force[:, 2]) < 0.2
    k = int(round(1.0 / rec.dt_out))

    def attitude(rows):  # the chassis's mean Euler angles over a second, arcsec
        return np.array(frames.euler_from_dcm(frames.quat_to_dcm(rec.q_nb[rows]).mean(axis=0))) * 206264.806

    shake = np.ptp([attitude(slice(i, i + 1)) for i in range(0, len(rec), 25)], axis=0)  # found 0.4-0.7 arcsec
    assert np.max(shake) > 0.1  # the body does shake...
    net = attitude(slice(-k, None)) - attitude(slice(0, k))  # found 0.002 arcsec
    assert np.max(np.abs(net)) < 0.05  # ...but ends where it began


def test_boarding_tilt_matches_suspension_closed_form_and_persists():
    mass, seat = 80.0, "fl"
    tb = ParkedVehicle(Site(lat_deg=45, azimuth_deg=0), disturbances=[D.Boarding(time_s=3.0, seat=seat, mass_kg=mass)])
    before = tb.run(1.0, settle=2.0)
    tb.run(6.0)  # get in and settle on the springs
    seated = tb.run(1.0)
    tb.run(20.0)
    later = tb.run(1.0)
    k, _, a, b, _ = _suspension(tb)
    x, y, _ = tb.model.body_pos[tb.model.body(f"seat_{seat}").id]
    w = mass * tb.scene.g_m_s2
    # Four springs at (+-a, +-b): roll stiffness 4 k b^2, pitch stiffness 4 k a^2, heave 4 k.
    roll_cf, pitch_cf, heave_cf = -w * y / (4 * k * b * b), -w * x / (4 * k * a * a), -w / (4 * k)

    def attitude(rec):
        az, pitch, roll = frames.euler_from_dcm(frames.quat_to_dcm(rec.q_nb).mean(axis=0))
        return pitch, roll, rec.pos_n[:, 2].mean()

    p0, r0, z0 = attitude(before)
    p1, r1, z1 = attitude(seated)
    p2, r2, z2 = attitude(later)
    assert (r1 - r0) == pytest.approx(roll_cf, rel=0.2)
    assert (p1 - p0) == pytest.approx(pitch_cf, rel=0.2)
    assert (z1 - z0) == pytest.approx(heave_cf, rel=0.2)
    assert abs((r2 - r0) - (r1 - r0)) < 0.02 * abs(r1 - r0)  # still tilted while they sit
    assert later.extras["still"].all() and not seated.extras["disturbed"].any()


def test_wind_sway_at_roll_mode_frequency():
    tb = ParkedVehicle(
        Site(lat_deg=50, azimuth_deg=0), disturbances=[D.Wind(mean_speed_m_s=8, from_deg=90, gust_sigma_m_s=3)]
    )
    rec = tb.run(240.0, settle=5.0)
    k, c, a, b, z_axle = _suspension(tb)
    m = tb.model
    ch = m.body("chassis").id
    mass, ixx, h = m.body_mass[ch], m.body_inertia[ch][0], m.body_ipos[ch][2] - z_axle
    # Roll about the axis through the pinned wheel centres: stiffness 4 k b^2 less the toppling m g h.
    f_roll = math.sqrt((4 * k * b * b - mass * tb.scene.g_m_s2 * h) / (ixx + mass * h * h)) / (2 * math.pi)
    roll_rate = rec.rate[:, 0]  # the IMU is mounted square: x is the roll axis
    assert _peak(roll_rate, 1 / rec.dt_out, 0.3, 10.0) == pytest.approx(f_roll, rel=0.2)
    assert not rec.extras["still"].any()  # a car in a fresh breeze is never still


def test_gyro_sees_the_disturbance_motion_itself():
    """No noise is added: with an ideal IMU the integrated gyro equals the true attitude change."""
    tb = ParkedVehicle(
        Site(lat_deg=30, azimuth_deg=0),
        disturbances=[D.Slam(time_s=1.0, where="door_fr"), D.CargoLoad(time_s=2.0, mass_kg=40)],
    )
    rec = tb.run(4.0, settle=0.5)
    r0, r1 = (frames.quat_to_dcm(q) for q in (rec.q_ns[0], rec.q_ns[-1]))
    # Small rotation in the IMU frame, with the Earth's own turn removed.
    rel = r0.T @ r1
    angle_true = np.array([rel[2, 1] - rel[1, 2], rel[0, 2] - rel[2, 0], rel[1, 0] - rel[0, 1]]) / 2
    from ins_testbed.models import earth

    w_e_s = r0.T @ (earth.OMEGA_IE * np.array([0, math.cos(math.radians(30)), math.sin(math.radians(30))]))
    angle_gyro = rec.dtheta[1:].sum(axis=0) - w_e_s * (rec.t[-1] - rec.t[0])
    assert np.max(np.abs(rec.rate)) > 1e-3  # it really shook
    np.testing.assert_allclose(angle_gyro, angle_true, atol=2e-6)


def test_slam_and_tremor_labels():
    tb = ParkedVehicle(Site(lat_deg=10), disturbances=[D.Slam(time_s=2.0), D.Tremor(time_s=8.0, duration_s=3.0)])
    rec = tb.run(14.0, settle=0.0)
    dist, still = rec.extras["disturbed"], rec.extras["still"]
    assert dist[(rec.t > 2.0) & (rec.t < 2.03)].all() and dist[(rec.t > 7.0) & (rec.t < 9.0)].all()
    assert not still[dist].any()
    assert still[(rec.t > 5.0) & (rec.t < 6.4)].all()  # the slam's ring-down has decayed
    assert rec.extras["energy_j"][(rec.t > 2.0) & (rec.t < 2.5)].max() > 1e-3


def test_ground_motion_moves_the_earth_body_by_its_pose_times_each_steps_offset_bit_for_bit():
    """The run loop turns a tremor's offsets into the Earth body's position only at the steps where they
    are not 0 (its Gaussian envelope, of 1-sigma ``duration_s / 6``, underflows to exactly 0 beyond 38.6
    sigma, 6.4 ``duration_s`` from its time): the controls must be the pose times every step's offset, to the
    bit, in chunks before two tremors, across the start of the longer one's non-zero envelope, across the
    shorter one's start, inside both, across the longer one's end and after both."""
    tremors = [D.Tremor(time_s=20.0, duration_s=2.0), D.Tremor(time_s=22.0, duration_s=1.0, ppv_mm_s=2.0)]
    tb = ParkedVehicle(Site(lat_deg=10), timestep=2.5e-3, disturbances=tremors)
    i = tb.scene.earth_mocap_id
    partly = 0
    for t0 in (0.0, 6.5, 15.0, 21.0, 32.0, 60.0):
        t_k = t0 + tb.dt * np.arange(800)
        control, _ = tb._controls(t_k, tb.scene.gravity_world(t0 + 1.0))
        got = tb.control_columns(control)[2][:, i]
        r_we = frames.quat_to_dcm(tb.scene.earth_quat(t_k))
        want = np.zeros((800, 3))
        for d in tremors:
            off = d.base_offset_n(t_k)
            want += np.einsum("nij,nj->ni", r_we, off)
            partly += 0 < off.any(axis=1).sum() < 800
        assert got.tobytes() == want.tobytes(), t0  # to the bit: the sign of every zero too
    assert partly >= 3, "chunks where a tremor's envelope starts or ends (or its sine crosses 0 on a step)"
    assert not np.any(tremors[0].base_offset_n(np.array([20.0 - 6.5 * 2.0, 20.0 + 6.5 * 2.0])))


def test_disturbed_runs_are_deterministic():
    def run():
        sc = load_scenario("mixed", 60.0, seed=3)
        return ParkedVehicle(Site(), seed=3, disturbances=sc.disturbances).run(60.0)

    a, b = run(), run()
    assert np.array_equal(a.dtheta, b.dtheta) and np.array_equal(a.extras["still"], b.extras["still"])


def test_presets_load():
    assert {"calm", "engine-idle", "windy", "busy", "mixed"} <= set(list_presets())
    for name in list_presets():
        load_scenario(name, 70.0, seed=1)


@pytest.mark.parametrize(
    "text,message",
    [
        ("[[slam]]\ntime_s = 5\nwhen = 3\n", "unknown key 'when'"),
        ("[[slam]]\ntime_s = 500\n", "time_s = 500 s is outside the run"),
        ("[random.slam]\nrate_per_min = -1\n", "rate_per_min = -1 must be >= 0"),
        ("[random.slam]\nrate_per_min = 1\nwhere = 'door_fl'\nspeed = 2\n", "unknown key 'speed'"),
        ("[[board]]\ntime_s = 5\nseat = 'boot'\n", "seat 'boot' is not one of"),
        ("[[engine]]\nstart_s = 5\nend_s = 2\n", "must come after"),
        ("[wind]\nmean_speed_m_s = nan\n", "is not finite"),
        ("banana = 1\n", "unknown key 'banana'"),
        ("[[slam\n", "not valid TOML"),
        # Physical ranges: a 0 Hz tremor divided by zero; a billion slams a minute filled the memory.
        ("[[tremor]]\ntime_s = 5\nfreq_hz = 0\n", r"freq_hz = 0 is outside the physical range \[0.5, 100\] Hz"),
        ("[random.slam]\nrate_per_min = 1e9\n", r"rate_per_min = 1000000000.0 is outside the physical range"),
        ("[[board]]\ntime_s = 5\nmass_kg = 5000\n", r"mass_kg = 5000 is outside the physical range \[5, 250\] kg"),
        ("[[slam]]\ntime_s = 5\nimpulse_n_s = 1e6\n", r"impulse_n_s = 1000000.0 is outside the physical range"),
        ("[wind]\nmean_speed_m_s = 300\n", r"mean_speed_m_s = 300 is outside the physical range \[0, 60\] m/s"),
        ("[[load]]\ntime_s = 5\nmass_kg = 1e5\n", r"mass_kg = 100000.0 is outside the physical range"),
        ("[[engine]]\nrpm = 0\n", r"rpm = 0 is outside the physical range \[300, 8000\] rpm"),
        ("[random.tremor]\nrate_per_min = 1\nfreq_hz = [0, 10]\n", r"freq_hz = 0 is outside the physical range"),
        # Each of these raised a TypeError or an OverflowError with a traceback before.
        ("random = 5\n", r"random = 5 must be a table"),
        ("board = [1, 2]\n", r"board must be an array of tables"),
        ("[wind]\nmean_speed_m_s = 1" + "0" * 400 + "\n", "mean_speed_m_s is an integer of 1329 bits, beyond any"),
        ("[wind]\nmean_speed_m_s = 1" + "0" * 5000 + "\n", "cannot be read: Exceeds the limit"),
        ("description = 5\n", "description = 5 must be a string"),
        ("[rocking]\ntones = 1.5\n", "tones = 1.5 must be a whole number"),  # was read as 1
        (
            "[[board]]\ntime_s = 1\nseat = 'fl'\n[[board]]\ntime_s = 1.5\nseat = 'fl'\n",
            r"two people board seat 'fl' \(at 1 s and 1.5 s\) while the first is still in it",
        ),
        ("[random]\nstart_s = 2\nend_s = 1\n[random.slam]\nrate_per_min = 1\n", "end_s = 1 s must not come before"),
    ],
)
def test_bad_scenario_files_refused(tmp_path, text, message):
    p = tmp_path / "s.toml"
    p.write_text(text)
    with pytest.raises(ValueError, match=message) as exc:
        load_scenario(str(p), 60.0)
    assert str(p) in str(exc.value) or "not valid TOML" in str(exc.value)


def test_event_count_and_run_length_are_bounded(tmp_path):
    """Many events over a long run are refused before any is drawn, naming the expected count and the limit."""
    p = tmp_path / "s.toml"
    p.write_text("[random.slam]\nrate_per_min = 60\n")
    with pytest.raises(ValueError, match=r"about 1\.2e\+04 events, beyond the limit of 10000"):
        load_scenario(str(p), 12000.0)
    with pytest.raises(ValueError, match=r"run length 1e\+12 s is beyond the limit of 172800 s"):
        load_scenario("calm", 1e12)


def test_unknown_preset_refused():
    with pytest.raises(ValueError, match="neither a preset"):
        load_scenario("stormy", 60.0)


def test_reset_empties_the_payload():
    tb = ParkedVehicle(Site(), disturbances=[D.CargoLoad(time_s=0.5, mass_kg=40), D.Boarding(time_s=0.5, seat="rr")])
    first = tb.run(4.0)
    boot, seat = tb.model.body("boot").id, tb.model.body("seat_rr").id
    assert tb.model.body_mass[boot] == 40 and tb.model.body_mass[seat] == 80
    tb.reset()
    assert tb.model.body_mass[boot] == 0 and tb.model.body_mass[seat] == 0
    again = tb.run(4.0)
    assert np.array_equal(first.dtheta, again.dtheta)
