"""docs/guarantees.md holds: every test it names exists, and its no-pickle promise is checked here.

The page names, for each promise, the tests that show it (``tests/path.py::test_name``). A
renamed or deleted test would leave a promise without proof; this test fails instead.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGE = ROOT / "docs" / "guarantees.md"
NODE_ID = re.compile(r"(tests/[\w/.-]+\.py)::([\w:]+)")


def _defined_tests(path: Path) -> set[str]:
    """``name`` and ``Class::name`` of the test functions defined in the module at ``path``."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    out = set()
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and node.name.startswith("test"):
            out.add(node.name)
        elif isinstance(node, ast.ClassDef) and node.name.startswith("Test"):
            out |= {f"{node.name}::{f.name}" for f in node.body
                    if isinstance(f, (ast.FunctionDef, ast.AsyncFunctionDef)) and f.name.startswith("test")}
    return out


def test_every_test_named_on_the_page_exists():
    ids = NODE_ID.findall(PAGE.read_text(encoding="utf-8"))
    assert len(ids) >= 20, "the page names the tests behind its promises"
    missing = []
    for file, name in ids:
        path = ROOT / file
        if not path.is_file() or name not in _defined_tests(path):
            missing.append(f"{file}::{name}")
    assert not missing, f"docs/guarantees.md names tests that do not exist: {missing}"


def test_the_page_is_in_the_table_of_contents():
    index = (ROOT / "docs" / "index.md").read_text(encoding="utf-8")
    toctrees = re.findall(r"```\{toctree\}(.*?)```", index, flags=re.S)
    assert any(re.search(r"^guarantees$", t, flags=re.M) for t in toctrees)


def test_the_node_id_check_finds_a_missing_test(tmp_path):
    mod = tmp_path / "test_x.py"
    mod.write_text("def test_a():\n    pass\n\nclass TestB:\n    def test_c(self):\n        pass\n"
                   "\ndef helper():\n    pass\n")
    assert _defined_tests(mod) == {"test_a", "TestB::test_c"}


# -- no pickle ------------------------------------------------------------------------------
#: Modules that read (or write) pickles, or YAML that can build objects.
PICKLING_MODULES = {"pickle", "cPickle", "_pickle", "dill", "cloudpickle", "shelve", "marshal", "yaml"}
#: Functions of other libraries that unpickle.
PICKLING_CALLS = {"read_pickle", "to_pickle"}


def pickle_uses(source: str) -> list[str]:
    """Where ``source`` imports a pickling module, calls an unpickling function, or calls
    ``np.load`` / ``numpy.load`` without ``allow_pickle=False``."""
    out = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            out += [f"line {node.lineno}: import {a.name}" for a in node.names
                    if a.name.split(".")[0] in PICKLING_MODULES]
        elif isinstance(node, ast.ImportFrom) and node.module:
            if node.module.split(".")[0] in PICKLING_MODULES or (
                    node.module.split(".")[0] == "joblib" and any(a.name in ("load", "dump") for a in node.names)):
                out.append(f"line {node.lineno}: from {node.module} import ...")
        elif isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute):
            owner = node.func.value.id if isinstance(node.func.value, ast.Name) else ""
            if node.func.attr in PICKLING_CALLS or (owner == "joblib" and node.func.attr in ("load", "dump")):
                out.append(f"line {node.lineno}: {owner}.{node.func.attr}(...)")
            elif owner in ("np", "numpy") and node.func.attr == "load":
                safe = any(k.arg == "allow_pickle" and isinstance(k.value, ast.Constant) and k.value.value is False
                           for k in node.keywords)
                if not safe:
                    out.append(f"line {node.lineno}: {owner}.load without allow_pickle=False")
    return out


def test_no_file_is_read_with_pickle():
    found = {str(p.relative_to(ROOT)): uses for p in sorted((ROOT / "probrob").rglob("*.py"))
             if (uses := pickle_uses(p.read_text(encoding="utf-8")))}
    assert not found, found


@pytest.mark.parametrize("source", [
    "import pickle", "from cloudpickle import loads", "import numpy as np\nnp.load(p)",
    "import numpy\nnumpy.load(p, allow_pickle=True)", "from joblib import load", "df = pd.read_pickle(p)",
    "import yaml"])
def test_the_pickle_scan_finds_each_kind_of_use(source):
    assert pickle_uses(source)


def test_the_pickle_scan_accepts_safe_loads():
    assert pickle_uses("import numpy as np\nwith np.load(p, allow_pickle=False) as d:\n    pass\n"
                       "import json, tomllib\njson.loads(t)\ntomllib.loads(t)\n") == []
