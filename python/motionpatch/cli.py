"""The `motionpatch` command line. Each sub-command lives in its own module
under motionpatch/commands/ and exposes `register(subparsers)`; this file only
discovers them, so adding a command never edits another one."""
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


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.run(args) or 0)
    except MotionPatchError as e:
        print(f"motionpatch: error: {e}", file=sys.stderr)
        return 2
    except Cancelled:
        print("motionpatch: cancelled", file=sys.stderr)
        return 130
    except KeyboardInterrupt:
        print("motionpatch: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
