#!/usr/bin/env python3
"""What turns inside a segment buy (not a test): prints a table.

    python scripts/bench_segment_turns.py --library walk.mpl [--characters N] [--seconds T] [--seed S]
        [--turn-params position_tolerance=0.1,heading_tolerance=0.2,threshold=0.25,stride=2,min_tail=4]
        [--cases repaints,encounters,goal]

Each case runs twice on the same layout and seed, segment_turns off and on:
  * repaints: a wandering crowd on a grid of walkable cells; every 2 s a
    random cell is painted forbidden (the one before painted back). For
    every character committed to enter that cell at the repaint, the
    reaction is the time until its committed path no longer goes into or
    through it (without turns: it enters, crosses and leaves; with a turn:
    the frame it turns away); "entered" is the share that still walked in.
    Only characters whose committed segment leads into the cell are
    watched: one whose segment leads elsewhere and whose NEXT move would
    have entered it re-plans at its exit without any turn, so it is not
    counted (it never had to react).
  * encounters: the same crowd without repaints, close encounters (pairs
    within the avoidance radius, once per approach) per character-minute.
  * goal: characters walk to one cell from random starts; mean time until
    each first stands in it (characters that never got there count the
    whole run).
Motion quality of each run: the tile junctions' step and acceleration
p99.9 over the source's (turns are blended junctions and count as such)
and foot sliding over the source's (mean speed of feet in contact); the
turn points searched and the CPU seconds of each run (the search is paid
once per turn point a crowd reaches).
"""
from __future__ import annotations

import argparse
import sys
import time

import numpy as np

import motionpatch as mp


def quality(crowd) -> str:
    """Tile junctions' step / acceleration p99.9 and foot sliding, each over the source's."""
    m = crowd.stats.get("motion") or {}
    tiles = (m.get("kinds") or {}).get("tiles", {}).get("output") or {}
    nan = float("nan")
    return (f"x{tiles.get('junction_step_p999_ratio', nan):.2f} / x{tiles.get('junction_accel_p999_ratio', nan):.2f}"
            f" / x{tiles.get('foot_sliding_ratio', nan):.2f}")


def repaint_case(lib, side, n, seconds, seed, turns, params, radius):
    crowd = mp.Crowd(lib, mp.Layout.grid(side, side), characters=n, seed=seed, segment_turns=turns,
                     segment_turn_params=params, avoidance_radius=radius)
    fps = crowd.fps
    rng = np.random.default_rng(seed)
    crowd.step(int(fps))
    period = int(2 * fps)
    watched = {}  # character -> (cell, frame of the repaint)
    reactions, entered = [], []
    painted = None
    core = crowd._core
    for f in range(int(seconds * fps)):
        if f % period == 0:
            if painted is not None:
                crowd.repaint(*painted, "walkable")
            for k, (cell, t0) in watched.items():  # still on the way when it was painted back
                reactions.append(f - t0)
            watched.clear()
            i, j = (int(v) for v in rng.integers(1, side - 1, 2))
            crowd.repaint(i, j, "forbidden")
            painted = (i, j)
            x = j * side + i
            dest, here = core.character_destination_cells(), core.character_cells()
            watched = {int(k): (x, f) for k in np.nonzero((dest == x) & (here != x))[0]}
            went_in = set()
        crowd.step(1)
        if watched:
            dest, here = core.character_destination_cells(), core.character_cells()
            for k in list(watched):
                x, t0 = watched[k]
                if here[k] == x:
                    went_in.add(k)
                elif dest[k] != x:
                    reactions.append(f + 1 - t0)
                    entered.append(k in went_in)
                    del watched[k]
    s = crowd.stats
    return {"reaction": np.mean(reactions) / fps if reactions else float("nan"),
            "entered": float(np.mean(entered)) if entered else float("nan"), "watched": len(reactions),
            "forbidden_s": s["forbidden_character_frames"] / fps, "turns": s["segment_turns"],
            "points_searched": int(core.segment_turn_points()),
            "encounters_per_min": s["close_encounters"] / (n * seconds / 60), "failures": s["avoidance_failures"],
            "quality": quality(crowd)}


def encounter_case(lib, side, n, seconds, seed, turns, params, radius):
    crowd = mp.Crowd(lib, mp.Layout.grid(side, side), characters=n, seed=seed, segment_turns=turns,
                     segment_turn_params=params, avoidance_radius=radius)
    crowd.step(int(seconds * crowd.fps))
    s = crowd.stats
    return {"encounters_per_min": s["close_encounters"] / (n * seconds / 60), "turns": s["segment_turns"],
            "points_searched": int(crowd._core.segment_turn_points()),
            "failures": s["avoidance_failures"], "quality": quality(crowd)}


def goal_case(lib, side, n, seconds, seed, turns, params, radius):
    goal = (side - 2, side - 2)
    crowd = mp.Crowd(lib, mp.Layout.grid(side, side), characters=n, seed=seed, behaviour="goal", goal=goal,
                     segment_turns=turns, segment_turn_params=params, avoidance_radius=radius)
    fps, x = crowd.fps, goal[1] * side + goal[0]
    frames = int(seconds * fps)
    reached = np.full(n, frames, np.int64)
    for f in range(frames):
        crowd.step(1)
        here = crowd._core.character_cells()
        reached = np.where((here == x) & (reached == frames), f + 1, reached)
    return {"time_to_goal": reached.mean() / fps, "reached": int((reached < frames).sum()),
            "turns": crowd.stats["segment_turns"], "points_searched": int(crowd._core.segment_turn_points()),
            "quality": quality(crowd)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--library", required=True)
    ap.add_argument("--characters", type=int, default=60)
    ap.add_argument("--side", type=int, default=8)
    ap.add_argument("--seconds", type=float, default=40)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--turn-params", default="", help="name=value,... (Crowd segment_turn_params)")
    ap.add_argument("--cases", default="repaints,encounters,goal")
    ap.add_argument("--avoidance-radius", type=float, default=0.4, help="[m] Crowd avoidance_radius")
    ap.add_argument("--no-off", action="store_true", help="run only with turns on (the off column is the same "
                    "for every --turn-params)")
    a = ap.parse_args()
    params = {k: float(v) for k, v in (item.split("=") for item in a.turn_params.split(",") if item)}
    lib = mp.load_library(a.library)
    print(f"{a.characters} characters on {a.side} x {a.side} cells, {a.seconds:g} s, seed {a.seed}, "
          f"turn params {params or 'default'}, avoidance radius {a.avoidance_radius:g} m")
    print("| case | turns off | turns on |")
    print("|---|---|---|")
    cases = {"repaints": repaint_case, "encounters": encounter_case, "goal": goal_case}
    for name in a.cases.split(","):
        case = cases[name]
        cpu = time.process_time()
        on = case(lib, a.side, a.characters, a.seconds, a.seed, True, params, a.avoidance_radius)
        on["cpu_s"] = time.process_time() - cpu
        cpu = time.process_time()
        off = on if a.no_off else case(lib, a.side, a.characters, a.seconds, a.seed, False, params, a.avoidance_radius)
        if not a.no_off:
            off["cpu_s"] = time.process_time() - cpu
        for key in on:
            fmt = (lambda v: f"{v:.3f}") if isinstance(on[key], float) else str
            print(f"| {name}: {key} | {'-' if a.no_off else fmt(off[key])} | {fmt(on[key])} |")
        sys.stdout.flush()
    return 0


if __name__ == "__main__":
    sys.exit(main())
