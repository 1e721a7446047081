"""Whole writes (motionpatch.files, common/file_io): every writer leaves the
old or the complete new output, never half of it; symlinks written through,
permissions kept, clear errors naming the target; kill -9 at random points of
each writer (in a bounded loop) leaves old-or-new and, after the next write,
no temporaries."""
from __future__ import annotations

import json
import os
import random
import signal
import stat
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

import motionpatch as mp
from motionpatch import files
from motionpatch.crowd import CrowdResult
from motionpatch.crowd_export import save_npz, write_textures
from motionpatch.exr_image import read_exr

Error = mp.MotionPatchError
DATA = Path(__file__).resolve().parents[1] / "data"


def fake_result(marker: int, characters: int = 3, frames: int = 40, joints: int = 10) -> CrowdResult:
    """A crowd result whose every number is `marker`: a mix of two runs is visible."""
    rot = np.full((characters, frames, joints, 4), marker, np.float32)
    roots = np.full((characters, frames, 3), marker, np.float32)
    return CrowdResult(rot, roots, 30.0, [f"j{k}" for k in range(joints)], np.arange(-1, joints - 1, dtype=np.int32),
                       np.zeros((joints, 3), np.float32), {"characters": characters, "marker": marker},
                       start_frame=marker, frames=frames)


def temporaries(folder: Path) -> list:
    return sorted(p.name for p in folder.iterdir() if ".tmp-" in p.name)


# ---- errors, symlinks, permissions ---------------------------------------------------------------

@pytest.mark.parametrize("write", [
    lambda p: save_npz(fake_result(1), p),
    lambda p: files.write_text(p, "x"),
    lambda p: mp.Library.from_bytes(Path(DATA / "library_v1.mpl").read_bytes(), "v1").save(str(p)),
    lambda p: mp.load_bvh(str(DATA / "good_two_joints.bvh")).write_bvh(str(p)),
], ids=["npz", "text", "library", "bvh"])
def test_missing_folder_and_folder_target_are_clear_errors(tmp_path, write):
    with pytest.raises(Error, match=r"missing/out: cannot write: folder .* does not exist") as e:
        write(tmp_path / "missing" / "out")
    assert ".tmp-" not in str(e.value)  # names the target, not a temporary
    (tmp_path / "dir").mkdir()
    with pytest.raises(Error, match=r"dir: cannot write: it is a folder"):
        write(tmp_path / "dir")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["dir"] and not any((tmp_path / "dir").iterdir())


def test_npz_over_a_symlink_is_written_through_and_keeps_permissions(tmp_path):
    real = tmp_path / "store" / "crowd.npz"
    real.parent.mkdir()
    save_npz(fake_result(1), real)
    os.chmod(real, 0o600)
    link = tmp_path / "crowd.npz"
    link.symlink_to(Path("store") / "crowd.npz")
    save_npz(fake_result(2), link)
    assert link.is_symlink() and os.readlink(link) == str(Path("store") / "crowd.npz")
    assert np.load(real)["rotations"][0, 0, 0, 0] == 2
    assert stat.S_IMODE(real.stat().st_mode) == 0o600
    assert temporaries(tmp_path) == [] and temporaries(real.parent) == []


def test_new_files_get_the_umask_mode(tmp_path):
    old = os.umask(0o027)
    try:
        files.write_text(tmp_path / "a.json", "{}")
        with files.temp_file(tmp_path / "b.npz", ".npz") as tmp:
            np.savez(tmp, a=np.zeros(2))
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "a.json").stat().st_mode) == 0o640
    assert stat.S_IMODE((tmp_path / "b.npz").stat().st_mode) == 0o640


def test_a_failing_writer_leaves_the_target_and_no_temporary(tmp_path):
    target = tmp_path / "out.npz"
    target.write_bytes(b"old")
    with pytest.raises(ZeroDivisionError):
        with files.temp_file(target, ".npz") as tmp:
            Path(tmp).write_bytes(b"half")
            1 / 0
    with pytest.raises(Error, match="out.npz: write failed"):
        with files.temp_file(target, ".npz") as tmp:
            raise OSError(28, "No space left on device")
    assert target.read_bytes() == b"old" and temporaries(tmp_path) == []


