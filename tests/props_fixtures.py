"""Fixtures for the prop tests that need props on the tiled floor: prop
patches built from the real prop takes, retargeted onto the walk tile's
character (the Bandai Namco skeleton of tiles_fixtures.real_tile), and
merged with that tile into one library, as an artist's library holds them.

Boxes come from `suggest_box` on the retargeted motion (the same proposal an
artist sees; retargeting moves and scales the path, so boxes suggested on
the source skeleton would not fit). Built once per session on top of the
tile fixture; `build_props_library` is also what scripts use to make the
same library from the command line. Test modules import both fixtures:
`from props_fixtures import props_library, real_tile`.
"""
from __future__ import annotations

from pathlib import Path

import pytest

import motionpatch
from motionpatch import props, retargeting
from tiles_fixtures import real_tile  # noqa: F401  (fixture props_library depends on)

HOP = "sfu_motionviewer/HopOverObstacle001.bvh"
JUMP = "sfu_motionviewer/JumpOverObstacle001.bvh"
SIT = "cmu_iclone_dragonforged/001_08.bvh"     # climb onto equipment, sit, lower to the ground
CLIMB = "cmu_iclone_dragonforged/001_14.bvh"   # climb, jump down

# name -> (takes, kind, build options). One prop per entry; the two SFU
# takes cross obstacles of one size (the lower one's box, moved per take).
PROP_PATCHES = {
    # 001_08 as a seat (default margin): as a box its steps' carved solids
    # span the ground the take ends on (no complete stay but at margin 0).
    "sit_box": ([SIT], "seat", {}),
    "climb_box": ([CLIMB], "box", {}),
    "hurdle": ([HOP, JUMP], "obstacle", {}),
    "hurdles": ([HOP, JUMP], "extensible", {"spacing": 2.0}),
}


def tile_target(tile_database: motionpatch.Database) -> retargeting.Target:
    """The tile's character as the retargeting target."""
    return retargeting.target_from_database(tile_database, name="tile character")


def suggested_boxes(db: motionpatch.Database, kind: str) -> list:
    """One suggested (box, solids) per take, all of the first take's size and
    solids (one prop); a row's obstacle is its box (no solids)."""
    boxes = props.suggest_one_prop(db, "obstacle" if kind == "extensible" else kind)
    return [b for b, _ in boxes] if kind == "extensible" else boxes


def build_prop_patches(mocap_dir: Path, target: retargeting.Target, fps: float = 30.0) -> dict:
    """name -> (Library, report) for every PROP_PATCHES entry, on `target`."""
    out = {}
    databases: dict = {}
    for name, (takes, kind, options) in PROP_PATCHES.items():
        key = tuple(takes)
        if key not in databases:
            paths = [str(Path(mocap_dir) / t) for t in takes]
            databases[key], _ = retargeting.load_retargeted(paths, target, fps=fps, foot_ik=True)
        db = databases[key]
        boxes = suggested_boxes(db, kind)
        out[name] = props.build_patch(db, kind, boxes, name=name, **options)
    return out


def build_props_library(tile_library, tile_database, mocap_dir: Path):
    """(merged Library, {name: report}): the tile followed by every prop patch
    (a row's three parts stay consecutive: lower end, middle, upper end)."""
    patches = build_prop_patches(mocap_dir, tile_target(tile_database), tile_library.motion.fps)
    lib = tile_library
    for name, (plib, _) in patches.items():
        lib = props.merge_into(lib, plib)
    return lib, {name: report for name, (_, report) in patches.items()}


def patch_index(library, name: str) -> int:
    """Index of the patch called `name` (rows: the lower end is `name` + the
    row builder's suffix, see patch names in the library)."""
    for i, p in enumerate(library.patches):
        if p.name == name:
            return i
    raise KeyError(f"no patch '{name}' in the library: {[p.name for p in library.patches]}")


@pytest.fixture(scope="session")
def props_library(real_tile, mocap_dir):
    """(merged Library, reports) of the real walk tile + sit_box, climb_box,
    hurdle and the hurdles row, on the tile's skeleton."""
    for takes, _, _ in PROP_PATCHES.values():
        for t in takes:
            if not (Path(mocap_dir) / t).is_file():
                pytest.skip(f"prop take {t} missing")
    lib, db = real_tile
    return build_props_library(lib, db, mocap_dir)
