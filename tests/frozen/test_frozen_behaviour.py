"""Behaviour frozen on the embedded sample: the walk-tile library, a prop
patch library (climbing box, boxed by its own suggestion) and a crowd on
each, for fixed seeds, must match the fingerprints stored in
tests/data/frozen_behaviour.json (scripts/freeze_behaviour.py). A refactor
must keep them; a change that means to alter results regenerates the file
(`python scripts/freeze_behaviour.py --write`) and says why."""
from __future__ import annotations

import importlib.util
import json
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def load_script():
    spec = importlib.util.spec_from_file_location("freeze_behaviour", ROOT / "scripts" / "freeze_behaviour.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_outputs_match_the_frozen_fingerprints(tmp_path):
    freeze = load_script()
    stored = json.loads(freeze.STORED.read_text())
    found = freeze.fingerprints(tmp_path)
    changed = [k for k in stored if found.get(k) != stored[k]]
    assert not changed, f"behaviour changed: {changed} (regenerate only if meant: scripts/freeze_behaviour.py --write)"
