"""Library merging and a library's frames as a Database (native/library:
library_merge.h, library_database.h), on synthetic libraries: a merge keeps
every pose and index it promises (checked with NumPy forward kinematics), a
replaced patch drops only its own frames, bad pairs change nothing, and the
Database reads exactly as the BVH text this hand-over used to be written as
(the text writer below is the oracle)."""
from __future__ import annotations

import json

import numpy as np
import pytest

import motionpatch
from motionpatch import _core, props
from library_fixtures import make_small_library

#: Root (static, above the pelvis) -> Hips (pelvis: three limbs of depth 3) -> legs and spine.
NAMES = ["Root", "Hips", "LThigh", "LShin", "LFoot", "RThigh", "RShin", "RFoot", "Spine", "Chest", "Head"]
PARENTS = [-1, 0, 1, 2, 3, 1, 5, 6, 1, 8, 9]


def quat_matrix(q):
    w, x, y, z = np.moveaxis(np.asarray(q, float), -1, 0)
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1)], -2)


def body_library(hips_offset, frames=8, seed=0, name="prop", fps=30.0) -> motionpatch.Library:
    """A valid library on the 11-joint body whose pelvis rest offset is
    `hips_offset`, with one prop patch playing every frame."""
    rng = np.random.default_rng(seed)
    offsets = rng.normal(0, 0.2, (len(NAMES), 3))
    offsets[1] = hips_offset
    rot = rng.normal(size=(frames, len(NAMES), 4)).astype(np.float32)
    rot /= np.linalg.norm(rot, axis=-1, keepdims=True)
    root = rng.normal(0, 0.3, (frames, 3)).astype(np.float32)
    entries = np.zeros(1, motionpatch.PORTAL_DTYPE)
    entries["side"], entries["face"], entries["pose_frame"] = 4, 0, 0
    exits = np.zeros(1, motionpatch.PORTAL_DTYPE)
    exits["side"], exits["face"], exits["pose_frame"], exits["partner"] = 4, 1, frames - 1, -1
    conns = np.zeros(1, motionpatch.CONNECTION_DTYPE)
    conns["sample_count"] = frames
    samples = np.zeros(frames, motionpatch.SAMPLE_DTYPE)
    samples["frame"] = np.arange(frames)
    samples["x"] = np.linspace(0.0, 1.0, frames)
    patch = motionpatch.Patch(name, kind="prop", motion_type="box", size=(1.0, 1.0, 0.5), open_sides=0,
                              entries=entries, exits=exits, connections=conns, samples=samples)
    return motionpatch.Library.from_arrays(NAMES, PARENTS, offsets, fps, rot, root, [patch],
                                           json.dumps({"built": name}), [f"{name}.bvh"])


def pelvis_pose(lib, frames=slice(None)):
    """Pelvis position and rotation in the pelvis ground frame: joint 0's
    root offset and rotation, then the Root -> Hips rest offset."""
    m = lib.motion
    r0 = quat_matrix(np.asarray(m.rotations)[frames, 0])
    pos = np.asarray(m.root_offsets, float)[frames] + r0 @ np.asarray(m.skeleton.offsets)[1]
    return pos, r0 @ quat_matrix(np.asarray(m.rotations)[frames, 1])


def test_merge_appends_frames_and_keeps_every_pelvis_pose():
    tiles, added = body_library([0.0, 0.9, 0.0], 6, seed=1, name="tiles"), body_library([0.01, 0.95, -0.02], 8, seed=2)
    tiles.motion.skeleton = _core.make_skeleton(NAMES, PARENTS, np.asarray(tiles.motion.skeleton.offsets),
                                                np.full((len(NAMES), 3), 0.05))  # End Sites the merge must keep
    merged = props.merge_into(tiles, added)
    assert [p.name for p in merged.patches] == ["tiles", "prop"]
    assert merged.motion.frame_count == 14
    np.testing.assert_array_equal(merged.motion.rotations[6:], added.motion.rotations)
    np.testing.assert_array_equal(merged.motion.root_offsets[:6], tiles.motion.root_offsets)
    np.testing.assert_array_equal(merged.patch(1).samples["frame"], np.arange(6, 14))
    assert merged.patch(1).entries["pose_frame"][0] == 6 and merged.patch(1).exits["pose_frame"][0] == 13
    np.testing.assert_array_equal(merged.motion.skeleton.end_sites, tiles.motion.skeleton.end_sites)
    np.testing.assert_array_equal(merged.motion.skeleton.offsets, tiles.motion.skeleton.offsets)
    # The added frames play on the library's rest chain: the pelvis stays where it was.
    pos, rot = pelvis_pose(merged, slice(6, None))
    pos0, rot0 = pelvis_pose(added)
    np.testing.assert_allclose(pos, pos0, atol=2e-6)
    np.testing.assert_allclose(rot, rot0, atol=1e-12)
    assert np.abs(np.asarray(merged.motion.root_offsets[6:]) - added.motion.root_offsets).max() > 1e-3
    assert merged.motion.sources == ["tiles.bvh", "prop.bvh"]
    assert merged.build_info == json.dumps({"library": tiles.build_info, "added": added.build_info})


