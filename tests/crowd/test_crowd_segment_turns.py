"""Turns inside a segment (docs/runtime.md "Turns inside a segment"): the
turn search against a NumPy brute force over every sample of the tile (its
distances also by the frame distance the similarity search uses,
motion/frame_distance.h, with its default joint weights), and
crowds with turns on: no dead ends under repaints, deterministic, turns
blended within the junction quality, and off = the crowd without turns.
The walk tile is built from the embedded sample (session-scoped)."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import motionpatch as mp
from motionpatch import _core

SAMPLE = Path(__file__).resolve().parents[2] / "data" / "sample" / "bandai_namco" / "dataset-2"

STRIDE, MIN_TAIL, POS_TOL, HEAD_TOL, THRESHOLD, NU, MU = 4, 8, 0.05, 0.1, 0.15, 0.1, 0.1


@pytest.fixture(scope="module")
def sample_tile():
    # The embedded sample's walks (the repository's own data, so the tile is small and the same everywhere).
    files = [str(p) for sub in ("walk", "walk-turn-left", "walk-turn-right") for p in mp.take_files(SAMPLE / sub, "*_normal_*.bvh")]
    return mp.build_tile(mp.load_bvh(files, scale=0.01), threads=2)


# ---- NumPy oracle of the transition distance ---------------------------------

def qmul(a, b):
    w1, x1, y1, z1 = np.moveaxis(a, -1, 0)
    w2, x2, y2, z2 = np.moveaxis(b, -1, 0)
    return np.stack([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2], -1)


def rotvec(q):
    q = np.where(q[..., :1] < 0, -q, q)
    v = q[..., 1:]
    s = np.linalg.norm(v, axis=-1, keepdims=True)
    ang = 2 * np.arctan2(s, q[..., :1])
    return np.where(s > 1e-12, v / np.maximum(s, 1e-300) * ang, 2 * v)


class Oracle:
    def __init__(self, lib, patch=0):
        m = lib.motion
        parents = np.asarray(m.parents)
        pelvis = int(m.skeleton.pelvis)
        J = len(parents)
        depth = np.full(J, -1)
        children = np.bincount(parents[parents >= 0], minlength=J)
        for j in range(J):
            if j == pelvis:
                depth[j] = 0
            elif parents[j] >= 0 and depth[parents[j]] >= 0:
                depth[j] = depth[parents[j]] + 1
        joints = [j for j in range(J) if depth[j] >= 0 and children[j] > 0]
        w = np.array([1 / (1 + depth[j]) for j in joints])
        self.w = w / w.sum()
        self.joints = joints
        rot = np.asarray(m.rotations, np.float64)
        chain = []
        j = pelvis
        while j >= 0:
            chain.insert(0, j)
            j = parents[j]
        pel = rot[:, chain[0]]
        for j in chain[1:]:
            pel = qmul(pel, rot[:, j])
        pel /= np.linalg.norm(pel, axis=-1, keepdims=True)
        self.q = np.concatenate([pel[:, None], rot[:, joints[1:]]], 1)  # frames x weighted joints x 4
        self.fps = float(m.fps)
        p = lib.patch(patch)
        self.samples, self.conns, self.exits = p.samples, p.connections, p.exits
        counts = self.conns["sample_count"]
        self.conn_of = np.repeat(np.arange(len(counts)), counts)
        self.index = np.arange(len(self.samples)) - np.repeat(self.conns["first_sample"], counts)
        ok = (self.index >= 1) & (self.index + MIN_TAIL < counts[self.conn_of])
        self.targets = np.nonzero(ok)[0]

    def velocity(self, g):
        s, n = self.samples[g], self.samples[g + 1]
        dx, dy = n["x"].astype(np.float64) - s["x"], n["y"].astype(np.float64) - s["y"]
        c, si = np.cos(s["yaw"].astype(np.float64)), np.sin(s["yaw"].astype(np.float64))
        return np.stack([(c * dx + si * dy) * self.fps, (-si * dx + c * dy) * self.fps], -1).astype(np.float32)

    def rates(self, g):
        """Rotation rates [rad/s] of global samples g towards their next played samples."""
        f, fn = self.samples["frame"][g], self.samples["frame"][g + 1]
        return rotvec(qmul(self.q[f] * [1, -1, -1, -1], self.q[fn])) * self.fps

    def distance(self, ga, gb):
        """Transition distance from global sample ga to global samples gb (array)."""
        fa, fb = self.samples["frame"][ga], self.samples["frame"][gb]
        rel = qmul(self.q[fa][None] * [1, -1, -1, -1], self.q[fb])  # the geodesic angle per joint
        theta = 2 * np.arctan2(np.linalg.norm(rel[..., 1:], axis=-1), np.abs(rel[..., 0]))
        pose = (self.w * theta ** 2).sum(-1)
        rates = (self.w * ((self.rates(ga)[None] - self.rates(gb)) ** 2).sum(-1)).sum(-1) * NU ** 2
        vel = MU ** 2 * ((self.velocity(np.array([ga])) - self.velocity(gb)).astype(np.float64) ** 2).sum(-1)
        return np.sqrt(pose + rates + vel)

    def shared_distance(self, ga, gb):
        """The same by the similarity search's frame distance (motion/frame_distance.h) over these features."""
        def features(g):
            v = np.zeros(3)
            v[:2] = self.velocity(np.array([g]))[0]
            return self.q[self.samples["frame"][g]], self.rates(g), v
        (qa, wa, va), (qb, wb, vb) = features(ga), features(gb)
        return _core.frame_features_distance(qa, qb, wa, wb, va, vb, self.w, NU, MU)

    def nearest_per_side(self, a, i):
        """{side: (distance, conn, sample)} by brute force over every target sample."""
        ga = self.conns["first_sample"][a] + i
        s, t = self.samples[ga], self.targets
        ex = self.samples["x"][t].astype(np.float64) - s["x"]
        ey = self.samples["y"][t].astype(np.float64) - s["y"]
        dh = np.remainder(self.samples["yaw"][t].astype(np.float64) - s["yaw"] + math.pi, 2 * math.pi) - math.pi
        exit_b = self.conns["exit"][self.conn_of[t]]
        near = t[(ex * ex + ey * ey < POS_TOL ** 2) & (np.abs(dh) < HEAD_TOL) & (exit_b != self.conns["exit"][a])]
        out = {}
        if not len(near):
            return out
        dist = self.distance(ga, near)
        keep = dist < THRESHOLD
        for g, d in zip(near[keep], dist[keep]):
            side = int(self.exits["side"][self.conns["exit"][self.conn_of[g]]])
            if side not in out or d < out[side][0]:
                out[side] = (float(d), int(self.conn_of[g]), int(self.index[g]))
        return out


