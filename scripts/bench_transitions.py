#!/usr/bin/env python3
"""Motion through transition tiles (issue 15; a measurement, not a test):
prints a table.

    python scripts/bench_transitions.py --library walkrun.mpl [--from walk] [--to run]
        [--characters 16] [--seconds 30] [--behaviour wander|goal]

The library holds two tile types and the transitions between them
(`build-tile ... --out`, `build-transition LIB walk run`). A crowd plays the
layout walk block | transition | lane of four cells | transition | walk
block (goal: spawned in the west block, the goal in the east one). Per
frame, each character's segment cell says its region (the first tile, the
second, or a transition cell); per region:
  * step p95: max over body joints of the frame-to-frame change of the joint
    position relative to the pelvis [m], 95th percentile over the region's frames;
  * accel p95: the same for |p(t) - 2p(t-1) + p(t-2)| [m per frame^2];
  * foot sliding: mean horizontal speed [m/s] of the feet in contact
    (docs/runtime.md's rule: leaf joints low in the body, below their floor
    level + 3 cm and slower than 1 m/s);
against the source: the same measures over each tile's own connections
played unsmoothed (consecutive frames; the feet placed by the root samples),
a transition against the larger of its two tiles'. Every frame of the region counts, not only
junctions: a transition's switch is one of them.
"""
from __future__ import annotations

import argparse
import json

import numpy as np

import motionpatch as mp
from motionpatch import _core

ROWS = ["..      ..", "..trrrrt.."]


def run_crowd(lib, layout, characters, seconds, behaviour, seed=1):
    """(result with poses, (characters, frames, 2) segment cell per frame)."""
    kw = dict(characters=characters, seed=seed)
    if behaviour == "goal":
        kw.update(behaviour="goal", goal=(layout.width - 1, 0), spawn_cells=[(0, 0), (0, 1), (1, 0), (1, 1)])
    crowd = mp.Crowd(lib, layout, **kw)
    rots, roots, cells, last = [], [], [], None
    for _ in range(int(seconds * lib.motion.fps)):
        last = crowd.step(1)
        rots.append(last.rotations)
        roots.append(last.root_positions)
        cells.append(crowd.character_cells().copy())
    last.rotations, last.root_positions = np.concatenate(rots, 1), np.concatenate(roots, 1)
    return last, crowd.stats, np.stack(cells, 1)


def body_measures(positions, pelvis):
    """(step (C, F-1), accel (C, F-2)) over body joints relative to the pelvis."""
    rel = positions - positions[..., pelvis:pelvis + 1, :]
    body = [j for j in range(positions.shape[-2]) if j != pelvis]
    rel = rel[..., body, :]
    step = np.linalg.norm(np.diff(rel, axis=-3), axis=-1).max(-1)
    accel = np.linalg.norm(rel[..., 2:, :, :] - 2 * rel[..., 1:-1, :, :] + rel[..., :-2, :, :], axis=-1).max(-1)
    return step, accel


def foot_sliding(positions, parents, fps):
    """(speed (C, F-1, feet), contact mask, feet, floor levels) of the feet."""
    children = {int(p) for p in parents if p >= 0}
    heights = np.median(positions[..., 2], axis=(0, 1))
    feet = [j for j in range(len(parents)) if j not in children and heights[j] < 0.2 * heights.max()]
    speed = np.linalg.norm(np.diff(positions[:, :, feet, :2], axis=1), axis=-1) * fps
    floor = np.percentile(positions[:, :, feet, 2], 5, axis=(0, 1))
    return speed, (positions[:, 1:, feet, 2] < floor + 0.03) & (speed < 1.0), feet, floor


def source_p95(lib, patch_index, world_rel_positions, pelvis):
    """(step p95, accel p95) over consecutive library frames the patch's connections play."""
    fr = lib.patch(patch_index).samples["frame"].astype(np.int64)
    pairs = np.flatnonzero(np.diff(fr) == 1)
    tri = pairs[:-1][np.diff(pairs) == 1]
    body = [j for j in range(world_rel_positions.shape[1]) if j != pelvis]
    w = world_rel_positions[:, body]
    step = np.linalg.norm(w[fr[pairs + 1]] - w[fr[pairs]], axis=-1).max(-1)
    accel = np.linalg.norm(w[fr[tri + 2]] - 2 * w[fr[tri + 1]] + w[fr[tri]], axis=-1).max(-1)
    return float(np.percentile(step, 95)), float(np.percentile(accel, 95))


