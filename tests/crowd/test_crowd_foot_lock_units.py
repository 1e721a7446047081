"""Foot locking on capture in other units (docs/runtime.md "Foot locking"):
the Bandai Namco walk and turn takes (centimetres) rewritten as BVH in
metres and in inches (every OFFSET and position channel rescaled, the
rotations untouched), each imported with the unit guesser at default
settings, tile built and a crowd simulated with locking on. Same motion, so
the lock must give nearly the same figures as on the native-unit library:
contacts found per library frame, locked leg frames, the sliding ratio and
the planted ankles' motion by an independent NumPy forward kinematics. A
threshold taken in file units instead of leg lengths would lock nothing
(the metre take's legs are 100x shorter in file units) or everything
(inches, centimetres): the contact shares are also checked against what
walking has, and against a NumPy recount of the height rule in metres."""
from __future__ import annotations

import math
import numpy as np
import pytest

import motionpatch as mp
from crowd_fixtures import WALK_FOLDERS
from mocap_fixtures import mocap_root
from motionpatch.crowd_playback import simulate_played
from bvh_reference import plain_name, quat_rotate, take_text  # NumPy oracle
from test_crowd_foot_lock import contact_runs, world_positions

# File units per centimetre of the variants, and the metres per file unit the guesser must find.
VARIANTS = {"cm": (1.0, 0.01), "m": (0.01, 1.0), "inch": (1 / 2.54, 0.0254)}
TAKES_PER_FOLDER = 12  # a spread of styles per folder keeps three tile builds short


def rescaled_bvh(text: str, factor: float) -> str:
    """The BVH text with every length (OFFSETs, position channels) times `factor`."""
    head, _, motion = text.partition("MOTION")
    channels, out = [], []
    for line in head.splitlines():
        words = line.split()
        if words[:1] == ["OFFSET"]:
            indent = line[:len(line) - len(line.lstrip())]
            line = indent + "OFFSET " + " ".join(f"{float(w) * factor:.9g}" for w in words[1:4])
        elif words[:1] == ["CHANNELS"]:
            channels += [w.lower().endswith("position") for w in words[2:2 + int(words[1])]]
        out.append(line)
    lines = motion.strip().splitlines()
    frames = lines[2:]  # after "Frames:" and "Frame Time:"
    scale = np.where(channels, factor, 1.0)
    body = [" ".join(f"{v:.9g}" for v in np.asarray(f.split(), float) * scale) for f in frames]
    return "\n".join(out) + "\nMOTION\n" + "\n".join(lines[:2] + body) + "\n"


