"""The add-on's door to the motionpatch package (imported lazily, inside
operators, so registering the add-on never loads the native module).

Holds no bpy state of its own: functions take plain values or the scene
settings and return motionpatch objects.
"""
from __future__ import annotations

import bpy


def api():
    """The motionpatch package; a missing native build fails loudly here."""
    import motionpatch
    return motionpatch


def used_sources(settings, motion_types=('WALK', 'TURN')):
    return [s for s in settings.sources if s.use and s.motion_type in motion_types]


def source_paths(settings, motion_types=('WALK', 'TURN')):
    """Files of the used locomotion sources (the tile builder reads them itself)."""
    sources = used_sources(settings, motion_types)
    if not sources:
        raise ValueError("no motion sources: import Walk/Turn BVH takes in the Mocap panel first")
    return [bpy.path.abspath(s.filepath) for s in sources]


def library_abspath(settings) -> str:
    path = settings.library_path or "//motion_patches.mpl"
    if path.startswith("//") and not bpy.data.filepath:
        # Unsaved file: '//' has no folder; use the working directory.
        import os
        return os.path.abspath(path[2:])
    return bpy.path.abspath(path)


def library_summary(library) -> str:
    """'N entries, M connections, complete kinds k/16' of the first tile, for the panel."""
    if not library.patch_count:
        return "empty library"
    t = api().tile_summary(library)
    complete = len(t["complete_kinds"])
    total = complete + len(t["incomplete_kinds"])
    return (f"{t['entries']} entries, {t['exits']} exits, {t['connections']} connections, "
            f"complete tile kinds {complete}/{total}")


def build_tile(paths, size, unit_scale, progress=None):
    """The same call as `motionpatch build-tile FILES --scale S --size D`."""
    return api().build_tile(paths, size=size, scale=unit_scale, name="walk", motion_type="walk",
                                progress=progress)


def layout_from_cells(width, height, cell_types, origin, tiles=None):
    """cell_types row by row (index j * width + i, j = 0 south); tiles: the
    same order, a tile type name per cell or None for the library's default."""
    rows = [list(cell_types[j * width:(j + 1) * width]) for j in range(height)]
    layout = api().Layout.grid(width, height, rows, origin=tuple(origin))
    for c, tile in enumerate(tiles or ()):
        if tile:
            layout.set_cell(c % width, c // width, cell_types[c], tile)
    return layout


def simulate(library, layout, settings, goal_cell=None):
    return make_crowd(library, layout, settings, goal_cell).simulate(settings.duration)


def style_weights(settings):
    """{style: weight} of the Crowd panel's Walking styles rows (None when there are none)."""
    rows = getattr(settings, "style_weights", ())
    return {r.style: float(r.weight) for r in rows} or None


def make_crowd(library, layout, settings, goal_cell=None):
    """The Crowd the Crowd panel's settings describe (not stepped yet)."""
    kwargs = dict(characters=settings.characters, seed=settings.seed,
                  avoidance_radius=settings.avoidance_radius, behaviour=settings.behaviour)
    if settings.behaviour == 'goal':
        if goal_cell is None:
            raise ValueError("behaviour 'goal' needs a goal object over a walkable cell")
        kwargs["goal"] = tuple(goal_cell)
    styles = style_weights(settings)
    if styles:
        kwargs["style_weights"] = styles
    if getattr(layout, "props", None):  # placed props: how they join the floor (Props panel)
        from . import prop_instances
        kwargs.update(prop_instances.crowd_options(settings.id_data))
    return api().Crowd(library, layout, **kwargs)
