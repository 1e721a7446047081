"""A mixed-style crowd looks mixed (issue 15): one library holds a walk tile
per Bandai Namco style (normal, feminine, masculine: walk and turn takes of
that style, default parameters), a crowd plays them by weight, and per style
the output's gait (mean pelvis ground speed, step length between
consecutive foot plants; NumPy forward kinematics written here) keeps the
source takes' ordering and stays near the source's value. Runs on the
full mocap set and on the embedded sample (fewer takes per style)."""
from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import pytest

import motionpatch as mp
from bvh_reference import forward_kinematics, read_bvh

STYLES = ("normal", "feminine", "masculine")
FOLDERS = ("walk", "walk-turn-left", "walk-turn-right")
TOLERANCE = 0.15  # relative, output vs source, per style and statistic


def style_takes(mocap_dir: Path, style: str) -> list[str]:
    base = Path(mocap_dir) / "bandai_namco" / "dataset-2"
    return [str(p) for f in FOLDERS for p in mp.take_files(base / f, f"*_{style}_*.bvh")]


def qmul(a, b):
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack([aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw], -1)


def qrot(q, v):
    w, u = q[..., :1], q[..., 1:]
    t = 2 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


def fk(rotations, root_positions, parents, offsets):
    """(frames, joints, 3) world positions; rotations (frames, joints, 4) wxyz, joint 0 world, others local."""
    F, J = rotations.shape[:2]
    world = np.empty_like(rotations, dtype=np.float64)
    pos = np.empty((F, J, 3))
    world[:, 0], pos[:, 0] = rotations[:, 0], root_positions
    for j in range(1, J):
        p = parents[j]
        world[:, j] = qmul(world[:, p], rotations[:, j])
        pos[:, j] = pos[:, p] + qrot(world[:, p], np.broadcast_to(offsets[j], (F, 3)))
    return pos


def gait(pos, fps, pelvis, feet, up=2):
    """(mean horizontal pelvis speed [m/s], mean step length [m]) of one track.
    A plant starts where a foot's horizontal speed drops below 0.5 m/s while
    it is within 4 cm of its lowest height; a step joins a plant of one foot
    to the next plant of the other."""
    ground = [a for a in range(3) if a != up]
    pel = pos[:, pelvis][:, ground]
    speed = np.linalg.norm(np.diff(pel, axis=0), axis=1).sum() / ((len(pos) - 1) / fps)
    plants = []
    for side, f in enumerate(feet):
        xy = pos[:, f][:, ground]
        v = np.r_[np.inf, np.linalg.norm(np.diff(xy, axis=0), axis=1) * fps]
        h = pos[:, f, up]
        down = (v < 0.5) & (h < h.min() + 0.04)
        starts = np.flatnonzero(down & ~np.r_[False, down[:-1]])
        plants += [(t, side, xy[t]) for t in starts]
    plants.sort(key=lambda p: p[0])
    steps = [np.linalg.norm(b[2] - a[2]) for a, b in zip(plants, plants[1:]) if a[1] != b[1]]
    return speed, (float(np.mean(steps)) if steps else float("nan")), len(steps)


def joint(names, *candidates):
    for c in candidates:
        if c in names:
            return names.index(c)
    raise AssertionError(f"none of {candidates} in {names}")


@pytest.fixture(scope="module")
def styled(mocap_dir, tmp_path_factory):
    """(library, per style the database of its takes as the library holds them)."""
    base = Path(mocap_dir) / "bandai_namco" / "dataset-2"
    if not all(mp.take_files(base / f, f"*_{s}_*.bvh") for s in STYLES for f in FOLDERS):
        pytest.skip("needs Bandai Namco dataset-2 walk and turn takes of every style")
    lib = None
    for style in STYLES:
        files = style_takes(mocap_dir, style)
        started = time.perf_counter()
        if lib is None:
            lib = tile = mp.build_tile(files, size=1.6, fps=30.0, name=f"walk-{style}", motion_type="walk")
        else:
            lib, tile = mp.tiles.build_tile_into(files, lib, name=f"walk-{style}", motion_type="walk")
        t = tile.patch(0)
        family = json.loads(tile.build_info).get("counts", {}).get("family", "omni")
        print(f"{style}: {len(files)} takes, {time.perf_counter() - started:.1f} s, family {family}, "
              f"{len(t.entries)} entries, {len(t.connections)} connections, masks {t.complete_masks:#06x}")
        assert mp.check_library(tile, random_walk=20000)["ok"], style
    return lib


def source_gait(mocap_dir, style):
    """(mean speed, mean step length) over the style's takes, from the BVH
    files by the reference parser and matrix FK (tests/bvh_reference.py;
    Bandai: centimetres, position channels replace the offsets, Y up -> Z up)."""
    speed_frames, step_sum, step_count, frames = 0.0, 0.0, 0, 0
    for path in style_takes(mocap_dir, style):
        bvh = read_bvh(path)
        names = [j.name for j in bvh.joints]
        pos = forward_kinematics(bvh, "replace", z_up=True) * 0.01
        fps = 1.0 / bvh.frame_time
        s, l, n = gait(pos, fps, joint(names, "Hips"), (joint(names, "Foot_L"), joint(names, "Foot_R")))
        speed_frames += s * len(pos)
        frames += len(pos)
        if n:
            step_sum += l * n
            step_count += n
    return speed_frames / frames, step_sum / max(1, step_count)


