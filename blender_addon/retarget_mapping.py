"""The library -> rig joint mapping, kept on the character armature object
(Object.motion_patches_mapping), shown and edited in the Crowd > Retarget
panel, saved and loaded as motionpatch mapping JSON (Mapping.save/load).

One row per humanoid role (motionpatch.retargeting.ROLE_KEYS): the library
joint(s) and the rig bone(s) playing it. Spine and neck rows hold chains,
comma-separated, pelvis to chest and chest to head. An empty rig bone =
unmapped (that role's library motion is dropped; rig bones no role names keep
their rest pose). Row status: OK, UNMAPPED, DOUBTFUL (the automatic finder
had a note about it), MISSING (names a bone the armature does not have).

Presets: <Blender user scripts>/presets/motion_patches/retarget/<name>.json
(bpy.utils.user_resource('SCRIPTS', ...)), so a rig's mapping is reusable in
every .blend; Save/Load As take any path, e.g. '//my_rig.json' next to the .blend.
"""

import os
import re

import bpy
from bpy.props import CollectionProperty, EnumProperty, IntProperty, PointerProperty, StringProperty

#: Roles holding a chain of joints (comma-separated in a row).
CHAIN_ROLES = ("spine", "neck")
#: Preset sub-folder of Blender's user "presets" folder.
PRESET_SUBDIR = os.path.join("presets", "motion_patches", "retarget")

STATUS = (
    ('OK', "OK", "Mapped"),
    ('UNMAPPED', "Unmapped", "No rig bone: the library joint's motion is not used"),
    ('DOUBTFUL', "Doubtful", "The automatic mapping was not sure (see the note)"),
    ('MISSING', "Missing", "Names a bone the armature does not have"),
)
STATUS_ICON = {'OK': 'CHECKMARK', 'UNMAPPED': 'REMOVE', 'DOUBTFUL': 'QUESTION', 'MISSING': 'ERROR'}


def _row_changed(row, context):
    ob = row.id_data
    if ob is not None and getattr(ob, "type", None) == 'ARMATURE':
        set_row_status(row, ob.data, notes_of(ob))


class MP_MappingRow(bpy.types.PropertyGroup):
    """One humanoid role: library joint(s) -> rig bone(s)."""
    role: StringProperty(name="Role")
    library: StringProperty(name="Library joint", description="Joint(s) of the library skeleton playing this role")
    bone: StringProperty(name="Rig bone", description="Bone(s) of the character rig playing this role "
                                                      "(chains: comma-separated, parent first; empty = unmapped)",
                         update=lambda self, context: _row_changed(self, context))
    status: EnumProperty(name="Status", items=STATUS, default='UNMAPPED')
    note: StringProperty(name="Note")


class MP_RigMapping(bpy.types.PropertyGroup):
    rows: CollectionProperty(type=MP_MappingRow)
    active: IntProperty(name="Active row", default=0)
    library_skeleton: StringProperty(name="Library skeleton",
                                     description="The library skeleton the rows were made for")


def _preset_names(self, context):
    names = preset_names()
    _PRESET_ITEMS[:] = [(n, n, f"Load preset '{n}'") for n in names] or [('', "(no presets)", "")]
    return _PRESET_ITEMS


_PRESET_ITEMS: list = []  # keeps the dynamic enum strings alive (Blender does not copy them)


class MP_RetargetSettings(bpy.types.PropertyGroup):
    """Scene.motion_patches_retarget: how the crowd plays on a rig whose bones
    are not the library's."""
    root_path: EnumProperty(
        name="Root path", default='PATH',
        items=(('PATH', "Layout path", "The pelvis ground track is the crowd's (stays on the layout cells); "
                                       "pelvis height scaled by the leg ratio"),
               ('STRIDE', "Scaled stride", "Pelvis displacement from the first frame scaled by the leg ratio "
                                           "(no extra foot sliding; drifts off the layout)")))
    foot_ik: bpy.props.BoolProperty(
        name="Foot IK", default=False,
        description="Two-bone leg IK holds each foot where it was planted during the library motion's contacts")
    place_on_floor: bpy.props.BoolProperty(
        name="Feet on floor", default=True,
        description="Shift every character vertically so the rig's feet stand on z = 0")
    preset_name: StringProperty(name="Preset", default="my_rig",
                                description="Name of the mapping preset to save (user presets folder)")
    preset: EnumProperty(name="Presets", items=_preset_names, description="Mapping presets in the user presets folder")


