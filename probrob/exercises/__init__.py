"""Student exercises: a kernel to write, graded by pytest against the library's own.

Each exercise is a folder ``probrob/exercises/<id>/`` holding

* ``stub.py`` -- the file a student copies and edits: the task and its equations in the
  module docstring, the function with its signature, ``raise NotImplementedError``;
* ``test_<id>.py`` -- the tests that grade it. They ask probrob's pytest plugin for the
  function (fixture ``exercise_impl``), so the same tests run on the reference kernel and on
  the student's file. They grade properties and agreement with the library kernel and
  with an independent computation, never one random stream.

The folders ship inside the package, so ``probrob exercise check`` works from a pip install.

Examples
--------
>>> [ex.id for ex in list_exercises()][:4]
['bayes_update', 'low_variance_resampling', 'eigenspace_distance', 'pomdp_two_camera_update']
"""

from __future__ import annotations

import ast
import importlib
import os
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Sequence

__all__ = ["Exercise", "list_exercises", "get_exercise", "start_exercise", "check_exercise"]

_HERE = Path(__file__).resolve().parent


@dataclass(frozen=True)
class Exercise:
    """One registered exercise.

    Attributes
    ----------
    id : str
        Identifier used on the command line (also the folder and the student's file name).
    title : str
        One line for ``probrob exercise list``.
    function : str
        Name of the function the student writes.
    reference : str
        ``"module:attribute"`` of the library kernel the tests hold the student to.
    """

    id: str
    title: str
    function: str
    reference: str

    @property
    def folder(self) -> Path:
        """The exercise's folder inside the installed package."""
        return _HERE / self.id

    @property
    def stub_path(self) -> Path:
        """The untouched stub (``stub.py``)."""
        return self.folder / "stub.py"

    @property
    def test_path(self) -> Path:
        """The pytest file that grades the exercise."""
        return self.folder / f"test_{self.id}.py"

    @property
    def student_filename(self) -> str:
        """Name of the student's copy: ``<id>.py``."""
        return f"{self.id}.py"

    @property
    def description(self) -> str:
        """The task as the stub states it (its module docstring)."""
        tree = ast.parse(self.stub_path.read_text(encoding="utf-8"))
        return ast.get_docstring(tree) or self.title

    def reference_function(self) -> Callable[..., Any]:
        """Import and return the library's reference kernel."""
        module_name, attr = self.reference.split(":")
        return getattr(importlib.import_module(module_name), attr)


_REGISTRY: tuple[Exercise, ...] = (
    Exercise(
        id="bayes_update",
        title="Discrete Bayes filter measurement update in log space (Thrun Table 4.1)",
        function="discrete_bayes_update",
        reference="probrob.corridor.kernels:discrete_bayes_update",
    ),
    Exercise(
        id="low_variance_resampling",
        title="Low-variance (systematic) resampling of a particle set (Thrun Table 4.4)",
        function="systematic_resample",
        reference="probrob.core.resampling:systematic_resample",
    ),
    Exercise(
        id="eigenspace_distance",
        title="Eigenspace projection of an image and its distance to every state (Gechter et al., Section 2)",
        function="eigenspace_distances",
        reference="probrob.localization.space_model:eigenspace_distances",
    ),
    Exercise(
        id="pomdp_two_camera_update",
        title="Grid POMDP belief update with two cameras, O ~ 1/d, in log space (Gechter et al., eqs. 1, 3)",
        function="pomdp_two_camera_update",
        reference="probrob.localization.kernels:two_camera_belief_update",
    ),
    Exercise(
        id="cosine_codebook_likelihood",
        title="Codebook likelihood of the multi-view RBPF: cosine similarity, P(R|T,Z) by the mapping Phi, P(Z|T) as the sum (Naik et al. 2022)",
        function="rotation_likelihood",
        reference="probrob.tracking.kernels:rotation_likelihood",
    ),
    Exercise(
        id="marginal_resampling",
        title="Histogram Bayes update and low-variance resampling of translation particles by their marginals (Naik et al. 2022)",
        function="resample_by_marginals",
        reference="probrob.tracking.kernels:resample_by_marginals",
    ),
    Exercise(
        id="translation_expectation",
        title="Translation expectation: weighted mean if Henze-Zirkler finds the particles unimodal, else the best particle (Naik et al. 2022)",
        function="translation_expectation",
        reference="probrob.tracking.kernels:translation_expectation",
    ),
    Exercise(
        id="projective_association",
        title='"Project and walk" data association between two depth views, 3x3 neighbourhood (Wang et al. 2015, Algorithm 1)',
        function="projective_associate",
        reference="probrob.cooperative.kernels:projective_associate",
    ),
    Exercise(
        id="point_to_plane_step",
        title="One point-to-plane Gauss-Newton step with the six SE(3) generators (Wang et al. 2015, Algorithm 1)",
        function="point_to_plane_update",
        reference="probrob.cooperative.kernels:point_to_plane_update",
    ),
    Exercise(
        id="lm_step",
        title="Levenberg-Marquardt step of the eye-in-hand arm's inverse kinematics (seed 002, eq. 1)",
        function="lm_step",
        reference="probrob.arm.kernels:lm_step",
    ),
    Exercise(
        id="error_split",
        title="RMS error split into bias and standard deviation (seed 002, eqs. 3, 5, 6)",
        function="error_split",
        reference="probrob.arm.metrics:error_split",
    ),
    Exercise(
        id="geometric_jacobian",
        title="Analytic geometric Jacobian of a DH arm, against central differences (IRB 120)",
        function="geometric_jacobian",
        reference="probrob.geometry.jacobian:geometric_jacobian",
    ),
    Exercise(
        id="blur_indicator",
        title="Blur fault indicator: Laplacian variance, gradient energy or edge sharpness on the expected region (seed 003)",
        function="blur_indicator",
        reference="probrob.recovery.indicators:blur_indicator",
    ),
    Exercise(
        id="recovery_decision",
        title="Reliable enough to grasp? The decision from the fault indicators and the localisation (seed 003, Fig. 7)",
        function="decide",
        reference="probrob.recovery.planner:decide",
    ),
)