@pytest.fixture(scope="module")
def mixed(styled):
    """(crowd, result): 45 characters at equal style weights, 8 x 8 floor, 20 s, seed 1."""
    c = mp.Crowd(styled, mp.Layout.grid(8, 8, "walkable"), characters=45, seed=1,
                 style_weights={s: 1 for s in STYLES})
    return c, c.simulate(20.0)


def test_mixed_crowd_keeps_each_styles_gait(styled, mixed, mocap_dir):
    lib = styled
    assert mp.library_styles(lib) == list(STYLES)
    c, res = mixed
    styles = c.character_styles()
    names = res.joint_names
    pel, feet = joint(names, "Hips"), (joint(names, "Foot_L"), joint(names, "Foot_R"))
    out, src = {}, {}
    for i, style in enumerate(STYLES):
        ks = np.flatnonzero(styles == i)
        assert len(ks) >= 5, (style, len(ks))
        per = [gait(fk(res.rotations[k], res.root_positions[k], res.parents, res.offsets), res.fps, pel, feet)
               for k in ks]
        out[style] = (float(np.mean([p[0] for p in per])),
                      float(np.sum([p[1] * p[2] for p in per]) / np.sum([p[2] for p in per])))
        src[style] = source_gait(mocap_dir, style)
    print({s: {"source": src[s], "output": out[s]} for s in STYLES})
    for stat in (0, 1):
        assert sorted(STYLES, key=lambda s: src[s][stat]) == sorted(STYLES, key=lambda s: out[s][stat]), (src, out)
        for s in STYLES:
            assert abs(out[s][stat] - src[s][stat]) <= TOLERANCE * src[s][stat], (s, stat, src[s], out[s])


def connection_speeds(tile, fps):
    """Per connection of a tile: (root path length [m], duration [s], exit side - entry side mod 4:
    0 U-turn, 2 straight across, 1 / 3 a turn), from the tile's own samples."""
    S, C = np.asarray(tile.samples), np.asarray(tile.connections)
    length, duration = np.empty(len(C)), np.empty(len(C))
    for i, c in enumerate(C):
        s = S[c["first_sample"]:c["first_sample"] + c["sample_count"]]
        length[i] = np.hypot(np.diff(s["x"]), np.diff(s["y"])).sum()
        duration[i] = (len(s) - 1) / fps
    turn = (np.asarray(tile.exits)["side"][C["exit"]].astype(int)
            - np.asarray(tile.entries)["side"][C["entry"]].astype(int)) % 4
    return length, duration, turn


def straight_take_speed(mocap_dir, style):
    """Mean pelvis ground speed of the style's straight walk takes (the 'walk' folder)."""
    total, frames = 0.0, 0
    for path in style_takes(mocap_dir, style):
        if Path(path).parent.name != "walk":
            continue
        bvh = read_bvh(path)
        pos = forward_kinematics(bvh, "replace", z_up=True) * 0.01
        pel = pos[:, joint([j.name for j in bvh.joints], "Hips"), :2]
        total += np.linalg.norm(np.diff(pel, axis=0), axis=1).sum() / bvh.frame_time
        frames += len(pos) - 1
    return total / frames


def test_the_crowd_walks_at_its_tiles_connection_speed(styled, mixed, mocap_dir):
    """Why the output is slower than the takes (docs/runtime.md "Why a crowd
    walks slower than its takes"): a wandering character picks uniformly
    among its entry's connections, and U-turns and turns through one 1.6 m
    tile are slower than walking straight across. So per style (1) the
    crowd's root speed is the speed of its tile's connections played in that
    mix (length / duration over all connections), within 5 %: the runtime
    (avoidance, junction blending, path edits) does not slow it down; and
    (2) the straight-across connections keep the straight takes' speed
    within 5 %: the tile builder does not slow the motion either."""
    lib, (c, res) = styled, mixed
    fps = lib.motion.fps
    styles = c.character_styles()
    report = {}
    for i, style in enumerate(STYLES):
        tile = next(lib.patch(p) for p in range(lib.patch_count) if lib.patch(p).name == f"walk-{style}")
        length, duration, turn = connection_speeds(tile, fps)
        ks = np.flatnonzero(styles == i)
        played = np.linalg.norm(np.diff(res.root_positions[ks][:, :, :2], axis=1), axis=2).sum() / (
            len(ks) * (res.frames - 1) / res.fps)
        tile_speed = length.sum() / duration.sum()
        straight = length[turn == 2].sum() / duration[turn == 2].sum()
        source = straight_take_speed(mocap_dir, style)
        report[style] = dict(played=played, tiles_mix=tile_speed, straight=straight, straight_takes=source,
                             u_turn_share=float(np.mean(turn == 0)))
        assert abs(played - tile_speed) <= 0.05 * tile_speed, (style, report[style])
        assert abs(straight - source) <= 0.05 * source, (style, report[style])
    print(report)
