"""The core's one unit / up-axis / position-rule guesser (native/io/unit_guess.h):
every family of the shared mocap at its known unit, the same takes rewritten
in other units, frame rates, axes and on the CMU skeleton (unseen-like
capture), implausible bodies, and the loaders that use it (info, build-tile
with mixed skeletons and rates, retarget --fps). Oracles: the units the data
sources document (README of the shared mocap), NumPy bone lengths, and
positions of the original take."""
from __future__ import annotations

import json
import sys

import numpy as np
import pytest

import motionpatch as mp
from motionpatch import _core
from motionpatch import retargeting as rt
from motionpatch.cli import main
from io_fixtures import stick_figure, write_z_up

CM, INCH, CMU_UNIT = 0.01, 0.0254, 0.0254 / 0.45

# One take per family and the unit its source documents (shared mocap README:
# Bandai, iClone and Daz in centimetres; SFU in inches; the CMU cgspeed
# conversions keep the CMU ASF length unit, 1/0.45 inch). The PyMO take's
# unit is not documented; inches is the only unit giving a human body
# (32 units of thigh + shin).
FAMILIES = [
    ("bandai_namco/dataset-2/walk/dataset-2_walk_normal_001.bvh", CM, "replace"),
    ("bandai_namco/dataset-1/dataset-1_run_normal_001.bvh", CM, "replace"),
    ("cmu_iclone_dragonforged/001_14.bvh", CM, "add"),
    ("cmu_iclone_dragonforged/002_01.bvh", CM, "replace"),
    ("cmu_daz_creativeinquiry/05_20-daz.bvh", CM, "replace"),
    ("cmu_motionbuilder_fairmotion/01_01.bvh", CMU_UNIT, "replace"),
    ("cmu_motionbuilder_creativeinquiry/05_20-mb.bvh", CMU_UNIT, "replace"),
    ("cmu_3dsmax_bvh11/131_01.bvh", CMU_UNIT, "replace"),
    ("pymo_sample/AV_8Walk_Meredith_HVHA_Rep1.bvh", INCH, "replace"),
    ("sfu_motionviewer/HopOverObstacle001.bvh", INCH, "replace"),
]
BANDAI = FAMILIES[0][0]
CMU = FAMILIES[5][0]


@pytest.fixture(scope="module")
def cmu_target(mocap_dir):
    return rt.target_from_bvh(mocap_dir / CMU, scale=CMU_UNIT)  # the documented unit, not the guess


@pytest.fixture(scope="module")
def cmu_walk(mocap_dir, cmu_target):
    """A Bandai walk retargeted onto the CMU 31-joint skeleton, in metres."""
    walk = mp.load_bvh(mocap_dir / BANDAI, scale=CM)
    return rt.retarget(walk, cmu_target)


def leg_oracle(db: _core.Database, thigh: str, shin: str, foot: str) -> float:
    """Thigh + shin from the OFFSETs with NumPy (file units)."""
    names, off = db.joint_names, np.asarray(db.skeleton.offsets)
    return float(np.linalg.norm(off[names.index(shin)]) + np.linalg.norm(off[names.index(foot)]))


@pytest.mark.parametrize("rel,truth,mode", FAMILIES)
def test_every_family_gets_its_documented_unit(mocap_dir, rel, truth, mode):
    g = mp.guess_units(mocap_dir / rel)
    assert g["scale"] == pytest.approx(truth, rel=1e-12), g["description"]
    assert g["position_mode"] == mode and g["up"] == "+Y"
    assert abs(np.log(g["estimate"] / truth)) < np.log(1.2)  # the continuous estimate before snapping
    assert 1.0 < g["body_height_m"] < 2.1
    used = [e for e in g["evidence"] if e["weight"] > 0]
    assert used and used[0]["measure"] == "leg length"
    for e in g["evidence"]:
        assert e["metres_per_unit"] == pytest.approx(e["reference"] / e["file_units"])


def test_leg_length_evidence_matches_numpy(mocap_dir):
    db = mp.load_bvh(mocap_dir / CMU)
    g = _core.guess_units(db)
    leg = [e for e in g["evidence"] if e["measure"] == "leg length"][0]
    left = leg_oracle(db, "LeftUpLeg", "LeftLeg", "LeftFoot")
    right = leg_oracle(db, "RightUpLeg", "RightLeg", "RightFoot")
    assert leg["file_units"] == pytest.approx((left + right) / 2, rel=1e-9)


@pytest.mark.parametrize("unit,metres", [("m", 1.0), ("cm", 0.01), ("mm", 0.001), ("inch", 0.0254),
                                         ("foot", 0.3048)])
