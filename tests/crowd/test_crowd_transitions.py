"""Crossing between tile types at run time (issue 15): a walk block, a
transition cell, a lane of another tile type, a transition, a walk block
(tests/transition_fixtures.py, from the embedded sample). Oracles: networkx
over the runtime's own move graph (_core.layout_moves), the portals'
geometry read from the library, and a copy of the walk tile under another
name, which must play exactly like the tile itself."""
from __future__ import annotations

import json

import networkx as nx
import numpy as np
import pytest

import motionpatch as mp
from motionpatch import _core
from motionpatch.cli import main
from transition_fixtures import CROSSING_LEGEND, STEP, crossing_layout, walk_lane_library

Error = mp.MotionPatchError
LANE_CELLS = {(3, 0), (4, 0), (5, 0)}


@pytest.fixture(scope="module")
def lib():
    return walk_lane_library()[0]


def patch_names(lib):
    return [lib.patch(k).name for k in range(lib.patch_count)]


def layout_moves(lib, layout):
    return _core.layout_moves(lib, layout.types, layout.resolve_tiles(lib), *layout.origin)


def cell_ij(layout, c):
    return int(c) % layout.width, int(c) // layout.width


def test_transition_cells_take_their_turn_from_the_neighbours(lib):
    names = patch_names(lib)
    layout = crossing_layout()
    resolved = layout.resolve_tiles(lib)
    assert names[resolved[0, 2]] == "walk>lane@west" and names[resolved[0, 6]] == "walk>lane@east"
    assert names[resolved[0, 3]] == "lane" and names[resolved[1, 0]] == "walk"
    # Named in full, or by the pair the other way round, or as any transition: the same cells.
    explicit = mp.Layout.from_json({"legend": CROSSING_LEGEND | {"w": {"tile": "walk>lane@west"},
                                                                   "e": {"tile": "lane>walk"},
                                                                   "a": {"tile": "transition"}},
                                    "rows": ["..     ..", "..wrrre.."]})
    assert (explicit.resolve_tiles(lib) == resolved).all()
    anyway = mp.Layout.from_json({"legend": CROSSING_LEGEND | {"a": {"tile": "transition"}},
                                  "rows": ["..     ..", "..arrra.."]})
    assert (anyway.resolve_tiles(lib) == resolved).all()
    # A transition with walk on both sides fits no orientation: the cell is named.
    with pytest.raises(Error, match=r"layout cell \(2, 0\): transition 'walk>lane' fits no orientation.*"
                                    r"east 'walk'.*west 'walk'"):
        crossing_layout(["..     ..", "..t......"]).resolve_tiles(lib)


def test_a_transition_turned_the_wrong_way_is_an_error_naming_the_cell(lib):
    legend = CROSSING_LEGEND | {"w": {"tile": "walk>lane@east"}}
    layout = mp.Layout.from_json({"legend": legend, "rows": ["..     ..", "..wrrrt.."]})
    with pytest.raises(Error) as e:
        mp.Crowd(lib, layout, characters=1)
    text = str(e.value)
    assert "cell (2, 0)" in text and "walk>lane@east" in text and "transition cell needs both of its sides" in text
    assert "its east side meets tile 'lane'" in text or "its west side meets tile 'walk'" in text


def test_a_copy_of_the_tile_under_another_name_plays_exactly_like_the_tile(lib, tmp_path):
    """Cells of two different patches meet where their portals meet: a copy of the walk tile meets the
    walk tile everywhere, so a layout half walk, half copy is the walk layout move for move."""
    path = tmp_path / "copy.mpl"
    lib.save(str(path))
    twin = _core.load_library(str(path))
    copy = twin.patch(0)
    copy.name = "walk_copy"
    twin.add_patch(copy)
    plain = mp.Layout.grid(6, 4, "walkable", tile="walk")
    half = mp.Layout.grid(6, 4, "walkable", tile="walk")
    for j in range(4):
        for i in range(3, 6):
            half.set_cell(i, j, "walkable", "walk_copy")
    a, b = layout_moves(twin, plain), layout_moves(twin, half)
    for key in ("cell", "entry", "safe", "live", "from", "to", "conn"):
        assert np.array_equal(a[key], b[key]), key
    copy_index = twin.patch_count - 1
    assert set(np.unique(b["patch"]).tolist()) == {0, copy_index}
    wa = mp.crowd.layout_random_walk(twin, plain, 100000, 7)
    wb = mp.crowd.layout_random_walk(twin, half, 100000, 7)
    assert wa["dead_ends"] == wb["dead_ends"] == 0
    assert (wa["distinct_states"], wa["frames"]) == (wb["distinct_states"], wb["frames"])


