"""Parameter structs cross the bindings one way (native/bindings/params.h):
keywords named like the C++ fields, the C++ defaults for the rest, and an
error naming the field for an unknown key or a wrong value. Also the one row
rule of layouts (runtime/layout.h, prop_patch_indices) and the crowd's
measured state size, on synthetic libraries."""
from __future__ import annotations

import numpy as np
import pytest

import motionpatch as mp
from motionpatch import _core, props_connect
from crowd_fixtures import synthetic_lib, synthetic_library  # noqa: F401  (fixtures)
from test_crowd_props_synthetic import simple_patch

Error = mp.MotionPatchError


def core_crowd(lib, **params):
    layout = mp.Layout.grid(4, 4)
    return _core.CrowdCore(lib, layout.types, layout.resolve_tiles(lib), 0.0, 0.0, **params)


def test_crowd_params_by_field_name_with_the_cpp_defaults(synthetic_lib):
    a = core_crowd(synthetic_lib, characters=3, seed=5)
    b = core_crowd(synthetic_lib, characters=3, seed=5, avoidance_radius=0.4, threads=1, measure=True,
                   blend_halflife=0.07, behaviour="wander")  # the CrowdParams initialisers, spelled out
    ra, rb = (np.zeros((3, 40, a.joints, 4), np.float32) for _ in range(2))
    a.step(40, ra, None)
    b.step(40, rb, None)
    assert np.array_equal(ra, rb) and np.abs(ra).sum() > 0
    assert a.characters == 3


@pytest.mark.parametrize("params, message", [
    ({"characters": 2, "speed": 1.0}, r"crowd parameters: unknown parameter 'speed' \(known: characters, seed,"),
    ({"characters": "many"}, r"crowd parameters: 'characters' cannot be 'many' \(str\); expected a whole number"),
    ({"characters": 2, "measure": "yes"}, r"'measure' cannot be 'yes' \(str\); expected True or False"),
    ({"characters": 2, "behaviour": "flock"}, r"behaviour must be 'wander' or 'goal', not 'flock'"),
])
def test_bad_crowd_params_name_the_field(synthetic_lib, params, message):
    with pytest.raises(Error, match=message):
        core_crowd(synthetic_lib, **params)


def test_bad_tile_and_prop_params_name_the_field(synthetic_lib):
    db = _core.rest_database(_core.make_skeleton(["a", "b"], [-1, 0], np.array([[0, 1.0, 0], [0, 0.5, 0]])))
    with pytest.raises(Error, match=r"tile parameters: unknown parameter 'sise' \(known: size, name,"):
        _core.build_tile(db, sise=1.6)
    with pytest.raises(Error, match=r"tile parameters: 'max_jumps' cannot be 1.5 \(float\); expected a whole number"):
        _core.build_tile(db, max_jumps=1.5)
    box = _core.props.PropBox(0, 0, 0.2, 1, 1, 0.4, 0)
    with pytest.raises(Error, match=r"prop parameters: unknown parameter 'margins' \(known: name, motion_type,"):
        _core.props.build_prop_patch(db, [(0, box, [])], margins=0.3)
    with pytest.raises(Error, match=r"connect options: unknown parameter 'threshold' \(known: max_position_edit,"):
        props_connect.connect_prop(synthetic_lib, mp.Layout.grid(2, 2), ("p", 0, 0.0, 0.0, 0.0), threshold=1.0)


def test_prop_patch_indices_is_the_row_rule():
    lib = synthetic_library()
    tiles = lib.patch_count
    for p in (simple_patch("stool", "prop"), simple_patch("fence.lower", "extensible_end"),
              simple_patch("fence.middle", "extensible_middle"), simple_patch("fence.upper", "extensible_end"),
              simple_patch("lone.lower", "extensible_end"), simple_patch("lone.upper", "extensible_end")):
        lib.add_patch(p)
    # the stool, the fence's lower end; neither the fence's upper end nor a row without a middle
    assert _core.prop_patch_indices(lib) == [tiles, tiles + 1]
    layout = mp.Layout.grid(4, 4)
    layout.props = [mp.LayoutProp(name="f", patch="fence", x=1.0, y=1.0)]
    assert layout.resolve_props(lib)[0][1] == tiles + 1
    layout.props = [mp.LayoutProp(name="l", patch="lone.lower", x=1.0, y=1.0)]
    with pytest.raises(Error, match=r"is a extensible_end patch, not a prop patch \(the library's prop patches are "
                                    r"\['fence.lower', 'stool'\]\)"):
        layout.resolve_props(lib)


def test_bytes_per_character_counts_the_state_held(synthetic_lib):
    small, big = core_crowd(synthetic_lib, characters=1, seed=1), core_crowd(synthetic_lib, characters=50, seed=1)
    J = small.joints
    for c in (small, big):
        c.step(5, None, None)
        # at least the two last output poses and the rotation/position offsets of every joint (float32)
        assert c.bytes_per_character >= 4 * (2 * J * 4 + 2 * (J + 1) * 3)
    assert abs(big.bytes_per_character - small.bytes_per_character) < 0.5 * small.bytes_per_character
