#!/usr/bin/env python3
"""Benchmark of the crowd bake (bpy wheel): hero keys per character (the
old bake) vs the shared bake (library motion once, NLA strips), on a real
crowd of the walk tile, body mesh on. One table, no asserts; every case
runs in its own process so its peak memory is its own.

    PYTHONPATH=build-dev/<name>/pkg python scripts/bench_bake.py --library walk.mpl [--cycles] \\
        [--cases hero:200:10 shared:200:10 shared:1000:10 shared:1000:60 mixed:1000:60 shared:10000:20] \
        [--breakdown]

Columns: simulate (crowd.simulate with played frames), bake (the add-on's
bake after simulation; wall clock, and the process's CPU seconds, which a
loaded machine disturbs less), peak RSS of the process, frame change (mean
scene.frame_set over 5 frames: NLA + armature + mesh deform), .blend size
saved uncompressed, keys written (own / shared action). shared-far rows add
the far level's stored poses and its joint error against the runtime (with
its correction shapes, far_correction, and with library frames alone), and
the run ends with shared / shared-far ratios. mixed rows: a scene camera
that sees about 5 % of the crowd near (full rig), the rest far by the
panel's automatic LOD. --breakdown: the .blend's bytes by DNA struct
(blend_bytes.py) and the own keys by channel. Progress lines
(characters baked, seconds since the bake started) go to stderr, so a long
case shows where it is.
Without --library a tile is built from 20 Bandai normal walk/turn takes per
folder (about a minute).
"""
from __future__ import annotations

import motionpatch

import argparse
import json
import math
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / "scripts"))
import blend_bytes  # noqa: E402

#: Share of the crowd the mixed case's camera sees near (full rig).
MIXED_NEAR = 0.05
DEFAULT_CASES = ("hero:200:10", "shared:200:10", "shared:1000:10", "shared:1000:60", "mixed:1000:60",
                 "shared:10000:20")


def addon():
    tmp = tempfile.mkdtemp(prefix="mp_addon_")
    os.symlink(REPO / "blender_addon", Path(tmp) / "motion_patches")
    sys.path.insert(0, tmp)
    import motion_patches
    import motion_patches.bake  # noqa: F401  (work modules load lazily)
    import motion_patches.bake_shared  # noqa: F401
    import motion_patches.body_mesh  # noqa: F401
    import motion_patches.far_auto  # noqa: F401
    import motion_patches.far_poses  # noqa: F401
    import motion_patches.far_correction  # noqa: F401
    import motion_patches.far_instances  # noqa: F401
    import motion_patches.lod  # noqa: F401
    import motion_patches.armature  # noqa: F401
    motion_patches.register()
    return motion_patches


def build_library(out: Path) -> None:
    import motionpatch
    base = motionpatch.mocap_dir_or_sample()[0] / "bandai_namco" / "dataset-2"
    files = [str(p) for folder in ("walk", "walk-turn-left", "walk-turn-right")
             for p in motionpatch.take_files(base / folder, "*_normal_*.bvh")[:20]]
    lib = motionpatch.build_tile(files, size=1.6, scale=0.01, name="walk", motion_type="walk")
    lib.save(str(out))


