"""The connection search finds the same connections as before it was made
faster: tiles built from the embedded sample's walk and turn takes must give,
bit for bit, the entries, exits, connections and samples (and the number of
connections found before pruning) that the reference search of main b73d4ec
gave. Two settings: the defaults (8 per side -> 2 per side here), and an
uncapped, two-jump, one-offset search without the omni rule, which keeps far
more of what the search finds."""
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
     "e28a8d8f896c83a40afb54791d22d24d93dc4dd83f43668640a728d7e140c745", 52143, 5352),
    (dict(max_connections_per_side=0, max_jumps=2, grid_offsets=1, require_omni=False),
     "321562f628831cf524a774ae462d2d7cce69a15a0efc286d8421f03e2f505231", 14094, 28740),
]


@pytest.fixture(scope="module")
def walk_database():
    here = os.getcwd()
    os.chdir(ROOT)  # relative take names, as the reference was built
    try:
        files = [str(p) for sub in ("walk", "walk-turn-left", "walk-turn-right")
                 for p in sorted((WALKS / sub).glob("*.bvh"))]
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
