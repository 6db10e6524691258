"""The ``wbc`` command line."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from .exceptions import WbcError


def _cmd_info(args: argparse.Namespace) -> int:
    from .model import list_robots, load_robot

    names = list_robots() if args.robot == "all" else [args.robot]
    for name in names:
        print(load_robot(name, geometry=False).summary())
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``wbc`` command."""
    parser = argparse.ArgumentParser(prog="wbc", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    info = sub.add_parser("info", help="print a robot's summary")
    info.add_argument("robot", nargs="?", default="all", help="robot name, or 'all'")
    info.set_defaults(func=_cmd_info)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``wbc`` command; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except WbcError as err:
        print(f"wbc: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
