#!/usr/bin/env python3
"""Blender's own extension validator, run through the bpy module:

    python scripts/validate_extension.py EXTENSION.zip [...]

`blender --command extension validate` exists only in the Blender executable;
its code (bl_pkg/cli/blender_ext.py, with Blender's list of valid tags) ships
in the bpy wheel too, so this runs the same checks the same way
(bl_pkg/bl_extension_cli.py). Exit status non-zero when any zip fails.
"""
from __future__ import annotations

import importlib.util
import os
import sys


def blender_ext_module():
    import bpy
    scripts = bpy.utils.system_resource("SCRIPTS")
    path = os.path.join(scripts, "addons_core", "bl_pkg", "cli", "blender_ext.py")
    spec = importlib.util.spec_from_file_location("blender_ext", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules["blender_ext"] = module  # its dataclasses look themselves up there
    spec.loader.exec_module(module)
    module.ARG_DEFAULTS_OVERRIDE.build_valid_tags = os.path.join(
        scripts, "modules", "_bpy_internal", "extensions", "tags.py")
    return module


def main(argv=None) -> int:
    zips = sys.argv[1:] if argv is None else argv
    if not zips:
        print(__doc__, file=sys.stderr)
        return 2
    blender_ext = blender_ext_module()
    failed = 0
    for z in zips:
        code = blender_ext.main(["validate", z], args_internal=False, prog="blender --command extension")
        failed += code != 0
    sys.stdout.flush()
    return 1 if failed else 0


if __name__ == "__main__":
    code = main()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)  # the bpy 4.2 wheel can crash in its exit handlers
