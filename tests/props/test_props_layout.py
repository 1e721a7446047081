"""Props in the crowd runtime on real data: the merged library of the lead's
props fixture (the Bandai walk tile + seat, box, obstacle and row patches
retargeted onto its skeleton), props joined to the floor by props connect.

* the layout random walk (10^6 transitions) over a seat, a box, an obstacle
  and a row of hurdles: no dead ends, every patch used, the row crossed both
  ways;
* a crowd with props: capacity never exceeded, props used, no dead ends,
  and the root path continuous at the bridge and patch junctions within the
  bounds the crowd tests use for tile junctions;
* layout props in JSON: round trip and clear errors.
"""
from __future__ import annotations

import numpy as np
import pytest

import motionpatch as mp
from motionpatch.crowd import layout_random_walk
from props_fixtures import props_library, real_tile  # noqa: F401  (fixtures)
from bvh_reference import quat_mul, quat_rotate  # NumPy oracle

Error = mp.MotionPatchError

# Bridges need a pose match at the patch portal. The prop takes come from
# other skeletons (retargeted), whose bones' twist retargeting does not carry
# over: props connect's positions metric (joint positions in the pelvis
# ground frame, metres) is the one meant for them (docs/props.md).
CONNECT = {"pose_metric": "positions", "pose_threshold": 0.3}


def props_layout(lib, width=12, height=8, use_probability=0.5):
    layout = mp.Layout.grid(width, height)
    # The CMU 001_08 seat has one connection; with every joint kept 2 cm out
    # of the solids it joins the floor at only some placements (2 of 8 tried
    # round (4, 4)), this one among them.
    layout.add_prop("seat", "sit_box", 4.8, 4.0, 0.0, use_probability=use_probability)
    layout.add_prop("box", "climb_box", 12.0, 4.0, 0.0, use_probability=use_probability)
    layout.add_prop("hurdle", "hurdle", 16.0, 8.8, 0.0, use_probability=use_probability)
    layout.add_prop("row", "hurdles", 4.0, 9.6, 0.0, periods=1, use_probability=use_probability)
    return layout


def test_random_walk_over_props_layout(props_library):
    lib, _ = props_library
    layout = props_layout(lib)
    walk = layout_random_walk(lib, layout, 10 ** 6, seed=3, connect=CONNECT)
    assert walk["transitions"] == 10 ** 6
    assert walk["dead_ends"] == 0
    used = {p["name"]: p["transitions"] for p in walk["patches"]}
    assert all(n > 0 for n in used.values()), used  # every patch of the library, tiles and props
    props = {p["name"]: p for p in walk["props"]}
    for name in ("seat", "box", "hurdle", "row"):
        assert props[name]["uses"] > 0 and props[name]["exits"] == props[name]["uses"], props[name]
    assert props["row"]["crossings_forward"] > 0 and props["row"]["crossings_backward"] > 0, props["row"]
    # the walk only ever stands where it can go on
    assert walk["moves"]["bridge in"] == walk["moves"]["bridge out"]
    assert walk["safe_prop_states"] > 0 and walk["blocked_connections"] > 0


def pelvis_index(parents):
    children = np.bincount([p for p in parents if p >= 0], minlength=len(parents))
    return int(np.nonzero(children >= 3)[0][0])


def pelvis_positions(rotations, roots, parents, offsets):
    """World pelvis positions (characters, frames, 3) by FK down the chain from joint 0."""
    pelvis = pelvis_index(parents)
    chain = []
    j = pelvis
    while j > 0:
        chain.insert(0, j)
        j = parents[j]
    rot = rotations[..., 0, :].astype(np.float64)
    pos = roots.astype(np.float64)
    for j in chain:
        pos = pos + quat_rotate(rot, np.broadcast_to(offsets[j], pos.shape))
        rot = quat_mul(rot, rotations[..., j, :].astype(np.float64))
    return pos


