"""Sphinx configuration of the probrob documentation.

Build with ``sphinx-build -W -b html docs <out>``. Notebooks are not executed during the
build (``nb_execution_mode = "off"``); ``tests/test_notebooks.py`` executes them instead.
"""

from __future__ import annotations

import importlib.util
import os
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
if importlib.util.find_spec("probrob") is None:      # building from a checkout without install
    sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(DOCS / "_ext"))

import probrob  # noqa: E402
from api_pages import write_api_pages  # noqa: E402

# One API page per package (docs/generated/api_*.md, listed by docs/api.md with a glob).
write_api_pages(DOCS / "generated")

project = "probrob"
author = "the probrob authors"
copyright = "2026, the probrob authors"
release = probrob.__version__
version = ".".join(release.split(".")[:2])

extensions = [
    "myst_nb",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.napoleon",
    "mathml",                      # docs/_ext: math as MathML at build time (no MathJax, no CDN)
    "sphinx.ext.viewcode",
    "plain_docstrings",            # docs/_ext: `belief_` and |x| in plain docstring text
]

source_suffix = {".rst": "restructuredtext", ".md": "myst-nb", ".ipynb": "myst-nb"}
exclude_patterns = ["_build", "Thumbs.db", ".DS_Store", "**.ipynb_checkpoints"]

# -- MyST / myst-nb ----------------------------------------------------------------------
myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence", "deflist", "substitution"]
myst_heading_anchors = 3
nb_execution_mode = "off"          # notebooks run in tests/test_notebooks.py, not here

# The corridor chapter's table and figures come from files that ``python docs/make_figures.py``
# writes into docs/_static/ (it runs ``probrob compare corridor`` and records the command,
# the machine and the commit). The build never runs a comparison; where a file is missing
# the chapter shows a clearly named placeholder instead.
STATIC = DOCS / "_static"


def _placeholder(what: str) -> str:
    return f"""
```{{note}}
PLACEHOLDER: {what} is not in this build. Run `python docs/make_figures.py` (it runs
`probrob compare corridor --runs 20 --seed 3 --jobs 2` and copies the results document, the
figures and the machine description into `docs/_static/`), then rebuild the docs.
```
"""


def _corridor_results() -> str:
    import json

    doc_path, meta_path = STATIC / "corridor_results.json", STATIC / "corridor_results_meta.json"
    if not (doc_path.is_file() and meta_path.is_file()):
        return _placeholder("the results table (`docs/_static/corridor_results.json`)")
    from probrob.experiments import metrics_table, summary_line

    doc = json.loads(doc_path.read_text(encoding="utf-8"))
    meta = json.loads(meta_path.read_text(encoding="utf-8"))
    versions = ", ".join(f"{k} {v}" for k, v in doc.get("versions", {}).items())
    commit = f", commit `{meta['commit']}`" if meta.get("commit") else ""
    checkout = str(Path(probrob.__file__).resolve().parents[1]) + os.sep
    summary = summary_line(doc).replace(checkout, "")          # world path relative to the repo
    return (f"Produced by `{meta['command']}` on {meta['machine']} ({meta['date']}{commit}; "
            f"{versions}). {summary}. Each cell is the "
            "mean ± standard deviation over the runs; errors are in metres, `localized` is the "
            "fraction of runs ending within 0.5 m of the truth.\n\n"
            + metrics_table(doc)
            + "\n" + _localized_sentence(doc)
            + " The step times are wall times on that machine and will differ on yours; the "
            "other columns are fixed by the seed and the package versions.\n")


def _localized_sentence(doc: dict) -> str:
    parts = []
    for name, entry in doc["estimators"].items():
        runs = entry["metrics"].get("localized", {}).get("runs")
        if runs:
            parts.append(f"{name} {sum(1 for r in runs if r and r > 0.5)} of {len(runs)}")
    return f"Runs that ended localized: {', '.join(parts)}." if parts else ""


def _figure(name: str, alt: str, caption: str) -> str:
    if not (STATIC / name).is_file():
        return _placeholder(f"the figure `docs/_static/{name}`")
    return f"""
```{{figure}} _static/{name}
:alt: {alt}
:width: 95%

{caption}
```
"""


