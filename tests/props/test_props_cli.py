"""`motionpatch build-patch ... --out LIB` into an existing tile library on
another skeleton: the takes are retargeted onto the library's skeleton, the
boxes carried along, the patch merged; the result is checked against
building on the retargeted database directly (same portals, connections and
samples; the merged samples play the same poses), and bad input leaves the
file byte-identical. Real data: Bandai walking tile, CMU iClone 001_14 box,
SFU hop/jump obstacle."""
from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

import motionpatch
from motionpatch import _core, props
from addon_props_fixtures import BOX_TAKE, OBSTACLE_TAKES, mocap_file, suggested, tile_library  # noqa: F401
from mocap_fixtures import mocap_root


def cli(*args):
    return subprocess.run([sys.executable, "-m", "motionpatch", *map(str, args)], capture_output=True, text=True,
                          timeout=600)


def box_arg(b) -> str:
    return "--box=" + b.format()


def as_given(b):
    """The box as the CLI reads it back from --box (3 decimals, yaw in degrees)."""
    return props.parse_box(b.format())


def structured_equal(x, y, shift_frames=0):
    assert x.dtype == y.dtype and x.shape == y.shape
    for name in x.dtype.names:
        a, b = x[name], y[name]
        if name in ("frame", "pose_frame"):
            b = b + shift_frames
        if np.issubdtype(a.dtype, np.floating):
            np.testing.assert_allclose(a, b, atol=1e-6, err_msg=name)
        else:
            np.testing.assert_array_equal(a, b, err_msg=name)


