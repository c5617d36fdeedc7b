"""The rotation lookup (RotationGrid.nearest, nearest_of_products) against brute force over
every grid rotation: the true nearest by the geodesic angle, with the poles' repeats and
ties resolved to the lower flat index."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from probrob.tracking.rotations import COARSE_GRID, FULL_GRID, RotationGrid


@pytest.fixture
def rng():
    return np.random.default_rng(5)


def _brute_cosines(g: RotationGrid, R: Rotation) -> np.ndarray:
    """max_k |q . g_k| for each query (cos of half the geodesic angle to the nearest grid
    rotation), by a chunked matmul over all of the grid's quaternions."""
    G = g.rotations().as_quat()
    q = R.as_quat().reshape(-1, 4)
    best = np.empty(len(q))
    for a in range(0, len(q), 32):
        best[a:a + 32] = np.abs(q[a:a + 32] @ G.T).max(axis=1)
    return best


def _cosines(g: RotationGrid, R: Rotation, k: np.ndarray) -> np.ndarray:
    return np.abs(np.sum(R.as_quat().reshape(-1, 4) * g.rotations(k).as_quat(), axis=1))


def _queries(g: RotationGrid, rng, n: int) -> Rotation:
    """Uniform rotations, rotations near the poles and grid rotations moved by about half
    a bin (near the borders between bins, where rounding each angle goes wrong)."""
    uniform = Rotation.random(n, rng=rng)
    e = rng.choice([0, 1, g.n_elevation - 2, g.n_elevation - 1], n // 4)
    pole = g.rotations(g.index(e, rng.integers(0, g.n_azimuth, e.size),
                               rng.integers(0, g.n_inplane, e.size)))
    pole = Rotation.from_rotvec(rng.normal(0, 0.5 * g.step_rad, (e.size, 3))) * pole
    k = rng.integers(0, g.n_rotations, n // 4)
    half = rng.choice([-0.5, 0.5], (k.size, 3)) * g.step_rad + rng.normal(0, 1e-3, (k.size, 3))
    border = g.rotations(k) * Rotation.from_rotvec(half)
    return Rotation.concatenate([uniform, pole, border])


@pytest.mark.parametrize("step", [5.0, 15.0])
def test_nearest_is_the_brute_force_nearest(rng, step):
    """Every query's bin is at the smallest geodesic angle of all grid rotations (to float
    rounding); per-angle rounding misses for about 9 % of uniform rotations."""
    g = RotationGrid(step)
    R = _queries(g, rng, 3000 if step == 5.0 else 1000)
    k = g.nearest(R)
    deficit = _brute_cosines(g, R) - _cosines(g, R, k)
    assert deficit.max() < 1e-12, f"{np.sum(deficit >= 1e-12)} queries not at the nearest bin"


def test_poles_answer_azimuth_bin_zero():
    """A pole's bins repeat n_inplane rotations n_azimuth times; the lookup gives the lowest
    flat index of the repeats (azimuth bin 0), and off the poles every grid rotation is its
    own bin."""
    for g in (COARSE_GRID, FULL_GRID):
        e, a, i = g.unravel(np.arange(g.n_rotations))
        k = g.nearest(g.matrices())
        pole = (e == 0) | (e == g.n_elevation - 1)
        np.testing.assert_array_equal(k[~pole], np.flatnonzero(~pole))
        ke, ka, _ = g.unravel(k[pole])
        assert np.all(ka == 0) and np.all(ke == e[pole])
        err = (g.rotations(k[pole]).inv() * g.rotations(np.flatnonzero(pole))).magnitude()
        assert err.max() < 1e-9
        assert np.unique(k[pole]).size == 2 * g.n_inplane


def test_nearest_of_products_is_nearest_of_the_products(rng):
    """On the full grid, with and without the right factor, also by slices."""
    g = FULL_GRID
    L, R = Rotation.random(2, rng=rng).as_matrix()
    M = g.matrices()
    np.testing.assert_array_equal(g.nearest_of_products(L, R),
                                  g.nearest(np.einsum("ij,njk,kl->nil", L, M, R)))
    np.testing.assert_array_equal(g.nearest_of_products(L), g.nearest(L @ M))
    np.testing.assert_array_equal(g.nearest_of_products(L, np.eye(3)), g.nearest(L @ M))


def test_nearest_of_products_of_small_rotations_is_brute_force_nearest(rng):
    """The filter's lookups: small camera moves (quarter-bin lattice and random) on the
    15 degree grid, checked against every grid rotation."""
    g = COARSE_GRID
    for _ in range(3):
        S = Rotation.from_rotvec(rng.normal(0, 0.03, 3))
        T = Rotation.from_rotvec(np.rint(rng.normal(0, 2, 3)) * g.step_rad / 4)
        got = g.nearest_of_products(S.as_matrix(), T.as_matrix())
        products = S * g.rotations() * T
        idx = rng.choice(g.n_rotations, 1500, replace=False)
        deficit = _brute_cosines(g, products[idx]) - _cosines(g, products[idx], got[idx])
        assert deficit.max() < 1e-12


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
    Rs = Rotation.random(6, rng=np.random.default_rng(4))
    stacked = COARSE_GRID.nearest(Rs.as_matrix())
    assert stacked.shape == (6,)
    for k in range(6):
        one = COARSE_GRID.nearest(Rs[k].as_matrix())
        assert one.shape == () and int(one) == stacked[k]
        assert COARSE_GRID.nearest(Rs[k]).shape == ()
    assert COARSE_GRID.nearest(Rs.as_matrix().reshape(2, 3, 3, 3)).shape == (2, 3)


def test_lookup_of_a_range_of_bins_is_the_slice_of_the_whole(rng):
    """start / stop (the scoring threads look up chunk by chunk): the same bins as the slice
    of the whole lookup, ranges starting and ending inside a viewpoint's in-plane bins."""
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


def _per_bin_products(g: RotationGrid, L: np.ndarray) -> np.ndarray:
    """The reference of the azimuth-shift lookup: every product ``L R_k`` looked up on its
    own (the per-bin kernel, the same float64 products), bin after bin."""
    from probrob.tracking import grid_lookup as GL
    t = g._lookup_tables
    ni = t.n_inplane
    c, s = t.cos_p[1:ni + 1, None], t.sin_p[1:ni + 1, None]
    A = np.empty((ni, 3, 3))
    A[:, :, 0], A[:, :, 1] = c * L[:, 0] - s * L[:, 1], s * L[:, 0] + c * L[:, 1]
    A[:, :, 2] = L[:, 2]
    out = np.empty(g.n_rotations, np.intp)
    GL._products_kernel(A.reshape(ni, 9), t.view0.reshape(-1, 9), 0, 0, g.n_rotations,
                        *t.args(), out)
    return out


@pytest.mark.parametrize("step", [30.0, 15.0])
def test_azimuth_shift_lookup_equals_the_per_bin_lookup(rng, step):
    """nearest_of_products(L) moves each (elevation, in-plane) bin's azimuth-0 answer along
    the azimuth: the same bins as looking every product up (random frames, frames on the
    filter's quarter-bin lattice, and half-bin turns whose products tie between two bins,
    where it must look every azimuth up), and the brute-force nearest."""
    g = RotationGrid(step)
    q = g.step_rad / 4
    lefts = [Rotation.random(rng=rng).as_matrix() for _ in range(4)]
    lefts += [Rotation.from_rotvec(np.rint(rng.normal(0, s, 3) / q) * q).as_matrix()
              for s in (0.05, 0.3, 2.0) for _ in range(3)]
    lefts += [Rotation.from_rotvec(v).as_matrix() for v in
              ([0, 0, 2 * q], [2 * q, 0, 0], [0, 2 * q, 2 * q], [0, 0, 0])]
    M = g.matrices()
    for n, L in enumerate(lefts):
        got = g.nearest_of_products(L)
        np.testing.assert_array_equal(got, _per_bin_products(g, L))
        if step == 30.0 and n % 3 == 0:                      # (brute force: 1,008^2 pairs)
            P = Rotation.from_matrix(L @ M)
            np.testing.assert_allclose(_cosines(g, P, got), _brute_cosines(g, P), rtol=0,
                                       atol=1e-12)
