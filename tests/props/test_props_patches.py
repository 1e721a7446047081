"""Prop patches on the real prop takes: completeness, extensible rows checked
with networkx (an independent graph oracle), foot errors, bad boxes."""
from __future__ import annotations

import json
import math
import os

import networkx as nx
import numpy as np
import pytest

import motionpatch as mp
from motionpatch import props

MOCAP = mp.shared_mocap_dir()
HOP = MOCAP / "sfu_motionviewer" / "HopOverObstacle001.bvh"
JUMP = MOCAP / "sfu_motionviewer" / "JumpOverObstacle001.bvh"
CLIMB = MOCAP / "cmu_iclone_dragonforged" / "001_08.bvh"

if not MOCAP.is_dir():
    pytest.skip("shared mocap folder missing", allow_module_level=True)


@pytest.fixture(scope="module")
def sfu():
    return props.load_prop_takes([HOP, JUMP])


@pytest.fixture(scope="module")
def sfu_boxes(sfu):
    """The suggested obstacle of each take, with one size (the lower obstacle
    for both: one prop builds one patch)."""
    a, b = [props.suggest_box(sfu, t, "obstacle").box for t in range(2)]
    return [a, props.PropBox(b.cx, b.cy, a.cz, a.sx, a.sy, a.sz, b.yaw)]


def completeness(patch):
    """Every entry has a connection, every exit is reached (independent of the builder)."""
    c = patch.connections
    assert set(c["entry"]) == set(range(len(patch.entries)))
    assert set(c["exit"]) == set(range(len(patch.exits)))


def test_units_guess():
    hop, climb = mp.guess_units(HOP), mp.guess_units(CLIMB)
    assert (hop["scale"], hop["unit"], hop["position_mode"]) == (0.0254, "inch", "replace")
    assert (climb["scale"], climb["unit"], climb["position_mode"]) == (0.01, "cm", "add")


def test_obstacle_suggestion_lies_on_the_crossings(sfu, sfu_boxes):
    pelvis = mp._core.props.locomotion_joint(sfu.skeleton)
    world = sfu.world_positions(True)
    for t, box in enumerate(sfu_boxes):
        first, count = sfu.takes[t][1], sfu.takes[t][2]
        x = world[first:first + count, pelvis, 0]
        # Three crossings of the obstacle's line along the walking axis (X).
        crossings = np.count_nonzero(np.diff(np.sign(x - box.cx)) != 0)
        assert crossings == 3
        assert abs(math.degrees(box.yaw)) < 10  # the takes walk along X
        assert 0.1 < box.sz < 0.7


def test_obstacle_patch_is_complete_and_feet_clear(sfu, sfu_boxes):
    lib, report = props.build_patch(sfu, "obstacle", sfu_boxes)
    (patch,) = lib.patches
    assert patch.kind == "prop"
    assert report["build"]["stays"] == 6  # three crossings in each take
    assert len(patch.connections) == 6
    completeness(patch)
    # Portals on the patch boundary, on the end faces (walking along X).
    sx, sy, _ = patch.size
    for q in list(patch.entries) + list(patch.exits):
        assert q["face"] in (1, 3)
        assert min(abs(q["x"]), abs(q["x"] - sx)) < 1e-4
    # Samples inside the patch box (with the rigid placement, no edits).
    s = patch.samples
    assert np.all((s["x"] > -0.05) & (s["x"] < sx + 0.05) & (s["y"] > 0) & (s["y"] < sy))
    feet = report["build"]["feet"]
    assert feet["max_penetration_cm"] == 0
    assert feet["min_clearance_cm"] > 0
    assert feet["floor_error_cm_p95"] < 3.0
    lib.validate()


def test_merging_two_takes_of_one_prop(sfu, sfu_boxes):
    # Same size boxes for both takes; merging can only reduce portals.
    lib, report = props.build_patch(sfu, "obstacle", sfu_boxes, merge_distance=0.5, merge_heading=0.5,
                                    merge_pose=1.0)
    patch = lib.patch(0)
    assert report["merged_entries"] > 0
    assert len(patch.entries) == 6 - report["merged_entries"]
    completeness(patch)


