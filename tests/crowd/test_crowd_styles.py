"""Walking styles as variation (issue 15; docs/runtime.md "Styles"): tiles
that share a motion type are its styles, each character keeps one style
drawn by weight from the seed and plays only its style's tile; one style
(or none given) is the crowd of before, bit for bit; bad weights are refused
naming the key. On the synthetic crowd library (a second style is a copy of
its tile under another name, so the two can be told apart by patch index
only)."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

import motionpatch as mp
from motionpatch import _core
from motionpatch.cli import main
from crowd_fixtures import synthetic_library


def styled_library():
    """The synthetic tile as 'walk' (style 'default') and its copy 'walk-brisk' (style 'brisk')."""
    lib = synthetic_library()
    base = lib.patch(0)
    base.name = "walk"
    lib.set_patch(0, base)
    brisk = lib.patch(0)
    brisk.name = "walk-brisk"
    lib.add_patch(brisk)
    return lib


@pytest.fixture(scope="module")
def lib():
    return styled_library()


def crowd(lib, n=40, seed=3, **kw):
    return mp.Crowd(lib, mp.Layout.grid(6, 5, "walkable"), characters=n, seed=seed, **kw)


def test_style_rule_names_the_styles(lib):
    assert mp.library_styles(lib) == ["default", "brisk"]
    p = lib.patch(0)
    for name, motion_type, style in (("walk", "walk", "default"), ("walk-feminine", "walk", "feminine"),
                                     ("walkway", "walk", "walkway"), ("run-fast", "run", "fast")):
        p.name, p.motion_type = name, motion_type
        assert _core.tile_style(p) == style


def test_weights_are_respected_within_a_binomial_bound(lib):
    n = 3000
    c = crowd(lib, n, seed=11, style_weights={"default": 1, "brisk": 3}, measure=False)
    styles = c.character_styles()
    assert c.style_names == ["default", "brisk"]
    p = 3 / 4
    brisk = int(np.sum(styles == 1))
    assert abs(brisk - n * p) <= 5 * math.sqrt(n * p * (1 - p)), brisk
    assert c.stats["styles"] == {"default": n - brisk, "brisk": brisk}
    # a zero weight: nobody
    c0 = crowd(lib, 500, seed=11, style_weights={"default": 0, "brisk": 2}, measure=False)
    assert np.all(c0.character_styles() == 1)


def test_each_character_plays_only_its_styles_tile(lib):
    c = crowd(lib, 60, seed=5, style_weights="default=1,brisk=1")
    want = np.where(c.character_styles() == 0, 0, 1)  # style index -> patch index here
    assert 10 < int(np.sum(want == 1)) < 50
    for _ in range(20):
        c.step(15, poses=False)
        assert np.array_equal(c._core.character_patches(), want)
    s = c.stats
    assert s["dead_ends"] == 0 and s["decisions"] > 60


def test_assignment_and_motion_are_deterministic_per_seed(lib):
    a = crowd(lib, 50, seed=9, style_weights={"default": 1, "brisk": 1})
    b = crowd(lib, 50, seed=9, style_weights={"default": 1, "brisk": 1})
    other = crowd(lib, 50, seed=10, style_weights={"default": 1, "brisk": 1})
    assert np.array_equal(a.character_styles(), b.character_styles())
    assert not np.array_equal(a.character_styles(), other.character_styles())
    ra, rb = a.step(60), b.step(60)
    assert np.array_equal(ra.rotations, rb.rotations) and np.array_equal(ra.root_positions, rb.root_positions)


def _without_times(stats):
    return {k: v for k, v in stats.items() if "second" not in k and k not in ("ms_per_frame", "styles")}


@pytest.mark.parametrize("weights", [{"default": 1}, {"default": 2, "brisk": 0}])
def test_one_style_is_the_crowd_of_before_bit_for_bit(lib, weights):
    plain = crowd(lib, 30, seed=4)
    styled = crowd(lib, 30, seed=4, style_weights=weights)
    rp, rs = plain.step(90), styled.step(90)
    assert np.array_equal(rp.rotations, rs.rotations)
    assert np.array_equal(rp.root_positions, rs.root_positions)
    assert _without_times(rp.stats) == _without_times(rs.stats)


@pytest.mark.parametrize("weights, words", [
    ({"feminine": 1}, "'feminine'"),
    ({"default": 1, "brisk": -1}, "'brisk'"),
    ({"default": 0, "brisk": 0}, "every weight is 0"),
    ({"default": float("nan")}, "'default'"),
    ("default=1,default=2", "'default' is given twice"),
    ("brisk=fast", "'brisk'"),
    ("brisk", "STYLE=WEIGHT"),
])
def test_bad_weights_are_refused_naming_the_key(lib, weights, words):
    with pytest.raises(mp.MotionPatchError) as e:
        crowd(lib, 5, style_weights=weights)
    assert words in str(e.value)
    assert "style" in str(e.value)


def test_unknown_style_lists_the_librarys_styles(lib):
    with pytest.raises(mp.MotionPatchError) as e:
        crowd(lib, 5, style_weights={"feminine": 1})
    assert "'default', 'brisk'" in str(e.value)


def test_repaint_reaches_every_styles_world(lib):
    c = crowd(lib, 30, seed=2, style_weights={"default": 1, "brisk": 1})
    want = np.where(c.character_styles() == 0, 0, 1)
    c.step(30, poses=False)
    c.repaint(2, 2, "forbidden")
    c.repaint(3, 2, "empty")
    for _ in range(12):
        c.step(20, poses=False)
        patches = c._core.character_patches()
        assert np.array_equal(patches, want)
    st = c.cell_state()
    assert st[2, 3, 1] == 0  # the emptied cell was vacated (it was forbidden until then)
    assert c.stats["dead_ends"] == 0
    # the base world and every style world refuse a goal nobody can reach alike, and keep the old one
    with pytest.raises(mp.MotionPatchError):
        c.set_goal((3, 2))
    c.step(20, poses=False)
    assert c.stats["dead_ends"] == 0


def test_cli_simulate_style_weights(lib, tmp_path, capsys):
    path = tmp_path / "styles.mpl"
    lib.save(str(path))
    layout = tmp_path / "layout.json"
    layout.write_text(json.dumps(mp.Layout.grid(6, 5, "walkable").to_json()))
    assert main(["simulate", "--library", str(path), "--layout", str(layout), "--characters", "400",
                 "--seconds", "1", "--style-weights", "default=1,brisk=3", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    counts = out["stats"]["styles"]
    assert set(counts) == {"default", "brisk"} and sum(counts.values()) == 400
    assert abs(counts["brisk"] - 300) <= 5 * math.sqrt(400 * 0.75 * 0.25)
    assert main(["simulate", "--library", str(path), "--layout", str(layout), "--seconds", "1",
                 "--style-weights", "brisk=-2"]) == 1
    assert "'brisk'" in capsys.readouterr().err


def test_a_style_tile_that_cannot_serve_the_layout_is_refused_naming_the_style():
    """A style tile without dead ends (the turn rule's kinds) on a corridor
    whose end cells are dead ends: the crowd is refused naming the style."""
    lib = styled_library()
    brisk = lib.patch(1)
    brisk.complete_masks = 0xFEE8  # every kind but the four dead ends
    lib.set_patch(1, brisk)
    corridor = mp.Layout.grid(4, 1, "walkable")
    mp.Crowd(lib, corridor, characters=4, style_weights={"default": 1})  # the layout's own tile serves it
    with pytest.raises(mp.MotionPatchError) as e:
        mp.Crowd(lib, corridor, characters=4, style_weights={"default": 1, "brisk": 1})
    assert "style 'brisk'" in str(e.value)
    mp.Crowd(lib, mp.Layout.grid(4, 3, "walkable"), characters=4, style_weights={"default": 1, "brisk": 1})


def stool():
    """A made-up prop patch: one entry on face 3, one exit on face 1, one straight connection."""
    def portal(face, x, frame):
        a = np.zeros(1, mp.PORTAL_DTYPE)
        for name, v in zip(mp.PORTAL_DTYPE.names, (4, face, x, 0.5, 0.0, frame, -1)):
            a[name] = v
        return a
    samples = np.zeros(24, mp.SAMPLE_DTYPE)
    samples["frame"] = np.arange(24)
    samples["x"] = np.linspace(0, 1.0, 24, endpoint=False)
    samples["y"] = 0.5
    conns = np.zeros(1, mp.CONNECTION_DTYPE)
    conns["sample_count"] = 24
    conns["valid_masks"] = 0xFFFF
    return mp.Patch(name="stool", kind="prop", motion_type="hop", size=[1.0, 1.0, 1.0], entries=portal(3, 0.0, 0),
                    exits=portal(1, 1.0, 23), connections=conns, samples=samples)


def solid_stool():
    """The stool with a solid in its middle (world [3.9, 4.1] x [3.9, 4.1] when centred on (4, 4)), small
    enough for floor motion to pass its portals (bridges in and out)."""
    p = stool()
    p.solid = (0.4, 0.4, 0.0, 0.6, 0.6, 0.45)
    return p


def inside_box(xy, box, margin=0.0):
    lx, ly, hx, hy = box
    return (xy[..., 0] > lx - margin) & (xy[..., 0] < hx + margin) & (xy[..., 1] > ly - margin) & (xy[..., 1] < hy + margin)


def style_walk(layout, weights, n=40, seconds=40, seed=1):
    """(crowd, per frame ground positions (frames, n, 2), segment kinds (frames, n), patches (frames, n))."""
    lib = styled_library()
    lib.add_patch(solid_stool())
    c = mp.Crowd(lib, layout, characters=n, seed=seed, measure=False, style_weights=weights)
    pos, kinds, patches = [], [], []
    for _ in range(int(seconds * lib.motion.fps)):
        c.step(1, poses=False)
        pos.append(c._core.ground_positions())
        kinds.append(c.segment_kinds())
        patches.append(c._core.character_patches())
    return c, np.array(pos), np.array(kinds), np.array(patches)


SOLID = (3.9, 3.9, 4.1, 4.1)


def stool_layout(with_prop=True):
    layout = mp.Layout.grid(5, 5)
    if with_prop:
        layout.add_prop("s", "stool", 4.0, 4.0, use_probability=1.0)
    return layout


def test_a_style_with_tiles_of_its_own_walks_round_the_props():
    """docs/runtime.md "Styles and props": the props of a layout are joined
    by bridges cut from the layout's tiles, so the style playing them uses
    the props; a style with tiles of its own treats them as obstacles (its
    own tile's connections through a prop are dropped) and never enters one.
    Oracle: the solid's footprint, which the same crowd without the prop
    walks through."""
    weights = {"default": 1, "brisk": 1}
    c, pos, kinds, patches = style_walk(stool_layout(), weights)
    style = c.character_styles()
    brisk = style == 1
    assert 10 < int(brisk.sum()) < 30
    s = c.stats
    assert s["dead_ends"] == 0 and s["capacity_exceeded"] == 0
    sp = s["style_props"]
    assert sp["default"]["props"] == "joined" and sp["brisk"]["props"] == "obstacles"
    # brisk is a copy of the tile: its own connections through the stool are the same ones
    assert sp["brisk"]["blocked_connections"] == sp["default"]["blocked_connections"] > 0
    # the default style uses the stool; brisk only ever plays its own tile, round the solid
    assert c.prop_stats()[0]["uses"] > 0
    assert np.any(kinds[:, ~brisk] != 0)
    assert np.all(kinds[:, brisk] == 0) and np.all(patches[:, brisk] == 1)
    assert not np.any(inside_box(pos[:, brisk], SOLID))
    # control: without the prop the same characters' paths cross the footprint
    _, free, _, _ = style_walk(stool_layout(False), weights)
    assert np.any(inside_box(free[:, brisk], SOLID))


def test_styles_with_props_are_deterministic_and_one_style_is_the_crowd_of_before():
    a = style_walk(stool_layout(), {"default": 1, "brisk": 2}, n=12, seconds=10, seed=4)
    b = style_walk(stool_layout(), {"default": 1, "brisk": 2}, n=12, seconds=10, seed=4)
    assert np.array_equal(a[1], b[1]) and np.array_equal(a[2], b[2])
    one = style_walk(stool_layout(), {"default": 1}, n=12, seconds=10, seed=4)
    lib = styled_library()
    lib.add_patch(solid_stool())
    plain = mp.Crowd(lib, stool_layout(), characters=12, seed=4, measure=False)
    pos = []
    for _ in range(int(10 * lib.motion.fps)):
        plain.step(1, poses=False)
        pos.append(plain._core.ground_positions())
    assert np.array_equal(one[1], np.array(pos))
    assert one[0].stats["style_props"]["default"]["props"] == "joined"


def test_a_moved_prop_is_an_obstacle_where_it_now_stands():
    """move_prop moves the obstacle in every style's world: after the move,
    brisk characters keep out of the new footprint (and may cross the old one)."""
    lib = styled_library()
    lib.add_patch(solid_stool())
    moved = (2.3, 2.3, 2.5, 2.5)

    def brisk_inside(move):
        c = mp.Crowd(lib, stool_layout(), characters=40, seed=2, measure=False,
                     style_weights={"default": 1, "brisk": 1})
        if move:
            c.move_prop("s", 2.4, 2.4)
        brisk = c.character_styles() == 1
        # characters already committed to a connection finish it: judge from a few seconds on
        c.step(int(3 * lib.motion.fps), poses=False)
        inside = 0
        for _ in range(int(30 * lib.motion.fps)):
            c.step(1, poses=False)
            inside += int(np.sum(inside_box(c._core.ground_positions()[brisk], moved)))
        assert c.stats["dead_ends"] == 0
        return inside

    assert brisk_inside(True) == 0
    assert brisk_inside(False) > 0  # control: the prop left where it was, brisk paths cross that spot


def _cross_style_close_frames(lib, radius, frames=240):
    c = crowd(lib, 40, seed=6, style_weights={"default": 1, "brisk": 1}, avoidance_radius=radius, measure=False)
    style = c.character_styles()
    cross = style[:, None] != style[None, :]
    close = 0
    for _ in range(frames // 2):
        c.step(2, poses=False)
        p = c._core.ground_positions()
        d = np.linalg.norm(p[:, None, :] - p[None, :, :], axis=2)
        close += int(np.sum((d < 0.4) & cross)) // 2
    return close


def test_styles_share_one_avoidance(lib):
    """Characters of different styles keep the radius from each other as
    those of one style do: with avoidance on, cross-style close pair-frames
    drop well below the count without avoidance (separate avoidance per
    style would leave them about equal)."""
    off = _cross_style_close_frames(lib, 0.0)
    on = _cross_style_close_frames(lib, 0.4)
    assert off > 50, off
    assert on < 0.5 * off, (on, off)
