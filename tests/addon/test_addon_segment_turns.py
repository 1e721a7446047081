"""The Crowd panel's Turns in segments setting (docs/addon.md, docs/runtime.md
"Turns inside a segment"): Off, Default and Wide become the crowd's
segment_turns and segment_turn_params (the Python API's named settings), both
in engine.make_crowd and through the Bake Crowd operator's headless path."""
from __future__ import annotations

import numpy as np
import pytest

import motionpatch
from addon_fixtures import addon, blank, bpy  # noqa: F401
from addon_props_fixtures import tile_library  # noqa: F401
from motionpatch.crowd import SEGMENT_TURN_PRESETS


def grid_settings(blank, tile_library, turns):
    from motion_patches import layout_grid
    s = blank.scene.motion_patches
    s.library_path = str(tile_library)
    s.grid_object = layout_grid.create_grid(bpy.context, 5, 5, 1.6, origin=(0.0, 0.0))
    s.characters, s.seed, s.duration = 12, 3, 1.0
    s.segment_turns = turns
    return s


@pytest.mark.parametrize("turns", ["OFF", "DEFAULT", "WIDE"])
def test_setting_makes_the_crowds_turn_options(blank, tile_library, turns):
    from motion_patches import engine, layout_grid
    s = grid_settings(blank, tile_library, turns)
    lib = motionpatch.load_library(str(tile_library))
    w, h, size, origin, kinds = layout_grid.read_grid(s.grid_object)
    crowd = engine.make_crowd(lib, engine.layout_from_cells(w, h, kinds, origin), s)
    want = SEGMENT_TURN_PRESETS[turns.lower()]
    assert crowd.segment_turns == (want is not None)
    assert crowd.segment_turn_params == (want or {})
    # The same run as the API's crowd with those keywords (and, with turns, not the run without them).
    direct = {}
    for name in {turns.lower(), "off"}:
        preset = SEGMENT_TURN_PRESETS[name]
        c = motionpatch.Crowd(lib, engine.layout_from_cells(w, h, kinds, origin), characters=12, seed=3,
                              avoidance_radius=s.avoidance_radius, segment_turns=preset is not None,
                              segment_turn_params=preset)
        c.step(48)
        direct[name] = c._core.character_destination_cells().copy()
    crowd.step(48)
    assert np.array_equal(crowd._core.character_destination_cells(), direct[turns.lower()])
    if turns != "OFF":
        assert crowd._core.segment_turn_points() > 0  # turn points were looked at: the search is on


def test_bake_crowd_operator_passes_the_setting_on(blank, tile_library, monkeypatch):
    """The headless Bake Crowd path builds its crowd from the panel's setting."""
    s = grid_settings(blank, tile_library, "WIDE")
    made = []

    class Recording(motionpatch.Crowd):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            made.append(self)

    monkeypatch.setattr(motionpatch, "Crowd", Recording)
    assert bpy.ops.motion_patches.bake_crowd() == {'FINISHED'}
    assert len(made) == 1 and made[0].segment_turns and made[0].segment_turn_params == SEGMENT_TURN_PRESETS["wide"]
    s.segment_turns = 'OFF'
    assert bpy.ops.motion_patches.bake_crowd() == {'FINISHED'}
    assert len(made) == 2 and not made[1].segment_turns
