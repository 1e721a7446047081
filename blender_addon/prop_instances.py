"""Prop settings on objects, and the prop instances a crowd layout gets.

Two PropertyGroups live on objects:
  * `Object.motion_patches_box`: a patch box's build settings (the take it
    was lined up with, kind, patch name, margin, row spacing and width);
  * `Object.motion_patches_prop`: a placed prop linked to a library patch
    (patch name, periods for rows, capacity, use probability). An object is
    linked when its patch name is not empty.
A placed instance's pose is the object's: the patch box centre at the
object's world location (x, y), yaw = the heading of the object's X axis
(its Z rotation), as native/library/prop_links.h's PropInstance.
"""
from __future__ import annotations

import math

import bpy
from bpy.props import EnumProperty, FloatProperty, IntProperty, PointerProperty, StringProperty

PATCH_KINDS = (
    ('seat', "Seat", "Sit down and get up again (1 character at a time)"),
    ('box', "Box", "Climb onto it and jump or step down"),
    ('obstacle', "Obstacle", "Hop, step or jump over it"),
    ('extensible', "Row", "A row of obstacles at a fixed spacing (lower end, repeatable middle, upper end)"),
)

#: Patch kinds a placed object may link to: a prop patch, or a row's lower end.
LINKABLE = ("prop", "extensible_end")


def _poll_armature(self, ob):
    return ob.type == 'ARMATURE'


class MP_BoxSettings(bpy.types.PropertyGroup):
    take: PointerProperty(name="Take", type=bpy.types.Object, poll=_poll_armature,
                          description="The imported prop take (armature) this box was lined up with")
    kind: EnumProperty(name="Kind", items=PATCH_KINDS, default='box')
    patch_name: StringProperty(name="Patch", default="",
                               description="Patch name in the library (boxes with one name build one patch from "
                                           "their takes; empty = the kind)")
    margin: FloatProperty(name="Margin", default=0.0, min=0.0, max=3.0, unit='LENGTH',
                          description="Room around the prop inside the patch box [m] (0 = the kind's default: "
                                      "seat/box 0.4, obstacle 0.5)")
    spacing: FloatProperty(name="Spacing", default=2.0, min=0.5, max=10.0, unit='LENGTH',
                           description="Rows: obstacle spacing along the row [m]")
    width: FloatProperty(name="Width", default=1.2, min=0.3, max=10.0, unit='LENGTH',
                         description="Rows: row width [m]")

    def patch(self) -> str:
        return self.patch_name or self.kind


class MP_PropLink(bpy.types.PropertyGroup):
    patch: StringProperty(name="Patch", default="",
                          description="Library patch this object places (a prop patch, or a row's lower end); "
                                      "empty = not linked")
    periods: IntProperty(name="Periods", default=0, min=0, max=1000,
                         description="Rows: middle parts between the two ends")
    capacity: IntProperty(name="Capacity", default=1, min=0, max=1000,
                          description="Characters using the prop at once (0 = unlimited; a seat holds 1)")
    use_probability: FloatProperty(name="Use probability", default=0.5, min=0.0, max=1.0, subtype='FACTOR',
                                   description="Chance that a character passing by takes the free prop")


class MP_PatchName(bpy.types.PropertyGroup):
    """One linkable patch of the library (for the Link to Patch search field)."""


class MP_PropScene(bpy.types.PropertyGroup):
    patches: bpy.props.CollectionProperty(type=MP_PatchName,
                                          description="Linkable patches of the library at the last build")
    summary: StringProperty(name="Prop summary", default="",
                            description="Last prop build, one patch per line: entries, connections, removed")
    link_patch: StringProperty(name="Patch", default="",
                               description="Patch that Link to Patch assigns to the selected objects")
    connect_threshold: FloatProperty(
        name="Pose threshold", default=0.0, min=0.0, max=2.0, unit='LENGTH',
        description="Largest pose difference where a bridge from the floor meets a patch entry or exit: weighted "
                    "RMS distance of the joint positions in the pelvis ground frame [m] (the props connect "
                    "step's pose metric); 0 = its default, 0.2 m. Larger finds more bridges with a bigger "
                    "pose jump at the join")
    stay_seconds: FloatProperty(
        name="Stay", default=3.0, min=0.0, max=600.0, unit='TIME_ABSOLUTE',
        description="In a seat or box patch a character picks the connection whose duration is closest to this "
                    "(x a random factor 0.5..1.5) [s]; 0 = any")
    show_paths: bpy.props.BoolProperty(name="Take paths", default=True,
                                       description="Overlay (Layout panel toggle): draw each patch box's take path and the placed "
                                                   "props' patch boxes, entries and exits")