def _exercise_table() -> str:
    """The registered exercises, read from the installed package (so the page never lags)."""
    from probrob.exercises import list_exercises

    rows = ["| id | what you write | the library's kernel the tests compare with |",
            "|---|---|---|"]
    for ex in list_exercises():
        module, attr = ex.reference.split(":")
        rows.append(f"| `{ex.id}` | `{ex.function}`: {ex.title.replace('|', '/')} | "
                    f"{{py:obj}}`{module}.{attr}` |")
    return "\n".join(rows) + "\n"


# The corridor's interactive report (probrob.report) is built from the committed results
# document at every docs build (no comparison runs) and copied to the site's root.
EXTRA = DOCS / "generated" / "extra"


def _corridor_report() -> str:
    doc_path = STATIC / "corridor_results.json"
    if not doc_path.is_file():
        return _placeholder("the interactive report (`docs/_static/corridor_results.json`)")
    from probrob.experiments import read_json
    from probrob.report import attach_scene, write_report_html

    doc = read_json(doc_path)
    doc["world"] = str(ROOT / "worlds" / Path(str(doc.get("world", "corridor.toml"))).name)
    try:
        attach_scene(doc)                 # the world's cameras and bodies (needs pybullet)
    except ImportError:
        pass
    page = write_report_html(doc, EXTRA / "corridor_report.html")
    size = page.stat().st_size / 1e6
    return (f"The same results as an interactive page ({size:.1f} MB, works offline): sort "
            "the table, zoom and hover the figures, toggle filters in the legends, step through "
            "the beliefs with the slider or the play button, turn the corridor in 3-D.\n\n"
            "```{raw} html\n<p><a href=\"corridor_report.html\">Open the report on its own "
            "page.</a></p>\n<iframe src=\"corridor_report.html\" title=\"corridor report\" "
            "style=\"width:100%;height:900px;border:1px solid #ccc\" loading=\"lazy\"></iframe>\n```\n")


myst_substitutions = {
    "corridor_report": _corridor_report(),
    "exercise_table": _exercise_table(),
    "corridor_results": _corridor_results(),
    "corridor_figure": _figure(
        "corridor_error.png", "position error over time of the grid, particle and Kalman filters",
        "Position error over time on the PyBullet corridor: median over the runs and the "
        "inter-quartile band, one colour per filter (same command as the table)."),
    "corridor_beliefs": _figure(
        "corridor_beliefs.png", "beliefs of the three filters at a few steps of run 0",
        "The beliefs of run 0 at a few steps: the grid's histogram, the particles' weighted "
        "histogram and the Kalman filter's Gaussian; grey bands are the doors, the dashed line "
        "is the truth."),
}

# -- autodoc -----------------------------------------------------------------------------
# Estimators never import pybullet, but probrob.sim does; mock it when it is missing so
# the API pages still build (for example on a docs-only machine).
autodoc_mock_imports = [] if importlib.util.find_spec("pybullet") else ["pybullet", "pybullet_data"]
autodoc_default_options = {"members": True, "show-inheritance": True}
autodoc_member_order = "bysource"
autodoc_typehints = "none"          # the numpydoc sections carry types and shapes
autosummary_generate = True
autosummary_imported_members = False

napoleon_google_docstring = False
napoleon_numpy_docstring = True
napoleon_use_rtype = False
napoleon_use_param = False          # types stay text: "ndarray of shape (n, state_dim)"
napoleon_use_ivar = True
# ":vartype x: ndarray of shape (n, state_dim)" still turns each word into a cross-reference;
# words like "state_dim" name attributes of several classes, which is not a documentation
# error, so ambiguous Python cross-references are not reported.
suppress_warnings = ["ref.python"]
napoleon_custom_sections = [("Class attributes a subclass sets", "params_style")]

# -- HTML --------------------------------------------------------------------------------
try:
    import sphinx_rtd_theme  # noqa: F401

    html_theme = "sphinx_rtd_theme"
except ImportError:                  # the docs extra installs it; fall back quietly
    html_theme = "alabaster"
html_static_path = ["_static"]
html_math_renderer = "mathml"
html_extra_path = [str(EXTRA)]
html_title = f"probrob {release}"
