"""What the AlignTiming oracle knows and an IMU measures: the turns of the stretches, on every day of a day bank.

The oracle (:class:`~ins_testbed.envs.align_timing.baselines.Oracle`) collects a stretch where its true turn
(the bank's ``rotation``, rad, IMU frame) lowers the expected ``z2``: the collected gyro mean is the Earth's rate
plus the collected turns' sum over the collected time, so the turns enter the azimuth and latitude errors through
the error Jacobian (``ScoringMixin._expected_z2``).  The gyro measures each stretch's turn too, but only against
a reference rate, the Earth's rate plus the gyro's bias, which is what the alignment itself estimates.

:func:`measured_turns` gives the gyro's measured turn of every stretch, ``(w_mean - reference) * T`` (``T`` the
stretch's duration, s), the reference the per-axis median rate of the stretches up to it (``"causal"``: what a
policy could know at that step) or of the whole day (``"day"``: not causal, a bound); :func:`play_greedy` plays
the oracle's rule on any such turns on every day of a bank at once, with the oracle's target time, through the
bank's vector env, so that a policy reading the gyro the way the oracle reads the truth is scored as the oracle
is.  With the bank's own ``rotation`` it is the oracle, return for return (``tests/ins_testbed/rl/test_turns.py``).

The accelerometers see a turn too, where it tilts the IMU, and with no reference rate: a parked vehicle's specific
force is gravity in its own axes, so its direction moves only as the IMU tilts.  :func:`tilt_part` keeps the part
of any turns about the horizontal axes (the one along gravity, a yaw, taken out), :func:`tilt_turns` measures it
from the samples (a bank made with ``rl days --samples``), and ``play_greedy(..., run_noise=...)`` plays the rule
on measured turns whose sums are known only to a noise per run of collected stretches.
"""

from __future__ import annotations

import numpy as np

from ins_testbed.envs.align_timing.bank import Bank
from ins_testbed.envs.align_timing.interface import COLLECT, FINISH, SKIP
from ins_testbed.rl.bank_training import bank_vector_env
from ins_testbed.rl.policies import FAILURE_Z2


def _open(bank) -> Bank:
    """An open ``Bank`` of ``bank`` (a folder, or an open one)."""
    return bank if isinstance(bank, Bank) else Bank.open(bank)


#: The references :func:`measured_turns` knows.
REFERENCES = ("causal", "day")


def measured_turns(bank, reference: str = "causal") -> np.ndarray:
    """(D, S, 3) the gyro's measured turn of every stretch of every day of ``bank``, rad, IMU frame: the stretch's
    mean rate less the reference rate (the per-axis median of the stretches' mean rates up to this one, or of the
    whole day), times the stretch's duration."""
    if reference not in REFERENCES:
        raise ValueError(f"reference {reference!r} is not one of {', '.join(REFERENCES)}")
    b = _open(bank)
    w = b.arrays["w_mean"]  # (D, S, 3) rad/s
    if reference == "day":
        ref = np.broadcast_to(np.median(w, axis=1, keepdims=True), w.shape)
    else:
        ref = np.stack([np.median(w[:, : i + 1], axis=1) for i in range(w.shape[1])], axis=1)
    return (w - ref) * (b.samples_per_stretch * b.dt)


def _gravity(bank: Bank) -> tuple[np.ndarray, np.ndarray]:
    """``(u, g)``: the unit vector (D, 3) of each day's median specific force, IMU frame (up, for a parked
    vehicle), and its norm (D,), m/s^2."""
    f = np.median(bank.arrays["f_mean"], axis=1)
    g = np.linalg.norm(f, axis=1, keepdims=True)
    return f / g, g[:, 0]


def tilt_noise(bank, window: int = 50) -> np.ndarray:
    """(D,) the variance, rad^2 per horizontal axis, that a run of consecutive stretches adds to the sum of its
    :func:`tilt_turns` (its two ends' window means): ``2 sigma^2 / (window g^2)``, ``sigma`` a specific-force
    sample's sigma, ``g`` the day's specific force."""
    b = _open(bank)
    return 2 * b.arrays["scales"][:, 2] ** 2 / (window * _gravity(b)[1] ** 2)


