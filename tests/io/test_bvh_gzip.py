"""Gzip-compressed BVH (`.bvh.gz`, motionpatch.bvh_gzip): a compressed take
reads exactly as the same take plain (the core's reader of the plain file is
the oracle), everywhere a BVH path is taken; a bad, truncated or oversized
stream is a MotionPatchError naming the file."""
from __future__ import annotations

import gzip
import json

import numpy as np
import pytest

import motionpatch as mp
from motionpatch import bvh_gzip, cli

from bvh_reference import plain_name, take_text
from io_fixtures import write_z_up

BANDAI = "bandai_namco/dataset-2/walk/dataset-2_walk_normal_001.bvh"
BANDAI_2 = "bandai_namco/dataset-2/walk/dataset-2_walk_normal_002.bvh"
ICLONE = "cmu_iclone_dragonforged/001_14.bvh"  # position rule 'add', centimetres
CMU = "cmu_motionbuilder_fairmotion/01_01.bvh"  # another skeleton and frame rate
SFU = "sfu_motionviewer/HopOverObstacle001.bvh"  # inches, root OFFSET 0


def gzipped(src, folder):
    """A gzip copy of take `src` (plain or compressed) in `folder`
    (`NAME.bvh.gz`), and the plain copy beside it (`NAME.bvh`)."""
    folder.mkdir(parents=True, exist_ok=True)
    plain = folder / plain_name(src)
    plain.write_text(take_text(src))
    packed = folder / (plain.name + ".gz")
    packed.write_bytes(gzip.compress(plain.read_bytes(), mtime=0))
    return plain, packed


def same_motion(a: mp.Database, b: mp.Database):
    assert a.joint_names == b.joint_names and a.fps == b.fps and a.position_mode == b.position_mode
    assert [t[1:] for t in a.takes] == [t[1:] for t in b.takes]
    assert np.array_equal(np.asarray(a.skeleton.offsets), np.asarray(b.skeleton.offsets))
    assert np.array_equal(a.local_rotations, b.local_rotations)
    assert np.array_equal(a.local_translations, b.local_translations)


@pytest.mark.parametrize("rel, mode", [(BANDAI, "replace"), (ICLONE, "add")])
def test_load_bvh_gz_is_the_plain_take(tmp_path, mocap_dir, rel, mode):
    plain, packed = gzipped(mocap_dir / rel, tmp_path)
    got = mp.load_bvh(packed, scale=0.01, position_mode=mode)
    same_motion(got, mp.load_bvh(plain, scale=0.01, position_mode=mode))
    assert got.takes[0][0] == str(packed)  # the take names the file it came from


def test_load_bvh_list_with_gz_joins_and_resamples_as_the_core(tmp_path, mocap_dir):
    a, a_gz = gzipped(mocap_dir / BANDAI, tmp_path / "a")
    b, _ = gzipped(mocap_dir / BANDAI_2, tmp_path / "b")
    same_motion(mp.load_bvh([a_gz, b], fps=24.0), mp.load_bvh([a, b], fps=24.0))
    same_motion(mp.load_bvh([a_gz, b]), mp.load_bvh([a, b]))


def test_read_takes_gz_guesses_as_the_core(tmp_path, mocap_dir):
    """Units, up axis, position rule and the scale shared per skeleton: the
    core's read_bvh_units over the plain files is the oracle."""
    pairs = [gzipped(mocap_dir / rel, tmp_path / str(i)) for i, rel in enumerate((BANDAI, BANDAI_2, ICLONE, CMU))]
    mixed = [pairs[0][1], pairs[1][0], pairs[2][1], pairs[3][1]]  # compressed and plain in one list
    got = mp.read_takes(mixed)
    want = mp.read_takes([p for p, _ in pairs])
    for (db, g), (ref, rg), path in zip(got, want, mixed):
        same_motion(db, ref)
        for key in ("scale", "unit", "up", "position_mode", "estimate"):
            assert g[key] == rg[key], (path, key)
        assert g["source"] == str(path)
    # A given rule and a guessed scale: guessed under the given rule (iClone's 'add', the others 'replace').
    for mode, picked in (("add", [2]), ("replace", [0, 1, 3])):
        for (db, g), (ref, rg) in zip(mp.read_takes([mixed[k] for k in picked], position_mode=mode),
                                      mp.read_takes([pairs[k][0] for k in picked], position_mode=mode)):
            assert g["position_mode"] == mode and g["scale"] == rg["scale"] and g["unit"] == rg["unit"]
            same_motion(db, ref)
    given = mp.read_takes(mixed, scale=0.02, position_mode="replace")
    for (db, g), (ref, _) in zip(given, mp.read_takes([p for p, _ in pairs], scale=0.02, position_mode="replace")):
        assert g["scale"] == 0.02 and g["unit"] == "given" and g["position_mode"] == "replace"
        same_motion(db, ref)


def z_up_take(mocap_dir, path, root_offset=None):
    """A Z-up BVH written at `path` (inches) from the SFU take; with
    `root_offset`, the root's OFFSET line set to it (the Hips off the origin)."""
    db, _ = mp.read_takes(mocap_dir / SFU)[0]
    write_z_up(db, path, 0.0254)
    if root_offset is not None:
        lines = path.read_text().split("\n")
        first = next(i for i, line in enumerate(lines) if line.strip().startswith("OFFSET"))
        lines[first] = lines[first][: lines[first].index("OFFSET")] + "OFFSET " + " ".join(map(str, root_offset))
        path.write_text("\n".join(lines))
    packed = path.with_name(path.name + ".gz")
    packed.write_bytes(gzip.compress(path.read_bytes()))
    return packed


