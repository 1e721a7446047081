"""Blender's own BVH importer (bpy wheel, default options) as the oracle for
world_positions(): every pose bone head must agree within 1e-4 of the
skeleton's height. The default run checks one take per exporter at a few
frames; `pytest -m slow` checks every file in the shared mocap."""
from __future__ import annotations

import numpy as np
import pytest

import motionpatch
from conftest import EXPORTER_SAMPLES
from bvh_reference import rest_height

TOLERANCE = 1e-4  # fraction of the skeleton's rest height


def sample_frames(n: int) -> list[int]:
    return sorted({0, 1, n // 3, n // 2, (2 * n) // 3, n - 1})


def compare(db, result, label: str) -> float:
    """Max deviation / height; asserts names and tolerance."""
    ours = db.world_positions()[result["frames"]]
    names = list(db.joint_names)
    assert result["names"] == names, f"{label}: Blender's bones differ from our joints"
    height = rest_height(db)
    err = np.abs(ours - result["heads"]).max()
    assert err <= TOLERANCE * height, (
        f"{label}: max deviation {err:.3g} file units > {TOLERANCE:g} x height {height:.1f}")
    return err / height


@pytest.fixture(scope="module")
def sample_results(blender_oracle, mocap_dir):
    jobs = []
    for rel in EXPORTER_SAMPLES:
        path = mocap_dir / rel
        db = motionpatch.load_bvh(path)
        jobs.append((path, sample_frames(db.frame_count)))
    return dict(zip(EXPORTER_SAMPLES, blender_oracle.run(jobs)))


@pytest.mark.blender
@pytest.mark.parametrize("rel", EXPORTER_SAMPLES)
def test_world_positions_match_blender_importer(sample_results, mocap_dir, rel):
    db = motionpatch.load_bvh(mocap_dir / rel)
    compare(db, sample_results[rel], rel)


@pytest.mark.blender
def test_oracle_can_fail(sample_results, mocap_dir):
    """The comparison is sensitive: an off-by-one frame or the other axis
    convention is far outside the tolerance."""
    rel = "cmu_3dsmax_bvh11/131_01.bvh"
    db = motionpatch.load_bvh(mocap_dir / rel)
    r = sample_results[rel]
    height = rest_height(db)
    shifted = db.world_positions()[np.minimum(r["frames"] + 1, db.frame_count - 1)]
    assert np.abs(shifted - r["heads"]).max() > TOLERANCE * height
    y_up = db.world_positions(z_up=False)[r["frames"]]
    assert np.abs(y_up - r["heads"]).max() > 0.1 * height


@pytest.mark.slow
@pytest.mark.blender
def test_every_file_matches_blender_importer(blender_oracle, mocap_dir):
    files = motionpatch.find_bvh_files(mocap_dir)
    worst = (0.0, "")
    batch = 40  # files per Blender process (bounded memory)
    for start in range(0, len(files), batch):
        chunk = files[start:start + batch]
        dbs = [motionpatch.load_bvh(f) for f in chunk]
        jobs = [(f, sorted(set(range(0, db.frame_count, 7)) | {db.frame_count - 1})) for f, db in zip(chunk, dbs)]
        for f, db, r in zip(chunk, dbs, blender_oracle.run(jobs)):
            worst = max(worst, (compare(db, r, f), f))
    print(f"\nworst deviation over {len(files)} files: {worst[0]:.2e} x height ({worst[1]})")
