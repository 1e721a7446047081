"""scripts/blend_bytes.py reads a saved .blend's blocks by DNA struct: the
blocks tile the whole file, keyframes land in BezTriple at one fixed size per
key, F-curves in FCurve one block each (oracle: files Blender saves with a
known number of curves and keys), and a compressed file is refused."""
from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
_spec = importlib.util.spec_from_file_location("blend_bytes", ROOT / "scripts" / "blend_bytes.py")
blend_bytes = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(blend_bytes)


def _keyed(bpy, path: Path, keys: int) -> Path:
    """A file with one object, three location curves of `keys` keys each."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    ob = bpy.data.objects.new("probe", None)
    bpy.context.scene.collection.objects.link(ob)
    for f in range(keys):
        ob.location = (f, 2 * f, 3 * f)
        ob.keyframe_insert("location", frame=float(f + 1))
    bpy.ops.wm.save_as_mainfile(filepath=str(path), compress=False)
    return path


def test_keyframes_and_curves_are_counted_by_struct(tmp_path):
    bpy = pytest.importorskip("bpy")
    sizes, counts, totals = {}, {}, {}
    for keys in (10, 110, 210):
        size, count, total = blend_bytes.breakdown(_keyed(bpy, tmp_path / f"k{keys}.blend", keys))
        # Header + every block (with its header) = the file: nothing skipped or counted twice.
        assert total == (tmp_path / f"k{keys}.blend").stat().st_size
        assert sum(size.values()) + 12 == total or sum(size.values()) + 17 == total
        sizes[keys], counts[keys], totals[keys] = size, count, total
        assert count["FCurve"] == 3
        assert count["BezTriple"] == 3  # one key array per curve
    per_key = (sizes[110]["BezTriple"] - sizes[10]["BezTriple"]) / 300
    assert per_key == (sizes[210]["BezTriple"] - sizes[110]["BezTriple"]) / 300
    assert per_key == 72  # sizeof(BezTriple): 3 x 3 floats and the key's settings


def test_a_compressed_file_is_refused(tmp_path):
    bpy = pytest.importorskip("bpy")
    bpy.ops.wm.read_factory_settings(use_empty=True)
    path = tmp_path / "c.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path), compress=True)
    with pytest.raises(SystemExit, match="compressed"):
        blend_bytes.breakdown(path)


def test_not_a_blend_file_is_refused(tmp_path):
    path = tmp_path / "x.blend"
    for data in (b"not a blend file at all", b""):
        path.write_bytes(data)
        with pytest.raises(SystemExit, match="not a .blend"):
            blend_bytes.breakdown(path)
