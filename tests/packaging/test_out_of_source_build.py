"""Builds live out of the source tree: CMake refuses to configure in the
sources (before any compiler probe), saying where to build instead and what
the refused configure left behind; the project's own build folders are
ignored by git."""
from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
CMAKE = shutil.which("cmake")


@pytest.mark.skipif(CMAKE is None, reason="cmake is not installed")
def test_in_source_configure_is_refused(tmp_path):
    src = tmp_path / "src"
    src.mkdir()
    shutil.copy(REPO / "CMakeLists.txt", src / "CMakeLists.txt")  # the guard comes before anything it includes
    r = subprocess.run([CMAKE, "-S", str(src), "-B", str(src)], capture_output=True, text=True, timeout=120)
    assert r.returncode != 0
    text = " ".join((r.stdout + r.stderr).split())
    assert "configure out of the source tree" in text and "-B build/manual" in text, text
    assert "CMakeCache.txt and CMakeFiles/: delete both" in text, text
    assert not (src / "native").exists() and "Check for working CXX compiler" not in text


def test_the_build_folders_are_ignored_by_git():
    ignored = (REPO / ".gitignore").read_text().split()
    for folder in ("/build/", "/build-dev/"):  # scripts/install and pip; scripts/dev-build
        assert folder in ignored
    assert 'build-dir = "build/{wheel_tag}"' in (REPO / "pyproject.toml").read_text()
