"""Grading tests of the error_split exercise.

Run by ``probrob exercise check error_split DIR`` (the student's ``DIR/error_split.py``) and
by CI on the reference. ``exercise_impl`` is the function under test.
"""

import math

import numpy as np
import pytest


@pytest.fixture
def split(exercise_impl):
    return exercise_impl


@pytest.fixture
def rng():
    return np.random.default_rng(20260506)


def _joint_errors(rng, n=200, m=6):
    """Joint errors (rad) with a bias per joint and noise, like a run of Table I."""
    return rng.normal(0.0, 0.004, m) + rng.normal(0.0, 0.002, (n, m))


def test_agrees_with_probrob(split, exercise_reference, rng):
    e = _joint_errors(rng)
    for scale in (1.0, 1e3):
        got, want = split(e, scale), exercise_reference(e, scale)
        for name in ("rms", "bias", "std"):
            np.testing.assert_allclose(getattr(got, name), getattr(want, name), rtol=1e-12,
                                       err_msg=f"{name} differs from probrob's error_split")
        assert got.n_samples == want.n_samples == 200
        assert got.ddof == 1


def test_agrees_with_numpy(split, rng):
    e = _joint_errors(rng, 50, 3)
    out = split(e)
    np.testing.assert_allclose(out.rms, np.sqrt(np.mean(e ** 2, axis=0)), rtol=1e-12)
    np.testing.assert_allclose(out.bias, np.mean(e, axis=0), rtol=1e-12)
    np.testing.assert_allclose(out.std, np.std(e, axis=0, ddof=1), rtol=1e-12,
                               err_msg="eq. (6) divides by n - 1 (np.std(..., ddof=1))")


def test_agrees_with_loop(split):
    """Eqs. (3), (5), (6) written out sample by sample."""
    e = [0.5, -1.0, 2.0, 3.5, 0.0]
    n = len(e)
    mu = sum(e) / n
    sigma = math.sqrt(sum((x - mu) ** 2 for x in e) / (n - 1))
    rms = math.sqrt(sum(x * x for x in e) / n)
    out = split(e)
    np.testing.assert_allclose([out.rms, out.bias, out.std], [rms, mu, sigma], rtol=1e-12)


def test_rms_is_bias_and_spread(split, rng):
    e = _joint_errors(rng, 37, 4)
    out = split(e)
    n = e.shape[0]
    np.testing.assert_allclose(np.square(out.rms),
                               np.square(out.bias) + np.square(out.std) * (n - 1) / n, rtol=1e-10,
                               err_msg="e_RMS^2 = e_mu^2 + e_sigma^2 (n - 1) / n")


def test_scale(split, rng):
    e = _joint_errors(rng, 20, 2)
    one, milli = split(e), split(e, 1e3)
    for name in ("rms", "bias", "std"):
        np.testing.assert_allclose(getattr(milli, name), 1e3 * np.asarray(getattr(one, name)),
                                   rtol=1e-12, err_msg=f"scale must multiply {name}")


def test_constant_error_is_all_bias(split):
    """A calibration offset: every sample off by the same amount."""
    out = split(np.tile([0.003, -0.002], (40, 1)), 1e3)
    np.testing.assert_allclose(out.bias, [3.0, -2.0], rtol=1e-12)
    np.testing.assert_allclose(out.rms, [3.0, 2.0], rtol=1e-12)
    np.testing.assert_allclose(out.std, [0.0, 0.0], atol=1e-9)


def test_bias_is_signed(split):
    out = split([-1.0, -2.0, -3.0])
    np.testing.assert_allclose(out.bias, -2.0)
    assert out.rms > 0 and out.std > 0


def test_output_types(split, rng):
    one = split(rng.normal(size=10))
    for name in ("rms", "bias", "std"):
        assert np.ndim(getattr(one, name)) == 0, f"1-D errors: {name} must be a float"
        assert isinstance(float(getattr(one, name)), float)
    many = split(rng.normal(size=(10, 6)))
    for name in ("rms", "bias", "std"):
        assert np.shape(getattr(many, name)) == (6,), f"2-D errors: {name} must have shape (6,)"


def test_input_not_changed(split, rng):
    e = _joint_errors(rng)
    e0 = e.copy()
    split(e, 1e3)
    np.testing.assert_array_equal(e, e0, err_msg="errors was modified in place (scaled?)")


@pytest.mark.parametrize("errors", [
    [1.0, np.nan, 2.0],
    [[1.0, 2.0], [np.inf, 0.0]],
    np.zeros((3, 2, 2)),
    [0.5],
    [[0.5, 0.1]],
    np.float64(0.5),
], ids=["nan", "inf", "3-D", "one-sample", "one-row", "0-D"])
def test_bad_input_raises_value_error(split, errors):
    with pytest.raises(ValueError):
        split(errors)