def same_rotations(a, b, atol=1e-5):
    """Equal up to the quaternion sign, joint by joint."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    d = np.minimum(np.abs(a - b).max(axis=-1), np.abs(a + b).max(axis=-1))
    return float(d.max()) <= atol


def direct_build(tile, paths, kind, boxes, **kw):
    """The oracle: retarget the takes onto the tile library's skeleton with
    motionpatch.retarget, carry the boxes by the retarget's pelvis map
    (scale by the leg ratio, lift by the floor shift; checked against a
    least-squares fit of the pelvis paths) and build on the retargeted
    database (no merge)."""
    db = props.load_prop_takes(paths, fps=tile.motion.fps)
    target = props.library_target(tile)
    out, rep = motionpatch.retarget(db, target, return_report=True)
    k = rep.leg_ratio
    moved = []
    for t, b in enumerate(boxes if len(boxes) > 1 else boxes * len(db.takes)):
        dz = rep.floor_shift[t]
        kf, dzf = fit_pelvis_map(db, out, db.takes[t][1], db.takes[t][2])
        assert kf == pytest.approx(k, rel=1e-3) and dzf == pytest.approx(dz, abs=3e-3)
        moved.append(props.PropBox(b.cx * k, b.cy * k, b.cz * k + dz, b.sx * k, b.sy * k, b.sz * k, b.yaw))
    lib, report = props.build_patch(out, kind, moved, **kw)
    return lib, report, out


def fit_pelvis_map(src, out, first, count):
    """Least-squares p_out = k p_src + (0, 0, dz) over one take's pelvis path
    (locomotion joints of both skeletons, Blender axes)."""
    ps = src.world_positions(True)[first:first + count, _core.props.locomotion_joint(src.skeleton)]
    po = out.world_positions(True)[first:first + count, _core.props.locomotion_joint(out.skeleton)]
    # x, y: p_out = k p_src; z: p_out = k p_src + dz
    a = np.concatenate([ps[:, :2].ravel(), ps[:, 2]])
    rows = np.zeros((len(a), 2))
    rows[:, 0] = a
    rows[2 * len(ps):, 1] = 1.0
    (k, dz), res, *_ = np.linalg.lstsq(rows, np.concatenate([po[:, :2].ravel(), po[:, 2]]), rcond=None)
    fitted = rows @ np.array([k, dz])
    assert np.abs(fitted - np.concatenate([po[:, :2].ravel(), po[:, 2]])).max() < 2e-3, "pelvis map is not k p + dz"
    return float(k), float(dz)


def check_merged_against_direct(merged, direct, shift):
    names = [p.name for p in direct.patches]
    for name in names:
        a = next(p for p in merged.patches if p.name == name)
        b = next(p for p in direct.patches if p.name == name)
        assert (a.kind, a.motion_type) == (b.kind, b.motion_type)
        np.testing.assert_allclose(a.size, b.size, atol=1e-6)
        for field in ("entries", "exits"):
            structured_equal(getattr(a, field), getattr(b, field), shift)
        structured_equal(a.connections, b.connections)
        structured_equal(a.samples, b.samples, shift)
        # Every sample plays the same pose as before the merge.
        fa, fb = a.samples["frame"], b.samples["frame"]
        assert same_rotations(np.asarray(merged.motion.rotations)[fa], np.asarray(direct.motion.rotations)[fb])
        # Same body in the world: a floor-reference skeleton's merge refolds
        # joint 0 onto the library's standing rest chain (docs/tiles.md), so
        # compare forward kinematics from the pelvis down, not root offsets.
        body = _body_joints(merged)
        wa = props.library_database(merged).world_positions(True)[fa][:, body]
        wb = props.library_database(direct).world_positions(True)[fb][:, body]
        np.testing.assert_allclose(wa, wb, atol=1e-4)


def _body_joints(lib):
    """Every joint but joint 0 and the rest chain above the pelvis."""
    parents = [int(p) for p in lib.motion.parents]
    above, j = set(), parents[lib.motion.skeleton.pelvis]
    while j >= 0:
        above.add(j)
        j = parents[j]
    return [j for j in range(len(parents)) if j not in above]


def test_library_database_plays_the_library_frames(tile_library):
    lib = motionpatch.load_library(str(tile_library))
    db = props.library_database(lib)
    assert db.joint_names == lib.motion.joint_names and db.frame_count == lib.motion.frame_count
    rot = np.asarray(lib.motion.rotations, float)
    assert same_rotations(np.asarray(db.local_rotations)[:, 1:], rot[:, 1:], atol=2e-5)
    # Root: Blender axes back to file axes; its world position is the library's root offset.
    np.testing.assert_allclose(db.world_positions(True)[:, 0], np.asarray(lib.motion.root_offsets), atol=2e-5)


def test_box_then_obstacle_into_tile_library(tile_library, tmp_path):
    tile = motionpatch.load_library(str(tile_library))
    tile_frames = tile.motion.frame_count
    box_file = mocap_file(BOX_TAKE)
    box = as_given(props.suggest_box(props.load_prop_takes(box_file), 0, "box").box)
    r = cli("build-patch", box_file, "--kind", "box", box_arg(box), "--out", tile_library, "--json")
    assert r.returncode == 0, r.stderr
    report = json.loads(r.stdout)
    assert report["retarget"]["target"] == "library skeleton"
    merged = motionpatch.load_library(str(tile_library))
    assert [p.name for p in merged.patches] == ["walk", "box"]
    assert merged.motion.joint_names == tile.motion.joint_names  # the library's character
    # The tile is untouched: same patch, same frames at the same indices.
    for field in ("entries", "exits", "connections", "samples"):
        structured_equal(getattr(merged.patch(0), field), getattr(tile.patch(0), field))
    assert np.array_equal(np.asarray(merged.motion.rotations)[:tile_frames], np.asarray(tile.motion.rotations))

    direct, rep, _ = direct_build(tile, [box_file], "box", [box])
    check_merged_against_direct(merged, direct, tile_frames)
    b = direct.patch(0)
    assert report["patches"] == [{"name": "box", "kind": "prop", "entries": len(b.entries), "exits": len(b.exits),
                                  "connections": len(b.connections), "removed": len(rep["removed"])}]
    assert len(b.connections) > 0
    # Boxes carried by the leg ratio: the record says what the fitted pelvis map says.
    k = report["retarget"]["leg_ratio"]
    moved = props.parse_box(report["retarget"]["boxes_retargeted"][0])
    assert moved.sx == pytest.approx(box.sx * k, abs=2e-3)

    # Second patch from two SFU takes (another skeleton again) into the same file.
    files = [mocap_file(t) for t in OBSTACLE_TAKES]
    boxes = [as_given(b) for b in suggested(props.load_prop_takes(files), "obstacle")]
    frames_before = merged.motion.frame_count
    r = cli("build-patch", *files, "--kind", "obstacle", *map(box_arg, boxes), "--out", tile_library)
    assert r.returncode == 0, r.stderr
    assert "obstacle" in r.stdout and "entries" in r.stdout and "removed" in r.stdout
    merged2 = motionpatch.load_library(str(tile_library))
    assert [p.name for p in merged2.patches] == ["walk", "box", "obstacle"]
    check_merged_against_direct(merged2, direct, tile_frames)              # box still plays the same poses
    direct2, _, _ = direct_build(tile, files, "obstacle", boxes)
    check_merged_against_direct(merged2, direct2, frames_before)
    assert len(merged2.patch(2).connections) > 0


def test_api_equals_cli_and_to_target(tile_library, tmp_path):
    """The Python API is the CLI's; --to TARGET.bvh retargets explicitly (here
    onto one of the tile's own Bandai takes: same joints, so it merges)."""
    box_file = mocap_file(BOX_TAKE)
    box = as_given(props.suggest_box(props.load_prop_takes(box_file), 0, "box").box)
    made = props.build_patch_into([str(box_file)], "box", [box], str(tile_library))
    assert made.retargeted is not None and made.summaries[0]["connections"] == len(made.patches.patch(0).connections)
    copy = tmp_path / "cli.mpl"
    copy.write_bytes(tile_library.read_bytes())
    r = cli("build-patch", box_file, "--kind", "box", box_arg(box), "--out", copy)
    assert r.returncode == 0, r.stderr
    cli_lib = motionpatch.load_library(str(copy))
    assert len(cli_lib.patch(1).connections) == len(made.library.patch(1).connections)
    tile = motionpatch.load_library(str(tile_library))
    bandai = motionpatch.take_files(mocap_root() / "bandai_namco" / "dataset-2" / "walk", "*_normal_*.bvh")[0]
    to = props.build_patch_into([str(box_file)], "box", [box], tile, to=str(bandai))
    assert to.retargeted["target"] == str(bandai)
    assert to.library.motion.joint_names == tile.motion.joint_names
    assert len(to.patches.patch(0).connections) > 0


