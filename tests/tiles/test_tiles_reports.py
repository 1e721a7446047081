"""Build reports that explain (issue 11 B): per-source usage from the C++
build, build-tile failing in words on data that makes no usable tile, tile
kinds and layout errors in directions and cells, never masks or bits."""
from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

import motionpatch as mp
from motionpatch import _core
from motionpatch.cli import main
from motionpatch.tile_report import kinds_problem, playable_layout, source_warnings

from bvh_reference import plain_name, take_text
from crowd_fixtures import synthetic_library  # noqa: F401  (fixture module of the crowd tests)
from tiles_fixtures import real_tile, straight_walk_database  # noqa: F401  (session fixture)

STRAIGHT_RUNS = [f"dataset-2_run_normal_00{i}.bvh" for i in range(1, 7)]


def straight_takes(mocap_dir: Path) -> list[str]:
    run = mocap_dir / "bandai_namco" / "dataset-2" / "run"
    files = [run / n for n in STRAIGHT_RUNS]
    if not all(f.is_file() for f in files):
        pytest.skip("Bandai Namco run takes missing")
    return [str(f) for f in files]


def header_frames(path: str) -> int:
    text = take_text(path)
    return int(re.search(r"Frames:\s*(\d+)", text).group(1))


def test_straight_only_build_fails_in_words_and_writes_nothing(mocap_dir, tmp_path, capsys):
    out = tmp_path / "run.mpl"
    assert main(["build-tile", *straight_takes(mocap_dir), "--out", str(out), "--quiet"]) == 1
    err = capsys.readouterr().err.lower()
    assert not out.exists()
    assert "all takes are straight" in err and "left or right" in err and "turning takes" in err
    assert "no layout can use it" in err
    for word in ("mask", "bit "):
        assert word not in err


def test_api_build_tile_raises_in_words_unless_asked_for_the_unusable_library(tmp_path):
    # The Python API (and so the add-on's Build Library) fails like the CLI:
    # straight walkers only give entries on two opposite sides.
    db = straight_walk_database(tmp_path)
    with pytest.raises(mp.MotionPatchError) as e:
        mp.build_tile(db, 1.6, scale=1.0, grid_offsets=1)
    msg = str(e.value)
    assert "no layout can use it" in msg and "all takes are straight" in msg.lower() and "turning takes" in msg
    for word in ("mask", "bit "):
        assert word not in msg
    partial = mp.build_tile(db, 1.6, scale=1.0, grid_offsets=1, allow_unusable=True)
    assert kinds_problem(partial) == msg  # the same words as build-tile's
    # the omni rule alone prunes straight walks away (the default falls back
    # to straight lanes, which no finite layout can use alone either)
    omni = mp.build_tile(db, 1.6, scale=1.0, grid_offsets=1, allow_unusable=True, family="omni")
    assert len(omni.patch(0).entries) == 0


def test_straight_only_json_has_per_source_rows(mocap_dir, tmp_path, capsys):
    files = straight_takes(mocap_dir)
    assert main(["build-tile", *files, "--out", str(tmp_path / "x.mpl"), "--quiet", "--json"]) == 1
    printed = json.loads(capsys.readouterr().out)
    assert printed["ok"] is False and "turn" in printed["error"]
    rows = printed["sources"]
    assert [plain_name(r["source"]) for r in rows] == STRAIGHT_RUNS
    # Bandai takes are 30 fps: the build plays them unresampled.
    assert [r["frames"] for r in rows] == [header_frames(f) for f in files]
    counts = printed["report"]["counts"]
    assert sum(r["crossings"] for r in rows) == counts["crossings"]
    assert sum(r["entries"] for r in rows) == counts["entries_before_pruning"]
    assert all(r["crossings"] > 0 and r["entries_kept"] == 0 and r["frames_played"] == 0 for r in rows)
    turns = printed["report"]["turns"]
    assert turns["entries"] == counts["entries_before_pruning"]
    assert turns["straight"] > 10 * max(turns["left"], turns["right"])


def test_per_source_usage_adds_up_to_the_tile(real_tile):
    lib, db = real_tile
    report = json.loads(lib.build_info)
    rows, counts = report["sources"], report["counts"]
    assert len(rows) == len(db.takes) == counts["takes"]
    assert [r["frames"] for r in rows] == [t[2] for t in db.takes]
    tile = lib.patch(0)
    assert sum(r["entries_kept"] for r in rows) == len(tile.entries)
    assert sum(r["crossings"] for r in rows) == counts["crossings"]
    # Frames played by connections = the distinct frames the samples play.
    assert sum(r["frames_played"] for r in rows) == len(np.unique(tile.samples["frame"]))
    assert all(0 <= r["frames_similar_elsewhere"] <= r["frames_searched"] <= r["frames"] for r in rows)
    # Built with a full similarity index: every frame's row was searched.
    assert sum(r["frames_searched"] for r in rows) == counts["similarity_rows"] == counts["source_frames"]
    assert kinds_problem(lib) is None


