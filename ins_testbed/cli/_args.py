"""Shared argparse helpers: option types that refuse bad values with one clear line, and their bounds.

Each type names the value as typed and what is allowed; argparse puts the option in front
(``argument --duration: '1e308' s is beyond the limit of 172800 s (48 h) for one run``).  The bounds
are those of :mod:`ins_testbed.envs.testbed.limits`: generous for real use, and a mistyped value is refused at
once instead of overflowing, or allocating gigabytes, after minutes of work.

:class:`StoreGiven` is the parsers' ``store`` action: it notes which options were given on the
command line (:func:`given`), so that an option a mode does not use is refused instead of ignored,
whatever its value.
"""

from __future__ import annotations

import argparse
import math

from ins_testbed.models.timestep import MAX_TIMESTEP_S, MIN_TIMESTEP_S

#: Largest angle an option takes, deg: a heading, longitude or mounting angle needs no more than a turn.
MAX_ANGLE_DEG = 360.0
#: Largest 1-sigma sighting error, arcsec: half a turn (a bearing known to no better than that is none).
MAX_SIGHT_ERROR_ARCSEC = 180.0 * 3600.0

#: Namespace attribute of :class:`StoreGiven`: ``{dest: option string as given}``, in command-line order.
_GIVEN = "given_options"


def _limits():
    """:mod:`ins_testbed.envs.testbed.limits`, imported when a value is checked, not when the parser is built:
    it imports numpy (through :mod:`ins_testbed.align`), which ``--help`` must not load."""
    from ins_testbed.envs.testbed import limits

    return limits


