"""``probrob exercise new ID``: the folder of a new exercise, ready to grade and to edit.

The folder holds ``exercise.toml``, ``stub.py`` (the task with its equation and a body that
raises ``NotImplementedError``), ``reference.py`` (the instructor's solution, named in
``exercise.toml`` as ``reference.py:<function>``) and ``test_<id>.py`` (tests through the
``exercise_impl`` and ``exercise_reference`` fixtures, with per-test points). The
placeholder task is a weighted mean, so that the new exercise grades at once (its tests pass
on the reference and fail on the stub); replace the four files' task with yours.
"""

from __future__ import annotations

import keyword
from pathlib import Path

__all__ = ["new_exercise"]

_TOML = '''# The exercise's id is its folder's name. Read by probrob.exercises.catalog (tomllib).
title = "{title}"
function = "{function}"
reference = "reference.py:{function}"
'''

_DOC = '''"""Exercise {id}: {title}.

Replace this task with yours: state the equation, its source (authors, title, equation
number) and what the tests check. The placeholder is the weighted mean of samples x_i with
weights w_i >= 0:

    x_bar = sum_i w_i x_i / sum_i w_i

What the tests check
--------------------
* agreement with the reference and with ``numpy.average`` (2 points);
* weights that are all equal give the plain mean; scaling the weights changes nothing;
* ``ValueError`` for weights that are negative or sum to zero, and for shapes that differ.

Run ``probrob exercise check {id} DIR`` to grade your file ``DIR/{id}.py``.
"""

import numpy as np
'''

_STUB = _DOC + '''

def {function}(x, w):
    """The weighted mean of ``x`` with weights ``w`` (arrays of shape (n,))."""
    raise NotImplementedError("write {function} (see the module docstring)")
'''

_REFERENCE = _DOC + '''

def {function}(x, w):
    """The weighted mean of ``x`` with weights ``w`` (arrays of shape (n,))."""
    x, w = np.asarray(x, dtype=float), np.asarray(w, dtype=float)
    if x.shape != w.shape or x.ndim != 1:
        raise ValueError(f"x, w: expected two arrays of the same shape (n,), got {{x.shape}} and {{w.shape}}")
    if np.any(w < 0) or not w.sum() > 0:
        raise ValueError("w: expected weights >= 0 with a positive sum")
    return float(np.sum(w * x) / np.sum(w))    # sum_i w_i x_i / sum_i w_i
'''

_TESTS = '''"""Grading tests of {id}: ``exercise_impl`` is the function under test.

Points: ``@pytest.mark.points(n)`` on a test (default 1); ``check`` prints the points.
"""

import numpy as np
import pytest


@pytest.fixture
def rng():
    return np.random.default_rng(20260101)


@pytest.mark.points(2)
def test_agrees_with_the_reference(exercise_impl, exercise_reference, rng):
    """The result equals the reference's on random samples and weights."""
    x, w = rng.normal(size=50), rng.uniform(0.1, 2.0, size=50)
    np.testing.assert_allclose(exercise_impl(x, w), exercise_reference(x, w), rtol=1e-12)


def test_agrees_with_numpy(exercise_impl, rng):
    """sum_i w_i x_i / sum_i w_i is numpy.average(x, weights=w)."""
    x, w = rng.normal(size=20), rng.uniform(0.0, 1.0, size=20)
    np.testing.assert_allclose(exercise_impl(x, w), np.average(x, weights=w), rtol=1e-12,
                               err_msg="divide by the sum of the weights")


def test_equal_weights_give_the_mean(exercise_impl, rng):
    """Equal weights: the plain mean."""
    x = rng.normal(size=7)
    np.testing.assert_allclose(exercise_impl(x, np.full(7, 3.0)), np.mean(x), rtol=1e-12)


def test_scaled_weights_change_nothing(exercise_impl, rng):
    """Only the weights' ratios matter."""
    x, w = rng.normal(size=9), rng.uniform(0.1, 1.0, size=9)
    np.testing.assert_allclose(exercise_impl(x, 10 * w), exercise_impl(x, w), rtol=1e-12)


@pytest.mark.parametrize("x, w", [([1.0, 2.0], [-1.0, 2.0]), ([1.0, 2.0], [0.0, 0.0]),
                                  ([1.0, 2.0], [1.0])], ids=["negative", "zero-sum", "shapes"])
def test_bad_input_raises_value_error(exercise_impl, x, w):
    """Bad weights or shapes raise ValueError."""
    with pytest.raises(ValueError):
        exercise_impl(np.asarray(x), np.asarray(w))
'''


def new_exercise(exercise_id: str, exercises_dir: str | Path = ".", *, function: str | None = None,
                 title: str | None = None) -> Path:
    """Write the folder ``exercises_dir/<exercise_id>/`` of a new exercise; return it.

    Raises
    ------
    ValueError
        If ``exercise_id`` or ``function`` is not a Python identifier, or the folder exists.
    """
    function = function or exercise_id
    for name, value in (("exercise_id", exercise_id), ("function", function)):
        if not value.isidentifier() or keyword.iskeyword(value):
            raise ValueError(f"{name}: expected a Python identifier (the student's file is "
                             f"<id>.py), got {value!r}")
    folder = Path(exercises_dir) / exercise_id
    if folder.exists():
        raise ValueError(f"exercises_dir: {folder} already exists; not overwriting an exercise")
    title = title or f"{exercise_id} (weighted mean placeholder: replace with your task)"
    fields = {"id": exercise_id, "function": function, "title": title.replace('"', "'")}
    folder.mkdir(parents=True)
    (folder / "exercise.toml").write_text(_TOML.format(**fields), encoding="utf-8")
    (folder / "stub.py").write_text(_STUB.format(**fields), encoding="utf-8")
    (folder / "reference.py").write_text(_REFERENCE.format(**fields), encoding="utf-8")
    (folder / f"test_{exercise_id}.py").write_text(_TESTS.format(**fields), encoding="utf-8")
    return folder
