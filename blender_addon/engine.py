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


def tile_groups(settings):
    """[(tile name, motion type, files)] of the used Walk/Turn/Run sources in
    build order: the walk tile of the sources without a style ('walk'), a
    walk tile per style ('walk-STYLE', docs/runtime.md "Styles"), then the
    run lane tiles ('run', 'run-STYLE')."""
    groups = {}
    for src in used_sources(settings, ('WALK', 'TURN', 'RUN')):
        kind = "run" if src.motion_type == 'RUN' else "walk"
        style = src.style.strip()
        groups.setdefault((kind, f"{kind}-{style}" if style else kind), []).append(bpy.path.abspath(src.filepath))
    order = sorted(groups, key=lambda key: (key[0] != "walk", key[1] != key[0], key[1]))
    return [(name, kind, groups[(kind, name)]) for kind, name in order]


def transition_pairs(groups):
    """[(walk tile, run tile)] to join: each walk tile to the run tile of its
    style, else to the default run tile (a style's world plays the transition
    between its own tiles)."""
    runs = [name for name, kind, _ in groups if kind == "run"]
    if not runs:
        return []
    pairs = []
    for name, kind, _ in groups:
        if kind == "walk":
            styled = "run" + name[len("walk"):]
            pairs.append((name, styled if styled in runs else ("run" if "run" in runs else runs[0])))
    return pairs


def build_tiles(groups, size, unit_scale, progress=None):
    """(library, [report lines]): the first group's tile built as
    `build_tile`, every other one added to it (`build-tile --name KIND
    [--style S]` into the library), then the walk<->run transitions
    (`build-transition LIB WALK RUN`). Run lanes are straight-only tiles."""
    mp = api()
    from motionpatch.tiles import build_tile_into
    from motionpatch.transitions import build_transition
    first_name, first_kind, first_paths = groups[0]
    if first_kind != "walk":
        raise ValueError("run takes need a walk tile to join: import Walk/Turn takes too")
    lib = mp.build_tile(first_paths, size=size, scale=unit_scale, name=first_name, motion_type=first_kind,
                        progress=progress)
    lines = [f"{first_name}: {len(first_paths)} takes"]
    for name, kind, paths in groups[1:]:
        merged, tile = build_tile_into(paths, lib, scale=unit_scale, name=name, motion_type=kind,
                                       progress=progress, allow_unusable=(kind == "run"))
        if merged is lib:  # a lane tile: no layout uses it alone, the transitions join it to the walk
            merged = lane_into(lib, tile, name)
        lib = merged
        lines.append(f"{name}: {len(paths)} takes")
    for walk, run in transition_pairs(groups):
        lib, _ = build_transition(lib, walk, run)
        lines.append(f"{walk}>{run}: transitions")
    return lib, lines


def lane_into(library, tile, name):
    """`library` with the straight-lane tile `tile` merged in (as the
    transition tests join a run lane); ValueError naming the tile when it
    has no complete straight lane either."""
    from motionpatch.props import merge_into
    from motionpatch.tile_report import kinds_problem
    if not api().tile_summary(tile)["complete_kinds"]:
        raise ValueError(f"tile '{name}': {kinds_problem(tile)}")
    merged = merge_into(library, tile)
    merged.validate()
    return merged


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


def segment_turn_options(settings):
    """Crowd keywords of the Crowd panel's Turns in segments setting (off, default, wide)."""
    from motionpatch.crowd import segment_turn_preset
    return segment_turn_preset(getattr(settings, "segment_turns", 'OFF').lower())


def start_cells(layout, settings):
    """spawn_cells for the Crowd panel's Start on tile type / Share (None
    when not asked); MotionPatchError naming a tile type no cell has."""
    from motionpatch.spawn_share import start_cells as cells
    tile_type = getattr(settings, "start_tile_type", "").strip()
    return cells(layout, tile_type, getattr(settings, "start_share", 0.0), settings.characters, settings.seed)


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
    kwargs.update(segment_turn_options(settings))
    starts = start_cells(layout, settings)
    if starts:
        kwargs["spawn_cells"] = starts
    if getattr(layout, "props", None):  # placed props: how they join the floor (Props panel)
        from . import prop_instances
        kwargs.update(prop_instances.crowd_options(settings.id_data))
    return api().Crowd(library, layout, **kwargs)