def finite_float(text: str) -> float:
    """A finite float; NaN and infinities are refused naming the value."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"{text!r} is not finite (NaN and infinity are not allowed)")
    return v


def positive_float(text: str) -> float:
    v = finite_float(text)
    if v <= 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be > 0")
    return v


def nonneg_float(text: str) -> float:
    v = finite_float(text)
    if v < 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be >= 0")
    return v


def _at_most(text: str, v, limit: float, unit: str, why: str = ""):
    if v > limit:
        raise argparse.ArgumentTypeError(f"{text!r} {unit} is beyond the limit of {limit:g} {unit}{why}")
    return v


def _one_run(limit_s: float) -> str:
    """The words after a run-length limit of ``limit_s`` s: `` (48 h) for one run``."""
    return f" ({limit_s / 3600:g} h) for one run"


def duration_s(text: str) -> float:
    """A run's (or a window's) length, s: > 0 and at most :data:`~ins_testbed.envs.testbed.limits.MAX_RUN_S`."""
    limit = _limits().MAX_RUN_S
    return _at_most(text, positive_float(text), limit, "s", _one_run(limit))


def settle_s(text: str) -> float:
    """A settling time, s: >= 0 and at most :data:`~ins_testbed.envs.testbed.limits.MAX_RUN_S`."""
    limit = _limits().MAX_RUN_S
    return _at_most(text, nonneg_float(text), limit, "s", _one_run(limit))


def timestep_s(text: str) -> float:
    """A physics timestep, s, in [:data:`~ins_testbed.models.timestep.MIN_TIMESTEP_S`, ``MAX_TIMESTEP_S``]."""
    v = positive_float(text)
    if not MIN_TIMESTEP_S <= v <= MAX_TIMESTEP_S:
        raise argparse.ArgumentTypeError(
            f"{text!r} s is outside the allowed physics timestep, {MIN_TIMESTEP_S:g} to {MAX_TIMESTEP_S:g} s"
        )
    return v


def rate_hz(text: str) -> float:
    """A sample rate, Hz: > 0 and at most :data:`~ins_testbed.envs.testbed.limits.MAX_RATE_HZ`."""
    return _at_most(text, positive_float(text), _limits().MAX_RATE_HZ, "Hz")


def angle_deg(text: str) -> float:
    """An angle, deg, within +-:data:`MAX_ANGLE_DEG`."""
    v = finite_float(text)
    if abs(v) > MAX_ANGLE_DEG:
        raise argparse.ArgumentTypeError(f"{text!r} deg is outside [-{MAX_ANGLE_DEG:g}, {MAX_ANGLE_DEG:g}] deg")
    return v


def sight_error_arcsec(text: str) -> float:
    """A 1-sigma sighting error, arcsec: >= 0 and at most :data:`MAX_SIGHT_ERROR_ARCSEC`."""
    return _at_most(text, nonneg_float(text), MAX_SIGHT_ERROR_ARCSEC, "arcsec", " (180 deg)")


def _integer(text: str) -> int:
    """An integer, also in float syntax when whole (``1e3``)."""
    try:
        return int(text)
    except ValueError:
        pass
    try:
        v = float(text)
    except ValueError:
        v = math.nan
    if not v.is_integer():
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer")
    return int(v)


def positive_int(text: str) -> int:
    v = _integer(text)
    if v <= 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be a positive integer")
    return v


def nonnegative_int(text: str) -> int:
    v = _integer(text)
    if v < 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be an integer >= 0")
    return v


def run_count(text: str) -> int:
    """A number of runs: 1 to :data:`~ins_testbed.envs.testbed.limits.MAX_RUNS`."""
    return _at_most(text, positive_int(text), _limits().MAX_RUNS, "runs")


def episode_count(text: str) -> int:
    """Episodes per policy: 1 to :data:`~ins_testbed.envs.testbed.limits.MAX_RUNS`."""
    return _at_most(text, positive_int(text), _limits().MAX_RUNS, "episodes")


def kept_days(text: str) -> int:
    """Days a training keeps in memory (``--days``): 1 to :data:`~ins_testbed.envs.testbed.limits.MAX_KEPT_DAYS`."""
    return _at_most(text, positive_int(text), _limits().MAX_KEPT_DAYS, "days", " kept in memory (about 8 MB each)")


def validation_days(text: str) -> int:
    """Validation days a training keeps in memory (``--eval-episodes``): 0 to
    :data:`~ins_testbed.envs.testbed.limits.MAX_KEPT_DAYS`."""
    return _at_most(text, nonnegative_int(text), _limits().MAX_KEPT_DAYS, "days", " kept in memory (about 8 MB each)")


def job_count(text: str) -> int:
    """Worker processes, an integer at most :data:`~ins_testbed.envs.testbed.limits.MAX_JOBS` (0: one per core; a
    negative count is refused by the command, which names it as ``--jobs -1``)."""
    return _at_most(text, _integer(text), _limits().MAX_JOBS, "workers")


def seed(text: str) -> int:
    """A random seed: an integer >= 0 (numpy's SeedSequence takes no negative entropy)."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if v < 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be >= 0")
    return v


def check_run(settle: float, duration: float, timestep: float, settle_name: str = "--settle") -> None:
    """Refuse a run whose settling plus duration (s) passes :data:`~ins_testbed.envs.testbed.limits.MAX_RUN_S`, or
    whose physics steps at ``timestep`` (s) pass ``MAX_PHYSICS_STEPS``, naming the options and the limit.

    The options' types bound each value; this bounds what they make together.  ``settle_name`` names
    the settling where no option sets it (``allan``).
    """
    limits = _limits()
    total = settle + duration
    if total > limits.MAX_RUN_S:
        raise ValueError(
            f"{settle_name} + --duration {total:g} s is beyond the limit of {limits.MAX_RUN_S:g} s"
            f"{_one_run(limits.MAX_RUN_S)}"
        )
    n = total / timestep
    if n > limits.MAX_PHYSICS_STEPS:
        raise ValueError(
            f"--timestep {timestep:g} s over {settle_name} + --duration {total:g} s is {n:.3g} physics steps, "
            f"beyond the limit of {limits.MAX_PHYSICS_STEPS:.3g} (use a longer timestep or a shorter run)"
        )


class StoreGiven(argparse.Action):
    """argparse's ``store`` action, which also notes the option as given: see :func:`given`."""

    def __init__(self, option_strings, dest, nargs=None, **kwargs):
        if nargs == 0:
            raise ValueError("nargs for store actions must be != 0")
        super().__init__(option_strings, dest, nargs=nargs, **kwargs)

    def __call__(self, parser, namespace, values, option_string=None):
        setattr(namespace, self.dest, values)
        namespace.__dict__.setdefault(_GIVEN, {})[self.dest] = option_string or self.dest


class DeprecatedAlias(StoreGiven):
    """The ``store`` action of an old spelling of an option (``--rate`` for ``--imu-rate``): it stores into the
    new option's ``dest`` and says on stderr, in one line, which spelling to use instead.

    Added with :func:`add_alias`, hidden from ``--help``; kept for one release (listed in the changelog).
    """

    def __init__(self, option_strings, dest, instead: str = "", **kwargs):
        self.instead = instead
        super().__init__(option_strings, dest, **kwargs)

    def __call__(self, parser, namespace, values, option_string=None):
        super().__call__(parser, namespace, values, option_string)
        import sys

        print(f"{parser.prog}: {option_string} is deprecated: use {self.instead}", file=sys.stderr)


def add_alias(p, old: str, action: argparse.Action) -> None:
    """Add ``old`` to the parser ``p`` as a hidden, deprecated spelling of the option ``action`` (the
    :class:`argparse.Action` that ``add_argument`` returned): the same ``dest``, type and number of values."""
    p.add_argument(
        old,
        dest=action.dest,
        type=action.type,
        nargs=action.nargs,
        metavar=action.metavar,
        action=DeprecatedAlias,
        instead=action.option_strings[0],
        default=argparse.SUPPRESS,
        help=argparse.SUPPRESS,
    )


def given(args) -> dict[str, str]:
    """The options given on the command line: ``{dest: option string}``, in the order they came."""
    return getattr(args, _GIVEN, {})


def default_first(choices, default: str) -> tuple:
    """A library's tuple of choices with the option's default moved to the front, as ``--help`` lists them."""
    return (default, *(c for c in choices if c != default))


#: The shipped vehicles (:data:`ins_testbed.models.vehicles.SHIPPED`, which a test checks this against).
VEHICLES = ("sedan", "truck")


def add_vehicle_option(p) -> None:
    """``--vehicle``: the vehicle parked, a shipped one or an MJCF file that meets the vehicle contract."""
    p.add_argument(
        "--vehicle",
        default=VEHICLES[0],
        metavar="NAME|FILE.xml",
        help=f"vehicle parked: {', '.join(VEHICLES)} (default {VEHICLES[0]}) or an MJCF file that meets the "
        "vehicle contract (a free body with a site imu; see docs/vehicles.md)",
    )


def add_attitude_range_options(p) -> None:
    """The vehicle azimuth range and the ground slope of a study's runs (``compare``, ``montecarlo``)."""
    p.add_argument(
        "--azimuth-range",
        type=angle_deg,
        nargs=2,
        default=(0.0, 360.0),
        metavar=("LO", "HI"),
        help="vehicle azimuth range, deg (default 0 360)",
    )
    p.add_argument("--max-slope", type=nonneg_float, default=5.0, help="ground slope pitch and roll within +-this, deg")


def add_log_reading_options(g) -> None:
    """The options that say how to read a recorded IMU log (``--log``), added to the argument group ``g``:
    ``--log-rate``, ``--log-units``, ``--log-format``, ``--topic``, ``--log-axes`` and ``--allow-gaps``, the same
    on every command that reads one (``align``, ``rl evaluate``)."""
    from ins_testbed.cli._choices import LOG_FORMATS

    g.add_argument(
        "--log-rate",
        type=rate_hz,
        default=None,
        help="sample rate of a CSV log without a rate in its header, Hz",
    )
    g.add_argument(
        "--log-units", default=None, help="units of a CSV log's columns, e.g. 'rad/s,m/s^2' or 'deg/h,g' (see README)"
    )
    g.add_argument(
        "--log-format",
        default=None,
        choices=LOG_FORMATS,
        help="read --log as this format instead of finding it from the path",
    )
    g.add_argument("--topic", default=None, help="sensor_msgs/Imu topic of a bag log (default: its only one)")
    g.add_argument(
        "--log-axes",
        default=None,
        metavar="XYZ",
        help="where the log's x, y, z axes point: three letters of f, b, l, r, u, d forming a right-handed "
        "frame, e.g. frd (x forward, y right, z down) or rfu; the readings are converted to FLU (default: as "
        "recorded)",
    )
    g.add_argument(
        "--allow-gaps",
        action="store_true",
        help="with --log: close up gaps in the log's t (a spacing of more than 5 sample intervals) and say so, "
        "instead of refusing the log",
    )


def read_log_option(args):
    """The log of ``--log``, read with the options :func:`add_log_reading_options` added
    (:func:`ins_testbed.formats.read_any_log`: any format, a one-line ``ValueError`` for a bad one)."""
    from ins_testbed.formats import read_any_log

    return read_any_log(
        args.log,
        rate_hz=args.log_rate,
        units=args.log_units,
        allow_gaps=args.allow_gaps,
        log_format=args.log_format,
        topic=args.topic,
        axes=args.log_axes,
    )


def recorded_imu(log, log_format, command: str) -> str | None:
    """The error spec of the IMU that recorded ``log`` where it is a folder ``ins-testbed record`` wrote (its
    ``imu.toml``), for a ``--log`` given without ``--imu``, said on stderr; None for any other log."""
    import sys

    from ins_testbed.align.logs.reader import recorded_imu_spec

    spec = recorded_imu_spec(log, log_format)
    if spec is None:
        return None
    print(f"{command}: --imu not given: the error spec the record holds, {spec}", file=sys.stderr)
    return str(spec)
