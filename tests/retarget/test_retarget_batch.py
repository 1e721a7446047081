"""Retargeting a crowd is independent of the batch it is retargeted in
(#17): the twists (knee/elbow flexion axes, body-forward twists) and the
bones that get curves are measured once in the library's motion (a
calibration), so character k's channels are the same whether it is
retargeted alone, in a group of 7 or with the whole crowd. Before, the
core measured the twists over the frames it was given: groups of 1 moved
limb bones by up to 0.1 rad on a Mixamo-style rig and 0.5 rad on a
captured skeleton with its own motion."""
from __future__ import annotations

import numpy as np
import pytest

import motionpatch as mp
from motionpatch import crowd_retarget, retargeting
from motionpatch.crowd import crowd_database
from crowd_fixtures import walk_tile_library  # noqa: F401  (fixtures)
from retarget_fixtures import MIXAMO

CHARACTERS = 12
GROUPS = (1, 7, CHARACTERS)
#: A captured skeleton with its own motion (its twists are measured too): in the full set and the sample.
CMU_TARGET = "cmu_motionbuilder_fairmotion/01_01.bvh"


@pytest.fixture(scope="module")
def crowd(walk_tile_library):
    result = mp.Crowd(walk_tile_library, mp.Layout.grid(5, 5, "walkable"), characters=CHARACTERS,
                      seed=4).simulate(1.5)
    return np.asarray(result.rotations), np.asarray(result.root_positions), float(result.fps)


def mixamo_target():
    """The Mixamo-style rig as an armature (metres, Z up, zero rolls): no motion of its own."""
    names = ["mixamorig:" + n for n, *_ in MIXAMO]
    index = {n: j for j, (n, *_) in enumerate(MIXAMO)}
    parents = [index[p] if p else -1 for _, p, *_ in MIXAMO]
    to_z_up = 0.01 * retargeting.Y_UP_TO_Z_UP
    heads = np.array([h for *_, h, _ in MIXAMO], float) @ to_z_up.T
    tails = np.array([t for *_, t in MIXAMO], float) @ to_z_up.T
    return mp.target_from_armature(names, parents, heads, tails, rolls=np.zeros(len(names)))


def groups_of(size: int) -> list:
    return [np.arange(b, min(CHARACTERS, b + size)) for b in range(0, CHARACTERS, size)]


def test_a_rig_gets_the_same_channels_per_character_in_any_group(walk_tile_library, crowd):
    R, P, fps = crowd
    library = walk_tile_library.motion
    target = mixamo_target()
    calibration = crowd_retarget.calibration(walk_tile_library, target, mp.auto_mapping(library.skeleton, target))
    assert calibration.reference_frames == min(library.frame_count, crowd_retarget.REFERENCE_FRAMES)

    def channels(rows, reference=calibration):
        return crowd_retarget.retarget_crowd(R[rows], P[rows], fps, library.skeleton, target,
                                             reference=reference)

    whole = channels(np.arange(CHARACTERS), walk_tile_library)  # calibrated again: the same calibration
    baked = crowd_retarget.as_baked(whole)
    assert np.isfinite(whole.quats).all() and whole.rot_mask.any() and whole.loc_mask.any()
    for size in GROUPS:
        parts = [channels(rows) for rows in groups_of(size)]
        quats = np.concatenate([p.quats for p in parts])
        locs = np.concatenate([p.locs for p in parts])
        assert np.abs(quats - whole.quats).max() <= 1e-9, size
        assert np.abs(locs - whole.locs).max() <= 1e-9, size
        for p in parts:  # the bones that get curves: the library's, not the group's
            assert (p.rot_mask == whole.rot_mask).all() and (p.loc_mask == whole.loc_mask).all(), size
        got = [crowd_retarget.as_baked(p) for p in parts]
        assert np.abs(np.concatenate([q for q, _ in got]) - baked[0]).max() <= 1e-9, size
        assert np.abs(np.concatenate([v for _, v in got]) - baked[1]).max() <= 1e-9, size


def test_a_skeleton_with_its_own_motion_retargets_each_take_the_same_in_any_group(walk_tile_library, crowd,
                                                                                   mocap_dir):
    R, P, fps = crowd
    library = walk_tile_library.motion
    target = mp.target_from_bvh(mocap_dir / CMU_TARGET)
    assert target.motion is not None  # its body-forward twists are measured as well as its hinges
    reference = crowd_retarget.library_reference(walk_tile_library)
    calibration = retargeting.calibrate(reference, target)
    J = len(target.joint_names)

    def retargeted(rows, **kw):
        db = mp.retarget(crowd_database(R[rows], P[rows], fps, library.skeleton), target, calibration=calibration,
                         **kw)
        F = R.shape[1]
        return (np.asarray(db.local_rotations).reshape(len(rows), F, J, 4),
                np.asarray(db.local_translations).reshape(len(rows), F, J, 3))

    for kw in ({}, {"foot_ik": True}):
        rot, trans = retargeted(np.arange(CHARACTERS), **kw)
        for size in GROUPS[:-1]:
            parts = [retargeted(rows, **kw) for rows in groups_of(size)]
            assert np.abs(np.concatenate([r for r, _ in parts]) - rot).max() <= 1e-9, (size, kw)
            assert np.abs(np.concatenate([t for _, t in parts]) - trans).max() <= 1e-9, (size, kw)


def test_a_calibration_for_other_skeletons_or_options_is_refused(walk_tile_library, crowd, mocap_dir):
    R, P, fps = crowd
    library = walk_tile_library.motion
    reference = crowd_retarget.library_reference(walk_tile_library)
    rig, cmu = mixamo_target(), mp.target_from_bvh(mocap_dir / CMU_TARGET)
    db = crowd_database(R[:1], P[:1], fps, library.skeleton)
    with pytest.raises(mp.MotionPatchError, match="calibration was measured for another target"):
        mp.retarget(db, cmu, calibration=retargeting.calibrate(reference, rig))
    with pytest.raises(mp.MotionPatchError, match="calibration was measured with other twist options"):
        mp.retarget(db, rig, hinge_twist=False, calibration=retargeting.calibrate(reference, rig))
    other = mp.retarget(db, rig)  # the crowd on the rig's skeleton is not the library's
    with pytest.raises(mp.MotionPatchError, match="calibration was measured on another source"):
        mp.retarget(other, cmu, calibration=retargeting.calibrate(reference, cmu))
