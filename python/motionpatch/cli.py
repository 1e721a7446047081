"""The `motionpatch` command line. Each sub-command lives in its own module
under motionpatch/commands/ and exposes `register(subparsers)`; this file only
discovers them, so adding a command never edits another one.

Exit codes: 0 success, 1 a failure the user can fix (every MotionPatchError,
an unreadable or unwritable file, not enough memory: one line
"motionpatch: error: ...", no traceback), 2 a usage error (argparse: unknown
option, a number out of range), 130 interrupted or cancelled."""
from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys

from . import commands
from ._core import Cancelled, MotionPatchError


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="motionpatch", description="Motion Patches tools")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda i: i.name):
        module = importlib.import_module(f"{commands.__name__}.{info.name}")
        if hasattr(module, "register"):
            module.register(sub)
    return parser


def _error(message: str) -> int:
    print(f"motionpatch: error: {message}", file=sys.stderr)
    return 1


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.run(args) or 0)
    except MotionPatchError as e:
        return _error(str(e))
    except MemoryError:
        return _error("out of memory: use fewer characters, seconds or files")
    except OSError as e:  # a file the commands did not name themselves
        where = f"{e.filename}: " if e.filename else ""
        return _error(f"{where}{e.strerror or e}")
    except Cancelled:
        print("motionpatch: cancelled", file=sys.stderr)
        return 130
    except KeyboardInterrupt:
        print("motionpatch: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
