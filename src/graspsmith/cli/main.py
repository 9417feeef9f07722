"""``graspsmith`` command line: a thin layer from flags to library configs.

Each command group lives in its own module with a ``register(subparsers)`` function; heavy
imports happen inside the command functions so ``graspsmith --help`` is instant.
Every failure becomes one line on stderr and exit 2: a
:class:`~graspsmith.errors.GraspsmithError` prints its message; an ``OSError`` (disk full,
read-only file system, a path through a file), a ``MemoryError`` and any other exception
print their kind and message (``GRASPSMITH_TRACEBACK=1`` shows the traceback instead, for
bug reports). ``--trust-unverified``, accepted anywhere on the command line, reads files
that have no graspsmith manifest or checksum (made by other tools) without verifying them.
"""

from __future__ import annotations

import argparse
import errno
import logging
import os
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
    parser.add_argument("--trust-unverified", action="store_true",
                        help="read run directories, datasets and models that have no graspsmith "
                             "manifest or checksum (made by other tools) without verifying them; "
                             "accepted anywhere on the command line")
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
    argv = list(sys.argv[1:] if argv is None else argv)
    if "--trust-unverified" not in argv:
        return _run(argv)
    from graspsmith.data.manifest import TRUST_ENV

    before = os.environ.get(TRUST_ENV)
    os.environ[TRUST_ENV] = "1"  # spawned workers inherit it
    try:
        return _run([a for a in argv if a != "--trust-unverified"])
    finally:  # the flag is this command's: a later main() in the same process verifies again
        if before is None:
            os.environ.pop(TRUST_ENV, None)
        else:
            os.environ[TRUST_ENV] = before


def _run(argv: list[str]) -> int:
    parser = build_parser()
    if argv[:3] == ["rigid", "dataset", "status"]:  # the spelling of issue 9 and the docs
        argv = ["rigid", "dataset-status", *argv[3:]]
    args = parser.parse_args(argv)
    level = logging.ERROR if args.quiet else {0: logging.WARNING, 1: logging.INFO}.get(args.verbose, logging.DEBUG)
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s")
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        print("graspsmith: interrupted; finished work is kept, rerun the same command to resume",
              file=sys.stderr)
        return 130
    except BrokenPipeError:  # `graspsmith ... | head`: the reader left; not an error of ours
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())  # no second BrokenPipeError when Python flushes
        return 141
    except Exception as exc:
        if os.environ.get("GRASPSMITH_TRACEBACK") == "1":
            raise
        print(f"graspsmith: error: {one_line(exc)}", file=sys.stderr)
        return 2
    finally:
        lock = sys.modules.get("graspsmith.data.run_lock")
        if lock is not None:  # the command's --out locks end with the command
            lock.release_all()


#: What an ``OSError`` means for the user, by errno.
_OS_HINTS = {
    errno.ENOSPC: "the disk is full; free space and rerun the same command to resume",
    errno.EDQUOT: "the disk quota is exceeded; free space and rerun the same command to resume",
    errno.EROFS: "the file system is read-only; choose an --out on a writable one",
    errno.EACCES: "permission denied",
    errno.ENOTDIR: "a part of the path is a file, not a directory",
}


def one_line(exc: BaseException) -> str:
    """The message of any exception as one line (what the CLI prints)."""
    if isinstance(exc, GraspsmithError):
        text = str(exc)
    elif isinstance(exc, OSError) and exc.errno in _OS_HINTS:
        where = f" ({exc.filename})" if exc.filename else ""
        text = f"{_OS_HINTS[exc.errno]}{where} [{os.strerror(exc.errno)}]"
    elif isinstance(exc, MemoryError):
        text = f"out of memory ({exc or 'the request is too large for this machine'}); use smaller sizes"
    else:
        text = f"{type(exc).__name__}: {exc}"
    return " ".join(text.split())[:2000]
