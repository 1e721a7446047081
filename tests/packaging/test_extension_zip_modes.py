"""scripts/build_extension.py writes zips (and the wheel inside) whose files
have normal permissions: rw-r--r-- on disk and for every member."""
from __future__ import annotations

import io
import stat
import sys
import zipfile
from pathlib import Path

import motionpatch

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "scripts"))
import build_extension  # noqa: E402


def member_modes(z: zipfile.ZipFile) -> dict[str, int]:
    return {i.filename: (i.external_attr >> 16) for i in z.infolist()}


def test_zips_and_members_are_0644(tmp_path):
    pkg = Path(motionpatch.__file__).parent  # the dev build's folder or the installed package
    result = build_extension.build(tmp_path, package_dir=pkg, legacy=True)
    for key in ("extension", "legacy"):
        path = result[key]
        assert stat.S_IMODE(path.stat().st_mode) == 0o644, (path, oct(path.stat().st_mode))
        with zipfile.ZipFile(path) as z:
            modes = member_modes(z)
            assert modes and all(m == 0o100644 for m in modes.values()), \
                {n: oct(m) for n, m in modes.items() if m != 0o100644}
            if key == "extension":
                (wheel,) = [n for n in z.namelist() if n.endswith(".whl")]
                with zipfile.ZipFile(io.BytesIO(z.read(wheel))) as w:
                    inner = member_modes(w)
                    assert all(m == 0o100644 for m in inner.values()), inner
