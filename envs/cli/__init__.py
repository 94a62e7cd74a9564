"""``ins-testbed`` command line: one module per subcommand.

Each subcommand module exposes ``add_parser(subparsers)`` (which sets ``func`` on its parser) and
is listed in :data:`COMMANDS`.  Errors a user can cause are raised as ``ValueError`` and reported
here as one line on stderr with exit status 2, never a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from ins_testbed import version

#: Subcommand modules, in the order ``--help`` lists them.
COMMANDS = ("align", "paper", "imus", "scenarios", "allan", "montecarlo", "detect", "review", "rl")


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one line on stderr (exit 2), without the usage dump."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="ins-testbed",
        description="MuJoCo testbed for inertial alignment: latitude, azimuth and longitude from a "
        "strapdown IMU at rest on a rotating Earth.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        importlib.import_module(f"{__name__}.{name}_cmd").add_parser(sub)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except BrokenPipeError:  # output piped into `head` and closed: not an error of ours
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except (ValueError, OSError) as exc:
        print(f"ins-testbed {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"ins-testbed {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
