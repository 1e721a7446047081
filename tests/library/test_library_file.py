"""The patch library file (.mpl): round trips, the committed version-1
fixture, and clear errors (never a crash) for truncated, corrupt,
bit-flipped, newer-version and out-of-range files."""
from __future__ import annotations

import struct
import zlib

import numpy as np
import pytest

import motionpatch
from library_fixtures import assert_libraries_equal, make_small_library, reseal

Error = motionpatch.MotionPatchError
HEADER = 32
CHUNK_ENTRY = 24


def chunks(data: bytes):
    count = struct.unpack_from("<I", data, 12)[0]
    out = []
    for i in range(count):
        tag, flags, offset, size = struct.unpack_from("<4sIQQ", data, HEADER + CHUNK_ENTRY * i)
        out.append((tag, flags, offset, size, HEADER + CHUNK_ENTRY * i))
    return out


def test_round_trip_file(tmp_path):
    lib = make_small_library(frames=40, seed=7)
    path = tmp_path / "walk.mpl"
    lib.save(str(path))
    back = motionpatch.load_library(str(path))
    assert_libraries_equal(lib, back)
    assert back.motion.rotations.dtype == np.float32
    assert back.motion.rotations.shape == (40, 3, 4)
    tile = back.patches[0]
    assert tile.kind == "tile" and tile.size == pytest.approx((1.6, 1.6, 0.0))
    assert tile.connections["valid_masks"].tolist() == [0xFFFF, 0x8000, 0x00F0]
    assert back.patches[1].kind == "prop"
    # Saving again gives the same bytes (deterministic writer).
    assert back.to_bytes() == path.read_bytes()


def test_header_is_as_documented():
    data = make_small_library().to_bytes()
    assert data[:8] == b"\x89MPL\r\n\x1a\n"
    version, count, payload, crc, seal = struct.unpack_from("<IIQII", data, 8)
    assert version == motionpatch.LIBRARY_FORMAT_VERSION == 4
    assert payload == len(data) - HEADER
    assert crc == zlib.crc32(data[HEADER:]) & 0xFFFFFFFF
    assert seal == zlib.crc32(data[:28]) & 0xFFFFFFFF
    tags = [c[0] for c in chunks(data)]
    assert tags[:4] == [b"INFO", b"SKEL", b"MOTN", b"SRCS"] and tags[4:] == [b"PTCH", b"PTCH"]
    for _, _, offset, size, _ in chunks(data):
        assert offset % 8 == 0 and offset + size <= len(data)


def test_committed_v1_fixture_keeps_loading(data_dir):
    path = data_dir / "library_v1.mpl"
    lib = motionpatch.load_library(str(path))
    assert_libraries_equal(lib, make_small_library())
    if motionpatch.LIBRARY_FORMAT_VERSION == 1:
        assert make_small_library().to_bytes() == path.read_bytes()


def test_v1_fixture_gets_a_derived_solid_and_v2_keeps_it(data_dir, tmp_path):
    # Version 1 stored no solid: tiles get none, props the builders' default
    # rule (centred, patch box shrunk by 0.4 m, at most a quarter per side).
    lib = motionpatch.load_library(str(data_dir / "library_v1.mpl"))
    assert lib.patches[0].solid == (0, 0, 0, 0, 0, 0)
    np.testing.assert_allclose(lib.patches[1].solid, (0.25, 0.125, 0, 0.75, 0.375, 0.45), atol=1e-6)
    # Version 2 stores it exactly.
    lib = make_small_library()
    prop = lib.patches[1]
    prop.solid = (0.1, 0.05, 0.0, 0.9, 0.45, 0.4)
    lib.set_patch(1, prop)
    back = motionpatch.Library.from_bytes(lib.to_bytes(), "v2")
    assert back.patches[1].solid == pytest.approx((0.1, 0.05, 0.0, 0.9, 0.45, 0.4))
    bad = back.patches[1]
    bad.solid = (0.9, 0.0, 0.0, 0.1, 0.4, 0.4)
    back.set_patch(1, bad)
    with pytest.raises(Error, match="solid must be finite with min <= max"):
        back.to_bytes()