def test_merge_replaces_a_same_named_patch_and_drops_only_its_frames():
    tiles = body_library([0.0, 0.9, 0.0], 6, seed=1, name="tiles")
    first = props.merge_into(tiles, body_library([0.0, 0.9, 0.0], 8, seed=2))
    again = body_library([0.0, 0.9, 0.0], 5, seed=3)
    merged = props.merge_into(first, again)
    assert [p.name for p in merged.patches] == ["tiles", "prop"]
    assert merged.motion.frame_count == 6 + 5  # the first build's 8 frames are gone
    np.testing.assert_array_equal(merged.motion.rotations[:6], tiles.motion.rotations)
    np.testing.assert_array_equal(merged.motion.rotations[6:], again.motion.rotations)
    np.testing.assert_array_equal(merged.patch(0).samples, tiles.patch(0).samples)
    np.testing.assert_array_equal(merged.patch(1).samples["frame"], np.arange(6, 11))
    merged.validate()


def test_merge_into_nothing_is_the_added_library():
    added = body_library([0.0, 0.9, 0.0])
    for existing in (None, motionpatch.Library()):
        out = props.merge_into(existing, added)
        assert out.to_bytes() == added.to_bytes()


@pytest.mark.parametrize("what, make", [
    ("another skeleton", lambda: make_small_library()),
    ("frame rates differ", lambda: body_library([0.0, 0.9, 0.0], fps=25.0)),
])
def test_merge_of_another_character_raises_and_changes_nothing(what, make):
    tiles = body_library([0.0, 0.9, 0.0], 6, seed=1, name="tiles")
    before = tiles.to_bytes()
    with pytest.raises(motionpatch.MotionPatchError, match=what):
        props.merge_into(tiles, make())
    assert tiles.to_bytes() == before


def test_merged_build_info_is_json_of_both_whatever_they_hold():
    tiles, added = body_library([0.0, 0.9, 0.0], name="tiles"), body_library([0.0, 0.9, 0.0], seed=4)
    tiles.build_info = 'quote " backslash \\ tab \t newline \n bell \x07 umlaut \u00fc emoji \U0001F600'
    merged = props.merge_into(tiles, added)
    assert merged.build_info == json.dumps({"library": tiles.build_info, "added": added.build_info})


# --------------------------------------------------------------------------- library -> Database

