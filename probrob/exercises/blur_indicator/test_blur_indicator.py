"""Grading tests of the blur_indicator exercise.

Run by ``probrob exercise check blur_indicator DIR`` (the student's ``DIR/blur_indicator.py``)
and by CI on the reference. ``exercise_impl`` is the function under test. The images are
flat-shaded renders of the course's workpieces (``probrob.recovery.render``), defocused by a
Gaussian and with sensor noise, as the synthetic perception makes them.
"""

import math

import cv2
import numpy as np
import pytest
from scipy import ndimage

from probrob.recovery.indicators import BlurMeasure, FaultKind, IndicatorContext, IndicatorResult, Thresholds
from probrob.recovery.models import l_block, wedge
from probrob.recovery.render import add_noise, blur, render_model, scale_contrast
from probrob.recovery.views import view_pose

K = np.array([[800.0, 0.0, 322.0], [0.0, 805.0, 238.0], [0.0, 0.0, 1.0]])
REGION = (200, 110, 240, 260)
CTX = IndicatorContext((640, 480), REGION, 0.6)
MEASURES = list(BlurMeasure)
THRESHOLD_FIELD = {BlurMeasure.LAPLACIAN_VARIANCE: "min_sharpness",
                   BlurMeasure.GRADIENT_ENERGY: "min_gradient_energy",
                   BlurMeasure.EDGE_SHARPNESS: "min_edge_sharpness"}


@pytest.fixture
def indicator(exercise_impl):
    return exercise_impl


@pytest.fixture
def rng():
    return np.random.default_rng(20261214)


@pytest.fixture(scope="module")
def clean():
    m = l_block()
    return render_model(m, view_pose(m, [1.0, 0.6, 0.7], 0.6, roll=0.3), K, (640, 480))


def _noisy(img, seed=0, std=1.5):
    return add_noise(img, std, seed)


def _crop(img):
    x, y, w, h = REGION
    return img[y:y + h, x:x + w]


def _numpy_measures(g):
    """The three measures written out with numpy / scipy only (no OpenCV)."""
    f = g.astype(np.float64)
    lap = f[:-2, 1:-1] + f[2:, 1:-1] + f[1:-1, :-2] + f[1:-1, 2:] - 4.0 * f[1:-1, 1:-1]
    gy, gx = np.gradient(f)                         # central differences inside
    gx, gy = gx[1:-1, 1:-1], gy[1:-1, 1:-1]
    v = f.var()
    mag = np.hypot(gx, gy)
    local = (ndimage.maximum_filter(g, size=11, mode="nearest").astype(float)
             - ndimage.minimum_filter(g, size=11, mode="nearest"))[1:-1, 1:-1]
    strong = (mag >= max(0.5 * np.percentile(mag, 99.5), 4.0)) & (local > 0)
    edge = float(np.median(mag[strong] / local[strong])) if strong.any() else 0.0
    return {BlurMeasure.LAPLACIAN_VARIANCE: lap.var() / v, BlurMeasure.GRADIENT_ENERGY: np.mean(mag ** 2) / v,
            BlurMeasure.EDGE_SHARPNESS: edge}


@pytest.mark.parametrize("measure", MEASURES, ids=[m.name for m in MEASURES])
def test_agrees_with_probrob(indicator, exercise_reference, clean, measure):
    for part, sigma in [(0, 0.0), (0, 0.8), (0, 1.6), (0, 3.0), (1, 0.0), (1, 2.2)]:
        img = clean if part == 0 else render_model(wedge(), view_pose(wedge(), [0.3, -1, 1], 0.55), K, (640, 480))
        img = _noisy(blur(img, sigma), seed=part)
        for ctx in (CTX, None):
            got, want = indicator(img, ctx, Thresholds(), measure), exercise_reference(img, ctx, Thresholds(), measure)
            assert isinstance(got, IndicatorResult), f"expected an IndicatorResult, got {type(got).__name__}"
            assert got.fault is FaultKind.BLUR
            np.testing.assert_allclose(got.value, want.value, rtol=1e-9, atol=1e-12,
                                       err_msg=f"{measure.value} differs from probrob's at sigma {sigma}")
            assert got.threshold == want.threshold
            assert got.faulty == want.faulty


def test_measures_agree_with_numpy_scipy_and_opencv(indicator, clean):
    img = _noisy(blur(clean, 0.9))
    want = _numpy_measures(_crop(img))
    for measure in MEASURES:
        np.testing.assert_allclose(indicator(img, CTX, Thresholds(), measure).value, want[measure], rtol=1e-9,
                                   err_msg=f"{measure.value} of the expected region")
    f = _crop(img).astype(np.float64)                 # the stencil is OpenCV's and scipy's Laplacian
    lap_cv = cv2.Laplacian(f, cv2.CV_64F, ksize=1)[1:-1, 1:-1]
    lap_sp = ndimage.laplace(f)[1:-1, 1:-1]
    np.testing.assert_allclose(lap_cv, lap_sp, atol=1e-9)
    np.testing.assert_allclose(indicator(img, CTX, Thresholds(), BlurMeasure.LAPLACIAN_VARIANCE).value,
                               lap_cv.var() / f.var(), rtol=1e-9)


@pytest.mark.parametrize("measure", MEASURES, ids=[m.name for m in MEASURES])
def test_value_falls_as_blur_grows(indicator, clean, measure):
    values = [indicator(_noisy(blur(clean, s)), CTX, Thresholds(), measure).value for s in (0.0, 0.7, 1.5, 3.0)]
    assert all(a > b for a, b in zip(values, values[1:])), f"{measure.value} must fall with the blur: {values}"
    assert not indicator(_noisy(clean), CTX, Thresholds(), measure).faulty, "a sharp image is not blurred"
    assert indicator(_noisy(blur(clean, 3.0)), CTX, Thresholds(), measure).faulty, "sigma 3 px is blurred"