@pytest.mark.parametrize("case", ["far", "no_crossings", "empty", "bad_map", "map_without_retarget"])
def test_bad_input_leaves_library_unchanged(tile_library, tmp_path, case):
    box_file = mocap_file(BOX_TAKE)
    good = props.suggest_box(props.load_prop_takes(box_file), 0, "box").box
    before = tile_library.read_bytes()
    args = ["build-patch", box_file, "--kind", "box", "--out", tile_library]
    expect = {"far": "never crossed", "no_crossings": "stays inside", "empty": "sizes must be",
              "bad_map": "does not have", "map_without_retarget": "needs a retarget"}[case]
    if case == "far":
        args.append(box_arg(props.PropBox(good.cx + 50, good.cy, good.cz, good.sx, good.sy, good.sz, good.yaw)))
    elif case == "no_crossings":  # a box around the whole take: the path never crosses its sides
        args.append(box_arg(props.PropBox(good.cx, good.cy, good.cz, 40.0, 40.0, good.sz, 0.0)))
    elif case == "empty":
        args.append(f"--box={good.cx},{good.cy},{good.cz},0,0,0,0")
    elif case == "bad_map":
        bad = tmp_path / "map.json"
        bad.write_text(json.dumps({"format": "motionpatch-retarget-mapping", "version": 1,
                                   "source": {"roles": {"pelvis": "NoSuchHip"}}, "target": {"roles": {}}}))
        args += [box_arg(good), "--map", bad]
    else:
        # Takes already on the library's skeleton (the tile's own Bandai walk) with a mapping.
        bandai = motionpatch.take_files(mocap_root() / "bandai_namco" / "dataset-2" / "walk", "*_normal_*.bvh")[0]
        args[1] = bandai
        bad = tmp_path / "map.json"
        bad.write_text(json.dumps({"format": "motionpatch-retarget-mapping", "version": 1,
                                   "source": {"roles": {}}, "target": {"roles": {}}}))
        args += [box_arg(good), "--map", bad]
    r = cli(*args)
    assert r.returncode != 0
    assert expect in r.stderr, r.stderr
    assert "Traceback" not in r.stderr
    assert tile_library.read_bytes() == before
    assert not list(tile_library.parent.glob("*.tmp*"))


