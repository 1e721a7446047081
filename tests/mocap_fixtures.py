"""Which mocap the tests read: the full shared set, else the repository's
embedded sample (data/sample, the same layout with fewer, smaller takes).
Used by conftest's mocap_dir fixture and by fixture modules that need the
folder outside a fixture argument."""
from __future__ import annotations

from pathlib import Path

import pytest

import motionpatch


class SampleDir(type(Path())):
    """The embedded sample standing in for the full set: joining a name the
    sample does not have skips the test (instead of failing on a missing file)."""

    def __truediv__(self, key):
        child = super().__truediv__(key)
        if not child.exists():
            pytest.skip(f"not in the embedded sample: {child.relative_to(motionpatch.sample_mocap_dir())}")
        return SampleDir(child)


def mocap_source() -> tuple[Path, str] | None:
    """(folder, "full" | "sample"), or None when neither exists."""
    try:
        return motionpatch.mocap_dir_or_sample()
    except motionpatch.MotionPatchError:
        return None


def mocap_root() -> Path:
    """The full set, else the sample (as a SampleDir); skips the test when neither exists."""
    found = mocap_source()
    if found is None:
        pytest.skip("no mocap: neither the full set nor the embedded sample was found")
    folder, kind = found
    return folder if kind == "full" else SampleDir(folder)
