"""The bodies that get their own gravity correction in the run loop: every massive moving body off the chassis."""

from __future__ import annotations

import pytest

from ins_testbed.envs.testbed.sim import ParkedVehicle


@pytest.mark.parametrize("vehicle", ["sedan", "truck"])
def test_unsprung_bodies_are_the_massive_free_bodies_off_the_chassis(vehicle):
    """Body by body: not the world, not welded to the chassis (the sprung mass), not a mocap body, with mass."""
    v = ParkedVehicle(vehicle=vehicle)
    m = v.model
    chassis_weld = m.body_weldid[m.body("chassis").id]
    expected = [
        b
        for b in range(1, m.nbody)
        if m.body_weldid[b] != chassis_weld and m.body_mocapid[b] < 0 and m.body_mass[b] > 0
    ]
    assert v._unsprung.tolist() == expected
    assert len(expected) >= 4  # the wheels at least
    assert sorted(set(v.sprung_bodies.tolist()) & set(expected)) == []
