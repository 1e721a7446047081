"""Foot contact locking in the crowd's output (native/runtime/foot_lock.h,
docs/runtime.md "Foot locking"), checked by an independent NumPy forward
kinematics of the poses on the walking tile built from Bandai Namco:
planted ankles stay put, bones keep their lengths, nothing but the legs
changes, no knee pops (joint steps within 1.5x the source's), deterministic
per seed, and the motion statistics per segment kind before and after."""
from __future__ import annotations

import numpy as np
import pytest

import motionpatch as mp
from crowd_fixtures import walk_tile_library  # noqa: F401  (fixture)
from motionpatch.crowd_playback import simulate_played
from pose_oracle import body_joints, connection_steps, world_positions  # NumPy oracle


def source_max_step(lib):
    """Largest frame-to-frame change of a body joint relative to the pelvis
    over the library motion as its connections play it (consecutive capture
    frames only): the yardstick for pops."""
    return float(connection_steps(lib).max())


def contact_runs(flags):
    """[first, last] of each run of 1s."""
    runs, t, n = [], 0, len(flags)
    while t < n:
        if not flags[t]:
            t += 1
            continue
        e = t
        while e + 1 < n and flags[e + 1]:
            e += 1
        runs.append((t, e))
        t = e + 1
    return runs


@pytest.fixture(scope="module")
def runs(walk_tile_library):
    lib, layout = walk_tile_library, mp.Layout.grid(6, 6)
    out = {}
    for lock in (True, False):
        crowd = mp.Crowd(lib, layout, characters=24, seed=11, foot_lock=lock)
        result, played = simulate_played(crowd, 8.0)
        pos = world_positions(result.rotations, result.root_positions, crowd.parents,
                              np.asarray(crowd.offsets, np.float64))
        out[lock] = dict(crowd=crowd, result=result, played=played, pos=pos, feet=crowd._core.foot_contacts())
    return out


def test_legs_found_and_contacts_plausible(runs, walk_tile_library):
    crowd, feet = runs[True]["crowd"], runs[True]["feet"]
    names = [tuple(crowd.joint_names[j] for j in leg) for leg in feet["legs"]]
    assert sorted(names) == [("UpperLeg_L", "LowerLeg_L", "Foot_L"), ("UpperLeg_R", "LowerLeg_R", "Foot_R")]
    contact = feet["contact"]
    assert contact.shape == (walk_tile_library.motion.frame_count, 2)
    # Walking: each foot is planted for roughly 30-70 % of the time, and the
    # two are not planted on the same frames only.
    assert np.all((contact.mean(0) > 0.3) & (contact.mean(0) < 0.7)), contact.mean(0)
    assert (contact[:, 0] != contact[:, 1]).mean() > 0.2


def test_planted_ankles_stay_put(runs):
    on, off = runs[True], runs[False]
    offsets = np.asarray(on["crowd"].offsets, np.float64)
    moved, moved_off, reachable = [], [], []
    for leg, (hip, knee, ankle) in enumerate(on["feet"]["legs"]):
        length = np.linalg.norm(offsets[knee]) + np.linalg.norm(offsets[ankle])
        for k in range(on["played"].shape[0]):
            flags = on["feet"]["contact"][on["played"][k], leg]
            for a, b in contact_runs(flags):
                # A lock starts at the first frame whose shown (unlocked) ankle moved
                # less than start_speed (1 leg length/s) since the frame before.
                steps = np.linalg.norm(np.diff(off["pos"][k, max(a - 1, 0):b + 1, ankle], axis=0), axis=-1)
                slow = np.flatnonzero(steps <= length / on["crowd"].fps) if a > 0 else np.array([0])
                if slow.size == 0:
                    continue
                a += int(slow[0])
                p, q = on["pos"][k, a:b + 1, ankle], off["pos"][k, a:b + 1, ankle]
                moved.append(np.linalg.norm(p - p[0], axis=-1).max())
                moved_off.append(np.linalg.norm(q - q[0], axis=-1).max())
                # Held wherever the lock is in reach: no farther from the hip than
                # 98.5 % of the leg or than the unlocked ankle (beyond, the goal is
                # drawn in so the knee never locks straight; docs/runtime.md).
                hips = off["pos"][k, a:b + 1, hip]
                reach = np.linalg.norm(p[0] - hips, axis=-1)
                free = np.linalg.norm(q - hips, axis=-1)
                reachable.append(bool(np.all(reach <= np.maximum(0.985 * length, free) + 1e-4)))
    moved, moved_off, reachable = map(np.asarray, (moved, moved_off, reachable))
    # Enough contacts where the lock is in reach for the max below to mean something
    # (the share depends on the library: 0.5 on the embedded sample, more on the full takes).
    assert len(moved) > 200 and reachable.sum() > 100, reachable.sum()
    assert moved[reachable].max() < 0.001, np.sort(moved[reachable])[-5:]  # held wherever the leg can reach
    assert (moved < 0.01).mean() > 0.85                                     # < 1 cm in nearly all contacts
    assert np.median(moved) < 0.003 and np.percentile(moved, 90) < 0.012
    assert np.mean(moved) < 0.2 * np.mean(moved_off)                       # unlocked feet skate several cm