def notes_of(ob) -> list:
    return list(ob.get("motion_patches_mapping_notes", []))


def _names(text: str) -> list:
    return [n.strip() for n in text.split(",") if n.strip()]


def _mentions(note: str, name: str) -> bool:
    return bool(name) and re.search(r"(?<![\w.:|-])" + re.escape(name) + r"(?![\w.:|-])", note) is not None


def set_row_status(row, armature_data, notes) -> None:
    bones = _names(row.bone)
    if not bones:
        row.status, row.note = 'UNMAPPED', ""
        return
    missing = [b for b in bones if b not in armature_data.bones]
    if missing:
        row.status, row.note = 'MISSING', f"no bone {', '.join(missing)}"
        return
    hits = [n for n in notes if any(_mentions(n, b) for b in bones + _names(row.library))]
    row.status, row.note = ('DOUBTFUL', hits[0]) if hits else ('OK', "")


def _as_text(value) -> str:
    if value is None:
        return ""
    return value if isinstance(value, str) else ", ".join(value)


def write_rows(ob, mapping) -> None:
    """Fill the armature object's rows from a motionpatch Mapping (library =
    source roles, rig = target roles) and flag them."""
    from motionpatch.retargeting import ROLE_KEYS
    m = ob.motion_patches_mapping
    m.rows.clear()
    ob["motion_patches_mapping_notes"] = list(mapping.notes)
    for role in ROLE_KEYS:
        row = m.rows.add()
        row.role = role
        row.library = _as_text(mapping.source_roles.get(role))
        row.bone = _as_text(mapping.target_roles.get(role))  # update sets the status
        set_row_status(row, ob.data, mapping.notes)
    m.library_skeleton = mapping.source_skeleton
    m.active = 0


def has_rows(ob) -> bool:
    return ob is not None and ob.type == 'ARMATURE' and len(ob.motion_patches_mapping.rows) > 0


def read_rows(ob):
    """The rows as a motionpatch Mapping (None when the object has none)."""
    if not has_rows(ob):
        return None
    from motionpatch import Mapping
    src, tgt = {}, {}
    for row in ob.motion_patches_mapping.rows:
        if row.role in CHAIN_ROLES:
            src[row.role], tgt[row.role] = _names(row.library), _names(row.bone)
        else:
            src[row.role] = _names(row.library)[0] if _names(row.library) else None
            tgt[row.role] = _names(row.bone)[0] if _names(row.bone) else None
    return Mapping(src, tgt, notes_of(ob), ob.motion_patches_mapping.library_skeleton, ob.name)


def check_rows(ob) -> None:
    """Raise ValueError naming every row whose rig bones the armature lacks."""
    bad = []
    for row in ob.motion_patches_mapping.rows:
        missing = [b for b in _names(row.bone) if b not in ob.data.bones]
        if missing:
            bad.append(f"{row.role}: {', '.join(repr(b) for b in missing)}")
    if bad:
        raise ValueError(f"the mapping names bones armature '{ob.name}' does not have: {'; '.join(bad)}")


def preset_folder(create: bool = False) -> str:
    return bpy.utils.user_resource('SCRIPTS', path=PRESET_SUBDIR, create=create)


def preset_path(name: str) -> str:
    name = name.strip()
    if not name or any(c in name for c in '/\\:') or name.startswith("."):
        raise ValueError(f"preset name {name!r} must be a plain file name (no folders)")
    return os.path.join(preset_folder(create=True), bpy.path.ensure_ext(name, ".json"))


def preset_names() -> list:
    folder = preset_folder()
    if not folder or not os.path.isdir(folder):
        return []
    return sorted(os.path.splitext(f)[0] for f in os.listdir(folder) if f.endswith(".json"))


classes = (MP_MappingRow, MP_RigMapping, MP_RetargetSettings)


def register():
    for c in classes:
        bpy.utils.register_class(c)
    bpy.types.Object.motion_patches_mapping = PointerProperty(type=MP_RigMapping)
    bpy.types.Scene.motion_patches_retarget = PointerProperty(type=MP_RetargetSettings)


def unregister():
    del bpy.types.Scene.motion_patches_retarget
    del bpy.types.Object.motion_patches_mapping
    for c in reversed(classes):
        bpy.utils.unregister_class(c)
