"""Synthetic patch libraries for tests (the library room's fixtures; other
rooms may import make_small_library for a valid library without mocap)."""
from __future__ import annotations

import struct
import zlib

import numpy as np

import motionpatch


def make_small_library(frames: int = 6, seed: int | None = None) -> motionpatch.Library:
    """A valid three-joint library with one omni tile: two entries, two
    exits, three connections and their samples. With `seed` the numbers are
    random (still valid); without it they are fixed (the v1 fixture)."""
    rng = np.random.default_rng(seed if seed is not None else 0)
    names = ["Hips", "Spine", "Head"]
    parents = [-1, 0, 1]
    offsets = np.array([[0.0, 0.9, 0.0], [0.0, 0.2, 0.01], [0.0, 0.3, 0.0]])
    rot = rng.normal(size=(frames, 3, 4)).astype(np.float32)
    rot /= np.linalg.norm(rot, axis=-1, keepdims=True)
    root = np.column_stack([rng.normal(0, 0.01, frames), rng.normal(0, 0.01, frames),
                            0.9 + rng.normal(0, 0.01, frames)]).astype(np.float32)

    entries = np.zeros(2, dtype=motionpatch.PORTAL_DTYPE)
    entries["side"] = [0, 3]
    entries["x"] = [0.8, 0.0]
    entries["y"] = [0.0, 0.5]
    entries["heading"] = [np.pi / 2, 0.0]
    entries["pose_frame"] = [0, 3]
    entries["partner"] = -1
    entries["face"] = -1
    exits = np.zeros(2, dtype=motionpatch.PORTAL_DTYPE)
    exits["side"] = [2, 1]
    exits["x"] = [0.8, 1.6]
    exits["y"] = [1.6, 0.5]
    exits["heading"] = [np.pi / 2, 0.0]
    exits["pose_frame"] = [2, frames - 1]
    exits["partner"] = [0, 1]
    exits["face"] = -1
    samples = np.zeros(frames, dtype=motionpatch.SAMPLE_DTYPE)
    samples["frame"] = np.arange(frames)
    samples["x"] = np.linspace(0.1, 1.5, frames)
    samples["y"] = np.linspace(0.2, 1.4, frames)
    samples["yaw"] = rng.uniform(-np.pi, np.pi, frames) if seed is not None else np.linspace(0, 1, frames)
    conns = np.zeros(3, dtype=motionpatch.CONNECTION_DTYPE)
    conns["entry"] = [0, 1, 1]
    conns["exit"] = [0, 1, 0]
    conns["first_sample"] = [0, 3, 2]
    conns["sample_count"] = [3, frames - 3, 2]
    conns["jumps"] = [0, 0, 1]
    conns["edit_dx"] = [0.01, -0.02, 0.0]
    conns["edit_dy"] = [0.0, 0.03, 0.01]
    conns["edit_dyaw"] = [0.05, 0.0, -0.1]
    conns["valid_masks"] = [0xFFFF, 0x8000, 0x00F0]
    tile = motionpatch.Patch("walk tile", kind="tile", motion_type="walk", size=(1.6, 1.6), open_sides=0xF,
                             complete_masks=0x8000, entries=entries, exits=exits, connections=conns, samples=samples)
    prop = motionpatch.Patch("bench", kind="prop", motion_type="sit", size=(1.0, 0.5, 0.45), open_sides=0)
    return motionpatch.Library.from_arrays(names, parents, offsets, 30.0, rot, root, patches=[tile, prop],
                                           build_info='{"tile_size": 1.6, "note": "synthetic"}',
                                           sources=["synthetic_a.bvh", "synthetic_b.bvh"])


def assert_libraries_equal(a: motionpatch.Library, b: motionpatch.Library) -> None:
    assert a.build_info == b.build_info
    ma, mb = a.motion, b.motion
    assert ma.joint_names == mb.joint_names
    assert list(ma.parents) == list(mb.parents)
    np.testing.assert_array_equal(ma.skeleton.offsets, mb.skeleton.offsets)
    assert ma.skeleton.channels == mb.skeleton.channels
    assert ma.fps == mb.fps
    assert ma.sources == mb.sources
    np.testing.assert_array_equal(ma.rotations, mb.rotations)
    np.testing.assert_array_equal(ma.root_offsets, mb.root_offsets)
    assert a.patch_count == b.patch_count
    for pa, pb in zip(a.patches, b.patches):
        assert (pa.name, pa.kind, pa.motion_type, pa.size, pa.open_sides, pa.complete_masks) == \
               (pb.name, pb.kind, pb.motion_type, pb.size, pb.open_sides, pb.complete_masks)
        for field in ("entries", "exits", "connections", "samples"):
            np.testing.assert_array_equal(getattr(pa, field), getattr(pb, field), err_msg=field)


def reseal(data: bytes | bytearray) -> bytes:
    """Recompute the payload checksum (standard CRC-32, as zlib) and, from
    format version 3, the header seal (CRC-32 of header bytes 0..27 in bytes
    28..31) so a test edit reaches the parser instead of the checksum check."""
    data = bytearray(data)
    data[24:28] = struct.pack("<I", zlib.crc32(bytes(data[32:])) & 0xFFFFFFFF)  # payload after the 32-byte header
    if struct.unpack_from("<I", data, 8)[0] >= 3:
        data[28:32] = struct.pack("<I", zlib.crc32(bytes(data[:28])) & 0xFFFFFFFF)
    return bytes(data)
