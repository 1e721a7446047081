"""EXR images through motionpatch.exr_image (the OpenEXR wheel): round trip
checked by OpenEXR's own reader, NaN refused, the data window bounded by the
limits and by the file's size before anything is decoded (ported from the
native reader's tests when EXR left the native module)."""
from __future__ import annotations

import struct

import numpy as np
import pytest

from motionpatch import MotionPatchError
from motionpatch.exr_image import MAX_SIDE, read_exr, read_exr_bytes, write_exr

OpenEXR = pytest.importorskip("OpenEXR")


def test_round_trip_in_openexrs_own_reader(tmp_path):
    px = np.arange(5 * 3 * 4, dtype=np.float32).reshape(5, 3, 4) / 7
    write_exr(tmp_path / "a.exr", px, ["R", "G", "B", "A"], {"motionpatch": "test"})
    f = OpenEXR.File(str(tmp_path / "a.exr"), separate_channels=True)
    header, planes = f.header(), f.channels()
    assert header["compression"] == OpenEXR.NO_COMPRESSION and header["motionpatch"] == "test"
    for c, name in enumerate("RGBA"):
        np.testing.assert_array_equal(planes[name].pixels, px[..., c])
    back, names = read_exr(tmp_path / "a.exr")
    assert names == ["A", "B", "G", "R"]  # the file's (sorted) order
    np.testing.assert_array_equal(back[..., names.index("G")], px[..., 1])


def test_compressed_half_float_files_of_other_writers_are_read(tmp_path):
    half = (np.arange(12, dtype=np.float32).reshape(3, 4) / 11).astype(np.float16)
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    with OpenEXR.File(header, {"Y": half}) as f:
        f.write(str(tmp_path / "zip.exr"))
    px, names = read_exr(tmp_path / "zip.exr")
    assert names == ["Y"] and px.dtype == np.float32
    np.testing.assert_array_equal(px[..., 0], half.astype(np.float32))


def test_nan_is_refused(tmp_path):
    px = np.ones((4, 4, 1), np.float32)
    px[1, 2, 0] = np.nan
    write_exr(tmp_path / "map.exr", px, ["R"])
    with pytest.raises(MotionPatchError, match=r"map\.exr: pixel \(2, 1\) channel 'R' is not a finite number"):
        read_exr(tmp_path / "map.exr")


def test_bad_writes_change_nothing(tmp_path):
    target = tmp_path / "t.exr"
    with pytest.raises(MotionPatchError, match=r"t\.exr: pixels must be height x width x 2"):
        write_exr(target, np.zeros((2, 2, 3), np.float32), ["R", "G"])
    with pytest.raises(MotionPatchError, match="positive size"):
        write_exr(target, np.zeros((0, 2, 1), np.float32), ["R"])
    assert list(tmp_path.iterdir()) == []


def _good(tmp_path):
    write_exr(tmp_path / "win.exr", np.full((4, 4, 3), 0.5, np.float32), ["B", "G", "R"])
    good = (tmp_path / "win.exr").read_bytes()
    at = good.find(b"dataWindow\0box2i\0")
    assert at > 0
    return good, at + 17 + 4  # xmin, ymin, xmax, ymax (int32 each)


def _with_box(good, box_at, **values):
    b = bytearray(good)
    for k, field in enumerate(("xmin", "ymin", "xmax", "ymax")):
        if field in values:
            struct.pack_into("<i", b, box_at + 4 * k, values[field])
    return bytes(b)


def test_data_window_is_bounded_by_the_file(tmp_path):
    good, box = _good(tmp_path)
    assert read_exr_bytes(_with_box(good, box, xmax=3), "ok.exr")[0].shape == (4, 4, 3)
    # a header claiming 134 M pixels in a file of a few hundred bytes
    with pytest.raises(MotionPatchError, match=r"big\.exr: data window 33554432 x 4"):
        read_exr_bytes(_with_box(good, box, xmax=33554431), "big.exr")
    with pytest.raises(MotionPatchError, match="but the file has"):
        read_exr_bytes(_with_box(good, box, xmax=60000), "big.exr")
    # one flipped bit: 4 x 4 became 20 x 4, 8 x 4, or 4 x 3 (a cut image)
    with pytest.raises(MotionPatchError, match=r"flip\.exr: the header describes 20 x 4"):
        read_exr_bytes(_with_box(good, box, xmax=3 ^ 16), "flip.exr")
    with pytest.raises(MotionPatchError, match="the header describes 8 x 4 uncompressed pixels"):
        read_exr_bytes(_with_box(good, box, xmax=3 ^ 4), "flip.exr")
    with pytest.raises(MotionPatchError, match=r"cut\.exr: the header describes 4 x 3"):
        read_exr_bytes(_with_box(good, box, ymax=2), "cut.exr")
    # xmax - xmin + 1 overflowing 32 bits
    with pytest.raises(MotionPatchError, match=rf"wide\.exr: data window 4294967296 x 4 .* limit of {MAX_SIDE}"):
        read_exr_bytes(_with_box(good, box, xmin=-2**31, xmax=2**31 - 1), "wide.exr")


@pytest.mark.parametrize("data, message", [
    (b"", "not an OpenEXR file"),
    (b"\x76\x2f\x31\x01\x02\x10\x00\x00", "multi-part and deep"),
    (b"\x76\x2f\x31\x01\x02\x00\x00\x00channels\0chlist\0\xff\xff\xff\x7f", "larger than the file"),
    (b"\x76\x2f\x31\x01\x02\x00\x00\x00\0", "lacks channels, compression or dataWindow"),
    (b"\x76\x2f\x31\x01\x02\x00\x00\x00\xff\xfe\0", "not UTF-8 text"),
])
def test_malformed_headers_name_the_file(data, message):
    with pytest.raises(MotionPatchError, match=rf"^bad\.exr: .*{message}"):
        read_exr_bytes(data, "bad.exr")


def test_missing_file_names_it(tmp_path):
    with pytest.raises(MotionPatchError, match=r"none\.exr: cannot read EXR"):
        read_exr(tmp_path / "none.exr")