def as_version_1(data: bytes) -> bytes:
    """The same library as format version 1 wrote it: patch field records of
    16 bytes (no solid), version 1 in the header."""
    out = []
    for tag, flags, offset, size, _ in chunks(data):
        body = data[offset:offset + size]
        if tag == b"PTCH":
            pos = 0
            for _ in range(2):  # name, motion type
                n = struct.unpack_from("<I", body, pos)[0]
                pos += 4 + n
            assert struct.unpack_from("<I", body, pos)[0] == 40
            body = body[:pos] + struct.pack("<I", 16) + body[pos + 4:pos + 4 + 16] + body[pos + 4 + 40:]
        out.append((tag, flags, body))
    table_end = HEADER + CHUNK_ENTRY * len(out)
    blob, entries, at = b"", b"", table_end
    for tag, flags, body in out:
        pad = (-at) % 8
        blob += b"\0" * pad
        at += pad
        entries += struct.pack("<4sIQQ", tag, flags, at, len(body))
        blob += body
        at += len(body)
    payload = entries + blob
    head = data[:8] + struct.pack("<IIQII", 1, len(out), len(payload), zlib.crc32(payload) & 0xFFFFFFFF, 0)
    return head + payload


def test_version_1_props_take_their_solid_from_build_info():
    # A merged library's build_info nests the prop builder's record (with
    # "prop_in_patch") as escaped JSON; version-1 files find it there.
    import json
    lib = make_small_library()
    prop = lib.patches[1]
    prop.solid = (0.2, 0.1, 0.0, 0.8, 0.4, 0.45)
    lib.set_patch(1, prop)
    inner = json.dumps({"builder": "props", "patch": "bench", "kind": "prop",
                        "prop_in_patch": [0.2, 0.1, 0, 0.8, 0.4, 0.45]})
    lib.build_info = json.dumps({"library": json.dumps({"builder": "tile"}), "added": inner})
    v1 = as_version_1(lib.to_bytes())
    back = motionpatch.Library.from_bytes(v1, "old.mpl")
    assert struct.unpack_from("<I", v1, 8)[0] == 1
    assert back.patches[1].solid == pytest.approx((0.2, 0.1, 0.0, 0.8, 0.4, 0.45))
    assert back.patches[0].solid == (0, 0, 0, 0, 0, 0)
    # Without the record: the builders' default rule.
    lib.build_info = "{}"
    back = motionpatch.Library.from_bytes(as_version_1(lib.to_bytes()), "old.mpl")
    assert back.patches[1].solid == pytest.approx((0.25, 0.125, 0.0, 0.75, 0.375, 0.45))


def test_wrong_magic_and_short_files():
    data = make_small_library().to_bytes()
    with pytest.raises(Error, match="wrong magic"):
        motionpatch.Library.from_bytes(b"PK\x03\x04" + data[4:], "x.mpl")
    with pytest.raises(Error, match="x.mpl: not a patch library.*header"):
        motionpatch.Library.from_bytes(data[:10], "x.mpl")
    with pytest.raises(Error, match="shorter"):
        motionpatch.Library.from_bytes(b"", "x.mpl")


def test_newer_version_is_refused_clearly():
    data = bytearray(make_small_library().to_bytes())
    data[8:12] = struct.pack("<I", 5)
    with pytest.raises(Error, match=r"new.mpl: patch library format version 5 is newer.*up to version 4"):
        motionpatch.Library.from_bytes(bytes(data), "new.mpl")


def test_truncated_and_trailing_bytes(tmp_path):
    data = make_small_library().to_bytes()
    path = tmp_path / "cut.mpl"
    path.write_bytes(data[:-100])
    with pytest.raises(Error, match=f"{path}: truncated"):
        motionpatch.load_library(str(path))
    with pytest.raises(Error, match="unexpected bytes after the end"):
        motionpatch.Library.from_bytes(data + b"\0", "x")


def test_every_single_bit_flip_is_caught():
    data = make_small_library(frames=6).to_bytes()
    rng = np.random.default_rng(1)
    for pos in rng.choice(np.arange(HEADER, len(data)), size=200, replace=False):
        bad = bytearray(data)
        bad[pos] ^= 1 << int(rng.integers(8))
        with pytest.raises(Error, match="checksum mismatch"):
            motionpatch.Library.from_bytes(bytes(bad), "flip.mpl")


