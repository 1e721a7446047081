"""farm-job (motionpatch.farm_job): the Open Job Description template passes
`openjd check`, and `openjd run` of a two-chunk job renders the same pixels
as a local render of the baked shot (the bpy wheel through scripts/bpy-blender)."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import motionpatch as mp
from motionpatch import farm_job

pytest.importorskip("openjd.model", reason="openjd-cli (motionpatch[farm]) is not installed")

REPO = Path(__file__).resolve().parents[2]
TESTS = REPO / "tests"


def _openjd(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "openjd", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, timeout=1800, env=dict(os.environ))


def test_template_passes_openjd_check_and_covers_every_frame_once(tmp_path):
    from motionpatch.cli import main
    blend = tmp_path / "shot.blend"
    blend.write_bytes(b"BLENDER")  # only its existence is checked
    out = tmp_path / "jobs" / "job.yaml"
    out.parent.mkdir()
    assert main(["farm-job", str(blend), "--frames", "1-300", "--chunk", "25", "--out", str(out)]) == 0
    proc = _openjd("check", out)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    import yaml
    t = yaml.safe_load(out.read_text())
    chunks = t["steps"][0]["parameterSpace"]["taskParameterDefinitions"][0]["range"]
    frames = [f for c in chunks for f in range(int(c.split("..")[0]), int(c.split("..")[1]) + 1)]
    assert frames == list(range(1, 301)) and len(chunks) == 12
    params = {p["name"]: p["default"] for p in t["parameterDefinitions"]}
    assert params == {"BlendFile": "../shot.blend", "OutputDir": "../render", "BlenderExecutable": "blender"}
    assert farm_job.chunks(5, 11, 3) == ["5..7", "8..10", "11..11"]


def test_bad_input_is_refused_before_anything_is_written(tmp_path):
    blend = tmp_path / "shot.blend"
    blend.write_bytes(b"BLENDER")
    out = tmp_path / "job.yaml"
    for frames, chunk, msg in (("10-1", 5, "first <= last"), ("a-b", 5, "FIRST-LAST"),
                               ("1-5000", 1, "at most 1024: use --chunk 5")):
        with pytest.raises(mp.MotionPatchError, match=msg):
            farm_job.write_job(out, blend, frames, chunk)
    with pytest.raises(mp.MotionPatchError, match="no such .blend"):
        farm_job.write_job(out, tmp_path / "missing.blend", "1-3", 1)
    assert not out.exists()


def test_missing_openjd_is_said_before_any_work(monkeypatch, tmp_path, capsys):
    import importlib.util
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name.startswith("openjd") else real(name, *a))
    from motionpatch.cli import main
    rc = main(["farm-job", str(tmp_path / "none.blend"), "--frames", "1-2", "--out", str(tmp_path / "j.yaml")])
    err = capsys.readouterr().err
    assert rc == 1 and "openjd-cli" in err and "motionpatch[farm]" in err and "none.blend" not in err


def _read_png(path):
    import matplotlib.image
    return np.asarray(matplotlib.image.imread(str(path)))


@pytest.mark.blender
def test_openjd_run_of_two_chunks_renders_the_local_frames(tmp_path):
    pytest.importorskip("bpy")
    blend = tmp_path / "shot.blend"
    env = dict(os.environ)
    subprocess.run([sys.executable, str(TESTS / "farm_shot.py"), str(blend), "4"], check=True, env=env,
                   capture_output=True, timeout=900)
    job = tmp_path / "job.yaml"
    farm_job.write_job(job, blend, "1-4", 2)
    assert _openjd("check", job).returncode == 0
    proc = _openjd("run", job, "--step", "Render", "-p", f"BlenderExecutable={REPO / 'scripts' / 'bpy-blender'}",
                   "-p", f"OutputDir={tmp_path / 'farm'}")
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert "Chunks run: 2" in proc.stdout or "Tasks run: 2" in proc.stdout, proc.stdout[-2000:]
    local = tmp_path / "local"
    script = (f"import bpy; bpy.ops.wm.open_mainfile(filepath={str(blend)!r}); s = bpy.context.scene; "
              f"s.render.filepath = {str(local / 'frame_####')!r}; bpy.ops.render.render(animation=True)")
    subprocess.run([sys.executable, "-c", script], check=True, env=env, capture_output=True, timeout=900)
    images = []
    for f in range(1, 5):
        farm, here = _read_png(tmp_path / "farm" / f"frame_{f:04d}.png"), _read_png(local / f"frame_{f:04d}.png")
        assert farm.shape == here.shape == (32, 48, 4)
        np.testing.assert_array_equal(farm, here, err_msg=f"frame {f}: the farm render differs from the local one")
        images.append(here)
    # The shot shows the moving crowd: not blank, and frames differ.
    assert images[0][..., :3].std() > 0.01
    assert np.abs(images[0] - images[3]).max() > 0


FLAMENCO_HARNESS = """
// Stand-ins for the Flamenco Manager's job-compiler globals (the parts the job type uses).
const path = require("path");
const tasks = [];
const author = {
    Task: (name, type) => ({ name, type, commands: [], addCommand(c) { this.commands.push(c); } }),
    Command: (type, params) => ({ type, params }),
};
function print() {}
function frameChunker(frames, size) {  // Flamenco's rule for a plain "A-B" range
    const [a, b] = frames.split("-").map(Number);
    const out = [];
    for (let f = a; f <= b; f += size) out.push(f === Math.min(f + size - 1, b) ? `${f}` : `${f}-${Math.min(f + size - 1, b)}`);
    return out;
}
"""


def test_flamenco_job_type_compiles_the_openjd_tasks(tmp_path):
    import json
    import shutil
    node = shutil.which("node")
    if node is None:
        pytest.skip("node.js is not installed (the Flamenco job type is JavaScript)")
    script = Path(mp.__file__).resolve().parent / "flamenco" / "motionpatch_crowd_render.js"
    runner = tmp_path / "run.js"
    runner.write_text(FLAMENCO_HARNESS + script.read_text() + """
