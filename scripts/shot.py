#!/usr/bin/env python3
"""The main job, headless: mocap -> patch library -> tile layout -> crowd
bake -> saved .blend -> a Cycles (CPU) still, all through the add-on's
operators, exactly as an artist would click them.

    python scripts/shot.py --out DIR            # the bpy wheel (pip install bpy==4.5.*)
    blender -b --factory-startup --python-exit-code 1 --python scripts/shot.py -- --out DIR

Props (issue #7): a climbing box (CMU playground 001_14) and a hurdle (SFU
hop over an obstacle) are imported as prop takes, their patch boxes suggested
from the motion, built into the same library (retargeted onto the walking
character), and placed on the floor as meshes linked to their patches; the
crowd climbs and hops over them. `--no-props` leaves them out.

Characters (issue #13): a character set of the library's rig (Crowd panel >
Add Library Rig) and the 31-joint rig of a CMU take, each skinned with the
generated body (Add Generated Body), weights 2 : 1; the body's material
reads each character's `mp_variation` (seven clothing colours). After the
bake the job checks the crowd shows both skeletons and several colours.

Running lane and walking styles (issue #15): Bandai 'normal' run takes
(Mocap list type Run) make a run lane tile and the walk<->run transitions
in the same library (Build Library), painted as a lane at the front of the
floor (`--no-run-lane` leaves it out); the 'feminine' and 'masculine' walk
and turn takes make style tiles and the Walking styles rows mix them (those
styles walk round the props, the normal walk uses them; `--no-styles`
leaves them out). The embedded sample holds both, gzip-compressed; what a
mocap folder cannot feed is left out and said in the log. Per style the
log gives the crowd's gait (pelvis ground speed, step length; characters
posed again in a replay, runners left out) beside the source takes', and
the job fails when the styles' gaits do not differ.

Mocap: the full set ($MOTIONPATCH_MOCAP, else ../shared/mocap beside the
repository) when present, else the repository's embedded sample
(data/sample/: the walk, style and run tiles and both props from fewer takes); the output
says which. `--check-data` only reports that choice (no bpy, no motionpatch
needed) and exits 2 with what to do when neither exists.

Writes DIR/shot.blend, DIR/shot.mpl (the library, next to the .blend) and
DIR/shot.png, each whole: a failed run leaves no partial .blend or .png.
Exits non-zero on any failure. The motionpatch package must be importable
(installed, or PYTHONPATH=build-dev/<name>/pkg).
"""
from __future__ import annotations

import argparse
import importlib.util
import os
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
FOLDERS = ("walk", "walk-turn-left", "walk-turn-right")


def parse(argv):
    if "--" in argv:  # blender -b --python shot.py -- args
        argv = argv[argv.index("--") + 1:]
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, help="output folder (required unless --check-data)")
    ap.add_argument("--check-data", action="store_true",
                    help="say which mocap the shot would use and stop (exit 2 when none is found)")
    ap.add_argument("--takes", type=int, default=20,
                    help="Bandai dataset-2 takes per folder and style (walk, turn left, turn right; also "
                         "the run takes) [>= 1]; at most what the mocap has (the embedded sample has 15 "
                         "'normal', 22 'feminine', 14 'masculine' and 10 runs)")
    ap.add_argument("--library", type=Path, help="use this library instead of building one")
    ap.add_argument("--grid", type=int, nargs=2, default=(18, 18), metavar=("X", "Y"), help="cells")
    ap.add_argument("--characters", type=int, default=300,
                    help="crowd size (above the Crowd panel's 'Hero up to' the motion is stored once)")
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--seconds", type=float, default=20.0,
                    help="simulated time [s] (crowds of the default size first reach the props after 10-15 s)")
    ap.add_argument("--frame", type=int, default=0,
                    help="frame to render (0 = the last, or the one with the most characters on the running lane)")
    ap.add_argument("--resolution", type=int, nargs=2, default=(800, 450), metavar=("W", "H"))
    ap.add_argument("--samples", type=int, default=16, help="Cycles samples")
    ap.add_argument("--no-props", dest="props", action="store_false", help="no props on the floor")
    ap.add_argument("--no-run-lane", dest="run_lane", action="store_false",
                    help="no running lane (it needs Bandai 'normal' run takes)")
    ap.add_argument("--lane-share", type=float, default=0.2,
                    help="share of the crowd that starts on the running lane's run cells (Crowd panel > Start on "
                         "tile type 'run', Share) [0..1; default 0.2]; the others wander from anywhere")
    ap.add_argument("--no-styles", dest="styles", action="store_false",
                    help="only the 'normal' walking style (the 'feminine' and 'masculine' styles walk round "
                         "the props, which the normal walk uses)")
    args = ap.parse_args(argv)
    if args.out is None and not args.check_data:
        ap.error("--out is required")
    if args.takes < 1:
        ap.error("--takes must be >= 1")
    if not 0.0 <= args.lane_share <= 1.0:
        ap.error(f"--lane-share must be from 0 to 1, not {args.lane_share}")
    return args


