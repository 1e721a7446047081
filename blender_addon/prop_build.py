"""Prop patches from the scene's patch boxes, into the tile library file.

`gather(context)` reads the boxes on the main thread (plain values: one group
per patch name, each with its takes' files and boxes in the takes' ground
frames); `build(groups, library)` runs on any thread with no bpy access and
returns the merged library and one summary per patch. It calls exactly what
`motionpatch build-patch FILES --kind K --box B... --out LIB` calls
(motionpatch.props.build_patch_into: takes retargeted onto the library's
skeleton when they play another one, boxes carried along, merged).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import bpy

from . import prop_boxes


@dataclass
class PropGroup:
    name: str
    kind: str
    paths: list = field(default_factory=list)
    boxes: list = field(default_factory=list)   # ((cx, cy, cz, sx, sy, sz, yaw), solids) per take [m, rad]
    margin: float | None = None
    spacing: float = 2.0
    width: float = 1.2
    objects: list = field(default_factory=list)  # box object names, for messages


def gather(context) -> list[PropGroup]:
    """Groups of the scene's patch boxes; ValueError naming the box when one
    has no take, a take that is not an imported source, or a bad size."""
    settings = context.scene.motion_patches
    groups: dict[str, PropGroup] = {}
    for box in sorted(prop_boxes.scene_boxes(context.scene), key=lambda o: o.name):
        b = box.motion_patches_box
        if b.take is None:
            raise ValueError(f"patch box '{box.name}': choose the take it belongs to (Box > Take)")
        src = prop_boxes.source_of(settings, b.take)
        if src is None or not src.filepath:
            raise ValueError(f"patch box '{box.name}': '{b.take.name}' is not an imported motion source")
        path = bpy.path.abspath(src.filepath)
        frame = prop_boxes.take_frame(context, b.take, path)
        values = prop_boxes.box_in_take(box, b.take, frame)
        if min(values[3:6]) <= 1e-4:
            raise ValueError(f"patch box '{box.name}' is empty (size {values[3]:.3f} x {values[4]:.3f} x "
                             f"{values[5]:.3f} m): scale it around the prop")
        name = b.patch()
        g = groups.get(name)
        if g is None:
            g = groups[name] = PropGroup(name, b.kind, margin=b.margin or None, spacing=b.spacing, width=b.width)
        elif g.kind != b.kind:
            raise ValueError(f"patch '{name}': box '{box.name}' is a {b.kind}, box '{g.objects[0]}' a {g.kind}")
        if path in g.paths:
            raise ValueError(f"patch '{name}': two boxes ('{g.objects[g.paths.index(path)]}', '{box.name}') "
                             f"on one take ({bpy.path.basename(path)}); one box per take")
        g.paths.append(path)
        g.boxes.append((values, prop_boxes.solids_of(box, values[3:6])))
        g.objects.append(box.name)
    return list(groups.values())


def build(groups: list[PropGroup], library, progress=None):
    """(merged library, [summary dict per patch]); raises MotionPatchError /
    ValueError naming the patch. Nothing is written."""
    from motionpatch import props
    summaries = []
    lib = library
    for n, g in enumerate(groups):
        if progress is not None and progress(f"prop {g.name}", n / max(1, len(groups))):
            from motionpatch import Cancelled
            raise Cancelled("prop build cancelled")
        boxes = [(props.PropBox(*b), solids) for b, solids in g.boxes]
        try:
            made = props.build_patch_into(g.paths, g.kind, boxes, lib, name=g.name, margin=g.margin,
                                          spacing=g.spacing, width=g.width)
        except Exception as e:
            msg = f"patch '{g.name}' (boxes {', '.join(g.objects)}): {e}"
            try:
                wrapped = type(e)(msg)  # keep the type (Cancelled, MotionPatchError, ValueError)
            except Exception:
                wrapped = RuntimeError(msg)
            raise wrapped from None
        lib = made.library
        summaries += made.summaries
    return lib, summaries


def summary_text(summaries: list) -> str:
    """One line per patch, ';'-separated (the panel splits it)."""
    return ";".join(f"{s['name']}: {s['entries']} entries, {s['connections']} connections, {s['removed']} removed"
                    for s in summaries)
