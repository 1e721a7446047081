"""The embedded mocap sample (data/sample): small, licensed, intact, and
enough for the main job: a complete omni walk tile and prop patches."""
from __future__ import annotations

import hashlib
from pathlib import Path

import pytest

import motionpatch as mp
from motionpatch import props

SAMPLE = Path(__file__).resolve().parents[2] / "data" / "sample"
WALK = SAMPLE / "bandai_namco" / "dataset-2"
OMNI = 15  # bit of the omni kind in Patch.complete_masks


def test_sample_is_small_and_every_source_has_its_licence():
    files = [p for p in SAMPLE.rglob("*") if p.is_file()]
    assert sum(p.stat().st_size for p in files) <= 10_000_000
    bvh = [p for p in files if p.name.endswith((".bvh", ".bvh.gz"))]
    sources = {p.relative_to(SAMPLE).parts[0] for p in bvh}
    assert sources == {"bandai_namco", "cmu_iclone_dragonforged", "cmu_motionbuilder_fairmotion", "sfu_motionviewer"}
    for source in sources:
        text = (SAMPLE / source / "LICENCE.md").read_text()
        assert "Source" in text or "Data" in text
        assert "commit" in text


def test_sample_files_match_their_checksums():
    listed = {}
    for line in (SAMPLE / "SHA256SUMS").read_text().splitlines():
        digest, rel = line.split("  ", 1)
        listed[rel] = digest
    on_disk = {p.relative_to(SAMPLE).as_posix() for pattern in ("*.bvh", "*.bvh.gz") for p in SAMPLE.rglob(pattern)}
    assert set(listed) == on_disk
    for rel, digest in listed.items():
        assert hashlib.sha256((SAMPLE / rel).read_bytes()).hexdigest() == digest, rel


@pytest.fixture(scope="module")
def sample_tile():
    files = [str(p) for sub in ("walk", "walk-turn-left", "walk-turn-right")
             for p in mp.take_files(WALK / sub, "*_normal_*.bvh")]
    return mp.build_tile(mp.load_bvh(files, scale=0.01), size=1.6, threads=2)


def test_sample_builds_a_complete_omni_walk_tile(sample_tile):
    tile = sample_tile.patch(0)
    assert len(tile.entries) > 0 and len(tile.connections) > 0
    assert (tile.complete_masks >> OMNI) & 1, f"no complete omni tile from the sample: {tile}"


@pytest.mark.parametrize("take, kind", [("cmu_iclone_dragonforged/001_14.bvh", "box"),
                                        ("sfu_motionviewer/HopOverObstacle001.bvh", "obstacle")])
def test_sample_builds_prop_patches(sample_tile, tmp_path, take, kind):
    path = str(mp.take_path(SAMPLE, take))
    box = props.suggest_box(props.load_prop_takes(path), 0, kind).box
    tile_path = tmp_path / "tile.mpl"
    sample_tile.save(str(tile_path))
    made = props.build_patch_into([path], kind, [box], str(tile_path))
    assert made.library.patch_count == 2 and made.library.patch(0).kind == "tile"
    patch = made.library.patch(1)
    assert patch.kind == "prop" and patch.name == kind
    assert len(patch.connections) > 0 and len(patch.entries) > 0 and len(patch.exits) > 0


def test_sample_builds_a_run_lane_joined_to_the_walk(sample_tile):
    """The sample's 'normal' runs give a run lane tile whose straight lanes are
    complete, and the walk<->run transition tiles in all four orientations
    (what the main job's running lane plays)."""
    from motionpatch.props import merge_into
    from motionpatch.transitions import build_transition
    runs = [str(p) for p in mp.take_files(WALK / "run", "*_normal_*.bvh")]
    assert len(runs) >= 8
    run = mp.build_tile(mp.load_bvh(runs, scale=0.01), size=1.6, name="run", motion_type="run",
                        allow_unusable=True)
    assert {"straight south-north", "straight east-west"} <= set(mp.tile_summary(run)["complete_kinds"])
    lib, _ = build_transition(merge_into(sample_tile, run), "walk", "run")
    names = {lib.patch(i).name for i in range(lib.patch_count)}
    assert {f"walk>run@{side}" for side in ("south", "east", "north", "west")} <= names
