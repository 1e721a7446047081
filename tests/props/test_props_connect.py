"""Connecting placed props into the tiled floor on real data
(native/props/connect.h): the merged library of tests/props_fixtures.py (the
Bandai walk tile + sit/climb boxes, a hurdle and a row of hurdles retargeted
onto the Bandai skeleton). Every bridge is checked against independent NumPy
oracles (its ends land exactly on the tile's samples and on the patch
portal, the edit is within the linear-edit tolerance, the pose distance is
recomputed by forward kinematics, no sample comes near the solid), the
blocked set against a brute-force sweep of every tile sample, and the floor
with the prop stays one strongly connected graph (networkx)."""
from __future__ import annotations

import networkx as nx
import numpy as np
import pytest

import motionpatch
from motionpatch import _core
from props_fixtures import patch_index, props_library, real_tile  # noqa: F401
from bvh_reference import quat_mul as qmul, quat_rotate as qrot  # NumPy oracle

# The retargeted prop takes meet the Bandai walk ~0.9-1.4 weighted rad apart
# in joint rotations (the retarget does not carry bone twist over) but within
# 0.07-0.2 m in joint positions, so the real-data placements use the
# positions metric (docs/props.md).
PARAMS = dict(pose_metric="positions", pose_threshold=0.2, clearance=0.1)
EDIT = dict(max_position_edit=0.15, position_edit_per_metre=0.1, max_heading_edit=0.35, heading_edit_per_metre=0.25,
            min_length=0.3)
W = H = 6
SIZE = 1.6


_patches: dict = {}


def patches(lib) -> list:
    """lib.patches (a copy of every patch, samples included) taken once per library."""
    if id(lib) not in _patches:
        _patches[id(lib)] = (lib, lib.patches)
    return _patches[id(lib)][1]


_tile_arrays: dict = {}


def tile_arrays(lib):
    """(entries, exits, connections, samples) of the tile, copied once."""
    if id(lib) not in _tile_arrays:
        t = patches(lib)[0]
        _tile_arrays[id(lib)] = (lib, (t.entries, t.exits, t.connections, t.samples))
    return _tile_arrays[id(lib)][1]


def layout_arrays(width=W, height=H):
    return np.ones((height, width), np.uint8), np.zeros((height, width), np.int32)


def wrap(a):
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


# ---- oracles ---------------------------------------------------------------

class PositionPose:
    """Weighted RMS joint-position distance in the pelvis ground frame, by
    forward kinematics of the LibraryMotion frames (NumPy)."""

    def __init__(self, lib):
        m = lib.motion
        rot = np.asarray(m.rotations, np.float64)
        rot = rot / np.linalg.norm(rot, axis=-1, keepdims=True)
        parents = list(m.parents)
        offsets = np.asarray(m.skeleton.offsets, np.float64)
        F, J = rot.shape[:2]
        pos = np.zeros((F, J, 3))
        glob = np.zeros((F, J, 4))
        for j in range(J):
            if parents[j] < 0:
                pos[:, j] = np.asarray(m.root_offsets, np.float64)
                glob[:, j] = rot[:, j]
            else:
                p = parents[j]
                pos[:, j] = pos[:, p] + qrot(glob[:, p], np.broadcast_to(offsets[j], (F, 3)))
                glob[:, j] = qmul(glob[:, p], rot[:, j])
        w = np.asarray(motionpatch.default_joint_weights(m.skeleton, []), np.float64)
        j = parents[m.skeleton.pelvis]
        while j >= 0:  # joints above the pelvis never count
            w[j] = 0
            j = parents[j]
        self.pos, self.w = pos, w / w.sum()

    def __call__(self, a, b):
        d = self.pos[a] - self.pos[b]
        return float(np.sqrt(np.sum(self.w * np.sum(d * d, -1))))


def part_frame(pose):
    x, y, yaw = pose
    return x, y, np.cos(yaw), np.sin(yaw)


def to_world(pose, u, v):
    x, y, c, s = part_frame(pose)
    return x + c * u - s * v, y + s * u + c * v


def solid_distance(lib, links, X, Y):
    """Distance of world points to the nearest part's solid footprint."""
    X, Y = np.asarray(X, np.float64), np.asarray(Y, np.float64)
    best = np.full(X.shape, np.inf)
    for patch, pose in zip(links["part_patch"], links["part_pose"]):
        x0, y0, _, x1, y1, _ = patches(lib)[int(patch)].solid
        x, y, c, s = part_frame(pose)
        u = c * (X - x) + s * (Y - y)
        v = -s * (X - x) + c * (Y - y)
        du = np.maximum(np.maximum(x0 - u, 0), u - x1)
        dv = np.maximum(np.maximum(y0 - v, 0), v - y1)
        best = np.minimum(best, np.hypot(du, dv))
    return best


