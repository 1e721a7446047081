#!/usr/bin/env python3
"""Where a saved .blend's bytes go: the file's blocks summed by the DNA
struct they hold (BezTriple = keyframes, FCurve, NlaStrip, ...), read from
the file itself (its block headers and its own DNA1 catalogue), so the
numbers are what Blender wrote, not an estimate.

    python3 scripts/blend_bytes.py shot.blend [--top 15]

Uncompressed files only (bench_bake.py saves them so). Handles the classic
header (`BLENDER-v405`: 24-byte block headers) and Blender 5's
(`BLENDER17-01v0500`: 32-byte ones).
"""
from __future__ import annotations

import argparse
import mmap
import struct
import sys
from collections import Counter
from pathlib import Path

BHEAD_SMALL = struct.Struct("<4siQii")   # code, len, old pointer, SDNAnr, nr
BHEAD_LARGE = struct.Struct("<4siQqq")   # code, SDNAnr, old pointer, len, nr


def _header(data: bytes) -> tuple[int, bool]:
    """(offset of the first block, large block headers?)."""
    if data[:7] != b"BLENDER":
        if data[:2] == b"\x1f\x8b" or data[:4] == b"\x28\xb5\x2f\xfd":
            raise SystemExit("the file is compressed: save it uncompressed (compress=False) to measure it")
        raise SystemExit("not a .blend file (no BLENDER header)")
    if data[7:9] == b"17":  # Blender 5: BLENDER17-01v0500
        return 17, True
    if data[7:8] != b"-" or data[8:9] != b"v":
        raise SystemExit("only 64-bit little-endian .blend files are read")
    return 12, False


def blocks(data: bytes):
    """(code, SDNAnr, payload offset, length) of every block."""
    pos, large = _header(data)
    head = BHEAD_LARGE if large else BHEAD_SMALL
    while pos + head.size <= len(data):
        if large:
            code, sdna, _, length, _ = head.unpack_from(data, pos)
        else:
            code, length, _, sdna, _ = head.unpack_from(data, pos)
        yield code, sdna, pos + head.size, length
        if code == b"ENDB":
            return
        pos += head.size + length


def struct_names(dna: bytes) -> list[str]:
    """Struct index -> type name, from a DNA1 block's payload."""
    def align(p):
        return (p + 3) & ~3

    def strings(p, tag):
        if dna[p:p + 4] != tag:
            raise SystemExit(f"DNA1 block: expected {tag!r} at {p}")
        n = struct.unpack_from("<i", dna, p + 4)[0]
        p, out = p + 8, []
        for _ in range(n):
            end = dna.index(b"\0", p)
            out.append(dna[p:end].decode("latin-1"))
            p = end + 1
        return out, align(p)

    _, p = strings(4, b"NAME")  # after "SDNA"
    types, p = strings(p, b"TYPE")
    if dna[p:p + 4] != b"TLEN":
        raise SystemExit("DNA1 block: no TLEN")
    p = align(p + 4 + 2 * len(types))
    if dna[p:p + 4] != b"STRC":
        raise SystemExit("DNA1 block: no STRC")
    n = struct.unpack_from("<i", dna, p + 4)[0]
    p, names = p + 8, []
    for _ in range(n):
        type_index, fields = struct.unpack_from("<hh", dna, p)
        names.append(types[type_index])
        p += 4 + 4 * fields
    return names


def breakdown(path: Path) -> tuple[Counter, Counter, int]:
    """(bytes per struct name, blocks per struct name, file size); the
    block headers count with their block."""
    if path.stat().st_size < 12:
        raise SystemExit(f"{path}: not a .blend file ({path.stat().st_size} bytes)")
    with open(path, "rb") as f, mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ) as data:
        return _breakdown(path, data)


def _breakdown(path: Path, data) -> tuple[Counter, Counter, int]:
    _, large = _header(data)
    head = (BHEAD_LARGE if large else BHEAD_SMALL).size
    found = list(blocks(data))
    dna = next((data[o:o + n] for code, _, o, n in found if code == b"DNA1"), None)
    if dna is None:
        raise SystemExit(f"{path}: no DNA1 block (a truncated file?)")
    names = struct_names(dna)
    size, count = Counter(), Counter()
    for code, sdna, _, length in found:
        key = code.rstrip(b"\0").decode("latin-1") if code in (b"DNA1", b"ENDB", b"REND", b"TEST", b"GLOB") \
            else (names[sdna] if 0 <= sdna < len(names) else "?")
        size[key] += length + head
        count[key] += 1
    return size, count, len(data)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("blend", type=Path)
    ap.add_argument("--top", type=int, default=15)
    a = ap.parse_args(argv)
    size, count, total = breakdown(a.blend)
    print(f"{'struct':24s} {'MB':>9s} {'share':>6s} {'blocks':>10s}")
    for name, n in size.most_common(a.top):
        print(f"{name:24s} {n / 1e6:9.1f} {n / total:6.1%} {count[name]:10,d}")
    rest = total - sum(n for _, n in size.most_common(a.top))
    print(f"{'(the rest)':24s} {rest / 1e6:9.1f} {rest / total:6.1%}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