def horizontal_jacobian(bank) -> np.ndarray:
    """(D, 2) the squares of the error Jacobian's rows over the horizontal axes (the day's gravity axis taken
    out): per unit variance of a tilt sum on each horizontal axis, the variance of the (latitude, azimuth)
    error's motion term (:func:`expected_z2`'s ``noise``)."""
    b = _open(bank)
    u, jac = _gravity(b)[0], b.arrays["jacobian"]
    horizontal = np.eye(3) - u[:, :, None] * u[:, None, :]
    return np.einsum("dai,dij,daj->da", jac, horizontal, jac)


def added_run_noise(var: np.ndarray, last: np.ndarray, i: np.ndarray, run_noise: np.ndarray) -> np.ndarray:
    """The variance of a measured tilt sum (``var``) once stretch ``i`` is added: unchanged where it continues
    the run that ended at stretch ``last``, ``run_noise`` more where it begins a new one."""
    return np.where(last == i - 1, var, var + run_noise)


def tilt_part(bank, turns: np.ndarray) -> np.ndarray:
    """(D, S, 3) the part of ``turns`` (D, S, 3), rad, IMU frame, about the horizontal axes: each day's component
    along its gravity axis (a yaw) taken out."""
    u = _gravity(_open(bank))[0][:, None, :]
    return turns - np.sum(turns * u, axis=2, keepdims=True) * u


def tilt_turns(bank, window: int = 50) -> np.ndarray:
    """(D, S, 3) the accelerometers' measured tilt turn of every stretch of every day, rad, IMU frame: the turn
    that moves the specific force's direction from the mean of the last ``window`` samples of the stretch before
    to that of this one, ``-u x (f_i - f_(i-1)) / g`` (``u`` the day's gravity axis, ``g`` its median specific
    force), 0 for the first stretch.  On still stretches it differs from :func:`tilt_part` of the true turns by
    the accelerometers' noise, ``sqrt(2 / window)`` times a sample's sigma over ``g`` per axis; a vehicle's own
    accelerations (a suspension ringing after an event) read as tilts, and where the body sways the IMU's
    acceleration about the sway's pivot adds to the tilt (the sedan's: 1.6 times the true tilt turn, window 10).
    Summed over consecutive stretches the turns telescope: a run of collected stretches has the noise of its two
    ends, whatever its length.  Needs the bank's samples (``rl days --samples``)."""
    b = _open(bank)
    if not b.samples:
        raise ValueError(
            f"the bank {str(b.folder)!r} keeps no samples: tilt turns need a bank made with rl days --samples"
        )
    k = b.samples_per_stretch
    if not (isinstance(window, int | np.integer) and 1 <= window <= k):
        raise ValueError(f"window = {window!r} must be a whole number of samples from 1 to {k}")
    f = b.arrays["f_b"][:, :, -window:].mean(axis=2)  # (D, S, 3) m/s^2
    u, g = _gravity(b)
    theta = -np.cross(u[:, None, :], f) / g[:, None, None]
    out = np.zeros_like(theta)
    out[:, 1:] = np.diff(theta, axis=1)
    return out