def is_linked(ob) -> bool:
    link = getattr(ob, "motion_patches_prop", None)
    return link is not None and bool(link.patch)


def object_pose(ob):
    """(x, y, yaw) of a placed object in the world [m, m, rad]."""
    m = ob.matrix_world
    x_axis = m.to_3x3().col[0]
    return float(m.translation.x), float(m.translation.y), math.atan2(x_axis.y, x_axis.x)


def patch_index(library, name: str, where: str) -> int:
    """Index of the linkable patch `name` in `library` (errors name the object)."""
    names = []
    for k, p in enumerate(library.patches):
        if p.kind in LINKABLE and (p.kind == "prop" or _is_row_start(library, k)):
            names.append(p.name)
            if p.name == name or (p.kind != "prop" and p.name == name + ".lower"):  # a row by its base name
                return k
    raise ValueError(f"{where}: the library has no prop patch '{name}'"
                     + (f" (prop patches: {', '.join(names)})" if names else " (build prop patches first)"))


def _is_row_start(library, k: int) -> bool:
    return (k + 2 < library.patch_count and library.patch(k + 1).kind == "extensible_middle"
            and library.patch(k + 2).kind == "extensible_end")


def linkable_patches(library) -> list:
    return [p.name for k, p in enumerate(library.patches)
            if p.kind == "prop" or (p.kind == "extensible_end" and _is_row_start(library, k))]


def instances(scene, library=None) -> list[dict]:
    """Every linked object of the scene as a layout prop, in the runtime's
    JSON form (motionpatch.crowd_layout.LayoutProp: name, patch name, x, y
    [m], yaw [rad], periods, capacity, use_probability). With a library the
    patch names are checked (ValueError naming the object)."""
    out = []
    for ob in sorted((o for o in scene.objects if is_linked(o)), key=lambda o: o.name):
        link = ob.motion_patches_prop
        if library is not None:
            k = patch_index(library, link.patch, f"object '{ob.name}'")
            if library.patch(k).kind == "prop" and link.periods:
                raise ValueError(f"object '{ob.name}': periods are for rows; patch '{link.patch}' is not a row")
        x, y, yaw = object_pose(ob)
        out.append({"name": ob.name, "patch": link.patch, "x": x, "y": y, "yaw": yaw,
                    "periods": int(link.periods), "capacity": int(link.capacity),
                    "use_probability": float(link.use_probability)})
    return out


def crowd_options(scene) -> dict:
    """motionpatch.Crowd keywords for placed props from the Props panel."""
    ps = getattr(scene, "motion_patches_props", None)
    if ps is None:
        return {}
    out = {"stay_seconds": float(ps.stay_seconds)}
    if ps.connect_threshold > 0:
        out["connect"] = {"pose_threshold": float(ps.connect_threshold)}
    return out


def with_props(layout, props: list[dict]):
    """The instances handed to the crowd's layout (motionpatch.Layout.add_prop;
    the Crowd joins them to the floor when it is built)."""
    for p in props:
        layout.add_prop(**p)
    return layout


def remember_patches(scene, library) -> None:
    """Keep the library's linkable patch names on the scene (the panel's search list)."""
    ps = scene.motion_patches_props
    ps.patches.clear()
    for name in linkable_patches(library):
        ps.patches.add().name = name
    if not ps.link_patch and len(ps.patches):
        ps.link_patch = ps.patches[0].name


classes = (MP_BoxSettings, MP_PropLink, MP_PatchName, MP_PropScene)


def register():
    for c in classes:
        bpy.utils.register_class(c)
    bpy.types.Object.motion_patches_box = PointerProperty(type=MP_BoxSettings)
    bpy.types.Object.motion_patches_prop = PointerProperty(type=MP_PropLink)
    bpy.types.Scene.motion_patches_props = PointerProperty(type=MP_PropScene)


def unregister():
    del bpy.types.Scene.motion_patches_props
    del bpy.types.Object.motion_patches_prop
    del bpy.types.Object.motion_patches_box
    for c in reversed(classes):
        bpy.utils.unregister_class(c)
