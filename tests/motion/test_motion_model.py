"""The motion model from Python: reader vs an independent NumPy parser and
FK, resampling vs an independent NumPy slerp, write -> read round trips on
real files, multi-take databases, zero-copy views."""
from __future__ import annotations

import numpy as np
import pytest

import motionpatch
from conftest import EXPORTER_SAMPLES
from bvh_reference import (
    forward_kinematics,
    local_transforms,
    quat_to_matrix,
    read_bvh,
    rest_height,
    rotation_angle,
    slerp,
)


@pytest.mark.parametrize("rel", EXPORTER_SAMPLES)
def test_reader_and_fk_match_numpy_reference(mocap_dir, rel):
    path = mocap_dir / rel
    ref = read_bvh(path)
    db = motionpatch.load_bvh(path)
    assert list(db.joint_names) == [j.name for j in ref.joints]
    assert list(db.parents) == ref.parents
    assert db.frame_count == ref.values.shape[0]
    assert db.fps == pytest.approx(1.0 / ref.frame_time)
    rots, trans = local_transforms(ref)
    local = np.asarray(db.local_rotations)
    assert np.allclose(quat_to_matrix(local), np.stack(rots, axis=1), atol=1e-12)
    assert np.allclose(np.asarray(db.local_translations), np.stack(trans, axis=1), atol=1e-12)
    height = rest_height(db)
    for z_up in (True, False):
        w = db.world_positions(z_up=z_up)
        assert np.abs(w - forward_kinematics(ref, z_up=z_up)).max() < 1e-9 * height


def test_world_rotations_match_numpy(mocap_dir):
    ref = read_bvh(mocap_dir / "cmu_3dsmax_bvh11/131_02.bvh")  # mixed ZYX / ZXY orders
    db = motionpatch.load_bvh(mocap_dir / "cmu_3dsmax_bvh11/131_02.bvh")
    rots, _ = local_transforms(ref)
    world = np.asarray(db.world_rotations(z_up=False))
    # world = parent world @ local, composed with matrices
    parents = ref.parents
    acc = []
    for j, p in enumerate(parents):
        acc.append(rots[j] if p < 0 else acc[p] @ rots[j])
    assert np.allclose(quat_to_matrix(world), np.stack(acc, axis=1), atol=1e-10)


def test_quaternions_are_unit_and_wxyz(mocap_dir):
    db = motionpatch.load_bvh(mocap_dir / EXPORTER_SAMPLES[0])
    q = np.asarray(db.local_rotations)
    assert q.shape == (db.frame_count, db.joint_count, 4)
    assert np.allclose(np.linalg.norm(q, axis=-1), 1.0, atol=1e-12)


def test_arrays_are_views_without_copies(mocap_dir):
    db = motionpatch.load_bvh(mocap_dir / "sfu_motionviewer/HopOverObstacle001.bvh")
    rp = db.root_positions
    assert rp.shape == (db.frame_count, 3)
    assert not rp.flags.owndata
    before = db.world_positions()[5, 0].copy()
    lt = db.local_translations
    lt[5, 0, 0] += 10.0
    assert db.root_positions[5, 0] == rp[5, 0]
    assert db.world_positions()[5, 0, 0] == pytest.approx(before[0] + 10.0)


def test_scale_turns_centimetres_into_metres(mocap_dir):
    path = mocap_dir / EXPORTER_SAMPLES[0]
    cm = motionpatch.load_bvh(path)
    m = motionpatch.load_bvh(path, scale=0.01)
    assert np.allclose(m.world_positions(), 0.01 * cm.world_positions(), atol=1e-12)
    assert np.array_equal(m.local_rotations, cm.local_rotations)
    assert np.allclose(cm.scaled(0.01).world_positions(), m.world_positions(), atol=1e-12)


def numpy_resample(db, fps):
    """Reference: output frame k of each take at time k / fps; slerp / lerp."""
    q = np.asarray(db.local_rotations)
    t = np.asarray(db.local_translations)
    ratio = db.fps / fps
    # Documented rule: ratios within 1e-4 of n or 1/n are exactly n or 1/n.
    if abs(ratio - round(ratio)) <= 1e-4 * ratio and round(ratio) >= 1:
        ratio = float(round(ratio))
    elif abs(1 / ratio - round(1 / ratio)) <= 1e-4 / ratio and round(1 / ratio) >= 1:
        ratio = 1.0 / round(1 / ratio)
    out_q, out_t = [], []
    for _, first, count in db.takes:
        n = int(np.floor((count - 1) / ratio + 1e-9)) + 1
        for k in range(n):
            s = k * ratio
            i0 = min(int(np.floor(s + 1e-9)), count - 1)
            a = s - i0
            i1 = min(i0 + 1, count - 1)
            out_q.append(slerp(q[first + i0], q[first + i1], a))
            out_t.append((1 - a) * t[first + i0] + a * t[first + i1])
    return np.array(out_q), np.array(out_t)


def test_resample_120_to_30_picks_frames(mocap_dir):
    db = motionpatch.load_bvh(mocap_dir / "cmu_3dsmax_bvh11/131_01.bvh")
    assert db.fps == pytest.approx(120, rel=1e-4)
    out = db.resample(30)
    assert out.frame_count == (db.frame_count - 1) // 4 + 1
    # The file says 0.0083333 s (120.0005 fps): within the documented 1e-4
    # the ratio counts as exactly 4, so frames are picked, not slerped.
    assert np.array_equal(np.asarray(out.local_rotations), np.asarray(db.local_rotations)[::4])
    assert np.array_equal(np.asarray(out.local_translations), np.asarray(db.local_translations)[::4])


