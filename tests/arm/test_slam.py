"""probrob.arm.slam building blocks on synthetic data: each against an independent computation."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from scipy.optimize import least_squares
from scipy.optimize._numdiff import approx_derivative
from scipy.spatial.transform import Rotation

from probrob.arm.slam import (RGBDFrame, backproject, bundle_residuals, depth_at,
                              local_bundle_adjustment, match_descriptors, pnp_ransac, pose_distance)
from probrob.arm.slam.bundle import _sparsity
from probrob.arm.slam.pnp import refine_pose_rgbd
from probrob.core.se3 import exp_se3, invert
from probrob.geometry.camera import project_from_pose

K = np.array([[228.0, 0.0, 159.5], [0.0, 230.0, 119.5], [0.0, 0.0, 1.0]])


def _scene(rng, n=200):
    """Points on and above a plane 0.45 m in front of a camera at the origin (world = camera 0)."""
    uv = rng.uniform([10, 10], [310, 230], (n, 2))
    z = 0.45 - rng.uniform(0, 0.12, n) * (rng.random(n) < 0.3)
    return backproject(uv, z, K)


def _pose(rng, t=0.03, r=0.05):
    return exp_se3(np.r_[rng.normal(0, t, 3), rng.normal(0, r, 3)])


def test_backproject_inverts_the_projection(rng):
    X = _scene(rng)
    uv, z = project_from_pose(np.eye(4), K, X)
    np.testing.assert_allclose(backproject(uv, z, K), X, atol=1e-12)
    T = _pose(rng)
    ref, _ = cv2.projectPoints(X, cv2.Rodrigues(T[:3, :3])[0], T[:3, 3], K, np.zeros(5))
    np.testing.assert_allclose(project_from_pose(T, K, X)[0], ref.reshape(-1, 2), atol=1e-9)


def test_depth_at_refuses_missing_and_edge_depths():
    depth = np.full((20, 30), 0.5, np.float32)
    depth[:, 15:] = 0.8                                   # a step: columns 14 and 15 see both
    depth[2, 2] = np.nan
    z = depth_at(depth, np.array([[5.0, 10.0], [14.2, 10.0], [15.0, 5.0], [2.0, 2.0], [25.0, 3.0]]))
    np.testing.assert_array_equal(np.isnan(z), [False, True, True, True, False])
    np.testing.assert_allclose(z[[0, 4]], [0.5, 0.8])


def test_match_descriptors_agrees_with_a_hamming_loop(rng):
    train = rng.integers(0, 256, (60, 32), dtype=np.uint8)
    query = train[rng.permutation(60)[:40]].copy()
    flips = rng.random(query.shape) < 0.02                 # a few bits flipped per descriptor
    query[flips] ^= np.uint8(1)
    query[-5:] = rng.integers(0, 256, (5, 32), dtype=np.uint8)   # five with no true partner
    qi, ti = match_descriptors(query, train)
    bits = np.unpackbits(query[:, None, :] ^ train[None, :, :], axis=2).sum(axis=2)
    expected = {}
    for i in range(len(query)):                            # ratio test per query, then 1:1
        order = np.argsort(bits[i], kind="stable")
        d1, d2 = bits[i, order[0]], bits[i, order[1]]
        if d1 < 0.8 * d2 and d1 <= 64:
            j = order[0]
            if j not in expected or bits[i, j] < bits[expected[j], j]:
                expected[j] = i
    assert sorted(zip(qi.tolist(), ti.tolist())) == sorted((i, j) for j, i in expected.items())
    assert len(qi) == 35


def test_pnp_ransac_recovers_the_pose_despite_outliers(rng):
    X = _scene(rng)
    T_wc = _pose(rng)
    uv, _ = project_from_pose(invert(T_wc), K, X)
    uv += rng.normal(0, 0.5, uv.shape)
    bad = rng.random(len(X)) < 0.3
    uv[bad] = rng.uniform([0, 0], [320, 240], (bad.sum(), 2))
    res = pnp_ransac(X, uv, K)
    assert res is not None
    np.testing.assert_allclose(res.T_world_camera, T_wc, atol=3e-3)
    assert set(res.inliers.tolist()) <= set(np.flatnonzero(~bad).tolist()) | set(
        np.flatnonzero(bad & (np.linalg.norm(uv - project_from_pose(invert(T_wc), K, X)[0], axis=1) < 3)).tolist())
    assert pnp_ransac(X[:10], uv[:10], K, min_inliers=15) is None


def test_refine_pose_rgbd_agrees_with_scipy_least_squares(rng):
    X = _scene(rng)
    T_wc = _pose(rng)
    uv, z = project_from_pose(invert(T_wc), K, X)
    uv += rng.normal(0, 0.7, uv.shape)
    z = z + rng.normal(0, 0.002, z.shape)
    z[::7] = np.nan
    sigma = 1.2 ** rng.integers(0, 4, len(X)).astype(float)
    start = T_wc @ exp_se3([0.004, -0.003, 0.002, 0.01, -0.008, 0.005])
    ours = refine_pose_rgbd(start, X, uv, z, K, sigma_px=sigma, huber_px=1e9, iterations=20)
    T_cw0 = invert(start)
    bf = 0.4 * K[0, 0]
    n = len(X)

    def fun(x):
        return bundle_residuals(x[None, :3], x[None, 3:], X, np.zeros(n, int), np.arange(n), uv,
                                z, K, bf, sigma)

    x0 = np.r_[Rotation.from_matrix(T_cw0[:3, :3]).as_rotvec(), T_cw0[:3, 3]]
    ref = least_squares(fun, x0, method="lm", xtol=1e-14, ftol=1e-14)
    T_ref = np.eye(4)
    T_ref[:3, :3] = Rotation.from_rotvec(ref.x[:3]).as_matrix()
    T_ref[:3, 3] = ref.x[3:]
    np.testing.assert_allclose(ours, invert(T_ref), atol=1e-8)
    assert pose_distance(T_wc, ours) < pose_distance(T_wc, start) / 3


def _ba_problem(rng, n_poses=4, n_points=120):
    X = _scene(rng, n_points)
    T_cw = np.array([np.eye(4)] + [invert(_pose(rng, 0.02, 0.03)) for _ in range(n_poses - 1)])
    pose_idx, point_idx, uv, depth = [], [], [], []
    for k in range(n_poses):
        seen = np.flatnonzero(rng.random(n_points) < 0.8)
        u, z = project_from_pose(T_cw[k], K, X[seen])
        pose_idx.append(np.full(len(seen), k))
        point_idx.append(seen)
        uv.append(u + rng.normal(0, 0.3, u.shape))
        depth.append(np.where(rng.random(len(seen)) < 0.7, z + rng.normal(0, 0.001, len(seen)), np.nan))
    return (T_cw, X, np.concatenate(pose_idx), np.concatenate(point_idx), np.concatenate(uv),
            np.concatenate(depth))


def test_bundle_sparsity_covers_the_numerical_jacobian(rng):
    T_cw, X, pose_idx, point_idx, uv, depth = _ba_problem(rng, 3, 15)
    fixed = np.array([True, False, False])
    free_of_pose = np.array([-1, 0, 1])
    rot = Rotation.from_matrix(T_cw[:, :3, :3]).as_rotvec()

    def fun(x):
        r, t = rot.copy(), T_cw[:, :3, 3].copy()
        r[1:], t[1:] = x[:12].reshape(2, 6)[:, :3], x[:12].reshape(2, 6)[:, 3:]
        return bundle_residuals(r, t, x[12:].reshape(-1, 3), pose_idx, point_idx, uv, depth, K, 100.0)

    x0 = np.concatenate([np.column_stack([rot[1:], T_cw[1:, :3, 3]]).ravel(), X.ravel()])
    J = approx_derivative(fun, x0)
    S = _sparsity(2, len(X), free_of_pose, pose_idx, point_idx, np.isfinite(depth)).toarray()
    assert S.shape == J.shape
    assert not np.any((np.abs(J) > 1e-9) & (S == 0))       # every dependency is declared
    assert S.sum() < 0.5 * S.size                         # and the pattern is sparse
    del fixed


def test_local_bundle_adjustment_recovers_perturbed_poses_and_points(rng):
    T_cw, X, pose_idx, point_idx, uv, depth = _ba_problem(rng)
    T0 = T_cw.copy()
    T0[1:] = np.array([exp_se3(rng.normal(0, [0.004] * 3 + [0.006] * 3)) @ T for T in T_cw[1:]])
    X0 = X + rng.normal(0, 0.003, X.shape)
    fixed = np.array([True, False, False, False])
    res = local_bundle_adjustment(T0, X0, pose_idx, point_idx, uv, depth, K, fixed,
                                  )
    from_truth = local_bundle_adjustment(T_cw, X, pose_idx, point_idx, uv, depth, K, fixed,
                                         )
    assert res.rms_after_px < 0.5 * res.rms_before_px
    np.testing.assert_array_equal(res.T_camera_world[0], T0[0])
    for k in range(1, 4):                                 # the same optimum from either start
        np.testing.assert_allclose(res.T_camera_world[k], from_truth.T_camera_world[k], atol=1e-3)
    before, after = ([pose_distance(invert(T_cw[k]), invert(T[k])) for k in range(1, 4)]
                     for T in (T0, res.T_camera_world))
    assert np.mean(after) < np.mean(before) / 2
    assert np.median(np.linalg.norm(res.points - X, axis=1)) < \
        np.median(np.linalg.norm(X0 - X, axis=1)) / 2
    with pytest.raises(ValueError, match="fixed"):
        local_bundle_adjustment(T0, X0, pose_idx, point_idx, uv, depth, K, np.zeros(4, bool))


def test_rgbd_frame_checks_its_arrays():
    rgb = np.zeros((24, 32, 3), np.uint8)
    with pytest.raises(ValueError, match="depth"):
        RGBDFrame(rgb, np.zeros((24, 31), np.float32), K)
    with pytest.raises(ValueError, match="rgb"):
        RGBDFrame(rgb[..., 0], np.zeros((24, 32), np.float32), K)
    with pytest.raises(ValueError, match="K"):
        RGBDFrame(rgb, np.zeros((24, 32), np.float32), np.eye(2))
    assert RGBDFrame(rgb, np.zeros((24, 32), np.float32), K).gray.shape == (24, 32)


def test_match_guided_agrees_with_a_loop_over_candidates(rng):
    from probrob.arm.slam.features import hamming, match_guided

    train = rng.integers(0, 256, (300, 32), dtype=np.uint8)
    train_uv = rng.uniform(0, 320, (300, 2))
    pick = rng.permutation(300)[:120]
    query = train[pick].copy()
    query[rng.random(query.shape) < 0.03] ^= np.uint8(4)
    query_uv = train_uv[pick] + rng.normal(0, 3, (120, 2))
    query_uv[:10] += 100                                  # predicted far away: no true partner
    qi, ti = match_guided(query_uv, query, train_uv, train, 12.0, max_candidates=300)
    bits = np.unpackbits(query[:, None, :] ^ train[None, :, :], axis=2).sum(axis=2)
    np.testing.assert_array_equal(hamming(query[:5], train[:5]), bits[np.arange(5), np.arange(5)])
    expected = {}
    for i in range(len(query)):
        near = np.flatnonzero(np.linalg.norm(train_uv - query_uv[i], axis=1) <= 12.0)
        if near.size == 0:
            continue
        d = np.sort(bits[i, near])
        j = near[np.argmin(bits[i, near])]
        if (near.size == 1 or d[0] < 0.8 * d[1]) and d[0] <= 64:
            if j not in expected or bits[i, j] < bits[expected[j], j]:
                expected[j] = i
    assert sorted(zip(qi.tolist(), ti.tolist())) == sorted((i, j) for j, i in expected.items())
    assert {(i, j) for i, j in zip(qi, ti) if i >= 10} <= {(i, pick[i]) for i in range(120)}


def test_hamming_table_fallback_agrees(rng, monkeypatch):
    from probrob.arm.slam import features

    a = rng.integers(0, 256, (50, 32), dtype=np.uint8)
    b = rng.integers(0, 256, (50, 32), dtype=np.uint8)
    fast = features.hamming(a, b)
    monkeypatch.delattr(np, "bitwise_count", raising=False)
    np.testing.assert_array_equal(features.hamming(a, b), fast)
    np.testing.assert_array_equal(fast, np.unpackbits(a ^ b, axis=1).sum(axis=1))