def test_turns_are_the_nearest_pose_per_side_within_the_tolerances(sample_tile):
    oracle = Oracle(sample_tile)
    rng = np.random.default_rng(3)
    conns = sorted(int(c) for c in rng.choice(len(oracle.conns), 12, replace=False))
    table = _core.segment_turn_table(sample_tile, 0, conns)
    found = 0
    for a in conns:
        count = int(oracle.conns["sample_count"][a])
        rows = table["from_conn"] == a
        listed_points = set(table["at"][rows].tolist())
        assert all(p % STRIDE == 0 and STRIDE <= p and p + MIN_TAIL < count for p in listed_points)
        for i in range(STRIDE, count - MIN_TAIL, STRIDE):
            want = oracle.nearest_per_side(a, i)
            here = rows & (table["at"] == i)
            got = list(zip(table["to_conn"][here], table["to_sample"][here], table["distance"][here]))
            assert len(got) == len(want), (a, i, got, want)
            for b, j, d in got:
                side = int(oracle.exits["side"][oracle.conns["exit"][b]])
                gb = oracle.conns["first_sample"][b] + j
                d_oracle = float(oracle.distance(oracle.conns["first_sample"][a] + i, np.array([gb]))[0])
                assert abs(d_oracle - d) < 1e-4 and d < THRESHOLD
                assert abs(oracle.shared_distance(oracle.conns["first_sample"][a] + i, gb) - d) < 1e-4
                assert d_oracle <= want[side][0] + 1e-4, (a, i, side, d_oracle, want[side])
                found += 1
    assert found > 20  # the check saw turns, not only empty points


