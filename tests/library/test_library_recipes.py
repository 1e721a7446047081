"""Library format version 4: a tile's connections store the recipe of their
root samples (runs of library frames placed on the stored ground path, and
the end-point edit) instead of the samples, and the reader remakes the
samples bit for bit. Older files (a committed version-3 library) still load
and play the same crowd; edited samples fall back to being stored; corrupt
recipes give clear errors before anything is allocated."""
from __future__ import annotations

import hashlib
import os
import struct
from pathlib import Path

import numpy as np
import pytest

import motionpatch as mp
from test_library_file import chunks, reseal

Error = mp.MotionPatchError
ROOT = Path(__file__).resolve().parents[2]
WALKS = Path("data") / "sample" / "bandai_namco" / "dataset-2"
# The crowd below on tests/data/library_v3_crowd.mpl (tests/crowd_fixtures.py
# synthetic_library, written by format-3 MotionPatch, main b73d4ec), as that
# MotionPatch played it.
V3_CROWD = "66a4244d90dadf119ea38a33c7151941cb1f4778a65218661d8bab9975331e9e"


def crowd_digest(lib) -> str:
    r = mp.Crowd(lib, mp.Layout.grid(4, 4), characters=6, seed=5).simulate(4.0)
    return hashlib.sha256(np.ascontiguousarray(r.rotations).tobytes() +
                          np.ascontiguousarray(r.root_positions).tobytes()).hexdigest()


def patch_arrays(lib):
    return [getattr(p, name).tobytes() for p in lib.patches
            for name in ("entries", "exits", "connections", "samples")]


@pytest.fixture(scope="module")
def walk_tile():
    """A real tile from the embedded sample's walk and turn takes (relative
    paths, so nothing names this machine's folders)."""
    here = os.getcwd()
    os.chdir(ROOT)
    try:
        files = [str(p) for sub in ("walk", "walk-turn-left", "walk-turn-right") for p in mp.take_files(WALKS / sub, "*_normal_*.bvh")]
        db = mp.load_bvh(files, scale=0.01)
        return mp.build_tile(db, threads=2, max_connections_per_side=2)
    finally:
        os.chdir(here)


def ptch_tables(body: bytes):
    """(offset, count, record size) of each record table of a PTCH chunk body."""
    pos = 0
    for _ in range(2):  # name, motion type
        pos += 4 + struct.unpack_from("<I", body, pos)[0]
    pos += 4 + struct.unpack_from("<I", body, pos)[0]  # field record
    tables = []
    while pos < len(body):
        count, size = struct.unpack_from("<II", body, pos)
        tables.append((pos, count, size))
        pos += 8 + count * size
    assert pos == len(body)
    return tables


def test_committed_v3_library_loads_and_plays_the_same_crowd(data_dir):
    data = (data_dir / "library_v3_crowd.mpl").read_bytes()
    assert struct.unpack_from("<I", data, 8)[0] == 3
    old = mp.Library.from_bytes(data, "v3.mpl")
    assert crowd_digest(old) == V3_CROWD
    # Saved again (version 4: hand-made samples have no recipe, so stored).
    again = mp.Library.from_bytes(old.to_bytes(), "v4.mpl")
    assert patch_arrays(again) == patch_arrays(old)
    assert crowd_digest(again) == V3_CROWD


def test_tile_file_stores_recipes_and_remakes_samples_bit_for_bit(walk_tile):
    data = walk_tile.to_bytes()
    assert struct.unpack_from("<I", data, 8)[0] == mp.LIBRARY_FORMAT_VERSION == 4
    table = chunks(data)
    assert [c[0] for c in table][:5] == [b"INFO", b"SKEL", b"MOTN", b"GRND", b"SRCS"]
    assert table[3][1] == 1  # required: the samples cannot be read without it
    tile = walk_tile.patches[0]
    body = data[table[5][2]:table[5][2] + table[5][3]]
    t = ptch_tables(body)
    assert [n for _, n, _ in t] == [len(tile.entries), len(tile.exits), len(tile.connections), 0, 0,
                                    len(tile.connections), t[6][1]]
    samples = len(tile.samples)
    assert samples > 10 * len(tile.connections)
    assert len(data) < 16 * samples  # the samples alone, stored, would be larger than the whole file
    back = mp.Library.from_bytes(data, "tile.mpl")
    assert patch_arrays(back) == patch_arrays(walk_tile)
    assert back.to_bytes() == data
    assert crowd_digest(back) == crowd_digest(walk_tile)


