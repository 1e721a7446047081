"""Each character's walking style reaches the outputs (issue 15, docs/runtime.md
"Styles"): CrowdResult.styles / style_names (also for a poses_for subset and the
played run), the .npz (`styles`, `style_names`) and USD (`motionpatch:style` per
SkelRoot). The oracle is the patch each character plays: in this library the
style index is the patch index, so a wrong row order or a constant fails."""
from __future__ import annotations

import numpy as np
import pytest

import motionpatch as mp
from motionpatch.crowd_playback import simulate_played
from test_crowd_styles import styled_library


@pytest.fixture(scope="module")
def lib():
    return styled_library()


def crowd(lib, **kw):
    return mp.Crowd(lib, mp.Layout.grid(5, 5, "walkable"), characters=12, seed=8, **kw)


def played_styles(c):
    """Style of each character from the tile it plays (patch 0 'walk' = default, 1 'walk-brisk' = brisk)."""
    return np.asarray(c._core.character_patches(), np.int32)


def test_result_names_each_rows_style(lib):
    c = crowd(lib, style_weights={"default": 1, "brisk": 1})
    r = c.simulate(0.5)
    want = played_styles(c)
    assert 0 < want.sum() < len(want)  # both styles present
    assert r.style_names == ["default", "brisk"]
    assert r.styles.dtype == np.int32 and np.array_equal(r.styles, want)
    assert r.row_style_names() == [["default", "brisk"][i] for i in want]
    rows = np.array([7, 2, 11], np.int32)
    sub = c.step(5, poses_for=rows)
    assert np.array_equal(sub.styles, want[rows])
    played, _ = simulate_played(c, 0.2)
    assert np.array_equal(played.styles, want) and played.style_names == r.style_names


def test_no_weights_no_styles(lib, tmp_path):
    r = crowd(lib).simulate(0.2)
    assert r.styles is None and r.style_names == [] and r.row_style_names() is None
    r.save_npz(tmp_path / "plain.npz")
    with np.load(tmp_path / "plain.npz") as z:
        assert "styles" not in z.files and "style_names" not in z.files


def test_npz_holds_styles_and_names(lib, tmp_path):
    c = crowd(lib, style_weights="default=1,brisk=2")
    r = c.simulate(0.3)
    r.save_npz(tmp_path / "crowd.npz")
    with np.load(tmp_path / "crowd.npz") as z:
        assert list(z["style_names"]) == ["default", "brisk"]
        assert np.array_equal(z["styles"], played_styles(c))
        assert z["styles"].shape == (z["rotations"].shape[0],)


def usd_styles(path):
    from pxr import Usd
    st = Usd.Stage.Open(str(path))
    roots = sorted((p for p in st.Traverse() if p.GetTypeName() == "SkelRoot"), key=lambda p: p.GetName())
    return [p.GetAttribute("motionpatch:style").Get() for p in roots]


def test_usd_style_attribute_per_character(lib, tmp_path):
    pytest.importorskip("pxr")
    from motionpatch.usd_export import export_crowd
    c = crowd(lib, style_weights={"default": 1, "brisk": 1})
    r = c.simulate(0.2)
    names = [["default", "brisk"][i] for i in played_styles(c)]
    r.save_usd(tmp_path / "result.usd")
    assert usd_styles(tmp_path / "result.usd") == names
    sub = c.step(3, poses_for=[5, 0])
    sub.save_usd(tmp_path / "sub.usd")
    assert usd_styles(tmp_path / "sub.usd") == [names[5], names[0]]
    export_crowd(c, 0.2, tmp_path / "streamed.usd")
    assert usd_styles(tmp_path / "streamed.usd") == names
    plain = crowd(lib)
    export_crowd(plain, 0.2, tmp_path / "plain.usd")
    assert set(usd_styles(tmp_path / "plain.usd")) == {"walk"}