def test_rebuilding_a_patch_replaces_it_in_place(tile_library):
    """Building a patch of the same name again: same place in the library,
    its old frames dropped, the others' frames and poses unchanged."""
    box_file, files = str(mocap_file(BOX_TAKE)), [str(mocap_file(t)) for t in OBSTACLE_TAKES]
    box = as_given(props.suggest_box(props.load_prop_takes(box_file), 0, "box").box)
    obstacle = suggested(props.load_prop_takes(files), "obstacle")
    once = props.build_patch_into([box_file], "box", [box], str(tile_library)).library
    both = props.build_patch_into(files, "obstacle", obstacle, once).library
    again = props.build_patch_into([box_file], "box", [box], both, margin=0.3).library
    assert [p.name for p in again.patches] == ["walk", "box", "obstacle"]
    def frames_of(p):
        return set(p.samples["frame"].tolist()) | set(p.entries["pose_frame"].tolist()) | \
            set(p.exits["pose_frame"].tolist())
    assert again.motion.frame_count == len(set().union(*map(frames_of, again.patches)))  # no frame left unused
    assert again.motion.frame_count == both.motion.frame_count - len(frames_of(both.patch(1))) \
        + len(frames_of(again.patch(1)))
    for k in (0, 2):  # untouched patches play the same frames
        a, b = both.patch(k), again.patch(k)
        assert same_rotations(np.asarray(both.motion.rotations)[a.samples["frame"]],
                              np.asarray(again.motion.rotations)[b.samples["frame"]], atol=0)
        assert same_rotations(np.asarray(both.motion.rotations)[a.entries["pose_frame"]],
                              np.asarray(again.motion.rotations)[b.entries["pose_frame"]], atol=0)
    np.testing.assert_array_equal(again.patch(0).samples["frame"], both.patch(0).samples["frame"])
    assert again.patch(1).size[0] == pytest.approx(both.patch(1).size[0] - 0.2, abs=1e-5)  # margin 0.4 -> 0.3
    again.validate()


def test_suggested_options_paste_back(tmp_path, tile_library):  # noqa: F811
    """The `options:` line of `build-patch --suggest` is what a user pastes
    back: it must parse (a box centre at negative x once read as an unknown
    option '-1.2,...') and give the patch the suggested box and solids."""
    take = mocap_file(BOX_TAKE)
    said = cli("build-patch", take, "--kind", "box", "--suggest")
    assert said.returncode == 0, said.stderr
    line = next(x for x in said.stdout.splitlines() if x.strip().startswith("options:"))
    options = line.split()[1:]
    built = cli("build-patch", take, "--kind", "box", *options, "--name", "pasted", "--out", tile_library)
    assert built.returncode == 0, built.stderr
    patch = next(p for p in motionpatch.load_library(str(tile_library)).patches if p.name == "pasted")
    solids = [props.parse_solid(o.split("=", 1)[1]) for o in options if o.startswith("--solid")]
    assert len(solids) >= 1
    # (the solids are carried onto the library's character: scaled, in the patch frame)
    assert np.asarray(patch.solids, float).reshape(-1, 6).shape[0] == len(solids)
