"""Prop junctions as smooth as the motion they join (runtime/blend_window.h):
into a bridge or a prop patch the junction's offset decays over a window
chosen from its size, so the acceleration the blend adds stays within the
library motion's own. Measured with the runtime's statistics per segment
kind (simulate --json motion.kinds), before foot locking (the blend alone):
the prop four times on a 16 x 14 floor, 300 characters, 60 s, seed 1.
Before (one fixed 0.07 s half-life) the climb box's bridges reached x2.9 of
the source's p99.9 junction acceleration and its patch joins x2.6.

The hurdle (#19): its patch joins meet offsets of 90 degrees at the knee
(the SFU run-up against a walk frame); the velocity offset, taken as the raw
difference of the turns (w_old - w_new), left a velocity jump there (patch
joins x2.44, bridges x1.59, as written, 600 characters x 120 s). It is now
matched through the offset (blend_window.h offset_rate_for_turn).

The yardstick (#19: "<= x1.5 the source's for prop frames", the source of a
prop frame being the prop take): bridges and prop patches join the walk to
the take, and a junction's output continues the motion arriving there, so
their `kinds` ratios are over the larger of the two sources' p99.9
(measure.h joined_source). The hurdle's bridge pose step was x1.58 of the
walk's alone: the take's own run-out leaving its exits (NumPy: the junction
step is the arriving step, median ratio 1.00), x0.85 of the take's."""
from __future__ import annotations

import numpy as np
import pytest

import motionpatch as mp
from pose_oracle import body_joints, connection_steps, world_positions  # NumPy oracle
from props_fixtures import props_library, real_tile  # noqa: F401  (fixtures)

PLACEMENTS = [(6.4, 6.4, 0.3), (19.2, 6.4, -1.2), (6.4, 16.0, 2.0), (19.2, 16.0, -2.6)]
PROPS = ["sit_box", "climb_box", "hurdle", "hurdles"]  # seat, box, obstacle, row (1 middle)


def prop_crowd(lib, name, characters=300, **params):
    layout = mp.Layout.grid(16, 14)
    for i, (x, y, yaw) in enumerate(PLACEMENTS):
        layout.add_prop(f"{name} {i}", name, x, y, yaw, periods=1 if name == "hurdles" else 0)
    return mp.Crowd(lib, layout, characters=characters, seed=1, measure=True, **params)


def kinds(lib, name, characters=300, seconds=60, **params):
    stats = prop_crowd(lib, name, characters, **params).simulate(seconds, poses=False).stats
    assert stats["dead_ends"] == 0
    return stats["motion"]["kinds"]


@pytest.mark.parametrize("name", ["sit_box", "climb_box"])
def test_prop_junction_acceleration_within_the_source(props_library, name):
    lib = props_library[0]
    k = kinds(lib, name)
    for kind in ("bridges", "patches"):
        blend = k[kind]["unlocked"]
        assert blend["junction_accel"]["count"] >= 10, f"{name}: too few {kind} junctions to measure"
        print(f"{name} {kind}: {blend['junction_accel']['count']} junction frames, accel p99.9 "
              f"x{blend['junction_accel_p999_ratio']:.2f}, step p99.9 x{blend['junction_step_p999_ratio']:.2f}")
        assert blend["junction_accel_p999_ratio"] <= 1.5, (name, kind, blend["junction_accel_p999_ratio"])
        assert blend["junction_step_p999_ratio"] <= 1.5, (name, kind, blend["junction_step_p999_ratio"])


def test_hurdle_bridge_locking_adds_no_pops(props_library):
    """Foot locking at bridge starts (#19): at a bridge-out start the blend
    carries a foot the new source frame has planted fast; a lock starting
    there stopped it within a frame (0.25 m/frame^2 pops, locked bridge
    accel p99.9 x3.4 of the source against x1.2 unlocked). Locks now start
    only where the shown ankle is slow."""
    k = kinds(props_library[0], "hurdle")["bridges"]
    locked, unlocked = k["output"]["junction_accel_p999_ratio"], k["unlocked"]["junction_accel_p999_ratio"]
    print(f"hurdle bridges accel p99.9: locked x{locked:.2f}, unlocked x{unlocked:.2f}")
    assert locked <= 1.5 * unlocked, (locked, unlocked)


def test_hurdle_junctions_match_velocity_through_large_offsets(props_library):
    """The hurdle's prop junctions within x1.5 of the walk's p99.9
    acceleration, as written and before locking (the old velocity offset:
    patch joins x2.44, bridges x1.59; with 300 characters x 60 s the worst
    join is not met, hence the longer run). Held to the walk (the tiles'
    source), not to the larger of the walk and the take the `kinds` ratios
    use: the blend's budget is the walk's (blend_window.h), and the take's
    own p99.9 (x2.3 of the walk's) would hide the old velocity jump."""
    k = kinds(props_library[0], "hurdle", characters=600, seconds=120)
    walk = k["tiles"]["output"]["source_accel_p999"]
    for kind in ("bridges", "patches"):
        for version in ("output", "unlocked"):
            m = k[kind][version]
            assert m["junction_accel"]["count"] >= 30, f"hurdle: too few {kind} junctions to measure"
            ratio = m["junction_accel"]["p999"] / walk
            print(f"hurdle {kind} {version}: {m['junction_accel']['count']} junction frames, accel p99.9 "
                  f"x{ratio:.2f} of the walk")
            assert ratio <= 1.5, (kind, version, ratio)


