"""The release wheel scripts/install builds into $MP_BUILD_ROOT/dist/ (the one
the extension zip bundles): `auditwheel show` finds it manylinux_2_28 or
older, it needs no shared library outside that policy (no libstdc++, no
OpenEXR/Imath), and, installed into a fresh folder, it imports and runs with
the system's OpenEXR/Imath libraries hidden in a mount namespace."""
from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
VERSION = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["version"]
#: the image libraries the native module linked before EXR moved to the OpenEXR wheel
HIDDEN = ("OpenEXR", "OpenEXRCore", "OpenEXRUtil", "Imath", "Iex", "IlmThread")
NEWEST_POLICY = (2, 28)

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the Linux wheel")


def built_wheel() -> Path:
    """The wheel of this checkout's version in $MP_BUILD_ROOT/dist (default
    build/dist). scripts/test sets MP_REQUIRE_WHEEL=1: there a missing wheel
    fails instead of skipping."""
    dist = Path(os.environ.get("MP_BUILD_ROOT", REPO / "build")) / "dist"
    tag = f"cp{sys.version_info.major}{sys.version_info.minor}"
    wheels = sorted(dist.glob(f"motionpatch-{VERSION}-{tag}-{tag}-*.whl"))
    if len(wheels) == 1:
        return wheels[0]
    reason = f"{dist}: {len(wheels)} motionpatch {VERSION} {tag} wheels (scripts/install builds exactly one)"
    if os.environ.get("MP_REQUIRE_WHEEL") == "1":
        pytest.fail(reason)
    pytest.skip(reason)


@pytest.fixture(scope="module")
def wheel() -> Path:
    return built_wheel()


def _auditwheel_show(wheel: Path) -> str:
    r = subprocess.run([sys.executable, "-m", "auditwheel", "show", str(wheel)], capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    return " ".join(r.stdout.split())  # auditwheel wraps its lines


def test_auditwheel_finds_manylinux_2_28_or_older(wheel):
    text = _auditwheel_show(wheel)
    m = re.search(r'consistent with the following platform tag: "manylinux_(\d+)_(\d+)_(\w+?)"', text)
    assert m, text
    assert (int(m.group(1)), int(m.group(2))) <= NEWEST_POLICY, text
    assert "manylinux_2_28" in wheel.name, wheel.name


def _policy_libraries() -> set[str]:
    """The shared libraries manylinux_2_28 lets a wheel use, from auditwheel's
    own policy file, plus the dynamic loader (auditwheel treats it apart)."""
    import auditwheel
    path = Path(auditwheel.__file__).parent / "policy" / "manylinux-policy.json"
    (policy,) = [p for p in json.loads(path.read_text()) if p["name"] == "manylinux_2_28"]
    return set(policy["lib_whitelist"]) | {"ld-linux-x86-64.so.2", "ld-linux-aarch64.so.1"}


def _needed(so: Path) -> list[str]:
    out = subprocess.run(["readelf", "-d", str(so)], capture_output=True, text=True, check=True).stdout
    return re.findall(r"\(NEEDED\)\s+Shared library: \[([^\]]+)\]", out)


def test_module_needs_only_policy_libraries(wheel, tmp_path):
    """Every DT_NEEDED of every ELF file in the wheel is on the policy's list:
    the C++ runtime is linked in, no image library is linked at all."""
    allowed = _policy_libraries()
    with zipfile.ZipFile(wheel) as z:
        elves = [n for n in z.namelist() if n.endswith(".so") or ".so." in n]
        assert any(Path(n).name.startswith("_core") for n in elves), elves
        z.extractall(tmp_path, elves)
    for name in elves:
        needed = _needed(tmp_path / name)
        assert needed, name
        outside = [lib for lib in needed if lib not in allowed]
        assert not outside, f"{name} needs {outside}, outside manylinux_2_28's {sorted(allowed)}"
        # the policy allows libstdc++, but its GLIBCXX versions would tie the
        # module to a system's C++ runtime: it is linked in
        assert not [lib for lib in needed if lib.startswith(("libstdc++", "libc++"))], needed


def _hidden_files() -> list[Path]:
    """This machine's OpenEXR/Imath shared libraries (real files behind the symlinks)."""
    out = subprocess.run(["ldconfig", "-p"], capture_output=True, text=True).stdout
    found = set()
    for line in out.splitlines():
        m = re.match(r"\s*lib(\w+?)-[\d_]+\.so[.\d]*\s.*=>\s*(\S+)", line)
        if m and m.group(1) in HIDDEN:
            found.add(Path(m.group(2)).resolve())
    return sorted(found)


RUN_WITHOUT_IMAGE_LIBRARIES = """
import ctypes, hashlib, sys
sys.path.insert(0, {tests!r})
import motionpatch as mp
assert mp.__file__.startswith({target!r}), mp.__file__
for f in {hidden!r}:
    try:
        ctypes.CDLL(f)
    except OSError:
        continue
    raise SystemExit(f"{{f}} still loads: the namespace hides nothing")
from crowd_fixtures import synthetic_library
db = mp.load_bvh({bvh!r})
lib = synthetic_library()
res = mp.Crowd(lib, mp.Layout.grid(4, 3), characters=3, seed=5).simulate(1.0)
from motionpatch.crowd_export import write_textures
write_textures(res, {tex!r})
print("POSITIONS", db.world_positions().shape)
print("DIGEST", hashlib.sha256(res.rotations.tobytes() + res.root_positions.tobytes()).hexdigest())
"""


def _digest_here() -> str:
    sys.path.insert(0, str(REPO / "tests"))
    import motionpatch as mp
    from crowd_fixtures import synthetic_library
    res = mp.Crowd(synthetic_library(), mp.Layout.grid(4, 3), characters=3, seed=5).simulate(1.0)
    return hashlib.sha256(res.rotations.tobytes() + res.root_positions.tobytes()).hexdigest()


def test_runs_with_system_image_libraries_hidden(wheel, tmp_path):
    """The wheel installed alone into a fresh folder, run in a mount namespace
    where every OpenEXR/Imath library of the system is /dev/null: import, a
    BVH, a crowd, EXR textures (the OpenEXR wheel); the crowd equals the one
    this process computes."""
    if shutil.which("unshare") is None:
        pytest.skip("no unshare(1) on this machine")
    probe = subprocess.run(["unshare", "-m", "true"], capture_output=True, text=True)
    if probe.returncode != 0:
        pytest.skip(f"unshare -m refused (needs root or user namespaces): {probe.stderr.strip()}")
    target = tmp_path / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--disable-pip-version-check", "--no-deps",
                    "--no-index", "--target", str(target), str(wheel)], check=True, timeout=300)
    hidden = [str(p) for p in _hidden_files()]
    script = RUN_WITHOUT_IMAGE_LIBRARIES.format(
        tests=str(REPO / "tests"), target=str(target), hidden=hidden, bvh=str(REPO / "tests/data/good_two_joints.bvh"),
        tex=str(tmp_path / "tex"))
    binds = "".join(f"mount --bind /dev/null {p} && " for p in hidden)
    env = {**os.environ, "PYTHONPATH": str(target)}
    r = subprocess.run(["unshare", "-m", "sh", "-c", f'{binds}exec "$0" -c "$1"', sys.executable, script],
                       capture_output=True, text=True, env=env, timeout=300, cwd=tmp_path)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    assert (tmp_path / "tex" / "rotations.exr").is_file()
    digest = re.search(r"DIGEST (\w+)", r.stdout).group(1)
    assert digest == _digest_here()