@pytest.mark.parametrize("params", [{}, {"position_tolerance": 0.15, "heading_tolerance": 0.3, "threshold": 0.3,
                                          "stride": 2, "min_tail": 4}], ids=["default", "wide"])
def test_turns_are_exactly_the_reference_searchs(sample_tile, params):
    """The search keeps each library frame's distance terms and sums them again for every sample playing that
    frame; the reference computes every distance afresh by frame_distance2. Same lists to the bit, on many points."""
    conns = sorted(int(c) for c in np.random.default_rng(5).choice(len(sample_tile.patch(0).connections), 60,
                                                                   replace=False))
    p = _core.SegmentTurnParams()
    for k, v in params.items():
        setattr(p, k, v)
    fast = _core.segment_turn_table(sample_tile, 0, conns, p)
    ref = _core.segment_turn_table(sample_tile, 0, conns, p, reference=True)
    assert len(ref["at"]) > 100  # points with turns, not only empty ones
    for key in ("from_conn", "at", "to_conn", "to_sample", "distance"):
        assert np.array_equal(fast[key], ref[key]), key


@pytest.mark.parametrize("first, then", [(0b0101, 15), (0b0010, 0b1010), (0b1000, 0b0111)])
def test_turns_searched_side_by_side_are_the_reference_searchs(sample_tile, first, then):
    """A crowd asks only for the sides a turn could usefully leave through; each side's nearest pose is searched
    apart and kept. Asked for some sides, then others, the lists are the reference's (all sides at once) on
    those sides, to the bit."""
    conns = sorted(int(c) for c in np.random.default_rng(7).choice(len(sample_tile.patch(0).connections), 40,
                                                                   replace=False))
    p = _core.SegmentTurnParams()
    for k, v in {"position_tolerance": 0.15, "heading_tolerance": 0.3, "threshold": 0.3, "stride": 2,
                 "min_tail": 4}.items():
        setattr(p, k, v)
    ref = _core.segment_turn_table(sample_tile, 0, conns, p, reference=True)
    exit_side = np.asarray(sample_tile.patch(0).exits["side"]) & 3
    conn_exit = np.asarray(sample_tile.patch(0).connections["exit"])
    on_then = ((1 << exit_side[conn_exit[ref["to_conn"]]]) & then) != 0
    split = _core.segment_turn_table(sample_tile, 0, conns, p, sides=then, first_sides=first)
    assert on_then.sum() > 50 and (then == 15 or (~on_then).sum() > 0)  # the mask kept turns (and dropped some)
    for key in ("from_conn", "at", "to_conn", "to_sample", "distance"):
        assert np.array_equal(split[key], ref[key][on_then]), key


def test_turn_distance_is_the_similarity_frame_distance(sample_tile):
    # The runtime's weights are the similarity search's default joint weights ...
    oracle = Oracle(sample_tile)
    shared = np.asarray(mp.default_joint_weights(sample_tile.motion.skeleton))
    assert np.nonzero(shared)[0].tolist() == oracle.joints and np.allclose(shared[oracle.joints], oracle.w, rtol=1e-12)
    # ... and its distance the shared definition evaluated on the samples' features.
    c, rng = oracle.conns, np.random.default_rng(5)
    for _ in range(40):
        a, b = (int(x) for x in rng.integers(0, len(c), 2))
        i = int(rng.integers(0, c["sample_count"][a] - 1))
        j = int(rng.integers(0, c["sample_count"][b] - 1))
        got = _core.segment_turn_distance(sample_tile, 0, a, i, b, j)
        assert got == pytest.approx(oracle.shared_distance(c["first_sample"][a] + i, c["first_sample"][b] + j), abs=2e-5)


