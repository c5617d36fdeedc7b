"""The pytest plugin behind probrob's exercises (entry point ``pytest11: probrob``).

An exercise test file (``probrob/exercises/<id>/test_<id>.py``) never imports the function
it grades. It asks for the ``exercise_impl`` fixture, and this plugin decides what it gets:

``--probrob-impl=reference`` (the default)
    the library's own kernel, e.g. ``probrob.corridor.kernels.discrete_bayes_update``;
``--probrob-impl=student``
    the function of the same name from the student's file ``<DIR>/<id>.py``, where ``DIR`` is
    ``--probrob-student-dir`` (the exercise's own stub, which raises ``NotImplementedError``,
    when no directory is given).

The exercise is the one whose folder holds the test file (its id is the folder's name, see
:mod:`probrob.exercises.catalog`), built in or from a plug-in. ``exercise`` is its record
and ``exercise_reference`` the library's kernel whatever ``--probrob-impl`` says (for tests
that compare the two). Loading this plugin costs nothing for ordinary test runs: the
catalog and the student's file are only read when a test asks for a fixture.

The plugin is loaded by its entry point in every pytest run. Do not also name it with
``-p probrob.testing.plugin`` (pluggy refuses a module registered twice); ``-p probrob``
is harmless, and with ``PYTEST_DISABLE_PLUGIN_AUTOLOAD`` set, ``-p probrob.testing.plugin``
is how to load it.

Example
-------
``pytest probrob/exercises/bayes_update --probrob-impl=student --probrob-student-dir=~/hw``
is what ``probrob exercise check bayes_update ~/hw`` runs.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable

import pytest

IMPLS = ("reference", "student")

_cache_key = pytest.StashKey[dict]()


def pytest_addoption(parser: pytest.Parser) -> None:
    group = parser.getgroup("probrob", "probrob exercises")
    group.addoption(
        "--probrob-impl", action="store", default="reference", choices=IMPLS,
        help="which implementation the exercise tests grade: the library's reference "
             "kernel (default) or the student's file",
    )
    group.addoption(
        "--probrob-student-dir", action="store", default=None, metavar="DIR",
        help="folder holding the student's <exercise id>.py (default: the untouched stub)",
    )


def pytest_configure(config: pytest.Config) -> None:
    config.stash[_cache_key] = {}
    config.addinivalue_line("markers", "points(n): the test is worth n points (default 1) when "
                                       "probrob grades the exercise")


def pytest_report_header(config: pytest.Config) -> str | None:
    impl = config.getoption("--probrob-impl", default="reference")
    if impl == "reference":
        return None
    folder = config.getoption("--probrob-student-dir", default=None)
    return f"probrob exercises: grading the student's file in {folder or '(the stub)'}"


def _exercise(request: pytest.FixtureRequest) -> Any:
    """The exercise whose folder holds the requesting test file."""
    from probrob.exercises.catalog import exercise_at  # lazy: keep plugin loading cheap

    path = Path(request.module.__file__)
    exercise = exercise_at(path)
    if exercise is None:
        raise ValueError(f"{path} is in no exercise's folder (a folder with an exercise.toml, "
                         "built in or from an installed plug-in)")
    return exercise


class MissingFunctionError(AttributeError):
    """The student's file runs but defines no function of the exercise's name."""


def load_student_function(path: Path, function: str, module_name: str) -> Callable[..., Any]:
    """Import ``function`` from the Python file at ``path`` (not from ``sys.path``).

    Raises
    ------
    FileNotFoundError
        If ``path`` does not exist.
    MissingFunctionError
        If the file defines no callable of that name (an ``AttributeError``).
    """
    from probrob.core.plugins import exec_file_module  # lazy: keep plugin loading cheap

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"student file {path} does not exist")
    module = exec_file_module(path, module_name)
    fn = getattr(module, function, None)
    if not callable(fn):
        raise MissingFunctionError(f"{path} defines no function {function}()")
    return fn


def resolve_impl(config: pytest.Config, exercise: Any) -> Callable[..., Any]:
    """The function under test for ``exercise`` (an ``Exercise``) under this session's options."""
    cache = config.stash.setdefault(_cache_key, {})
    if exercise.folder in cache:
        return cache[exercise.folder]
    impl = config.getoption("--probrob-impl")
    if impl == "reference":
        fn = exercise.reference_function()
    else:
        folder = config.getoption("--probrob-student-dir")
        path = exercise.stub_path if folder is None else Path(folder) / exercise.student_filename
        fn = load_student_function(path, exercise.function, f"probrob_student_{exercise.id}")
    cache[exercise.folder] = fn
    return fn


_LOOKUP_ERRORS = (FileNotFoundError, AttributeError, ImportError, SyntaxError, ValueError)


@pytest.fixture(scope="module")
def exercise(request: pytest.FixtureRequest) -> Any:
    """The ``Exercise`` whose folder holds this test file."""
    try:
        return _exercise(request)
    except ValueError as err:
        pytest.fail(f"{type(err).__name__}: {err}", pytrace=False)


@pytest.fixture
def exercise_impl(request: pytest.FixtureRequest, exercise: Any) -> Callable[..., Any]:
    """The function the exercise tests grade (reference kernel or the student's version)."""
    try:
        return resolve_impl(request.config, exercise)
    except _LOOKUP_ERRORS as err:
        pytest.fail(f"exercise {exercise.id}: {type(err).__name__}: {err}", pytrace=False)


@pytest.fixture(scope="module")
def exercise_reference(exercise: Any) -> Callable[..., Any]:
    """The library's reference kernel of this exercise, whichever implementation is graded."""
    try:
        return exercise.reference_function()
    except _LOOKUP_ERRORS as err:
        pytest.fail(f"exercise {exercise.id}: reference {exercise.reference}: "
                    f"{type(err).__name__}: {err}", pytrace=False)


@pytest.fixture
def exercise_companion(exercise_impl: Callable[..., Any], exercise_impl_name: str,
                       exercise: Any) -> Callable[[str], Callable[..., Any]]:
    """``companion(name)``: another function the graded file defines beside the exercise's.

    Some exercises ask for two or three functions that build on each other; the tests take
    the others from the same file as the graded one (the student's module), or from the
    reference kernel's module when the reference is graded. A student's file without the
    function fails the test with a message saying what to add.
    """
    import importlib
    import sys

    if exercise_impl_name == "reference":
        module = importlib.import_module(exercise.reference.partition(":")[0])
    else:
        module = sys.modules.get(getattr(exercise_impl, "__module__", ""), None)

    def companion(name: str) -> Callable[..., Any]:
        fn = getattr(module, name, None)
        if not callable(fn):
            pytest.fail(f"your file must also define {name}() (see the module docstring)",
                        pytrace=False)
        return fn

    return companion


@pytest.fixture
def exercise_impl_name(request: pytest.FixtureRequest) -> str:
    """``"reference"`` or ``"student"``: which implementation this session grades."""
    return request.config.getoption("--probrob-impl")
