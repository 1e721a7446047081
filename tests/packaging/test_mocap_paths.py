"""Where mocap is found (python/motionpatch/mocap_paths.py): the environment
variable, else ../shared/mocap beside the repository, else the embedded
sample; never the current directory. And what the main job does with no
mocap at all: stop before building, saying what to do."""
from __future__ import annotations

import importlib.util
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
PATHS_FILE = REPO / "python" / "motionpatch" / "mocap_paths.py"


def load_paths(path: Path):
    spec = importlib.util.spec_from_file_location(f"mocap_paths_{abs(hash(str(path)))}", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def fake_repository(root: Path, sample: bool = True) -> Path:
    """A checkout holding only what the path rules and scripts/shot.py --check-data read."""
    repo = root / "repo"
    (repo / "python" / "motionpatch").mkdir(parents=True)
    (repo / "scripts").mkdir()
    (repo / "pyproject.toml").write_text("[project]\nname = 'motionpatch'\n")
    shutil.copy(PATHS_FILE, repo / "python" / "motionpatch" / "mocap_paths.py")
    for script in ("shot.py", "run_main", "install"):
        shutil.copy(REPO / "scripts" / script, repo / "scripts" / script)
    if sample:
        (repo / "data" / "sample" / "bandai_namco").mkdir(parents=True)
    return repo


@pytest.fixture
def no_env(monkeypatch):
    monkeypatch.delenv("MOTIONPATCH_MOCAP", raising=False)


def test_shared_folder_is_beside_the_repository_not_the_cwd(tmp_path, monkeypatch, no_env):
    repo = fake_repository(tmp_path / "a")
    elsewhere = tmp_path / "b" / "work"
    (tmp_path / "b" / "shared" / "mocap").mkdir(parents=True)  # what the old cwd rule found
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    paths = load_paths(repo / "python" / "motionpatch" / "mocap_paths.py")
    assert paths.repository_root() == repo
    assert paths.shared_mocap_dir() == repo.parent / "shared" / "mocap"
    assert paths.choose_mocap() == (repo / "data" / "sample", "sample")
    (repo.parent / "shared" / "mocap").mkdir(parents=True)
    assert paths.choose_mocap() == (repo.parent / "shared" / "mocap", "full")


def test_environment_variable_wins(tmp_path, monkeypatch):
    repo = fake_repository(tmp_path)
    (repo.parent / "shared" / "mocap").mkdir(parents=True)
    paths = load_paths(repo / "python" / "motionpatch" / "mocap_paths.py")
    monkeypatch.setenv("MOTIONPATCH_MOCAP", str(tmp_path / "mine"))
    assert paths.shared_mocap_dir() == tmp_path / "mine"
    assert paths.choose_mocap() == (repo / "data" / "sample", "sample")  # set but missing: not the other folder
    (tmp_path / "mine").mkdir()
    assert paths.choose_mocap() == (tmp_path / "mine", "full")


def test_installed_package_uses_the_recorded_checkout(tmp_path, no_env):
    repo = fake_repository(tmp_path / "src")
    site = tmp_path / "site-packages" / "motionpatch"
    site.mkdir(parents=True)
    shutil.copy(PATHS_FILE, site / "mocap_paths.py")
    paths = load_paths(site / "mocap_paths.py")
    assert paths.repository_root() is None and paths.shared_mocap_dir() is None and paths.choose_mocap() is None
    (site / "_source_root.txt").write_text(f"{repo}\n")
    assert paths.repository_root() == repo
    assert paths.choose_mocap() == (repo / "data" / "sample", "sample")
    shutil.rmtree(repo)  # the checkout is gone: nothing is guessed
    assert paths.repository_root() is None and paths.choose_mocap() is None
    message = paths.missing_mocap_message()
    assert "MOTIONPATCH_MOCAP" in message and "scripts/get_mocap" in message


def test_package_api_agrees_with_the_rules(no_env):
    import motionpatch
    root = load_paths(PATHS_FILE).repository_root()
    assert root == REPO
    assert motionpatch.shared_mocap_dir() == REPO.parent / "shared" / "mocap"
    assert motionpatch.sample_mocap_dir() == REPO / "data" / "sample"
    folder, kind = motionpatch.mocap_dir_or_sample()
    assert (folder, kind) == ((REPO.parent / "shared" / "mocap", "full") if kind == "full"
                              else (REPO / "data" / "sample", "sample"))


def test_check_data_names_the_sample_when_the_full_set_is_missing(tmp_path, no_env):
    repo = fake_repository(tmp_path)
    r = subprocess.run([sys.executable, str(repo / "scripts" / "shot.py"), "--check-data"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert f"embedded sample at {repo / 'data' / 'sample'}" in r.stdout
    assert "MOTIONPATCH_MOCAP" in r.stdout and "scripts/get_mocap" in r.stdout


def test_run_main_without_mocap_stops_before_building(tmp_path, no_env):
    repo = fake_repository(tmp_path, sample=False)
    env = dict(os.environ, PATH=os.environ["PATH"])
    t0 = time.perf_counter()
    r = subprocess.run(["bash", str(repo / "scripts" / "run_main")], capture_output=True, text=True,
                       timeout=120, env=env, cwd=tmp_path)
    assert r.returncode == 2, (r.stdout, r.stderr)
    assert "no motion capture found" in r.stderr
    assert str(repo.parent / "shared" / "mocap") in r.stderr and str(repo / "data" / "sample") in r.stderr
    assert "MOTIONPATCH_MOCAP" in r.stderr and "scripts/get_mocap" in r.stderr
    assert "install:" not in r.stdout + r.stderr  # nothing was installed or built
    assert not (repo / "build").exists() and not (repo / "out").exists()
    assert time.perf_counter() - t0 < 60
