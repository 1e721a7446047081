#!/usr/bin/env python3
"""Write tests/data/library_v1.mpl, the committed format-version-1 fixture
(tests/library/test_library_file.py checks it keeps loading). Run only when the
format is first settled; never regenerate it for a later version: add a
library_v2.mpl next to it instead."""
import sys
from pathlib import Path

root = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(root / "tests"))
from library_fixtures import make_small_library  # noqa: E402

import motionpatch  # noqa: E402

assert motionpatch.LIBRARY_FORMAT_VERSION == 1
out = root / "tests" / "data" / "library_v1.mpl"
make_small_library().save(str(out))
print(f"wrote {out.relative_to(root)} ({out.stat().st_size} bytes)")