@pytest.mark.parametrize("rel", [FAMILIES[0][0], FAMILIES[2][0], FAMILIES[7][0], FAMILIES[9][0]])
def test_takes_rewritten_in_standard_units_snap_to_them(tmp_path, mocap_dir, rel, unit, metres):
    db, _ = mp.read_takes(mocap_dir / rel)[0]
    path = tmp_path / "take.bvh"
    db.write_bvh(str(path), scale=metres)
    g = mp.guess_units(path)
    assert (g["unit"], g["scale"]) == (unit, pytest.approx(metres, rel=1e-12)), g["description"]


@pytest.mark.parametrize("fps", [120.0, 60.0])
def test_cmu_skeleton_walk_at_120_and_60_fps(tmp_path, cmu_walk, cmu_target, fps):
    """Issue #11: walks from another lab retargeted onto the CMU 31-joint
    skeleton at 120 fps: the pelvis sits ~17 file units up. The old pelvis-
    height guess said inches (0.0254); the right scale is the CMU unit."""
    path = tmp_path / "cmu_walk.bvh"
    cmu_walk.resample(fps).write_bvh(str(path), scale=CMU_UNIT)
    g = mp.guess_units(path)
    assert g["scale"] == pytest.approx(CMU_UNIT, rel=1e-12), g["description"]
    speed = [e for e in g["evidence"] if e["measure"] == "walking speed"][0]
    assert 0.7 < speed["file_units"] * g["scale"] < 1.9  # m/s


@pytest.mark.parametrize("factor", [0.037, 0.0812, 0.0043])
def test_odd_units_are_estimated_not_snapped(tmp_path, cmu_walk, factor):
    """No standard unit near: the continuous estimate within 5 % (on this
    skeleton; adults vary +-12 %, see docs/conventions.md)."""
    path = tmp_path / "odd.bvh"
    cmu_walk.resample(120.0).write_bvh(str(path), scale=factor)
    g = mp.guess_units(path)
    assert g["unit"] == ""
    assert g["scale"] == pytest.approx(factor, rel=0.05), g["description"]


def test_z_up_file_is_turned_to_y_up(tmp_path, mocap_dir):
    db, _ = mp.read_takes(mocap_dir / FAMILIES[9][0])[0]  # SFU: root joint is the Hips, OFFSET 0
    ref = db.world_positions(z_up=False)
    path = tmp_path / "z_up.bvh"
    write_z_up(db, path, INCH)
    back, g = mp.read_takes(path)[0]
    assert g["up"] == "+Z" and g["unit"] == "inch"
    assert np.abs(back.world_positions(z_up=False) - ref).max() < 1e-4  # metres, back to Y up


def test_iclone_position_rule_puts_the_feet_on_the_floor(mocap_dir):
    path = mocap_dir / FAMILIES[2][0]
    db, g = mp.read_takes(path)[0]
    assert g["position_mode"] == "add" and db.position_mode == "add"
    replace, _ = mp.read_takes(path, position_mode="replace")[0]
    feet = [db.joint_names.index(n) for n in ("CC_Base_L_Foot", "CC_Base_R_Foot")]

    def floor(d):  # ankles, metres over the ground plane, 10th percentile of the frames
        return np.percentile(d.world_positions(True)[:, feet, 2].min(axis=1), 10)
    assert 0.0 < floor(db) < 0.3
    assert floor(replace) < -0.6


def test_stick_figure_in_cm_is_human(tmp_path):
    g = mp.guess_units(stick_figure(tmp_path))
    assert g["unit"] == "cm" and g["position_mode"] == "replace"


def test_implausible_pelvis_is_an_error_naming_the_file(tmp_path):
    """The pelvis 2.2 leg lengths over the feet (a 100-unit bone above 80 units of leg)."""
    bad = stick_figure(tmp_path, hip=100.0)
    with pytest.raises(mp.MotionPatchError, match=r"figure\.bvh.*implausible.*--scale"):
        mp.guess_units(bad)
    db, g = mp.read_takes(bad, scale=0.01)[0]  # an explicit scale still wins
    assert g["scale"] == 0.01 and g["unit"] == "given"


def test_tiny_body_is_an_error(tmp_path):
    """A human's legs under a 1 m spine: at the legs' scale the body is > 4 m."""
    with pytest.raises(mp.MotionPatchError, match=r"figure\.bvh.*tall.*--scale"):
        mp.guess_units(stick_figure(tmp_path, spine=600.0))


def test_no_legs_is_an_error(data_dir):
    with pytest.raises(mp.MotionPatchError, match=r"good_two_joints\.bvh.*no legs.*--scale"):
        mp.guess_units(data_dir / "good_two_joints.bvh")


def test_info_json_gives_scale_and_evidence(mocap_dir, capsys):
    files = [str(mocap_dir / rel) for rel, _, _ in FAMILIES[:6:5]]
    assert main(["info", "--json", *files]) == 0
    rows = json.loads(capsys.readouterr().out)["takes"]
    assert [r["scale"] for r in rows] == [pytest.approx(CM), pytest.approx(CMU_UNIT)]
    for r in rows:
        assert {e["measure"] for e in r["evidence"]} >= {"leg length", "pelvis height"}


