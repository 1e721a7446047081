"""Layout props on the synthetic crowd library (no mocap needed): the JSON
form and its errors, resolving patch names (single props, rows by their base
name), and that a layout whose props connect finds nothing for still walks
without dead ends. The prop graph itself (hand-made bridges) is tested in
native/tests/test_runtime_props.cpp; real props in test_props_layout.py."""
from __future__ import annotations

import math

import numpy as np
import pytest

import motionpatch as mp
from crowd_fixtures import synthetic_library
from motionpatch.crowd import layout_random_walk, parse_connect_options

Error = mp.MotionPatchError


def portals(rows):
    a = np.zeros(len(rows), mp.PORTAL_DTYPE)
    for k, name in enumerate(mp.PORTAL_DTYPE.names):
        a[name] = [r[k] for r in rows]
    return a


def simple_patch(name, kind, size=(1.0, 1.0, 1.0)):
    """One entry on face 3, one exit on face 1, one straight connection (frames 0..23)."""
    entries = portals([(4, 3, 0.0, 0.5, 0.0, 0, -1)])
    exits = portals([(4, 1, size[0], 0.5, 0.0, 23, 0 if kind == "extensible_middle" else -1)])
    samples = np.zeros(24, mp.SAMPLE_DTYPE)
    samples["frame"] = np.arange(24)
    samples["x"] = np.linspace(0, size[0], 24, endpoint=False)
    samples["y"] = 0.5
    conns = np.zeros(1, mp.CONNECTION_DTYPE)
    conns["sample_count"] = 24
    conns["valid_masks"] = 0xFFFF
    return mp.Patch(name=name, kind=kind, motion_type="hop", size=list(size), entries=entries, exits=exits,
                    connections=conns, samples=samples)


@pytest.fixture(scope="module")
def lib_with_props():
    lib = synthetic_library()
    for p in (simple_patch("stool", "prop"), simple_patch("fence.lower", "extensible_end"),
              simple_patch("fence.middle", "extensible_middle"), simple_patch("fence.upper", "extensible_end")):
        lib.add_patch(p)
    return lib


def test_props_json_round_trip_without_library():
    doc = {"rows": ["....", "...."], "props": [
        {"name": "a", "patch": "stool", "x": 1.0, "y": 1.2, "yaw": math.pi / 2, "capacity": 2, "use_probability": 1.0},
        {"name": "b", "patch": "fence", "x": 3.0, "y": 1.0, "periods": 3}]}
    layout = mp.Layout.from_json(doc)
    assert [p.name for p in layout.props] == ["a", "b"]
    assert layout.props[0].yaw == pytest.approx(math.pi / 2) and layout.props[1].capacity is None
    assert mp.Layout.from_json(layout.to_json()).to_json() == layout.to_json()
    layout.add_prop("c", "stool", 0.5, 0.5)
    with pytest.raises(Error, match="two props are named 'c'"):
        layout.add_prop("c", "stool", 0.5, 0.5)
    assert "3 props" in repr(layout)


@pytest.mark.parametrize("prop, message", [
    ({"name": "a", "patch": "stool", "x": 1}, "'y' is missing"),
    ({"name": "a", "patch": "stool", "x": 1, "y": math.inf}, "'y' must be a finite number"),
    ({"name": "a", "patch": "stool", "x": True, "y": 1}, "'x' must be a finite number"),
    ({"name": "a", "patch": "stool", "x": 1, "y": 1, "yaw_degrees": 90}, "unknown key.*radians"),
    ({"name": "a", "patch": "stool", "x": 1, "y": 1, "periods": 1.5}, "'periods' must be an integer"),
    ({"name": "a", "patch": "stool", "x": 1, "y": 1, "periods": 1001}, "'periods' must be an integer in \\[0, 1000\\]"),
    ({"name": "a", "patch": "stool", "x": 1, "y": 1, "capacity": -2}, "'capacity'"),
    ({"name": "a", "patch": "stool", "x": 1, "y": 1, "use_probability": -0.1}, "use_probability"),
    ({"name": "", "patch": "stool", "x": 1, "y": 1}, "'name' must be a non-empty string"),
    ({"name": "a", "x": 1, "y": 1}, "'patch' must be the name"),
    ("stool", "a prop is an object"),
])
def test_bad_props_in_json(prop, message):
    with pytest.raises(Error, match=message):
        mp.Layout.from_json({"rows": ["..."], "props": [prop]})


def test_resolve_props(lib_with_props):
    lib = lib_with_props
    layout = mp.Layout.grid(4, 4)
    layout.add_prop("s", "stool", 2.4, 2.4)
    layout.add_prop("f", "fence", 1.0, 4.0, periods=2)
    layout.add_prop("g", "fence.lower", 1.0, 5.5, yaw=0.3, capacity=3, use_probability=0.25)
    (s, f, g) = layout.resolve_props(lib)
    assert s == ("s", 1, 2.4, 2.4, 0.0, 0, 1, 0.5)          # a single prop holds 1 by default
    assert f[1] == 2 and f[5] == 2 and f[6] == 0           # a row: its lower end, unlimited by default
    assert g[1] == 2 and g[4] == 0.3 and g[6] == 3 and g[7] == 0.25
    for patch, message in (("sofa", "unknown patch 'sofa'.*'fence.lower', 'stool'"),
                           ("synthetic_walk", "is a tile patch, not a prop patch"),
                           ("fence.middle", "extensible_middle patch, not a prop patch")):
        bad = mp.Layout.grid(4, 4)
        bad.add_prop("x", patch, 2.4, 2.4)
        with pytest.raises(Error, match=message):
            bad.resolve_props(lib)
    bad = mp.Layout.grid(4, 4)
    bad.add_prop("x", "stool", 2.4, 2.4, periods=1)
    with pytest.raises(Error, match="periods is for rows"):
        bad.resolve_props(lib)


def test_layout_with_props_walks_without_dead_ends(lib_with_props):
    """Whatever bridges props connect finds for these made-up patches (maybe
    none), the walk and the crowd never dead-end, and blocked floor stays safe."""
    lib = lib_with_props
    layout = mp.Layout.grid(5, 5)
    layout.add_prop("s", "stool", 4.0, 4.0, use_probability=1.0)
    walk = layout_random_walk(lib, layout, 100000, seed=2)
    assert walk["transitions"] == 100000 and walk["dead_ends"] == 0
    assert walk["moves"]["bridge in"] == walk["moves"]["bridge out"]
    assert walk["props"][0]["name"] == "s"
    crowd = mp.Crowd(lib, layout, characters=6, seed=1, measure=False)
    crowd.simulate(10, poses=False)
    s = crowd.stats
    assert s["dead_ends"] == 0 and s["capacity_exceeded"] == 0
    assert s["props"][0]["name"] == "s" and len(crowd.prop_parts()[0]) == 1
    with pytest.raises(Error, match="no prop named"):
        crowd.move_prop("t", 1.0, 1.0)
    with pytest.raises(Error, match="connect options: unknown parameter 'speed'"):
        mp.Crowd(lib, layout, characters=1, connect={"speed": 1.0})
    assert parse_connect_options(["pose_threshold=0.5", "pose_metric=positions"]) == {
        "pose_threshold": 0.5, "pose_metric": "positions"}
    with pytest.raises(Error, match="KEY=VALUE"):
        parse_connect_options(["pose_threshold"])
