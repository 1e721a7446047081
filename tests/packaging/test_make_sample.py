"""scripts/make_sample.py: the embedded sample is what the script makes from
the full set (bit for bit), and a sample over the limit is refused before
anything is written."""
from __future__ import annotations

import gzip
import importlib.util
import shutil
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
SAMPLE = REPO / "data" / "sample"


def make_sample():
    spec = importlib.util.spec_from_file_location("make_sample", REPO / "scripts" / "make_sample.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def tree(folder: Path) -> dict:
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.mark.full_mocap
def test_make_sample_remakes_the_embedded_sample(tmp_path, mocap_dir):
    out = tmp_path / "sample"
    shutil.copytree(SAMPLE, out, ignore=shutil.ignore_patterns("*.bvh", "*.bvh.gz", "SHA256SUMS"))
    assert make_sample().main(["--mocap", str(mocap_dir), "--out", str(out)]) == 0
    assert tree(out) == tree(SAMPLE)


@pytest.mark.full_mocap
def test_a_sample_over_the_limit_writes_nothing(tmp_path, mocap_dir, capsys):
    module = make_sample()
    out = tmp_path / "sample"  # licences and README only: a written take would show
    shutil.copytree(SAMPLE, out, ignore=shutil.ignore_patterns("*.bvh", "*.bvh.gz", "SHA256SUMS"))
    before = tree(out)
    module.LIMIT_BYTES = 9_000_000  # below the sample's own size (9.7 MB)
    assert module.main(["--mocap", str(mocap_dir), "--out", str(out)]) == 1
    assert "over the 9 MB limit; nothing written" in capsys.readouterr().err
    assert tree(out) == before


def test_style_takes_are_stored_gzip_compressed_and_read_back(tmp_path):
    """reduced_bvh then gzip (as --styles stores a take) gives the reduced
    text back through motionpatch's reader of .bvh.gz."""
    mp = pytest.importorskip("motionpatch")
    module = make_sample()
    src = SAMPLE / "bandai_namco" / "dataset-2" / "walk" / "dataset-2_walk_normal_001.bvh"
    text = module.reduced_bvh(src.read_text(), 0, None, 1, src.name)
    assert text == src.read_text()  # the sample's takes are already reduced: reducing again changes nothing
    packed = tmp_path / (src.name + ".gz")
    packed.write_bytes(gzip.compress(text.encode(), compresslevel=9, mtime=0))
    a, b = mp.load_bvh(src), mp.load_bvh(packed)
    assert (a.local_rotations == b.local_rotations).all() and (a.local_translations == b.local_translations).all()
