#!/usr/bin/env python3
"""The main job, headless: mocap -> patch library -> tile layout -> crowd
bake -> saved .blend -> a Cycles (CPU) still, all through the add-on's
operators, exactly as an artist would click them.

    python scripts/shot.py --out DIR            # the bpy wheel (pip install bpy==4.5.*)
    blender -b --factory-startup --python-exit-code 1 --python scripts/shot.py -- --out DIR

Writes DIR/shot.blend, DIR/shot.mpl (the library, next to the .blend) and
DIR/shot.png. Exits non-zero on any failure. The motionpatch package must be
importable (installed, or PYTHONPATH=build-dev/<name>/pkg).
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
    ap.add_argument("--out", required=True, type=Path, help="output folder")
    ap.add_argument("--takes", type=int, default=20,
                    help="Bandai dataset-2 'normal' takes per folder (walk, turn left, turn right) [>= 1]")
    ap.add_argument("--library", type=Path, help="use this library instead of building one")
    ap.add_argument("--grid", type=int, nargs=2, default=(6, 6), metavar=("X", "Y"), help="cells")
    ap.add_argument("--characters", type=int, default=16)
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--seconds", type=float, default=6.0, help="simulated time [s]")
    ap.add_argument("--frame", type=int, default=0, help="frame to render (0 = the last)")
    ap.add_argument("--resolution", type=int, nargs=2, default=(800, 450), metavar=("W", "H"))
    ap.add_argument("--samples", type=int, default=16, help="Cycles samples")
    return ap.parse_args(argv)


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


def mocap_files(takes):
    import motionpatch
    base = motionpatch.shared_mocap_dir() / "bandai_namco" / "dataset-2"
    files = []
    for folder in FOLDERS:
        found = sorted((base / folder).glob("*_normal_*.bvh"))[:takes]
        if not found:
            raise RuntimeError(f"no Bandai Namco takes in {base / folder}")
        files += found
    return files


def paint_cells(grid_ob, width, height):
    """Some grass (forbidden) and a hole (empty) so the layout matters."""
    from motion_patches import layout_grid
    forbidden = [(1, 1), (4, 4), (4, 1)] if width >= 6 and height >= 6 else [(0, 0)]
    empty = [(width - 1, 0)] if width >= 4 else []
    faces = {}
    for poly in grid_ob.data.polygons:
        c = poly.center
        faces[(int(c.x // (grid_ob["motion_patches_grid"]["size"])),
               int(c.y // (grid_ob["motion_patches_grid"]["size"])))] = poly.index
    layout_grid.paint(grid_ob, [faces[c] for c in forbidden if c in faces], "forbidden")
    layout_grid.paint(grid_ob, [faces[c] for c in empty if c in faces], "empty")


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


def main(argv):
    args = parse(argv)
    out = args.out.resolve()
    out.mkdir(parents=True, exist_ok=True)
    import bpy
    step("start")
    module = load_addon()
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    s = scene.motion_patches
    blend = out / "shot.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(blend))  # '//' now means DIR
    scene = bpy.context.scene
    s = scene.motion_patches

    # Mocap panel: import the takes (armatures kept out of the shot).
    files = mocap_files(args.takes)
    mocap = bpy.data.collections.new("Mocap sources")
    scene.collection.children.link(mocap)
    bpy.context.view_layer.active_layer_collection = bpy.context.view_layer.layer_collection.children[mocap.name]
    s.import_scale = 0.01
    s.rotate_mode = 'QUATERNION'
    run(bpy, bpy.ops.motion_patches.import_bvh, directory=str(files[0].parent.parent),
        files=[{"name": str(f.relative_to(files[0].parent.parent))} for f in files])
    bpy.context.view_layer.layer_collection.children[mocap.name].exclude = True
    mocap.hide_render = True
    bpy.context.view_layer.active_layer_collection = bpy.context.view_layer.layer_collection
    step(f"imported {len(s.sources)} takes ({sum(x.frame_count for x in s.sources)} frames)")

    # Patches panel: build the tile library next to the .blend.
    s.unit_scale = 0.01
    s.tile_size = 1.6
    if args.library:
        s.library_path = str(args.library.resolve())
    else:
        s.library_path = "//shot.mpl"
        run(bpy, bpy.ops.motion_patches.build)
    step(f"library: {s.summary or s.library_path}")

    # Layout panel: a grid with some grass and a hole.
    s.grid_width, s.grid_height = args.grid
    run(bpy, bpy.ops.motion_patches.grid_create)
    paint_cells(s.grid_object, *args.grid)
    step("layout painted")

    # Crowd panel: simulate and bake.
    s.characters, s.seed, s.duration = args.characters, args.seed, args.seconds
    s.behaviour = 'wander'
    run(bpy, bpy.ops.motion_patches.bake_crowd)
    chars = [o for o in bpy.data.objects if o.type == 'ARMATURE' and o.get("motion_patches_generated")]
    if len(chars) != args.characters:
        raise RuntimeError(f"{len(chars)} characters baked, expected {args.characters}")
    step(f"baked {len(chars)} characters, frames {scene.frame_start}-{scene.frame_end}")

    stage_scene(bpy, scene, s.grid_object, args)
    scene.frame_set(args.frame or scene.frame_end)
    # Compressed: the imported mocap sources' actions dominate the file.
    bpy.ops.wm.save_as_mainfile(filepath=str(blend), compress=True)
    step(f"saved {blend} ({blend.stat().st_size / 1e6:.1f} MB)")
    scene.render.filepath = str(out / "shot.png")
    bpy.ops.render.render(write_still=True)
    png = out / "shot.png"
    if not png.is_file() or png.stat().st_size == 0:
        raise RuntimeError("render wrote no image")
    step(f"rendered {png}")
    if module is not None:
        module.unregister()  # the bpy wheel hangs at exit with add-ons still registered


if __name__ == "__main__":
    import bpy
    in_wheel = not bpy.app.binary_path  # the bpy module, not a Blender executable
    code = 0
    try:
        main(sys.argv[1:])
    except BaseException:
        if not in_wheel:
            raise  # blender --python-exit-code 1 turns it into the exit code
        import traceback
        traceback.print_exc()
        code = 1
    if in_wheel:
        # The bpy wheel can hang in its exit handlers (after errors, or with
        # add-ons registered): flush and leave directly with the code.
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