def safe_graph(g):
    """networkx DiGraph of the moves between safe tile states (the moves the crowd may take)."""
    d = nx.DiGraph()
    safe = g["safe"].astype(bool)
    d.add_nodes_from(np.flatnonzero(safe).tolist())
    ok = (g["to"] >= 0)
    ok[ok] &= safe[g["from"][ok]] & safe[g["to"][ok]]
    d.add_edges_from(zip(g["from"][ok].tolist(), g["to"][ok].tolist()))
    return d


def test_the_move_graph_is_one_component_across_types_without_dead_ends(lib):
    layout = crossing_layout()
    g = layout_moves(lib, layout)
    names = patch_names(lib)
    resolved = layout.resolve_tiles(lib)
    d = safe_graph(g)
    assert d.number_of_nodes() > 0
    assert min(dict(d.out_degree()).values()) >= 1  # 0 dead ends
    # One component holds every state a move leads to; the others are single states no move
    # enters (entries whose neighbour keeps no connection into them: spawn points only), each
    # leading into the component.
    comps = sorted(nx.strongly_connected_components(d), key=len)
    big = comps[-1]
    assert all(len(c) == 1 and d.in_degree(next(iter(c))) == 0 for c in comps[:-1])
    assert all(any(t in big for t in d.successors(next(iter(c)))) for c in comps[:-1])
    kinds = {names[resolved[cell_ij(layout, g["cell"][s])[::-1]]] for s in big}
    assert kinds == {"walk", "lane", "walk>lane@west", "walk>lane@east"}
    # The safe set, recomputed forwards (the greatest set of live states that each keep a move into it),
    # is the World's, which walks the moves backwards: forward and backward indices agree.
    keep = set(np.flatnonzero(g["live"]).tolist())
    succ = {}
    for f, t in zip(g["from"].tolist(), g["to"].tolist()):
        if t >= 0:
            succ.setdefault(f, []).append(t)
    changed = True
    while changed:
        drop = {s for s in keep if not any(t in keep for t in succ.get(s, ()))}
        keep -= drop
        changed = bool(drop)
    assert keep == set(np.flatnonzero(g["safe"]).tolist())


def test_moves_across_types_land_on_the_same_crossing(lib):
    """Every move from one patch into another ends at the neighbour's entry at the exit's point,
    heading and pose frame, on the opposite side of the cell across the exit's side."""
    layout = crossing_layout()
    g = layout_moves(lib, layout)
    resolved = layout.resolve_tiles(lib)
    size = float(lib.patch(0).size[0])
    pairs = set()
    for f, t, p, k in zip(g["from"], g["to"], g["patch"], g["conn"]):
        if t < 0:
            continue
        (i, j), (i2, j2) = cell_ij(layout, g["cell"][f]), cell_ij(layout, g["cell"][t])
        q = int(resolved[j2, i2])
        if q == p:
            continue
        src, dst = lib.patch(int(p)), lib.patch(q)
        x = src.exits[int(src.connections[int(k)]["exit"])]
        e = dst.entries[int(g["entry"][t])]
        side = int(x["side"])
        assert (i + STEP[side][0], j + STEP[side][1]) == (i2, j2)
        assert int(e["side"]) == (side + 2) % 4 and int(e["pose_frame"]) == int(x["pose_frame"])
        assert abs(float(e["x"]) - (float(x["x"]) - STEP[side][0] * size)) < 1e-4
        assert abs(float(e["y"]) - (float(x["y"]) - STEP[side][1] * size)) < 1e-4
        assert abs(np.angle(np.exp(1j * (float(e["heading"]) - float(x["heading"]))))) < 1e-3
        pairs.add((src.name, dst.name))
    assert pairs == {("walk", "walk>lane@west"), ("walk>lane@west", "walk"), ("walk>lane@west", "lane"),
                     ("lane", "walk>lane@west"), ("lane", "walk>lane@east"), ("walk>lane@east", "lane"),
                     ("walk>lane@east", "walk"), ("walk", "walk>lane@east")}