def test_edited_samples_are_stored_instead_of_their_stale_recipe(walk_tile):
    lib = mp.Library.from_bytes(walk_tile.to_bytes(), "tile.mpl")
    tile = lib.patch(0)
    s = tile.samples
    s["x"][17] += np.float32(0.001)
    tile.samples = s
    lib.set_patch(0, tile)
    data = lib.to_bytes()
    assert b"GRND" not in [c[0] for c in chunks(data)]
    back = mp.Library.from_bytes(data, "edited.mpl")
    assert back.patches[0].samples.tobytes() == s.tobytes()
    assert len(data) > 16 * len(s)


def corrupt(data: bytes, table: int, record: int, offset: int, fmt: str, value) -> bytes:
    ptch = chunks(data)[5]
    t = ptch_tables(data[ptch[2]:ptch[2] + ptch[3]])
    pos, _, size = t[table]
    bad = bytearray(data)
    struct.pack_into(fmt, bad, ptch[2] + pos + 8 + record * size + offset, value)
    return reseal(bad)


@pytest.mark.parametrize("table, offset, fmt, value, message", [
    (6, 4, "<i", 2_000_000_000, r"run plays frames \d+\+2000000000 outside the motion's \d+ frames"),
    (6, 0, "<i", -1, r"run plays frames -1\+"),
    (6, 8, "<d", float("nan"), "run placement not finite"),
    (5, 0, "<i", 1, "runs 1\\+\\d+ do not follow run 0"),
    (5, 8, "<d", -1.0, "edit or length not finite \\(or length < 0\\)"),
])
def test_corrupt_recipes_are_refused_clearly(walk_tile, table, offset, fmt, value, message):
    data = walk_tile.to_bytes()
    with pytest.raises(Error, match=r"bad.mpl: patch 0 'walk': connection 0 recipe: " + message):
        mp.Library.from_bytes(corrupt(data, table, 0, offset, fmt, value), "bad.mpl")


def test_corrupt_ground_path_and_missing_chunk_are_refused(walk_tile):
    data = walk_tile.to_bytes()
    grnd = chunks(data)[3]
    bad = bytearray(data)
    struct.pack_into("<d", bad, grnd[2] + 8 + 8 * 5, float("inf"))
    with pytest.raises(Error, match="'GRND'.*ground path value not finite"):
        mp.Library.from_bytes(reseal(bad), "bad.mpl")
    bad = bytearray(data)
    struct.pack_into("<I", bad, grnd[2], 3)
    with pytest.raises(Error, match="ground path of 3 frames, the motion has"):
        mp.Library.from_bytes(reseal(bad), "bad.mpl")
    bad = bytearray(data)
    bad[grnd[4]:grnd[4] + 4] = b"GRNX"  # an unknown required chunk now
    with pytest.raises(Error, match="required chunk unknown"):
        mp.Library.from_bytes(reseal(bad), "bad.mpl")
    bad[grnd[4] + 4:grnd[4] + 8] = struct.pack("<I", 0)  # skipped: the recipes have no ground path
    with pytest.raises(Error, match="patch 0 'walk': the motion's ground path has 0 values"):
        mp.Library.from_bytes(reseal(bad), "bad.mpl")


def test_recipes_in_a_version_3_file_are_refused(walk_tile):
    bad = bytearray(walk_tile.to_bytes())
    struct.pack_into("<I", bad, 8, 3)
    with pytest.raises(Error, match="sample recipes in a format version 3 file"):
        mp.Library.from_bytes(reseal(bad), "bad.mpl")
