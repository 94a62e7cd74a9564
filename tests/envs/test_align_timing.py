"""The gymnasium environment: API conformance, determinism, and rewards that favour still data."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from ins_testbed.envs.align_timing import COLLECT, FINISH, SKIP, AlignTimingEnv


def _episode(env, seed, policy):
    obs, _ = env.reset(seed=seed)
    total, done, info = 0.0, False, {}
    while not done:
        obs, r, term, trunc, info = env.step(policy(obs))
        total += r
        done = term or trunc
    return total, info


def test_follows_the_gymnasium_api():
    env = AlignTimingEnv(scenario="mixed", max_time_s=10.0, settle_s=1.0)
    check_env(env, skip_render_check=True)
    env = gym.make("ins_testbed:InsTestbed/AlignTiming-v0", scenario="calm", max_time_s=5.0, settle_s=1.0)
    obs, info = env.reset(seed=0)
    assert env.observation_space.contains(obs)


def test_deterministic_for_a_seed():
    env = AlignTimingEnv(scenario="mixed", max_time_s=8.0, settle_s=1.0)
    a = _episode(env, 7, lambda o: COLLECT)
    b = _episode(env, 7, lambda o: COLLECT)
    assert a[0] == b[0] and a[1]["azimuth_error_arcsec"] == b[1]["azimuth_error_arcsec"]


def test_reward_terms_are_named_and_add_up():
    env = AlignTimingEnv(scenario="calm", max_time_s=10.0, settle_s=5.0)
    env.reset(seed=1)
    for _ in range(6):
        _, r, term, _, info = env.step(COLLECT)
        assert not term and r == pytest.approx(info["reward_time"]) and info["reward_accuracy"] == 0.0
    _, r, term, _, info = env.step(FINISH)
    assert term and r == pytest.approx(info["reward_time"] + info["reward_accuracy"])
    assert info["collected_s"] == pytest.approx(3.0)
    # Calm, a navigation-grade IMU, 3 s of data: the accuracy term is modest, not the cap.
    assert info["reward_accuracy"] > -env.error_cap


def test_collecting_only_still_stretches_beats_collecting_everything():
    """A scripted policy that collects when the SHOE statistic is low scores better on the busy
    preset than one that collects everything: the environment rewards the right timing."""
    env = AlignTimingEnv(imu="navigation", scenario="busy", max_time_s=60.0, settle_s=10.0)
    threshold = np.log10(8.3)  # SHOE's threshold at a 1e-3 false-alarm rate, window 0.25 s
    shoe = [_episode(env, s, lambda o: COLLECT if o[0] < threshold else SKIP) for s in range(4)]
    everything = [_episode(env, s, lambda o: COLLECT) for s in range(4)]
    assert np.mean([r for r, _ in shoe]) > np.mean([r for r, _ in everything]) + 3.0
    assert np.median([abs(i["azimuth_error_arcsec"]) for _, i in shoe]) < 0.05 * np.median(
        [abs(i["azimuth_error_arcsec"]) for _, i in everything]
    )


def test_bad_arguments_refused():
    with pytest.raises(ValueError, match="render_mode 'human'"):
        AlignTimingEnv(render_mode="human")
    with pytest.raises(ValueError, match="decision_s -1"):
        AlignTimingEnv(decision_s=-1)
    env = AlignTimingEnv(scenario="calm", max_time_s=2.0, settle_s=0.5)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action 5"):
        env.step(5)


def test_rerun_render_mode_records_the_episode_and_the_decisions(verify_rrd, tmp_path):

    from ins_testbed.envs.recording import summarize

    path = tmp_path / "episode.rrd"
    env = AlignTimingEnv(scenario="calm", max_time_s=3.0, settle_s=1.0, render_mode="rerun", rrd_path=str(path))
    env.reset(seed=2)
    for a in (COLLECT, SKIP, COLLECT, FINISH):
        _, _, term, _, _ = env.step(a)
    assert term
    env.close()
    verify_rrd(path)
    s = summarize(path)
    texts = [t for _, _, t in s["events"]]
    assert texts.count("agent: collect") == 2 and texts.count("agent: skip") == 1 and "agent: finish" in texts
    assert s["samples"] == int(round((1.0 + 4 * 0.5) * 200))  # settling plus the stretches stepped through