def test_crowd_with_props(props_library):
    lib, _ = props_library
    layout = props_layout(lib, width=10, height=8, use_probability=1.0)
    crowd = mp.Crowd(lib, layout, characters=16, seed=4, connect=CONNECT)
    n, J = crowd.characters, crowd.joints
    F = 30 * 45
    rotations = np.empty((n, F, J, 4), np.float32)
    roots = np.empty((n, F, 3), np.float32)
    kinds = np.empty((n, F), np.int32)
    r1, p1 = np.empty((n, 1, J, 4), np.float32), np.empty((n, 1, 3), np.float32)
    for f in range(F):  # frame by frame: which kind of segment each character plays
        crowd.step(1, rotations=r1, root_positions=p1)
        rotations[:, f], roots[:, f] = r1[:, 0], p1[:, 0]
        kinds[:, f] = crowd.segment_kinds()
    s = crowd.stats
    assert s["dead_ends"] == 0
    assert s["capacity_exceeded"] == 0
    props = {p["name"]: p for p in s["props"]}
    for p in props.values():
        assert p["max_inside"] <= p["capacity"] or p["capacity"] == 0, p
    assert props["seat"]["max_inside"] <= 1
    assert props["seat"]["uses"] > 0 and props["box"]["uses"] > 0, props
    assert s["segments"]["bridge in"] > 0 and s["segments"]["patch"] > 0 and s["segments"]["bridge out"] > 0
    # motion quality with prop junctions in the mix: the crowd issue's goals
    m = s["motion"]
    assert m["junction_step_p95_ratio"] <= 1.5, m
    assert m["foot_sliding_ratio"] <= 1.5, m
    # root path continuity: the pelvis ground step at frames where a bridge or
    # patch connection begins or ends, against every other frame (the walk's
    # own steps and the tile junctions)
    pelvis = pelvis_positions(rotations, roots, crowd.parents, crowd.offsets)
    step = np.linalg.norm(np.diff(pelvis[:, :, :2], axis=1), axis=-1)  # (n, F - 1), step into frame f + 1
    change = kinds[:, 1:] != kinds[:, :-1]
    assert change.sum() >= 6, "too few prop junctions to judge"
    at_props, elsewhere = step[change], step[~change]
    print(f"pelvis step at prop junctions max {at_props.max():.4f} p95 {np.percentile(at_props, 95):.4f}, "
          f"elsewhere max {elsewhere.max():.4f} p95 {np.percentile(elsewhere, 95):.4f} m/frame")
    assert at_props.max() <= 1.5 * np.percentile(elsewhere, 99.9)
    # the pelvis never teleports anywhere
    assert step.max() < 0.15


def test_move_prop_on_real_data(props_library):
    lib, _ = props_library
    layout = mp.Layout.grid(8, 6)
    layout.add_prop("seat", "sit_box", 4.0, 4.0, 0.0, use_probability=1.0)
    crowd = mp.Crowd(lib, layout, characters=8, seed=2, connect=CONNECT, measure=False)
    crowd.step(300, poses=False)
    crowd.move_prop("seat", 8.0, 5.6, 0.5)
    assert crowd.layout.props[0].x == 8.0 and crowd.layout.props[0].yaw == 0.5
    before = crowd.prop_stats()[0]
    with pytest.raises(Error):
        crowd.move_prop("seat", 100.0, 100.0)  # off the floor: refused
    assert crowd.layout.props[0].x == 8.0
    assert crowd.prop_stats()[0]["bridges_in"] == before["bridges_in"]
    with pytest.raises(Error, match="no prop named"):
        crowd.move_prop("sofa", 1.0, 1.0)
    crowd.step(600, poses=False)
    s = crowd.stats
    assert s["dead_ends"] == 0 and s["capacity_exceeded"] == 0 and s["prop_moves"] == 1


def test_layout_props_json_and_errors(props_library):
    lib, _ = props_library
    doc = {"rows": ["......"] * 5,
           "props": [{"name": "seat", "patch": "sit_box", "x": 4.0, "y": 4.0, "yaw": 1.0, "capacity": 1},
                     {"name": "row", "patch": "hurdles", "x": 2.0, "y": 2.0, "periods": 2}]}
    layout = mp.Layout.from_json(doc)
    again = mp.Layout.from_json(layout.to_json())
    assert again.to_json() == layout.to_json()
    resolved = layout.resolve_props(lib)
    assert resolved[0][:2] == ("seat", 1) and resolved[0][6] == 1
    assert lib.patch(resolved[1][1]).name == "hurdles.lower" and resolved[1][5] == 2 and resolved[1][6] == 0
    bad = [({"name": "a", "patch": "nope", "x": 1, "y": 1}, "unknown patch 'nope'.*sit_box"),
           ({"name": "a", "patch": "walk", "x": 1, "y": 1}, "not a prop patch"),
           ({"name": "a", "patch": "hurdles.middle", "x": 1, "y": 1}, "not a prop patch"),
           ({"name": "a", "patch": "sit_box", "x": 1, "y": 1, "periods": 2}, "periods is for rows")]
    for prop, message in bad:
        with pytest.raises(Error, match=message):
            mp.Crowd(lib, mp.Layout.from_json({"rows": ["...."] * 3, "props": [prop]}))
    for prop, message in [({"name": "a", "patch": "sit_box", "x": "1", "y": 1}, "'x' must be a finite number"),
                          ({"name": "a", "patch": "sit_box", "x": 1}, "'y' is missing"),
                          ({"name": "a", "patch": "sit_box", "x": 1, "y": 1, "degrees": 90}, "unknown key"),
                          ({"name": "a", "patch": "sit_box", "x": 1, "y": 1, "capacity": -1}, "capacity"),
                          ({"patch": "sit_box", "x": 1, "y": 1}, "name")]:
        with pytest.raises(Error, match=message):
            mp.Layout.from_json({"rows": ["...."] * 3, "props": [prop]})
    with pytest.raises(Error, match="two props are named"):
        mp.Layout.from_json({"rows": ["...."] * 3, "props": [{"name": "a", "patch": "sit_box", "x": 1, "y": 1}] * 2})