def test_texture_folder_is_one_unit(tmp_path):
    folder = tmp_path / "tex"
    write_textures(fake_result(1), folder)
    write_textures(fake_result(2, characters=2, frames=7), folder)
    sidecar = json.loads((folder / "crowd.json").read_text())
    rot, _ = read_exr(folder / "rotations.exr")
    pos, _ = read_exr(folder / "positions.exr")
    assert sidecar["start_frame"] == 2 and rot.shape[:2] == (7, 20) and pos.shape[:2] == (7, 2)
    assert np.all(rot == 2) and np.all(pos == 2)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["tex"]
    # a folder holding other files is refused and left alone
    (folder / "notes.txt").write_text("mine")
    with pytest.raises(Error, match="tex: the texture folder is replaced as a whole but also holds notes.txt"):
        write_textures(fake_result(3), folder)
    assert (folder / "notes.txt").read_text() == "mine" and json.loads((folder / "crowd.json").read_text())["start_frame"] == 2
    (tmp_path / "file").write_text("x")
    with pytest.raises(Error, match="file: cannot write the output folder: a file of that name exists"):
        write_textures(fake_result(3), tmp_path / "file")


def test_simulate_checks_outputs_before_simulating(tmp_path, capsys):
    from motionpatch.cli import main
    from crowd_fixtures import synthetic_library
    synthetic_library().save(str(tmp_path / "lib.mpl"))
    (tmp_path / "layout.json").write_text(json.dumps({"rows": ["...."] * 3}))
    argv = ["simulate", "--library", str(tmp_path / "lib.mpl"), "--layout", str(tmp_path / "layout.json")]
    assert main(argv + ["--out", str(tmp_path / "no" / "c.npz")]) == 1
    err = capsys.readouterr().err
    assert err.startswith("motionpatch: error: ") and "c.npz: cannot write: folder" in err and "Traceback" not in err
    assert main(argv + ["--out", str(tmp_path)]) == 1
    assert "it is a folder" in capsys.readouterr().err


# ---- kill -9 at random points of each writer ------------------------------------------------------

# A writer process imports everything once and then, per round, forks a
# child that writes its output over and over, version 1, 2, 3, ... (every
# number in it = the version) and prints "ready <pid>" after the first complete
# write. The test kills the child with SIGKILL at a random moment, then asks
# the server to reap it (a zombie's pid still counts as running).
WRITERS = {
    "npz": """
        from motionpatch.crowd_export import save_npz
        def write(v): save_npz(fake_result(v, characters=20, frames=300), target)
    """,
    "exr": """
        from motionpatch.crowd_export import write_textures
        def write(v): write_textures(fake_result(v, characters=20, frames=300), target)
    """,
    "library": """
        import json
        lib = mp.Library.from_bytes(open(DATA + "/library_v1.mpl", "rb").read(), "v1")
        def write(v):
            lib.build_info = json.dumps({"marker": v, "pad": "x" * 2000000})
            lib.save(target)
    """,
    "bvh": """
        db = mp.load_bvh(BVH)
        def write(v): db.write_bvh(target)
    """,
    "json": """
        import json
        from motionpatch import files
        pad = "x" * 4000000
        def write(v): files.write_text(target, json.dumps({"marker": v, "pad": pad}))
    """,
}

SERVER = """
import os, sys
sys.path.insert(0, {tests!r})
import motionpatch as mp
from test_common_files import fake_result
DATA, BVH, target = {data!r}, {bvh!r}, {target!r}
{writer}
for command in sys.stdin:
    if command.strip() == "go":
        pid = os.fork()
        if pid == 0:
            v = 1
            write(v)
            print("ready", os.getpid(), flush=True)
            while True:
                v += 1
                write(v)
    else:
        os.waitpid(int(command), 0)
        print("reaped", flush=True)
"""


