"""The recovery camera's optics against their formulas (no pybullet)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from probrob.recovery.evaluation import DEFAULT_DIST, DEFAULT_K
from probrob.sim.recovery.camera import (LensModel, blinn_phong_specular, circle_of_confusion, defocus, disc_kernel,
                                        exposure_image, normals_from_depth, render_intrinsics, sensor_maps,
                                        undistort_rays)


@pytest.fixture
def rng():
    return np.random.default_rng(20261214)


def test_exposure_scales_with_gain_and_aperture_area_and_saturates(rng):
    L = rng.uniform(0, 200, (20, 30))
    np.testing.assert_allclose(exposure_image(L, 1.0, 4.0), L)
    np.testing.assert_allclose(exposure_image(L, 0.5, 2.0), np.clip(2.0 * L, 0, 255))       # 0.5 (4/2)^2
    g = exposure_image(L, 3.0, 4.0)
    np.testing.assert_allclose(g, np.minimum(3.0 * L, 255.0))
    assert g.max() == 255.0 and np.any(3 * L > 255)


def test_circle_of_confusion_agrees_with_the_lens_equation(rng):
    f, N = 0.016, 2.8
    d = rng.uniform(0.2, 2.0, 50)
    for d_f in (0.3, 0.55, 1.5):
        v, v_f = f * d / (d - f), f * d_f / (d_f - f)                 # 1/f = 1/d + 1/v
        expected = (f / N) * np.abs(v - v_f) / v                        # similar triangles behind the lens
        np.testing.assert_allclose(circle_of_confusion(d, d_f, N, f), expected, rtol=1e-9)
    assert circle_of_confusion(0.55, 0.55, N, f) == 0.0
    with pytest.raises(ValueError, match="focus"):
        circle_of_confusion(d, 0.01, N, f)


def test_disc_kernel_is_a_normalised_disc():
    for r in (1.0, 2.5, 6.0):
        k = disc_kernel(r).astype(np.float64)
        assert k.sum() == pytest.approx(1.0, abs=1e-6)
        n = k.shape[0] // 2
        # covered area in pixels (the kernel's peak is 1 / area)
        assert 1.0 / k[n, n] == pytest.approx(np.pi * r * r, rel=0.06)
        v, u = np.mgrid[-n:n + 1, -n:n + 1]
        np.testing.assert_allclose(k, k.T, atol=1e-7)
        assert np.all(k[np.hypot(u, v) > r + 0.75] == 0)


def test_defocus_uses_each_pixels_own_disc(rng):
    img = np.zeros((60, 80))
    img[:, 40:] = 200.0
    img += rng.normal(0, 1, img.shape)
    coc = np.zeros(img.shape)
    coc[:30] = 6.0                                                       # top half: radius 3 px
    out = defocus(img, coc, step_px=0.25)
    ref = cv2.filter2D(img.astype(np.float32), -1, disc_kernel(3.0), borderType=cv2.BORDER_REPLICATE)
    np.testing.assert_allclose(out[:30], ref[:30], rtol=1e-5, atol=1e-4)
    np.testing.assert_allclose(out[30:], img[30:])                      # in focus: untouched
    # the blurred edge rises over the disc's diameter: 2 r = 6 px from 0 to 200
    row = out[10]
    assert row[36] == pytest.approx(0.0, abs=3) and row[43] == pytest.approx(200.0, abs=3)
    assert 20 < row[39] < 180


def _loop_specular(P, n, lp, ks, al, I):
    out = np.zeros(P.shape[:-1])
    for idx in np.ndindex(*P.shape[:-1]):
        p, m = P[idx], n[idx]
        if not np.all(np.isfinite(m)):
            continue
        l = (lp - p) / np.linalg.norm(lp - p)
        v = -p / np.linalg.norm(p)
        h = (l + v) / np.linalg.norm(l + v)
        if m @ l > 0:
            out[idx] = ks[idx] * I * 255.0 * max(0.0, float(m @ h)) ** al[idx]
    return out


def test_blinn_phong_agrees_with_a_per_pixel_loop(rng):
    P = np.concatenate([rng.uniform(-0.2, 0.2, (12, 9, 2)), rng.uniform(0.4, 0.8, (12, 9, 1))], axis=-1)
    n = rng.normal(size=(12, 9, 3))
    n[..., 2] = -np.abs(n[..., 2])                                        # mostly facing the camera
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    n[0, 0] = np.nan
    ks = rng.uniform(0, 3, (12, 9))
    al = rng.uniform(1, 200, (12, 9))
    lp = np.array([0.3, -0.4, 0.1])
    S = blinn_phong_specular(P, n, lp, ks, al, 0.7)
    np.testing.assert_allclose(S, _loop_specular(P, n, lp, ks, al, 0.7), rtol=1e-10, atol=1e-12)
    assert S[0, 0] == 0.0 and S.max() > 0
    # a mirror configuration peaks at k_s I 255
    p = np.array([0.0, 0.0, 0.5])
    assert blinn_phong_specular(p, [0, 0, -1.0], [0, 0, 0.0], 2.0, 500.0, 1.0) == pytest.approx(2 * 255.0)


def test_normals_from_depth_recover_a_plane():
    K = np.array([[400.0, 0, 40], [0, 400, 30], [0, 0, 1]])
    n_true = np.array([0.3, -0.2, -1.0])
    n_true /= np.linalg.norm(n_true)
    v, u = np.mgrid[0:60, 0:80].astype(float)
    rays = np.stack([(u - 40) / 400, (v - 30) / 400, np.ones_like(u)], -1)
    d0 = -0.5                                                             # n . P = d0: the plane
    depth = d0 / (rays @ n_true)
    P, N = normals_from_depth(depth, K)
    ok = np.isfinite(N[..., 0])
    assert ok.sum() > 0.9 * (56 * 76)
    np.testing.assert_allclose(N[ok], np.broadcast_to(n_true, N[ok].shape), atol=5e-5)       # float32
    np.testing.assert_allclose(P[..., 2], depth, rtol=1e-6)
    labels = np.zeros(depth.shape, int)
    labels[:, 50:] = 1
    _, N2 = normals_from_depth(depth, K, labels)
    assert np.all(np.isnan(N2[:, 48:52, 0])) and np.isfinite(N2[30, 40, 0])


def test_the_sensor_maps_invert_the_distorted_projection(rng):
    lens = LensModel(DEFAULT_K, DEFAULT_DIST, (640, 480), supersample=2)
    Kr, (W, H) = render_intrinsics(lens)
    mx, my = sensor_maps(lens, Kr)
    # a ray imaged by OpenCV's distorted model at m lands at K_render [x, y, 1] in the ideal image
    pts = np.column_stack([rng.uniform(-0.4, 0.4, 30), rng.uniform(-0.3, 0.3, 30), np.ones(30)])
    m, _ = cv2.projectPoints(pts, np.zeros(3), np.zeros(3), DEFAULT_K, DEFAULT_DIST)
    m = m.reshape(-1, 2)
    keep = (m[:, 0] > 1) & (m[:, 0] < 638) & (m[:, 1] > 1) & (m[:, 1] < 478)
    ideal = pts[keep, :2] * [Kr[0, 0], Kr[1, 1]] + Kr[:2, 2]
    i, j = 2 * m[keep, 0] + 0.5, 2 * m[keep, 1] + 0.5                   # supersampled sensor grid
    sx = cv2.remap(mx, i.astype(np.float32).reshape(1, -1), j.astype(np.float32).reshape(1, -1), cv2.INTER_LINEAR)
    sy = cv2.remap(my, i.astype(np.float32).reshape(1, -1), j.astype(np.float32).reshape(1, -1), cv2.INTER_LINEAR)
    np.testing.assert_allclose(np.column_stack([sx.ravel(), sy.ravel()]), ideal, atol=0.05)
    assert mx.min() >= 0 and my.min() >= 0 and mx.max() <= W - 1 and my.max() <= H - 1
    r = undistort_rays(m, DEFAULT_K, DEFAULT_DIST)
    np.testing.assert_allclose(r, pts[:, :2], atol=1e-9)


def test_lens_model_rejects_bad_parameters():
    with pytest.raises(ValueError, match="dist"):
        LensModel(DEFAULT_K, [0.1, 0.2], (640, 480))
    with pytest.raises(ValueError, match="focal_length_m"):
        LensModel(DEFAULT_K, DEFAULT_DIST, (640, 480), focal_length_m=-1.0)
    with pytest.raises(ValueError, match="supersample"):
        LensModel(DEFAULT_K, DEFAULT_DIST, (640, 480), supersample=0)
