"""Whole-file reads refuse a file over the size limit (4 GiB, docs/limits.md)
from its size alone, before allocating: a sparse file one byte over the limit
(no disk used) is read through the API in a child process whose address
space is capped below the limit, so a reader that allocated the file's size
first fails with a memory error instead of the limit's message."""
from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest

LIMIT = 4 << 30  # limits::kMaxFileBytes

CHILD = textwrap.dedent("""
    import resource, sys
    import motionpatch
    cap = 3 << 30  # below the 4 GiB a size-first reader would allocate
    resource.setrlimit(resource.RLIMIT_AS, (cap, cap))
    try:
        {call}
    except motionpatch.MotionPatchError as e:
        print("MotionPatchError:", e)
    except BaseException as e:
        print(type(e).__name__ + ":", e)
""")


@pytest.mark.parametrize("call", [
    "motionpatch.load_bvh(sys.argv[1])",
    "motionpatch.load_bvh([sys.argv[1], sys.argv[1]])",
    "motionpatch.guess_units(sys.argv[1])",
    "motionpatch.load_library(sys.argv[1])",
])
def test_file_over_the_limit_is_refused_before_allocating(tmp_path, call):
    huge = tmp_path / "huge.bvh"
    with open(huge, "wb") as f:
        f.truncate(LIMIT + 1)  # sparse: takes no disk
    done = subprocess.run([sys.executable, "-c", CHILD.format(call=call), str(huge)],
                          capture_output=True, text=True, timeout=120)
    out = done.stdout.strip()
    assert out.startswith("MotionPatchError:"), (out, done.stderr[-2000:])
    assert f"{huge}: the file is {LIMIT + 1} bytes" in out, out
    assert f"more than the limit of {LIMIT} bytes" in out, out
    assert "split the take" in out, out
