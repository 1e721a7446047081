"""Regression: a prop moved onto cells where characters stand (or are
committed to enter) blocks every tile connection out of their entry. They
used to hit "dead end: character ... has no move"; now they walk out
through the blocked connection (stats["prop_block_escapes"]) and the crowd
goes on without dead ends."""
from __future__ import annotations

import motionpatch as mp
from props_fixtures import props_library, real_tile  # noqa: F401  (fixtures)


def test_move_prop_onto_standing_characters_is_no_dead_end(props_library):
    lib, _ = props_library
    escapes = 0
    for x0, y0, chars in [(6.4, 6.4, 30), (4.0, 4.0, 100), (6.4, 3.2, 100)]:
        layout = mp.Layout.grid(8, 8)
        layout.add_prop("row", "hurdles", x0, y0, 0.0, periods=1)
        crowd = mp.Crowd(lib, layout, characters=chars, seed=1, measure=False)
        crowd.step(1, poses=False)
        crowd.move_prop(0, 3.0, 5.2, 0.1)  # onto cells (1, 3) and its neighbours, occupied
        crowd.step(60, poses=False)
        s = crowd.stats
        assert s["dead_ends"] == 0 and s["prop_moves"] == 1
        escapes += s["prop_block_escapes"]
    assert escapes >= 1  # the case this guards was met (it failed before)
