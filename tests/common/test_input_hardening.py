"""Issue #18 (native side) through the Python API: text that is not UTF-8
and old Mac line ends in BVH files, frame time and resampling rate bounds,
the library header seal, NaN in EXR layout maps, a NaN cell size. Every case
failed before: UnicodeDecodeError without the file name, silently ignored
fps, a library loading with fewer patches, NaN pixels becoming walkable."""
from __future__ import annotations

import math

import numpy as np
import pytest

import motionpatch
from motionpatch import MotionPatchError
from crowd_fixtures import synthetic_library

GOOD = (
    "HIERARCHY\nROOT Hips\n{{\nOFFSET 0 0 0\nCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
    "JOINT {name}\n{{\nOFFSET 0 10 0\nCHANNELS 3 Zrotation Xrotation Yrotation\nEnd Site\n{{\nOFFSET 0 5 0\n}}\n}}\n}}\n"
    "MOTION\nFrames: 2\nFrame Time: {ft}\n1 2 3 10 20 30 5 6 7\n1.5 2.5 3.5 11 21 31 5 6 7\n"
)


def bvh_text(name="Spine", ft="0.033333"):
    return GOOD.format(name=name, ft=ft)


def write(tmp_path, name, data: bytes):
    p = tmp_path / name
    p.write_bytes(data)
    return p


@pytest.mark.parametrize("label,data,what", [
    ("latin1", bvh_text("H\u00fcfte").encode("latin-1"), ":6: joint name 'H\\xFCfte' is not UTF-8"),
    ("utf16", bvh_text().encode("utf-16"), ":1: the file is UTF-16"),
    ("utf16be", bvh_text().encode("utf-16-be"), ":1: the file contains NUL bytes"),
    ("garbage", b"\x80\xfe\xff\x00garbage" * 10, ":1:"),
    ("garbage_token", b"HIERARCHY\nROOT Hips\n{\n\xff\xfe 1 2\n", ":4: expected 'OFFSET', found '\\xFF\\xFE'"),
])
def test_non_utf8_bvh_is_a_motionpatch_error_naming_the_file(tmp_path, label, data, what):
    path = write(tmp_path, f"{label}.bvh", data)
    with pytest.raises(MotionPatchError) as info:
        db = motionpatch.load_bvh(path)
        db.joint_names  # (the old code failed here or in the message: UnicodeDecodeError)
    msg = str(info.value)
    assert msg.startswith(str(path)), msg
    assert what in msg, msg


def test_utf8_names_still_read(tmp_path):
    path = write(tmp_path, "utf8.bvh", bvh_text("H\u00fcfte").encode("utf-8"))
    db = motionpatch.load_bvh(path)
    assert "H\u00fcfte" in list(db.joint_names)


def test_cr_only_line_ends_read_like_lf(tmp_path):
    lf = motionpatch.load_bvh(write(tmp_path, "lf.bvh", bvh_text().encode()))
    cr = motionpatch.load_bvh(write(tmp_path, "cr.bvh", bvh_text().replace("\n", "\r").encode()))
    assert list(cr.joint_names) == list(lf.joint_names)
    np.testing.assert_array_equal(cr.local_rotations, lf.local_rotations)
    np.testing.assert_array_equal(cr.local_translations, lf.local_translations)
    bad = bvh_text().replace("1.5 2.5", "1.5 x").replace("\n", "\r").encode()
    with pytest.raises(MotionPatchError, match=r"cr_bad\.bvh:20:"):
        motionpatch.load_bvh(write(tmp_path, "cr_bad.bvh", bad))


@pytest.mark.parametrize("ft", ["1e300", "11", "0.00001"])
def test_frame_time_outside_the_range_is_refused(tmp_path, ft):
    path = write(tmp_path, "ft.bvh", bvh_text(ft=ft).encode())
    with pytest.raises(MotionPatchError, match=r"ft\.bvh:18: frame time .* is outside 0\.0001 \.\. 10 s"):
        motionpatch.load_bvh(path)


@pytest.mark.parametrize("fps", [math.nan, -1.0, 1e9, math.inf])
def test_bad_resampling_rate_is_refused(tmp_path, fps):
    path = write(tmp_path, "a.bvh", bvh_text().encode())
    with pytest.raises(MotionPatchError, match="target frame rate"):
        motionpatch.load_bvh(path, fps=fps)
    assert motionpatch.load_bvh(path, fps=60).frame_count == 3


def test_library_header_flip_is_an_error():
    good = synthetic_library().to_bytes()
    assert good[8] == motionpatch.LIBRARY_FORMAT_VERSION  # the header: magic, then the format version
    loaded = []
    for byte in range(12, 32):  # chunk count, payload size, payload CRC, header seal
        for bit in range(8):
            b = bytearray(good)
            b[byte] ^= 1 << bit
            try:
                motionpatch.Library.from_bytes(bytes(b), "flip.mpl")
                loaded.append((byte, bit))
            except MotionPatchError as e:
                assert str(e).startswith("flip.mpl"), str(e)
    assert loaded == []


def test_nan_pixels_in_an_exr_map_are_an_error(tmp_path):
    from motionpatch.exr_image import write_exr
    px = np.ones((4, 4, 3), np.float32)
    path = tmp_path / "map.exr"
    write_exr(path, px, ["B", "G", "R"])
    assert motionpatch.Layout.from_image(path).width == 4
    px[1, 2, 0] = np.nan
    write_exr(path, px, ["B", "G", "R"])
    with pytest.raises(MotionPatchError, match=r"map\.exr: pixel \(2, 1\) channel 'B' is not a finite number"):
        motionpatch.Layout.from_image(path)


def test_nan_cell_size_is_refused():
    lib = synthetic_library()
    layout = motionpatch.Layout.grid(3, 3, "walkable")
    layout.cell_size = float("nan")
    with pytest.raises(MotionPatchError, match="cell size nan m differs"):
        motionpatch.Crowd(lib, layout, characters=1, seed=1)


def test_no_bit_flip_of_an_exr_map_changes_its_size_or_escapes(tmp_path):
    """Every single-bit flip of a 4 x 4 map (569 bytes): either the same
    shape, or a MotionPatchError (never a map of another size, as 20 x 4 was,
    never UnicodeDecodeError from OpenEXR's message quoting the bytes).
    Pixel bytes carry no checksum in EXR, so values may change."""
    from motionpatch.exr_image import read_exr, write_exr
    src = tmp_path / "map.exr"
    write_exr(src, np.full((4, 4, 3), 0.5, np.float32), ["B", "G", "R"])
    good = src.read_bytes()
    flipped = tmp_path / "flip.exr"
    shapes, errors = set(), 0
    for i in range(len(good)):
        for bit in range(8):
            data = bytearray(good)
            data[i] ^= 1 << bit
            flipped.write_bytes(bytes(data))
            try:
                pixels, _ = read_exr(flipped)
                shapes.add(pixels.shape[:2])
            except MotionPatchError as e:
                assert str(e).startswith(str(flipped)), str(e)
                errors += 1
    assert shapes == {(4, 4)}
    assert errors > 0
