"""Character-set USD exports streamed (motionpatch.usd_characters.export_character_set):
the crowd is stepped into a scratch file and each group of a member's
characters retargeted and written, so memory stays bounded; the stage equals
the one written from the whole CrowdResult in memory (save_character_set,
each member's characters retargeted at once), prim for prim and time sample
for time sample."""
from __future__ import annotations

import tracemalloc

import pytest

import motionpatch as mp
from motionpatch import usd_characters, usd_export
from crowd_fixtures import walk_tile_library  # noqa: F401  (fixtures)

pxr = pytest.importorskip("pxr", reason="usd-core (motionpatch[usd]) is not installed")
from pxr import Usd  # noqa: E402

from test_usd_character_files import write_rig  # noqa: E402


def _crowd(lib, n, seed=4):
    return mp.Crowd(lib, mp.Layout.grid(5, 5, "walkable"), characters=n, seed=seed)


def _rigs(tmp_path):
    a, b = tmp_path / "a.usda", tmp_path / "b.usda"
    write_rig(a, "charA:")
    write_rig(b, "charB:")
    return [(usd_characters.read_character(a), 1.0), (usd_characters.read_character(b), 2.0)]


def _stage_contents(path) -> dict:
    """Every prim path -> {attribute: (default value, [(time, value)])} and its references."""
    stage = Usd.Stage.Open(str(path))
    out = {}
    for prim in stage.Traverse(Usd.TraverseInstanceProxies(Usd.PrimAllPrimsPredicate)):
        attrs = {}
        for a in prim.GetAttributes():
            times = a.GetTimeSamples()
            attrs[a.GetName()] = (repr(a.Get()), [(t, repr(a.Get(t))) for t in times])
        rels = {r.GetName(): [str(t) for t in r.GetTargets()] for r in prim.GetRelationships()}
        out[str(prim.GetPath())] = (str(prim.GetTypeName()), attrs, rels)
    return out


def test_streamed_character_set_equals_the_in_memory_one(walk_tile_library, tmp_path):
    characters = _rigs(tmp_path)
    n, seconds = 5, 0.5
    result = _crowd(walk_tile_library, n).simulate(seconds)
    # A budget of a few frames of the crowd: several pieces, one character per group.
    J, frames = result.rotations.shape[2], result.frames
    budget = 3 * n * (J * 4 + 3) * 4 * 3
    whole = tmp_path / "whole" / "set.usd"
    whole.parent.mkdir()
    # In memory every member's characters are retargeted in one group; streamed, one at a time:
    # the retargeting's calibration (measured in the library) makes the groups change nothing.
    usd_characters.save_character_set(result, whole, characters, walk_tile_library, seed=4,
                                      style=usd_export.library_style(walk_tile_library))
    assert usd_export.group_characters(n, J * usd_characters.RETARGET_COPIES, frames) == n
    assert usd_export.piece_frames(n, J, frames, budget) == 3 < frames
    assert usd_export.group_characters(n, J * usd_characters.RETARGET_COPIES, frames, budget) == 1
    fractions = []
    out = tmp_path / "streamed.usd"
    info = usd_characters.export_character_set(_crowd(walk_tile_library, n), seconds, out, characters, seed=4,
                                               progress=fractions.append, budget=budget)
    pick = usd_characters.assignment(4, n, [1.0, 2.0])
    assert info["variants"] == [pick.count(0), pick.count(1)] and 0 < pick.count(0) < n
    assert sorted(p.name for p in tmp_path.iterdir() if p.suffix == ".usd") == ["streamed.usd"]  # no scratch
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".mp-usd")]
    share = usd_export.SIMULATION_SHARE
    assert fractions == pytest.approx([share * min(f + 3, frames) / frames for f in range(0, frames, 3)] +
                                      [share + (1 - share) * c / n for c in range(1, n + 1)])
    got, expected = _stage_contents(out), _stage_contents(whole)
    assert list(got) == list(expected)  # the same prims in the same order
    anim = f"/Crowd/c{0:06d}/Animation"
    assert len(expected[anim][1]["rotations"][1]) == frames  # every frame sampled
    for prim in expected:
        assert got[prim] == expected[prim], prim


def _export_peak(lib, characters, n, seconds, budget, out):
    """(peak traced bytes, characters per retargeted group) of a streamed export."""
    groups = []
    real = usd_characters.FileMember.channels

    def spy(self, rotations, roots, fps, indices):
        groups.append(len(indices))
        return real(self, rotations, roots, fps, indices)

    crowd = _crowd(lib, n, seed=3)
    usd_characters.FileMember.channels = spy
    try:
        tracemalloc.start()
        usd_characters.export_character_set(crowd, seconds, out, characters, seed=3, budget=budget)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
        usd_characters.FileMember.channels = real
    return peak, groups


def test_a_streamed_character_set_stays_within_its_budget(walk_tile_library, tmp_path):
    characters = _rigs(tmp_path)[:1]
    seconds, small, large = 2.0, 8, 64
    J = len(walk_tile_library.motion.skeleton.joint_names)
    frames = int(round(seconds * walk_tile_library.motion.fps))
    per_character = frames * (J * 4 + 3) * 4  # one character's whole float32 poses
    budget = 2 * per_character * 3 * usd_characters.RETARGET_COPIES  # about 2 characters per group
    peak_small, _ = _export_peak(walk_tile_library, characters, small, seconds, budget, tmp_path / "s.usd")
    peak_large, groups = _export_peak(walk_tile_library, characters, large, seconds, budget, tmp_path / "l.usd")
    assert sum(groups) == large and max(groups) <= 2  # retargeted in groups, never the whole crowd at once
    # Holding the crowd's poses costs at least its float32 poses (retargeting them at once in
    # float64, several times more): 8x the characters may not grow the peak by a quarter of that.
    assert peak_large - peak_small < 0.25 * (large - small) * per_character, (peak_small, peak_large)
    stage = Usd.Stage.Open(str(tmp_path / "l.usd"))
    rot = stage.GetPrimAtPath(f"/Crowd/c{large - 1:06d}/Animation").GetAttribute("rotations")
    assert len(rot.GetTimeSamples()) == frames
