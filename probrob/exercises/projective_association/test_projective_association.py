"""Grading tests of the projective_association exercise.

Run by ``probrob exercise check projective_association DIR`` (the student's
``DIR/projective_association.py``) and by CI on the reference. ``exercise_impl`` is the
function under test; it is held to a per-point loop of the three steps written below, to
probrob's :func:`probrob.cooperative.kernels.projective_associate`, to a
``scipy.spatial.cKDTree`` nearest-neighbour search and to the ICP it plugs into.
"""

import numpy as np
import pytest
from scipy.spatial import cKDTree

from probrob.cooperative import BidirectionalICP, DepthFrame
from probrob.cooperative.kernels import projective_associate as library_associate
from probrob.cooperative.synthetic import (add_depth_noise, default_room, intrinsics, look_at,
                                           punch_holes, render)
from probrob.core.se3 import exp_se3, invert

EYE_A, TARGET_A = [-1.5, -0.5, 1.3], [2.0, 0.2, 0.6]
EYE_B, TARGET_B = [-1.0, -1.6, 1.1], [1.8, 0.0, 0.5]
OFFSETS = [(0, 0), (-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)]


@pytest.fixture
def associate(exercise_impl):
    return exercise_impl


@pytest.fixture
def rng():
    return np.random.default_rng(20260707)


def _pair(noise, width=96, height=72, seed=5):
    """Two views of the synthetic room, their DepthFrames and the true pose M_ab."""
    K = intrinsics(width, height)
    views = [render(default_room(), look_at(e, t), K, width, height)
             for e, t in ((EYE_A, TARGET_A), (EYE_B, TARGET_B))]
    depths = [v.depth for v in views]
    if noise:
        gen = np.random.default_rng(seed)
        depths = [punch_holes(add_depth_noise(d, gen), gen, 0.03) for d in depths]
    frames = [DepthFrame.from_depth(d, K) for d in depths]
    return frames[0], frames[1], invert(views[0].T_world_camera) @ views[1].T_world_camera


@pytest.fixture(scope="module")
def noisy():
    return _pair(noise=True)


@pytest.fixture(scope="module")
def clean():
    return _pair(noise=False)


def _samples(frame_a, M_ab, rng, n=400, twist=(0.02, -0.01, 0.015, 0.01, -0.02, 0.01)):
    """n valid points (and normals) of view a, moved into b's frame by a perturbed M_ab^-1."""
    i = rng.choice(np.flatnonzero(frame_a.valid), size=n, replace=False)
    T_ba = invert(exp_se3(np.asarray(twist)) @ M_ab)
    x = frame_a.vertices.reshape(-1, 3)[i] @ T_ba[:3, :3].T + T_ba[:3, 3]
    nx = frame_a.normals.reshape(-1, 3)[i] @ T_ba[:3, :3].T
    return x, nx


def _loop_associate(points, vertices, valid, K, max_distance, walk_steps):
    """The three steps, point by point: project, walk the 3x3 neighbourhood, reject."""
    H, W = valid.shape
    fx, fy, cx, cy = K[0, 0], K[1, 1], K[0, 2], K[1, 2]
    index, distance = [], []
    for x in points:
        if not x[2] > 0:
            index.append(-1), distance.append(np.inf)
            continue
        u, v = fx * x[0] / x[2] + cx, fy * x[1] / x[2] + cy
        if not (-0.5 < u < W - 0.5 and -0.5 < v < H - 0.5):
            index.append(-1), distance.append(np.inf)
            continue
        r, c = int(np.rint(v)), int(np.rint(u))
        best = np.inf
        for _ in range(max(1, walk_steps)):
            best, move = np.inf, (r, c)
            for dv, du in OFFSETS:                         # centre first: kept on a tie
                rr, cc = min(max(r + dv, 0), H - 1), min(max(c + du, 0), W - 1)
                if valid[rr, cc]:
                    d = float(np.sqrt(np.sum((vertices[rr, cc] - x) ** 2)))
                    if d < best:
                        best, move = d, (rr, cc)
            if move == (r, c):
                break
            r, c = move
        ok = best <= max_distance
        index.append(r * W + c if ok else -1)
        distance.append(best if ok else np.inf)
    return np.array(index), np.array(distance)


def _call(associate, x, nx, frame, **kw):
    kw.setdefault("max_distance", 0.1)
    index, distance = associate(x, nx, frame.vertices, frame.normals, frame.valid, frame.K, **kw)
    return np.asarray(index), np.asarray(distance, dtype=np.float64)


def test_shapes_and_no_match_convention(associate, noisy, rng):
    fa, fb, M = noisy
    x, nx = _samples(fa, M, rng)
    index, distance = _call(associate, x, nx, fb)
    assert index.shape == (len(x),) and distance.shape == (len(x),)
    assert np.issubdtype(index.dtype, np.integer), f"index must be integers, got {index.dtype}"
    np.testing.assert_array_equal(index < 0, np.isinf(distance),
                                  err_msg="-1 exactly where the distance is inf")
    assert np.all(index >= -1) and np.all(index < fb.valid.size)
    assert 0.5 < np.mean(index >= 0) < 1.0, "expected most, not all, samples to match"