def test_a_random_walk_of_a_million_runtime_moves_crosses_without_dead_ends(lib):
    layout = crossing_layout()
    g = layout_moves(lib, layout)
    safe = g["safe"].astype(bool)
    ok = (g["to"] >= 0)
    ok[ok] &= safe[g["to"][ok]]
    order = np.argsort(g["from"][ok], kind="stable")
    frm, to = g["from"][ok][order], g["to"][ok][order]
    begin = np.searchsorted(frm, np.arange(len(safe) + 1))
    column = (g["cell"] % layout.width).astype(np.int64)
    rng = np.random.default_rng(11)
    s = int(np.flatnonzero(safe & (column == 0))[0])
    picks = rng.random(1_000_000)
    dead_ends, crossings, side = 0, 0, "west"
    for r in picks:
        n = begin[s + 1] - begin[s]
        if n == 0:
            dead_ends += 1
            break
        s = int(to[begin[s] + int(r * n)])
        col = column[s]
        here = "west" if col <= 1 else "east" if col >= 7 else None
        if here and here != side:
            crossings += 1
            side = here
    assert dead_ends == 0
    assert crossings >= 20  # walk -> lane -> walk, both ways, many times


def test_check_layout_lists_the_transitions_per_patch(lib, tmp_path, capsys):
    path, lay = tmp_path / "walk_lane.mpl", tmp_path / "crossing.json"
    lib.save(str(path))
    lay.write_text(json.dumps({"legend": CROSSING_LEGEND, "rows": ["..     ..", "..trrrt.."]}))
    assert main(["check", str(path), "--layout", str(lay), "--random-walk", "1000000", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    walk = out["random_walk"]
    assert out["ok"] and walk["dead_ends"] == 0 and walk["unused_patches"] == []
    per = {p["name"]: p["transitions"] for p in walk["patches"]}
    assert all(per[n] > 0 for n in ("walk", "lane", "walk>lane@west", "walk>lane@east"))
    assert per["walk>lane@south"] == per["walk>lane@north"] == 0  # not in the layout


def cells_over_time(crowd, seconds):
    frames = int(seconds * crowd.library.motion.fps)
    out = []
    for _ in range(frames):
        crowd.step(1, poses=False)
        out.append(crowd.character_cells().copy())
    return np.stack(out)


def test_a_goal_crowd_crosses_walk_lane_walk_and_reaches_the_goal(lib):
    layout = crossing_layout()
    crowd = mp.Crowd(lib, layout, characters=4, seed=5, behaviour="goal", goal=(8, 1),
                     spawn_cells=[(0, 0), (0, 1), (1, 1), (1, 0)])
    track = cells_over_time(crowd, 40)
    for k in range(4):
        cells = [tuple(c) for c in track[:, k]]
        assert cells[0][0] <= 1  # started in the west block
        lane = next(t for t, c in enumerate(cells) if c in LANE_CELLS)
        assert any(c == (8, 1) for c in cells[lane:])  # then reached the goal in the east block
    assert crowd.stats["goal_reached"] == 4
    assert crowd.stats["dead_ends"] == 0


def test_simulate_cli_goal_crowd_across_types(lib, tmp_path, capsys):
    path, lay, out = tmp_path / "walk_lane.mpl", tmp_path / "crossing.json", tmp_path / "crowd.npz"
    lib.save(str(path))
    lay.write_text(json.dumps({"legend": CROSSING_LEGEND, "rows": ["..     ..", "..trrrt.."]}))
    assert main(["simulate", "--library", str(path), "--layout", str(lay), "--characters", "6", "--seconds", "40",
                 "--behaviour", "goal", "--goal", "8", "1", "--seed", "2", "--out", str(out), "--json"]) == 0
    stats = json.loads(capsys.readouterr().out)["stats"]
    assert stats["dead_ends"] == 0 and stats["goal_reached"] == 6
    with np.load(out) as z:
        roots = z["root_positions"]  # (characters, frames, 3)
    size = float(lib.patch(0).size[0])
    # Those that started west of the lane crossed it to reach the goal (x beyond its east end).
    west = roots[:, 0, 0] < 2 * size
    assert west.any()
    assert (roots[west, :, 0].max(axis=1) > 7 * size).all()