@pytest.mark.parametrize("measure", MEASURES, ids=[m.name for m in MEASURES])
def test_threshold_decides(indicator, clean, measure):
    img = _noisy(blur(clean, 1.0))
    value = indicator(img, CTX, Thresholds(), measure).value
    field = THRESHOLD_FIELD[measure]
    above = Thresholds(**{field: 1.01 * value})
    below = Thresholds(**{field: 0.99 * value})
    r_above, r_below = indicator(img, CTX, above, measure), indicator(img, CTX, below, measure)
    assert r_above.threshold == pytest.approx(1.01 * value) and r_above.faulty, (
        f"value below th.{field}: faulty")
    assert r_below.threshold == pytest.approx(0.99 * value) and not r_below.faulty, (
        f"value above th.{field}: not faulty")
    other = {f: 1e6 for f in THRESHOLD_FIELD.values() if f != field}
    assert indicator(img, CTX, Thresholds(**other, **{field: 0.99 * value}), measure).faulty is False, (
        f"{measure.value} must use th.{field}, not another measure's threshold")


def test_only_the_expected_region_counts(indicator, clean, rng):
    img = _noisy(blur(clean, 3.0))
    busy = img.copy()
    busy[:60, :] = rng.integers(0, 256, (60, 640), dtype=np.uint8)     # sharp texture outside the region
    for measure in MEASURES:
        a = indicator(img, CTX, Thresholds(), measure)
        b = indicator(busy, CTX, Thresholds(), measure)
        assert a.value == pytest.approx(b.value, rel=1e-12), f"{measure.value}: pixels outside the region count"
        assert b.faulty
        assert not indicator(busy, None, Thresholds(), measure).faulty, (
            "without a region the whole image (with its sharp texture) counts")
        whole = indicator(_crop(img).copy(), None, Thresholds(), measure)
        assert whole.value == pytest.approx(a.value, rel=1e-12)


def test_region_is_clipped_to_the_image(indicator, clean):
    img = _noisy(clean)
    ctx = IndicatorContext((640, 480), (-100, -50, 400, 300))                 # overhangs the top left
    for measure in MEASURES:
        got = indicator(img, ctx, Thresholds(), measure).value
        want = indicator(img[:250, :300].copy(), None, Thresholds(), measure).value
        assert got == pytest.approx(want, rel=1e-12), "clip the region to the image"
    tiny = IndicatorContext((640, 480), (638, 10, 50, 50))                    # 2 px wide once clipped
    for measure in MEASURES:
        assert indicator(img, tiny, Thresholds(), measure).value == pytest.approx(
            indicator(img, None, Thresholds(), measure).value, rel=1e-12), "a region under 3 px: the whole image"


def test_grey_and_bgr_agree_and_gain_is_ignored(indicator, clean):
    img = _noisy(blur(clean, 1.2))
    bgr = np.repeat(img[:, :, None], 3, axis=2)
    for measure in MEASURES:
        assert indicator(bgr, CTX, Thresholds(), measure).value == pytest.approx(
            indicator(img, CTX, Thresholds(), measure).value, rel=1e-12), "convert BGR to grey first"
    dim = scale_contrast(img, 0.5, -64.0)               # half the exposure: g / 2
    for measure in MEASURES:
        a = indicator(img, CTX, Thresholds(), measure).value
        b = indicator(dim, CTX, Thresholds(), measure).value
        assert b == pytest.approx(a, rel=0.1), f"{measure.value} must not depend on the exposure gain"


def test_flat_region_is_zero_and_faulty(indicator):
    flat = np.full((480, 640), 128, np.uint8)
    for measure in MEASURES:
        r = indicator(flat, CTX, Thresholds(), measure)
        assert r.fault is FaultKind.BLUR and r.value == 0.0 and r.faulty, f"{measure.value} of a flat region"


@pytest.mark.parametrize("image", [
    np.zeros((480, 640), np.uint8),
    np.full((480, 640), 255, np.uint8),
    np.full((480, 640), np.nan),
    np.zeros((240, 320), np.uint8) + 100,
    np.zeros((480, 640, 4), np.uint8) + 100,
    [[1, 2], [3, 4]],
], ids=["black", "saturated", "nan", "wrong-size", "four-channels", "not-an-array"])
def test_bad_image_is_a_verdict(indicator, image):
    for measure in MEASURES:
        r = indicator(image, CTX, Thresholds(), measure)
        assert isinstance(r, IndicatorResult)
        assert r.fault is FaultKind.BAD_IMAGE and r.faulty and math.isnan(r.value), (
            f"a bad image gives BAD_IMAGE with a NaN value, got {r}")


def test_wrong_measure_raises_value_error(indicator, clean):
    for measure in ("laplacian variance", 0, None):
        with pytest.raises(ValueError):
            indicator(clean, CTX, Thresholds(), measure)


def test_image_not_changed(indicator, clean):
    img = _noisy(blur(clean, 1.0))
    bgr = np.ascontiguousarray(np.repeat(img[:, :, None], 3, axis=2))
    img0, bgr0 = img.copy(), bgr.copy()
    for measure in MEASURES:
        indicator(img, CTX, Thresholds(), measure)
        indicator(bgr, CTX, Thresholds(), measure)
    np.testing.assert_array_equal(img, img0, err_msg="the image was modified")
    np.testing.assert_array_equal(bgr, bgr0, err_msg="the BGR image was modified")