def walk_takes():
    root = mocap_root() / "bandai_namco" / "dataset-2"
    picked = []
    for sub in WALK_FOLDERS:
        files = mp.take_files(root / sub, "*_normal_*.bvh")
        picked += files[::max(1, len(files) // TAKES_PER_FOLDER)][:TAKES_PER_FOLDER]
    return picked


def crowd_figures(lib):
    """The locked crowd (24 characters x 8 s on 6 x 6 cells) and the same crowd unlocked."""
    runs = {}
    for lock in (True, False):
        crowd = mp.Crowd(lib, mp.Layout.grid(6, 6), characters=24, seed=11, foot_lock=lock)
        result, played = simulate_played(crowd, 8.0)
        pos = world_positions(result.rotations, result.root_positions, crowd.parents,
                              np.asarray(crowd.offsets, np.float64))
        runs[lock] = dict(crowd=crowd, result=result, played=played, pos=pos, feet=crowd._core.foot_contacts())
    return runs


@pytest.fixture(scope="module")
def variants(tmp_path_factory):
    takes = walk_takes()
    out = {}
    for name, (factor, _) in VARIANTS.items():
        folder = tmp_path_factory.mktemp(f"walk_{name}")
        paths = []
        for p in takes:
            dest = folder / plain_name(p)
            dest.write_text(rescaled_bvh(take_text(p), factor))
            paths.append(str(dest))
        lib = mp.build_tile(paths, threads=2)  # units guessed per file: the default
        out[name] = dict(lib=lib, guesses=[mp.guess_units(p) for p in paths], runs=crowd_figures(lib))
    return out


def planted_ankle_motion(runs):
    """Per ankle contact (from its first slow frame, as test_crowd_foot_lock):
    the locked ankle's farthest move from where the lock took it [m]."""
    on, off = runs[True], runs[False]
    offsets = np.asarray(on["crowd"].offsets, np.float64)
    moved = []
    for leg, (hip, knee, ankle) in enumerate(on["feet"]["legs"]):
        length = np.linalg.norm(offsets[knee]) + np.linalg.norm(offsets[ankle])
        for k in range(on["played"].shape[0]):
            for a, b in contact_runs(on["feet"]["contact"][on["played"][k], leg]):
                steps = np.linalg.norm(np.diff(off["pos"][k, max(a - 1, 0):b + 1, ankle], axis=0), axis=-1)
                slow = np.flatnonzero(steps <= length / on["crowd"].fps) if a > 0 else np.array([0])
                if slow.size:
                    p = on["pos"][k, a + int(slow[0]):b + 1, ankle]
                    moved.append(np.linalg.norm(p - p[0], axis=-1).max())
    return np.asarray(moved)


def played_speeds(lib, local):
    """(F, L) horizontal speed [m/s] of points given per library frame in the
    pelvis ground frame, where a connection first plays the frame and the
    next one (else the one before), placed by its root samples; inf where no
    connection plays the frame in order (the lock's rule, docs/runtime.md)."""
    F = local.shape[0]
    fwd, bwd = np.full(local.shape[:2], np.inf), np.full(local.shape[:2], np.inf)
    for patch in lib.patches:
        samples = np.asarray(patch.samples)
        for c in np.asarray(patch.connections):
            s = samples[c["first_sample"]:c["first_sample"] + c["sample_count"]]
            f = s["frame"].astype(np.int64)
            i = np.flatnonzero((f[1:] == f[:-1] + 1) & (f[:-1] >= 0) & (f[1:] < F))
            yaw = s["yaw"].astype(np.float64)
            q = np.stack([np.cos(yaw / 2), 0 * yaw, 0 * yaw, np.sin(yaw / 2)], -1)[:, None, :]
            world = quat_rotate(q, local[np.clip(f, 0, F - 1)])[..., :2] + np.stack([s["x"], s["y"]], -1)[:, None]
            speed = np.linalg.norm(world[i + 1] - world[i], axis=-1) * lib.motion.fps
            for table, frames in ((fwd, f[i]), (bwd, f[i + 1])):
                first = np.unique(frames, return_index=True)[1]  # a connection's first play of the frame
                fresh = first[np.isinf(table[frames[first], 0])]
                table[frames[fresh]] = speed[fresh]
    return np.where(np.isinf(fwd), bwd, fwd)


def test_units_guessed_and_the_libraries_hold_the_same_metres(variants):
    for name, (_, metres) in VARIANTS.items():
        scales = {round(g["scale"] / metres, 6) for g in variants[name]["guesses"]}
        assert scales == {1.0}, (name, scales)
    ref = variants["cm"]["lib"].motion
    for name in ("m", "inch"):
        m = variants[name]["lib"].motion
        assert m.frame_count == ref.frame_count
        assert np.allclose(np.asarray(m.skeleton.offsets), np.asarray(ref.skeleton.offsets), atol=1e-5)
        assert np.allclose(np.asarray(m.root_offsets), np.asarray(ref.root_offsets), atol=1e-4)


def ankle_contacts_recounted(lib, legs):
    """(F, L) the ankle contact rule of docs/runtime.md recounted in NumPy on
    the library motion in metres: at most 0.06 leg lengths above the
    standing height (10th percentile), slower than 0.5 leg lengths/s, runs
    of at least 0.05 s; and the leg lengths [m]."""
    m = lib.motion
    offsets = np.asarray(m.skeleton.offsets, np.float64)
    pos = world_positions(np.asarray(m.rotations), np.asarray(m.root_offsets), np.asarray(m.parents), offsets)
    speeds = played_speeds(lib, pos[:, [ankle for _, _, ankle in legs]])
    min_frames = max(1, math.ceil(0.05 * m.fps - 1e-9))
    out, lengths = np.zeros(speeds.shape, bool), []
    for leg, (hip, knee, ankle) in enumerate(legs):
        length = np.linalg.norm(offsets[knee]) + np.linalg.norm(offsets[ankle])
        z = pos[:, ankle, 2]  # height (Z-up), as in the lock's pelvis ground frame
        low_and_slow = (z <= np.percentile(z, 10, method="lower") + 0.06 * length) & (speeds[:, leg] < 0.5 * length)
        for a, b in contact_runs(low_and_slow):
            out[a:b + 1, leg] = b - a + 1 >= min_frames
        lengths.append(length)
    return out, np.asarray(lengths)


def test_contacts_are_found_in_leg_lengths_after_import(variants):
    """The library's contacts per frame: the same in every unit, a share of
    the frames walking has (a threshold in file units would give ~0 or ~1),
    and the ankle contacts those of the rule in leg lengths recounted in
    NumPy on the library in metres (placed by its root samples)."""
    ref = variants["cm"]["runs"][True]["feet"]["contact"]
    for name in VARIANTS:
        feet = variants[name]["runs"][True]["feet"]
        contact = feet["contact"]
        share = (contact > 0).mean(0)
        assert np.all((share > 0.3) & (share < 0.8)), (name, share)
        assert (contact == ref).mean() > 0.995, (name, (contact == ref).mean())
        recounted, lengths = ankle_contacts_recounted(variants[name]["lib"], feet["legs"])
        assert np.all((lengths > 0.7) & (lengths < 1.0)), (name, lengths)  # human legs in metres
        # float32 in the core against float64 here: a frame at a threshold may flip
        agree = ((contact == 1) == recounted).mean()
        assert agree > 0.999 and recounted.mean() > 0.2, (name, agree, recounted.mean())


def test_locked_crowd_agrees_with_the_native_unit_library(variants):
    """Same motion in other units: nearly the same lock. Tolerances: the
    libraries agree to float rounding (1e-5 m), so tiles and crowds can
    differ only where a near-tie in the build or the crowd's choices flips;
    counts within 5 % and the sliding ratio within 0.05 absorb a few such
    flips, while a threshold off by 100x (or 2.54x) changes them severalfold."""
    ref = variants["cm"]["runs"]
    ref_stats = ref[True]["result"].stats["motion"]
    ref_moved = planted_ankle_motion(ref)
    assert len(ref_moved) > 200
    for name in ("m", "inch"):
        runs = variants[name]["runs"]
        stats = runs[True]["result"].stats["motion"]
        moved = planted_ankle_motion(runs)
        assert abs(len(moved) - len(ref_moved)) <= 0.05 * len(ref_moved), (name, len(moved), len(ref_moved))
        assert abs(stats["locked_leg_frames"] - ref_stats["locked_leg_frames"]) <= 0.05 * ref_stats["locked_leg_frames"]
        assert abs(stats["foot_sliding_ratio"] - ref_stats["foot_sliding_ratio"]) < 0.05, (
            name, stats["foot_sliding_ratio"], ref_stats["foot_sliding_ratio"])
        assert stats["foot_sliding_ratio"] < runs[False]["result"].stats["motion"]["foot_sliding_ratio"]
        # planted ankles held alike: < 1 cm in nearly all contacts, median within 1 mm of the native one
        assert (moved < 0.01).mean() > 0.85 and abs((moved < 0.01).mean() - (ref_moved < 0.01).mean()) < 0.03
        assert abs(np.median(moved) - np.median(ref_moved)) < 0.001, (name, np.median(moved), np.median(ref_moved))
