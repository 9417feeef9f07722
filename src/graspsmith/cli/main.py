"""``graspsmith`` command line: a thin layer from flags to library configs.

Each command group lives in its own module with a ``register(subparsers)`` function; heavy
imports happen inside the command functions so ``graspsmith --help`` is instant.
Every :class:`~graspsmith.errors.GraspsmithError` becomes one line on stderr and exit 2.
"""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Sequence

from graspsmith import __version__
from graspsmith.errors import GraspsmithError


def build_parser() -> argparse.ArgumentParser:
    from graspsmith.cli import cloth, hands, rigid

    parser = argparse.ArgumentParser(
        prog="graspsmith",
        description="Robot grasp synthesis (GraspQP) and cloth grasping, proven in simulation.",
    )
    parser.add_argument("--version", action="version", version=f"graspsmith {__version__}")
    loud = parser.add_mutually_exclusive_group()
    loud.add_argument("-v", "--verbose", action="count", default=0,
                      help="more log output (-v: info, -vv: debug)")
    loud.add_argument("-q", "--quiet", action="store_true", help="errors only")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    hands.register(sub)
    rigid.register(sub)
    cloth.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:3] == ["rigid", "dataset", "status"]:  # the spelling of issue 9 and the docs
        argv = ["rigid", "dataset-status", *argv[3:]]
    args = parser.parse_args(argv)
    level = logging.ERROR if args.quiet else {0: logging.WARNING, 1: logging.INFO}.get(args.verbose, logging.DEBUG)
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s")
    try:
        return int(args.func(args) or 0)
    except GraspsmithError as exc:
        print(f"graspsmith: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("graspsmith: interrupted; finished work is kept, rerun the same command to resume",
              file=sys.stderr)
        return 130
