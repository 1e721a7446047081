"""The connection search finds the same connections as before it was made
faster: tiles built from the embedded sample's walk and turn takes must give,
bit for bit, the entries, exits, connections and samples (and the number of
connections found before pruning) that the reference search of main b73d4ec
gave. Two settings: the defaults (8 per side -> 2 per side here), and an
uncapped, two-jump, one-offset search without the omni rule, which keeps far
more of what the search finds. The digests were taken again when the BVH
reader's Euler angles stopped going through libm's sincos (motion/euler_quat.h):
the samples moved in their last bits; entries, exits, connections and both
counts are the same as the reference's."""
from __future__ import annotations

import hashlib
import os
from pathlib import Path

import pytest

import motionpatch as mp

ROOT = Path(__file__).resolve().parents[2]
WALKS = Path("data") / "sample" / "bandai_namco" / "dataset-2"

REFERENCE = [
    (dict(max_connections_per_side=2),
     "b6679a263ae2fc367ad52c36b1e31d8cebac2aea33ba14009ab83bf16201856b", 52143, 5352),
    (dict(max_connections_per_side=0, max_jumps=2, grid_offsets=1, require_omni=False),
     "98d7d560c79ea8de2e8cb7fcbe69b02d5f6803fbcc3e741502078869d612a037", 14094, 28740),
]


@pytest.fixture(scope="module")
def walk_database():
    here = os.getcwd()
    os.chdir(ROOT)  # relative take names, as the reference was built
    try:
        files = [str(p) for sub in ("walk", "walk-turn-left", "walk-turn-right")
                 for p in mp.take_files(WALKS / sub, "*_normal_*.bvh")]
        return mp.load_bvh(files, scale=0.01)
    finally:
        os.chdir(here)


@pytest.mark.parametrize("params, digest, searched, kept", REFERENCE)
def test_tile_connections_match_the_reference_search(walk_database, params, digest, searched, kept):
    lib = mp.build_tile(walk_database, threads=2, allow_unusable=True, **params)
    tile = lib.patches[0]
    counts = mp.build_report(lib)["counts"]
    assert (counts["connections_searched"], counts["connections"]) == (searched, kept)
    found = hashlib.sha256(b"".join(getattr(tile, name).tobytes()
                                    for name in ("entries", "exits", "connections", "samples"))).hexdigest()
    assert found == digest


def without_report(lib):
    lib = mp.Library.from_bytes(lib.to_bytes())
    lib.build_info = ""
    return lib.to_bytes()


@pytest.mark.parametrize("params", [params for params, *_ in REFERENCE])
def test_searched_rows_give_the_full_similarity_build(walk_database, params):
    """build_tile computes the similarity lists of only the frames the
    connection search reads (entries, exits, frames near take ends); the
    library must be the one a full similarity index gives, byte for byte
    apart from the build report."""
    assert abs(walk_database.fps - 30.0) < 1e-3  # the index below is of the database the tile uses
    lib = mp.build_tile(walk_database, threads=2, allow_unusable=True, **params)
    index = mp.similarity(walk_database, threshold=0.15, threads=2)
    full = mp.build_tile(walk_database, threads=2, allow_unusable=True, similarity=index, **params)
    counts, full_counts = mp.build_report(lib)["counts"], mp.build_report(full)["counts"]
    assert full_counts["similarity_rows"] == counts["source_frames"] == index.listed_count
    assert 0 < counts["similarity_rows"] < counts["source_frames"] / 2  # the restriction is real
    assert counts["similar_pairs_searched"] < full_counts["similar_pairs_searched"] == index.pair_count
    for key in ("connections_searched", "connections_before_pruning", "start_frames", "steps", "exit_tests",
                "candidates", "connections", "frames_used"):
        assert counts[key] == full_counts[key], key
    assert len(lib.patches[0].connections) > 100
    sources = mp.build_report(lib)["sources"]
    assert sum(r["frames_searched"] for r in sources) == counts["similarity_rows"]
    assert all(0 <= r["frames_similar_elsewhere"] <= r["frames_searched"] <= r["frames"] for r in sources)
    assert without_report(lib) == without_report(full)


def test_an_index_without_a_row_the_search_reads_is_refused(walk_database):
    frames = walk_database.frame_count
    index = mp.similarity(walk_database, threshold=0.15, threads=2, rows=list(range(0, frames, 2)))
    with pytest.raises(mp.MotionPatchError, match="no list for frame"):
        mp.build_tile(walk_database, threads=2, allow_unusable=True, similarity=index)


@pytest.mark.parametrize("params", [params for params, *_ in REFERENCE])
def test_the_tile_does_not_depend_on_the_thread_count(walk_database, params):
    """The build's parallel stages (the search over entries, the exit bits by
    bin, symmetric copies, thinning's sort, assembly in fixed chunks) must
    give the same library on one thread as on several, including an odd
    number that splits every stage unevenly; the counts too."""
    libs = [mp.build_tile(walk_database, threads=t, allow_unusable=True, **params) for t in (1, 3)]
    counts = [mp.build_report(lib)["counts"] for lib in libs]
    assert counts[0] == counts[1]
    assert counts[0]["connections"] > 1024  # assembly is split from 1,024 connections on
    assert without_report(libs[0]) == without_report(libs[1])
