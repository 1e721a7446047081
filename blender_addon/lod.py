"""Level of detail: far characters get a cheaper copy of the artist's meshes.

Two levels, chosen once per character for the whole shot from its closest
approach to the scene camera (joint 0's path against the camera's location
at every frame): within *LOD distance* the artist's meshes, beyond it a
decimated copy (*LOD ratio* of the faces, vertex groups kept, so the same
armature deforms it). The motion is the same at both levels (same rig,
same action and strips), and a character never changes level during the
shot, so nothing pops. Only the artist's meshes get a far copy: the
generated body is 8 vertices per bone, its deform costs next to nothing
(docs/addon.md measures it). Plain Blender data: nothing needs the add-on
to render it.
"""
from __future__ import annotations

import bpy
import numpy as np

from . import tags


def closest_approach(root_positions: np.ndarray, camera_positions: np.ndarray) -> np.ndarray:
    """(C, F, 3) joint 0 paths, (F, 3) camera locations -> (C,) the smallest
    distance of each character to the camera over the shot [m]."""
    d = np.asarray(root_positions, dtype=np.float64) - np.asarray(camera_positions, dtype=np.float64)[None]
    return np.sqrt(np.min(np.einsum("cfk,cfk->cf", d, d), axis=1))


def far_characters(scene, root_positions: np.ndarray, distance: float, frame_start: int) -> np.ndarray:
    """(C,) bool: characters that never come within `distance` of the scene
    camera (none without a camera or with distance 0: LOD off)."""
    C, F = np.asarray(root_positions).shape[:2]
    if distance <= 0 or scene.camera is None:
        return np.zeros(C, bool)
    return closest_approach(root_positions, camera_path(scene.camera, frame_start, F)) > distance


def camera_path(camera, frame_start: int, count: int) -> np.ndarray:
    """(count, 3) the camera's world location at frames frame_start.. : its
    location F-curves evaluated (no frame change, which would evaluate the
    whole scene), placed by its parent as it stands now."""
    loc = np.tile(np.array(camera.location, dtype=np.float64), (count, 1))
    frames = frame_start + np.arange(count)
    for fc in _fcurves(camera):
        if fc.data_path == "location" and 0 <= fc.array_index < 3:
            loc[:, fc.array_index] = [fc.evaluate(float(f)) for f in frames]
    if camera.parent is None:
        return loc
    m = np.array(camera.parent.matrix_world @ camera.matrix_parent_inverse)
    return loc @ m[:3, :3].T + m[:3, 3]


def _fcurves(ob):
    ad = ob.animation_data
    if ad is None or ad.action is None:
        return []
    slot = getattr(ad, "action_slot", None)
    if slot is None:
        return list(getattr(ad.action, "fcurves", []))
    return [fc for layer in ad.action.layers for strip in layer.strips
            for fc in (strip.channelbag(slot).fcurves if strip.channelbag(slot) else [])]


def far_mesh(context, mesh, ratio: float):
    """A tagged decimated copy of `mesh` (Decimate collapse at `ratio` of the
    faces; vertex groups and their weights kept)."""
    tmp = bpy.data.objects.new("MP LOD tmp", mesh)
    context.scene.collection.objects.link(tmp)
    try:
        mod = tmp.modifiers.new("Decimate", 'DECIMATE')
        mod.ratio = ratio
        depsgraph = context.evaluated_depsgraph_get()
        depsgraph.update()  # the temporary object is new to the depsgraph
        far = bpy.data.meshes.new_from_object(tmp.evaluated_get(depsgraph), preserve_all_data_layers=True,
                                              depsgraph=depsgraph)
    finally:
        bpy.data.objects.remove(tmp)
    if len(far.vertices) == 0 and len(mesh.vertices):
        bpy.data.meshes.remove(far)
        raise RuntimeError(f"the decimated copy of mesh '{mesh.name}' came out empty: raise the LOD ratio")
    far.name = mesh.name + " far"
    tags.tag(far)
    return far


class FarLevel:
    """Which characters of a bake are far (`mask`, by position in the bake)
    and the far copy of each of the artist's meshes (`meshes`: user mesh
    object name -> decimated mesh). instanced: the far characters get no
    armature (far_instances.py: the shared bake's instanced far level), with
    a pose every `pose_step` library frames (far_poses.pose_table)."""

    def __init__(self, mask, meshes: dict, instanced: bool = False, pose_step: int = 1):
        self.mask = np.asarray(mask, dtype=bool)
        self.meshes = dict(meshes)
        self.instanced = bool(instanced)
        self.pose_step = max(1, int(pose_step))

    def for_character(self, i: int):
        """The mesh substitutions of the bake's i-th character (None: near)."""
        return self.meshes if self.mask[i] else None

    def skips(self, i: int) -> bool:
        """Whether the bake's i-th character is left to the instanced far level."""
        return self.instanced and bool(self.mask[i])


def own_far_meshes(new, lod) -> None:
    """The bake's NewCrowd owns the far copies (made before it started)."""
    for mesh in (lod.meshes.values() if lod is not None else ()):
        new.add_fresh(mesh)
