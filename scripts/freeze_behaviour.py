#!/usr/bin/env python3
"""Fingerprints of what the project produces from the embedded sample, so a
change meant to keep behaviour (a refactor) can prove it did: the walk-tile
library's bytes, a prop patch library's bytes, and the poses of a crowd on
each, for fixed seeds, all through the CLI at its defaults (and each crowd
again with --no-foot-lock: locking off must play as before it existed).

  python scripts/freeze_behaviour.py            # print the fingerprints
  python scripts/freeze_behaviour.py --write    # store them in tests/data/

tests/frozen/test_frozen_behaviour.py compares against the stored file. Regenerate it
only in a change that means to alter results, and say why in its message."""
from __future__ import annotations

import argparse
import hashlib
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
SAMPLE = ROOT / "data" / "sample"
STORED = ROOT / "tests" / "data" / "frozen_behaviour.json"
BOX_TAKE = "cmu_iclone_dragonforged/001_14.bvh"  # in SAMPLE (motionpatch.take_path finds its .bvh.gz)
WALK_FOLDERS = ("walk", "walk-turn-left", "walk-turn-right")


def cli(*args: str) -> str:
    done = subprocess.run([sys.executable, "-m", "motionpatch", *args], capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"motionpatch {' '.join(args)} failed:\n{done.stdout}\n{done.stderr}")
    return done.stdout


def without_timings(value):
    """build_info minus every "seconds" entry and the repository's folder, also
    inside JSON held as a string (a prop build keeps the tile build's info that way)."""
    if isinstance(value, str) and value.startswith("{"):
        try:
            return without_timings(json.loads(value))
        except json.JSONDecodeError:
            pass
    if isinstance(value, str):  # the clone's folder is not behaviour, nor whether a take is stored gzip-compressed
        return value.replace(str(ROOT), "<repository>").replace(".bvh.gz", ".bvh")
    if isinstance(value, dict):
        return {k: without_timings(v) for k, v in value.items() if k != "seconds"}
    if isinstance(value, list):
        return [without_timings(v) for v in value]
    return value


def library_digest(path: Path) -> str:
    """Everything a library holds except the build's timings (build_info
    "seconds"), which differ from run to run."""
    import motionpatch
    lib = motionpatch.load_library(str(path))
    m = lib.motion
    sources = [without_timings(Path(s).name) for s in m.sources]  # the clone's folder is not behaviour
    h = hashlib.sha256(json.dumps([without_timings(lib.build_info), m.joint_names, list(m.parents), m.fps, sources],
                                  sort_keys=True).encode())
    for array in (m.skeleton.offsets, m.rotations, m.root_offsets):
        h.update(np.ascontiguousarray(array).tobytes())
    for patch in lib.patches:
        h.update(repr((patch.name, patch.kind, patch.motion_type, tuple(patch.size), patch.open_sides,
                       patch.complete_masks)).encode())
        for array in (patch.entries, patch.exits, patch.connections, patch.samples, patch.solids):
            h.update(np.ascontiguousarray(array).tobytes())
    return h.hexdigest()


def crowd_digest(npz: Path) -> str:
    with np.load(npz) as data:
        h = hashlib.sha256()
        for key in sorted(set(data.files) - {"stats"}):  # stats hold timings
            h.update(key.encode())
            h.update(np.ascontiguousarray(data[key]).tobytes())
        return h.hexdigest()


def crowd_digests(library: Path, layout: Path, work: Path) -> tuple:
    """The crowd's fingerprint at the defaults and with foot locking off."""
    found = []
    for extra in ((), ("--no-foot-lock",)):
        crowd = work / "crowd.npz"
        cli("simulate", "--library", str(library), "--layout", str(layout), "--characters", "24",
            "--seconds", "8", "--seed", "11", "--out", str(crowd), *extra)
        found.append(crowd_digest(crowd))
    return tuple(found)


def write_layout(path: Path, props: list) -> None:
    path.write_text(json.dumps({"rows": ["......"] * 6, "props": props}))


def fingerprints(work: Path) -> dict:
    import motionpatch
    # the 'normal' takes: the sample's walk folders also hold the style takes
    walks = [str(p) for d in WALK_FOLDERS
             for p in motionpatch.take_files(SAMPLE / "bandai_namco" / "dataset-2" / d, "*_normal_*.bvh")]
    box_take = motionpatch.take_path(SAMPLE, BOX_TAKE)
    tile = work / "tile.mpl"
    cli("build-tile", *walks, "--out", str(tile), "--quiet")
    layout = work / "layout.json"
    write_layout(layout, [])
    locked, unlocked = crowd_digests(tile, layout, work)
    out = {"tile_library": library_digest(tile), "tile_crowd": locked, "tile_crowd_unlocked": unlocked}

    props_lib = work / "props.mpl"
    props_lib.write_bytes(tile.read_bytes())
    said = cli("build-patch", str(box_take), "--kind", "box", "--suggest")
    options = next(line for line in said.splitlines() if line.strip().startswith("options:")).split()[1:]
    cli("build-patch", str(box_take), "--kind", "box", *options, "--name", "climb_box", "--out", str(props_lib))
    write_layout(layout, [{"name": "climb", "patch": "climb_box", "x": 4.8, "y": 4.8, "yaw": 0.0}])
    out["prop_library"] = library_digest(props_lib)
    out["prop_crowd"], out["prop_crowd_unlocked"] = crowd_digests(props_lib, layout, work)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--write", action="store_true", help=f"store the fingerprints in {STORED.relative_to(ROOT)}")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        found = fingerprints(Path(tmp))
    print(json.dumps(found, indent=2))
    if args.write:
        STORED.write_text(json.dumps(found, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
