"""The compiled cooperative loops equal the numpy kernels bit for bit (small inputs)."""

from __future__ import annotations

import numpy as np
import pytest

from probrob.cooperative import kernels
from probrob.cooperative.jit import (fast_depth_to_points, fast_normals_from_vertices,
                                     fast_projective_associate)
from probrob.cooperative.synthetic import default_room, intrinsics, look_at, render


@pytest.fixture(scope="module")
def depth_pair():
    K = intrinsics(64, 48)
    views = [render(default_room(), look_at(e, t), K, 64, 48)
             for e, t in (([-1.5, -0.5, 1.3], [2.0, 0.2, 0.6]), ([-1.0, -1.6, 1.1], [1.8, 0.0, 0.5]))]
    rng = np.random.default_rng(3)
    depths = []
    for v in views:
        d = v.depth + rng.normal(0, 0.003, v.depth.shape)
        d[rng.random(d.shape) < 0.05] = np.nan                  # holes
        d[0, 0], d[1, 1] = 0.0, np.inf
        depths.append(d)
    return depths, K


def test_depth_to_points_equals_numpy(depth_pair):
    (d, _), K = depth_pair
    ref_v, ref_ok = kernels.depth_to_points(d, K, 0.1, 10.0)
    v, ok = fast_depth_to_points(d, K, 0.1, 10.0)
    assert np.array_equal(ok, ref_ok)
    assert np.array_equal(v, ref_v, equal_nan=True)
    with pytest.raises(ValueError, match="depth"):
        fast_depth_to_points(np.ones((2, 5)), K)


@pytest.mark.parametrize("step", [1, 2, 3])
def test_normals_equal_numpy(depth_pair, step):
    (d, _), K = depth_pair
    V, ok = kernels.depth_to_points(d, K, 0.1, 10.0)
    ref_n, ref_ok = kernels.normals_from_vertices(V, ok, 0.05, step)
    n, n_ok = fast_normals_from_vertices(V, ok, 0.05, step)
    assert ref_ok.sum() > 100
    assert np.array_equal(n_ok, ref_ok)
    assert np.array_equal(n, ref_n, equal_nan=True)


def test_projective_association_equals_numpy(depth_pair):
    (da, db), K = depth_pair
    Va, oka = kernels.depth_to_points(da, K, 0.1, 10.0)
    Na, oka = kernels.normals_from_vertices(Va, oka, 0.05, 1)
    Vb, okb = kernels.depth_to_points(db, K, 0.1, 10.0)
    Nb, okb = kernels.normals_from_vertices(Vb, okb, 0.05, 1)
    rng = np.random.default_rng(0)
    i = kernels.sample_pixels(oka, 300, rng)
    x = Va.reshape(-1, 3)[i] + rng.normal(0, 0.02, (i.size, 3))   # off the surface
    nx = Na.reshape(-1, 3)[i]
    for steps, angle in ((1, 180.0), (3, 30.0), (6, 60.0)):
        ref = kernels.projective_associate(x, nx, Vb, Nb, okb, K, max_distance=0.3,
                                           max_normal_angle_deg=angle, walk_steps=steps)
        got = fast_projective_associate(x, nx, Vb, Nb, okb, K, max_distance=0.3,
                                        max_normal_angle_deg=angle, walk_steps=steps)
        assert (ref[0] >= 0).sum() > 20
        assert np.array_equal(got[0], ref[0])
        assert np.array_equal(got[1], ref[1])
