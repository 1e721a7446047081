"""Gzip-compressed BVH files (`.bvh.gz`): decompressed in memory, with a
bounded size, and parsed by the core's one strict BVH parser (parse_bvh),
so a compressed take reads exactly as the same take uncompressed.

The core reads plain files itself (in parallel); lists that hold a
compressed file are read here, one file at a time, with the same rules:
mocap.load_bvh's joining and mocap.read_takes's unit guess (one scale per
skeleton, +Y up)."""
from __future__ import annotations

import gzip
import os
import zlib

import numpy as np

from . import _core

#: The most text one compressed BVH file may decompress to (the one limit;
#: a larger take is refused before it is held in memory).
MAX_BVH_TEXT_BYTES = 1 << 30
_CHUNK = 1 << 20
SUFFIX = ".bvh.gz"


def is_compressed(path) -> bool:
    return os.fspath(path).lower().endswith(SUFFIX)


def is_bvh_name(name: str) -> bool:
    """A file name a BVH folder search picks up: `.bvh` or `.bvh.gz`."""
    return name.lower().endswith(".bvh") or is_compressed(name)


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


def load_files(files, scale: float, position_mode: str, fps: float | None) -> _core.Database:
    """mocap.load_bvh for a list holding compressed files: each read, resampled
    to `fps` if given, and appended in order (the core's join checks)."""
    db = None
    for f in files:
        part = read_bvh(f, scale, position_mode)
        if fps:
            part = part.resample(fps)
        if db is None:
            db = part
        else:
            db.append(part)
    return db


def read_takes(files, scale: float | None, position_mode: str) -> list:
    """mocap.read_takes for a list holding compressed files: [(Database in
    metres, +Y up, guess dict)] per file, files of one skeleton sharing the
    median of their scales, as the core's read_bvh_units does. One
    difference: with a position rule given and no scale, the scale is
    guessed under the guessed rule (the core's guess_units binding takes no
    rule), so it can differ where the given rule contradicts the guess."""
    texts = [read_text(f) for f in files]
    guesses = [_guess(text, os.fspath(f), scale, position_mode) for f, text in zip(files, texts)]
    _share_scales(guesses)
    out = []
    for f, text, (g, _) in zip(files, texts, guesses):
        # The core's order (read at scale 1, position rule, +Y up, then scale):
        # the same arithmetic, so the same numbers to the last bit.
        db = _core.parse_bvh(text, os.fspath(f), scale=1.0, position_mode=g["position_mode"])
        _make_y_up(db, g["up"], os.fspath(f))
        out.append((db.scaled(g["scale"]), g))
    return out


def _guess(text: str, source: str, scale: float | None, position_mode: str):
    """(guess dict, skeleton key) of one take read raw (scale 1, 'replace')."""
    raw = _core.parse_bvh(text, source, scale=1.0, position_mode="replace")
    key = (tuple(raw.joint_names), tuple(int(p) for p in raw.parents),
           np.asarray(raw.skeleton.offsets).tobytes(), np.nan_to_num(np.asarray(raw.skeleton.end_sites)).tobytes())
    try:
        g = dict(_core.guess_units(raw))
    except _core.MotionPatchError:
        if not scale:
            raise
        g = {"source": source, "scale": scale, "estimate": scale, "unit": "given", "up": "+Y",
             "position_mode": "replace", "body_height_m": 0.0, "evidence": [], "description": "given scale",
             "position_note": "position channels replace OFFSET (Blender's rule; not guessed)"}
    if position_mode != "auto":
        g["position_mode"] = position_mode
        g["position_note"] = f"position rule given ({position_mode})"
    if scale:
        g["body_height_m"] *= scale / g["scale"]
        g["scale"], g["unit"] = scale, "given"
    return g, key


def _share_scales(guesses) -> None:
    groups: dict = {}
    for g, key in guesses:
        groups.setdefault(key, []).append(g)
    for group in groups.values():
        shared = sorted(g["scale"] for g in group)[len(group) // 2]
        for g in group:
            g["body_height_m"] *= shared / g["scale"]
            g["scale"] = shared


def _make_y_up(db: _core.Database, up: str, source: str) -> None:
    """The core's make_y_up on the root's translation and rotation (the
    Database's writable views). The root OFFSET cannot be turned from here,
    so a compressed take that is not +Y up with a non-zero root OFFSET is
    refused (decompressed, the core reads it)."""
    if up == "+Y":
        return
    if np.any(np.asarray(db.skeleton.offsets)[0] != 0.0):
        raise _core.MotionPatchError(f"{source}: a compressed take with up axis {up} and a non-zero root OFFSET "
                                     "cannot be turned +Y up; decompress it (gunzip) and load the .bvh")
    axis = "XYZ".index(up[1])
    sign = 1.0 if up[0] == "+" else -1.0
    src = np.zeros(3)
    src[axis] = sign
    rot = _core.quat_from_matrix(_rotation_onto_y(src)[None])[0]
    t = db.local_translations
    t[:, 0, :] = _core.quat_rotate(np.broadcast_to(rot, (len(t), 4)).copy(), t[:, 0, :].copy())
    r = db.local_rotations
    q = _core.quat_multiply(np.broadcast_to(rot, (len(r), 4)).copy(), r[:, 0, :].copy())
    r[:, 0, :] = q / np.linalg.norm(q, axis=1, keepdims=True)


def _rotation_onto_y(up: np.ndarray) -> np.ndarray:
    """The smallest rotation taking the unit axis `up` onto +Y (Eigen's
    FromTwoVectors; for -Y a half turn about X)."""
    y = np.array([0.0, 1.0, 0.0])
    if up[1] < 0:
        return np.diag([1.0, -1.0, -1.0])
    v, c = np.cross(up, y), float(up @ y)
    vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + vx + vx @ vx / (1.0 + c)