def test_info_fails_on_implausible_file(tmp_path, capsys):
    assert main(["info", str(stick_figure(tmp_path, hip=100.0))]) == 1
    assert "implausible" in capsys.readouterr().err


def test_build_tile_mixes_skeletons_units_and_rates(tmp_path, mocap_dir, cmu_walk, capsys):
    """A Bandai walk (22 joints, cm, 30 fps) and a CMU-skeleton walk (31
    joints, CMU units, 120 fps) in one build, without --to or --scale: the
    CMU take is retargeted onto the Bandai character, everything resampled
    to 30 fps, and the report shows the scale used for each file."""
    cmu_file = tmp_path / "cmu_walk.bvh"
    cmu_walk.resample(120.0).write_bvh(str(cmu_file), scale=CMU_UNIT)
    bandai = mocap_dir / "bandai_namco/dataset-2/walk/dataset-2_walk_normal_002.bvh"
    out = tmp_path / "mixed.mpl"
    # Two takes cannot make a usable tile: the command fails (exit 1, nothing
    # written) but its JSON report still shows the units and the retarget.
    assert main(["build-tile", str(bandai), str(cmu_file), "--out", str(out), "--json", "--quiet",
                 "--grid-offsets", "1", "--no-symmetry"]) == 1
    report = json.loads(capsys.readouterr().out)["report"]
    assert not out.exists()
    units = {u["file"]: u for u in report["units"]}
    assert units[str(bandai)]["scale"] == pytest.approx(CM)
    assert units[str(cmu_file)]["scale"] == pytest.approx(CMU_UNIT)
    assert str(bandai) in report["retarget"]["target"]
    assert len(report["retarget"]["sources"]) == 1
    lib = mp.build_tile([str(bandai), str(cmu_file)], grid_offsets=1, symmetry=False, allow_unusable=True)
    assert lib.motion.fps == pytest.approx(30.0, rel=1e-4)
    assert lib.motion.joint_names == mp.load_bvh(bandai).joint_names


def test_build_tile_table_prints_units(tmp_path, mocap_dir, capsys):
    bandai = mocap_dir / "bandai_namco/dataset-2/walk/dataset-2_walk_normal_002.bvh"
    out = tmp_path / "t.mpl"
    assert main(["build-tile", str(bandai), "--out", str(out), "--quiet", "--grid-offsets", "1",
                 "--no-symmetry"]) == 1  # one take: no usable tile, but the report is printed
    assert f"units of {bandai.name}: 0.01 m per unit (cm)" in capsys.readouterr().out  # the file as given


def test_retarget_fps_resamples_the_output(tmp_path, mocap_dir, capsys):
    out = tmp_path / "out"
    assert main(["retarget", str(mocap_dir / BANDAI), "--to", str(mocap_dir / CMU), "--out", str(out),
                 "--fps", "120", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report[0]["fps"] == pytest.approx(120.0)
    assert report[0]["source_scale"] == pytest.approx(CM) and report[0]["target_scale"] == pytest.approx(CMU_UNIT)
    back = _core.read_bvh(str(out / (BANDAI.rsplit("/", 1)[1])))
    assert back.fps == pytest.approx(120.0, rel=1e-4)
    assert mp.guess_units(out / BANDAI.rsplit("/", 1)[1])["scale"] == pytest.approx(CMU_UNIT)


def test_pyproject_installs_what_the_cli_needs():
    import pathlib

    tomllib = pytest.importorskip("tomllib")  # Python 3.11+

    project = tomllib.loads((pathlib.Path(__file__).resolve().parents[2] / "pyproject.toml").read_text())
    deps = [d.split(">")[0].split("=")[0].strip() for d in project["project"]["dependencies"]]
    assert "matplotlib" in deps and "numpy" in deps


def test_plot_without_matplotlib_fails_before_any_work(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    out = tmp_path / "crowd.npz"
    assert main(["simulate", "--library", str(tmp_path / "missing.mpl"), "--layout", "x.json",
                 "--out", str(out), "--plot", str(tmp_path / "p.png")]) == 1
    err = capsys.readouterr().err
    assert "matplotlib" in err and "pip install" in err
    assert not out.exists()


def test_build_patch_report_shows_units(mocap_dir, capsys, tmp_path):
    from motionpatch import props

    hop = mocap_dir / "sfu_motionviewer/HopOverObstacle001.bvh"
    box = props.suggest_box(props.load_prop_takes(hop), 0, "obstacle").box
    out = tmp_path / "hop.mpl"
    assert main(["build-patch", str(hop), "--kind", "obstacle", f"--box={box.format()}", "--out", str(out)]) == 0
    assert f"units of {hop.name}: 0.0254 m per unit (inch)" in capsys.readouterr().out  # the file as given
