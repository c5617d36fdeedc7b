"""The package's shape: no import cycles, small modules, nothing copied, citations a reader can follow.

These are the structural rules of DESIGN.md and STYLE.md that a reviewer would otherwise
check by hand. The layering rule itself (each layer imports only earlier ones, no capability
imports another) is ``tests/test_layering.py``.
"""

from __future__ import annotations

import ast
import re
from collections import defaultdict
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PKG = ROOT / "probrob"
MAX_LINES = 500
COPY_WINDOW = 6


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {_module_name(p): p for p in sorted(PKG.rglob("*.py"))}


def _imported(path: Path, name: str) -> set[str]:
    """probrob modules ``path`` imports anywhere in its body (lazy imports in functions too)."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join(package[:len(package) - node.level + 1] + ([base] if base else []))
            targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in MODULES else base for a in node.names]
        else:
            continue
        for target in targets:
            while target and target not in MODULES:        # probrob.x.y.Name -> probrob.x.y
                target = target.rpartition(".")[0]
            if target and target != name:
                found.add(target)
    return found


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []
    for root in graph:
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            v, children = work[-1]
            for w in children:
                if w not in index:
                    index[w] = low[w] = len(index)
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, iter(sorted(graph[w]))))
                    break
                if w in on_stack:
                    low[v] = min(low[v], index[w])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
                if low[v] == index[v]:
                    component = []
                    while True:
                        w = stack.pop()
                        on_stack.discard(w)
                        component.append(w)
                        if w == v:
                            break
                    if len(component) > 1:
                        out.append(sorted(component))
    return out


def test_the_cycle_finder_finds_a_cycle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert _cycles({"a": {"b"}, "b": set()}) == []


def test_no_import_cycles():
    graph = {name: _imported(path, name) for name, path in MODULES.items()}
    assert _cycles(graph) == [], "modules that import each other (directly or round a loop)"


def test_no_module_over_500_lines():
    long = {str(p.relative_to(ROOT)): n for p in MODULES.values()
            if (n := len(p.read_text(encoding="utf-8").splitlines())) > MAX_LINES}
    assert not long, f"split these by algorithm (or equations from machinery): {long}"


IMPORT = re.compile(r"(import|from\s+\S+\s+import)\s")


def _significant_lines(text: str) -> list[str]:
    """The lines that carry code: not blank, not a comment, not bare punctuation or a keyword,
    and not an import statement (two modules importing the same names copy nothing)."""
    out, in_import = [], False
    for line in text.splitlines():
        s = line.strip()
        if in_import or IMPORT.match(s):
            in_import = s.count("(") > s.count(")") if not in_import else ")" not in s
            continue
        if s and not s.startswith("#") and len(re.findall(r"\w", s)) >= 3:
            out.append(s)
    return out


def copied_blocks(paths: list[Path], window: int = COPY_WINDOW) -> dict[tuple[str, ...], set[str]]:
    """Runs of ``window`` significant lines that stand, letter for letter, in two or more files."""
    where: dict[tuple[str, ...], set[str]] = defaultdict(set)
    for path in paths:
        lines = _significant_lines(path.read_text(encoding="utf-8"))
        for k in range(len(lines) - window + 1):
            where[tuple(lines[k:k + window])].add(str(path.relative_to(ROOT)))
    return {run: files for run, files in where.items() if len(files) > 1}


def test_the_copy_finder_finds_a_copy(tmp_path):
    block = "\n".join(f"value_{i} = compute(value_{i - 1}, {i})" for i in range(1, 8))
    imports = "import os\nimport re\nimport sys\nfrom a import (b,\n    c, d)\nimport json\nimport math\n"
    (tmp_path / "a.py").write_text(f"{imports}{block}\n")
    (tmp_path / "b.py").write_text(f"def f():\n    pass\n\n{block}\n")
    (tmp_path / "c.py").write_text(imports + block.replace("compute", "other"))
    global ROOT
    saved, ROOT = ROOT, tmp_path
    try:
        runs = copied_blocks(sorted(tmp_path.glob("*.py")))
    finally:
        ROOT = saved
    assert runs and all(files == {"a.py", "b.py"} for files in runs.values())


def test_no_block_of_six_lines_copied_between_modules():
    runs = copied_blocks(list(MODULES.values()))
    pairs = sorted({" ~ ".join(sorted(files)) for files in runs.values()})
    assert not pairs, f"share one helper instead of copies: {pairs}"


UNFOLLOWABLE = re.compile(r"\b[Ii]ssues? #?\d+\b|shared/seeds|\bseed 00\d\b")


@pytest.mark.parametrize("folder", ["probrob", "notebooks", "docs"])
def test_citations_a_reader_can_follow(folder):
    """Cite the paper (authors, title, section or equation), not an issue or a file outside."""
    bad = []
    for path in sorted((ROOT / folder).rglob("*")):
        if path.suffix not in (".py", ".md", ".ipynb", ".toml") or "_build" in path.parts:
            continue
        for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            if UNFOLLOWABLE.search(line):
                bad.append(f"{path.relative_to(ROOT)}:{n}")
    assert not bad, f"references a reader of the repository cannot follow: {bad[:20]}"
