"""The default blur measure, the edge step sharpness: it measures the edge width, not the
scene's edge profile (a thin dark side face between a bright top face and the floor)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage

from probrob.recovery.indicators import (EDGE_STEP, BlurMeasure, EdgeStepMeasure, FaultKind, IndicatorContext,
                                         Thresholds, blur_indicator, edge_step_sharpness,
                                         run_indicators)
from probrob.recovery.localisation import Localisation, LocalisationStatus
from probrob.recovery.render import add_noise


@pytest.fixture
def rng():
    return np.random.default_rng(20261214)


def _profile_image(rng, strip_px=3, size=160):
    """A rotated bright top face (200), a thin dark side face (30) of ``strip_px``, the floor (120)."""
    a = rng.uniform(0.2, 1.2)
    sub = 4                                                              # area-sampled edges (no aliasing)
    yy, xx = (np.mgrid[:size * sub, :size * sub] + 0.5) / sub - 0.5
    d = (xx - size / 2) * np.cos(a) + (yy - size / 2) * np.sin(a)        # signed distance to the top's edge
    hi = np.where(d < 0, 200.0, np.where(d < strip_px, 30.0, 120.0))
    return hi.reshape(size, sub, size, sub).mean(axis=(1, 3))


def _loop_edge_step(g, reach=5):
    """The measure written out pixel by pixel with scipy's bilinear sampling (no OpenCV)."""
    f = g.astype(np.float64)
    gy, gx = np.gradient(f)
    mag = np.hypot(gx, gy)[1:-1, 1:-1]
    gx, gy = gx[1:-1, 1:-1], gy[1:-1, 1:-1]
    thr = max(0.5 * np.percentile(mag, 99.5), 4.0)
    ratios = []
    for i in range(mag.shape[0]):
        for j in range(mag.shape[1]):
            v = mag[i, j]
            if v < thr:
                continue
            ang = np.arctan2(gy[i, j], gx[i, j]) % np.pi
            dy, dx = [(0, 1), (1, 1), (1, 0), (1, -1)][int(np.round(ang / (np.pi / 4))) % 4]
            nb = [mag[i + s * dy, j + s * dx] if 0 <= i + s * dy < mag.shape[0] and 0 <= j + s * dx < mag.shape[1]
                  else 0.0 for s in (1, -1)]
            if v < max(nb):
                continue
            n = np.array([gx[i, j], gy[i, j]]) / v
            ks = np.arange(reach + 1)
            up = [(i + 1 + k * n[1], j + 1 + k * n[0]) for k in ks]
            dn = [(i + 1 - k * n[1], j + 1 - k * n[0]) for k in ks]
            hi = ndimage.map_coordinates(f, np.array(up).T, order=1, mode="nearest").max()
            lo = ndimage.map_coordinates(f, np.array(dn).T, order=1, mode="nearest").min()
            if hi - lo > 0:
                ratios.append(v / (hi - lo))
    return float(np.median(ratios)) if ratios else 0.0


def test_a_thin_dark_side_face_is_two_sharp_steps(rng):
    g = np.clip(add_noise(_profile_image(rng), 1.0, 1), 0, 255).astype(np.uint8)
    assert edge_step_sharpness(g) > 0.4, "a sharp profile is sharp whatever its shape"
    r = blur_indicator(g)
    assert r.fault is FaultKind.BLUR and not r.faulty and r.value == edge_step_sharpness(g)


@pytest.mark.parametrize("sigma", [2.0, 3.0])
def test_a_blurred_step_gives_one_over_sigma_sqrt_2pi(sigma):
    x = np.tile(np.r_[np.full(40, 50.0), np.full(40, 200.0)], (60, 1))
    g = np.round(ndimage.gaussian_filter(x, sigma, mode="nearest")).astype(np.uint8)
    np.testing.assert_allclose(edge_step_sharpness(g, reach=8), 1.0 / (sigma * np.sqrt(2 * np.pi)), rtol=0.08)
    assert blur_indicator(g).faulty


def test_sharp_step_gives_one_half():
    x = np.tile(np.r_[np.full(20, 50), np.full(20, 200)], (30, 1)).astype(np.uint8)
    np.testing.assert_allclose(edge_step_sharpness(x), 0.5, rtol=1e-12)


@pytest.mark.parametrize("sigma", [0.0, 1.2, 2.5])
def test_vectorised_agrees_with_a_pixel_loop(rng, sigma):
    img = _profile_image(rng, strip_px=2, size=48)
    img = ndimage.gaussian_filter(img, sigma) if sigma else img
    g = np.clip(add_noise(img, 1.0, 3), 0, 255).astype(np.uint8)
    np.testing.assert_allclose(edge_step_sharpness(g), _loop_edge_step(g), rtol=1e-5)


def test_falls_with_the_blur_of_the_profile(rng):
    img = _profile_image(rng)
    values = [edge_step_sharpness(np.round(ndimage.gaussian_filter(img, s) if s else img).astype(np.uint8))
              for s in (0.0, 1.0, 1.5, 2.5, 4.0)]
    assert all(a > b for a, b in zip(values, values[1:])), values


def test_run_indicators_uses_the_edge_step_measure(rng):
    g = np.clip(add_noise(_profile_image(rng), 1.0, 2), 0, 255).astype(np.uint8)
    img = np.zeros((480, 640), np.uint8) + 120
    img[160:320, 240:400] = g
    ctx = IndicatorContext((640, 480), (240, 160, 160, 160), None)
    loc = Localisation(LocalisationStatus.TOO_FEW_LINES, "test", np.zeros((0, 2, 2)), (), -1, None)
    blur = [r for r in run_indicators(img, loc, ctx) if r.fault is FaultKind.BLUR]
    assert len(blur) == 1 and blur[0] == blur_indicator(img, ctx, Thresholds(), EDGE_STEP)
    assert not blur[0].faulty
    assert blur_indicator(img, ctx, Thresholds(), BlurMeasure.EDGE_SHARPNESS).value < blur[0].value


def test_bad_measures_raise():
    g = np.tile(np.r_[np.full(20, 50), np.full(20, 200)], (30, 1)).astype(np.uint8)
    for bad in (None, "edge step sharpness", EdgeStepMeasure(reach=0), EdgeStepMeasure(reach=2.5)):
        with pytest.raises(ValueError, match="measure"):
            blur_indicator(g, None, Thresholds(), bad)