def test_playable_layouts_from_kinds():
    assert playable_layout([]) is None
    assert playable_layout([15]) is None            # omni cells alone: a finite layout has edges
    assert playable_layout([5, 10]) is None         # straight lanes need ends
    assert sorted(playable_layout([1, 4])) == [(0, 0), (0, 1)]   # corridor: dead ends N (bottom), S (top)
    assert len(playable_layout([3, 6, 12, 9])) == 4  # a 2 x 2 ring of corners
    assert len(playable_layout(list(range(1, 16)))) == 2  # one cell is closed; two make a corridor
    assert playable_layout([3, 6, 12]) is None      # a ring needs all four corners


def test_kind_words_name_sides():
    assert _core.tile_kind_words(15).startswith("omni")
    assert _core.tile_kind_words(5) == "straight south-north"
    assert _core.tile_kind_words(0b0110) == "corner east-north"
    assert _core.tile_kind_words(0b1001) == "corner west-south"
    assert _core.tile_kind_words(0b0111) == "T without west"
    assert _core.tile_kind_words(0b0100) == "dead end open to the north"
    assert _core.sides_words(0b1011) == "the south, east and west sides"


def _library_with_masks(masks: int):
    lib = synthetic_library()
    tile = lib.patch(0)
    tile.complete_masks = masks
    lib.set_patch(0, tile)
    return lib


def test_layout_error_names_directions_and_cells():
    # Complete only for omni cells: the edge cells of a 3 x 3 grid cannot be served.
    lib = _library_with_masks(1 << 15)
    layout = mp.Layout.grid(3, 3, "walkable")
    with pytest.raises(mp.MotionPatchError) as e:
        mp.Crowd(lib, layout, characters=1, seed=1)
    msg = str(e.value)
    assert "cell (0, 0) [column 0, row 0 from the south-west]" in msg
    assert "open to the east and north sides (corner east-north)" in msg
    for word in ("mask", "bit ", "complete_masks"):
        assert word not in msg


def test_missing_ways_say_which_turns():
    lib = synthetic_library()
    tile = lib.patch(0)
    assert _core.missing_ways(lib, 0, 0b1001) == ""
    c = tile.connections
    from_south = tile.entries["side"][c["entry"]] == 0
    to_south_or_west = np.isin(tile.exits["side"][c["exit"]], [0, 3])
    tile.connections = c[~(from_south & to_south_or_west)]
    lib.set_patch(0, tile)
    n_south = int(np.sum(tile.entries["side"] == 0))
    words = _core.missing_ways(lib, 0, 0b1001)  # corner west-south
    assert words == (f"{n_south} of its {n_south} entries from the south have no way out "
                     "(a U-turn to the south or a left turn to the west)")
    assert _core.missing_ways(lib, 0, 0b0101) == ""  # straight south-north still served


def test_source_contributing_nothing_is_warned(real_tile):
    lib, _ = real_tile
    report = json.loads(lib.build_info)
    rows = report["sources"]
    # A report where one take played nothing and is unlike the others.
    rows[0] = dict(rows[0], entries_kept=0, frames_played=0, frames_similar_elsewhere=0)
    report["sources"] = rows
    lib2 = mp.Library.from_bytes(lib.to_bytes())
    lib2.build_info = json.dumps(report)
    before = source_warnings(lib)  # the full set's normal takes all contribute; the sample's one turn does not
    assert all(Path(rows[0]["source"]).name not in w for w in before)
    added = [w for w in source_warnings(lib2) if w not in before]
    assert len(added) == 1
    assert Path(rows[0]["source"]).name in added[0]
    assert "similarity threshold" in added[0] and "skeleton, retarget or style" in added[0]