def test_turn_distance_counts_pose_rates_and_velocity(sample_tile):
    oracle = Oracle(sample_tile)
    c = oracle.conns
    a, b = 0, len(c) // 2
    i, j = 5, 7
    want = float(oracle.distance(c["first_sample"][a] + i, np.array([c["first_sample"][b] + j]))[0])
    assert _core.segment_turn_distance(sample_tile, 0, a, i, b, j) == pytest.approx(want, abs=1e-5)
    assert want > 0.05  # two unrelated frames are far apart


def grid_crowd(lib, turns, characters=40, seed=5, side=8, **kw):
    return mp.Crowd(lib, mp.Layout.grid(side, side), characters=characters, seed=seed, segment_turns=turns, **kw)


def run_with_repaints(crowd, seconds, seed, poses=False):
    rng = np.random.default_rng(seed)
    side = crowd.layout.width
    fps, painted, out = int(crowd.fps), None, []
    for _ in range(int(seconds)):
        if painted:
            crowd.repaint(*painted, "walkable")
        painted = tuple(int(v) for v in rng.integers(1, side - 1, 2))
        crowd.repaint(*painted, "forbidden")
        r = crowd.step(fps) if poses else crowd.step(fps, poses=False)
        if poses:
            out.append(r.rotations.copy())
    return out


def test_turns_off_plays_as_a_crowd_without_the_option(sample_tile):
    plain = mp.Crowd(sample_tile, mp.Layout.grid(8, 8), characters=30, seed=5)
    off = grid_crowd(sample_tile, False, characters=30)
    on = grid_crowd(sample_tile, True, characters=30)
    a, b, c = (run_with_repaints(x, 6, 2, poses=True) for x in (plain, off, on))
    assert all(np.array_equal(x, y) for x, y in zip(a, b))
    assert off.stats["segment_turns"] == 0 and off._core.segment_turn_points() == 0
    assert on.stats["segment_turns"] > 0  # the option changes something
    assert not all(np.array_equal(x, y) for x, y in zip(a, c))


def test_turns_are_deterministic_per_seed(sample_tile):
    runs = [grid_crowd(sample_tile, True, characters=30) for _ in range(2)]
    poses = [run_with_repaints(c, 5, 7, poses=True) for c in runs]
    assert all(np.array_equal(x, y) for x, y in zip(*poses))
    assert runs[0].stats["segment_turns"] == runs[1].stats["segment_turns"] > 0


def test_turn_junctions_stay_within_the_junction_quality(sample_tile):
    ratios = {}
    for turns in (False, True):
        c = grid_crowd(sample_tile, turns, characters=60)
        run_with_repaints(c, 20, 3)
        tiles = c.stats["motion"]["kinds"]["tiles"]["output"]
        ratios[turns] = (tiles["junction_step_p999_ratio"], tiles["junction_accel_p999_ratio"])
        if turns:
            assert c.stats["segment_turns"] > 30
    for k in range(2):
        assert ratios[True][k] <= 1.5 and ratios[True][k] <= 1.2 * ratios[False][k], ratios


@pytest.mark.slow
def test_a_million_transitions_with_repaints_and_turns_reach_no_dead_end(sample_tile):
    # Few characters for long: a transition costs the same per character-frame, and 1,000 characters on
    # 144 cells spent most of the time in avoidance (~3x slower for the same 10^6 transitions).
    c = grid_crowd(sample_tile, True, characters=100, seed=11, side=12, measure=False, avoidance_radius=0.4)
    rng = np.random.default_rng(1)
    painted = []
    while c.stats["junctions"] + c.stats["segment_turns"] < 1_000_000:
        if len(painted) > 6:
            c.repaint(*painted.pop(0), "walkable")
        cell = tuple(int(v) for v in rng.integers(1, 11, 2))
        c.repaint(*cell, "forbidden")
        painted.append(cell)
        c.step(30, poses=False)
    s = c.stats
    assert s["dead_ends"] == 0 and s["segment_turns"] > 1000
    # Nobody is committed to go nowhere: every character's segment leads into a cell.
    assert (c._core.character_destination_cells() >= 0).all()