def heel_off_runs(ankle_flags, toe_flags):
    """[first, last] of each run of toe-only frames that follows an ankle contact directly (the heel off)."""
    return [(a, b) for a, b in contact_runs(toe_flags) if a > 0 and ankle_flags[a - 1]]


def test_toes_held_through_heel_off(runs):
    """After the heel lifts, the toe (the ball of the foot, the joint the
    sliding statistics measure) is held where it was: the ankle's rotation
    and place follow from the held toe. Measured against the same crowd
    unlocked (the same blended motion)."""
    on, off = runs[True], runs[False]
    parents = on["crowd"].parents
    moved, moved_off = [], []
    for leg, (hip, knee, ankle) in enumerate(on["feet"]["legs"]):
        toe = next(j for j in range(len(parents)) if parents[j] == ankle)
        for k in range(on["played"].shape[0]):
            frames = on["played"][k]
            for a, b in heel_off_runs(on["feet"]["contact"][frames, leg], on["feet"]["toe_contact"][frames, leg]):
                p, q = on["pos"][k, a:b + 1, toe], off["pos"][k, a:b + 1, toe]
                moved.append(np.linalg.norm(p - p[0], axis=-1).max())
                moved_off.append(np.linalg.norm(q - q[0], axis=-1).max())
    moved, moved_off = np.asarray(moved), np.asarray(moved_off)
    assert len(moved) > 100, len(moved)
    # Held in most heel-offs, against the same heel-offs unlocked. A toe the leg cannot
    # reach is let go, not dragged, and a heel-off after an ankle lock that never started
    # (the foot still moving fast, docs/runtime.md) is not held, so the figures are
    # relative: on the embedded sample the median is 1.8 mm, on the full takes 0.002 mm.
    assert np.median(moved) < 0.003 and np.median(moved) < 0.5 * np.median(moved_off), (
        np.median(moved), np.median(moved_off))
    assert np.mean(moved) < 0.5 * np.mean(moved_off), (np.mean(moved), np.mean(moved_off))


def test_ik_keeps_bone_lengths_and_changes_only_the_legs(runs):
    on, off = runs[True], runs[False]
    crowd = on["crowd"]
    offsets, parents = np.asarray(crowd.offsets, np.float64), crowd.parents
    pos = on["pos"]
    for j in range(1, len(parents)):
        length = np.linalg.norm(pos[..., j, :] - pos[..., parents[j], :], axis=-1)
        assert np.abs(length - np.linalg.norm(offsets[j])).max() < 1e-5, crowd.joint_names[j]
    legs = sorted({j for leg in on["feet"]["legs"] for j in leg})
    others = [j for j in range(len(parents)) if j not in legs]
    a, b = on["result"], off["result"]
    assert np.array_equal(a.root_positions, b.root_positions)
    assert np.array_equal(a.rotations[:, :, others], b.rotations[:, :, others])
    assert not np.array_equal(a.rotations[:, :, legs], b.rotations[:, :, legs])


