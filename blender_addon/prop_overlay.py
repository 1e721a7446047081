"""Viewport overlay for props: each patch box's take as its pelvis ground
path (blue, to line the box up), its suggested solids (orange: a step's
support levels, prop_boxes.set_solids), and each linked object's patch box outline
and its entries (green) and exits (red) as arrows at the portals, in the
world through the instance pose (patch box centre at the object's location,
yaw = its Z rotation; rows: lower end, middle x periods, upper end along the
yaw, as native/library/prop_links.h places the parts).

The geometry functions are plain Python/NumPy (tested headless); the `gpu`
drawing runs only with a window, behind the Overlay toggle of the Layout
panel and the Props panel's "boxes and take paths" switch.
"""
from __future__ import annotations

import math

import bpy
from mathutils import Vector

_state = {"handle": None, "cache": {}}

ENTRY_COLOUR = (0.2, 0.9, 0.3, 0.9)
EXIT_COLOUR = (1.0, 0.25, 0.2, 0.9)
BOX_COLOUR = (1.0, 0.8, 0.2, 0.8)
PATH_COLOUR = (0.3, 0.7, 1.0, 0.8)   # a patch box's take: pelvis ground path
SOLID_COLOUR = (1.0, 0.5, 0.1, 0.9)  # a suggested box's solids (a step's levels)
ARROW_LENGTH = 0.3  # [m]


def placed_parts(library, patch: int, x: float, y: float, yaw: float, periods: int = 0):
    """[(patch index, ox, oy, yaw)]: world pose of each part's patch frame
    origin (its min corner). A prop patch is one part centred at (x, y); a
    row's lower end is centred there, middle i at (i + 1) x size_x along the
    yaw, the upper end at (periods + 1) x size_x."""
    c, s = math.cos(yaw), math.sin(yaw)
    first = library.patch(patch)
    if first.kind == "prop":
        ids = [patch]
    else:
        ids = [patch] + [patch + 1] * int(periods) + [patch + 2]
    out = []
    step = first.size[0]
    for n, k in enumerate(ids):
        sx, sy = library.patch(k).size[:2]
        cx, cy = x + n * step * c, y + n * step * s
        out.append((k, cx - (c * sx / 2 - s * sy / 2), cy - (s * sx / 2 + c * sy / 2), yaw))
    return out


def _to_world(pose, px, py):
    _, ox, oy, yaw = pose
    c, s = math.cos(yaw), math.sin(yaw)
    return ox + c * px - s * py, oy + s * px + c * py


def portal_arrows(patch, pose, length: float = ARROW_LENGTH):
    """(entries, exits): lists of ((x0, y0), (x1, y1)) world segments, a shaft
    from each portal along its heading and two barbs at the tip."""
    yaw = pose[3]
    out = []
    for arr in (patch.entries, patch.exits):
        segs = []
        for p in arr:
            x0, y0 = _to_world(pose, float(p["x"]), float(p["y"]))
            h = yaw + float(p["heading"])
            x1, y1 = x0 + length * math.cos(h), y0 + length * math.sin(h)
            segs.append(((x0, y0), (x1, y1)))
            tip = 0.3 * length
            for barb in (2.6, -2.6):  # [rad] from the heading: the two strokes of the arrowhead
                segs.append(((x1, y1), (x1 + tip * math.cos(h + barb), y1 + tip * math.sin(h + barb))))
        out.append(segs)
    return out[0], out[1]


def box_outline(patch, pose):
    sx, sy = patch.size[:2]
    c = [_to_world(pose, px, py) for px, py in ((0, 0), (sx, 0), (sx, sy), (0, sy))]
    return [(c[i], c[(i + 1) % 4]) for i in range(4)]


def instance_lines(library, instances):
    """{colour: [segments]} for the layout props `instances` (prop_instances.instances)."""
    from . import prop_instances
    lines = {ENTRY_COLOUR: [], EXIT_COLOUR: [], BOX_COLOUR: []}
    for inst in instances:
        k = prop_instances.patch_index(library, inst["patch"], f"object '{inst['name']}'")
        for pose in placed_parts(library, k, inst["x"], inst["y"], inst["yaw"], inst["periods"]):
            patch = library.patch(pose[0])
            entries, exits = portal_arrows(patch, pose)
            lines[ENTRY_COLOUR] += entries
            lines[EXIT_COLOUR] += exits
            lines[BOX_COLOUR] += box_outline(patch, pose)
    return lines