def prop_patch_indices(lib, name):
    """The patches of prop `name` (a row: its ends and middle, `name.*`)."""
    return [k for k in range(lib.patch_count) if lib.patch(k).name == name or lib.patch(k).name.startswith(name + ".")]


def prop_junction_steps(crowd, seconds):
    """NumPy forward kinematics of the output as written, frame by frame: per
    junction into a bridge or a prop patch (the segment kind or patch
    changes, or the played frame jumps) its pose step (largest change of a
    body joint relative to the pelvis, as the runtime measures it) and
    whether the motion arriving there is the prop take (a patch connection)."""
    core, lib = crowd._core, crowd.library
    C, J = crowd.characters, crowd.joints
    parents, offsets = np.asarray(crowd.parents), np.asarray(crowd.offsets, np.float64)
    body, pelvis = body_joints(lib), lib.motion.skeleton.pelvis
    rot, root = np.empty((C, 1, J, 4), np.float32), np.empty((C, 1, 3), np.float32)
    steps, from_take = [], []
    prev = None
    for _ in range(int(round(seconds * crowd.fps))):
        core.step(1, rot, root)
        pos = world_positions(rot[:, 0], root[:, 0], parents, offsets)
        now = ((pos - pos[:, pelvis:pelvis + 1])[:, body], core.segment_kinds().copy(), core.character_patches().copy(),
               core.played_frames().copy())
        if prev is not None:
            rel, kind, patch, played = now
            junction = (kind != 0) & ((kind != prev[1]) | (patch != prev[2]) | (played != prev[3] + 1))
            step = np.linalg.norm(rel - prev[0], axis=-1).max(-1)
            steps.append(step[junction])
            from_take.append(prev[1][junction] == 2)  # segment_kinds: 0 tile, 1 bridge in, 2 patch, 3 bridge out
        prev = now
    return np.concatenate(steps), np.concatenate(from_take)


@pytest.mark.parametrize("name", PROPS)
def test_prop_junction_steps_within_the_motions_they_join(props_library, name):
    """Issue #19's pose step goal for prop frames (p99.9 <= x1.5 of the
    source's), the source of a prop frame being the prop take. At a junction
    the output continues the arriving motion (the offset starts at the
    previous output extrapolated), so a junction leaving the take carries the
    take's own step: the hurdle's run-out reaches 0.15-0.17 m a frame at
    its exits, where the walk's p99.9 is 0.107 and the take's own 0.197; that
    was the old x1.58 of the walk. Oracle: NumPy forward kinematics of the
    output and of the library's connections. Junctions arriving from the
    walk (tiles, bridges) are held to the walk's p99.9, those arriving from
    the take to the larger of the two, and the runtime's `kinds` ratios
    (over measure.h joined_source) to the goal, with their reference checked
    against the oracle's."""
    lib = props_library[0]
    walk = np.percentile(connection_steps(lib, [k for k in range(lib.patch_count) if lib.patch(k).kind == "tile"],
                                          every=20), 99.9)
    take = np.percentile(connection_steps(lib, prop_patch_indices(lib, name)), 99.9)
    joined = max(walk, take)
    crowd = prop_crowd(lib, name)
    steps, from_take = prop_junction_steps(crowd, 60)
    assert from_take.sum() >= 5 and (~from_take).sum() >= 10, f"{name}: too few junctions to measure"
    from_walk_p999 = np.percentile(steps[~from_take], 99.9)
    from_take_p999 = np.percentile(steps[from_take], 99.9)
    print(f"{name}: walk p99.9 {walk:.4f}, take {take:.4f}; {len(steps)} junctions: from the walk "
          f"{from_walk_p999:.4f} (x{from_walk_p999 / walk:.2f} of the walk), from the take {from_take_p999:.4f} "
          f"(x{from_take_p999 / joined:.2f} of the larger, x{from_take_p999 / walk:.2f} of the walk)")
    assert from_walk_p999 <= 1.5 * walk, (name, from_walk_p999, walk)
    assert from_take_p999 <= 1.5 * joined, (name, from_take_p999, joined)
    k = crowd.stats["motion"]["kinds"]
    assert crowd.stats["dead_ends"] == 0
    for kind in ("bridges", "patches"):
        m = k[kind]["output"]
        assert m["source_step_p999"] == pytest.approx(joined, rel=0.05), (name, kind, m["source_step_p999"], joined)
        assert m["junction_step_p999_ratio"] <= 1.5, (name, kind, m["junction_step_p999_ratio"])
        assert m["junction_accel_p999_ratio"] <= 1.5, (name, kind, m["junction_accel_p999_ratio"])
    assert k["tiles"]["output"]["source_step_p999"] == pytest.approx(walk, rel=0.05)  # tiles: the walk alone
