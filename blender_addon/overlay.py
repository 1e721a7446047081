"""Optional viewport overlay: the tile grid's cell borders (coloured by
type), the library tile's entries/exits and its connection paths, drawn with
the `gpu` module. Nothing is drawn (or even registered) in background mode.
"""
from __future__ import annotations

import bpy

_handle = {"draw": None, "cache_key": None, "batches": None}

COLOURS = {"walkable": (0.9, 0.9, 0.9, 0.6), "forbidden": (0.2, 0.9, 0.2, 0.8), "empty": (0.3, 0.3, 0.3, 0.3)}


def _library_lines(settings, origin, w, h, size):
    """Connection paths and portals of the library's first tile, repeated in
    every walkable cell (as the crowd plays them)."""
    from . import engine
    import os
    path = engine.library_abspath(settings)
    if not os.path.isfile(path):
        return [], []
    try:
        lib = engine.api().load_library(path)
        tile = lib.patch(0)
        smp = tile.samples
        samples = list(zip(smp["x"].tolist(), smp["y"].tolist()))
        conns = list(zip(tile.connections["first_sample"].tolist(), tile.connections["sample_count"].tolist()))
        portals = [(float(p["x"]), float(p["y"])) for arr in (tile.entries, tile.exits) for p in arr]
    except Exception:
        return [], []
    paths, marks = [], []
    for first, count in conns[:200]:
        pts = samples[first:first + count]
        for a, b in zip(pts, pts[1:]):
            paths.append((a, b))
    d = size * 0.03
    for x, y in portals:
        marks += [((x - d, y), (x + d, y)), ((x, y - d), (x, y + d))]
    return paths, marks


def _draw():
    import gpu
    from gpu_extras.batch import batch_for_shader
    from . import layout_grid
    scene = bpy.context.scene
    settings = getattr(scene, "motion_patches", None)
    if settings is None or not settings.show_overlay or not layout_grid.is_grid(settings.grid_object):
        return
    w, h, size, (x0, y0), kinds = layout_grid.read_grid(settings.grid_object)
    shader = gpu.shader.from_builtin('UNIFORM_COLOR')
    gpu.state.blend_set('ALPHA')
    gpu.state.line_width_set(2.0)
    z = 0.01
    by_kind = {}
    for j in range(h):
        for i in range(w):
            ax, ay = x0 + i * size, y0 + j * size
            c = [(ax, ay, z), (ax + size, ay, z), (ax + size, ay + size, z), (ax, ay + size, z)]
            by_kind.setdefault(kinds[j * w + i], []).extend([c[0], c[1], c[1], c[2], c[2], c[3], c[3], c[0]])
    for kind, coords in by_kind.items():
        shader.uniform_float("color", COLOURS.get(kind, (1, 1, 1, 1)))
        batch_for_shader(shader, 'LINES', {"pos": coords}).draw(shader)
    key = (settings.library_path, w, h, size)
    if _handle["cache_key"] != key:
        _handle["cache_key"] = key
        _handle["batches"] = _library_lines(settings, (x0, y0), w, h, size)
    paths, marks = _handle["batches"]
    for lines, colour in ((paths, (0.2, 0.6, 1.0, 0.5)), (marks, (1.0, 0.4, 0.1, 0.9))):
        coords = []
        for j in range(h):
            for i in range(w):
                if kinds[j * w + i] != "walkable":
                    continue
                ox, oy = x0 + i * size, y0 + j * size
                for (ax, ay), (bx, by) in lines:
                    coords += [(ox + ax, oy + ay, z), (ox + bx, oy + by, z)]
        if coords:
            shader.uniform_float("color", colour)
            batch_for_shader(shader, 'LINES', {"pos": coords}).draw(shader)
    gpu.state.blend_set('NONE')


def sync(settings):
    """Add or remove the draw handler to follow the toggle."""
    if bpy.app.background:
        return
    want = bool(settings.show_overlay)
    if want and _handle["draw"] is None:
        _handle["draw"] = bpy.types.SpaceView3D.draw_handler_add(_draw, (), 'WINDOW', 'POST_VIEW')
    elif not want and _handle["draw"] is not None:
        remove()
    _handle["cache_key"] = None


def remove():
    if _handle["draw"] is not None:
        bpy.types.SpaceView3D.draw_handler_remove(_handle["draw"], 'WINDOW')
        _handle["draw"] = None


def register():
    pass


def unregister():
    remove()
