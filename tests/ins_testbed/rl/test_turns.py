"""The oracle's rule on given turns (``ins_testbed.rl.turns``): with the bank's true turns it is the oracle, return
for return, on the single bank env; the gyro's measured turns differ from the true ones by the gyro's noise on
still stretches, the noise the IMU model gives a stretch's mean rate; the accelerometers' tilt turns differ from
the true turns' tilt part by the accelerometers' noise there, and the rule that expects that noise collects where
the one that does not hardly collects at all."""

import math

import gymnasium as gym
import numpy as np
import pytest

from ins_testbed.envs.align_timing.bank import Bank
from ins_testbed.envs.align_timing.baselines import make_policy
from ins_testbed.rl.policies import run_episode
from ins_testbed.rl.turns import measured_turns, play_greedy, tilt_part, tilt_turns
from tests.envs.align_timing.test_bank import build_bank

ENV_ID = "InsTestbed/AlignTiming-v1"
#: Short days (40 steps): long enough to collect, skip and finish on the target.
DAYS = {"disturbances": "busy", "max_time_s": 20.0, "settle_s": 1.0}


@pytest.fixture(scope="module")
def bank(tmp_path_factory):
    return Bank.open(build_bank(tmp_path_factory.mktemp("turns") / "b", range(4), DAYS, env_id=ENV_ID).folder)


@pytest.mark.slow
def test_the_rule_on_the_true_turns_is_the_oracle(bank):
    played = play_greedy(bank, bank.arrays["rotation"], 8.0, ENV_ID, DAYS)
    env = gym.make(ENV_ID, bank=bank, **DAYS)
    oracle = make_policy("oracle", ENV_ID, target_s=8.0)
    rows = [run_episode(env, oracle, int(s)) for s in bank.seeds]
    np.testing.assert_array_equal(played["return"], [r["return"] for r in rows])
    np.testing.assert_array_equal(played["z2"], [r["z2"] for r in rows])
    np.testing.assert_array_equal(played["failed"], [r["failed"] for r in rows])
    assert {r["ended"] for r in rows} == {"finish"}  # the target was reached: the finish rule was exercised too
    skipped = [r["collected_s"] < r["time_s"] for r in rows]
    assert any(skipped)  # and the skip rule: some stretch was left out
    np.testing.assert_array_equal(played["steps"], [r["steps"] - 1 for r in rows])  # all but the finishing step
    dt = bank.samples_per_stretch * bank.dt
    np.testing.assert_allclose(played["collects"] * dt, [r["collected_s"] for r in rows], rtol=1e-12)


@pytest.mark.slow
def test_measured_turns_differ_from_the_truth_by_the_gyro_noise(bank):
    a = bank.arrays
    causal, day = measured_turns(bank, "causal"), measured_turns(bank, "day")
    assert np.all(causal[:, 0] == 0.0)  # the first stretch is its own reference
    still = a["still"] > 0.999
    assert still.sum() >= 30
    err = (day - a["rotation"])[still]  # (n, 3), rad
    expected = a["scales"][0, 1] * bank.samples_per_stretch * bank.dt  # a stretch mean's rate sigma times T
    n = err.size
    # the sample standard deviation of n normal values is within 4 / sqrt(2 n) of sigma (relative) but for a
    # chance under 1e-4; the day's median reference adds a common offset per day, far below the noise
    assert abs(err.std() / expected - 1.0) < 4.0 / math.sqrt(2 * n) + 0.05
    with pytest.raises(ValueError, match="reference 'x' is not one of causal, day"):
        measured_turns(bank, "x")


@pytest.fixture(scope="module")
def sampled_bank(tmp_path_factory):
    return Bank.open(
        build_bank(tmp_path_factory.mktemp("tilts") / "b", range(4), DAYS, samples=True, env_id=ENV_ID).folder
    )


def _gravity(bank):
    f = np.median(bank.arrays["f_mean"], axis=1)
    return f / np.linalg.norm(f, axis=1, keepdims=True), np.linalg.norm(f, axis=1)


