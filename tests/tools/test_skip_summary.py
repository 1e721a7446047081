"""The test pass's summary counts skipped tests by reason and names the mocap
used (tests/conftest.py hooks), run on a throwaway test file."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

TESTS = Path(__file__).resolve().parents[1]  # tests/, where conftest.py is


def test_summary_counts_skips_by_reason(tmp_path):
    (tmp_path / "test_some.py").write_text(
        "import pytest\n"
        "@pytest.mark.parametrize('i', range(3))\n"
        "def test_a(i):\n    pytest.skip('reason A')\n"
        "def test_b():\n    pytest.skip('reason B')\n"
        "def test_c():\n    pass\n")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(TESTS), os.environ.get("PYTHONPATH", "")]))
    r = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-p", "conftest",
                        "--rootdir", str(tmp_path), str(tmp_path / "test_some.py")],
                       capture_output=True, text=True, timeout=300, env=env, cwd=tmp_path)
    assert r.returncode == 0, r.stdout + r.stderr
    lines = [ln.strip() for ln in r.stdout.splitlines()]
    assert any(ln.startswith("=") and "4 skipped; mocap:" in ln for ln in lines), r.stdout
    assert "3  reason A" in lines and "1  reason B" in lines, r.stdout
