"""Float32 OpenEXR images with named channels: the crowd's bone-animation
textures (docs/runtime.md) and layout maps.

    write_exr(path, pixels, ["R", "G", "B", "A"], {"motionpatch": "..."})
    pixels, names = read_exr(path)       # height x width x channels float32

Encoding and decoding go through the `OpenEXR` Python wheel (self-contained,
every compression; 3.5 is the oldest tested: files are decoded from bytes
already read, through its stream reader), so the native module links no image library and its
wheel loads on any Linux (docs/packaging.md). What OpenEXR does not check is
checked here, from the file's own header, before a pixel is decoded: the
data window is bounded (docs/limits.md) and must fit the file's size (a
600-byte file must not claim a gigapixel image; an uncompressed file must be
exactly its header, offset table and pixels, so one flipped bit in the data
window is caught); NaN or infinite pixels are refused.
"""
from __future__ import annotations

import io
import os
import struct
from typing import Mapping, Sequence

import numpy as np

from . import files
from ._core import MotionPatchError
from .extras import require

#: width or height [pixels]
MAX_SIDE = 65_536
#: width x height x channels (1 GiB of float32)
MAX_VALUES = 268_435_456
#: decoded pixel bytes per byte of file a compressed EXR may claim (deflate's
#: ceiling is ~1032:1); an uncompressed file must hold every pixel byte
MAX_COMPRESSION_RATIO = 1100
#: header attributes read before giving up (a real header has ~10-30)
MAX_ATTRIBUTES = 10_000

_MAGIC = b"\x76\x2f\x31\x01"
_TILED, _LONG_NAMES, _DEEP, _MULTIPART = 0x200, 0x400, 0x800, 0x1000
_NO_COMPRESSION = 0
_PIXEL_BYTES = {0: 4, 1: 2, 2: 4}  # UINT, HALF, FLOAT


def write_exr(path, pixels, channels: Sequence[str], attributes: Mapping[str, str] | None = None) -> None:
    """Write pixels (height x width x channels, any real dtype -> float32)
    uncompressed, scanline, as one unit (files.temp_file); extra string
    attributes go into the header."""
    require("OpenEXR", "writing EXR images")
    import OpenEXR
    path = os.fspath(path)
    a = np.asarray(pixels, dtype=np.float32)
    if a.ndim != 3 or a.shape[2] != len(channels):
        raise MotionPatchError(f"{path}: pixels must be height x width x {len(channels)}, not {a.shape}")
    if a.shape[0] == 0 or a.shape[1] == 0 or not channels:
        raise MotionPatchError(f"{path}: EXR image needs a positive size and channels")
    header = {"compression": OpenEXR.NO_COMPRESSION, "type": OpenEXR.scanlineimage}
    header.update({str(k): str(v) for k, v in (attributes or {}).items()})
    planes = {name: np.ascontiguousarray(a[..., c]) for c, name in enumerate(channels)}
    with files.temp_file(path, ".exr") as tmp:
        try:
            with OpenEXR.File(header, planes) as f:
                f.write(tmp)
        except (RuntimeError, ValueError, TypeError) as e:
            raise MotionPatchError(f"{path}: cannot encode EXR: {e}") from None


def read_exr(path) -> tuple[np.ndarray, list[str]]:
    """(pixels height x width x channels float32, channel names in the file's
    order); MotionPatchError naming the file for anything unreadable."""
    path = os.fspath(path)
    try:
        with open(path, "rb") as f:
            data = f.read()
    except OSError as e:
        raise MotionPatchError(f"{path}: cannot read EXR: {e.strerror or e}") from None
    return read_exr_bytes(data, path)


def read_exr_bytes(data: bytes, source: str) -> tuple[np.ndarray, list[str]]:
    """The same for a file's bytes; `source` names them in messages."""
    try:
        header = _Header.parse(data)
        header.check_size(len(data))
    except MotionPatchError as e:
        raise MotionPatchError(f"{source}: {e}") from None
    require("OpenEXR", "reading EXR images")
    pixels = _decode(data, header, source)
    _check_finite(pixels, header.channels, source)
    return pixels, list(header.channels)


