"""The shared bake's per-bone correction tolerances (issue #13, the shared
bake's size): a bone's tolerance is the angle that moves its subtree as far
as the setting moves the farthest-reaching bone's.

Oracles: networkx's descendants for the subtree reach; the runtime's joint
positions by NumPy forward kinematics for the baked pose."""
from __future__ import annotations

import numpy as np
import pytest

from addon_fixtures import addon, blank, bpy  # noqa: F401
from addon_props_fixtures import tile_library  # noqa: F401
from test_addon_bake_shared import bake_op, own_keys, pose_errors, runtime, setup


def _random_tree(rng, n):
    parents = [-1] + [int(rng.integers(0, j)) for j in range(1, n)]
    return parents, rng.normal(size=(n, 3)), rng.normal(size=(n, 3))


def test_subtree_reach_is_the_farthest_point_below_the_bone(addon):
    nx = pytest.importorskip("networkx")  # in the system python; the bpy venvs need not have it
    from motion_patches import bake_shared
    rng = np.random.default_rng(5)
    for _ in range(20):
        parents, heads, tails = _random_tree(rng, int(rng.integers(1, 15)))
        g = nx.DiGraph([(p, j) for j, p in enumerate(parents) if p >= 0])
        g.add_nodes_from(range(len(parents)))
        want = [max(np.linalg.norm(pt - heads[j]) for k in nx.descendants(g, j) | {j} for pt in (heads[k], tails[k]))
                for j in range(len(parents))]
        assert np.allclose(bake_shared.subtree_reach(parents, heads, tails), want)


def test_bone_tolerances_bound_the_movement_not_the_angle(addon):
    from motion_patches import bake_shared
    reach = np.array([1.5, 1.0, 0.5, 0.2, 0.01, 0.0])
    body = np.array([False, True, True, True, True, True])
    tol = bake_shared.bone_tolerances(0.004, reach, body)
    assert tol[1] == pytest.approx(0.004)  # the farthest-reaching body bone keeps the setting
    assert tol[0] == pytest.approx(0.004)  # the root chain reaches farther still: never looser
    # A subtree moves at most tolerance x reach: the same metres for every bone until the cap.
    assert tol[2] * reach[2] == pytest.approx(0.004 * 1.0) and tol[3] * reach[3] == pytest.approx(0.004 * 1.0)
    assert tol[4] == tol[5] == pytest.approx(0.004 * bake_shared.TOLERANCE_SPREAD)
    assert not bake_shared.bone_tolerances(0.0, reach, body).any()  # tolerance 0 stays exact


def test_short_bones_get_fewer_keys_within_the_pose_bound(blank, tile_library, monkeypatch):
    """The old bake gave every bone the setting's angle: a foot's or hand's
    correction got as many keys as a thigh's, though its turn moves a tenth
    as far. Per-bone tolerances cut the own keys and keep the baked pose
    within the shared bake's bound of the runtime (3 cm p99)."""
    from motion_patches import bake_shared
    setup(blank.scene, tile_library, 6, duration=4.0)
    result = runtime(blank.scene, tile_library)
    frames = range(0, result.rotations.shape[1], 2)
    monkeypatch.setattr(bake_shared, "TOLERANCE_SPREAD", 1.0)  # every bone the same angle (the old rule)
    chars = bake_op()
    uniform_keys = sum(own_keys(o) for o in chars)
    uniform_err = pose_errors(result, chars, frames)
    monkeypatch.undo()
    chars = bake_op()
    keys = sum(own_keys(o) for o in chars)
    errs = pose_errors(result, chars, frames)
    assert keys < 0.9 * uniform_keys, (keys, uniform_keys)  # 16-18 % fewer measured; the old rule: equal
    assert np.percentile(errs, 99) <= 0.03 and errs.max() < 0.05, (np.percentile(errs, 99), errs.max())
    assert np.percentile(errs, 99) <= np.percentile(uniform_err, 99) + 0.01