def test_random_truncations_never_crash():
    data = make_small_library(frames=12, seed=3).to_bytes()
    for n in list(range(0, 64)) + list(range(64, len(data), 7)):
        with pytest.raises(Error):
            motionpatch.Library.from_bytes(data[:n], "cut")


def test_resealed_corruption_gives_errors_or_valid_libraries():
    """Random byte edits with a recomputed checksum reach the parser and the
    validator: they must give an mp::Error or a library that validates,
    never a crash or a hang."""
    data = make_small_library(frames=12, seed=3).to_bytes()
    rng = np.random.default_rng(2)
    outcomes = {"error": 0, "ok": 0}
    for _ in range(400):
        bad = bytearray(data)
        for _ in range(int(rng.integers(1, 4))):
            pos = int(rng.integers(HEADER, len(bad)))
            bad[pos] = int(rng.integers(256))
        try:
            lib = motionpatch.Library.from_bytes(reseal(bad), "fuzz")
        except Error:
            outcomes["error"] += 1
        else:
            lib.validate()
            lib.to_bytes()
            outcomes["ok"] += 1
    assert outcomes["error"] > 50


def test_out_of_range_indices_are_rejected_on_load():
    lib = make_small_library()
    data = lib.to_bytes()
    # Find the first connection record inside the tile's PTCH chunk: locate it
    # by its known field values (entry 0, exit 0, first 0, count 3, jumps 0).
    record = struct.pack("<iiiii", 0, 0, 0, 3, 0)
    pos = data.index(record)
    for field, value, message in [(0, 7, "entry 7 outside"), (1, -1, "exit -1 outside"),
                                  (3, 99, "samples 0\\+99 outside")]:
        bad = bytearray(data)
        struct.pack_into("<i", bad, pos + 4 * field, value)
        with pytest.raises(Error, match=f"bad.mpl: patch 0 'walk tile': connection 0: {message}"):
            motionpatch.Library.from_bytes(reseal(bad), "bad.mpl")
    # A sample frame beyond the motion.
    bad = bytearray(data)
    sample = struct.pack("<i", 5) + struct.pack("<f", np.float32(np.linspace(0.1, 1.5, 6)[5]))
    spos = data.index(sample)
    struct.pack_into("<i", bad, spos, 6)
    with pytest.raises(Error, match="sample 5: frame 6 outside the motion's 6 frames"):
        motionpatch.Library.from_bytes(reseal(bad), "bad.mpl")


def test_unknown_chunks_optional_skipped_required_refused():
    data = make_small_library().to_bytes()
    tag, flags, offset, size, entry = chunks(data)[0]
    assert tag == b"INFO"
    skipped = bytearray(data)
    skipped[entry:entry + 4] = b"ZZZZ"
    lib = motionpatch.Library.from_bytes(reseal(skipped), "later.mpl")
    assert lib.build_info == "" and lib.patch_count == 2
    required = bytearray(skipped)
    struct.pack_into("<I", required, entry + 4, 1)
    with pytest.raises(Error, match="'ZZZZ': required chunk unknown"):
        motionpatch.Library.from_bytes(reseal(required), "later.mpl")


