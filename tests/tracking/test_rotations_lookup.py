"""The fast rotation lookup (RotationGrid.nearest_of_products, blocked, no float mod, no
validating index) against the direct formulas it replaced and a brute-force nearest."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from probrob.tracking.rotations import COARSE_GRID, RotationGrid


@pytest.fixture
def rng():
    return np.random.default_rng(5)


def _reference_lookup(g: RotationGrid, left, right=None) -> np.ndarray:
    """The previous implementation, verbatim in its float32 operations: rows 0 and 2 of
    left M right as two-step sums, strided views, float ``np.mod`` and ``index``."""
    Lm = np.asarray(left, dtype=np.float32)
    Rm = np.eye(3, dtype=np.float32) if right is None else np.asarray(right, np.float32)
    M = g.matrices()
    m = [[np.ascontiguousarray(M[:, k, l], dtype=np.float32) for l in range(3)]
         for k in range(3)]
    rows = []
    for r in (0, 2):
        u = [Lm[r, 0] * m[0][l] + Lm[r, 1] * m[1][l] + Lm[r, 2] * m[2][l] for l in range(3)]
        rows.append(np.stack([u[0] * Rm[0, j] + u[1] * Rm[1, j] + u[2] * Rm[2, j]
                              for j in range(3)], -1))
    row0, row2 = rows
    step = np.float32(g.step_rad)
    vx, vy, vz = -row2[..., 0], -row2[..., 1], -row2[..., 2]
    q = np.asarray(np.pi / 2, dtype=np.float32)
    e = np.clip(np.rint((np.arcsin(np.clip(vz, -1, 1)) + q) / step), 0, g.n_elevation - 1)
    a = np.mod(np.rint(np.arctan2(vy, vx) / step), g.n_azimuth)
    az, el = a * step, e * step - np.pi / 2
    ca, sa, ce, se = np.cos(az), np.sin(az), np.cos(el), np.sin(el)
    x0, x1, x2 = row0[..., 0], row0[..., 1], row0[..., 2]
    cos_t = -sa * x0 + ca * x1
    sin_t = se * ca * x0 + se * sa * x1 - ce * x2
    i = np.mod(np.rint(np.arctan2(sin_t, cos_t) / step), g.n_inplane)
    return g.index(e.astype(np.intp), a.astype(np.intp), i.astype(np.intp))


@pytest.mark.parametrize("step", [15.0, 30.0])
def test_lookup_equals_previous_implementation_exactly(rng, step):
    g = RotationGrid(step)
    R = Rotation.random(60, rng=rng).as_matrix()
    for k in range(0, 60, 3):
        for right in (None, R[k + 1], np.eye(3)):
            np.testing.assert_array_equal(g.nearest_of_products(R[k], right),
                                          _reference_lookup(g, R[k], right))
    # small rotations (the filter's steps) and exact grid rotations
    small = Rotation.from_rotvec(rng.normal(0, 0.03, (10, 3))).as_matrix()
    for S in list(small) + list(g.matrices(rng.integers(0, g.n_rotations, 5))):
        np.testing.assert_array_equal(g.nearest_of_products(S, S.T),
                                      _reference_lookup(g, S, S.T))
        np.testing.assert_array_equal(g.nearest_of_products(S), _reference_lookup(g, S))


def test_lookup_equals_previous_on_the_full_grid(rng):
    """The 5 degree grid spans several blocks of the blocked loop."""
    g = RotationGrid(5.0)
    L, R = Rotation.random(2, rng=rng).as_matrix()
    np.testing.assert_array_equal(g.nearest_of_products(L, R), _reference_lookup(g, L, R))
    np.testing.assert_array_equal(g.nearest_of_products(L), _reference_lookup(g, L))


def test_lookup_is_the_brute_force_nearest_by_geodesic_angle(rng):
    """On the 30 degree grid: the bin found is within a bin of the true nearest grid rotation
    (geodesic angle, every one tried), and the true nearest for most rotations."""
    g = RotationGrid(30.0)
    L, R = Rotation.random(2, rng=rng).as_matrix()
    got = g.nearest_of_products(L, R)
    products = np.einsum("ij,njk,kl->nil", L, g.matrices(), R)
    all_R = g.rotations()
    err = (g.rotations(got).inv() * Rotation.from_matrix(products)).magnitude()
    brute = np.array([(all_R.inv() * Rotation.from_matrix(P)).magnitude().min()
                      for P in products])
    assert np.all(err <= brute + g.step_rad)
    assert np.mean(err - brute < 1e-6) > 0.7


def test_nearest_of_products_rejects_bad_matrices():
    g = COARSE_GRID
    with pytest.raises(ValueError, match="left"):
        g.nearest_of_products(np.eye(2))
    with pytest.raises(ValueError, match="right"):
        g.nearest_of_products(np.eye(3), np.full((3, 3), np.nan))
    with pytest.raises(ValueError, match="rotation"):
        g.nearest(np.full((2, 3, 3), np.nan))


def test_nearest_keeps_the_input_shape():
    """One matrix (or one Rotation) gives a 0-d index, a stack one index per matrix, and
    the single answers equal the stacked ones (a 1-d result broke ``int(grid.nearest(R))``)."""
    from scipy.spatial.transform import Rotation

    from probrob.tracking import COARSE_GRID

    Rs = Rotation.random(6, random_state=np.random.default_rng(4))
    stacked = COARSE_GRID.nearest(Rs.as_matrix())
    assert stacked.shape == (6,)
    for k in range(6):
        one = COARSE_GRID.nearest(Rs[k].as_matrix())
        assert one.shape == () and int(one) == stacked[k]
        assert COARSE_GRID.nearest(Rs[k]).shape == ()
    assert COARSE_GRID.nearest(Rs.as_matrix().reshape(2, 3, 3, 3)).shape == (2, 3)


def test_lookup_of_a_range_of_bins_is_the_slice_of_the_whole(rng):
    """start / stop (the scoring threads look up chunk by chunk): the same bins as the slice
    of the whole lookup, chunk edges inside and across the blocked loop's blocks."""
    g = RotationGrid(5.0)
    L, R = Rotation.random(2, rng=rng).as_matrix()
    whole = g.nearest_of_products(L, R)
    for start, stop in [(0, 7), (16_000, 16_500), (5, 40_000), (g.n_rotations - 3, g.n_rotations),
                        (100, 100)]:
        np.testing.assert_array_equal(g.nearest_of_products(L, R, start=start, stop=stop),
                                      whole[start:stop])
    for bad in [(-1, 5), (5, 4), (0, g.n_rotations + 1), (0.5, 3)]:
        with pytest.raises(ValueError, match="start, stop"):
            g.nearest_of_products(L, R, start=bad[0], stop=bad[1])