def take_path_points(context, armature_ob, path: str):
    """The take's pelvis ground path in the armature's space (as Show Take
    Path makes it), for drawing next to its patch boxes."""
    import numpy as np

    from motionpatch import props

    from . import prop_boxes
    frame = prop_boxes.take_frame(context, armature_ob, path)
    tracks = props.body_tracks(props.load_prop_takes(path))
    pelvis = np.asarray(tracks["pelvis_pos"], float).copy()
    feet = np.asarray(tracks["foot_low"], float).reshape(-1, 3)
    still = np.asarray(tracks["still"], bool).reshape(-1)
    pelvis[:, 2] = float(np.percentile(feet[still][:, 2], 5)) if still.any() else 0.0
    return [tuple(frame.to_armature(p)) for p in pelvis]


def _cached(key, make):
    cache = _state.setdefault("cache", {})
    if key not in cache:
        if len(cache) > 32:
            cache.clear()
        try:
            cache[key] = make()
        except Exception:  # a bad link or take: draw nothing for it (the operators report why)
            cache[key] = None
    return cache[key]


def batches(context) -> list:
    """[(colour, [xyz, xyz, ...] line pairs)] the overlay draws for the scene."""
    import os

    from . import engine, prop_boxes, prop_instances
    scene = context.scene
    settings = getattr(scene, "motion_patches", None)
    ps = getattr(scene, "motion_patches_props", None)
    if settings is None or ps is None or not settings.show_overlay or not ps.show_paths:
        return []
    batches = []
    path = engine.library_abspath(settings)
    if os.path.isfile(path):
        lib_key = (path, os.path.getmtime(path))
        library = _cached(lib_key, lambda: engine.api().load_library(path))
        insts = prop_instances.instances(scene)
        if library is not None and insts:
            key = lib_key + tuple(tuple(sorted(i.items())) for i in insts)
            lines = _cached(key, lambda: instance_lines(library, insts))
            for colour, segs in (lines or {}).items():
                batches.append((colour, [(x, y, 0.02) for seg in segs for (x, y) in seg]))
    for box in prop_boxes.scene_boxes(scene):
        edges = prop_boxes.solid_edges_local(box)
        if edges:
            m = box.matrix_world
            batches.append((SOLID_COLOUR, [tuple(m @ Vector(p)) for p in edges]))
        take = box.motion_patches_box.take
        src = prop_boxes.source_of(settings, take) if take is not None else None
        if src is None:
            continue
        take_file = bpy.path.abspath(src.filepath)
        pts = _cached(("path", take.name, take_file), lambda: take_path_points(context, take, take_file))
        if pts:
            m = take.matrix_world
            world = [tuple(m @ Vector(p)) for p in pts]
            batches.append((PATH_COLOUR, [q for a, b in zip(world, world[1:]) for q in (a, b)]))
    return batches


def _draw():
    import gpu
    from gpu_extras.batch import batch_for_shader

    lines = batches(bpy.context)
    if not lines:
        return
    shader = gpu.shader.from_builtin('UNIFORM_COLOR')
    gpu.state.blend_set('ALPHA')
    gpu.state.line_width_set(2.0)
    for colour, coords in lines:
        if coords:
            shader.uniform_float("color", colour)
            batch_for_shader(shader, 'LINES', {"pos": coords}).draw(shader)
    gpu.state.blend_set('NONE')


def register():
    if not bpy.app.background and _state["handle"] is None:
        _state["handle"] = bpy.types.SpaceView3D.draw_handler_add(_draw, (), 'WINDOW', 'POST_VIEW')


def unregister():
    if _state["handle"] is not None:
        bpy.types.SpaceView3D.draw_handler_remove(_state["handle"], 'WINDOW')
        _state["handle"] = None