class _Header:
    """What the checks need from a single-part EXR header."""

    def __init__(self):
        self.channels: list[str] = []
        self.channel_bytes = 0
        self.box = None  # (xmin, ymin, xmax, ymax)
        self.compression = None
        self.tiled = False
        self.end = 0  # offset just past the header

    @classmethod
    def parse(cls, data: bytes) -> "_Header":
        if len(data) < 8 or data[:4] != _MAGIC:
            raise MotionPatchError("not an OpenEXR file (no EXR magic number)")
        (flags,) = struct.unpack_from("<I", data, 4)
        if flags & (_DEEP | _MULTIPART):
            raise MotionPatchError("multi-part and deep EXR files are not supported: save a single-part image")
        h = cls()
        h.tiled = bool(flags & _TILED)
        at = 8
        for _ in range(MAX_ATTRIBUTES):
            if at >= len(data):
                raise MotionPatchError("unexpected end of file in the header")
            if data[at] == 0:
                h.end = at + 1
                break
            name, at = _cstring(data, at)
            kind, at = _cstring(data, at)
            size = _unpack("<i", data, at)[0]
            if size < 0 or at + 4 + size > len(data):
                raise MotionPatchError(f"header attribute '{name}' is larger than the file")
            h._attribute(name, kind, data[at + 4:at + 4 + size])
            at += 4 + size
        else:
            raise MotionPatchError(f"more than {MAX_ATTRIBUTES} header attributes")
        if h.box is None or h.compression is None or not h.channels:
            raise MotionPatchError("the header lacks channels, compression or dataWindow")
        return h

    def _attribute(self, name: str, kind: str, value: bytes) -> None:
        if name == "dataWindow" and kind == "box2i" and len(value) == 16:
            self.box = struct.unpack("<4i", value)
        elif name == "compression" and kind == "compression" and len(value) == 1:
            self.compression = value[0]
        elif name == "channels" and kind == "chlist":
            self._channel_list(value)

    def _channel_list(self, value: bytes) -> None:
        at = 0
        while at < len(value) and value[at] != 0:
            name, at = _cstring(value, at)
            pixel_type, _, _, x_sampling, y_sampling = _unpack("<iB3sii", value, at)
            at += 16
            if pixel_type not in _PIXEL_BYTES:
                raise MotionPatchError(f"channel '{name}' has unknown pixel type {pixel_type}")
            if (x_sampling, y_sampling) != (1, 1):
                raise MotionPatchError(f"channel '{name}' is subsampled ({x_sampling} x {y_sampling}): "
                                       "save every channel at full resolution")
            self.channels.append(name)
            self.channel_bytes += _PIXEL_BYTES[pixel_type]

    @property
    def size(self) -> tuple[int, int]:
        xmin, ymin, xmax, ymax = self.box
        return xmax - xmin + 1, ymax - ymin + 1  # Python ints: no overflow

    def check_size(self, file_bytes: int) -> None:
        """The data window against the limits and the file's size, before
        anything is decoded."""
        width, height = self.size
        c = len(self.channels)
        if width <= 0 or height <= 0:
            raise MotionPatchError("empty data window")
        if width > MAX_SIDE or height > MAX_SIDE or width * height * c > MAX_VALUES:
            raise MotionPatchError(f"data window {width} x {height} pixels x {c} channels is more than the limit "
                                   f"of {MAX_SIDE} pixels a side and {MAX_VALUES} values")
        pixel_data = width * height * self.channel_bytes
        raw = self.compression == _NO_COMPRESSION
        if raw and not self.tiled:
            # header, one 8-byte offset per line, then per line (y, size) and its pixels
            expected = self.end + height * 8 + height * 8 + pixel_data
            if file_bytes != expected:
                raise MotionPatchError(f"the header describes {width} x {height} uncompressed pixels, which take "
                                       f"{expected} bytes, but the file has {file_bytes}: corrupt header or "
                                       "truncated file")
        room = file_bytes * (1 if raw else MAX_COMPRESSION_RATIO)
        if pixel_data > room:
            raise MotionPatchError(f"the header claims {width} x {height} pixels ({pixel_data} bytes of pixel data) "
                                   f"but the file has only {file_bytes} bytes "
                                   f"({'uncompressed' if raw else 'compressed'}): corrupt or truncated header")


def _cstring(data: bytes, at: int) -> tuple[str, int]:
    end = data.find(b"\0", at, at + 256)  # names are at most 255 bytes (long-name files)
    if end < 0:
        raise MotionPatchError(f"unterminated name in the header at byte {at}")
    try:
        return data[at:end].decode("utf-8"), end + 1
    except UnicodeDecodeError:
        raise MotionPatchError(f"name {data[at:end][:40]!r} in the header is not UTF-8 text") from None


def _unpack(fmt: str, data: bytes, at: int):
    try:
        return struct.unpack_from(fmt, data, at)
    except struct.error:
        raise MotionPatchError("unexpected end of file in the header") from None


def _decode(data: bytes, header: _Header, source: str) -> np.ndarray:
    import OpenEXR
    width, height = header.size
    try:
        with OpenEXR.File(io.BytesIO(data), separate_channels=True) as f:
            planes = f.channels()
            pixels = np.empty((height, width, len(header.channels)), np.float32)
            for c, name in enumerate(header.channels):
                pixels[..., c] = planes[name].pixels
    except (RuntimeError, ValueError, KeyError, TypeError) as e:
        message = str(e).encode("ascii", "backslashreplace").decode()[:400]  # OpenEXR may quote file bytes
        raise MotionPatchError(f"{source}: cannot read EXR: {message}") from None
    return pixels


def _check_finite(pixels: np.ndarray, channels: Sequence[str], source: str) -> None:
    """NaN or infinite values are refused: a map or texture value must mean something."""
    bad = np.flatnonzero(~np.isfinite(pixels))
    if bad.size:
        y, x, c = np.unravel_index(bad[0], pixels.shape)
        raise MotionPatchError(f"{source}: pixel ({x}, {y}) channel '{channels[c]}' is not a finite number "
                               "(NaN or infinity)")