def source_sliding(lib, patch_index, positions_z_up, feet, floor):
    """Mean contact speed of the feet [m/s] over the patch's own connections played unsmoothed: each
    frame's pose (pelvis ground frame) placed at its root sample, consecutive frames only."""
    p = lib.patch(patch_index)
    smp = p.samples
    fr = smp["frame"].astype(np.int64)
    c, s_ = np.cos(smp["yaw"]).astype(np.float64), np.sin(smp["yaw"]).astype(np.float64)
    local = positions_z_up[fr][:, feet]  # (samples, feet, 3)
    x = smp["x"][:, None] + c[:, None] * local[..., 0] - s_[:, None] * local[..., 1]
    y = smp["y"][:, None] + s_[:, None] * local[..., 0] + c[:, None] * local[..., 1]
    starts = np.zeros(len(fr), bool)
    starts[p.connections["first_sample"]] = True
    ok = (np.diff(fr) == 1) & ~starts[1:]
    speed = np.hypot(np.diff(x, axis=0), np.diff(y, axis=0)) * lib.motion.fps
    contact = (local[1:, :, 2] < floor + 0.03) & (speed < 1.0) & ok[:, None]
    return float(speed[contact].mean())


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--library", required=True)
    ap.add_argument("--from", dest="first", default="walk")
    ap.add_argument("--to", dest="second", default="run")
    ap.add_argument("--characters", type=int, default=16)
    ap.add_argument("--seconds", type=float, default=30.0)
    ap.add_argument("--behaviour", choices=("wander", "goal"), default="wander")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    lib = _core.load_library(args.library)
    names = [lib.patch(k).name for k in range(lib.patch_count)]
    legend = {".": {"type": "walkable", "tile": args.first}, "r": {"type": "walkable", "tile": args.second},
              "t": {"type": "walkable", "tile": f"{args.first}>{args.second}"}}
    layout = mp.Layout.from_json({"legend": legend, "rows": ROWS})
    resolved = layout.resolve_tiles(lib)
    result, stats, cells = run_crowd(lib, layout, args.characters, args.seconds, args.behaviour)
    pelvis = lib.motion.skeleton.pelvis
    positions = np.stack([result.joint_positions(j) for j in range(len(result.parents))], 2)
    step, accel = body_measures(positions, pelvis)
    speed, contact, feet, floor = foot_sliding(positions, result.parents, lib.motion.fps)
    region = np.vectorize(lambda i, j: "transition" if ">" in names[resolved[j, i]] else names[resolved[j, i]])(
        cells[..., 0], cells[..., 1])
    w = _core.library_database(lib).world_positions(True)
    w_rel = w - w[:, pelvis:pelvis + 1]
    own = {t: source_p95(lib, names.index(t), w_rel, pelvis) for t in (args.first, args.second)}
    for t in (args.first, args.second):
        own[t] += (source_sliding(lib, names.index(t), w, feet, floor),)
    own["transition"] = tuple(max(own[args.first][k], own[args.second][k]) for k in (0, 1, 2))
    src_slide = stats["motion"]["source_foot_sliding"]["mean"]
    rows = {}
    for reg in (args.first, args.second, "transition"):
        m1, m2 = region[:, 1:] == reg, region[:, 2:] == reg
        slide = speed[(m1[..., None] & contact)]
        s95, a95 = float(np.percentile(step[m1], 95)), float(np.percentile(accel[m2], 95))
        rows[reg] = {"frames": int(m1.sum()), "step_p95": s95, "step_ratio": s95 / own[reg][0],
                     "accel_p95": a95, "accel_ratio": a95 / own[reg][1],
                     "foot_sliding": float(slide.mean()), "foot_sliding_ratio": float(slide.mean()) / own[reg][2]}
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    print(f"{args.behaviour} crowd of {args.characters}, {args.seconds:g} s on {' / '.join(ROWS)} "
          f"('t' = {args.first}>{args.second}); the runtime's source foot sliding {src_slide:.3f} m/s")
    print(f"{'region':>12} {'frames':>7} {'step p95':>9} {'/src':>5} {'accel p95':>10} {'/src':>5} "
          f"{'sliding':>8} {'/src':>5}")
    for reg, r in rows.items():
        print(f"{reg:>12} {r['frames']:>7} {r['step_p95']:>9.4f} {r['step_ratio']:>5.2f} {r['accel_p95']:>10.4f} "
              f"{r['accel_ratio']:>5.2f} {r['foot_sliding']:>8.3f} {r['foot_sliding_ratio']:>5.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