def run_case(library: str, kind: str, characters: int, seconds: float, tmp: Path, cycles: bool = False,
             breakdown: bool = False) -> dict:
    import bpy
    import numpy as np
    import motionpatch
    from motionpatch.crowd_playback import simulate_played
    mp_addon = addon()
    bake, bake_shared, body_mesh = mp_addon.bake, mp_addon.bake_shared, mp_addon.body_mesh
    lib = motionpatch.load_library(library)
    side = max(4, math.ceil(math.sqrt(characters)))  # about one character per cell
    crowd = motionpatch.Crowd(lib, motionpatch.Layout.grid(side, side, "walkable"), characters=characters, seed=1,
                              foot_lock=not kind.endswith("-unlocked"))
    t = time.perf_counter()
    result, played = simulate_played(crowd, seconds)
    t_sim = time.perf_counter() - t
    bpy.ops.wm.read_factory_settings(use_empty=True)
    ctx = bpy.context
    motion = bake.CrowdMotion(result.rotations, result.root_positions, result.fps, list(result.joint_names))
    rig = bake.rig_from_skeleton(ctx, result.joint_names, result.parents, result.offsets)
    body = body_mesh.build_body_mesh(rig)
    options = bake.BakeOptions(tolerance=1e-5)
    t, cpu = time.perf_counter(), time.process_time()
    if kind.startswith("hero"):
        stats = bake.bake_crowd(ctx, motion, rig, options, body=body)
    else:
        source = bake_shared.SharedSource(lib.motion.rotations, played, lib.motion.skeleton.pelvis)
        far = None
        if kind.startswith("shared-far"):  # every character in the instanced far level (shared-farN: pose step N)
            step = int(kind[len("shared-far"):] or 1)
            far = mp_addon.lod.FarLevel(np.ones(characters, bool), {}, instanced=True, pose_step=step)
        elif kind.startswith("mixed"):  # a camera that sees MIXED_NEAR of the crowd near, the panel's auto LOD
            far = mixed_far_level(mp_addon, ctx, np.asarray(result.root_positions), options.frame_start)
        steps = bake_shared.bake_shared_steps(ctx, motion, source, rig, options, body=body, lod=far)
        while True:
            try:
                done, total = next(steps)
            except StopIteration as end:
                stats = end.value
                break
            if done % max(1, total // 10) == 0:
                print(f"  {done}/{total} characters, {time.perf_counter() - t:.1f} s", file=sys.stderr, flush=True)
    t_bake, cpu_bake = time.perf_counter() - t, time.process_time() - cpu
    error = {}
    if kind.startswith("shared-far"):
        error = far_error(mp_addon, lib, result, played, rig, far.pose_step)
    if far is not None:
        error["near"] = int((~far.mask).sum())
    if breakdown:
        error["own_keys"] = own_key_breakdown(mp_addon, rig, list(result.joint_names), lib.motion.skeleton.pelvis)
    area = np.asarray(result.root_positions)[:, 0]  # where the crowd starts: what a render frames
    del result, motion, played
    frames = np.linspace(2, ctx.scene.frame_end - 1, 5).astype(int)
    ctx.scene.frame_set(1)
    t, cpu = time.perf_counter(), time.process_time()
    for f in frames:
        ctx.scene.frame_set(int(f))
    t_frame = (time.perf_counter() - t) / len(frames)
    cpu_frame = (time.process_time() - cpu) / len(frames)  # all threads' CPU: less disturbed by the load
    t_render = render_frame(ctx.scene, area, int(frames[2])) if cycles else None
    path = tmp / f"{kind}_{characters}_{seconds:g}.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path), compress=False)
    size = path.stat().st_size
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    if breakdown:
        error["bytes"] = dict(blend_bytes.breakdown(path)[0].most_common(8))
    path.unlink()
    mp_addon.unregister()
    return {"kind": kind, "characters": characters, "seconds": seconds, "simulate": t_sim, "bake": t_bake,
            "bake_cpu": cpu_bake, "peak": peak, "frame": t_frame, "frame_cpu": cpu_frame, "blend": size,
            "keys": stats.keys,
            "shared_keys": stats.shared_keys, "far_poses": stats.far_poses, "render": t_render, **error}


def mixed_far_level(mp_addon, ctx, roots, frame_start: int):
    """The far level of a shot whose camera sees about MIXED_NEAR of the
    crowd near: a perspective camera (the factory 50 mm lens, 1920 x 1080)
    on the crowd's diagonal, 1.7 m up, looking at its centre, moved out
    until that share of the characters comes within the panel's automatic
    LOD distance (far_auto: the instanced poses' error under a pixel) at
    some frame; far characters as instanced poses (Far level Auto on a
    large crowd). roots: (C, F, 3) joint 0 paths."""
    import numpy as np
    from mathutils import Vector
    far_auto, lod = mp_addon.far_auto, mp_addon.lod
    scene = ctx.scene
    cam = bpy_camera(scene)
    settings = scene.motion_patches
    choice = far_auto.far_kind(scene, settings, far_auto.lod_distance(scene, settings, len(roots)), len(roots), True)
    lo, hi = roots.reshape(-1, 3).min(axis=0), roots.reshape(-1, 3).max(axis=0)
    centre, out = (lo + hi) / 2, np.array([-1.0, -1.0, 0.0]) / math.sqrt(2.0)
    near_lo, near_hi = 0.0, choice.distance + float(np.linalg.norm(hi - lo))
    for _ in range(30):  # bisection on the camera's distance from the centre: the near share falls with it
        r = (near_lo + near_hi) / 2
        cam.location = tuple(centre + r * out + np.array([0.0, 0.0, 1.7]))
        share = (~lod.far_characters(scene, roots, choice.distance, frame_start)).mean()
        near_lo, near_hi = (r, near_hi) if share > MIXED_NEAR else (near_lo, r)
    cam.rotation_euler = (Vector(tuple(centre)) - cam.location).to_track_quat('-Z', 'Y').to_euler()
    mask = lod.far_characters(scene, roots, choice.distance, frame_start)
    print(f"  mixed: camera {np.linalg.norm(np.array(cam.location) - centre):.0f} m from the crowd's centre, "
          f"LOD distance {choice.distance:.0f} m ({choice.describe()}), {int((~mask).sum())} near",
          file=sys.stderr, flush=True)
    return lod.FarLevel(mask, {}, instanced=choice.far == far_auto.INSTANCED, pose_step=settings.lod_pose_step)


def bpy_camera(scene):
    """A perspective camera with the factory lens, made the scene camera."""
    import bpy
    cam = bpy.data.objects.new("Bench Camera", bpy.data.cameras.new("Bench Camera"))
    scene.collection.objects.link(cam)
    cam.data.clip_end = 5000.0
    scene.camera = cam
    return cam


def own_key_breakdown(mp_addon, rig, names, pelvis) -> dict:
    """Keys of the characters' own actions by what they carry (object root
    motion, joint 0, the rest of the root chain, body corrections), their
    F-curves, and the NLA strips, summed over the crowd from Blender's data."""
    import bpy
    bake_shared = mp_addon.bake_shared
    chain = bake_shared.root_chain(bake_shared.bone_parents(rig, names), pelvis)
    kind = {n: ("joint 0" if j == 0 else "root chain" if chain[j] else "body corrections")
            for j, n in enumerate(names)}
    keys, curves, strips = {}, {}, 0
    for ob in bpy.data.objects:
        ad = ob.animation_data
        if ob.type != 'ARMATURE' or ad is None or ad.action is None or not ob.get("motion_patches_generated"):
            continue
        strips += sum(len(t.strips) for t in ad.nla_tracks)
        for fc in mp_addon.lod._fcurves(ob):
            bone = fc.data_path.split('"')[1] if fc.data_path.startswith("pose.bones[") else None
            what = "object root motion" if bone is None else kind.get(bone, "other bones")
            if bone == names[0]:
                what += " location" if fc.data_path.endswith("location") else " rotation"
            keys[what] = keys.get(what, 0) + len(fc.keyframe_points)
            curves[what] = curves.get(what, 0) + 1
    return {"keys": keys, "curves": curves, "strips": strips}


def render_frame(scene, area, frame: int) -> float:
    """Seconds of one Cycles frame (CPU, 640 x 360, 4 samples) of the whole
    crowd from above: an orthographic camera over `area` (C, 3) and a sun."""
    import bpy
    import numpy as np
    lo, hi = area.min(axis=0), area.max(axis=0)
    cam = bpy.data.objects.new("Bench Camera", bpy.data.cameras.new("Bench Camera"))
    scene.collection.objects.link(cam)
    cam.location = ((lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, 200.0)
    cam.data.type, cam.data.ortho_scale, cam.data.clip_end = 'ORTHO', float(max(hi[:2] - lo[:2]) + 4.0), 1000.0
    scene.camera = cam
    sun = bpy.data.objects.new("Bench Sun", bpy.data.lights.new("Bench Sun", 'SUN'))
    scene.collection.objects.link(sun)
    r = scene.render
    r.engine, r.resolution_x, r.resolution_y, r.resolution_percentage = 'CYCLES', 640, 360, 100
    scene.cycles.samples, scene.cycles.device = 4, 'CPU'
    scene.frame_set(frame)
    t = time.perf_counter()
    bpy.ops.render.render()
    return time.perf_counter() - t


def far_error(mp_addon, lib, result, played, rig, step: int, characters: int = 100) -> dict:
    """The far level's joint error [cm] against the runtime's own forward
    kinematics, over the first `characters` (memory: all joints of all
    frames)."""
    import numpy as np
    far_poses = mp_addon.far_poses
    n = min(characters, len(played))
    names, parents, pelvis = list(result.joint_names), result.parents, lib.motion.skeleton.pelvis
    heads = mp_addon.armature.rest_heads(rig, names)
    anchor = far_poses.anchor_path(result.rotations, result.root_positions, parents, heads, pelvis)
    pose, position, heading, used = far_poses.pose_table(played, *anchor, step)
    lib_rot, lib_pos = far_poses.library_joints(np.asarray(lib.motion.rotations)[used], parents, heads, pelvis)
    # The bake's correction (the same fit over the whole crowd), shown for the first n.
    fix = mp_addon.far_correction.fit(result.rotations, np.arange(len(played)), pose, lib_rot, lib_pos, parents,
                                      heads, mp_addon.far_instances.rest_tails(rig, names), pelvis)
    fix.coefficients = fix.coefficients[:n]
    local = mp_addon.far_correction.corrected_joints(lib_pos, pose[:n], fix)
    shown = far_poses.instanced_joints(local.reshape(-1, *local.shape[2:]), np.arange(local.shape[0] * local.shape[1])
                                       .reshape(local.shape[:2]), position[:n], heading[:n])
    runtime = np.stack([result.joint_positions(j)[:n] for j in range(len(names))], axis=2)
    before = far_poses.pose_error(runtime, far_poses.instanced_joints(lib_pos, pose[:n], position[:n], heading[:n]))
    return {**far_poses.pose_error(runtime, shown), "shapes": len(fix.shapes),
            "p99_before_cm": before["p99_cm"], "max_before_cm": before["max_cm"]}


def child(argv) -> None:
    library, kind, characters, seconds, tmp, cycles, breakdown = argv
    row = run_case(library, kind, int(characters), float(seconds), Path(tmp), cycles == "1", breakdown == "1")
    print("ROW " + json.dumps(row), flush=True)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--library", type=Path, help="tile library (.mpl); default: built from Bandai takes")
    ap.add_argument("--cases", nargs="+", default=list(DEFAULT_CASES), metavar="KIND:CHARACTERS:SECONDS",
                    help="kind hero or shared; hero-unlocked / shared-unlocked: the crowd without foot locking; "
                         "shared-far: every character in the instanced far level (far_instances); shared-farN: "
                         "with pose step N; mixed: a scene camera that sees about 5 %% of the crowd near, the "
                         "rest far by the panel's auto LOD")
    ap.add_argument("--cycles", action="store_true",
                    help="also render one Cycles frame of each case (640 x 360, 4 samples, from above)")
    ap.add_argument("--breakdown", action="store_true",
                    help="also print where the .blend's bytes go (blend_bytes.py) and the own keys by channel")
    a = ap.parse_args(argv)
    tmp = Path(tempfile.mkdtemp(prefix="mp_bench_bake_"))
    library = a.library
    if library is None:
        library = tmp / "walk.mpl"
        build_library(library)
    rows = []
    for case in a.cases:
        kind, characters, seconds = case.split(":")
        r = subprocess.run([sys.executable, __file__, "--child", str(library), kind, characters, seconds, str(tmp),
                            "1" if a.cycles else "0", "1" if a.breakdown else "0"],
                           stdout=subprocess.PIPE, text=True)  # stderr (progress, errors) passes through
        line = next((x for x in r.stdout.splitlines() if x.startswith("ROW ")), None)
        if line is None:
            print(f"{case}: failed (exit {r.returncode}; its error is above)", file=sys.stderr)
            continue
        rows.append(json.loads(line[4:]))
        print_table(rows[-1:], header=len(rows) == 1)
    print_ratios(rows)


def print_table(rows, header=True):
    if header:
        print(f"{'bake':16s} {'chars':>6s} {'shot s':>6s} {'simulate s':>10s} {'bake s':>8s} {'cpu s':>7s} "
              f"{'peak GB':>8s} "
              f"{'frame s':>8s} {'.blend MB':>10s} {'keys own / shared':>22s}")
    for r in rows:
        own = r["keys"] - r["shared_keys"]
        cpu = r.get("bake_cpu", float("nan"))
        print(f"{r['kind']:16s} {r['characters']:6d} {r['seconds']:6g} {r['simulate']:10.1f} {r['bake']:8.1f} "
              f"{cpu:7.1f} "
              f"{r['peak'] / 1e9:8.2f} {r['frame']:8.3f} {r['blend'] / 1e6:10.1f} "
              f"{own:>12,d} / {r['shared_keys']:>8,d}", flush=True)
        print(f"  frame change CPU {r.get('frame_cpu', float('nan')):.3f} s (all threads)", flush=True)
        if r.get("render") is not None:
            print(f"  Cycles frame (640 x 360, 4 samples) {r['render']:.1f} s", flush=True)
        if r.get("near") is not None:
            print(f"  near (full rig): {r['near']} of {r['characters']}", flush=True)
        if r.get("own_keys"):
            b = r["own_keys"]
            per = r.get("near", r["characters"]) * r["seconds"] * 30.0
            print(f"  NLA strips {b['strips']:,d}; own keys (per armature character-frame at 30 fps) / curves:",
                  flush=True)
            for what, n in sorted(b["keys"].items(), key=lambda x: -x[1]):
                print(f"    {what:28s} {n:>12,d} ({n / per:.2f}) / {b['curves'][what]:,d}", flush=True)
        if r.get("bytes"):
            print("  .blend MB by struct: " + ", ".join(f"{k} {v / 1e6:.1f}" for k, v in r["bytes"].items()),
                  flush=True)
        if r.get("far_poses") and "p99_cm" in r:
            print(f"  far level: {r['far_poses']} poses, joint error vs the runtime p99 {r['p99_cm']:.1f} cm, "
                  f"max {r['max_cm']:.1f} cm (first 100 characters; {r.get('shapes', 0)} correction shapes; "
                  f"library frames alone p99 {r.get('p99_before_cm', float('nan')):.1f}, "
                  f"max {r.get('max_before_cm', float('nan')):.1f} cm)", flush=True)


def print_ratios(rows) -> None:
    """Shared bake / far level for each shot both ran."""
    for far in (r for r in rows if r["kind"].startswith("shared-far")):
        base = next((r for r in rows if r["kind"] == "shared" and r["characters"] == far["characters"]
                     and r["seconds"] == far["seconds"]), None)
        if base is not None:
            print(f"shared / far level, {far['characters']} x {far['seconds']:g} s: bake "
                  f"{base['bake'] / far['bake']:.1f}x, frame {base['frame'] / far['frame']:.1f}x, "
                  f".blend {base['blend'] / far['blend']:.1f}x", flush=True)


def run_then_exit(entry) -> None:
    """entry(), then leave with os._exit: the bpy wheel can hang in its exit
    handlers, and this way the exit code always arrives (1 on any error)."""
    code = 0
    try:
        entry()
    except SystemExit as e:  # argparse's --help and usage errors keep their code
        code = e.code if isinstance(e.code, int) else (0 if e.code is None else 1)
    except BaseException:
        import traceback
        traceback.print_exc()
        code = 1
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "--child":
        run_then_exit(lambda: child(sys.argv[2:]))
    else:
        run_then_exit(main)
