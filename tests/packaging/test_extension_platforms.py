"""The other platforms, as far as this machine can check them: the
cibuildwheel configuration parses and lists exactly the intended builds
(cp311 + cp313 for Linux x86-64/aarch64, macOS arm64, Windows x64); the
workflow's packing step (scripts/build_extension.py --wheel ...) makes one
extension zip per platform from a fake wheel pair of each platform; wheels of
two platforms are refused."""
from __future__ import annotations

import base64
import hashlib
import os
import shutil
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
VERSION = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["version"]
#: Blender platform -> (cibuildwheel --platform, identifiers, the wheel's platform tag)
PLATFORMS = {
    "linux-x64": ("linux", {"cp311-manylinux_x86_64", "cp313-manylinux_x86_64"}, "manylinux_2_28_x86_64"),
    "linux-arm64": ("linux", {"cp311-manylinux_aarch64", "cp313-manylinux_aarch64"}, "manylinux_2_28_aarch64"),
    "macos-arm64": ("macos", {"cp311-macosx_arm64", "cp313-macosx_arm64"}, "macosx_11_0_arm64"),
    "windows-x64": ("windows", {"cp311-win_amd64", "cp313-win_amd64"}, "win_amd64"),
}


@pytest.mark.parametrize("cibw_platform", ["linux", "macos", "windows"])
def test_cibuildwheel_lists_the_intended_builds(cibw_platform):
    if shutil.which("cibuildwheel") is None and subprocess.run(
            [sys.executable, "-c", "import cibuildwheel"], capture_output=True).returncode != 0:
        pytest.skip("cibuildwheel is not installed (scripts/install installs it)")
    env = {k: v for k, v in os.environ.items() if not k.startswith("CIBW_")}
    r = subprocess.run([sys.executable, "-m", "cibuildwheel", "--print-build-identifiers", "--platform", cibw_platform,
                        str(REPO)], capture_output=True, text=True, env=env, timeout=300, cwd=REPO)
    assert r.returncode == 0, r.stdout + r.stderr
    expected = set().union(*(ids for p, ids, _ in PLATFORMS.values() if p == cibw_platform))
    assert set(r.stdout.split()) == expected


def test_workflow_builds_and_packs_every_platform():
    yaml = pytest.importorskip("yaml")
    flow = yaml.safe_load((REPO / ".github" / "workflows" / "wheels.yml").read_text())
    built = {m["platform"] for m in flow["jobs"]["wheels"]["strategy"]["matrix"]["include"]}
    packed = set(flow["jobs"]["extension"]["strategy"]["matrix"]["platform"])
    assert built == packed == set(PLATFORMS)
    steps = " ".join(s.get("run", "") for s in flow["jobs"]["extension"]["steps"])
    assert "scripts/build_extension.py" in steps and "scripts/validate_extension.py" in steps


def fake_wheel(folder: Path, python: str, platform_tag: str) -> Path:
    """A minimal valid wheel named as cibuildwheel names ours."""
    name = f"motionpatch-{VERSION}-{python}-{python}-{platform_tag}.whl"
    dist = f"motionpatch-{VERSION}.dist-info"
    files = {"motionpatch/__init__.py": f"# fake {python} {platform_tag}\n".encode(),
             f"{dist}/METADATA": f"Metadata-Version: 2.1\nName: motionpatch\nVersion: {VERSION}\n".encode(),
             f"{dist}/WHEEL": f"Wheel-Version: 1.0\nRoot-Is-Purelib: false\nTag: {python}-{python}-{platform_tag}\n".encode()}
    record = [f"{n},sha256={base64.urlsafe_b64encode(hashlib.sha256(d).digest()).rstrip(b'=').decode()},{len(d)}"
              for n, d in files.items()] + [f"{dist}/RECORD,,"]
    files[f"{dist}/RECORD"] = ("\n".join(record) + "\n").encode()
    path = folder / name
    with zipfile.ZipFile(path, "w") as z:
        for n, d in files.items():
            z.writestr(n, d)
    return path


def _pack(wheels, out: Path):
    cmd = [sys.executable, str(REPO / "scripts" / "build_extension.py"), "--out", str(out)]
    for w in wheels:
        cmd += ["--wheel", str(w)]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=300)


@pytest.mark.parametrize("platform", sorted(PLATFORMS))
def test_packing_step_makes_one_zip_per_platform(platform, tmp_path):
    tag = PLATFORMS[platform][2]
    wheels = [fake_wheel(tmp_path, py, tag) for py in ("cp311", "cp313")]
    r = _pack(wheels, tmp_path / "dist")
    assert r.returncode == 0, r.stdout + r.stderr
    (ext,) = (tmp_path / "dist").glob("*.zip")
    assert ext.name == f"motion_patches-{VERSION}-{platform}.zip"
    with zipfile.ZipFile(ext) as z:
        manifest = tomllib.loads(z.read("blender_manifest.toml").decode())
        names = z.namelist()
    assert manifest["platforms"] == [platform]
    assert sorted(manifest["wheels"]) == sorted(f"./wheels/{w.name}" for w in wheels)
    assert all(f"wheels/{w.name}" in names for w in wheels)


def test_wheels_of_two_platforms_are_refused(tmp_path):
    wheels = [fake_wheel(tmp_path, "cp311", "manylinux_2_28_x86_64"), fake_wheel(tmp_path, "cp313", "win_amd64")]
    r = _pack(wheels, tmp_path / "dist")
    assert r.returncode != 0 and "one extension zip per platform" in r.stderr
    assert not (tmp_path / "dist").exists() or not list((tmp_path / "dist").iterdir())