def check_bridges(lib, links, pose_oracle):
    _, _, conns, samples = tile_arrays(lib)
    off = links["bridge_offsets"]
    for b in range(len(links["bridge_into"])):
        into = bool(links["bridge_into"][b])
        cell = int(links["bridge_cell"][b])
        k = int(links["bridge_tile_conn"][b])
        part = int(links["bridge_part"][b])
        patch = patches(lib)[int(links["part_patch"][part])]
        q = (patch.entries if into else patch.exits)[int(links["bridge_portal"][b])]
        QX, QY = to_world(links["part_pose"][part], float(q["x"]), float(q["y"]))
        QH = float(q["heading"]) + links["part_pose"][part][2]
        ox, oy = (cell % W) * SIZE, (cell // W) * SIZE
        first, count = int(conns["first_sample"][k]), int(conns["sample_count"][k])
        mine = links["sample_pose"][off[b]:off[b + 1]]
        frames = links["sample_frame"][off[b]:off[b + 1]]
        n = len(mine)
        assert n > 0
        jump = int(links["bridge_via"][b][0])
        if jump >= 0:
            check_motion_bridge(lib, links, b, pose_oracle, (QX, QY, QH))
            continue
        played = np.arange(first, first + n) if into else np.arange(first + count - n, first + count)
        cut = first + n if into else first + count - n
        assert np.array_equal(frames, samples["frame"][played])
        dx, dy, dyaw = links["bridge_edit"][b]
        # The cut sample moved by the edit is the portal, exactly.
        assert ox + samples["x"][cut] + dx == pytest.approx(QX, abs=2e-5)
        assert oy + samples["y"][cut] + dy == pytest.approx(QY, abs=2e-5)
        assert abs(wrap(samples["yaw"][cut] + dyaw - QH)) < 2e-5
        if not into:
            assert mine[0][0] == pytest.approx(QX, abs=2e-5) and mine[0][1] == pytest.approx(QY, abs=2e-5)
        # The tile end is the tile's own sample.
        t = played[0] if into else played[-1]
        e = mine[0] if into else mine[-1]
        assert e[0] == pytest.approx(ox + samples["x"][t], abs=1e-5)
        assert e[1] == pytest.approx(oy + samples["y"][t], abs=1e-5)
        # Edit within the tolerance of the bridge's root arc length.
        path = np.arange(first, cut + 1) if into else np.arange(cut, first + count)
        arc = float(np.sum(np.hypot(np.diff(samples["x"][path]), np.diff(samples["y"][path]))))
        assert arc >= EDIT["min_length"] - 1e-4
        # Widening (connect.h) scales every edit tolerance by one factor and
        # the pose threshold by another; the report says what was used.
        used = links["report"]["into" if into else "out"]
        ke = used["max_position_edit"] / EDIT["max_position_edit"]
        assert 1.0 - 1e-6 <= ke <= 1.5 + 1e-6
        assert np.hypot(dx, dy) <= ke * min(EDIT["max_position_edit"], EDIT["position_edit_per_metre"] * arc) + 1e-4
        assert abs(dyaw) <= ke * min(EDIT["max_heading_edit"], EDIT["heading_edit_per_metre"] * arc) + 1e-4
        # Pose at the cut: recomputed, below the threshold used.
        d = pose_oracle(int(samples["frame"][cut]), int(q["pose_frame"]))
        assert d == pytest.approx(float(links["bridge_pose_distance"][b]), abs=2e-4)
        assert PARAMS["pose_threshold"] - 1e-6 <= used["pose_threshold"] <= 2.0 * PARAMS["pose_threshold"] + 1e-6  # (float32)
        assert d < used["pose_threshold"]
    # Nothing through (or near) the solid.
    if len(links["sample_pose"]):
        dist = solid_distance(lib, links, links["sample_pose"][:, 0], links["sample_pose"][:, 1])
        assert dist.min() >= PARAMS["clearance"] - 1e-5


def check_motion_bridge(lib, links, b, pose_oracle, portal):
    """A bridge through the library's motion (Bridge::jump, connect.h): a
    floor connection's prefix (out: suffix) bent onto the jump, then (out:
    before it) tile samples moved rigidly so they land on the portal."""
    _, _, conns, samples = tile_arrays(lib)
    QX, QY, QH = portal
    into = bool(links["bridge_into"][b])
    off = links["bridge_offsets"]
    mine = links["sample_pose"][off[b]:off[b + 1]].astype(np.float64)
    frames = links["sample_frame"][off[b]:off[b + 1]]
    jump, via_cell, via_conn, via_first = (int(v) for v in links["bridge_via"][b])
    n = len(mine)
    assert 0 < jump < n and 0 <= via_cell < W * H
    floor_n = jump if into else n - jump
    via_n = n - floor_n
    v0 = jump if into else 0
    vf, vc = int(conns["first_sample"][via_conn]), int(conns["sample_count"][via_conn])
    assert vf <= via_first and via_first + via_n < vf + vc
    idx = np.arange(via_first, via_first + via_n + 1)
    turn = mine[v0, 2] - samples["yaw"][via_first]
    c, s = np.cos(turn), np.sin(turn)
    px = samples["x"][idx].astype(np.float64) - samples["x"][via_first]
    py = samples["y"][idx].astype(np.float64) - samples["y"][via_first]
    mx, my = mine[v0, 0] + c * px - s * py, mine[v0, 1] + s * px + c * py
    mh = samples["yaw"][idx] + turn
    # The moved piece is the tile's own samples under one rigid motion.
    assert np.allclose(mine[v0:v0 + via_n, 0], mx[:via_n], atol=3e-5)
    assert np.allclose(mine[v0:v0 + via_n, 1], my[:via_n], atol=3e-5)
    assert np.all(np.abs(wrap(mine[v0:v0 + via_n, 2] - mh[:via_n])) < 3e-5)
    assert np.array_equal(frames[v0:v0 + via_n], samples["frame"][idx[:via_n]])
    # Into: the sample after it lands on the portal; out: its first sample is the portal.
    land = via_n if into else 0
    assert mx[land] == pytest.approx(QX, abs=3e-5) and my[land] == pytest.approx(QY, abs=3e-5)
    assert abs(wrap(mh[land] - QH)) < 3e-5
    # The floor piece: the connection's own frames, its cut moved by the edit onto the jump.
    k, cell = int(links["bridge_tile_conn"][b]), int(links["bridge_cell"][b])
    ox, oy = (cell % W) * SIZE, (cell // W) * SIZE
    first, count = int(conns["first_sample"][k]), int(conns["sample_count"][k])
    played = np.arange(first, first + floor_n) if into else np.arange(first + count - floor_n, first + count)
    cut = first + floor_n if into else first + count - floor_n
    assert np.array_equal(frames[:floor_n] if into else frames[jump:], samples["frame"][played])
    at = 0 if into else via_n
    dx, dy, dyaw = links["bridge_edit"][b]
    assert ox + samples["x"][cut] + dx == pytest.approx(mx[at], abs=3e-5)
    assert oy + samples["y"][cut] + dy == pytest.approx(my[at], abs=3e-5)
    assert abs(wrap(samples["yaw"][cut] + dyaw - mh[at])) < 3e-5
    e = mine[0] if into else mine[-1]
    t = played[0] if into else played[-1]
    assert e[0] == pytest.approx(ox + samples["x"][t], abs=1e-5)
    assert e[1] == pytest.approx(oy + samples["y"][t], abs=1e-5)
    path = np.arange(first, cut + 1) if into else np.arange(cut, first + count)
    arc = float(np.sum(np.hypot(np.diff(samples["x"][path]), np.diff(samples["y"][path]))))
    used = links["report"]["into" if into else "out"]
    ke = used["max_position_edit"] / EDIT["max_position_edit"]
    assert np.hypot(dx, dy) <= ke * min(EDIT["max_position_edit"], EDIT["position_edit_per_metre"] * arc) + 1e-4
    assert abs(dyaw) <= ke * min(EDIT["max_heading_edit"], EDIT["heading_edit_per_metre"] * arc) + 1e-4
    # Poses: at the portal and across the jump, recomputed, below the threshold used.
    at_portal = int(samples["frame"][idx[land]])
    q_frame = portal_pose_frame(lib, links, b)
    d = pose_oracle(at_portal, q_frame)
    assert d == pytest.approx(float(links["bridge_pose_distance"][b]), abs=2e-4)
    assert d < used["pose_threshold"]
    j = pose_oracle(int(samples["frame"][cut]), int(samples["frame"][idx[at]]))
    assert j == pytest.approx(float(links["bridge_jump_pose_distance"][b]), abs=2e-4)
    assert j < used["pose_threshold"]


def portal_pose_frame(lib, links, b):
    part = int(links["bridge_part"][b])
    patch = patches(lib)[int(links["part_patch"][part])]
    q = (patch.entries if bool(links["bridge_into"][b]) else patch.exits)[int(links["bridge_portal"][b])]
    return int(q["pose_frame"])


def brute_force_blocked(lib, links, pose_oracle, g=0.02):
    """Every (cell, connection) with a tile sample within the clearance of a
    solid's footprint, or a frame with a joint inside a solid box grown by
    `g` (joint_clearance) on every face; second set: connections whose
    nearest joint lies within float error of that boundary (either answer)."""
    _, _, conns, s = tile_arrays(lib)
    conn_of = np.repeat(np.arange(len(conns)), conns["sample_count"])
    order = np.concatenate([np.arange(f, f + n) for f, n in zip(conns["first_sample"], conns["sample_count"])])
    x, y = s["x"][order].astype(np.float64), s["y"][order].astype(np.float64)
    frames, yaw = s["frame"][order], s["yaw"][order].astype(np.float64)
    P = pose_oracle.pos
    reach = float(np.hypot(P[np.unique(frames)][..., 0], P[np.unique(frames)][..., 1]).max()) + g + 1e-3
    found, unsure = set(), set()
    for cell in range(W * H):
        ox, oy = (cell % W) * SIZE, (cell // W) * SIZE
        d = solid_distance(lib, links, ox + x, oy + y)
        for k in np.unique(conn_of[d <= PARAMS["clearance"]]):
            found.add((cell, int(k)))
        near = np.nonzero(d <= reach)[0]
        if not len(near):
            continue
        inside = np.full(len(near), -np.inf)
        for a in range(0, len(near), 100000):
            kk = near[a:a + 100000]
            pts = WorldBody(lib, pose_oracle).joints(frames[kk], np.stack([ox + x[kk], oy + y[kk], yaw[kk]], -1))
            inside[a:a + 100000] = grown_box_inside(lib, links, pts, g).max(axis=-1)
        for k in np.unique(conn_of[near[inside > 1e-5]]):
            found.add((cell, int(k)))
        for k in np.unique(conn_of[near[np.abs(inside) <= 1e-5]]):
            unsure.add((cell, int(k)))
    return found, unsure - found


def grown_box_inside(lib, links, pts, g):
    """How far points lie inside any part's box grown by g on every face
    (> 0 inside; the library's rule)."""
    best = np.full(pts.shape[:-1], -np.inf)
    for patch, pose in zip(links["part_patch"], links["part_pose"]):
        x, y, c, s = part_frame(pose)
        u = c * (pts[..., 0] - x) + s * (pts[..., 1] - y)
        v = -s * (pts[..., 0] - x) + c * (pts[..., 1] - y)
        p = patches(lib)[int(patch)]
        for x0, y0, z0, x1, y1, z1 in [tuple(b) for b in getattr(p, "solids", [])] or [tuple(p.solid)]:
            best = np.maximum(best, np.minimum.reduce([u - x0 + g, x1 + g - u, v - y0 + g, y1 + g - v,
                                                       pts[..., 2] - z0 + g, z1 + g - pts[..., 2]]))
    return best


# ---- tests -----------------------------------------------------------------

PLACEMENTS = [(4.1, 4.3, 0.0), (4.9, 4.6, 0.7), (4.4, 5.2, 2.1), (5.3, 4.2, -2.6)]
PROPS = [("sit_box", 0), ("climb_box", 0), ("hurdle", 0), ("hurdles.lower", 1)]


@pytest.fixture(scope="module")
def lib(props_library):
    return props_library[0]


@pytest.fixture(scope="module")
def pose_oracle(lib):
    return PositionPose(lib)


@pytest.mark.parametrize("name,periods", PROPS)
def test_moving_a_prop_reconnects_it(lib, pose_oracle, name, periods):
    types, tiles = layout_arrays()
    k = patch_index(lib, name)
    connected = 0
    previous = None
    for x, y, yaw in PLACEMENTS:
        links = _core.props.connect_prop(lib, types, tiles, (0.0, 0.0), (name, k, x, y, yaw, periods), **PARAMS)
        # Parts: the first part's patch box is centred on the instance.
        p0 = patches(lib)[k]
        cx, cy = to_world(links["part_pose"][0], p0.size[0] / 2, p0.size[1] / 2)
        assert (cx, cy) == (pytest.approx(x, abs=1e-6), pytest.approx(y, abs=1e-6))
        assert len(links["part_patch"]) == (1 if p0.kind == "prop" else periods + 2)
        check_bridges(lib, links, pose_oracle)
        into = links["bridge_into"]
        if into.any() and (~into).any():
            connected += 1
        if previous is not None:  # moved: parts moved, other tile connections blocked
            assert not np.allclose(previous["part_pose"], links["part_pose"])
        previous = links
        print(f"{name} at ({x}, {y}, {yaw}): {int(into.sum())} bridges in, {int((~into).sum())} out, "
              f"{len(links['blocked'])} tile connections blocked")
    assert connected >= len(PLACEMENTS) - 1, f"{name}: bridges both ways at only {connected} placements"


@pytest.mark.parametrize("name,periods", [("sit_box", 0), ("hurdles.lower", 1)])
def test_blocked_set_matches_brute_force(lib, pose_oracle, name, periods):
    types, tiles = layout_arrays()
    k = patch_index(lib, name)
    links = _core.props.connect_prop(lib, types, tiles, (0.0, 0.0), (name, k, 4.5, 4.7, 0.4, periods), **PARAMS)
    got = {(int(c), int(n)) for c, n in links["blocked"]}
    assert len(got) == len(links["blocked"])
    want, unsure = brute_force_blocked(lib, links, pose_oracle)
    assert got - unsure == want - unsure
    # Some connections are blocked by a joint alone (the pelvis passes farther than the clearance).
    pelvis_only, _ = brute_force_blocked(lib, links, pose_oracle, g=-10.0)
    assert len(want) > len(pelvis_only)


def tile_graph(lib, links, types):
    """networkx graph of the floor with the prop: tile states (cell, entry),
    prop portals ('in'/'out', part, index); tile connections valid for each
    cell's mask minus the blocked ones, bridges, patch connections, row joins."""
    ent, ext, conns, _ = tile_arrays(lib)
    masks = _core.props.cell_masks(types, np.zeros_like(types, np.int32))
    blocked = {(int(c), int(n)) for c, n in links["blocked"]}
    g = nx.DiGraph()
    bit = lambda side: 0 if side == 4 else 1 << int(side)  # noqa: E731
    step = [(0, -1), (1, 0), (0, 1), (-1, 0)]
    for cell in range(W * H):
        m = masks[cell]
        i, j = cell % W, cell // W
        ok = ((conns["valid_masks"] >> m) & 1).astype(bool)
        ok &= (np.vectorize(bit)(ent["side"][conns["entry"]]) & m) != 0
        ok &= (np.vectorize(bit)(ext["side"][conns["exit"]]) & m) != 0
        for kk in np.nonzero(ok)[0]:
            if (cell, int(kk)) in blocked:
                continue
            x = int(conns["exit"][kk])
            di, dj = step[int(ext["side"][x])]
            g.add_edge((cell, int(conns["entry"][kk])), ((j + dj) * W + i + di, int(ext["partner"][x])))
    parts = links["part_patch"]
    for b in range(len(links["bridge_into"])):
        cell, kk = int(links["bridge_cell"][b]), int(links["bridge_tile_conn"][b])
        part, portal = int(links["bridge_part"][b]), int(links["bridge_portal"][b])
        if links["bridge_into"][b]:
            g.add_edge((cell, int(conns["entry"][kk])), ("in", part, portal))
        else:
            x = int(conns["exit"][kk])
            di, dj = step[int(ext["side"][x])]
            i, j = cell % W, cell // W
            g.add_edge(("out", part, portal), ((j + dj) * W + i + di, int(ext["partner"][x])))
    for part, patch in enumerate(parts):
        p = patches(lib)[int(patch)]
        for e, x in zip(p.connections["entry"], p.connections["exit"]):
            g.add_edge(("in", part, int(e)), ("out", part, int(x)))
        for x, q in enumerate(p.exits):
            face, partner = int(q["face"]), int(q["partner"])
            nxt = part + 1 if face == 1 else part - 1 if face == 3 else -1
            if partner >= 0 and 0 <= nxt < len(parts) and len(parts) > 1:
                g.add_edge(("out", part, x), ("in", nxt, partner))
    return g


@pytest.mark.parametrize("name,periods,x", [("sit_box", 0, 4.6), ("hurdles.lower", 1, 3.6)])
def test_floor_stays_complete(lib, name, periods, x):
    types, tiles = layout_arrays()
    k = patch_index(lib, name)
    links = _core.props.connect_prop(lib, types, tiles, (0.0, 0.0), (name, k, x, 4.5, 0.3, periods), **PARAMS)
    g = tile_graph(lib, links, types)
    # Peel dead ends (no way on), as the runtime does; what stays live must
    # be one strongly connected component.
    live = g.copy()
    while True:
        dead = [v for v in live if live.out_degree(v) == 0 or live.in_degree(v) == 0]
        if not dead:
            break
        live.remove_nodes_from(dead)
    sccs = sorted(nx.strongly_connected_components(live), key=len, reverse=True)
    assert sccs and len(sccs[0]) > 0.99 * live.number_of_nodes(), \
        f"{len(sccs)} components, sizes {[len(c) for c in sccs[:5]]}"
    big = sccs[0]
    # Nothing outside the big component is reachable from it (the few
    # states left over are loops no character can enter: blocking the tile
    # walks whose feet pass through the prop leaves e.g. two states that only
    # lead into each other, and no way into them).
    some = next(iter(big))
    assert nx.descendants(live, some) | {some} == big
    assert any(v[0] == "in" for v in big) and any(v[0] == "out" for v in big), "the prop is not on the floor's graph"
    # Entries that keep a way out to all four sides (interior cells only).
    n_entries = len(tile_arrays(lib)[0])
    keep = total = 0
    for cell in range(W * H):
        i, j = cell % W, cell // W
        if not (0 < i < W - 1 and 0 < j < H - 1):
            continue
        for e in range(n_entries):
            if (cell, e) not in big:
                continue
            total += 1
            sides = set()
            for _, nxt in g.out_edges((cell, e)):
                if isinstance(nxt[0], int):
                    ni, nj = nxt[0] % W, nxt[0] // W
                    sides.add((ni - i, nj - j))
            keep += len(sides) == 4
    print(f"{name}: {live.number_of_nodes()} live states in one component of {g.number_of_nodes()}; "
          f"{keep} of {total} interior entries keep all four sides")
    assert keep > 0.5 * total


def test_bad_instances_name_the_problem(lib):
    types, tiles = layout_arrays()
    k = patch_index(lib, "sit_box")
    Error = motionpatch.MotionPatchError
    with pytest.raises(Error, match="prop 'seat 1': patch index 99 is not in the library"):
        _core.props.connect_prop(lib, types, tiles, (0.0, 0.0), ("seat 1", 99, 4.0, 4.0, 0.0))
    with pytest.raises(Error, match="prop 'seat 1': patch 0 'walk' is a floor tile"):
        _core.props.connect_prop(lib, types, tiles, (0.0, 0.0), ("seat 1", 0, 4.0, 4.0, 0.0))
    with pytest.raises(Error, match="off the floor"):
        _core.props.connect_prop(lib, types, tiles, (0.0, 0.0), ("seat 1", k, 40.0, 4.0, 0.0))
    with pytest.raises(Error, match="periods must be >= 0"):
        _core.props.connect_prop(lib, types, tiles, (0.0, 0.0), ("row", patch_index(lib, "hurdles.lower"), 4, 4, 0, -1))
    with pytest.raises(Error, match="upper end of a row"):
        _core.props.connect_prop(lib, types, tiles, (0.0, 0.0), ("row", patch_index(lib, "hurdles.upper"), 4, 4, 0))
    with pytest.raises(Error, match="connect options: unknown parameter 'threshold'"):
        _core.props.connect_prop(lib, types, tiles, (0.0, 0.0), ("seat 1", k, 4.0, 4.0, 0.0), threshold=0.1)


def test_layout_wrapper_matches_the_core(lib):
    from motionpatch import props_connect
    layout = motionpatch.Layout.grid(W, H)
    layout.add_prop("seat", "sit_box", 4.5, 4.4, 0.3)
    layout.add_prop("row", "hurdles", 3.6, 5.0, 0.1, periods=1)
    types, tiles = layout_arrays()
    for i, (name, patch, periods) in enumerate([("seat", "sit_box", 0), ("row", "hurdles.lower", 1)]):
        got = props_connect.connect_prop(lib, layout, name, **PARAMS)
        inst = layout.resolve_props(lib)[i]
        want = _core.props.connect_prop(lib, types, tiles, tuple(layout.origin), inst, **PARAMS)
        assert inst[1] == patch_index(lib, patch) and inst[5] == periods
        for key, value in want.items():
            np.testing.assert_array_equal(got[key], value)
        assert len(got["bridges"]) == len(want["bridge_into"])
        b = got["bridges"][0]
        assert len(b["frames"]) == len(b["samples"]) > 0
    with pytest.raises(motionpatch.MotionPatchError, match="no prop named 'chair'"):
        props_connect.connect_prop(lib, layout, "chair")


# ---- the whole body against the solids, thresholds, reasons ----------------

JOINT_CLEARANCE = 0.02  # ConnectParams::joint_clearance default


class WorldBody:
    """Joint positions of LibraryMotion frames placed on the floor, and how
    far inside the placed prop's boxes they lie (NumPy forward kinematics,
    PositionPose's, apart from the library's table)."""

    def __init__(self, lib, pose_oracle):
        self.lib, self.pos = lib, pose_oracle.pos

    def joints(self, frames, xyyaw):
        P = self.pos[np.asarray(frames)]
        x, y, yaw = (np.asarray(xyyaw, np.float64)[:, k, None] for k in range(3))
        c, s = np.cos(yaw), np.sin(yaw)
        return np.stack([x + c * P[..., 0] - s * P[..., 1], y + s * P[..., 0] + c * P[..., 1], P[..., 2]], -1)

    def depth(self, links, points):
        """Worst depth of any point into any part's box [m] (> 0 inside; < 0:
        minus the distance to the nearest box)."""
        best = np.full(points.shape[:-1], -np.inf)
        for patch, pose in zip(links["part_patch"], links["part_pose"]):
            x, y, c, s = part_frame(pose)
            u = c * (points[..., 0] - x) + s * (points[..., 1] - y)
            v = -s * (points[..., 0] - x) + c * (points[..., 1] - y)
            z = points[..., 2]
            p = patches(self.lib)[int(patch)]
            boxes = [tuple(b) for b in getattr(p, "solids", [])] or [tuple(p.solid)]
            for x0, y0, z0, x1, y1, z1 in boxes:
                inside = np.minimum.reduce([u - x0, x1 - u, v - y0, y1 - v, z - z0, z1 - z])
                gap = np.sqrt(np.maximum(np.maximum(x0 - u, u - x1), 0) ** 2 + np.maximum(np.maximum(y0 - v, v - y1), 0) ** 2
                              + np.maximum(np.maximum(z0 - z, z - z1), 0) ** 2)
                best = np.maximum(best, np.where(inside > 0, inside, -gap))
        return best.max(axis=-1) if best.ndim > 1 else best


def free_tile_depth(lib, body, links, centre, reach=1.2):
    """Worst joint depth over the frames of every tile connection that stays
    in play (not blocked) with a sample within `reach` of the prop centre."""
    _, _, conns, s = tile_arrays(lib)
    conn_of = np.repeat(np.arange(len(conns)), conns["sample_count"])
    order = np.concatenate([np.arange(f, f + n) for f, n in zip(conns["first_sample"], conns["sample_count"])])
    blocked = np.zeros((W * H, len(conns)), bool)
    if len(links["blocked"]):
        blocked[links["blocked"][:, 0], links["blocked"][:, 1]] = True
    x0, y0 = s["x"][order].astype(np.float64), s["y"][order].astype(np.float64)
    worst, frames = -np.inf, 0
    ci, cj = int(centre[0] // SIZE), int(centre[1] // SIZE)
    for j in range(max(0, cj - 1), min(H, cj + 2)):
        for i in range(max(0, ci - 1), min(W, ci + 2)):
            cell = j * W + i
            X, Y = x0 + i * SIZE, y0 + j * SIZE
            near = np.nonzero((np.hypot(X - centre[0], Y - centre[1]) < reach) & ~blocked[cell, conn_of])[0]
            for a in range(0, len(near), 100000):
                k = near[a:a + 100000]
                pts = body.joints(s["frame"][order[k]], np.stack([X[k], Y[k], s["yaw"][order[k]]], -1))
                worst = max(worst, float(body.depth(links, pts).max()))
                frames += len(k)
    return worst, frames


@pytest.mark.parametrize("name,periods", PROPS)
def test_every_joint_stays_out_of_the_solid_at_the_defaults(lib, pose_oracle, name, periods):
    """Bridges and the tile motion left in play next to the prop keep every
    joint (feet included) joint_clearance outside every box; the pelvis-only
    rule of before let toes and ankles through (issue #11)."""
    types, tiles = layout_arrays()
    k = patch_index(lib, name)
    body = WorldBody(lib, pose_oracle)
    for x, y, yaw in PLACEMENTS[:2]:
        links = _core.props.connect_prop(lib, types, tiles, (0.0, 0.0), (name, k, x, y, yaw, periods))
        if len(links["sample_frame"]):
            pts = body.joints(links["sample_frame"], links["sample_pose"])
            assert body.depth(links, pts).max() <= -JOINT_CLEARANCE + 1e-4
        worst, frames = free_tile_depth(lib, body, links, (x, y))
        assert frames > 1000  # the floor next to the prop is still walked
        assert worst <= -JOINT_CLEARANCE + 1e-4, f"{name} at ({x}, {y}): a joint {100 * worst:.1f} cm inside"


def test_report_gives_the_closest_pose_and_the_thresholds_used(lib):
    """A threshold below every floor pose finds nothing and says so, with
    the closest pose per portal (no bridge can be closer); widening records
    the thresholds it ended with, and bridges stay below them."""
    types, tiles = layout_arrays()
    k = patch_index(lib, "climb_box")
    inst = ("climb", k, 4.9, 4.6, 0.7, 0)
    strict = _core.props.connect_prop(lib, types, tiles, (0.0, 0.0), inst, pose_threshold=0.01, widen_steps=0)
    rep = strict["report"]
    assert len(strict["bridge_into"]) == 0
    assert "prop 'climb' cannot be used: no bridge into the patch: the closest floor pose is" in rep["problem"]
    assert "raise pose_threshold to" in rep["advice"]
    assert rep["into"]["pose_threshold"] == pytest.approx(0.01) and rep["into"]["widen_steps"] == 0
    closest = {(p["into"], p["part"], p["portal"]): p["closest_pose"] for p in rep["portals"]}
    assert len(closest) == len(patches(lib)[k].entries) + len(patches(lib)[k].exits)
    loose = _core.props.connect_prop(lib, types, tiles, (0.0, 0.0), inst, pose_threshold=1.0, widen_steps=0)
    assert len(loose["bridge_into"]) > 0
    for b in bridge_dicts(loose):
        c = closest[(b["into"], b["part"], b["portal"])]
        assert c is not None and b["pose_distance"] >= c - 1e-6
    # Widened from a threshold that finds nothing: recorded, and respected.
    start = 0.6 * min(c for c in closest.values() if c is not None)
    wide = _core.props.connect_prop(lib, types, tiles, (0.0, 0.0), inst, pose_threshold=start, widen_steps=4,
                                    widen_pose_factor=3.0)
    for side, into in (("into", True), ("out", False)):
        used = wide["report"][side]["pose_threshold"]
        assert start - 1e-6 <= used <= 3.0 * start + 1e-6
        assert (wide["report"][side]["widen_steps"] > 0) == (used > start + 1e-6)
        d = wide["bridge_pose_distance"][wide["bridge_into"] == into]
        assert np.all(d < used + 1e-6)


def bridge_dicts(links):
    from motionpatch import props_connect
    return props_connect.bridge_list(links)


def run_cli(*args):
    import subprocess
    import sys
    return subprocess.run([sys.executable, "-m", "motionpatch", *map(str, args)], capture_output=True, text=True,
                          timeout=600)


def test_check_and_simulate_say_why_a_prop_cannot_be_joined(lib, tmp_path):
    """A prop no bridge reaches (here: a pose threshold nothing meets, no
    widening) is named with the reason and what would help, by check (which
    fails saying why) and simulate (a warning on stderr and in --json, and a
    non-zero exit when no prop of the layout can be used); at the defaults
    the same layout connects and both say nothing."""
    import json
    path = tmp_path / "props.mpl"
    lib.save(str(path))
    layout = motionpatch.Layout.grid(W, H)
    layout.add_prop("box A", "climb_box", 4.9, 4.6, 0.7)
    lay = tmp_path / "layout.json"
    lay.write_text(json.dumps(layout.to_json()))
    strict = ["--connect", "pose_threshold=0.001", "--connect", "widen_steps=0"]
    r = run_cli("check", path, "--layout", lay, "--random-walk", 2000, *strict)
    assert r.returncode == 1
    assert "prop 'box A' cannot be used: no bridge into the patch: the closest floor pose is" in r.stdout
    assert "(placed at 4.90, 4.60); what would help: raise pose_threshold to" in r.stdout
    assert "FAILED: 1 of 1 props cannot be joined to the floor" in r.stdout
    r = run_cli("simulate", "--library", path, "--layout", lay, "--characters", 2, "--seconds", 0.5, "--json", *strict)
    assert r.returncode == 1, r.stderr
    assert "warning: prop 'box A' cannot be used: no bridge into the patch" in r.stderr
    warnings = json.loads(r.stdout)["warnings"]
    assert any("prop 'box A' cannot be used" in w for w in warnings)
    assert any("none of the layout's 1 props can be used" in w for w in warnings)
    r = run_cli("simulate", "--library", path, "--layout", lay, "--characters", 2, "--seconds", 0.5, "--json")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["warnings"] == [] and "warning" not in r.stderr


def test_check_and_simulate_name_props_joined_but_out_of_reach(lib, tmp_path):
    """A prop with bridges both ways is still of no use when every bridge
    starts on forbidden floor, or when nobody may choose it (use probability
    0): check and simulate name it and say why (they only warned about props
    with no bridge before); the same prop on walkable floor is reachable and
    crowds use it."""
    import json
    from motionpatch import props_connect
    from motionpatch.crowd import layout_random_walk
    path = tmp_path / "props.mpl"
    lib.save(str(path))
    layout = motionpatch.Layout.grid(W, H)
    layout.add_prop("box A", "climb_box", 4.9, 4.6, 0.7)
    open_walk = layout_random_walk(lib, layout, transitions=20000, seed=1)["props"][0]
    assert open_walk["reachable"] and open_walk["reach"]["in_usable"] > 0 and open_walk["uses"] > 0
    assert props_connect.unreachable([open_walk]) == []
    for i in range(2, W):
        for j in range(H):
            layout.set_cell(i, j, "forbidden")
    walk = layout_random_walk(lib, layout, transitions=20000, seed=1)["props"][0]
    assert walk["bridges_in"] > 0 and walk["bridges_out"] > 0  # joined, as before
    assert not walk["reachable"] and walk["uses"] == 0
    assert walk["reach"]["in_forbidden"] == walk["bridges_in"] and walk["reach"]["in_usable"] == 0
    lay = tmp_path / "layout.json"
    lay.write_text(json.dumps(layout.to_json()))
    r = run_cli("check", path, "--layout", lay, "--random-walk", 2000)
    assert r.returncode == 1
    assert "prop 'box A' cannot be reached: none of its" in r.stdout and "start on forbidden cells" in r.stdout
    assert "what would help: make the cells around the prop walkable" in r.stdout
    assert "FAILED: 1 of 1 props are joined but no one can use them" in r.stdout
    r = run_cli("simulate", "--library", path, "--layout", lay, "--characters", 2, "--seconds", 0.5, "--json")
    assert "warning: prop 'box A' cannot be reached" in r.stderr
    assert any("start on forbidden cells" in w for w in json.loads(r.stdout)["warnings"])
    shy = motionpatch.Layout.grid(W, H)
    shy.add_prop("box B", "climb_box", 4.9, 4.6, 0.7, use_probability=0.0)
    stats = motionpatch.Crowd(lib, shy, characters=2).prop_stats()
    msgs = [props_connect.unreachable_message(u) for u in props_connect.unreachable(stats)]
    assert msgs == ["prop 'box B' will never be used: its use probability is 0 (placed at 4.90, 4.60); "
                    "what would help: set a use probability above 0"]


def test_connect_cache_is_the_callers(lib):
    """The connect step keeps nothing between calls by itself: a caller's
    ConnectCache holds the tile index and the joint table (one tile here),
    gives the same links as a call without one, and is emptied by clear();
    a crowd and a layout walk take one too."""
    from motionpatch.crowd import layout_random_walk
    types, tiles = layout_arrays()
    k = patch_index(lib, "hurdle")
    inst = ("h", k, 4.4, 4.1, 0.3, 0)
    cache = _core.props.ConnectCache()
    assert cache.tiles == 0 and cache.bytes == 0
    alone = _core.props.connect_prop(lib, types, tiles, (0.0, 0.0), inst)
    cached = _core.props.connect_prop(lib, types, tiles, (0.0, 0.0), inst, cache=cache)
    again = _core.props.connect_prop(lib, types, tiles, (0.0, 0.0), inst, cache=cache)
    assert cache.tiles == 1 and cache.bytes > 10_000_000  # the walk tile's index and the frame table
    for key in ("bridge_cell", "bridge_tile_conn", "sample_frame", "sample_pose", "blocked"):
        assert np.array_equal(alone[key], cached[key]) and np.array_equal(cached[key], again[key])
    cache.clear()
    assert cache.tiles == 0 and cache.bytes == 0
    layout = motionpatch.Layout.grid(W, H)
    layout.add_prop("h", "hurdle", 4.4, 4.1, 0.3)
    walk = layout_random_walk(lib, layout, transitions=2000, connect_cache=cache)
    assert cache.tiles == 1 and walk["props"][0]["bridges_in"] == int(alone["bridge_into"].sum())
    with pytest.raises(motionpatch.MotionPatchError, match="cache must be a motionpatch._core.props.ConnectCache"):
        _core.props.connect_prop(lib, types, tiles, (0.0, 0.0), inst, cache="not a cache")
