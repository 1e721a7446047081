"""A library's frame rate is its takes' rate as the files give it, retargeted
or not (0.0333333 s frames: 1 / 0.0333333 = 30.000003 fps, stored as a
double, never re-derived), and libraries whose rates agree within the BVH
precision (_core.same_frame_rate, relative 1e-4) merge; others are refused
naming both rates."""
from __future__ import annotations

from pathlib import Path

import pytest

import motionpatch as mp
from motionpatch import _core
from motionpatch import retargeting as rt
from motionpatch.library_takes import load_library_takes
from motionpatch.props import merge_into
from motionpatch.tiles import build_tile_into

from bvh_reference import take_text  # plain or .bvh.gz

SAMPLE = Path(mp.sample_mocap_dir()) / "bandai_namco" / "dataset-2"
CMU = "cmu_motionbuilder_fairmotion/01_01.bvh"


def walk_files() -> list[str]:
    """The sample's normal walk and turn takes (enough for an omni tile)."""
    return [str(p) for f in ("walk", "walk-turn-left", "walk-turn-right") for p in mp.take_files(SAMPLE / f, "*_normal_*.bvh")]


def frame_time_of(path: str) -> float:
    for line in take_text(path).splitlines():
        if line.strip().startswith("Frame Time:"):
            return float(line.split(":")[1])
    raise AssertionError(f"{path}: no Frame Time line")


def with_frame_time(src: str, dst: Path, frame_time: str) -> str:
    """A copy of the BVH `src` whose Frame Time line says `frame_time`."""
    lines = take_text(src).splitlines(keepends=True)
    dst.write_text("".join(f"Frame Time:\t{frame_time}\n" if ln.strip().startswith("Frame Time:") else ln
                           for ln in lines))
    return str(dst)


@pytest.fixture(scope="module")
def cmu_target(mocap_dir):
    path = Path(mocap_dir) / CMU
    if not path.exists():
        pytest.skip(f"needs {CMU} from the shared capture")
    return rt.target_from_bvh(path)


def test_retargeted_takes_keep_their_rate_as_given(tmp_path, cmu_target):
    # A six-digit frame time (30.00003 fps) is 30 fps within the BVH precision:
    # it is neither resampled nor relabelled, retargeted or not (the retarget
    # used to resample it to exactly 30 while the same takes unretargeted kept 30.00003).
    take = with_frame_time(walk_files()[0], tmp_path / "six_digits.bvh", "0.033333")
    plain = load_library_takes([take], fps=30.0).database
    moved = load_library_takes([take], fps=30.0, to=cmu_target).database
    assert plain.fps == moved.fps == 1.0 / 0.033333
    assert moved.frame_count == plain.frame_count
    assert list(moved.joint_names) == list(cmu_target.joint_names)


def test_a_retargeted_build_reports_exactly_the_takes_rate(tmp_path, cmu_target):
    files = walk_files()
    rate = 1.0 / frame_time_of(files[0])  # 30.000003: the files' own rate, not float error
    lib = mp.build_tile(files, 1.6, to=cmu_target)
    assert lib.motion.fps == rate
    lib.save(str(tmp_path / "cmu.mpl"))
    assert mp.load_library(str(tmp_path / "cmu.mpl")).motion.fps == rate  # stored as a double


@pytest.fixture(scope="module")
def retargeted_library():
    """The walk tile retargeted (onto the takes' own skeleton, read as a target)."""
    files = walk_files()
    return mp.build_tile(files, 1.6, to=rt.target_from_bvh(files[0]))


def test_a_tile_built_without_retargeting_adds_to_a_retargeted_library(retargeted_library):
    merged, tile = build_tile_into(walk_files(), retargeted_library, name="walk-b")
    assert "retarget" in retargeted_library.build_info and "retarget" not in tile.build_info
    assert [merged.patch(k).name for k in range(merged.patch_count)] == ["walk", "walk-b"]
    assert merged.motion.fps == retargeted_library.motion.fps == tile.motion.fps
    assert merged.motion.frame_count == retargeted_library.motion.frame_count + tile.motion.frame_count


def relabelled(lib, fps: float):
    """A copy of `lib` claiming to play at `fps`."""
    copy = _core.Library.from_bytes(lib.to_bytes(), "copy")
    copy.motion.fps = fps
    return copy


def test_merging_compares_rates_within_the_bvh_precision(retargeted_library):
    base = retargeted_library.motion.fps
    # 1/30 s frames against 0.0333333 s ones: the same rate (the patch of the same name is replaced).
    assert merge_into(retargeted_library, relabelled(retargeted_library, 30.0)).patch_count == 1
    with pytest.raises(_core.MotionPatchError, match=r"frame rates differ: library 30\.000003 fps, added patches "
                                                     r"30\.06\d* fps .*--fps 30\.000003"):
        merge_into(retargeted_library, relabelled(retargeted_library, base * 1.002))