def test_distance_is_to_the_returned_valid_vertex(associate, noisy, rng):
    fa, fb, M = noisy
    x, nx = _samples(fa, M, rng)
    index, distance = _call(associate, x, nx, fb, max_distance=0.05)
    ok = index >= 0
    assert np.all(fb.valid.reshape(-1)[index[ok]]), "matched an invalid pixel"
    d = np.linalg.norm(fb.vertices.reshape(-1, 3)[index[ok]] - x[ok], axis=1)
    np.testing.assert_allclose(distance[ok], d, rtol=1e-12, atol=1e-12)
    assert np.all(distance[ok] <= 0.05), "a match beyond max_distance was kept"


@pytest.mark.parametrize("walk_steps", [1, 3, 50])
def test_agrees_with_per_point_loop(associate, noisy, rng, walk_steps):
    fa, fb, M = noisy
    x, _ = _samples(fa, M, rng, n=250)
    index, distance = _call(associate, x, None, fb, max_distance=0.08, walk_steps=walk_steps)
    ref_index, ref_distance = _loop_associate(x, fb.vertices, fb.valid, fb.K, 0.08, walk_steps)
    np.testing.assert_array_equal(index, ref_index)
    np.testing.assert_allclose(distance, ref_distance, rtol=1e-12, atol=1e-12)


def test_agrees_with_probrob_kernel(associate, noisy, rng):
    fa, fb, M = noisy
    for walk_steps, angle in ((1, 180.0), (3, 30.0), (5, 60.0)):
        x, nx = _samples(fa, M, rng, n=300)
        kw = dict(max_distance=0.1, max_normal_angle_deg=angle, walk_steps=walk_steps)
        index, distance = _call(associate, x, nx, fb, **kw)
        ref_index, ref_distance = library_associate(x, nx, fb.vertices, fb.normals, fb.valid,
                                                    fb.K, **kw)
        np.testing.assert_array_equal(index, ref_index)
        np.testing.assert_allclose(distance, ref_distance, rtol=1e-12, atol=1e-12)


def test_walk_to_the_end_gives_local_minima(associate, noisy, rng):
    fa, fb, M = noisy
    x, _ = _samples(fa, M, rng, twist=(0.05, 0.03, -0.04, 0.03, 0.02, -0.03))
    index, distance = _call(associate, x, None, fb, max_distance=1.0, walk_steps=1000)
    H, W = fb.valid.shape
    for k in np.flatnonzero(index >= 0):
        r, c = divmod(int(index[k]), W)
        hood = fb.vertices[max(r - 1, 0):r + 2, max(c - 1, 0):c + 2]
        ok = fb.valid[max(r - 1, 0):r + 2, max(c - 1, 0):c + 2]
        nearest = np.min(np.linalg.norm(hood[ok] - x[k], axis=1))
        assert distance[k] <= nearest + 1e-12, f"point {k} stopped before its local minimum"


def test_never_closer_than_kdtree_and_equal_on_aligned_views(associate, clean, rng):
    """On the true pose the walk finds the 3-D nearest neighbour for almost every point."""
    fa, fb, M = clean
    x, _ = _samples(fa, M, rng, n=500, twist=(0, 0, 0, 0, 0, 0))
    index, distance = _call(associate, x, None, fb, max_distance=0.2, walk_steps=10)
    rows = np.flatnonzero(fb.valid)
    d_kd, j_kd = cKDTree(fb.vertices.reshape(-1, 3)[rows]).query(x)
    ok = index >= 0
    assert np.all(distance[ok] >= d_kd[ok] - 1e-12), "closer than the true nearest neighbour?"
    assert np.mean(ok) > 0.6, "most points of a seen in b should match on the true pose"
    same = np.mean(index[ok] == rows[j_kd[ok]])
    assert same > 0.95, f"only {same:.0%} of the matches are the 3-D nearest neighbour"
    # the match is within about half a pixel's footprint (4 cm at 3.5 m with 96 pixels)
    assert np.median(distance[ok]) < 0.03


def test_behind_and_outside_the_image_have_no_match(associate, noisy):
    _, fb, _ = noisy
    H, W = fb.valid.shape
    K = fb.K
    x = np.array([[0.0, 0.0, -2.0],                                 # behind the camera
                  [0.0, 0.0, 0.0],                                  # at the centre
                  [3.0 * (W + 5 - K[0, 2]) / K[0, 0], 0.0, 3.0],    # right of the image
                  [0.0, 3.0 * (-6 - K[1, 2]) / K[1, 1], 3.0]])      # above the image
    index, distance = _call(associate, x, None, fb, max_distance=100.0)
    np.testing.assert_array_equal(index, -1)
    assert np.all(np.isinf(distance))


