"""USD export (motionpatch.usd_export): per case a fresh process runs a crowd
and streams it into a USD stage; the table gives the write time (simulation
included, and the simulation alone), the file size and the process's peak
memory (the goal: 1,000 characters x 60 s under 2 GB).

    python scripts/bench_usd.py --library walk.mpl [--quick] [--character rig.usd [--set 1000x60 ...]]

--quick: 100 x 10 s and 1,000 x 10 s instead of 1,000 x 60 s.
--character: also the character-set export (usd_characters.export_character_set,
streamed and retargeted onto that USD character file), 20 x 10 s and 200 x 10 s
(--set CHARSxSECONDS, repeatable: those set cases instead; --set-only: no default cases).
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time


def child(library: str, characters: int, seconds: float, out: str, character: str = "") -> None:
    """One case, in its own process (peak memory = this process's)."""
    import motionpatch as mp
    from motionpatch import usd_characters, usd_export
    lib = mp.load_library(library)
    layout = mp.Layout.grid(40, 40, "walkable")
    t = time.perf_counter()
    mp.Crowd(lib, layout, characters=characters, seed=1).simulate(seconds, poses=False)
    simulate = time.perf_counter() - t
    t = time.perf_counter()
    crowd = mp.Crowd(lib, layout, characters=characters, seed=1)
    if character:
        info = usd_characters.export_character_set(crowd, seconds, out, [(character, 1.0)], seed=1)
    else:
        info = usd_export.export_crowd(crowd, seconds, out, seed=1)
    info.update(export_s=time.perf_counter() - t, simulate_s=simulate,
                peak_mib=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)
    print(json.dumps(info))


def set_case(text: str) -> tuple:
    """'1000x60' -> (1000, 60.0)."""
    n, sep, seconds = text.partition("x")
    try:
        case = (int(n), float(seconds))
    except ValueError:
        case = (0, 0.0)
    if not sep or case[0] < 1 or not case[1] > 0:
        raise SystemExit(f"--set {text}: expected CHARACTERSxSECONDS, e.g. 1000x60")
    return case


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--library", required=True, help="a patch library with a walking tile (.mpl)")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--character", default="", help="a USD character file: also time the character-set export")
    ap.add_argument("--set", action="append", default=[], metavar="CHARSxSECONDS",
                    help="a character-set case (with --character), e.g. 1000x60; repeatable")
    ap.add_argument("--set-only", action="store_true", help="only the character-set cases")
    ap.add_argument("--child", nargs=3, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        child(args.library, int(args.child[0]), float(args.child[1]), args.child[2], args.character)
        return 0
    cases = [(100, 10.0, ""), (1000, 10.0, "")] if args.quick else [(100, 10.0, ""), (1000, 60.0, "")]
    if args.set_only:
        cases = []
    if args.character:
        sets = [(20, 10.0), (200, 10.0)] if not args.set else [set_case(text) for text in args.set]
        cases += [(n, seconds, args.character) for n, seconds in sets]
    print(f"{'export':>7} {'chars':>6} {'sec':>5} {'frames':>7} {'export s':>9} {'(simulate s)':>12} {'file MiB':>9} "
          f"{'B/char-frame':>12} {'peak MiB':>9}")
    with tempfile.TemporaryDirectory() as tmp:
        for n, seconds, character in cases:
            out = os.path.join(tmp, f"crowd_{n}.usd")
            proc = subprocess.run([sys.executable, __file__, "--library", args.library, "--character", character,
                                   "--child", str(n), str(seconds), out], capture_output=True, text=True)
            if proc.returncode != 0:
                print(proc.stderr[-2000:], file=sys.stderr)
                return 1
            r = json.loads(proc.stdout.strip().splitlines()[-1])
            kind = "set" if character else "default"
            print(f"{kind:>7} {n:>6} {seconds:>5.0f} {r['frames']:>7} {r['export_s']:>9.1f} {r['simulate_s']:>12.1f} "
                  f"{r['bytes'] / 2**20:>9.1f} {r['bytes'] / (n * r['frames']):>12.0f} {r['peak_mib']:>9.0f}",
                  flush=True)
            os.remove(out)
    print("goal: 1,000 characters x 60 s written with peak memory < 2 GB")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
