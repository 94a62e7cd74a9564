"""Tests of the bounds on every IMU spec field (models.imu.spec.BOUNDS): what is refused, how, and that
what is allowed keeps the error model finite."""

from __future__ import annotations

import math
import warnings
from dataclasses import fields

import numpy as np
import pytest

from ins_testbed.models.imu import AccelSpec, GyroSpec, ImuModel, ImuSpec, OutputIncrements, list_presets, load_imu
from ins_testbed.models.imu.spec import BOUNDS, PRESET_DIR

CONSUMER = PRESET_DIR / "consumer-mems.toml"


def _with(tmp_path, key: str, value: str):
    """The consumer-mems preset with ``key = ...`` (a field of [gyro] or [accel]) set to ``value``."""
    table, name = key.split(".")
    lines, current = [], None
    for line in CONSUMER.read_text().splitlines():
        if line.startswith("["):
            current = line.strip("[]")
        elif current == table and line.split("=")[0].strip() == name:
            line = f"{name} = {value}"
        lines.append(line)
    p = tmp_path / "user.toml"
    p.write_text("\n".join(lines) + "\n")
    return p


def _sensor_fields():
    return [f"gyro.{f.name}" for f in fields(GyroSpec)] + [f"accel.{f.name}" for f in fields(AccelSpec)]


def test_every_field_is_bounded_and_every_preset_sits_at_least_10x_inside():
    assert sorted(BOUNDS) == sorted(_sensor_fields())
    for name in list_presets():
        spec = load_imu(name)
        for key, (lo, hi, _unit) in BOUNDS.items():
            table, field = key.split(".")
            v = getattr(getattr(spec, table), field)
            assert v == 0 or 10 * lo <= v <= hi / 10, (name, key, v)


def _out_of_bounds():
    """(field, TOML value, how the value is named) just outside each bound, and the issue's two cases."""
    cases = [("gyro.bias_deg_h", "1e300", "1e+300"), ("gyro.arw_deg_rth", "1e308", "1e+308")]
    for key, (lo, hi, _unit) in BOUNDS.items():
        cases.append((key, repr(2 * hi), f"{2 * hi:g}"))
        if lo > 0:
            cases.append((key, repr(lo / 2), f"{lo / 2:g}"))
    cases += [
        ("accel.bias_ug", "-5.0", "-5"),
        ("accel.vrw_ug_rthz", "nan", "nan"),
        ("gyro.scale_ppm", "-inf", "-inf"),
        ("gyro.misalign_arcsec", "1" + "0" * 400, "an integer beyond 1e308"),  # TOML ints are unbounded
    ]
    return cases


@pytest.mark.parametrize("key, value, shown", _out_of_bounds())
def test_a_field_outside_its_bounds_is_refused_in_one_line_without_numpy_warnings(tmp_path, capfd, key, value, shown):
    p = _with(tmp_path, key, value)
    lo, hi, unit = BOUNDS[key]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(ValueError) as exc:
            load_imu(str(p))
    msg = str(exc.value)
    assert "\n" not in msg
    assert f"IMU file {str(p)!r}: {key}: {shown} is outside the allowed " in msg
    assert f"{hi:g}] {unit}" in msg and (lo == 0 or f"0 (off) or [{lo:g}, " in msg)
    assert capfd.readouterr() == ("", "")


def test_every_bad_field_of_a_file_is_named_once(tmp_path):
    p = _with(tmp_path, "gyro.bias_deg_h", "1e300")
    p.write_text(p.read_text().replace("range_g = 24.0", "range_g = 1e9"))
    msg = str(pytest.raises(ValueError, load_imu, str(p)).value)
    assert msg.count("gyro.bias_deg_h") == 1 and msg.count("accel.range_g") == 1 and "\n" not in msg


def test_specs_built_in_code_are_bounded_too():
    with pytest.raises(ValueError, match=r"^gyro\.arw_deg_rth: 1e\+308 is outside the allowed \[0, 100\] deg/rt-h$"):
        GyroSpec(arw_deg_rth=1e308)
    with pytest.raises(ValueError, match=r"accel\.quant_m_s: 1e-20 is outside the allowed 0 \(off\) or \[1e-13, 0.1\]"):
        AccelSpec(quant_m_s=1e-20)
    GyroSpec(bias_deg_h=BOUNDS["gyro.bias_deg_h"][1])  # the bound itself is allowed


def _at(which: str) -> ImuSpec:
    """Every field at its upper bound, or every field with a lower bound at it (``which`` = "hi" / "lo")."""
    kw = {"gyro": {}, "accel": {}}
    for key, (lo, hi, _unit) in BOUNDS.items():
        table, field = key.split(".")
        kw[table][field] = hi if which == "hi" else (lo if lo > 0 else hi)
    return ImuSpec(which, "at the bounds", "test", GyroSpec(**kw["gyro"]), AccelSpec(**kw["accel"]))


@pytest.mark.parametrize("which", ["hi", "lo"])
@pytest.mark.parametrize("dt", [1e-5, 0.05])
def test_a_spec_at_its_bounds_gives_finite_readings_and_sigmas_without_warnings(which, dt):
    spec = _at(which)
    rng = np.random.default_rng(1)
    n = 400
    w = rng.uniform(-1, 1, (n, 3)) * math.radians(BOUNDS["gyro.range_deg_s"][1])
    f = rng.uniform(-1, 1, (n, 3)) * 9.80665 * BOUNDS["accel.range_g"][1]
    with warnings.catch_warnings(), np.errstate(over="raise", invalid="raise", divide="raise"):
        warnings.simplefilter("error")
        model = ImuModel(spec, dt, 0)
        wm, fm, sat = model.corrupt(w, f)
        dtheta, dvel, _ = OutputIncrements(4, dt, model)(wm, fm, sat)
        sigmas = [spec.errors_for_alignment(t) for t in (None, dt, 48 * 3600.0)]
        adev = [s.adev(np.logspace(-5, 7, 25)) for s in spec.to_si()]
    assert all(np.isfinite(a).all() for a in (wm, fm, dtheta, dvel, *adev))
    assert all(math.isfinite(v) for s in sigmas for v in s.values())


def test_unreadable_imu_files_are_one_line_errors(tmp_path):
    with pytest.raises(ValueError, match=r"IMU file .* cannot be read: Is a directory"):
        load_imu(str(tmp_path))
    p = tmp_path / "latin1.toml"
    p.write_bytes(b'name = "caf\xe9"\n')
    with pytest.raises(ValueError, match=r"IMU file .* is not valid TOML"):
        load_imu(str(p))
