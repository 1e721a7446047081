#!/usr/bin/env python3
"""Build the Blender extension zip (4.2+) and the legacy add-on zip.

    python scripts/build_extension.py [--out dist] [--wheel WHEEL ... | --package-dir DIR] [--legacy]

The extension holds blender_addon/ at the zip root, blender_manifest.toml
with the version, platform and wheels stamped in, and the motionpatch
wheels under wheels/ (one per Python, e.g. cp311 for Blender 4.2-5.0 and
cp313 for 5.1+: Blender installs the one matching its Python and
platform). One zip per platform. The wheel is built by scripts/build-wheel
(on Linux: zig for glibc 2.28, checked by auditwheel as manylinux_2_28, in
a temporary build folder: never the shared build/), or taken from --wheel
(repeatable, all for one platform: e.g. scripts/install's build/dist/ wheel
or cibuildwheel's), or packed from an already built package folder
(--package-dir, e.g. build-dev/<name>/pkg/motionpatch: no compile, a plain
linux_x86_64 tag, for quick iterations only). A wheel's record of the
checkout it was built from (motionpatch/_source_root.txt) is dropped: it
means nothing on another machine. The version comes from one place,
pyproject.toml.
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

#: wheel platform tag (regular expression) -> Blender extension platform
PLATFORMS = {r"(many)?linux(_\d+_\d+)?_x86_64": "linux-x64", r"(many)?linux(_\d+_\d+)?_aarch64": "linux-arm64",
             r"macosx_\d+_\d+_arm64": "macos-arm64", r"macosx_\d+_\d+_x86_64": "macos-x64",
             r"win_amd64": "windows-x64", r"win_arm64": "windows-arm64"}
#: a wheel's pointer to the checkout it was built from (mocap_paths.py)
SOURCE_ROOT_FILE = "motionpatch/_source_root.txt"


def project_version() -> str:
    return tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["version"]


def addon_files():
    for p in sorted(ADDON.rglob("*")):
        if p.is_file() and "__pycache__" not in p.parts and p.suffix in (".py", ".toml"):
            yield p


def stamp_init(text: str, version: str) -> str:
    triple = ", ".join(version.split(".")[:3])
    return re.sub(r'"version": \([^)]*\)', f'"version": ({triple})', text, count=1)


def stamp_manifest(text: str, version: str, platform: str | None, wheels=None) -> str:
    text = re.sub(r'^version = ".*"$', f'version = "{version}"', text, count=1, flags=re.M)
    extra = ""
    if platform:
        extra += f'platforms = ["{platform}"]\n'
    if wheels:
        extra += "wheels = [" + ", ".join(f'"./wheels/{w}"' for w in wheels) + "]\n"
    # top-level keys must precede the first [table]
    head, sep, tail = text.partition("\n[")
    return head.rstrip("\n") + "\n" + extra + (sep + tail if sep else "")


def build_wheel(tmp: Path) -> Path:
    """The release wheel for this machine's platform and Python, by the one recipe."""
    out = tmp / "wheel"
    cmd = [str(REPO / "scripts" / "build-wheel"), str(tmp / "build"), str(out), str(tmp / "build.log"),
           "-Ccmake.define.MP_RECORD_SOURCE_ROOT=OFF"]
    print("+", " ".join(cmd), flush=True)
    subprocess.run(cmd, check=True, env={**os.environ, "PYTHON": sys.executable})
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
        for pattern, platform in PLATFORMS.items():
            if re.fullmatch(pattern, t):
                return platform
    raise SystemExit(f"{wheel.name}: no Blender platform for wheel tag {tag}")


def portable_wheel(wheel: Path, tmp: Path) -> Path:
    """`wheel` rewritten without SOURCE_ROOT_FILE (and its RECORD line), every
    member a regular 0644 file (auditwheel keeps the module's 0755)."""
    with zipfile.ZipFile(wheel) as z:
        members = [(i.filename, z.read(i)) for i in z.infolist() if i.filename != SOURCE_ROOT_FILE]
    path = tmp / "portable" / wheel.name
    path.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        for name, data in members:
            if name.endswith(".dist-info/RECORD"):
                lines = data.decode().splitlines()
                data = "".join(f"{ln}\n" for ln in lines if not ln.startswith(SOURCE_ROOT_FILE + ",")).encode()
            z.writestr(zip_member(name), data)
    return path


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


def build(out: Path, wheels=None, package_dir: Path | None = None, legacy: bool = False) -> dict:
    """wheels: None (build one), a wheel path or a list of them (one platform)."""
    version = project_version()
    with tempfile.TemporaryDirectory(prefix="mp_ext_") as t:
        tmp = Path(t)
        if not wheels:
            wheels = [pack_wheel(package_dir, version, tmp) if package_dir else build_wheel(tmp)]
        elif isinstance(wheels, (str, os.PathLike)):
            wheels = [wheels]
        wheels = [portable_wheel(Path(w), tmp) for w in wheels]
        platforms = {wheel_platform(w) for w in wheels}
        if len(platforms) != 1:
            raise SystemExit(f"one extension zip per platform: these wheels are for {sorted(platforms)}")
        (platform,) = platforms
        entries = {}
        for f in addon_files():
            arc = f.relative_to(ADDON).as_posix()
            text = f.read_text()
            if arc == "__init__.py":
                text = stamp_init(text, version)
            elif arc == "blender_manifest.toml":
                text = stamp_manifest(text, version, platform, [w.name for w in wheels])
            entries[arc] = text.encode()
        for w in wheels:
            entries[f"wheels/{w.name}"] = w.read_bytes()
        ext = out / f"{ADDON_ID}-{version}-{platform}.zip"
        write_zip(ext, entries)
        result = {"extension": ext, "wheels": [w.name for w in wheels], "version": version, "platform": platform}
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
    g.add_argument("--wheel", type=Path, action="append", help="use this motionpatch wheel (repeatable: one per Python)")
    g.add_argument("--package-dir", type=Path, help="pack this built motionpatch folder as the wheel")
    ap.add_argument("--legacy", action="store_true", help="also write the legacy add-on zip (no wheel)")
    a = ap.parse_args(argv)
    r = build(a.out, a.wheel, a.package_dir, a.legacy)
    for k, v in r.items():
        print(f"{k}: {v}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
