"""Nothing the repository holds names a folder of one machine: a user's home,
a build host's scratch or mount points (docs, scripts and code find data
relative to the checkout or through $MOTIONPATCH_MOCAP; docs/packaging.md)."""
from __future__ import annotations

import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

# Home folders (Linux, macOS, Windows), root's home, and the mount points
# build machines use for work trees. A path like /tmp/x in an example is fine.
MACHINE_PATH = re.compile(r"(?<![\w.~-])(/home/\w|/Users/\w|/root/|/work/|/mnt/\w|[A-Za-z]:\\Users\\)")


def tracked_text_files():
    names = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True).stdout
    for name in names.decode().split("\0"):
        path = ROOT / name
        if not name or not path.is_file() or path.suffix in {".bvh", ".gz", ".png", ".mpl", ".blend", ".exr"}:
            continue
        data = path.read_bytes()
        if b"\0" not in data[:4096]:
            yield name, data.decode("utf-8", errors="replace")


def machine_paths(text: str):
    return [(n, line.strip()) for n, line in enumerate(text.splitlines(), 1) if MACHINE_PATH.search(line)]


def test_the_pattern_finds_machine_paths():
    found = machine_paths("ok /tmp/x and ./work/y\nbad /work/bench/walk.mpl\nbad /home/ann/mocap\nC:\\Users\\ann\\x\n")
    assert [n for n, _ in found] == [2, 3, 4]


def test_no_tracked_file_names_a_machine_path():
    if not (ROOT / ".git").exists():
        import pytest
        pytest.skip("not a git checkout")
    bad = [f"{name}:{n}: {line}" for name, text in tracked_text_files() for n, line in machine_paths(text)
           if name != "tests/packaging/test_no_machine_paths.py"]
    assert not bad, "machine paths in the repository (use paths relative to the checkout):\n" + "\n".join(bad)