def test_check_cli_random_walk_with_props(props_library, tmp_path, capsys):
    import json

    from motionpatch import cli
    lib, _ = props_library
    path = tmp_path / "props.mpl"
    mp.save_library(lib, str(path))
    layout = props_layout(lib)
    (tmp_path / "layout.json").write_text(json.dumps(layout.to_json()))
    rc = cli.main(["check", str(path), "--layout", str(tmp_path / "layout.json"), "--random-walk", "200000",
                   "--connect", f"pose_threshold={CONNECT['pose_threshold']}", "--connect",
                   f"pose_metric={CONNECT['pose_metric']}", "--json"])
    out = json.loads(capsys.readouterr().out)
    walk = out["random_walk"]
    assert rc == 0 and out["ok"], walk
    assert walk["transitions"] == 200000 and walk["dead_ends"] == 0 and not walk["unused_patches"]
    # an image layout takes its props from a side file; a bad prop is a clear error
    (tmp_path / "props.json").write_text(json.dumps({"props": [{"name": "s", "patch": "sofa", "x": 4, "y": 4}]}))
    rc = cli.main(["check", str(path), "--layout", str(tmp_path / "layout.json"), "--props",
                   str(tmp_path / "props.json"), "--random-walk", "10"])
    assert rc == 1 and "unknown patch 'sofa'" in capsys.readouterr().err


def test_crowd_with_props_is_deterministic(props_library):
    lib, _ = props_library

    def run(seed, threads):
        layout = props_layout(lib, width=10, height=8, use_probability=1.0)
        return mp.Crowd(lib, layout, characters=10, seed=seed, threads=threads, connect=CONNECT).simulate(8.0)

    a, b, c = run(7, 1), run(7, 2), run(8, 1)
    assert a.rotations.tobytes() == b.rotations.tobytes()
    assert a.root_positions.tobytes() == b.root_positions.tobytes()
    assert a.stats["props"] == b.stats["props"] and a.stats["segments"] == b.stats["segments"]
    assert a.root_positions.tobytes() != c.root_positions.tobytes()


def close_pairs(ground, radius):
    """All-pairs oracle over ground points (characters, frames, 2): close
    pair-frames, approaches (pairs coming within `radius`, once per approach)
    and the smallest distance."""
    d = np.linalg.norm(ground[:, None] - ground[None, :], axis=-1)  # (n, n, F)
    iu = np.triu_indices(ground.shape[0], 1)
    close = d[iu] < radius  # (pairs, F)
    onsets = close[:, 0].sum() + (close[:, 1:] & ~close[:, :-1]).sum()
    return int(close.sum()), int(onsets), float(d[iu].min())


def test_crowd_keeps_its_distance_round_busy_props(props_library):
    # The lead's shot: 16 characters, a climbing box and a hurdle everybody
    # wants (use_probability 1, capacity 1). Characters near a full or busy
    # prop must keep their distance as on the same floor without props (they
    # used to converge on the box and stand in each other round it).
    lib, _ = props_library
    rows = ["......", "....x.", "......", "......", ".x..x.", "..... "]

    def pelvis_ground(with_props, seed):
        layout = mp.Layout.from_json({"rows": rows})
        if with_props:
            layout.add_prop("climb", "climb_box", 4.0, 5.6, 0.5, use_probability=1.0)
            layout.add_prop("hurdle", "hurdle", 4.0, 2.4, 0.7, use_probability=1.0)
        crowd = mp.Crowd(lib, layout, characters=16, seed=seed, connect=CONNECT, measure=False)
        res = crowd.simulate(20.0)
        return pelvis_positions(res.rotations, res.root_positions, crowd.parents, crowd.offsets)[..., :2], crowd.stats

    totals = {False: [0, 0], True: [0, 0]}
    uses = 0
    for seed in (3, 4):
        for with_props in (False, True):
            ground, s = pelvis_ground(with_props, seed)
            frames, onsets, dmin = close_pairs(ground, 0.4)
            print(f"seed {seed} props {with_props}: {frames} close pair-frames, {onsets} approaches, min {dmin:.3f} m; "
                  f"stats {s['close_encounters']} encounters, min {s['min_distance']:.3f} m, "
                  f"uses {[(p['name'], p['uses']) for p in s['props']]}")
            totals[with_props][0] += frames
            totals[with_props][1] += onsets
            if with_props:
                uses += sum(p["uses"] for p in s["props"])
                assert s["capacity_exceeded"] == 0 and s["dead_ends"] == 0
    print("totals (pair-frames, approaches): without props", totals[False], "with", totals[True])
    assert uses >= 2  # the props are still used
    assert totals[True][0] <= 2 * totals[False][0] + 100, totals
    assert totals[True][1] <= 2 * totals[False][1] + 10, totals
