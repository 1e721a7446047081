"""Gzip-compressed BVH files (`.bvh.gz`): decompressed in memory, with a
bounded size, and handed to the core as texts, so a compressed take reads
exactly as the same take uncompressed.

The core reads plain files itself (in parallel); lists that hold a
compressed file are turned into (source, text) pairs here and read by the
core's text entry points (load_bvh_texts, read_bvh_unit_texts), which apply
the very rules of the file readers (joining; units, +Y up, position rule,
one scale per skeleton). Nothing of those rules lives in Python."""
from __future__ import annotations

import gzip
import os
import zlib

from . import _core, mocap_paths

#: The most text one compressed BVH file may decompress to (the one limit;
#: a larger take is refused before it is held in memory).
MAX_BVH_TEXT_BYTES = 1 << 30
_CHUNK = 1 << 20
SUFFIX = mocap_paths.COMPRESSED_SUFFIX
is_compressed = mocap_paths.is_compressed_name
is_bvh_name = mocap_paths.is_bvh_name


def read_text(path, limit: int | None = None) -> str:
    """The BVH text of a file: plain, or decompressed from gzip, at most
    `limit` bytes (default MAX_BVH_TEXT_BYTES). MotionPatchError naming the
    file for a bad or truncated gzip stream, text over the limit, or text
    that is not UTF-8; nothing larger than the limit is held in memory."""
    path = os.fspath(path)
    limit = MAX_BVH_TEXT_BYTES if limit is None else limit
    try:
        data = _decompressed(path, limit) if is_compressed(path) else _plain(path, limit)
    except gzip.BadGzipFile as e:
        raise _core.MotionPatchError(f"{path}: not a valid gzip file ({e}); a .bvh.gz file is a BVH file "
                                     "compressed with gzip") from None
    except OSError as e:
        raise _core.MotionPatchError(f"{path}: cannot read: {e}") from None
    except (EOFError, zlib.error) as e:
        raise _core.MotionPatchError(f"{path}: not a complete gzip file ({e or 'truncated'}); "
                                     "compress the take again with gzip") from None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise _core.MotionPatchError(f"{path}: byte {e.start} is not UTF-8 text; a BVH file is text") from None


def _over(path, limit):
    return _core.MotionPatchError(f"{path}: BVH text larger than the {limit} bytes one file may hold; "
                                  "split the take into shorter files")


def _plain(path, limit) -> bytes:
    if os.path.getsize(path) > limit:
        raise _over(path, limit)
    with open(path, "rb") as f:
        return f.read()


def _decompressed(path, limit) -> bytes:
    parts, size = [], 0
    with gzip.open(path, "rb") as f:
        while chunk := f.read(_CHUNK):
            size += len(chunk)
            if size > limit:
                raise _over(path, limit)
            parts.append(chunk)
    if size == 0:
        raise _core.MotionPatchError(f"{path}: the gzip file holds no BVH text")
    return b"".join(parts)


def read_bvh(path, scale: float = 1.0, position_mode: str = "replace") -> _core.Database:
    """One file (plain or compressed) through the core's parser; the take's
    source is `path`."""
    return _core.parse_bvh(read_text(path), os.fspath(path), scale=scale, position_mode=position_mode)


def texts(files) -> list:
    """[(source, BVH text)] for `files` (plain or compressed), each bounded."""
    return [(os.fspath(f), read_text(f)) for f in files]


def load_files(files, scale: float, position_mode: str, fps: float | None) -> _core.Database:
    """mocap.load_bvh for a list holding compressed files (the core's
    load_bvh_texts: each resampled to `fps` if given, joined in order)."""
    return _core.load_bvh_texts(texts(files), scale=scale, position_mode=position_mode, target_fps=fps or 0.0)


def read_takes(files, scale: float | None, position_mode: str) -> list:
    """mocap.read_takes for a list holding compressed files (the core's
    read_bvh_unit_texts: [(Database in metres, +Y up, guess dict)] per file)."""
    return [(db, dict(g)) for db, g in _core.read_bvh_unit_texts(texts(files), scale or 0.0, position_mode)]