@pytest.mark.parametrize("turns, expected", [
    ({"entries": 224, "straight": 112, "left": 0, "right": 4, "back": 8, "all_four": 0},
     ["all takes are straight", "left or right side", "turn around on the spot"]),
    ({"entries": 5912, "straight": 3200, "left": 352, "right": 840, "back": 1536, "all_four": 0},
     ["fewest can go left (352), right (840) and back (1536)",
      "add takes turning left, turning right and turning around"]),
    ({"entries": 400, "straight": 0, "left": 300, "right": 300, "back": 300, "all_four": 0},
     ["almost no entry goes straight on"]),
    ({"entries": 0}, ["no pelvis path crosses a tile boundary"]),
])
def test_empty_tile_explained_from_the_turn_counts(turns, expected):
    lib = synthetic_library()
    tile = lib.patch(0)
    tile.complete_masks = 0
    lib.set_patch(0, tile)
    lib.build_info = json.dumps({"counts": {"entries_before_pruning": turns["entries"]}, "turns": turns})
    problem = kinds_problem(lib)
    assert problem is not None and "no tile kind is complete" in problem
    for text in expected:
        assert text in problem.lower() or text in problem
    # complete only for straight lanes: still useless, and said so
    tile.complete_masks = (1 << 5) | (1 << 10)
    lib.set_patch(0, tile)
    assert "complete only for straight south-north, straight east-west" in kinds_problem(lib)


def test_check_explains_an_unusable_tile_in_words(tmp_path, capsys):
    lib = synthetic_library()
    tile = lib.patch(0)
    tile.complete_masks = (1 << 5) | (1 << 10)  # straight lanes only: no finite layout
    lib.set_patch(0, tile)
    path = tmp_path / "lanes.mpl"
    lib.save(str(path))
    assert main(["check", str(path)]) == 1
    out = capsys.readouterr().out
    assert "complete only for straight south-north, straight east-west" in out
    assert "no layout can use it" in out and "FAILED" in out
    assert main(["check", str(path), "--json"]) == 1
    printed = json.loads(capsys.readouterr().out)
    assert printed["ok"] is False and "no layout can use it" in printed["tiles"][0]["problem"]


def test_mixed_sources_that_contribute_nothing_are_warned(mocap_dir, tmp_path, capsys):
    """Bandai walk + turn takes with foreign walks retargeted onto the Bandai
    skeleton (build-tile --to): the build succeeds, and each foreign take
    that keeps no entry is named with a reason."""
    bandai = mocap_dir / "bandai_namco" / "dataset-2"
    files = [str(p) for sub in ("walk", "walk-turn-left", "walk-turn-right")
             for p in mp.take_files(bandai / sub, "*_normal_*.bvh")]
    foreign = [mocap_dir / "cmu_3dsmax_bvh11" / "131_01.bvh",
               mocap_dir / "pymo_sample" / "AV_8Walk_Meredith_HVHA_Rep1.bvh"]
    if len(files) < 90 or not all(f.is_file() for f in foreign):
        pytest.skip("shared mocap takes missing")
    out = tmp_path / "mixed.mpl"
    assert main(["build-tile", *files, *map(str, foreign), "--to", files[0], "--out", str(out), "--quiet",
                 "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    rows = {Path(r["source"]).name: r for r in printed["sources"]}
    assert len(rows) == len(files) + len(foreign)
    for f in files:
        assert rows[Path(f).name]["entries_kept"] > 0, f
    warned = {w.split(" contributes nothing")[0]: w for w in printed["warnings"]}
    for f in foreign:
        r = rows[f.name]
        if r["entries_kept"] == 0 or r["frames_played"] == 0:
            assert f.name in warned, f"{f.name} gives nothing and is not warned about"
    pymo = rows[foreign[1].name]
    assert pymo["frames_played"] == 0 and pymo["frames_similar_elsewhere"] < 0.05 * pymo["frames_searched"]
    assert "similarity threshold" in warned[foreign[1].name]
    assert set(warned) <= {f.name for f in foreign}


def test_unusable_tile_without_turn_counts_asks_for_a_rebuild():
    lib = synthetic_library()  # hand-made: its build report has no turn counts
    tile = lib.patch(0)
    tile.complete_masks = 1 << 15
    lib.set_patch(0, tile)
    problem = kinds_problem(lib)
    assert "complete only for omni" in problem and "rebuild it" in problem
    assert "no pelvis path" not in problem


def test_long_source_tables_list_those_that_give_least():
    from motionpatch.tile_report import sources_table
    lib = synthetic_library()
    rows = [{"source": f"take_{i:03d}.bvh", "frames": 100, "crossings": 5, "entries_kept": 4, "frames_played": 50 + i}
            for i in range(60)]
    rows[37]["frames_played"] = 0
    lib.build_info = json.dumps({"sources": rows})
    lines = sources_table(lib)
    assert len(lines) == 1 + 20 + 1
    assert lines[1].startswith("take_037.bvh")  # the one that gives nothing first
    assert lines[-1] == "... and 40 more sources, each with at least 69 frames played (--json lists all)"
    assert len(sources_table(lib, limit=100)) == 61
