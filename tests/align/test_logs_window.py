"""The window of a log that is aligned: ``settle_s`` skipped at the start, then ``duration_s`` (default: the rest)."""

import numpy as np
import pytest

from ins_testbed.align.logs import align_log, read_log
from ins_testbed.models.units import DEG_PER_H

from .logs_support import DATA, DT, ms, noisy_rest


@pytest.mark.parametrize("name", ["sample_rates.csv", "sample.imu"])
def test_the_window_averages_only_its_samples(name):
    log = read_log(DATA / name)
    part = log.window(1.0, 1.5)
    assert part.samples == 150 and part.duration == pytest.approx(1.5)
    assert part.t_start == pytest.approx(log.t_start + 1.0) and part.t[-1] == pytest.approx(log.t_start + 2.5)
    f, w = part.mean()
    np.testing.assert_allclose(f, log.f_b[100:250].mean(axis=0), rtol=1e-12)
    np.testing.assert_allclose(w, log.w_b[100:250].mean(axis=0), rtol=1e-12)
    assert log.window(0.0, None).samples == log.samples


def test_align_log_reports_the_window(tmp_path):
    """Two halves of a log that differ (a bias step in wz): each window aligns on its own half."""
    w_b, f_b = noisy_rest(n=400)
    w_b[200:, 2] += 1e-5  # rad/s, after 2 s
    p = ms.write_csv(tmp_path / "step.csv", w_b, f_b, DT)
    first, second = align_log(p, duration_s=2.0), align_log(p, settle_s=2.0)
    assert first["window"] == {"settle_s": 0.0, "duration_s": 2.0, "log_duration_s": pytest.approx(4.0)}
    assert second["window"]["duration_s"] == pytest.approx(2.0)
    assert first["log"]["samples"] == second["log"]["samples"] == 200
    mean_w = [read_log(p).w_b[s].mean(axis=0) for s in (slice(0, 200), slice(200, 400))]
    for out, w in zip((first, second), mean_w):
        assert out["log"]["mean_rate_deg_h"] == pytest.approx(np.linalg.norm(w) / DEG_PER_H, rel=1e-9)
    assert "2 s averaged after 2 s skipped" in second["text"]


@pytest.mark.parametrize(
    "kwargs, pattern",
    [
        ({"settle_s": 3.0}, r"settle 3 s skips the whole log, which is 3 s long"),
        ({"settle_s": 2.5, "duration_s": 1.0}, r"window 2.5 s to 3.5 s ends after the log, which is 3 s long"),
        ({"settle_s": 1.0, "duration_s": 0.001}, r"window 1 s to 1.001 s holds no sample"),
        ({"settle_s": -1.0}, r"settle -1 s must be finite and >= 0"),
        ({"duration_s": 0.0}, r"duration 0 s must be finite and > 0"),
    ],
)
def test_a_window_outside_the_log_is_refused_naming_both(kwargs, pattern):
    p = DATA / "sample_rates.csv"
    with pytest.raises(ValueError, match=pattern) as exc:
        align_log(p, **kwargs)
    assert str(p) in str(exc.value)
