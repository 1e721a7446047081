"""Malformed BVH input: one fixture per case in tests/data, each must raise
motionpatch.MotionPatchError naming the file and the line ("path:LINE: ...")
and saying what was expected."""
from __future__ import annotations

import os

import pytest

import motionpatch

# fixture -> (line named in the message, text the message must contain)
MALFORMED = {
    "bad_truncated_motion.bvh": (20, "truncated MOTION section"),
    "bad_value_count.bvh": (20, "expected 9 values"),
    "bad_non_numeric.bvh": (19, "found 'abc'"),
    "bad_nan.bvh": (20, "finite number"),
    "bad_inf.bvh": (20, "finite number"),
    "bad_unknown_channel.bvh": (9, "unknown channel 'Wrotation'"),
    "bad_duplicate_joint.bvh": (6, "duplicate joint name 'Hips'"),
    "bad_frames_too_many.bvh": (21, "'Frames: 3' but only 2 frame lines"),
    "bad_frames_too_few.bvh": (20, "'Frames: 1' but more motion data follows"),
    "bad_zero_frame_time.bvh": (18, "frame time must be positive"),
    "bad_negative_frame_time.bvh": (18, "frame time must be positive"),
    "bad_empty_hierarchy.bvh": (2, "empty hierarchy"),
    "bad_unbalanced_braces.bvh": (15, "unbalanced braces"),
}


def test_every_bad_fixture_is_listed(data_dir):
    assert sorted(p.name for p in data_dir.glob("bad_*.bvh")) == sorted(MALFORMED)


@pytest.mark.parametrize("name", sorted(MALFORMED))
def test_malformed_file_names_file_and_line(data_dir, name):
    line, what = MALFORMED[name]
    path = data_dir / name
    with pytest.raises(motionpatch.MotionPatchError) as info:
        motionpatch.load_bvh(path)
    msg = str(info.value)
    assert msg.startswith(f"{path}:{line}: "), msg
    assert what in msg, msg


@pytest.mark.parametrize("name", sorted(MALFORMED))
def test_malformed_text_fails_the_same_way(data_dir, name):
    line, what = MALFORMED[name]
    text = (data_dir / name).read_text()
    with pytest.raises(motionpatch.MotionPatchError, match=f"^mem.bvh:{line}: "):
        motionpatch._core.parse_bvh(text, "mem.bvh")


def test_one_bad_file_among_many_names_it(data_dir):
    good = data_dir / "good_two_joints.bvh"
    bad = data_dir / "bad_nan.bvh"
    with pytest.raises(motionpatch.MotionPatchError, match=f"^{bad}:20: "):
        motionpatch.load_bvh([good, bad, good])


def test_missing_paths_and_bad_options(data_dir, tmp_path):
    with pytest.raises(motionpatch.MotionPatchError, match="no such file"):
        motionpatch.load_bvh(tmp_path / "nope.bvh")
    with pytest.raises(motionpatch.MotionPatchError, match="no .bvh files"):
        motionpatch.load_bvh(tmp_path)
    with pytest.raises(motionpatch.MotionPatchError, match="position_mode"):
        motionpatch.load_bvh(data_dir / "good_two_joints.bvh", position_mode="sideways")
    with pytest.raises(motionpatch.MotionPatchError, match="scale"):
        motionpatch.load_bvh(data_dir / "good_two_joints.bvh", scale=-1)


def test_failed_write_leaves_no_partial_file(data_dir, tmp_path):
    db = motionpatch.load_bvh(data_dir / "good_two_joints.bvh")
    target = tmp_path / "out.bvh"
    target.write_text("old contents")
    with pytest.raises(motionpatch.MotionPatchError):
        db.write_bvh(str(target), take=3)  # no such take
    assert target.read_text() == "old contents"
    if os.geteuid() != 0:  # root ignores directory permissions
        ro = tmp_path / "ro"
        ro.mkdir()
        ro.chmod(0o500)
        with pytest.raises(motionpatch.MotionPatchError):
            db.write_bvh(str(ro / "x.bvh"))
        assert list(ro.iterdir()) == []
    db.write_bvh(str(target))
    assert motionpatch.load_bvh(target).frame_count == 2
    assert [p.name for p in tmp_path.iterdir() if p.is_file()] == ["out.bvh"]
