"""Packaging: one version everywhere; the extension zip passes Blender's own
validator, installs into a clean Blender user folder (bpy wheel) and runs on
its own bundled wheel; the legacy zip installs as a legacy add-on.

The zip bundles the release wheel scripts/install built ($MP_BUILD_ROOT/dist,
see test_wheel.py); without one (a dev build, no install) the package folder
in use is packed instead, unless MP_REQUIRE_WHEEL=1 (scripts/test). scripts/test
runs this file on every supported Blender (bpy 4.2, 4.5, 5.0)."""
from __future__ import annotations

import ast
import io
import os
import subprocess
import sys
import textwrap
import tomllib
import zipfile
from pathlib import Path

import pytest

import motionpatch

pytest.importorskip("bpy")

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "scripts"))
import build_extension  # noqa: E402
from test_wheel import built_wheel  # noqa: E402


def _bl_info(text):
    tree = ast.parse(text)
    node = next(n for n in tree.body if isinstance(n, ast.Assign) and n.targets[0].id == "bl_info")
    return ast.literal_eval(node.value)


def test_version_from_one_place():
    version = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["version"]
    manifest = tomllib.loads((REPO / "blender_addon" / "blender_manifest.toml").read_text())
    info = _bl_info((REPO / "blender_addon" / "__init__.py").read_text())
    assert manifest["version"] == version
    assert info["version"] == tuple(int(v) for v in version.split("."))
    assert motionpatch.__version__ == version


def test_minimum_blender_is_the_oldest_tested():
    """blender_manifest.toml's blender_version_min and bl_info's "blender" are
    the oldest Blender scripts/test runs (its bpy venvs, and the installed bpy)."""
    import re
    import bpy
    text = (REPO / "scripts" / "test").read_text()
    default = re.search(r"\$\{MP_BPY_VERSIONS-([0-9. ]+)\}", text)
    assert default, "scripts/test: no default MP_BPY_VERSIONS list"
    tested = [tuple(int(x) for x in v.split(".")) for v in default.group(1).split()]
    tested.append(tuple(bpy.app.version[:2]))
    oldest = min(tested)
    manifest = tomllib.loads((REPO / "blender_addon" / "blender_manifest.toml").read_text())
    assert tuple(int(x) for x in manifest["blender_version_min"].split("."))[:2] == oldest
    info = _bl_info((REPO / "blender_addon" / "__init__.py").read_text())
    assert tuple(info["blender"][:2]) == oldest


def _release_wheel():
    if not sys.platform.startswith("linux"):
        return None
    try:
        return built_wheel()
    except pytest.skip.Exception:
        return None


@pytest.fixture(scope="module")
def packages(tmp_path_factory):
    out = tmp_path_factory.mktemp("dist")
    wheel = _release_wheel()
    if wheel is not None:
        return build_extension.build(out, wheels=[wheel], legacy=True)
    pkg = Path(motionpatch.__file__).resolve().parent if not Path(motionpatch.__file__).is_symlink() \
        else Path(motionpatch.__file__).parent
    return build_extension.build(out, package_dir=pkg, legacy=True)


def _blender_validate(zip_path: Path):
    return subprocess.run([sys.executable, str(REPO / "scripts" / "validate_extension.py"), str(zip_path)],
                          capture_output=True, text=True, timeout=300)


def test_extension_passes_blenders_own_validator(packages, tmp_path):
    """Blender's extension validator (the code behind `blender --command
    extension validate`, shipped in the bpy wheel) accepts the zip, and
    refuses it once the manifest is broken (so the check can fail)."""
    r = _blender_validate(packages["extension"])
    assert r.returncode == 0, r.stdout + r.stderr
    broken = tmp_path / "broken.zip"
    with zipfile.ZipFile(packages["extension"]) as src, zipfile.ZipFile(broken, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "blender_manifest.toml":
                data = data.replace(b'id = "motion_patches"', b'id = "motion patches!"')
            dst.writestr(item, data)
    r = _blender_validate(broken)
    assert r.returncode != 0 and "id" in (r.stdout + r.stderr), r.stdout + r.stderr


def test_extension_zip_layout(packages):
    with zipfile.ZipFile(packages["extension"]) as z:
        names = z.namelist()
        manifest = tomllib.loads(z.read("blender_manifest.toml").decode())
    assert "__init__.py" in names and "bake.py" in names and "operators/crowd.py" in names
    for key in ("schema_version", "id", "name", "tagline", "version", "type", "maintainer", "license",
                "blender_version_min"):
        assert key in manifest, key
    assert manifest["id"] == "motion_patches" and len(manifest["tagline"]) <= 64
    assert manifest["platforms"] == [packages["platform"]]
    (wheel,) = manifest["wheels"]
    assert wheel.lstrip("./") in names
    if _release_wheel() is not None:
        assert "manylinux_2_28" in wheel and packages["platform"] in ("linux-x64", "linux-arm64")
        with zipfile.ZipFile(packages["extension"]) as z, zipfile.ZipFile(io.BytesIO(z.read(wheel[2:]))) as w:
            assert build_extension.SOURCE_ROOT_FILE not in w.namelist()  # no pointer to this checkout
    with zipfile.ZipFile(packages["legacy"]) as z:
        assert "motion_patches/__init__.py" in z.namelist()
        assert not any(n.startswith("motion_patches/wheels/") for n in z.namelist())


def _run_clean(script, tmp_path, keep_pythonpath):
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH" or keep_pythonpath}
    env["BLENDER_USER_RESOURCES"] = str(tmp_path / "blender_user")
    code = textwrap.dedent(script) + "\nimport sys, os; sys.stdout.flush(); os._exit(0)\n"
    r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=300,
                       cwd=tmp_path)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    return r.stdout