def test_no_knee_pops(runs, walk_tile_library):
    on, off = runs[True], runs[False]
    pel, body = walk_tile_library.motion.skeleton.pelvis, body_joints(walk_tile_library)

    def max_step(pos):
        rel = (pos - pos[..., pel:pel + 1, :])[..., body, :]
        return float(np.linalg.norm(np.diff(rel, axis=1), axis=-1).max())

    source = source_max_step(walk_tile_library)
    assert max_step(on["pos"]) <= 1.5 * source, (max_step(on["pos"]), max_step(off["pos"]), source)
    # knees keep bending forward: the knee's side of the hip-ankle line never flips while a foot is locked
    for hip, knee, ankle in on["feet"]["legs"]:
        p = on["pos"]
        bend_on = np.cross(p[..., knee, :] - p[..., hip, :], p[..., ankle, :] - p[..., knee, :])
        q = off["pos"]
        bend_off = np.cross(q[..., knee, :] - q[..., hip, :], q[..., ankle, :] - q[..., knee, :])
        bent = np.linalg.norm(bend_off, axis=-1) > 0.05 * np.linalg.norm(bend_off, axis=-1).max()
        same_side = np.sum(bend_on * bend_off, axis=-1) > 0
        assert same_side[bent].mean() > 0.999


def test_deterministic_per_seed_and_thread_count(walk_tile_library):
    layout = mp.Layout.grid(5, 5)

    def run(seed, threads=1):
        return mp.Crowd(walk_tile_library, layout, characters=8, seed=seed, threads=threads).simulate(5.0)

    a, b, c, d = run(3), run(3), run(3, threads=2), run(4)
    assert a.rotations.tobytes() == b.rotations.tobytes() == c.rotations.tobytes()
    assert a.stats["motion"] == c.stats["motion"]
    assert a.rotations.tobytes() != d.rotations.tobytes()


def test_statistics_per_kind_before_and_after_locking(runs):
    on = runs[True]["result"].stats["motion"]
    off = runs[False]["result"].stats["motion"]
    assert on["foot_lock"] is True and off["foot_lock"] is False
    assert on["locked_leg_frames"] > 0 and off["locked_leg_frames"] == 0
    for kind in ("tiles", "bridges", "patches", "all"):
        assert off["kinds"][kind]["unlocked"] is None
    tiles = on["kinds"]["tiles"]
    # before locking is exactly the unlocked crowd's output (the same poses, measured alike)
    assert tiles["unlocked"] == off["kinds"]["tiles"]["output"]
    assert on["kinds"]["all"]["output"]["foot_sliding"] == on["foot_sliding"]
    assert tiles["output"]["foot_sliding"]["mean"] < 0.85 * tiles["unlocked"]["foot_sliding"]["mean"]
    assert on["kinds"]["bridges"]["output"]["contact_frames"] == 0  # no props on this layout
    assert on["foot_sliding_ratio"] < off["foot_sliding_ratio"]


def test_feet_lift_with_the_free_foot(runs):
    """At release the foot leaves the floor with the unlocked foot: the
    vertical part of the release offset fades faster than the horizontal, so
    a toe held low (the heel off ends with the free toe a centimetre or two
    higher) is not dragged along the floor while it catches up (that drag
    was most of the locked crowd's sliding). Measured on the toe (the joint
    the sliding statistics measure) in the two frames after each contact
    ends, against the same crowd unlocked."""
    on, off = runs[True], runs[False]
    parents = on["crowd"].parents
    lag = []
    for leg, (hip, knee, ankle) in enumerate(on["feet"]["legs"]):
        toe = next(j for j in range(len(parents)) if parents[j] == ankle)
        planted = on["feet"]["contact"][:, leg] | on["feet"]["toe_contact"][:, leg]
        for k in range(on["played"].shape[0]):
            c = planted[on["played"][k]]
            for t in np.nonzero(c[:-3] & ~c[1:-2])[0] + 1:  # t: the first frame after a contact
                lag.extend(off["pos"][k, t + 1:t + 3, toe, 2] - on["pos"][k, t + 1:t + 3, toe, 2])
    lag = np.asarray(lag)
    assert len(lag) > 200, len(lag)
    # Before (both parts fading together): median 13 mm, mean 14 mm, 75th percentile 22 mm
    # below the free toe; now 2.3, 5.3 and 8.6 mm.
    assert np.median(lag) < 0.005 and np.mean(lag) < 0.008 and np.percentile(lag, 75) < 0.013, (
        np.median(lag), np.mean(lag), np.percentile(lag, 75))