def list_exercises() -> tuple[Exercise, ...]:
    """Every registered exercise, in course order."""
    return _REGISTRY


def get_exercise(exercise_id: str) -> Exercise:
    """The exercise called ``exercise_id``.

    Raises
    ------
    ValueError
        If no exercise has that id (the message lists the known ids).
    """
    for exercise in _REGISTRY:
        if exercise.id == exercise_id:
            return exercise
    known = ", ".join(ex.id for ex in _REGISTRY)
    raise ValueError(f"exercise: expected one of {known}, got {exercise_id!r}")


def start_exercise(exercise_id: str, dest_dir: str | os.PathLike) -> Path:
    """Copy the exercise's stub to ``dest_dir/<id>.py`` for the student to edit.

    ``dest_dir`` is created if it does not exist.

    Returns
    -------
    Path
        The student's new file.

    Raises
    ------
    ValueError
        If the id is unknown, if ``dest_dir`` is an existing file, or if
        ``dest_dir/<id>.py`` already exists (a student's work is never overwritten).
    """
    exercise = get_exercise(exercise_id)
    dest_dir = Path(dest_dir)
    if dest_dir.exists() and not dest_dir.is_dir():
        raise ValueError(f"dest_dir: expected a folder, got the file {dest_dir}")
    target = dest_dir / exercise.student_filename
    if target.exists():
        raise ValueError(f"dest_dir: {target} already exists; not overwriting a student's work "
                         "(move it away or choose another folder)")
    dest_dir.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(exercise.stub_path, target)
    return target


def check_exercise(exercise_id: str, student_dir: str | os.PathLike, *,
                   pytest_args: Sequence[str] = ()) -> int:
    """Grade the student's ``student_dir/<id>.py`` with the exercise's tests.

    Runs ``pytest.main`` in this process on the exercise's test file with
    ``--probrob-impl=student --probrob-student-dir=student_dir`` and returns its exit code
    (0 when every test passes, 1 when some fail; see ``pytest.ExitCode``).

    Parameters
    ----------
    exercise_id : str
    student_dir : path-like
        The folder ``start_exercise`` copied the stub into.
    pytest_args : sequence of str, optional
        Extra pytest arguments, e.g. ``("-q",)`` or ``("-x",)``.

    Raises
    ------
    ValueError
        If the id is unknown or ``student_dir/<id>.py`` does not exist.
    """
    import pytest

    exercise = get_exercise(exercise_id)
    student_dir = Path(student_dir).resolve()
    student_file = student_dir / exercise.student_filename
    if not student_file.is_file():
        raise ValueError(f"student_dir: expected the file {student_file}; start the exercise "
                         f"with `probrob exercise start {exercise_id} {student_dir}`")
    args = [str(exercise.test_path), "--probrob-impl=student",
            f"--probrob-student-dir={student_dir}", "-p", "no:cacheprovider",
            f"--rootdir={exercise.folder}",
            # probrob is imported before pytest starts, so the entry-point plugin's package
            # cannot be assertion-rewritten; the test file itself still is
            "-W", "ignore:Module already imported:pytest.PytestAssertRewriteWarning",
            *pytest_args]
    if os.environ.get("PYTEST_DISABLE_PLUGIN_AUTOLOAD"):
        # the plugin normally comes in through its pytest11 entry point; registering it a
        # second time with -p would raise, so only name it when autoloading is off
        args[1:1] = ["-p", "probrob.testing.plugin"]
    return int(pytest.main(args))