const job = { name: "shot", settings: { frames: "1-60", chunk_size: 25, render_output_root: "/renders/shot",
                                        blendfile: "/shots/shot.blend" }, addTask(t) { tasks.push(t); } };
compileJob(job);
console.log(JSON.stringify({ label: JOB_TYPE.label, tasks }));
""")
    proc = subprocess.run([node, str(runner)], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    template = farm_job.job_template("/shots/shot.blend", 1, 60, 25, output="/renders/shot", job_dir="/")
    chunks = template["steps"][0]["parameterSpace"]["taskParameterDefinitions"][0]["range"]
    openjd_args = template["steps"][0]["script"]["actions"]["onRun"]["args"]
    assert len(out["tasks"]) == len(chunks) == 3
    for task, chunk in zip(out["tasks"], chunks):
        (cmd,) = task["commands"]
        p = cmd["params"]
        assert cmd["type"] == "blender-render" and p["blendfile"] == "/shots/shot.blend"
        # The same Blender arguments as the OpenJD task, with its parameters filled in.
        expect = [a.replace("{{Param.BlendFile}}", p["blendfile"]).replace("{{Param.OutputDir}}", "/renders/shot")
                  .replace("{{Task.Param.Frames}}", chunk) for a in openjd_args]
        assert ["--background", *p["argsBefore"], p["blendfile"], *p["args"]] == expect


def test_without_openjd_or_pyyaml_the_unvalidated_template_is_still_valid(monkeypatch, tmp_path):
    """Blender's Python has neither: the add-on writes JSON-as-YAML unvalidated; openjd accepts it."""
    import builtins
    real_import = builtins.__import__

    def no_yaml(name, *args, **kwargs):
        if name == "yaml":
            raise ImportError("no PyYAML")
        return real_import(name, *args, **kwargs)

    blend = tmp_path / "shot.blend"
    blend.write_bytes(b"BLENDER")
    out = tmp_path / "job.yaml"
    monkeypatch.setattr(builtins, "__import__", no_yaml)
    farm_job.write_job(out, blend, "1-10", 4, validate=False)
    monkeypatch.undo()
    assert out.read_text().startswith("{")
    proc = _openjd("check", out)
    assert proc.returncode == 0, proc.stdout + proc.stderr
