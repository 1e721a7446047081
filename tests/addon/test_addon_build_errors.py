"""The add-on's Build Library fails in words, as `motionpatch build-tile`
does, when the takes make a tile no layout can use, and writes nothing."""
from __future__ import annotations

import pytest

from addon_fixtures import addon, blank, bpy  # noqa: F401
from tiles_fixtures import straight_walk_bvh


def test_build_of_straight_takes_reports_the_missing_turns_and_keeps_the_old_library(blank, tmp_path):
    s = blank.scene.motion_patches
    for i, (d, y0) in enumerate([(1, 0.3), (1, 0.9), (1, 1.3), (-1, 0.5), (-1, 1.1)]):
        path = tmp_path / f"straight_{i}.bvh"
        path.write_text(straight_walk_bvh(d, y0 + 0.05 * i))
        src = s.sources.add()
        src.filepath, src.motion_type = str(path), 'WALK'
    s.guess_units = False  # the synthetic walkers (no legs to guess from) are in metres
    s.unit_scale = 1.0
    library = tmp_path / "old.mpl"
    library.write_bytes(b"the library of an earlier build")
    s.library_path = str(library)
    with pytest.raises(RuntimeError) as e:  # bpy.ops raises on an ERROR report
        bpy.ops.motion_patches.build()
    msg = str(e.value)
    assert "Build failed" in msg and "no layout can use it" in msg and "all takes are straight" in msg.lower()
    assert "turning takes" in msg
    assert library.read_bytes() == b"the library of an earlier build"
    assert s.build_stage == "failed" and s.summary == "" and not s.building
