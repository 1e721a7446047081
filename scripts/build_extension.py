#!/usr/bin/env python3
"""Build the Blender extension zip (4.2+) and the legacy add-on zip.

    python scripts/build_extension.py [--out dist] [--wheel WHEEL | --package-dir DIR] [--legacy]

The extension holds blender_addon/ at the zip root, blender_manifest.toml
with the version, platform and wheel stamped in, and the motionpatch wheel
under wheels/. The wheel is built with `pip wheel` (scikit-build-core, in a
temporary build folder: never the shared build/), or taken from --wheel, or
packed from an already built package folder (--package-dir, e.g.
build-dev/<name>/pkg/motionpatch: no compile, for tests and quick
iterations). The version comes from one place, pyproject.toml.
"""
from __future__ import annotations

import argparse
import base64
import hashlib
import os
import re
import subprocess
import sys
import sysconfig
import tempfile
import zipfile
from pathlib import Path

import tomllib

REPO = Path(__file__).resolve().parent.parent
ADDON = REPO / "blender_addon"
ADDON_ID = "motion_patches"

#: wheel platform tag -> Blender extension platform
PLATFORMS = {"linux_x86_64": "linux-x64", "manylinux_2_28_x86_64": "linux-x64", "macosx_11_0_arm64": "macos-arm64",
             "win_amd64": "windows-x64"}


def project_version() -> str:
    return tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["version"]


def addon_files():
    for p in sorted(ADDON.rglob("*")):
        if p.is_file() and "__pycache__" not in p.parts and p.suffix in (".py", ".toml"):
            yield p


def stamp_init(text: str, version: str) -> str:
    triple = ", ".join(version.split(".")[:3])
    return re.sub(r'"version": \([^)]*\)', f'"version": ({triple})', text, count=1)


def stamp_manifest(text: str, version: str, platform: str | None, wheel: str | None) -> str:
    text = re.sub(r'^version = ".*"$', f'version = "{version}"', text, count=1, flags=re.M)
    extra = ""
    if platform:
        extra += f'platforms = ["{platform}"]\n'
    if wheel:
        extra += f'wheels = ["./wheels/{wheel}"]\n'
    # top-level keys must precede the first [table]
    head, sep, tail = text.partition("\n[")
    return head.rstrip("\n") + "\n" + extra + (sep + tail if sep else "")


def build_wheel(tmp: Path) -> Path:
    out = tmp / "wheel"
    cmd = [sys.executable, "-m", "pip", "wheel", str(REPO), "--no-deps", "--no-build-isolation", "-w", str(out),
           "-C", f"build-dir={tmp / 'build'}", "-C", "cmake.define.MP_RECORD_SOURCE_ROOT=OFF"]
    print("+", " ".join(cmd), flush=True)
    subprocess.run(cmd, check=True)
    wheels = list(out.glob("motionpatch-*.whl"))
    if len(wheels) != 1:
        raise SystemExit(f"pip wheel produced {wheels}")
    return wheels[0]


#: Mode bits of every zip member and of the zips themselves (rw-r--r--):
#: ZipFile.writestr with a bare name would store 0600, and mkstemp makes 0600 files.
FILE_MODE = 0o644


def zip_member(arc: str) -> zipfile.ZipInfo:
    """A regular-file zip entry with FILE_MODE permissions and a fixed date."""
    info = zipfile.ZipInfo(arc, date_time=(2020, 1, 1, 0, 0, 0))
    info.compress_type = zipfile.ZIP_DEFLATED
    info.external_attr = (0o100000 | FILE_MODE) << 16
    return info


def _record_line(name: str, data: bytes) -> str:
    digest = base64.urlsafe_b64encode(hashlib.sha256(data).digest()).rstrip(b"=").decode()
    return f"{name},sha256={digest},{len(data)}"


