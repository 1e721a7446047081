"""The position-channel rule. Blender's importer makes a joint's position
channels REPLACE its OFFSET; our default does the same (so artists see the
same armature), and position_mode='add' adds them to OFFSET instead.

Which is physically right depends on the exporter, judged by where the feet
end up relative to the floor:
- iClone CC (cmu_iclone_dragonforged, root CC_Base_Hip, OFFSET Y ~105,
  Yposition ~7): 'add' puts the ankles on the floor; Blender's 'replace'
  sinks the whole body ~1 m below it.
- Bandai Namco (positions on every joint, repeating OFFSET): 'replace' is
  right; 'add' floats the hips at ~186 cm.
"""
from __future__ import annotations

import numpy as np
import pytest

import motionpatch
from bvh_reference import read_bvh, rest_height

ICLONE_CC = "cmu_iclone_dragonforged/007_12.bvh"
BANDAI = "bandai_namco/dataset-1/dataset-1_walk_normal_001.bvh"


def ankles(db) -> list[int]:
    names = list(db.joint_names)
    return [i for i, n in enumerate(names) if n.endswith(("L_Foot", "R_Foot", "Foot_L", "Foot_R"))]


def lowest_ankle(db) -> float:
    return float(db.world_positions()[:, ankles(db), 2].min())


def test_iclone_header_is_what_the_rule_is_about(mocap_dir):
    ref = read_bvh(mocap_dir / ICLONE_CC)
    root = ref.joints[0]
    assert root.name == "CC_Base_Hip"
    assert root.offset[1] == pytest.approx(105.214226)
    y_channel = root.channels.index("Yposition")
    assert abs(ref.values[0, y_channel]) < 15  # a small offset from OFFSET, not a height


@pytest.mark.blender
def test_blender_uses_replace_and_our_default_matches(blender_oracle, mocap_dir):
    path = mocap_dir / ICLONE_CC
    replace = motionpatch.load_bvh(path)
    add = motionpatch.load_bvh(path, position_mode="add")
    assert replace.position_mode == "replace" and add.position_mode == "add"
    frames = [0, 50, 131]
    (blender,) = blender_oracle.run([(path, frames)])
    height = rest_height(replace)
    ours = replace.world_positions()[frames]
    other = add.world_positions()[frames]
    assert np.abs(ours - blender["heads"]).max() < 1e-4 * height
    # 'add' differs from Blender by the root OFFSET, lifted to Blender's Z.
    diff = other - blender["heads"]
    assert np.allclose(diff[..., 2], 105.214226, atol=1e-3)
    assert np.allclose(diff[..., :2], 0.0, atol=1e-3)


def test_iclone_add_is_physically_right(mocap_dir):
    replace = motionpatch.load_bvh(mocap_dir / ICLONE_CC)
    add = motionpatch.load_bvh(mocap_dir / ICLONE_CC, position_mode="add")
    assert len(ankles(add)) == 2
    # Ankles a few cm above the floor at their lowest (a walking take).
    assert 0.0 < lowest_ankle(add) < 15.0
    assert lowest_ankle(replace) < -80.0
    hips = list(add.joint_names).index("CC_Base_Hip")
    assert 90 < np.median(add.world_positions()[:, hips, 2]) < 120  # a standing adult's hips [cm]


def test_bandai_replace_is_physically_right(mocap_dir):
    replace = motionpatch.load_bvh(mocap_dir / BANDAI)
    add = motionpatch.load_bvh(mocap_dir / BANDAI, position_mode="add")
    hips = list(replace.joint_names).index("Hips")
    assert 80 < np.median(replace.world_positions()[:, hips, 2]) < 100
    assert 0.0 < lowest_ankle(replace) < 15.0
    assert np.median(add.world_positions()[:, hips, 2]) > 170
    # 'add' doubles every bone: each joint's channels already repeat its OFFSET.
    names = list(replace.joint_names)
    knee = names.index("LowerLeg_L")
    rest = np.linalg.norm(np.asarray(replace.skeleton.offsets)[knee])
    for db, factor in ((replace, 1.0), (add, 2.0)):
        w = db.world_positions()
        thigh = np.linalg.norm(w[:, knee] - w[:, names.index("UpperLeg_L")], axis=1)
        assert np.allclose(thigh, factor * rest, rtol=0.02)


def test_add_mode_round_trips(mocap_dir, tmp_path):
    add = motionpatch.load_bvh(mocap_dir / ICLONE_CC, position_mode="add")
    out = tmp_path / "add.bvh"
    add.write_bvh(str(out))
    back = motionpatch.load_bvh(out, position_mode="add")
    assert np.allclose(back.world_positions(), add.world_positions(), atol=1e-9)
    # The written file keeps the exporter's convention: small root channels.
    ref = read_bvh(out)
    assert abs(ref.values[0, ref.joints[0].channels.index("Yposition")]) < 15