def big_bvh() -> Path:
    """A real take when the shared mocap is there (a write that takes a while), else a small file."""
    root = os.environ.get("MOTIONPATCH_MOCAP")
    take = Path(root or "/nonexistent") / "bandai_namco" / "dataset-1" / "dataset-1_walk_normal_002.bvh"
    return take if take.is_file() else DATA / "good_two_joints.bvh"


def check_complete(kind: str, target: Path) -> None:
    """The output is one whole version (every part from the same run)."""
    if kind == "npz":
        z = np.load(target)
        v = float(z["start_frame"])
        assert np.all(z["rotations"] == v) and np.all(z["root_positions"] == v)
        assert json.loads(str(z["stats"]))["marker"] == v
    elif kind == "exr":
        sidecar = json.loads((target / "crowd.json").read_text())
        rot, _ = read_exr(target / "rotations.exr")
        pos, _ = read_exr(target / "positions.exr")
        v = sidecar["start_frame"]
        assert np.all(rot == v) and np.all(pos == v), (v, rot.flat[0], pos.flat[0])
        assert sorted(p.name for p in target.iterdir()) == ["crowd.json", "positions.exr", "rotations.exr"]
    elif kind == "library":
        assert json.loads(mp.load_library(str(target)).build_info)["marker"] >= 1
    elif kind == "bvh":
        assert mp.load_bvh(str(target)).frame_count == mp.load_bvh(str(big_bvh())).frame_count
    else:
        doc = json.loads(target.read_text())
        assert doc["marker"] >= 1 and doc["pad"] == "x" * (4000000 if doc["marker"] != 99 else 10)


def rewrite(kind: str, target: Path) -> None:
    """One more successful write in this process (it removes the killed child's temporaries)."""
    if kind == "npz":
        save_npz(fake_result(99, characters=2, frames=3), target)
    elif kind == "exr":
        write_textures(fake_result(99, characters=2, frames=3), target)
    elif kind == "library":
        lib = mp.Library.from_bytes((DATA / "library_v1.mpl").read_bytes(), "v1")
        lib.build_info = json.dumps({"marker": 99})
        lib.save(str(target))
    elif kind == "bvh":
        mp.load_bvh(str(big_bvh())).write_bvh(str(target))
    else:
        files.write_text(target, json.dumps({"marker": 99, "pad": "x" * 10}))


@pytest.mark.parametrize("kind", sorted(WRITERS))
def test_kill_9_leaves_old_or_new_and_no_temporaries(tmp_path, kind):
    target = tmp_path / ("out" if kind == "exr" else f"out.{kind}")
    script = SERVER.format(tests=str(Path(__file__).parent), data=str(DATA), bvh=str(big_bvh()), target=str(target),
                           writer=textwrap.dedent(WRITERS[kind]))
    rng = random.Random(kind)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path), "OPENBLAS_NUM_THREADS": "1"}
    leftovers = 0
    with subprocess.Popen([sys.executable, "-c", script], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                          stderr=subprocess.PIPE, env=env, text=True) as server:
        try:
            for _ in range(8):
                server.stdin.write("go\n")
                server.stdin.flush()
                line = server.stdout.readline().split()
                assert line[:1] == ["ready"], server.stderr.read()
                time.sleep(rng.uniform(0.0, 0.25))
                os.kill(int(line[1]), signal.SIGKILL)
                server.stdin.write(f"{line[1]}\n")
                server.stdin.flush()
                assert server.stdout.readline().strip() == "reaped"
                check_complete(kind, target)
                leftovers += len(temporaries(tmp_path))
                rewrite(kind, target)
                check_complete(kind, target)
                assert temporaries(tmp_path) == [], f"{kind}: temporaries left after the next write"
        finally:
            server.kill()
    print(f"{kind}: {leftovers} temporaries of killed writers were cleaned by the next write")
