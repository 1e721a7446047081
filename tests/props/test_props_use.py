"""Every prop of the props fixture is used by a default crowd (docs/props.md,
the per-prop table): the prop alone at (9.6, 6.4) m, yaw 0.3, on a 12 x 8
floor, 100 characters, seed 1, 60 s, default parameters. Before the seeker's
bridge in was checked against the others' committed motion only, the seat
and the climb box were joined and reachable but used 0 times. Closeness is
compared with the same crowd without the prop: the close encounters a prop
adds are counted per use (measured: about 28 per crossing of the row, the
same before and after the fix, the row being one lane; the single props add
none to 15), bounded at 40."""
from __future__ import annotations

import pytest

import motionpatch as mp
from props_fixtures import props_library, real_tile  # noqa: F401  (fixtures)

SECONDS, CHARACTERS = 60.0, 100


def run(lib, prop=None):
    layout = mp.Layout.grid(12, 8)
    if prop:
        name, periods = prop
        kw = {"periods": periods} if periods else {}
        layout.add_prop("p", name, 9.6, 6.4, 0.3, **kw)
    crowd = mp.Crowd(lib, layout, characters=CHARACTERS, seed=1, measure=True)
    return crowd.simulate(SECONDS, poses=False).stats


@pytest.fixture(scope="module")
def base_encounters(props_library):
    return run(props_library[0])["close_encounters"]


@pytest.mark.parametrize("prop", [("sit_box", 0), ("climb_box", 0), ("hurdle", 0), ("hurdles", 1)])
def test_every_prop_is_used_at_the_defaults(props_library, base_encounters, prop):
    lib, _ = props_library
    s = run(lib, prop)
    st = s["props"][0]
    assert st["reachable"], st
    assert st["uses"] >= 1, (prop, st)
    assert s["dead_ends"] == 0
    added = s["close_encounters"] - base_encounters
    assert added <= 40 * st["uses"], (prop, s["close_encounters"], base_encounters, st["uses"])