def pack_wheel(package_dir: Path, version: str, tmp: Path) -> Path:
    """A wheel from an importable motionpatch folder (with its built _core)."""
    tag = f"cp{sys.version_info.major}{sys.version_info.minor}"
    plat = sysconfig.get_platform().replace("-", "_").replace(".", "_")
    name = f"motionpatch-{version}-{tag}-{tag}-{plat}.whl"
    dist = f"motionpatch-{version}.dist-info"
    path = tmp / name
    records = []
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        for f in sorted(package_dir.rglob("*")):
            if f.is_file() and "__pycache__" not in f.parts:
                arc = "motionpatch/" + f.relative_to(package_dir).as_posix()
                data = f.read_bytes()  # follows the dev build's symlinks
                z.writestr(zip_member(arc), data)
                records.append(_record_line(arc, data))
        meta = {f"{dist}/METADATA": f"Metadata-Version: 2.1\nName: motionpatch\nVersion: {version}\n"
                                    "Requires-Dist: numpy>=1.24\n",
                f"{dist}/WHEEL": f"Wheel-Version: 1.0\nGenerator: build_extension.py\nRoot-Is-Purelib: false\n"
                                 f"Tag: {tag}-{tag}-{plat}\n"}
        for arc, text in meta.items():
            z.writestr(zip_member(arc), text)
            records.append(_record_line(arc, text.encode()))
        records.append(f"{dist}/RECORD,,")
        z.writestr(zip_member(f"{dist}/RECORD"), "\n".join(records) + "\n")
    return path


def wheel_platform(wheel: Path) -> str:
    tag = wheel.stem.split("-")[-1]
    for t in tag.split("."):
        if t in PLATFORMS:
            return PLATFORMS[t]
    raise SystemExit(f"{wheel.name}: no Blender platform for wheel tag {tag}")


def write_zip(path: Path, entries: dict) -> None:
    """entries: arcname -> bytes; written to a temp file, then renamed."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".part")
    os.close(fd)
    try:
        with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
            for arc, data in entries.items():
                z.writestr(zip_member(arc), data)
        with open(tmp, "rb") as f:
            os.fsync(f.fileno())
        os.chmod(tmp, FILE_MODE)
        os.replace(tmp, path)
    except BaseException:
        os.unlink(tmp)
        raise


def build(out: Path, wheel: Path | None = None, package_dir: Path | None = None, legacy: bool = False) -> dict:
    version = project_version()
    with tempfile.TemporaryDirectory(prefix="mp_ext_") as t:
        tmp = Path(t)
        if wheel is None:
            wheel = pack_wheel(package_dir, version, tmp) if package_dir else build_wheel(tmp)
        platform = wheel_platform(wheel)
        entries = {}
        for f in addon_files():
            arc = f.relative_to(ADDON).as_posix()
            text = f.read_text()
            if arc == "__init__.py":
                text = stamp_init(text, version)
            elif arc == "blender_manifest.toml":
                text = stamp_manifest(text, version, platform, wheel.name)
            entries[arc] = text.encode()
        entries[f"wheels/{wheel.name}"] = wheel.read_bytes()
        ext = out / f"{ADDON_ID}-{version}-{platform}.zip"
        write_zip(ext, entries)
        result = {"extension": ext, "wheel": wheel.name, "version": version, "platform": platform}
        if legacy:
            leg = out / f"{ADDON_ID}-{version}-legacy.zip"
            write_zip(leg, {f"{ADDON_ID}/{a}": d for a, d in entries.items()
                            if a != "blender_manifest.toml" and not a.startswith("wheels/")})
            result["legacy"] = leg
    return result


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=REPO / "dist")
    g = ap.add_mutually_exclusive_group()
    g.add_argument("--wheel", type=Path, help="use this motionpatch wheel")
    g.add_argument("--package-dir", type=Path, help="pack this built motionpatch folder as the wheel")
    ap.add_argument("--legacy", action="store_true", help="also write the legacy add-on zip (no wheel)")
    a = ap.parse_args(argv)
    r = build(a.out, a.wheel, a.package_dir, a.legacy)
    for k, v in r.items():
        print(f"{k}: {v}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