def test_longer_records_from_a_later_version_are_read():
    """A later version may append fields to a record; this reader keeps the
    fields it knows. Rebuild the tile chunk with 4 extra bytes per sample."""
    lib = make_small_library()
    data = lib.to_bytes()
    tile = chunks(data)[4]
    body = data[tile[2]:tile[2] + tile[3]]
    samples = lib.patches[0].samples
    tail = struct.pack("<II", len(samples), 16) + b"".join(
        struct.pack("<ifff", s["frame"], s["x"], s["y"], s["yaw"]) for s in samples)
    # Version 3: the (empty) solids table follows the samples; version 4: the
    # (empty) sample recipe and recipe run tables.
    solids = struct.pack("<II", 0, 24) + struct.pack("<IIII", 0, 40, 0, 48)
    assert body.endswith(tail + solids)
    longer = struct.pack("<II", len(samples), 20) + b"".join(
        struct.pack("<ifffI", s["frame"], s["x"], s["y"], s["yaw"], 0xABCD) for s in samples)
    new_body = body[:-len(tail + solids)] + longer + solids
    # Re-assemble: same chunks, the tile chunk replaced (offsets recomputed).
    parts = []
    for i, (tag, flags, offset, size, _) in enumerate(chunks(data)):
        parts.append((tag, flags, new_body if i == 4 else data[offset:offset + size]))
    out = bytearray(data[:HEADER])
    table_end = HEADER + CHUNK_ENTRY * len(parts)
    pos, table, blob = table_end, b"", b""
    for tag, flags, chunk in parts:
        pad = (-pos) % 8
        blob += b"\0" * pad
        pos += pad
        table += struct.pack("<4sIQQ", tag, flags, pos, len(chunk))
        blob += chunk
        pos += len(chunk)
    out += table + blob
    struct.pack_into("<Q", out, 16, len(out) - HEADER)
    back = motionpatch.Library.from_bytes(reseal(out), "v1.1.mpl")
    np.testing.assert_array_equal(back.patches[0].samples, samples)


def test_save_validates_and_writes_atomically(tmp_path):
    lib = make_small_library()
    tile = lib.patch(0)
    conns = tile.connections
    conns["exit"][0] = 5
    tile.connections = conns
    lib.set_patch(0, tile)
    path = tmp_path / "x.mpl"
    path.write_bytes(b"old")
    with pytest.raises(Error, match="save_library: patch 0 'walk tile': connection 0: exit 5 outside 0..1"):
        lib.save(str(path))
    assert path.read_bytes() == b"old"  # untouched
    assert [p.name for p in tmp_path.iterdir()] == ["x.mpl"]  # no temporary left
    with pytest.raises(Error):
        make_small_library().save(str(tmp_path / "missing" / "x.mpl"))


def test_python_construction_errors_are_clear():
    names, parents, offsets = ["a", "b"], [-1, 0], np.zeros((2, 3))
    rot = np.zeros((4, 2, 4), np.float32)
    rot[..., 0] = 1
    with pytest.raises(Error, match="root_offsets must be frames x 3"):
        motionpatch.Library.from_arrays(names, parents, offsets, 30.0, rot, np.zeros((3, 3)))
    with pytest.raises(Error, match="rotations must be frames x 2 x 4"):
        motionpatch.Library.from_arrays(names, parents, offsets, 30.0, rot[:, :1], np.zeros((4, 3)))
    with pytest.raises(Error, match="patch kind must be"):
        motionpatch.Patch("x", kind="stairs")
    entries = np.zeros(1, dtype=motionpatch.PORTAL_DTYPE)
    entries["pose_frame"] = 4
    bad = motionpatch.Patch("x", entries=entries)
    with pytest.raises(Error, match="entry 0: pose frame 4 outside the motion's 4 frames"):
        motionpatch.Library.from_arrays(names, parents, offsets, 30.0, rot, np.zeros((4, 3)), patches=[bad])


def test_read_access_and_views():
    lib = make_small_library(frames=6)
    m = lib.motion
    assert m.frame_count == 6 and m.fps == 30.0
    assert m.joint_names == ["Hips", "Spine", "Head"]
    assert not m.rotations.flags.writeable
    np.testing.assert_allclose(np.linalg.norm(m.rotations, axis=-1), 1.0, rtol=1e-6)
    tile = lib.patches[0]
    assert tile.entries.dtype == motionpatch.PORTAL_DTYPE
    assert tile.samples["frame"].tolist() == list(range(6))
    assert "walk tile" in repr(tile)
    # Dicts of columns work as input too; missing fields keep defaults.
    p = motionpatch.Patch("d", samples={"frame": [0, 1], "x": [0.5, 0.6]})
    assert p.samples["y"].tolist() == [0.0, 0.0]
    e = motionpatch.Patch("e", entries={"pose_frame": [1]}).entries
    assert e["partner"].tolist() == [-1] and e["face"].tolist() == [-1]
