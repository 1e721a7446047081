"""Motion Patches: crowds from captured motion on tiled building blocks.

Registration only; the work lives in the modules below and in the
motionpatch package, imported lazily inside the operators.
The version is pyproject.toml's, stamped here and in blender_manifest.toml
(tests/packaging/test_addon_package.py checks that the three agree).
"""

bl_info = {
    "name": "Motion Patches",
    "author": "MotionPatch developers",
    "version": (0, 1, 0),
    "blender": (4, 2, 0),
    "location": "View3D > Sidebar > Motion Patches",
    "description": "Import mocap, build motion patch tiles, lay out a grid and bake crowds",
    "category": "Animation",
}

from . import (crowd_record, native, operators, overlay, panels, panels_props, panels_retarget, prop_instances,
               prop_overlay, properties, retarget_mapping)

_modules = (properties, crowd_record, retarget_mapping, prop_instances, operators, panels, panels_retarget,
            panels_props, overlay, prop_overlay)


def register():
    native.retry()  # enabled again (e.g. the extension reinstalled): try its native module again
    for m in _modules:
        m.register()


def unregister():
    for m in reversed(_modules):
        m.unregister()
