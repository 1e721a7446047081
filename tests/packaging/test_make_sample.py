"""scripts/make_sample.py: the embedded sample is what the script makes from
the full set (bit for bit, every take gzip-compressed the same way each
time), and a sample over the limit is refused before anything is written."""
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
    module.LIMIT_BYTES = 7_000_000  # below the sample's own size (7.7 MB)
    assert module.main(["--mocap", str(mocap_dir), "--out", str(out)]) == 1
    assert "over the 7 MB limit; nothing written" in capsys.readouterr().err
    assert tree(out) == before


def test_takes_are_stored_as_deterministic_gzip_and_read_back(tmp_path):
    """A take as the sample stores it: reduced_bvh then deterministic_gzip,
    a gzip stream that Python's gzip module reads back to the text, whose
    header names no file and no time, the same bytes each time, and that
    motionpatch's .bvh.gz reader reads as the same take plain."""
    mp = pytest.importorskip("motionpatch")
    module = make_sample()
    src = SAMPLE / "bandai_namco" / "dataset-2" / "walk" / "dataset-2_walk_normal_001.bvh.gz"
    text = gzip.decompress(src.read_bytes()).decode()
    assert module.reduced_bvh(text, 0, None, 1, src.name) == text  # already reduced: reducing again changes nothing
    packed = module.deterministic_gzip(text.encode())
    assert packed == src.read_bytes() == module.deterministic_gzip(text.encode())
    assert gzip.decompress(packed).decode() == text
    flags, mtime = packed[3], int.from_bytes(packed[4:8], "little")
    assert flags == 0 and mtime == 0  # no FNAME, FCOMMENT or FEXTRA; no time
    plain = tmp_path / "dataset-2_walk_normal_001.bvh"
    plain.write_text(text)
    a, b = mp.load_bvh(plain), mp.load_bvh(src)
    assert (a.local_rotations == b.local_rotations).all() and (a.local_translations == b.local_translations).all()


def test_every_sample_take_is_compressed():
    """The sample stores takes only as .bvh.gz (the full set's .bvh names
    find them through motionpatch.take_path)."""
    takes = [p for p in SAMPLE.rglob("*") if p.is_file() and p.name.lower().endswith((".bvh", ".bvh.gz"))]
    assert takes and all(p.name.endswith(".bvh.gz") for p in takes)


@pytest.mark.parametrize("style", ["feminine", "masculine"])
def test_the_sample_holds_the_fewest_style_takes_for_the_main_job_and_spares(style):
    """make_sample's style rule, checked on the sample itself: per folder it
    holds STYLE_FEWEST + STYLE_MARGIN takes of the style; the first
    STYLE_FEWEST build a complete walk tile and its walk<->run transitions at
    default settings, one fewer do not (so the recorded number is the
    rule's, not just enough)."""
    pytest.importorskip("motionpatch")
    module = make_sample()
    fewest = module.STYLE_FEWEST[style]
    for folder in module.BANDAI_FOLDERS:
        assert len(module.style_takes(SAMPLE, folder, style)) == fewest + module.STYLE_MARGIN, folder
    assert module.serves_the_main_job(SAMPLE, style, fewest)
    assert not module.serves_the_main_job(SAMPLE, style, fewest - 1)