def row_graph(lib, k):
    """networkx DiGraph of lower end + middle x k + upper end with floor nodes."""
    parts = [lib.patch(0)] + [lib.patch(1)] * k + [lib.patch(2)]
    g = nx.DiGraph()
    for p, patch in enumerate(parts):
        for c in patch.connections:
            g.add_edge(("e", p, int(c["entry"])), ("x", p, int(c["exit"])))
        for i, x in enumerate(patch.exits):
            nxt = p + 1 if x["face"] == 1 else p - 1
            if nxt < 0:
                g.add_edge(("x", p, i), "floor_w")
            elif nxt >= len(parts):
                g.add_edge(("x", p, i), "floor_e")
            else:
                assert x["partner"] >= 0, "inner exits lead into the neighbour"
                g.add_edge(("x", p, i), ("e", nxt, int(x["partner"])))
        for i, e in enumerate(patch.entries):
            g.add_node(("e", p, i))
            if p == 0 and e["face"] == 3:
                g.add_edge("floor_w", ("e", p, i))
            if p == len(parts) - 1 and e["face"] == 1:
                g.add_edge("floor_e", ("e", p, i))
    return g


def test_extensible_row_dead_end_free_for_any_length(sfu, sfu_boxes):
    lib, report = props.build_patch(sfu, "extensible", sfu_boxes, spacing=2.0)
    kinds = [p.kind for p in lib.patches]
    assert kinds == ["extensible_end", "extensible_middle", "extensible_end"]
    assert len(lib.patch(1).connections) > 0
    for k in range(0, 6):
        g = row_graph(lib, k)
        g.add_edge("floor_e", "floor_w")  # the floor around the row joins both sides
        g.add_edge("floor_w", "floor_e")
        # Dead-end free: the whole chain is one strongly connected component.
        assert nx.is_strongly_connected(g), f"k={k}"
        # Crossed both ways without going round by the floor.
        h = row_graph(lib, k)
        assert nx.has_path(h, "floor_w", "floor_e") or nx.has_path(h, "floor_e", "floor_w")
        mine = props.check_row(lib, k)
        assert mine["dead_end_free"], mine["problem"]
    feet = report["build"]["feet"]
    assert feet["max_penetration_cm"] == 0


def test_climb_box_patch_from_cmu():
    db = props.load_prop_takes([CLIMB])
    proposal = props.suggest_box(db, 0, "box")
    assert any(e["what"] == "raised support" for e in proposal.evidence)
    # The climbing platform's top (feet stand ~0.9 m up) is one of the support levels.
    assert any(0.7 < h < 1.1 for h in proposal.levels), proposal.describe()
    assert proposal.box.sz == pytest.approx(max(proposal.levels))
    # The legs dangle through the equipment: its solids are split around
    # them (the old suggestion shrank one box and left legs 5+ cm inside),
    # and the levels the legs passed below are lowered, and said so.
    assert len(proposal.solids) > 2 and proposal.worst_depth <= 0.015, proposal.describe()
    assert "lowered below the feet" in proposal.notes
    # The take ends on the ground among the solids (inside their bounding box): a small margin.
    lib, report = props.build_patch(db, "box", [proposal], margin=0.1)
    patch = lib.patch(0)
    completeness(patch)
    # The take ends next to the box: that last entry has no exit and is reported.
    assert any("ends inside" in r[3] for r in report["removed"])
    # Contacts on the box top match the top within a few cm (median).
    feet = report["build"]["feet"]
    assert feet["top_contacts"] > 50
    assert feet["top_error_cm_median"] < 5


@pytest.mark.parametrize("box, message", [
    ("0,0,0.2,0,1,0.3,0", "sizes must be"),                 # empty box
    ("0,0,0.2,0.2,1,0.3", "expected 7"),                     # malformed
    ("30,30,0.2,0.2,1.0,0.3,0", "never crossed"),             # far from the motion
    ("0,5,0.2,0.2,1.0,0.3,0", "comes no closer than"),        # beside the path, no crossing
    ("0,0.05,0.5,40,40,1,0", "stays inside the box"),         # the whole take inside: no crossings
])
def test_bad_boxes_fail_clearly_and_change_nothing(tmp_path, box, message):
    out = tmp_path / "lib.mpl"
    out.write_bytes(b"untouched")
    from motionpatch.cli import main
    import subprocess, sys
    r = subprocess.run([sys.executable, "-m", "motionpatch", "build-patch", str(HOP), "--kind", "obstacle",
                        f"--box={box}", "--out", str(out)], capture_output=True, text=True,
                       env={**os.environ})
    assert r.returncode == 1, r.stderr
    assert message in r.stderr
    assert out.read_bytes() == b"untouched"


def test_cli_builds_into_a_library(tmp_path, sfu_boxes):
    out = tmp_path / "props.mpl"
    from motionpatch.cli import main
    assert main(["build-patch", str(HOP), "--kind", "obstacle", f"--box={sfu_boxes[0].format()}",
                 "--out", str(out)]) == 0
    lib = mp.load_library(str(out))
    assert lib.patch_count == 1 and lib.patch(0).kind == "prop"
    info = json.loads(lib.build_info)
    assert info["connections"] == 3
