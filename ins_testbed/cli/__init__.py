"""``ins-testbed`` command line: one module per subcommand.

The package holds the subcommand modules ``<name>_cmd`` (``align``, ``paper``, ``imus``, ``scenarios``,
``allan``, ``montecarlo``, ``compare``, ``detect``, ``review``, ``rl``), the modules of the ``rl`` actions
(``_rl_evaluate``, ``_rl_tune``, ``_rl_train``, ``_rl_env``) and the package-private helpers they share:
``_args`` (argument types and checks), ``_choices`` (the options' choices), ``_paths`` (output paths checked
before a run), ``_json`` (strict JSON) and ``_cluster`` (``--jobs`` and ``--ray``).  The command line is the
top of the application: it may import everything below it (:mod:`ins_testbed.studies`, :mod:`ins_testbed.rl`,
:mod:`ins_testbed.report`, :mod:`ins_testbed.envs`, :mod:`ins_testbed.align`, :mod:`ins_testbed.models`), and
nothing imports it.  Building the parser imports none of them beyond argparse-level modules (``--help`` loads
neither numpy nor anything built on it): each subcommand imports what it runs on inside the function that
runs it.

Each subcommand module exposes ``add_parser(subparsers)`` (which sets ``func`` on its parser) and
is listed in :data:`COMMANDS`; :func:`build_parser` assembles them.  Errors a user can cause are raised
as ``ValueError`` and reported here as one line on stderr with exit status 2, never a traceback.  Ctrl-C
ends a command with ``interrupted`` (exit 130), SIGTERM with ``terminated`` (exit 143;
:mod:`ins_testbed.envs.testbed.signals`).
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import os
import re
import sys

from ins_testbed import version
from ins_testbed.cli._args import StoreGiven
from ins_testbed.envs.testbed.signals import TERMINATED_EXIT, Terminated, sigterm_as_interrupt

#: Subcommand modules, in the order ``--help`` lists them.
COMMANDS = (
    *("align", "paper", "imus", "scenarios", "allan", "montecarlo", "compare"),
    *("bound", "detect", "record", "review", "rl"),
)


#: A command-line word that is a negative number, in any syntax ``float`` reads: argparse's own pattern
#: knows only ``-5`` and ``-.5``, and takes ``-1e308`` or ``-inf`` for an option ("expected one argument").
_NEGATIVE_NUMBER = re.compile(r"^-(\.?\d|(inf|infinity|nan)$)", re.IGNORECASE)


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one line on stderr (exit 2), without the usage dump; a negative
    number in any float syntax is a value; and the options given are noted (``_args.given``).

    The subcommands' parsers are of this class too (``add_subparsers`` makes them of the parent's).
    """

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = _NEGATIVE_NUMBER
        self.register("action", None, StoreGiven)
        self.register("action", "store", StoreGiven)

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message}\n")


class _Version(argparse.Action):
    """``--version``: print ``PROG VERSION`` and exit, as argparse's ``version`` action does, but read the
    installed version only then (:mod:`importlib.metadata` is not loaded to build the parser)."""

    def __init__(self, option_strings, dest=argparse.SUPPRESS, default=argparse.SUPPRESS, help=None):
        help = "show program's version number and exit" if help is None else help
        super().__init__(option_strings=option_strings, dest=dest, default=default, nargs=0, help=help)

    def __call__(self, parser, namespace, values, option_string=None):
        print(f"{parser.prog} {version()}")
        parser.exit()


def build_parser() -> argparse.ArgumentParser:
    """The full ``ins-testbed`` parser: every subcommand of :data:`COMMANDS`, in that order, and their
    actions (the command reference is rendered from it)."""
    parser = _Parser(
        prog="ins-testbed",
        description="MuJoCo testbed for inertial alignment: latitude, azimuth and longitude from a "
        "strapdown IMU at rest on a rotating Earth.",
    )
    parser.add_argument("--version", action=_Version)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        importlib.import_module(f"{__name__}.{name}_cmd").add_parser(sub)
    return parser


#: The commands that may draw MuJoCo's scene with OpenGL (the gym environment's ``rgb_array`` image).
_MAY_RENDER = ("rl",)


@contextlib.contextmanager
def _environment_while(name: str, value: str, leave_alone: bool):
    """Set the environment variable ``name`` to ``value`` for the ``with`` block (its children, e.g. ``--jobs``
    workers, run within it and inherit it) and remove it again afterwards; nothing where ``leave_alone``."""
    if leave_alone:
        yield
        return
    os.environ[name] = value
    try:
        yield
    finally:
        os.environ.pop(name, None)


def _no_opengl(command: str):
    """While ``command`` runs, a first ``import mujoco`` loads no OpenGL backend (``MUJOCO_GL=disable``): MuJoCo
    otherwise loads GLFW at import, whose library check starts a second Python: about 0.09 s CPU of every start
    (``align --duration 1 --settle 0``: 0.49 -> 0.40 s, best of 9), for commands that never draw.
    Left alone where ``MUJOCO_GL`` is set, MuJoCo is loaded already, or the command may render
    (:data:`_MAY_RENDER`)."""
    leave = command in _MAY_RENDER or "MUJOCO_GL" in os.environ or "mujoco" in sys.modules
    return _environment_while("MUJOCO_GL", "disable", leave)


#: The variables that set how many threads OpenBLAS (numpy's BLAS) starts, in the order it reads them.
_BLAS_THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "GOTO_NUM_THREADS", "OMP_NUM_THREADS")


def _one_blas_thread():
    """While a command runs, numpy's BLAS runs on the calling thread alone (``OPENBLAS_NUM_THREADS=1`` before
    numpy is first imported).  The testbed's matrices are small (3 x 3 to a Kalman filter's 15 x 15, tall
    products cut into one-thread blocks), and OpenBLAS's own threads cost CPU time for nothing: at start
    (``import numpy``: 0.21 -> 0.10 s CPU on 2 cores) and spinning after the products that do reach them
    (``align --duration 600``: 5.82 -> 5.50 s CPU, two pairs).  ``--jobs`` workers inherit it, one process per
    core as they are.  Left alone where the user set any of :data:`_BLAS_THREAD_VARIABLES` or numpy is loaded
    already."""
    leave = "numpy" in sys.modules or any(name in os.environ for name in _BLAS_THREAD_VARIABLES)
    return _environment_while("OPENBLAS_NUM_THREADS", "1", leave)


def main(argv=None) -> int:
    prog = "ins-testbed"
    with sigterm_as_interrupt(), _one_blas_thread():  # before parsing: a value's check may load numpy
        try:
            parser = build_parser()
            args = parser.parse_args(argv)
            if not getattr(args, "func", None):
                parser.print_help()
                return 2
            prog = f"ins-testbed {args.command}"
            with _no_opengl(args.command):
                return int(args.func(args) or 0)
        except BrokenPipeError:  # output piped into `head` and closed: not an error of ours
            import os

            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
            return 0
        except (ValueError, OSError) as exc:
            print(f"{prog}: error: {exc}", file=sys.stderr)
            return 2
        except Terminated:
            print(f"{prog}: terminated", file=sys.stderr)
            return TERMINATED_EXIT
        except KeyboardInterrupt:
            print(f"{prog}: interrupted", file=sys.stderr)
            return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
