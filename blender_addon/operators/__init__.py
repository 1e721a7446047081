"""Operators, one module per sidebar panel."""
from . import character, crowd, export, layout, mocap, patches, props, retarget

modules = (mocap, patches, layout, crowd, character, export, retarget, props)


def register():
    import bpy
    for m in modules:
        for c in m.classes:
            bpy.utils.register_class(c)


def unregister():
    import bpy
    for m in reversed(modules):
        for c in reversed(m.classes):
            bpy.utils.unregister_class(c)