def test_resample_exact_ratio_is_exact_copy(data_dir):
    text = (data_dir / "good_two_joints.bvh").read_text().replace("Frames: 2", "Frames: 9")
    text = text.replace("0.033333", "0.0078125")  # 128 fps, exactly representable
    rows = [f"{i} 2 3 {10 * i} 20 30 5 6 {i}" for i in range(9)]
    text = text[: text.index("1 2 3 10")] + "\n".join(rows) + "\n"
    db = motionpatch._core.parse_bvh(text)
    out = db.resample(32)
    assert out.frame_count == 3
    assert np.array_equal(np.asarray(out.local_rotations), np.asarray(db.local_rotations)[::4])
    same = db.resample(128)
    assert np.array_equal(np.asarray(same.local_rotations), np.asarray(db.local_rotations))
    assert np.array_equal(np.asarray(same.local_translations), np.asarray(db.local_translations))


def test_resample_60_to_60_is_exact_copy(mocap_dir):
    db = motionpatch.load_bvh(mocap_dir / "cmu_iclone_dragonforged/002_03.bvh")
    out = db.resample(db.fps)
    assert np.array_equal(np.asarray(out.local_rotations), np.asarray(db.local_rotations))
    assert np.array_equal(np.asarray(out.local_translations), np.asarray(db.local_translations))


@pytest.mark.parametrize("fps", [50.0, 30.0, 24.0, 47.3, 240.0])
def test_resample_matches_numpy_slerp(mocap_dir, fps):
    db = motionpatch.load_bvh(
        [mocap_dir / "sfu_motionviewer/HopOverObstacle001.bvh"])  # 120 fps
    db.append(motionpatch.load_bvh(mocap_dir / "sfu_motionviewer/HopOverObstacle001.bvh"))
    out = db.resample(fps)
    q, t = numpy_resample(db, fps)
    assert out.frame_count == len(q)
    assert [tk[2] for tk in out.takes] == [len(q) // 2] * 2
    assert rotation_angle(np.asarray(out.local_rotations), q).max() < 1e-6
    assert np.abs(np.asarray(out.local_translations) - t).max() < 1e-9


@pytest.mark.parametrize("rel", EXPORTER_SAMPLES)
def test_write_read_round_trip(mocap_dir, tmp_path, rel):
    db = motionpatch.load_bvh(mocap_dir / rel)
    out = tmp_path / "rt.bvh"
    db.write_bvh(str(out))
    back = motionpatch.load_bvh(out)
    assert list(back.joint_names) == list(db.joint_names)
    assert back.frame_count == db.frame_count
    assert back.fps == pytest.approx(db.fps, rel=1e-12)
    assert rotation_angle(np.asarray(back.local_rotations), np.asarray(db.local_rotations)).max() < 1e-7
    assert np.abs(back.world_positions() - db.world_positions()).max() < 1e-9 * rest_height(db)
    # Metres in, centimetres out: write with the inverse scale.
    m = motionpatch.load_bvh(mocap_dir / rel, scale=0.01)
    m.write_bvh(str(out), scale=0.01)
    assert np.abs(motionpatch.load_bvh(out).world_positions() - db.world_positions()).max() < 1e-9 * rest_height(db)


def test_many_takes_one_database(mocap_dir):
    folder = mocap_dir / "bandai_namco/dataset-1"
    files = motionpatch.find_bvh_files(folder)
    db = motionpatch.load_bvh(folder)
    assert [t[0] for t in db.takes] == files
    singles = [motionpatch.load_bvh(f) for f in files]
    assert db.frame_count == sum(s.frame_count for s in singles)
    first = 0
    for (src, start, count), s in zip(db.takes, singles):
        assert start == first and count == s.frame_count
        assert np.array_equal(db.world_positions()[start:start + count], s.world_positions())
        first += count
    resampled = motionpatch.load_bvh(folder, fps=15)
    assert resampled.fps == 15 and len(resampled.takes) == len(files)


def test_mixed_skeletons_or_rates_refuse_to_join(mocap_dir):
    with pytest.raises(motionpatch.MotionPatchError, match="skeleton differs"):
        motionpatch.load_bvh([mocap_dir / EXPORTER_SAMPLES[0], mocap_dir / "cmu_3dsmax_bvh11/131_01.bvh"])
    db = motionpatch.load_bvh(mocap_dir / "cmu_iclone_dragonforged/007_12.bvh")
    frames = db.frame_count
    with pytest.raises(motionpatch.MotionPatchError, match="frame rate"):
        db.append(db.resample(30))
    assert db.frame_count == frames and len(db.takes) == 1  # nothing changed


def test_fixtures_with_syntax_variants(data_dir):
    good = motionpatch.load_bvh(data_dir / "good_two_joints.bvh")
    variant = motionpatch.load_bvh(data_dir / "good_crlf_variants.bvh")
    assert list(variant.joint_names) == ["Hips", "Spine Lower"]
    assert np.array_equal(variant.root_positions, good.root_positions)
    lt = np.asarray(variant.local_translations)
    assert lt[0, 1].tolist() == [0.0, 12.0, 0.0]  # a non-root Yposition replaces OFFSET y
    add = motionpatch.load_bvh(data_dir / "good_crlf_variants.bvh", position_mode="add")
    assert np.asarray(add.local_translations)[1, 1].tolist() == [0.0, 22.0, 0.0]
    ref = read_bvh(data_dir / "good_crlf_variants.bvh")
    assert np.allclose(variant.world_positions(), forward_kinematics(ref), atol=1e-12)