@pytest.mark.parametrize("root_offset, mode", [(None, None), ((3.5, -2.0, 41.0), None), ((3.5, -2.0, 41.0), "add")])
def test_z_up_gz_is_turned_to_y_up_as_the_core(tmp_path, mocap_dir, root_offset, mode):
    """Turned +Y up by the core's one rule, root OFFSET included (a non-zero
    root OFFSET was once refused for a compressed take): bit for bit the
    plain file's read."""
    plain = tmp_path / "z_up.bvh"
    packed = z_up_take(mocap_dir, plain, root_offset)
    (got, g), = mp.read_takes(packed, position_mode=mode)
    (ref, rg), = mp.read_takes(plain, position_mode=mode)
    assert g["up"] == rg["up"] == "+Z" and g["scale"] == rg["scale"]
    assert np.any(np.asarray(ref.skeleton.offsets)[0] != 0.0) == (root_offset is not None)
    same_motion(got, ref)


def test_folders_find_gz_takes(tmp_path, mocap_dir):
    _, packed = gzipped(mocap_dir / BANDAI, tmp_path / "takes")
    (tmp_path / "takes" / "notes.gz").write_bytes(gzip.compress(b"not a take"))
    found = mp.find_bvh_files(tmp_path / "takes")
    assert found == sorted([str(tmp_path / "takes" / plain_name(mocap_dir / BANDAI)), str(packed)])


def corrupt(path, how):
    data = bytearray(path.read_bytes())
    if how == "truncated":
        return bytes(data[: len(data) // 2])
    if how == "crc":
        data[-8] ^= 0xFF  # the trailer's CRC32
        return bytes(data)
    if how == "deflate":
        data[len(data) // 2: len(data) // 2 + 64] = bytes(64)
        return bytes(data)
    return path.with_suffix("").read_bytes()  # 'plain': a plain BVH file named .bvh.gz


@pytest.mark.parametrize("how", ["truncated", "crc", "deflate", "plain"])
def test_bad_gzip_is_an_error_naming_the_file(tmp_path, mocap_dir, how):
    _, packed = gzipped(mocap_dir / BANDAI, tmp_path)
    bad = tmp_path / f"bad_{how}.bvh.gz"
    bad.write_bytes(corrupt(packed, how))
    for read in (mp.load_bvh, mp.read_takes):
        with pytest.raises(mp.MotionPatchError, match="gzip") as e:
            read(bad)
        assert str(bad) in str(e.value)


def test_gz_text_over_the_limit_is_refused_before_it_is_held(tmp_path, mocap_dir, monkeypatch):
    plain, packed = gzipped(mocap_dir / BANDAI, tmp_path)
    size = plain.stat().st_size
    assert bvh_gzip.read_text(packed, limit=size) == plain.read_text()
    with pytest.raises(mp.MotionPatchError, match=f"larger than the {size - 1} bytes") as e:
        bvh_gzip.read_text(packed, limit=size - 1)
    assert str(packed) in str(e.value)
    monkeypatch.setattr(bvh_gzip, "MAX_BVH_TEXT_BYTES", size - 1)  # the one limit every reader uses
    with pytest.raises(mp.MotionPatchError, match="larger than"):
        mp.load_bvh(packed)


def test_gz_that_is_not_a_bvh_is_the_parsers_error(tmp_path):
    bad = tmp_path / "empty_motion.bvh.gz"
    bad.write_bytes(gzip.compress(b"HIERARCHY\nROOT Hips\n{\n"))
    with pytest.raises(mp.MotionPatchError) as e:
        mp.load_bvh(bad)
    assert str(bad) in str(e.value)


def test_info_command_reads_gz(tmp_path, mocap_dir, capsys):
    plain, packed = gzipped(mocap_dir / BANDAI, tmp_path)
    assert cli.main(["info", "--json", str(plain), str(packed)]) == 0
    rows = json.loads(capsys.readouterr().out)["takes"]
    assert rows[1]["file"] == str(packed)
    for key in ("frames", "fps", "joints", "root_path_length", "scale", "up"):
        assert rows[0][key] == rows[1][key], key


def test_build_tile_command_takes_gz_folders(tmp_path, mocap_dir, capsys):
    """A walk tile from compressed copies of takes equals the tile from the
    plain takes (same entries and connections)."""
    walk = mocap_dir / "bandai_namco" / "dataset-2"
    for sub in ("walk", "walk-turn-left", "walk-turn-right"):
        for src in mp.take_files(walk / sub, "*_normal_*.bvh")[:15]:
            text = take_text(src).encode()
            for kind, data, name in (("plain", text, plain_name(src)),
                                     ("gz", gzip.compress(text), plain_name(src) + ".gz")):
                (tmp_path / kind / sub).mkdir(parents=True, exist_ok=True)
                (tmp_path / kind / sub / name).write_bytes(data)
    for kind in ("plain", "gz"):
        assert cli.main(["build-tile", str(tmp_path / kind), "--out", str(tmp_path / f"{kind}.mpl"), "--json",
                         "--quiet"]) == 0
    capsys.readouterr()
    a, b = (mp.load_library(str(tmp_path / f"{k}.mpl")).patch(0) for k in ("plain", "gz"))
    assert len(a.entries) == len(b.entries) > 0 and len(a.connections) == len(b.connections) > 0
