"""Each coursework notebook and its percent script hold the same cells.

``notebooks/NN_name.py`` (jupytext's percent format: ``# %%`` and ``# %% [markdown]`` cells)
is what people edit and review; ``notebooks/NN_name.ipynb`` is what Jupyter opens and
``tests/test_notebooks.py`` executes. ``notebooks/jupytext.toml`` pairs the two, so that
``jupytext --sync notebooks/NN_name.py`` carries an edit across. Both files are read with
jupytext's own reader and compared cell by cell (type and source; outputs and cell
metadata are not compared), so a pair that was edited on one side only fails here.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

jupytext = pytest.importorskip("jupytext")

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOK_DIR = ROOT / "notebooks"
NOTEBOOKS = sorted(NOTEBOOK_DIR.glob("*.ipynb"))
SCRIPTS = sorted(NOTEBOOK_DIR.glob("*.py"))
PAIRING = "ipynb,py:percent"


def _cells(path: Path) -> list[tuple[str, str]]:
    return [(c.cell_type, c.source) for c in jupytext.read(path).cells]


def _line(lines: list[str], k: int, n: int = 70) -> str:
    if k >= len(lines):
        return "(no line)"
    return repr(lines[k][:n] + ("..." if len(lines[k]) > n else ""))


def pair_differences(notebook: Path, script: Path) -> list[str]:
    """What differs between the cells of ``notebook`` and ``script`` (empty: the same).

    Both are read with ``jupytext.read``; a cell differs in its type or its source.
    """
    a, b = _cells(notebook), _cells(script)
    out = []
    for i, ((type_a, src_a), (type_b, src_b)) in enumerate(zip(a, b)):
        if type_a != type_b:
            out.append(f"cell {i}: {type_a} in {notebook.name}, {type_b} in {script.name}")
        elif src_a != src_b:
            la, lb = src_a.splitlines(), src_b.splitlines()
            k = next((k for k, (x, y) in enumerate(zip(la, lb)) if x != y), min(len(la), len(lb)))
            out.append(f"cell {i} ({type_a}), line {k + 1}: {_line(la, k)} in {notebook.name}, "
                       f"{_line(lb, k)} in {script.name}")
    if len(a) != len(b):
        out.append(f"{len(a)} cells in {notebook.name}, {len(b)} in {script.name}")
    return out


def _formats_for(notebook: Path) -> str | None:
    from jupytext.config import find_jupytext_configuration_file, load_jupytext_configuration_file

    config_file = find_jupytext_configuration_file(str(notebook.parent))
    if config_file is None:
        return None
    return load_jupytext_configuration_file(config_file).default_formats(str(notebook))


def test_every_notebook_has_a_script_and_every_script_a_notebook():
    assert NOTEBOOKS, f"no notebooks found under {NOTEBOOK_DIR}"
    assert [p.stem for p in NOTEBOOKS] == [p.stem for p in SCRIPTS], \
        "each notebooks/NN_name.ipynb needs notebooks/NN_name.py and the other way round"


@pytest.mark.parametrize("notebook", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_pair_is_paired_by_jupytext_config(notebook):
    from jupytext.paired_paths import paired_paths

    formats = _formats_for(notebook)
    assert formats == PAIRING, f"notebooks/jupytext.toml: expected formats = {PAIRING!r}, got {formats!r}"
    paths = {Path(p): fmt for p, fmt in paired_paths(str(notebook), "ipynb", formats)}
    script = notebook.with_suffix(".py")
    assert paths.get(script, {}).get("format_name") == "percent"
    meta = jupytext.read(script).metadata
    assert meta["jupytext"]["text_representation"]["format_name"] == "percent", \
        f"{script.name}: expected jupytext's percent format in its header"


@pytest.mark.parametrize("notebook", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_pair_has_the_same_cells(notebook):
    script = notebook.with_suffix(".py")
    differences = pair_differences(notebook, script)
    assert differences == [], (f"{notebook.name} and {script.name} differ (edit the .py, then "
                               f"`jupytext --sync notebooks/{script.name}`):\n" + "\n".join(differences))


@pytest.mark.parametrize("notebook", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_pair_runs_in_the_python3_kernel(notebook):
    # tests/test_notebooks.py starts kernel "python3"; Jupyter picks the notebook's own spec
    for path in (notebook, notebook.with_suffix(".py")):
        spec = jupytext.read(path).metadata.get("kernelspec", {})
        assert (spec.get("name"), spec.get("language")) == ("python3", "python"), path.name


def _pair_copy(tmp_path: Path) -> tuple[Path, Path]:
    notebook = NOTEBOOKS[0]
    for name in (notebook.name, notebook.with_suffix(".py").name, "jupytext.toml"):
        shutil.copy(NOTEBOOK_DIR / name, tmp_path / name)
    return tmp_path / notebook.name, tmp_path / notebook.with_suffix(".py").name


def test_a_changed_line_in_the_script_is_a_difference(tmp_path):
    notebook, script = _pair_copy(tmp_path)
    assert pair_differences(notebook, script) == []
    code = [i for i, (kind, _) in enumerate(_cells(script)) if kind == "code"]
    source = jupytext.read(script)
    last = source.cells[code[-1]]
    last.source = last.source + "\nprint('edited in the script only')"
    jupytext.write(source, script, fmt="py:percent")
    differences = pair_differences(notebook, script)
    assert len(differences) == 1 and differences[0].startswith(f"cell {code[-1]} (code)"), differences
    assert "edited in the script only" in differences[0]


def test_a_changed_cell_type_or_a_new_cell_is_a_difference(tmp_path):
    notebook, script = _pair_copy(tmp_path)
    nb = jupytext.read(script)
    markdown = next(i for i, c in enumerate(nb.cells) if c.cell_type == "markdown")
    nb.cells[markdown] = jupytext.reads("# %%\n" + nb.cells[markdown].source, fmt="py:percent").cells[0]
    jupytext.write(nb, script, fmt="py:percent")
    assert f"cell {markdown}: markdown in {notebook.name}, code in {script.name}" in \
        pair_differences(notebook, script)

    notebook, script = _pair_copy(tmp_path)
    nb = jupytext.read(script)
    nb.cells.append(jupytext.reads("# %%\nx = 1\n", fmt="py:percent").cells[0])
    jupytext.write(nb, script, fmt="py:percent")
    n = len(_cells(notebook))
    assert pair_differences(notebook, script) == [f"{n} cells in {notebook.name}, {n + 1} in {script.name}"]


def test_outputs_are_not_a_difference(tmp_path):
    import nbformat

    notebook, script = _pair_copy(tmp_path)
    nb = nbformat.read(notebook, as_version=4)
    cell = next(c for c in nb.cells if c.cell_type == "code")
    cell.outputs = [nbformat.v4.new_output("stream", name="stdout", text="a stored output\n")]
    cell.execution_count = 1
    nbformat.write(nb, notebook)
    assert pair_differences(notebook, script) == []