def bvh_text_oracle(library, frames=None) -> motionpatch.Database:
    """The hand-over as it was made before it moved into the core: the
    library's frames written as BVH text (Z X Y Euler angles) and parsed."""
    c = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
    m = library.motion
    sk = m.skeleton
    names, parents = list(m.joint_names), [int(p) for p in m.parents]
    offsets, ends = np.asarray(sk.offsets, float), np.asarray(sk.end_sites, float)
    children = {j: [k for k in range(len(names)) if parents[k] == j] for j in range(-1, len(names))}
    lines = ["HIERARCHY"]

    def joint(j, depth):
        pad = "  " * depth
        o = offsets[j]
        lines.extend([f"{pad}{'ROOT' if parents[j] < 0 else 'JOINT'} {names[j]}", f"{pad}{{",
                      f"{pad}  OFFSET {o[0]:.9g} {o[1]:.9g} {o[2]:.9g}",
                      f"{pad}  CHANNELS {'6 Xposition Yposition Zposition' if parents[j] < 0 else '3'} "
                      "Zrotation Xrotation Yrotation"])
        for k in children[j]:
            joint(k, depth + 1)
        if not children[j]:
            e = ends[j] if np.all(np.isfinite(ends[j])) else np.array([0.0, 0.05, 0.0])
            lines.extend([f"{pad}  End Site", f"{pad}  {{", f"{pad}    OFFSET {e[0]:.9g} {e[1]:.9g} {e[2]:.9g}",
                          f"{pad}  }}"])
        lines.append(f"{pad}}}")

    joint(0, 0)
    pick = slice(None) if frames is None else np.asarray(frames, np.int64)
    rot = quat_matrix(np.asarray(m.rotations, float)[pick])
    rot[:, 0] = c.T @ rot[:, 0]
    eul = np.degrees(np.stack([np.arctan2(-rot[..., 0, 1], rot[..., 1, 1]),
                               np.arcsin(np.clip(rot[..., 2, 1], -1.0, 1.0)),
                               np.arctan2(-rot[..., 2, 0], rot[..., 2, 2])], -1))
    values = np.concatenate([np.asarray(m.root_offsets, float)[pick] @ c, eul.reshape(len(eul), -1)], axis=1)
    lines += ["MOTION", f"Frames: {len(values)}", f"Frame Time: {1.0 / m.fps:.9g}"]
    lines += [" ".join(f"{v:.6f}" for v in row) for row in values]
    return _core.parse_bvh("\n".join(lines) + "\n", "<library>", 1.0, "replace")


def assert_databases_equal(a, b):
    assert a.joint_names == b.joint_names and list(a.parents) == list(b.parents)
    assert a.skeleton.channels == b.skeleton.channels and a.fps == b.fps and a.takes == b.takes
    np.testing.assert_array_equal(a.skeleton.offsets, b.skeleton.offsets)
    np.testing.assert_array_equal(a.skeleton.end_sites, b.skeleton.end_sites)
    np.testing.assert_array_equal(a.local_rotations, b.local_rotations)
    np.testing.assert_array_equal(a.local_translations, b.local_translations)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_library_database_is_exactly_its_bvh_text(seed):
    lib = body_library([0.013, 0.9123456789, -0.0021], 40, seed=seed)
    ends = np.full((len(NAMES), 3), np.nan)
    ends[4] = [0.0, -0.0312345678901, 0.1]  # one leaf with an End Site, the others without
    lib.motion.skeleton = _core.make_skeleton(NAMES, PARENTS, np.asarray(lib.motion.skeleton.offsets), ends)
    lib.motion.fps = 29.97
    assert_databases_equal(props.library_database(lib), bvh_text_oracle(lib))
    picked = [5, 0, 39, 5]
    assert_databases_equal(props.library_database(lib, frames=picked), bvh_text_oracle(lib, picked))


def test_library_database_plays_the_library_pose():
    lib = body_library([0.0, 0.9, 0.0], 10, seed=5)
    db = props.library_database(lib)
    # Joint 0 in Blender axes is the library's root pose (world = pelvis ground frame here).
    np.testing.assert_allclose(db.world_positions(True)[:, 0], lib.motion.root_offsets, atol=2e-6)
    q = np.asarray(db.local_rotations)[:, 1:]
    r = np.asarray(lib.motion.rotations, float)[:, 1:]
    np.testing.assert_allclose(np.abs(np.sum(q * r, axis=-1)), 1.0, atol=1e-6)


def test_library_database_bad_frames_and_out_of_order_skeletons():
    lib = body_library([0.0, 0.9, 0.0], 4)
    with pytest.raises(motionpatch.MotionPatchError, match="frame 4 is out of range"):
        props.library_database(lib, frames=[0, 4])
    # Joints parents-first but not in nesting order (LThigh's chain after the spine): the rest pose.
    names = ["Root", "Hips", "Spine", "LThigh", "Chest"]
    out_of_order = motionpatch.Library.from_arrays(names, [-1, 0, 1, 1, 2], np.eye(5, 3), 30.0,
                                                   np.tile([1, 0, 0, 0], (3, 5, 1)).astype(np.float32),
                                                   np.zeros((3, 3), np.float32))
    db = props.library_database(out_of_order)
    assert db.frame_count == 1 and db.takes == [("<rest>", 0, 1)]