def expected_z2(
    a: dict, rows: np.ndarray, turn_sum: np.ndarray, j: np.ndarray, t_col: np.ndarray, noise=None
) -> np.ndarray:
    """``ScoringMixin._expected_z2`` with the turns summed in ``turn_sum`` (D, 3), rad, over ``j`` collected
    stretches (``t_col[j]`` s): the bank's Jacobian, sigmas and reference sigma of days ``rows``.  ``noise``: where
    the sums are measured, ``(var, jpj)``: their variance per axis, rad^2 (D,), and the Jacobian's squared rows
    over the axes it lies on (D, 2); its share is taken out of the squared motion (not below 0)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        v = turn_sum / t_col[j][:, None]
        motion2 = np.matmul(a["jacobian"][rows], v[:, :, None])[:, :, 0] ** 2
        if noise is not None:
            var, jpj = noise
            motion2 = np.maximum(motion2 - jpj * (var / t_col[j] ** 2)[:, None], 0.0)
    z2 = 0.5 * np.sum((motion2 + a["sigma"][rows, j] ** 2) / a["sigma_ref"][rows] ** 2, axis=1)
    return np.where(j < 1, a["z2_none"][rows], z2)


def play_actions(bank, act, env_id: str = "InsTestbed/AlignTiming-v1", env_kwargs=None) -> dict:
    """Every day of ``bank`` played once, side by side, by ``act(obs, info) -> actions`` (the vector env's arrays;
    ``info`` holds the truth too, for the oracle's rule): ``{"seed", "return", "z2", "failed", "collected_s",
    "expected_z2_true", "steps", "collects"}`` in the bank's day order (the figures of
    :func:`~ins_testbed.rl.bank_training.play_bank`;
    ``expected_z2_true``: the expected ``z2`` of the true turns of the stretches collected at the end, the figure
    the oracle acts on, so that ``failed & (expected_z2_true > 100)`` are the days failed by a collected turn;
    ``steps`` and ``collects``: the steps that did not finish, and those of them that collected).
    ``env_kwargs``: the environment's arguments, as for ``play_bank``."""
    b = _open(bank)
    venv = bank_vector_env(env_id, b, len(b.seeds), env_kwargs)
    obs, info = venv.reset(seed=[int(s) for s in b.seeds])
    out = {k: np.full(len(b.seeds), np.nan) for k in ("return", "z2", "collected_s", "expected_z2_true")}
    out["return"][:] = 0.0
    out["steps"], out["collects"] = (np.zeros(len(b.seeds), dtype=np.int64) for _ in range(2))
    alive = np.ones(len(b.seeds), dtype=bool)
    while alive.any():
        actions = np.where(alive, np.asarray(act(obs, info), dtype=np.int64), SKIP)
        out["steps"] += alive & (actions != FINISH)
        out["collects"] += alive & (actions == COLLECT)
        obs, reward, term, trunc, info = venv.step(actions)
        out["return"] += np.where(alive, reward, 0.0)
        ending = alive & (term | trunc)
        if ending.any():
            out["z2"][ending] = info["truth_z2"][ending]
            out["collected_s"][ending] = info["collected_s"][ending]
            out["expected_z2_true"][ending] = info["truth_expected_z2"][ending]  # the final collected set's
        alive &= ~ending
    venv.close()
    out["seed"] = b.seeds.copy()
    out["failed"] = (out["collected_s"] <= 0) | ~(out["z2"] <= FAILURE_Z2)
    return out


def play_greedy(
    bank,
    turns: np.ndarray,
    target_s: float = 30.0,
    env_id: str = "InsTestbed/AlignTiming-v1",
    env_kwargs=None,
    run_noise=None,
) -> dict:
    """The oracle's rule on ``turns`` (D, S, 3) on every day of ``bank`` at once (:func:`play_actions`' figures):
    collect a stretch where adding its turn lowers the expected ``z2``, finish once ``target_s`` s are collected.
    ``run_noise`` (a number or (D,), rad^2 per axis, e.g. :func:`tilt_noise`): turns measured so
    (:func:`tilt_turns`) that each run of consecutive collected stretches adds this variance to their sum; the rule
    then expects the sum's squares less that noise (about the horizontal axes)."""
    b = _open(bank)
    a, k, dt = b.arrays, b.samples_per_stretch, b.dt
    t_col = np.arange(b.stretches + 2) * k * dt  # collected time over j stretches, s
    rows = np.arange(len(b.seeds))
    turn_sum, j = np.zeros((len(rows), 3)), np.zeros(len(rows), dtype=np.int64)
    var, last = np.zeros(len(rows)), np.full(len(rows), -2)
    jpj = None
    if run_noise is not None:
        jpj = horizontal_jacobian(b)
        run_noise = np.broadcast_to(np.asarray(run_noise, dtype=float), (len(rows),))

    def act(obs, info):
        i = np.minimum(info["step"], b.stretches - 1)
        cand = turn_sum + turns[rows, i]
        if jpj is None:
            now = later = None
            var_c = var
        else:
            var_c = added_run_noise(var, last, i, run_noise)
            now, later = (var, jpj), (var_c, jpj)
        better = expected_z2(a, rows, cand, j + 1, t_col, later) < expected_z2(a, rows, turn_sum, j, t_col, now)
        out = np.where(info["collected_s"] >= target_s - 1e-9, FINISH, np.where(better, COLLECT, SKIP))
        collect = out == COLLECT  # a finished day's lane plays on masked (play_actions): its sums no longer count
        turn_sum[collect], j[collect] = cand[collect], j[collect] + 1
        var[collect], last[collect] = var_c[collect], i[collect]
        return out

    return play_actions(b, act, env_id, env_kwargs)