def test_extension_installs_into_clean_user_folder(packages, tmp_path, mocap_dir):
    """No PYTHONPATH: motionpatch must come from the zip's own wheel."""
    out = _run_clean(f"""
        import bpy
        r = bpy.ops.extensions.package_install_files(filepath={str(packages['extension'])!r},
                                                     repo='user_default', enable_on_install=True)
        print("INSTALL", r)
        print("ENABLED", 'bl_ext.user_default.motion_patches' in bpy.context.preferences.addons)
        # A real Blender has no motionpatch of its own; the bpy wheel's Python
        # may (scripts/test installs one into site-packages), and Blender
        # appends the extension's site-packages after it. Put the extension's
        # copy first, as it is the only one in a real Blender.
        import os, sys
        ext_site = [d for d, _, files in os.walk({str(tmp_path / "blender_user" / "extensions")!r})
                    if os.path.basename(os.path.dirname(d)) == "site-packages" and os.path.basename(d) == "motionpatch"
                    and "__init__.py" in files]
        sys.path[:0] = [os.path.dirname(d) for d in ext_site]
        for name in [m for m in sys.modules if m == "motionpatch" or m.startswith("motionpatch.")]:
            del sys.modules[name]
        import motionpatch
        print("MODULE", motionpatch.__file__)
        r = bpy.ops.motion_patches.import_bvh(filepath={str(mocap_dir / 'cmu_3dsmax_bvh11/131_01.bvh')!r})
        print("IMPORT", r, bpy.context.scene.motion_patches.sources[0].frame_count)
        """, tmp_path, keep_pythonpath=False)
    assert "INSTALL {'FINISHED'}" in out
    assert "ENABLED True" in out
    module = next(line for line in out.splitlines() if line.startswith("MODULE"))
    assert str(tmp_path / "blender_user" / "extensions") in module
    assert "IMPORT {'FINISHED'} 994" in out


def test_legacy_addon_installs(packages, tmp_path):
    out = _run_clean(f"""
        import bpy, addon_utils
        print("INSTALL", bpy.ops.preferences.addon_install(filepath={str(packages['legacy'])!r}))
        m = addon_utils.enable("motion_patches", default_set=True)
        print("ENABLED", m is not None and hasattr(bpy.types, "MOTION_PATCHES_OT_bake_crowd"))
        addon_utils.disable("motion_patches")
        print("DISABLED", not hasattr(bpy.types, "MOTION_PATCHES_OT_bake_crowd"))
        """, tmp_path, keep_pythonpath=True)
    assert "INSTALL {'FINISHED'}" in out and "ENABLED True" in out and "DISABLED True" in out


def test_addon_goes_through_the_public_api():
    """The add-on's door is the public motionpatch API: no module but
    native.py (which reports a native module that cannot load) names
    motionpatch._core."""
    offenders = []
    for path in sorted((REPO / "blender_addon").rglob("*.py")):
        if path.name == "native.py":
            continue
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            names = []
            if isinstance(node, ast.Attribute) and node.attr == "_core":
                names.append("._core")
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("motionpatch"):
                names += [a.name for a in node.names if a.name == "_core"] + (
                    [node.module] if node.module.endswith("_core") else [])
            offenders += [f"{path.relative_to(REPO)}:{node.lineno} {n}" for n in names]
    assert not offenders, offenders