@pytest.mark.slow
def test_tilt_turns_differ_from_the_true_tilts_by_the_accelerometer_noise(sampled_bank):
    b, a = sampled_bank, sampled_bank.arrays
    u, g = _gravity(b)
    tilt = tilt_part(b, a["rotation"])
    scale = 1e-15 * np.abs(a["rotation"]).max()  # rounding
    assert np.abs(np.einsum("dsi,di->ds", tilt, u)).max() < scale  # nothing left about the gravity axis
    yaw = a["rotation"] - tilt
    assert np.abs(np.cross(yaw, u[:, None, :])).max() < scale  # what was taken out lies along it
    window = 50
    measured = tilt_turns(b, window)
    assert np.all(measured[:, 0] == 0.0)
    still = (a["still"][:, 1:] > 0.999) & (a["still"][:, :-1] > 0.999)  # both windows' stretches still
    assert still.sum() >= 30
    err = (measured - tilt)[:, 1:][still]  # (n, 3), rad, perpendicular to u: two axes each
    n = 2 * len(err)
    per_axis = math.sqrt(np.sum(err**2) / n)
    expected = np.median(a["scales"][:, 2] / g) * math.sqrt(2.0 / window)  # two window means of a sample's sigma
    # as above: a sample standard deviation of n normal values within 4 / sqrt(2 n) of sigma (relative)
    assert abs(per_axis / expected - 1.0) < 4.0 / math.sqrt(2 * n) + 0.05


@pytest.mark.slow
def test_the_rule_that_expects_the_tilt_noise_collects(sampled_bank):
    b, a = sampled_bank, sampled_bank.arrays
    u, g = _gravity(b)
    window = 50
    turns = tilt_turns(b, window)
    blind = play_greedy(b, turns, 8.0, ENV_ID, DAYS)
    aware = play_greedy(b, turns, 8.0, ENV_ID, DAYS, run_noise=2 * a["scales"][:, 2] ** 2 / (window * g**2))
    target = 8.0 / (b.samples_per_stretch * b.dt)
    assert np.all(aware["collects"] == target)  # it reaches the target on every day
    assert np.all(blind["collects"] < target / 2)  # each stretch's noise reads as a turn that adds to the error
    assert aware["return"].mean() > blind["return"].mean()


def _greedy_collects(b, turns, target_s, run_noise):
    """The noise-expecting rule played day by day in plain Python (an independent reading of play_greedy's
    bookkeeping): the number of stretches each day collects."""
    from ins_testbed.rl.turns import expected_z2

    a, u = b.arrays, _gravity(b)[0]
    t_col = np.arange(b.stretches + 2) * b.samples_per_stretch * b.dt
    out = []
    for d in range(len(b.seeds)):
        rows = np.array([d])
        jpj = np.array(
            [[a["jacobian"][d, r] @ (np.eye(3) - np.outer(u[d], u[d])) @ a["jacobian"][d, r] for r in (0, 1)]]
        )
        total, var, j, last = np.zeros(3), 0.0, 0, None
        for i in range(b.stretches):
            if j * b.samples_per_stretch * b.dt >= target_s - 1e-9:
                break
            var_c = var if last == i - 1 else var + run_noise[d]
            cand = total + turns[d, i]
            z_now = expected_z2(a, rows, total[None], np.array([j]), t_col, (np.array([var]), jpj))[0]
            z_cand = expected_z2(a, rows, cand[None], np.array([j + 1]), t_col, (np.array([var_c]), jpj))[0]
            if z_cand < z_now:
                total, var, j, last = cand, var_c, j + 1, i
        out.append(j)
    return np.array(out)


@pytest.mark.slow
def test_the_noise_expecting_rule_keeps_its_runs_as_a_plain_loop_does(sampled_bank):
    b, a = sampled_bank, sampled_bank.arrays
    g = _gravity(b)[1]
    noise = 2 * a["scales"][:, 2] ** 2 / (50 * g**2)
    for scale in (0.02, 0.1, 0.3):  # noise scaled down: the rule skips some stretches and where runs begin decides
        played = play_greedy(b, tilt_turns(b, 50), 8.0, ENV_ID, DAYS, run_noise=scale * noise)
        np.testing.assert_array_equal(played["collects"], _greedy_collects(b, tilt_turns(b, 50), 8.0, scale * noise))


