"""Crowd panel, Character set helpers: make characters from what the scene
has, so a character set can mix skeletons without bought assets.

*Add Library Rig* makes an armature object of the library's skeleton (the
rig the crowd plays directly); *Add Generated Body* skins the generated body
(one box per bone, the crowd colour palette read from `mp_variation`) to the
active armature as its own mesh child. Both make the artist's objects (not
tagged as baked), which the bake treats like any rig and mesh of theirs.
"""
from __future__ import annotations

import bpy

from .. import tags
from ..native import NeedsNative


def _make_active(context, ob) -> None:
    for o in context.selected_objects:
        o.select_set(False)
    ob.select_set(True)
    context.view_layer.objects.active = ob


def library_rig(context, name: str):
    """An armature object with the library's skeleton in its rest pose,
    linked to the active collection (the artist's: not tagged)."""
    from .. import bake, retarget_rig
    sk = retarget_rig.library_skeleton(context)
    data = bake.rig_from_skeleton(context, list(sk.joint_names), sk.parents, sk.offsets, name=name)
    data.pop(tags.GENERATED, None)  # the artist's rig: a bake copies it, Clear Crowd leaves it
    ob = bpy.data.objects.new(name, data)
    context.collection.objects.link(ob)
    return ob


def add_body(context, armature_ob, girth: float = 1.0):
    """A mesh object of the generated body skinned to `armature_ob` (vertex
    groups of weight 1, Armature modifier), parented to it at its rest pose."""
    from .. import body_mesh
    if any(c.type == 'MESH' for c in armature_ob.children):
        raise ValueError(f"'{armature_ob.name}' already has a mesh child: the bake uses the meshes it has")
    mesh, groups = body_mesh.build_body_mesh(armature_ob.data, f"{armature_ob.name} body", girth=girth)
    mesh.pop(tags.GENERATED, None)  # the artist's mesh now, not a baked one
    ob = bpy.data.objects.new(mesh.name, mesh)
    for coll in armature_ob.users_collection:
        coll.objects.link(ob)
    ob.parent = armature_ob
    body_mesh.add_vertex_groups(ob, groups)
    ob.modifiers.new("Armature", 'ARMATURE').object = armature_ob
    return ob


class MP_OT_library_rig(NeedsNative, bpy.types.Operator):
    """Add an armature of the library's skeleton (the rig the crowd plays without retargeting), e.g. for the
character set"""
    bl_idname = "motion_patches.library_rig"
    bl_label = "Add Library Rig"
    bl_options = {'REGISTER', 'UNDO'}

    def execute(self, context):
        try:
            ob = library_rig(context, "MP Library Rig")
        except Exception as e:  # no library yet, unreadable library
            self.report({'ERROR'}, str(e))
            return {'CANCELLED'}
        _make_active(context, ob)
        self.report({'INFO'}, f"Added '{ob.name}' ({len(ob.data.bones)} bones of the library's skeleton)")
        return {'FINISHED'}


class MP_OT_add_body(bpy.types.Operator):
    """Skin a generated body (a box per bone, clothing colour per character) to the active armature"""
    bl_idname = "motion_patches.add_body"
    bl_label = "Add Generated Body"
    bl_options = {'REGISTER', 'UNDO'}

    girth: bpy.props.FloatProperty(name="Girth", default=1.0, min=0.3, max=3.0,
                                   description="Torso and limb width relative to the default body")

    def execute(self, context):
        ob = context.active_object
        if ob is None or ob.type != 'ARMATURE':
            self.report({'ERROR'}, "Select an armature to skin the generated body to")
            return {'CANCELLED'}
        try:
            body = add_body(context, ob, self.girth)
        except ValueError as e:
            self.report({'ERROR'}, str(e))
            return {'CANCELLED'}
        self.report({'INFO'}, f"Skinned '{body.name}' to '{ob.name}'")
        return {'FINISHED'}


classes = (MP_OT_library_rig, MP_OT_add_body)
