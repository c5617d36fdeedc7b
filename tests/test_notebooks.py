"""The coursework notebooks run, and the documentation builds without a warning.

Every notebook under ``notebooks/`` is executed top to bottom with nbclient in its fast
mode (``PROBROB_FAST=1``: few runs, short episodes), in a fresh ``python3`` kernel of this
interpreter's environment (the ipykernel installed next to it, not a user kernel spec).
A notebook passes when no cell raises; the notebooks assert their own sanity checks
(for example that the grid filter localizes on the synthetic episode).

The docs test reads the session's one ``sphinx-build -W`` of a copy of ``docs/`` (the
``docs_build`` fixture of ``tests/conftest.py``, which the browser test reads too); notebooks
are not executed by Sphinx (``nb_execution_mode = "off"``).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))
CELL_TIMEOUT_S = 300        # a hang fails the test instead of stalling CI


def _stored_outputs(nb) -> list[int]:
    return [i for i, c in enumerate(nb.cells)
            if c.cell_type == "code" and (c.get("outputs") or c.get("execution_count"))]


def _use_this_interpreter_as_python3(tmp_path, monkeypatch) -> None:
    """Make kernel spec "python3" this interpreter's ipykernel, whatever the user has installed.

    JUPYTER_PATH is searched before the user's and the environment's data directories, so a
    user-level "python3" spec pointing at another Python cannot take over.
    """
    spec_dir = tmp_path / "jupyter" / "kernels" / "python3"
    spec_dir.mkdir(parents=True)
    spec = {"argv": [sys.executable, "-m", "ipykernel_launcher", "-f", "{connection_file}"],
            "display_name": "Python 3 (probrob tests)", "language": "python"}
    (spec_dir / "kernel.json").write_text(json.dumps(spec), encoding="utf-8")
    monkeypatch.setenv("JUPYTER_PATH", str(tmp_path / "jupyter"))
    from jupyter_client.kernelspec import KernelSpecManager

    assert Path(KernelSpecManager().get_kernel_spec("python3").resource_dir) == spec_dir


def test_there_are_notebooks():
    assert NOTEBOOKS, f"no notebooks found under {ROOT / 'notebooks'}"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_is_committed_without_outputs(path):
    nbformat = pytest.importorskip("nbformat")
    nb = nbformat.read(path, as_version=4)
    nbformat.validate(nb)
    assert _stored_outputs(nb) == [], f"{path.name}: clear the outputs before committing"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_runs_in_fast_mode(path, tmp_path, monkeypatch):
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    pytest.importorskip("ipykernel")
    monkeypatch.setenv("PROBROB_FAST", "1")          # inherited by the kernel process
    monkeypatch.setenv("PYDEVD_DISABLE_FILE_VALIDATION", "1")
    _use_this_interpreter_as_python3(tmp_path, monkeypatch)
    nb = nbformat.read(path, as_version=4)
    client = nbclient.NotebookClient(
        nb, timeout=CELL_TIMEOUT_S, kernel_name="python3",
        resources={"metadata": {"path": str(path.parent)}},
    )
    client.execute()                                 # raises CellExecutionError on any error
    ran = [c for c in nb.cells if c.cell_type == "code"]
    assert ran and all(c.get("execution_count") for c in ran), "some code cells did not run"
    errors = [o for c in ran for o in c.get("outputs", []) if o.get("output_type") == "error"]
    assert errors == []
    # the executed copy is kept in tmp_path for inspection
    nbformat.write(nb, tmp_path / path.name)


def test_docs_build_without_warnings(docs_build):
    assert docs_build.returncode == 0, f"sphinx-build -W failed:\n{docs_build.output}"
    out = docs_build.html
    for page in ("index", "architecture", "notation", "corridor", "exercises", "api"):
        assert (out / f"{page}.html").is_file(), f"{page}.html was not built"
    api = (out / "api.html").read_text(encoding="utf-8")
    assert "probrob.corridor.grid" in api
    notation = (out / "notation.html").read_text(encoding="utf-8")
    assert "measurement_cov" in notation and "motion_cov" in notation


def _plain_docstrings():
    import importlib.util

    spec = importlib.util.spec_from_file_location("plain_docstrings", ROOT / "docs" / "_ext" / "plain_docstrings.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_plain_docstrings_escapes_only_plain_text():
    pd = _plain_docstrings()
    lines = [
        "Keeps belief_ and |x - d_j| as text, ``belief_`` and :attr:`rng_` as markup.",
        "   :ivar belief_: the belief_ itself",
        "The loop it replaces::",
        "",
        "    out[i] += p * bel_ | x",
        "",
        ">>> f.belief_ | 1",
        "",
        "Back to belief_.",
    ]
    out = pd.escape_lines(lines)
    assert out[0] == ("Keeps belief\\_ and \\|x - d_j\\| as text, ``belief_`` and "
                      ":attr:`rng_` as markup.")
    assert out[1] == "   :ivar belief_: the belief\\_ itself"
    assert out[2:7] == lines[2:7]                     # literal block and doctest untouched
    assert out[8] == "Back to belief\\_."
    assert pd.escape_lines(["__init__ stores"]) == ["__init\\_\\_ stores"]


def test_plain_docstrings_notation_becomes_literal_and_summary_keeps_literals():
    pd = _plain_docstrings()
    lines = ["Intro.", "", "Notation", "--------", "s   a state", "    continued", "",
             "Prose after.", "", "Returns", "-------", "x : int"]
    out = pd.verbatim_sections(lines)
    assert out[:3] == ["Intro.", "", ".. rubric:: Notation"]
    assert "::" in out and "    s   a state" in out and "        continued" in out
    assert out[-5:] == ["Prose after.", "", "Returns", "-------", "x : int"]
    split = pd._SentenceSplitter().split("Product ``T_1 ... T_k`` of all. Then more.")
    assert split == ["Product ``T_1 ... T_k`` of all", "Then more."]


def test_plain_docstrings_indented_equations_after_a_colon_become_literal():
    pd = _plain_docstrings()
    lines = ["With e_t = [s_hat != s]:", "", "    rate = (1 / n) sum_t e_t     (a note",
             "                                  continued)", "", "Prose |x| again."]
    out = pd.escape_lines(lines)
    assert out[0] == "With e_t = [s_hat != s]::"
    assert out[2:4] == lines[2:4]                     # verbatim, no escapes
    assert out[5] == "Prose \\|x\\| again."
    # a field marker or a directive ending in a colon is left alone
    assert pd.escape_lines([":returns:", "", "    x"])[0] == ":returns:"
