"""Which mocap the tests read: the full shared set, else the repository's
embedded sample (data/sample, the same layout with fewer, smaller takes).
Used by conftest's mocap_dir fixture and by fixture modules that need the
folder outside a fixture argument."""
from __future__ import annotations

from pathlib import Path

import pytest

import motionpatch


class MocapDir(type(Path())):
    """A mocap folder: joining a take's relative path `x.bvh` gives the file
    the folder holds, `x.bvh.gz` when only that exists (motionpatch.take_path)."""

    def __truediv__(self, key):
        return type(self)(motionpatch.take_path(self, key))


class SampleDir(MocapDir):
    """The embedded sample standing in for the full set: joining a name the
    sample does not have skips the test (instead of failing on a missing file)."""

    def __truediv__(self, key):
        child = super().__truediv__(key)
        if not child.exists():
            pytest.skip(f"not in the embedded sample: {child.relative_to(motionpatch.sample_mocap_dir())}")
        return child


def mocap_source() -> tuple[Path, str] | None:
    """(folder, "full" | "sample"), or None when neither exists."""
    try:
        return motionpatch.mocap_dir_or_sample()
    except motionpatch.MotionPatchError:
        return None


def mocap_root() -> Path:
    """The full set (as a MocapDir), else the sample (as a SampleDir); skips
    the test when neither exists."""
    found = mocap_source()
    if found is None:
        pytest.skip("no mocap: neither the full set nor the embedded sample was found")
    folder, kind = found
    return MocapDir(folder) if kind == "full" else SampleDir(folder)