@pytest.mark.slow
def test_tilt_turns_follow_the_true_tilts_where_the_body_turns(sampled_bank):
    """Where the body turns, the measured tilt turns follow the true ones axis by axis (a flipped sign would
    correlate at -1, an axis turned about gravity near 0), but larger: the IMU rides above the sway's pivot, so
    its own acceleration in the sway adds to gravity's tilt (``f_h = (g + h w^2) theta`` for a sway of angular
    frequency ``w`` about a pivot ``h`` below it); and a run of consecutive stretches has the noise of its two ends,
    whatever its length."""
    b, a = sampled_bank, sampled_bank.arrays
    x = tilt_part(b, a["rotation"])[:, 1:].ravel()
    y = tilt_turns(b, 10)[:, 1:].ravel()
    assert np.corrcoef(x, y)[0, 1] > 0.9
    assert 1.0 < (x @ y) / (x @ x) < 2.5  # 1.58 on these busy days (1.59 over 200 random ones)
    g = _gravity(b)[1]
    still = a["still"] > 0.999
    err = tilt_turns(b, 50) - tilt_part(b, a["rotation"])
    spreads = []
    for length in (1, 4):
        sums = [
            err[d, i : i + length].sum(axis=0)
            for d in range(err.shape[0])
            for i in range(1, err.shape[1] - length)
            if still[d, i - 1 : i + length].all()
        ]
        assert len(sums) >= 20
        spreads.append(math.sqrt(np.sum(np.square(sums)) / (2 * len(sums))))  # per horizontal axis: two each
    expected = np.median(a["scales"][:, 2] / g) * math.sqrt(2.0 / 50)
    for spread in spreads:
        assert abs(spread / expected - 1.0) < 0.3  # a run of 4 as one stretch (1.01, 1.09): not twice it


def test_tilt_turns_refuse_a_bank_without_samples_and_a_bad_window(bank, sampled_bank):
    with pytest.raises(ValueError, match="keeps no samples: tilt turns need a bank made with rl days --samples"):
        tilt_turns(bank)
    for w in (0, 101, 2.5):
        with pytest.raises(ValueError, match=rf"window = {w!r} must be a whole number of samples from 1 to 100"):
            tilt_turns(sampled_bank, w)


def _ablation_tool():
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[3] / "tools" / "observation_ablation.py"
    spec = importlib.util.spec_from_file_location("observation_ablation", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.slow
def test_the_ablations_entries_are_the_oracles_figures(sampled_bank):
    """tools/observation_ablation.py's two entries: with the true turns, the env's own truth_expected_z2 and
    truth_expected_z2_if_collect; with the measured tilts, the noise-expecting z2 of the sums the test keeps."""
    from ins_testbed.rl.turns import expected_z2

    tool = _ablation_tool()
    b, a = sampled_bank, sampled_bank.arrays
    rng = np.random.default_rng(5)
    for turns in ("true", "tilt"):
        env = tool.extra_env(turns)(num_envs=len(b.seeds), bank=b, **DAYS)
        obs, info = env.reset(seed=[int(s) for s in b.seeds])
        rows = np.arange(len(b.seeds))
        total, var, last = np.zeros((len(rows), 3)), np.zeros(len(rows)), np.full(len(rows), -2)
        u, g = _gravity(b)
        noise = 2 * a["scales"][:, 2] ** 2 / (tool.WINDOW * g**2)
        tilts = tilt_turns(b, tool.WINDOW)
        for _ in range(30):
            assert obs.shape[1] == 20
            if turns == "true":
                want = np.log10(1 + info["truth_expected_z2"])
                change = np.log10(1 + info["truth_expected_z2_if_collect"]) - want
                np.testing.assert_allclose(obs[:, 18], np.minimum(want, 12.0), rtol=1e-6)
                np.testing.assert_allclose(obs[:, 19], np.clip(change, -12.0, 12.0), rtol=1e-5, atol=1e-6)
            else:
                horizontal = np.eye(3) - u[:, :, None] * u[:, None, :]
                jpj = np.einsum("dai,dij,daj->da", a["jacobian"], horizontal, a["jacobian"])
                t_col = np.arange(b.stretches + 2) * b.samples_per_stretch * b.dt
                j = np.rint(info["collected_s"] / (b.samples_per_stretch * b.dt)).astype(int)
                want = np.log10(1 + expected_z2(a, rows, total, j, t_col, (var, jpj)))
                np.testing.assert_allclose(obs[:, 18], np.minimum(want, 12.0), rtol=1e-6)
                i_now = np.minimum(info["step"], b.stretches - 1)
                var_c = np.where(last == info["step"] - 1, var, var + noise)
                cand = total + tilts[rows, i_now]
                later = np.log10(1 + expected_z2(a, rows, cand, j + 1, t_col, (var_c, jpj)))
                np.testing.assert_allclose(obs[:, 19], np.clip(later - want, -12.0, 12.0), rtol=1e-5, atol=1e-6)
            actions = rng.integers(0, 2, len(rows))  # skip or collect: every day plays on
            i = info["step"]
            collect = actions == 1
            var = np.where(collect & (last != i - 1), var + noise, var)
            total = np.where(collect[:, None], total + tilts[rows, np.minimum(i, b.stretches - 1)], total)
            last = np.where(collect, i, last)
            obs, _, term, trunc, info = env.step(actions)
            assert not (term | trunc).any()
