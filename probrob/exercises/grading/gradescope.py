"""The Gradescope autograder bundle of an exercise set, and what runs inside it.

Gradescope's "Autograder Specifications"
(https://gradescope-autograders.readthedocs.io/en/latest/specs/): a zip with ``setup.sh``
and ``run_autograder`` at its root; the zip is unpacked to ``/autograder/source``,
``setup.sh`` runs once when the image is built, ``run_autograder`` once per submission with
the student's files in ``/autograder/submission``, and must write
``/autograder/results/results.json``.

:func:`build_bundle` writes that zip: ``setup.sh`` (Python 3.11, a virtual environment,
probrob from a requirement or a wheel put in the zip), ``run_autograder`` (calls
``python -m probrob.exercises.grading.gradescope``), ``probrob_autograder.json`` (the
exercises, limits, probrob version and the digest of every exercise's tests) and
``exercises/`` (the instructor's own exercise folders). :func:`run_autograder` grades one
submission exactly as ``probrob exercise grade`` grades a class.
"""

from __future__ import annotations

import json
import shutil
import sys
import tempfile
import zipfile
from pathlib import Path
from typing import Sequence

from probrob.exercises.catalog import exercises_with
from probrob.exercises.grading.results import tests_digest, versions

__all__ = ["CONFIG", "build_bundle", "run_autograder"]

CONFIG = "probrob_autograder.json"

_SETUP = """#!/usr/bin/env bash
# Gradescope runs this once when it builds the autograder image (Ubuntu).
set -euo pipefail
apt-get install -y python3.11 python3.11-venv
python3.11 -m venv /autograder/venv
/autograder/venv/bin/pip install --upgrade pip
/autograder/venv/bin/pip install {install}
"""

_RUN = """#!/usr/bin/env bash
# Gradescope runs this for every submission; it writes $ROOT/results/results.json.
ROOT="${{AUTOGRADER_ROOT:-/autograder}}"
PYTHON="${{PROBROB_PYTHON:-$ROOT/venv/bin/python}}"
exec "$PYTHON" -m probrob.exercises.grading.gradescope "$ROOT"
"""


def build_bundle(exercise_ids: Sequence[str], out_zip: str | Path, *,
                 exercises_dirs: Sequence[str | Path] = (), requirement: str | None = None,
                 wheel: str | Path | None = None, timeout_s: float = 60.0,
                 memory_mb: float | None = 2048.0) -> Path:
    """Write the autograder zip for ``exercise_ids`` (see the module docstring).

    Parameters
    ----------
    requirement : str, optional
        What ``setup.sh`` installs (default ``probrob==<this version>``).
    wheel : path-like, optional
        A probrob wheel to put in the zip and install instead.

    Raises
    ------
    ValueError
        If no exercise is named, one is unknown, or ``wheel`` is not a file.
    """
    if not exercise_ids:
        raise ValueError("exercises: name the exercises of the bundle")
    known = {ex.id: ex for ex in exercises_with(exercises_dirs)}
    unknown = [i for i in exercise_ids if i not in known]
    if unknown:
        raise ValueError(f"exercises: unknown {', '.join(unknown)}; expected some of {', '.join(known)}")
    if wheel is not None and not Path(wheel).is_file():
        raise ValueError(f"wheel: no such file {wheel}")
    chosen = [known[i] for i in exercise_ids]
    install = requirement or f"'probrob=={versions()['probrob']}'"
    if wheel is not None:
        install = f"/autograder/source/{Path(wheel).name}"
    config = {"exercises": list(exercise_ids), "timeout_s": timeout_s, "memory_mb": memory_mb,
              "versions": versions(), "digests": {ex.id: tests_digest(ex) for ex in chosen}}
    out_zip = Path(out_zip)
    out_zip.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(out_zip, "w", zipfile.ZIP_DEFLATED) as zf:
        for name, text in (("setup.sh", _SETUP.format(install=install)), ("run_autograder", _RUN.format())):
            info = zipfile.ZipInfo(name)
            info.external_attr = 0o755 << 16               # executable once unpacked
            zf.writestr(info, text)
        zf.writestr(CONFIG, json.dumps(config, indent=2))
        if wheel is not None:
            zf.write(wheel, Path(wheel).name)
        for ex in chosen:
            if ex.origin.startswith("folder"):              # the instructor's own exercise
                for path in sorted(ex.folder.rglob("*")):
                    if path.is_file() and "__pycache__" not in path.parts:
                        zf.write(path, f"exercises/{ex.id}/{path.relative_to(ex.folder)}")
    return out_zip


def _flatten(submission: Path, target: Path, names: set[str]) -> None:
    """The exercise files of a submission (anywhere in it: students upload folders too)."""
    target.mkdir(parents=True, exist_ok=True)
    for path in sorted(submission.rglob("*.py")) if submission.is_dir() else ():
        if path.name in names and not (target / path.name).exists():
            shutil.copyfile(path, target / path.name)


def run_autograder(root: str | Path = "/autograder") -> dict:
    """Grade ``root/submission`` with the bundle in ``root/source``; write the results."""
    from probrob.exercises.grading import outputs
    from probrob.exercises.grading.grader import grade_class

    root = Path(root)
    config = json.loads((root / "source" / CONFIG).read_text(encoding="utf-8"))
    results_path = root / "results" / "results.json"
    results_path.parent.mkdir(parents=True, exist_ok=True)
    own = root / "source" / "exercises"
    with tempfile.TemporaryDirectory(prefix="probrob-gradescope-") as tmp:
        tmp = Path(tmp)
        names = {f"{i}.py" for i in config["exercises"]}
        _flatten(root / "submission", tmp / "class" / "submission", names)
        try:
            grades = grade_class(tmp / "class", tmp / "out", exercises=config["exercises"],
                                 exercises_dirs=[own] if own.is_dir() else [], layout="folders",
                                 timeout_s=config["timeout_s"], memory_mb=config["memory_mb"],
                                 warm=False, write_reports=False)
            results = outputs.gradescope_results(list(grades.outcomes))
            changed = [i.exercise.id for i in grades.exercises
                       if config["digests"].get(i.exercise.id) not in (None, i.digest)]
            if changed:
                results["output"] += ("\nNote: the installed tests of " + ", ".join(changed) +
                                      " differ from the bundle's (check the probrob version).")
        except (ValueError, OSError) as err:
            results = {"score": 0.0, "output": f"The autograder could not grade this submission: {err}",
                       "visibility": "visible", "stdout_visibility": "hidden", "tests": []}
    results_path.write_text(json.dumps(results, indent=2), encoding="utf-8")
    return results


if __name__ == "__main__":                                 # pragma: no cover - in Gradescope
    run_autograder(sys.argv[1] if len(sys.argv) > 1 else "/autograder")