def load_mocap_paths():
    """python/motionpatch/mocap_paths.py by file: stdlib only, so the choice
    can be made before motionpatch is built or bpy installed."""
    path = REPO / "python" / "motionpatch" / "mocap_paths.py"
    spec = importlib.util.spec_from_file_location("motionpatch_mocap_paths", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def choose_mocap():
    """(folder, "full"|"sample", text for the log), or SystemExit(2) with what to do."""
    paths = load_mocap_paths()
    found = paths.choose_mocap(REPO)
    if found is None:
        print(f"shot: {paths.missing_mocap_message(REPO)}", file=sys.stderr, flush=True)
        raise SystemExit(2)
    folder, kind = found
    if kind == "full":
        return folder, kind, f"full mocap set at {folder}"
    full = paths.shared_mocap_dir(REPO)
    return folder, kind, (f"embedded sample at {folder} (no full set at {full}; set {paths.MOCAP_ENV} "
                          "or run scripts/get_mocap for the full shot)")


def load_addon():
    """The add-on from this repository as package `motion_patches` (its id)
    unless Blender already has it (installed extension or legacy add-on)."""
    import bpy
    if "motion_patches" in bpy.types.Scene.bl_rna.properties:
        return None
    spec = importlib.util.spec_from_file_location(
        "motion_patches", REPO / "blender_addon" / "__init__.py",
        submodule_search_locations=[str(REPO / "blender_addon")])
    module = importlib.util.module_from_spec(spec)
    sys.modules["motion_patches"] = module
    spec.loader.exec_module(module)
    module.register()
    return module


def step(name, t0=[time.perf_counter()]):
    now = time.perf_counter()
    print(f"[shot] {now - t0[0]:7.1f}s  {name}", flush=True)


def run(bpy, op, **kwargs):
    result = op(**kwargs)
    if result != {'FINISHED'}:
        raise RuntimeError(f"{op.idname_py()} returned {result}")


#: Issue #15: the walking styles besides 'normal' and the run lane's takes
#: (Bandai dataset-2 folder 'run', style 'normal'), used when the mocap has them.
STYLES = ("feminine", "masculine")
RUN_FOLDER = "run"


def takes_of(folder, style):
    """Bandai takes of `style` in `folder`, plain (.bvh) or gzip (.bvh.gz), by name."""
    from motionpatch import take_files
    return take_files(folder, f"*_{style}_*.bvh")


def take_file(mocap, take):
    """A take by its relative path `x.bvh` (or `x.bvh.gz`, as the embedded sample stores it)."""
    from motionpatch import take_path
    return take_path(mocap, take)


def style_files(mocap, takes):
    """Walk and turn takes of each of STYLES ([] for a style the mocap lacks)."""
    base = mocap / "bandai_namco" / "dataset-2"
    found = {}
    for style in STYLES:
        per = [takes_of(base / f, style)[:takes] for f in FOLDERS]
        if all(per):
            found[style] = [p for group in per for p in group]
    return found


def run_files(mocap, takes):
    return takes_of(mocap / "bandai_namco" / "dataset-2" / RUN_FOLDER, "normal")[:takes]


def say_missing_locomotion(args, mocap, styles, runs):
    """Log, never silently, a running lane or walking styles the mocap cannot feed."""
    base = mocap / "bandai_namco" / "dataset-2"
    if args.run_lane and not runs:
        step(f"running lane left out: no Bandai 'normal' run takes in {base / RUN_FOLDER} "
             "(the embedded sample and the full mocap set have them)")
    for style in STYLES if args.styles else ():
        if style not in styles:
            step(f"walking style '{style}' left out: no '{style}' walk and turn takes in each of "
                 f"{', '.join(FOLDERS)} under {base} (the embedded sample and the full mocap set have them)")


def source_counts(settings) -> dict:
    """{'walk': n, 'walk-feminine': n, 'run': n, ...}: the Mocap list's takes per tile they build."""
    counts = {}
    for src in settings.sources:
        kind = "run" if src.motion_type == 'RUN' else "walk"
        key = f"{kind}-{src.style}" if src.style else kind
        counts[key] = counts.get(key, 0) + 1
    return counts


def mocap_files(mocap, takes):
    base = mocap / "bandai_namco" / "dataset-2"
    files = []
    for folder in FOLDERS:
        found = takes_of(base / folder, "normal")[:takes]
        if not found:
            raise RuntimeError(f"no Bandai Namco dataset-2 'normal' takes in {base / folder} "
                               "(the walk tile needs walk, walk-turn-left and walk-turn-right takes)")
        files += found
    return files


# Prop takes: (patch name, kind, take in the shared mocap, metres per file unit,
# where the prop stands as (x, y) in cell units of a 6 x 6 block, yaw [rad]).
# The block (these props and the grass of paint_cells) sits in the middle of
# the grid (block_offset), where most of the crowd passes.
# Places where the connect step finds bridges both ways (`motionpatch check
# LIB --layout L --random-walk N` lists bridges and uses per prop).
PROPS = (
    ("climb_box", "box", "cmu_iclone_dragonforged/001_14.bvh", 0.01, (2.5, 3.5), 0.5),
    ("hurdle", "obstacle", "sfu_motionviewer/HopOverObstacle001.bvh", 0.0254, (2.5, 1.5), 0.7),
)


def import_prop_takes(bpy, scene, mocap):
    """Prop takes imported as motion sources (kept out of the render), each
    with the patch box the add-on suggests from its motion."""
    s = scene.motion_patches
    coll = bpy.data.collections.new("Prop sources")
    scene.collection.children.link(coll)
    layer = bpy.context.view_layer.layer_collection.children[coll.name]
    bpy.context.view_layer.active_layer_collection = layer
    boxes = []
    for name, kind, take, unit, _, _ in PROPS:
        path = take_file(mocap, take)
        if not path.is_file():
            raise RuntimeError(f"prop take {path} is missing (--no-props leaves the props out)")
        s.import_scale = unit
        run(bpy, bpy.ops.motion_patches.import_bvh, filepath=str(path))
        armature = s.sources[-1].armature
        for o in bpy.context.selected_objects:
            o.select_set(False)
        armature.select_set(True)
        bpy.context.view_layer.objects.active = armature
        run(bpy, bpy.ops.motion_patches.box_suggest, kind=kind)
        box = bpy.context.view_layer.objects.active
        box.motion_patches_box.patch_name = name
        boxes.append(box)
    layer.exclude = True
    coll.hide_render = True
    bpy.context.view_layer.active_layer_collection = bpy.context.view_layer.layer_collection
    return boxes


def place_props(bpy, scene, library_path, grid_ob):
    """A mesh per prop, the size of the prop's solid in its patch, placed on
    the floor and linked to the patch (Props panel > Link to Patch)."""
    import motionpatch
    lib = motionpatch.load_library(library_path)
    size = grid_ob["motion_patches_grid"]["size"]
    origin = grid_ob.matrix_world.translation
    material = bpy.data.materials.new("Prop wood")
    material.diffuse_color = (0.45, 0.3, 0.18, 1.0)
    material.use_nodes = True
    material.node_tree.nodes["Principled BSDF"].inputs["Base Color"].default_value = (0.45, 0.3, 0.18, 1.0)
    placed = []
    di, dj = block_offset(grid_ob["motion_patches_grid"]["width"], grid_ob["motion_patches_grid"]["height"])
    for name, _, _, _, (ci, cj), yaw in PROPS:
        ci, cj = ci + di, cj + dj
        patch = next(p for p in lib.patches if p.name == name)
        lo, hi = patch.solid[:3], patch.solid[3:]
        half = [patch.size[0] / 2, patch.size[1] / 2]
        x0, y0, x1, y1 = lo[0] - half[0], lo[1] - half[1], hi[0] - half[0], hi[1] - half[1]
        verts = [(x, y, z) for z in (lo[2], hi[2]) for y in (y0, y1) for x in (x0, x1)]
        faces = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
        mesh = bpy.data.meshes.new(f"Prop {name}")
        mesh.from_pydata(verts, [], faces)
        mesh.materials.append(material)
        ob = bpy.data.objects.new(f"Prop {name}", mesh)
        scene.collection.objects.link(ob)
        ob.location = (origin.x + ci * size, origin.y + cj * size, 0.0)
        ob.rotation_euler = (0.0, 0.0, yaw)
        for o in bpy.context.selected_objects:
            o.select_set(False)
        ob.select_set(True)
        bpy.context.view_layer.objects.active = ob
        run(bpy, bpy.ops.motion_patches.link_prop, patch=name)
        placed.append(ob)
    return placed


# The character set (issue #13): the library's own rig and a second skeleton
# of other proportions (CMU's 31 joints, retargeted at bake time), each with
# the generated body skinned to it; (take for the rig or None = the library
# rig, weight, body girth: the second is broader, so the two read apart in
# the still). Characters get one by weight, deterministic from the seed.
CHARACTERS = ((None, 2.0, 1.0), ("cmu_motionbuilder_fairmotion/01_01.bvh", 1.0, 1.4))


def character_rig(bpy, scene, mocap, take, girth):
    """The Crowd panel's Add Library Rig, or a take's rig imported as an
    artist would bring in a character (off the Mocap list, animation
    cleared: its rest pose is the character), then Add Generated Body."""
    s = scene.motion_patches
    if take is None:
        run(bpy, bpy.ops.motion_patches.library_rig)
        rig = bpy.context.view_layer.objects.active
    else:
        path = take_file(mocap, take)
        if not path.is_file():
            raise RuntimeError(f"character take {path} is missing (the character set's second skeleton)")
        run(bpy, bpy.ops.motion_patches.import_bvh, filepath=str(path))
        rig = s.sources[-1].armature
        s.active_source = len(s.sources) - 1
        run(bpy, bpy.ops.motion_patches.source_remove)  # a character, not a motion source
        action = rig.animation_data.action if rig.animation_data else None
        rig.animation_data_clear()
        if action is not None and action.users == 0:
            bpy.data.actions.remove(action)
        for o in bpy.context.selected_objects:
            o.select_set(False)
        rig.select_set(True)
        bpy.context.view_layer.objects.active = rig
    run(bpy, bpy.ops.motion_patches.add_body, girth=girth)
    return rig


def make_character_set(bpy, scene, mocap):
    """Character set rows (Crowd panel > Add to Character Set) of CHARACTERS,
    in a 'Characters' collection kept out of the render."""
    s = scene.motion_patches
    coll = bpy.data.collections.new("Characters")
    scene.collection.children.link(coll)
    coll.hide_render = True
    view = bpy.context.view_layer
    view.active_layer_collection = view.layer_collection.children[coll.name]
    rigs = []
    for take, weight, girth in CHARACTERS:
        rig = character_rig(bpy, scene, mocap, take, girth)
        run(bpy, bpy.ops.motion_patches.character_set_add)
        s.character_set[-1].weight = weight
        rigs.append(rig)
    view.active_layer_collection = view.layer_collection
    return rigs


def baked_crowd(bpy, scene):
    """(library, Crowd) of the crowd the bake played, made again as the Bake
    Crowd operator makes it (deterministic: the same seed plays the same)."""
    from motion_patches import engine, layout_grid, prop_instances
    s = scene.motion_patches
    library = engine.api().load_library(bpy.path.abspath(s.library_path))
    w, h, _, origin, kinds = layout_grid.read_grid(s.grid_object)
    layout = engine.layout_from_cells(w, h, kinds, origin, layout_grid.read_tiles(s.grid_object))
    layout = prop_instances.with_props(layout, prop_instances.instances(scene, library))
    return library, engine.make_crowd(library, layout, s)


def check_variety(chars) -> dict:
    """{'skeletons': {bone count: characters}, 'colours': distinct clothing
    colours} of the baked characters; RuntimeError when the crowd shows fewer
    than two skeletons or colours (the character set or the variation failed)."""
    skeletons, colours = {}, set()
    for ob in chars:
        n = len(ob.data.bones)
        skeletons[n] = skeletons.get(n, 0) + 1
        if "mp_variation" not in ob:
            raise RuntimeError(f"baked character {ob.name} has no mp_variation (the colour variation)")
        colours.add(tuple(round(c, 4) for c in ob.color[:3]))
    if len(skeletons) < 2 or len(colours) < 2:
        raise RuntimeError(f"the crowd shows {len(skeletons)} skeleton(s) and {len(colours)} colour(s); "
                           "the character set should give two skeletons and the variation several colours")
    return {"skeletons": skeletons, "colours": len(colours)}


def variety_text(v) -> str:
    sk = ", ".join(f"{count} on the {bones}-bone rig" for bones, count in sorted(v["skeletons"].items()))
    return f"{sk}; {v['colours']} clothing colours"


#: Characters per walking style posed in the replay for the gait statistics.
GAIT_CHARACTERS = 16


def gait_rows(styles, count=GAIT_CHARACTERS) -> list:
    """The first `count` characters of each style (indices, sorted)."""
    import numpy as np
    return sorted(int(k) for i in np.unique(styles) for k in np.flatnonzero(styles == i)[:count])


def replay_crowd(bpy, scene, lane):
    """The baked crowd stepped again, once, for what the job reports: a dict
    with "stats" (the crowd's statistics: uses per prop, characters per
    style), "runners" (characters on the running lane's run cells at some
    frame; 0 without a lane), "busiest" (the scene frame with the most of them
    on it), "style_moves" ({style: cell changes its characters made}),
    "gait" ({style: gait_stats.summary of the GAIT_CHARACTERS first
    characters of the style that never ran on the lane}) and "library"."""
    import numpy as np
    from motionpatch import gait_stats
    library, crowd = baked_crowd(bpy, scene)
    n = scene.motion_patches.characters
    ran = np.zeros(n, bool)
    moves = np.zeros(n, np.int64)
    best = (0, scene.frame_end)
    cells = crowd.character_cells()
    styles = crowd.character_styles()
    posed = gait_rows(styles)
    joints = gait_stats.foot_joints(library.motion.skeleton)
    tracks = [[] for _ in joints]
    for t in range(int(round(scene.motion_patches.duration * library.motion.fps))):
        result = crowd.step(1, poses_for=posed)
        for track, j in zip(tracks, joints):
            track.append(result.joint_positions(j))
        now_cells = crowd.character_cells()
        moves += np.any(now_cells != cells, axis=1)
        cells = now_cells
        if lane:
            row, first, last = lane
            now = (cells[:, 1] == row) & (cells[:, 0] > first) & (cells[:, 0] < last)
            ran |= now
            best = max(best, (int(now.sum()), scene.frame_start + t + 1))
    pelvis, left, right = (np.concatenate(track, axis=1) for track in tracks)
    names = crowd.style_names or ["default"]
    leg = gait_stats.leg_length(library.motion.skeleton)
    gait = {name: gait_stats.result_gait(pelvis, left, right, library.motion.fps, leg,
                                         [r for r, k in enumerate(posed) if styles[k] == i and not ran[k]])
            for i, name in enumerate(names)}
    style_moves = {name: int(moves[styles == i].sum()) for i, name in enumerate(crowd.style_names)}
    return {"stats": crowd.stats, "runners": int(ran.sum()), "busiest": min(best[1], scene.frame_end),
            "style_moves": style_moves, "gait": gait, "library": library}


def source_gait(library, style_takes) -> dict:
    """{style: gait_stats.summary} of each style's source takes (units guessed, as the build reads them)."""
    import motionpatch
    from motionpatch import gait_stats
    return {style: gait_stats.takes_gait([db for db, _ in motionpatch.read_takes([str(f) for f in files])])
            for style, files in style_takes.items()}


def gait_text(g) -> str:
    return f"{g['speed']:.3f} m/s, step {g['step']:.3f} m ({g['steps']} steps)"


#: Styles whose output speeds and step lengths all lie within this share of
#: each other do not look mixed.
GAIT_SAME = 0.01


def gait_lines(out, source) -> list:
    """Lines for the log: per style the output's gait (walking characters
    posed in the replay) and its source takes', and whether each
    statistic orders the styles as the source does. RuntimeError when the
    styles' output gaits do not differ (the crowd would not look mixed)."""
    lines = [f"gait of style '{style}': crowd {gait_text(out[style])}; source takes {gait_text(source[style])}"
             for style in source]
    for stat, what in (("speed", "pelvis speed"), ("step", "step length")):
        order_out = sorted(source, key=lambda st: out[st][stat])
        order_src = sorted(source, key=lambda st: source[st][stat])
        lines.append(f"{what} order: crowd {' < '.join(order_out)}; source {' < '.join(order_src)}"
                     + ("" if order_out == order_src else " (differs)"))
    missing = [st for st in source if not (out[st]["steps"] and out[st]["speed"] > 0)]
    if missing:
        raise RuntimeError(f"no walking steps of style(s) {', '.join(missing)} in the replay's posed characters")
    spread = {stat: max(out[st][stat] for st in source) / min(out[st][stat] for st in source) - 1
              for stat in ("speed", "step")}
    if not any(value > GAIT_SAME for value in spread.values()):
        raise RuntimeError(f"the walking styles' gaits do not differ in the crowd (spread {spread}); "
                           "the mix would not show")
    return lines


def check_styles(replay, styles_asked) -> list:
    """Lines for the log, one per walking style; RuntimeError when a style the
    job asked for has no character or its characters never change cell (the
    shot would not show it)."""
    lines = []
    counts = replay["stats"].get("styles", {})
    for style in styles_asked:
        chars, moved = counts.get(style, 0), replay["style_moves"].get(style, 0)
        if chars == 0 or moved == 0:
            raise RuntimeError(f"walking style '{style}': {chars} characters, {moved} cell changes; the crowd does "
                               "not play it (check the style tile and the Walking styles rows)")
        lines.append(f"{style}: {chars} characters, {moved} cell changes")
    return lines


def drop_mocap_sources(bpy, scene) -> int:
    """Remove the imported takes' rigs and actions (the shot renders the crowd,
    which plays the library; the Mocap panel keeps each take's file, so the
    library can be rebuilt from the files). Returns the rigs removed."""
    s = scene.motion_patches
    rigs = [x.armature for x in s.sources if x.armature is not None]
    actions = {ob.animation_data.action for ob in rigs if ob.animation_data and ob.animation_data.action}
    datas = {ob.data for ob in rigs}
    for ob in rigs:
        bpy.data.objects.remove(ob)
    for idb, where in [(a, bpy.data.actions) for a in actions] + [(d, bpy.data.armatures) for d in datas]:
        if idb.users == 0:
            where.remove(idb)
    for name in ("Mocap sources", "Prop sources"):
        coll = bpy.data.collections.get(name)
        if coll is not None and not coll.objects and not coll.children:
            bpy.data.collections.remove(coll)
    return len(rigs)


def block_offset(width, height):
    """Whole cells from the grid's corner to the 6 x 6 block of props and grass
    (whole cells keep every cell's surroundings, so the same bridges)."""
    return max(0, width // 2 - 3), max(0, height // 2 - 3)


def paint_cells(grid_ob, width, height):
    """Some grass (forbidden) and a hole (empty) so the layout matters."""
    from motion_patches import layout_grid
    di, dj = block_offset(width, height)
    forbidden = [(1 + di, 1 + dj), (4 + di, 4 + dj), (4 + di, 1 + dj)] if width >= 6 and height >= 6 else [(0, 0)]
    empty = [(width - 1, 0)] if width >= 4 else []
    faces = layout_grid.face_indices(grid_ob)
    layout_grid.paint(grid_ob, [faces[c] for c in forbidden if c in faces], "forbidden")
    layout_grid.paint(grid_ob, [faces[c] for c in empty if c in faces], "empty")


def paint_run_lane(grid_ob, width, height):
    """A running lane (Layout panel > Paint Tile Type): row 1 from cell 2 to
    width - 3 painted 'run' with a 'walk>run' transition at each end (turned
    at bake time to fit the walk cells beside it), grass along both sides
    (the lane's tiles have portals only at its ends). (row, first, last) or
    None when the grid is too small to keep it clear of the prop block."""
    from motion_patches import layout_grid
    if width < 10 or height < 12:  # rows 0-2 clear of the prop block (block_offset)
        step("running lane left out: the grid needs at least 10 x 12 cells for it")
        return None
    faces = layout_grid.face_indices(grid_ob)
    row, first, last = 1, 2, width - 3
    layout_grid.paint_tile(grid_ob, [faces[(first, row)], faces[(last, row)]], "walk>run")
    layout_grid.paint_tile(grid_ob, [faces[(i, row)] for i in range(first + 1, last)], "run")
    layout_grid.paint(grid_ob, [faces[(i, j)] for i in range(first, last + 1) for j in (row - 1, row + 1)],
                      "forbidden")
    return row, first, last


def stage_scene(bpy, scene, grid_ob, args):
    """Camera, sun, sky and Cycles settings to see the whole crowd."""
    from mathutils import Vector
    info = grid_ob["motion_patches_grid"]
    w, h, size = info["width"] * info["size"], info["height"] * info["size"], info["size"]
    centre = grid_ob.matrix_world.translation + Vector((w / 2, h / 2, 0.0))
    del size
    cam_data = bpy.data.cameras.new("Shot Camera")
    cam_data.lens = 32
    cam = bpy.data.objects.new("Shot Camera", cam_data)
    scene.collection.objects.link(cam)
    extent = max(w, h)
    cam.location = centre + Vector((0.25 * extent, -1.2 * extent, 0.95 * extent))
    direction = (centre + Vector((0, 0, 0.4))) - cam.location
    cam.rotation_euler = direction.to_track_quat('-Z', 'Y').to_euler()
    scene.camera = cam
    sun_data = bpy.data.lights.new("Sun", 'SUN')
    sun_data.energy = 2.5
    sun_data.angle = 0.08
    sun = bpy.data.objects.new("Sun", sun_data)
    sun.rotation_euler = (0.75, 0.2, 0.9)
    scene.collection.objects.link(sun)
    world = bpy.data.worlds.new("Shot Sky")
    world.use_nodes = True
    bg = world.node_tree.nodes.get("Background")
    bg.inputs["Color"].default_value = (0.55, 0.65, 0.8, 1.0)
    bg.inputs["Strength"].default_value = 0.6
    scene.world = world
    scene.render.engine = 'CYCLES'
    scene.cycles.device = 'CPU'
    scene.cycles.samples = args.samples
    scene.cycles.use_denoising = False
    scene.cycles.max_bounces = 4
    scene.render.resolution_x, scene.render.resolution_y = args.resolution
    scene.render.resolution_percentage = 100
    scene.render.image_settings.file_format = 'PNG'
    scene.render.film_transparent = False


class WholeOutputs:
    """Every output is written under a temporary name in the output folder
    and renamed into place only when the whole shot succeeded; a failure
    removes the temporary files, so no partial .blend or .png is left.
    The temporary .blend is in the same folder, so '//' paths mean DIR."""

    def __init__(self, out: Path):
        self.out = out
        self.pending = {}  # final path -> temporary path

    def temp(self, name: str) -> Path:
        final = self.out / name
        tmp = self.out / f".{final.stem}.partial-{os.getpid()}{final.suffix}"
        self.pending[final] = tmp
        return tmp

    def commit(self):
        for final, tmp in self.pending.items():
            if not tmp.is_file() or tmp.stat().st_size == 0:
                raise RuntimeError(f"{final.name} was not written")
        for final, tmp in self.pending.items():
            os.replace(tmp, final)
        self.pending.clear()

    def discard(self):
        for tmp in self.pending.values():
            for leftover in (tmp, tmp.with_name(tmp.name + "1")):  # and a .blend1 backup
                leftover.unlink(missing_ok=True)
        self.pending.clear()


def main(argv):
    args = parse(argv)
    mocap, kind, where = choose_mocap()
    if args.check_data:
        print(f"shot: would use the {where}", flush=True)
        return
    out = args.out.resolve()
    out.mkdir(parents=True, exist_ok=True)
    outputs = WholeOutputs(out)
    try:
        shoot(args, mocap, where, outputs)
        outputs.commit()
    finally:
        outputs.discard()
    step(f"wrote {out / 'shot.blend'}, {out / 'shot.png'}")


def shoot(args, mocap, where, outputs):
    import bpy
    step("start")
    step(f"mocap: {where}")
    module = load_addon()
    bpy.ops.wm.read_factory_settings(use_empty=True)
    # The .blend is saved twice (first so '//' paths mean DIR): no .blend1 backup beside it.
    bpy.context.preferences.filepaths.save_version = 0
    scene = bpy.context.scene
    s = scene.motion_patches
    blend = outputs.temp("shot.blend")
    bpy.ops.wm.save_as_mainfile(filepath=str(blend))  # '//' now means DIR
    scene = bpy.context.scene
    s = scene.motion_patches

    # Mocap panel: import the takes (armatures kept out of the shot).
    files = mocap_files(mocap, args.takes)
    styles = style_files(mocap, args.takes) if args.styles else {}
    runs = run_files(mocap, args.takes) if args.run_lane else []
    say_missing_locomotion(args, mocap, styles, runs)
    normal_files = list(files)
    files += [f for group in styles.values() for f in group] + runs
    sources = bpy.data.collections.new("Mocap sources")
    scene.collection.children.link(sources)
    bpy.context.view_layer.active_layer_collection = bpy.context.view_layer.layer_collection.children[sources.name]
    s.import_scale = 0.01
    s.rotate_mode = 'QUATERNION'
    run(bpy, bpy.ops.motion_patches.import_bvh, directory=str(files[0].parent.parent),
        files=[{"name": str(f.relative_to(files[0].parent.parent))} for f in files])
    bpy.context.view_layer.layer_collection.children[sources.name].exclude = True
    sources.hide_render = True
    bpy.context.view_layer.active_layer_collection = bpy.context.view_layer.layer_collection
    step(f"imported {len(s.sources)} takes ({sum(x.frame_count for x in s.sources)} frames): "
         + ", ".join(f"{k} {n}" for k, n in source_counts(s).items()))

    # Props panel: prop takes with their suggested patch boxes.
    if args.props:
        boxes = import_prop_takes(bpy, scene, mocap)
        step(f"prop takes imported, boxes suggested: {', '.join(b.name for b in boxes)}")

    # Patches panel: build the tile library next to the .blend (from the
    # walk/turn sources) and the prop patches (from the patch boxes) into the
    # same file.
    s.unit_scale = 0.01
    s.tile_size = 1.6
    if args.library:
        s.library_path = str(args.library.resolve())
    else:
        s.library_path = "//shot.mpl"
        run(bpy, bpy.ops.motion_patches.build)
    step(f"library: {s.summary or s.library_path}")
    if args.props:
        step(f"prop patches: {scene.motion_patches_props.summary}")

    # Layout panel: a grid with some grass and a hole.
    s.grid_width, s.grid_height = args.grid
    run(bpy, bpy.ops.motion_patches.grid_create)
    paint_cells(s.grid_object, *args.grid)
    lane = paint_run_lane(s.grid_object, *args.grid) if runs else None
    step("layout painted" + (f"; running lane: row {lane[0]}, cells {lane[1]}-{lane[2]} "
                             "(walk>run at both ends)" if lane else ""))
    if args.props:
        placed = place_props(bpy, scene, bpy.path.abspath(s.library_path), s.grid_object)
        step(f"props placed and linked: {', '.join(o.name for o in placed)}")

    # Crowd panel: the character set, then simulate and bake.
    make_character_set(bpy, scene, mocap)
    step("character set: " + ", ".join(f"{r.armature.name} ({len(r.armature.data.bones)} bones) x {r.weight:g}"
                                        for r in s.character_set))
    s.characters, s.seed, s.duration = args.characters, args.seed, args.seconds
    if styles:  # Walking styles rows: the default walk twice as often as each other style
        for _ in range(1 + len(styles)):
            run(bpy, bpy.ops.motion_patches.style_weight_add)
        for row in s.style_weights:
            row.weight = 2.0 if row.style == "default" else 1.0
        step("walking styles: " + ", ".join(f"{r.style} x {r.weight:g}" for r in s.style_weights))
    if lane:  # Crowd panel > Start on tile type: a share of the crowd starts on the lane's run cells
        s.start_tile_type, s.start_share = "run", args.lane_share
        step(f"start on tile type 'run': share {s.start_share:g} of the crowd")
    s.behaviour = 'wander'
    run(bpy, bpy.ops.motion_patches.bake_crowd)
    chars = [o for o in bpy.data.objects if o.type == 'ARMATURE' and o.get("motion_patches_generated")]
    if len(chars) != args.characters:
        raise RuntimeError(f"{len(chars)} characters baked, expected {args.characters}")
    step(f"baked {len(chars)} characters, frames {scene.frame_start}-{scene.frame_end}")
    step("variety: " + variety_text(check_variety(chars)))
    replay = replay_crowd(bpy, scene, lane)
    if args.props:
        step("prop uses: " + ", ".join(f"{p['name']} {p['uses']}" for p in replay["stats"]["props"]))
    asked = [r.style for r in s.style_weights if r.weight > 0]
    for line in check_styles(replay, asked):
        step(f"walking style {line}")
    if styles:
        for line in gait_lines(replay["gait"], source_gait(replay["library"], {"default": normal_files, **styles})):
            step(line)

    frame = args.frame or scene.frame_end
    if lane:
        step(f"running lane: {replay['runners']} of {len(chars)} characters ran on it ({s.start_share:g} of the "
             "crowd started on it; wandering characters also enter it at its two ends)")
        if replay["runners"] == 0:
            raise RuntimeError(f"no character ran on the running lane (start share {s.start_share:g}); "
                               "the shot would not show it: raise --lane-share or check the run tile")
        if not args.frame:
            frame = replay["busiest"]
            step(f"rendering frame {frame}, when most of them are on the lane")
    stage_scene(bpy, scene, s.grid_object, args)
    scene.frame_set(frame)
    dropped = drop_mocap_sources(bpy, scene)
    step(f"mocap sources left out of the shot: {dropped} rigs and their actions (the takes stay listed by file)")
    bpy.ops.wm.save_as_mainfile(filepath=str(blend), compress=True)
    step(f"saved shot.blend ({blend.stat().st_size / 1e6:.1f} MB)")
    png = outputs.temp("shot.png")
    scene.render.use_file_extension = False
    scene.render.filepath = str(png)
    bpy.ops.render.render(write_still=True)
    if not png.is_file() or png.stat().st_size == 0:
        raise RuntimeError("render wrote no image")
    step("rendered")
    if module is not None:
        module.unregister()  # the bpy wheel hangs at exit with add-ons still registered


def in_bpy_wheel() -> bool:
    """Running on the bpy module (not a Blender executable), already imported."""
    bpy = sys.modules.get("bpy")
    return bpy is not None and not bpy.app.binary_path


if __name__ == "__main__":
    code = 0
    try:
        main(sys.argv[1:])
    except SystemExit as e:
        code = e.code if isinstance(e.code, int) else (0 if e.code is None else 1)
    except BaseException:
        if "bpy" in sys.modules and not in_bpy_wheel():
            raise  # blender --python-exit-code 1 turns it into the exit code
        import traceback
        traceback.print_exc()
        code = 1
    if in_bpy_wheel():
        # The bpy wheel can hang in its exit handlers (after errors, or with
        # add-ons registered): flush and leave directly with the code.
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    sys.exit(code)