def test_a_vertex_matches_itself(associate, noisy, rng):
    """A point exactly on a valid vertex is matched to that pixel at distance 0."""
    _, fb, _ = noisy
    pixels = rng.choice(np.flatnonzero(fb.valid), size=50, replace=False)
    x = fb.vertices.reshape(-1, 3)[pixels]
    index, distance = _call(associate, x, None, fb, max_distance=1e-6, walk_steps=1)
    np.testing.assert_array_equal(index, pixels)
    np.testing.assert_allclose(distance, 0.0, atol=1e-12)


def test_larger_max_distance_keeps_every_match(associate, noisy, rng):
    fa, fb, M = noisy
    x, _ = _samples(fa, M, rng)
    small, d_small = _call(associate, x, None, fb, max_distance=0.02)
    large, d_large = _call(associate, x, None, fb, max_distance=0.2)
    kept = small >= 0
    np.testing.assert_array_equal(large[kept], small[kept])
    np.testing.assert_allclose(d_large[kept], d_small[kept])
    assert np.sum(large >= 0) > np.sum(kept), "a larger max_distance should accept more"
    none, _ = _call(associate, x, None, fb, max_distance=0.0)
    assert np.all(none[d_large > 0] == -1), "max_distance = 0 keeps only exact hits"


def test_normal_angle_rejection(associate, noisy, rng):
    fa, fb, M = noisy
    x, nx = _samples(fa, M, rng)
    free, _ = _call(associate, x, nx, fb, max_normal_angle_deg=180.0)
    index, _ = _call(associate, x, nx, fb, max_normal_angle_deg=30.0)
    ok = index >= 0
    cos = np.sum(nx[ok] * fb.normals.reshape(-1, 3)[index[ok]], axis=1)
    assert np.all(cos >= np.cos(np.deg2rad(30.0)) - 1e-12)
    assert np.all(free[ok] == index[ok]), "the angle test may only reject, not move a match"
    assert np.sum(ok) < np.sum(free >= 0)
    flipped, _ = _call(associate, x, -nx, fb, max_normal_angle_deg=30.0)
    assert np.all(flipped == -1), "normals pointing the other way must all be rejected"
    ignored, _ = _call(associate, x, None, fb, max_normal_angle_deg=30.0)
    np.testing.assert_array_equal(ignored, free)       # no normals given: no angle test


def test_invalid_pixels_and_holes(associate, noisy, rng):
    """Pixels masked out are never matched, even where their vertex is exact."""
    fa, fb, M = noisy
    x, _ = _samples(fa, M, rng)
    valid = fb.valid.copy()
    valid[:, : valid.shape[1] // 2] = False              # mask the left half
    index, distance = associate(x, None, fb.vertices, None, valid, fb.K, max_distance=0.1)
    index = np.asarray(index)
    assert np.all(valid.reshape(-1)[index[index >= 0]])
    nothing, _ = associate(x, None, fb.vertices, None, np.zeros_like(valid), fb.K,
                           max_distance=10.0)
    assert np.all(np.asarray(nothing) == -1)


def test_inputs_not_changed(associate, noisy, rng):
    fa, fb, M = noisy
    x, nx = _samples(fa, M, rng)
    V, N, ok = fb.vertices.copy(), fb.normals.copy(), fb.valid.copy()
    x0, n0 = x.copy(), nx.copy()
    associate(x, nx, V, N, ok, fb.K.copy(), max_distance=0.1, max_normal_angle_deg=30.0)
    for a, b, name in ((x, x0, "points"), (nx, n0, "normals"), (V, fb.vertices, "vertices"),
                       (N, fb.normals, "vertex_normals"), (ok, fb.valid, "valid")):
        np.testing.assert_array_equal(a, b, err_msg=f"{name} was modified in place")


@pytest.mark.parametrize("K", [np.eye(2), [[-50.0, 0, 40], [0, 50, 30], [0, 0, 1]],
                               [[50.0, 0, 40], [0, 50, 30], [0, 1, 1]]],
                         ids=["2x2", "negative-focal", "bad-last-row"])
def test_bad_intrinsics_raise_value_error(associate, noisy, K):
    _, fb, _ = noisy
    with pytest.raises(ValueError):
        associate(np.ones((3, 3)), None, fb.vertices, None, fb.valid, K, max_distance=0.1)


def test_inside_bidirectional_icp(associate, noisy):
    """Your kernel as the association of the paper's ICP: the pair aligns to < 1 cm, 0.5 deg."""
    fa, fb, M = noisy
    M0 = exp_se3(np.array([0.03, -0.02, 0.02, 0.02, -0.02, 0.015])) @ M
    result = BidirectionalICP(n_samples=800, associate=associate).align(fa, fb, M0, rng=1)
    assert result.T is not None, f"ICP failed: {result.reason}"
    E = invert(M) @ result.T
    angle = np.degrees(np.arccos(np.clip((np.trace(E[:3, :3]) - 1) / 2, -1, 1)))
    assert np.linalg.norm(E[:3, 3]) < 0.01 and angle < 0.5, result