def test_turn_params_reach_the_search_and_bad_ones_raise(sample_tile):
    # A stride longer than any connection leaves no turn point; the default has many.
    runs = {}
    for name, params in (("default", None), ("none", {"stride": 10 ** 6})):
        c = grid_crowd(sample_tile, True, characters=20, segment_turn_params=params)
        run_with_repaints(c, 3, 2)
        runs[name] = (c._core.segment_turn_points(), c.stats["segment_turns"])
    assert runs["default"][0] > 0 and runs["none"] == (0, 0), runs
    with pytest.raises(mp.MotionPatchError, match="unknown name 'strid'"):
        grid_crowd(sample_tile, True, segment_turn_params={"strid": 2})
    with pytest.raises(mp.MotionPatchError, match="threshold must be > 0"):
        grid_crowd(sample_tile, True, segment_turn_params={"threshold": 0})
    with pytest.raises(mp.MotionPatchError, match="position_tolerance must be in"):
        grid_crowd(sample_tile, True, segment_turn_params={"position_tolerance": 2.0})


WIDE = {"position_tolerance": 0.15, "heading_tolerance": 0.3, "threshold": 0.3, "stride": 2, "min_tail": 4}


def watch_repaints(lib, turns, characters=200, seconds=40, seed=2, side=8):
    """bench_segment_turns.py's repaint case: every 2 s a random inner cell painted forbidden; the characters
    committed to enter it are watched until their committed way no longer leads into or through it.
    Returns (mean reaction [s], share that still entered, close encounters per character-minute)."""
    crowd = grid_crowd(lib, turns, characters=characters, seed=seed, side=side, segment_turn_params=WIDE)
    fps, rng, core = int(crowd.fps), np.random.default_rng(seed), crowd._core
    crowd.step(fps)
    watched, went_in, reactions, entered, painted = {}, set(), [], [], None
    for f in range(seconds * fps):
        if f % (2 * fps) == 0:
            if painted:
                crowd.repaint(*painted, "walkable")
            reactions += [f - t0 for t0 in watched.values()]  # still on the way when painted back
            painted = tuple(int(v) for v in rng.integers(1, side - 1, 2))
            crowd.repaint(*painted, "forbidden")
            x = painted[1] * side + painted[0]
            dest, here = core.character_destination_cells(), core.character_cells()
            watched, went_in = {int(k): f for k in np.nonzero((dest == x) & (here != x))[0]}, set()
        crowd.step(1, poses=False)
        if watched:
            dest, here = core.character_destination_cells(), core.character_cells()
            for k in list(watched):
                if here[k] == x:
                    went_in.add(k)
                elif dest[k] != x:
                    reactions.append(f + 1 - watched.pop(k))
                    entered.append(k in went_in)
    s = crowd.stats
    return np.mean(reactions) / fps, float(np.mean(entered)), s["close_encounters"] / (characters * seconds / 60)


@pytest.mark.slow
def test_wide_turns_react_twice_as_fast_to_a_repaint_with_fewer_encounters(sample_tile):
    # The goal in a dense crowd (200 characters on 64 cells). Before turns away from a painted cell
    # were taken when every one met somebody, avoidance kept most of them from turning (1.43 s against
    # 1.95 s, 32 % still walked in).
    off, on = (watch_repaints(sample_tile, turns) for turns in (False, True))
    assert 2 * on[0] <= off[0] and on[1] < 0.25 and off[1] == 1.0, (off, on)
    assert on[2] < off[2], (off, on)
