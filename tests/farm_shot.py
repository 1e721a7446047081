"""A tiny baked crowd shot for the farm-job tests (run in a fresh process:
bpy keeps one scene per process). Usage: farm_shot.py OUT.blend FRAMES

Bakes a 3-character crowd of the synthetic library through the add-on
(bake.bake_crowd, the generated body), adds a camera and a sun, sets Cycles
on the CPU at 48 x 32 pixels, 2 samples, a fixed seed, PNG output, frames
1..FRAMES, and saves. The add-on is unregistered before saving: the .blend
must render without it."""
import os
import sys
import tempfile
from pathlib import Path

TESTS = Path(__file__).resolve().parent
sys.path.insert(0, str(TESTS))

import bpy  # noqa: E402

import motionpatch as mp  # noqa: E402
from crowd_fixtures import synthetic_library  # noqa: E402


def main(out: str, frames: int) -> None:
    root = tempfile.mkdtemp(prefix="mp_addon_path_")
    os.symlink(TESTS.parent / "blender_addon", os.path.join(root, "motion_patches"))
    sys.path.insert(0, root)
    import motion_patches
    from motion_patches import bake as bake_mod, body_mesh
    motion_patches.register()
    bpy.ops.wm.read_factory_settings(use_empty=True)
    context = bpy.context
    lib = synthetic_library()
    result = mp.Crowd(lib, mp.Layout.grid(3, 3, "walkable"), characters=3, seed=2).simulate(frames / 30.0)
    motion = bake_mod.CrowdMotion(result.rotations, result.root_positions, result.fps, list(result.joint_names))
    sk = lib.motion.skeleton
    rig = bake_mod.rig_from_skeleton(context, result.joint_names, result.parents, sk.offsets)
    bake_mod.bake_crowd(context, motion, rig, bake_mod.BakeOptions(), body=body_mesh.build_body_mesh(rig))
    scene = context.scene
    cam = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
    cam.location, cam.rotation_euler = (2.4, -4.5, 3.5), (1.0, 0.0, 0.35)
    sun = bpy.data.objects.new("Sun", bpy.data.lights.new("Sun", 'SUN'))
    for ob in (cam, sun):
        scene.collection.objects.link(ob)
    scene.camera = cam
    scene.render.engine = 'CYCLES'
    scene.cycles.device = 'CPU'
    scene.cycles.samples, scene.cycles.seed, scene.cycles.use_denoising = 2, 7, False
    scene.render.resolution_x, scene.render.resolution_y, scene.render.resolution_percentage = 48, 32, 100
    scene.render.image_settings.file_format = 'PNG'
    scene.render.threads_mode, scene.render.threads = 'FIXED', 1
    scene.frame_start, scene.frame_end = 1, frames
    motion_patches.unregister()
    bpy.ops.wm.save_as_mainfile(filepath=out)


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]))
