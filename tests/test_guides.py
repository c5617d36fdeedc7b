"""The plug-in guides (docs/guide_*.md) work as written: their files and commands are run.

A guide marks what a reader writes and runs with two kinds of MyST code block, and this test
does exactly that, in a fresh folder per guide, outside the repository:

* a ``{code-block}`` with a ``:caption:`` is a file: the caption is its path (relative to
  the reader's folder; in backticks, so that ``__init__.py`` renders as code and not as
  bold) and the block is written there, at that point of the guide (a later
  block with the same caption replaces it, as a reader's edit would);
* a ``{code-block} console`` is a terminal session: each ``$ `` line is a command, run with
  ``bash`` in the reader's folder and required to exit with status 0 (a guide that shows a
  failure writes ``...; echo "exit status: $?"``); the lines after it are what the reader
  should see, matched in order against the command's output (stdout and stderr), each a
  line of the output where ``...`` stands for any text (a line that is only ``...`` stands
  for lines left out).

Blocks without a caption (plain fences, snippets to read) are not run.

The commands find ``python``, ``probrob``, ``pytest`` and ``pip`` as a reader's
environment would have them, with this checkout's probrob: ``pip install`` installs into
the guide's own folder (``--target``, ``--no-deps``, ``--no-build-isolation`` with the build
backend pip-installed once per session, as ``tests/plugins/conftest.py`` does), and a
``sitecustomize`` makes that folder a site directory, so editable installs work.
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest
from markdown_it import MarkdownIt

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
GUIDES = ("guide_estimator", "guide_world", "guide_exercise", "guide_lecture")
BUILD_BACKEND = ("hatchling>=1.21", "editables")
COMMAND_TIMEOUT_S = 300


@dataclass(frozen=True)
class FileBlock:
    path: str
    text: str
    line: int


@dataclass(frozen=True)
class Command:
    command: str
    expected: tuple[str, ...]
    line: int


def _options(content: str) -> tuple[dict[str, str], str]:
    """The ``:key: value`` option lines at the top of a directive's body, and the rest."""
    options: dict[str, str] = {}
    lines = content.splitlines(keepends=True)
    i = 0
    while i < len(lines) and (m := re.match(r"^:([\w-]+):\s*(.*?)\s*$", lines[i])):
        options[m.group(1)] = m.group(2)
        i += 1
    if i < len(lines) and not lines[i].strip() and options:
        i += 1                                      # the blank line after the options
    return options, "".join(lines[i:])


def _commands(body: str, first_line: int) -> list[Command]:
    out: list[Command] = []
    command: list[str] = []
    expected: list[str] = []
    start = first_line

    def flush() -> None:
        if command:
            out.append(Command(" ".join(command), tuple(expected), start))

    lines = body.splitlines()
    i = 0
    while i < len(lines):
        line = lines[i]
        if line.startswith("$ "):
            flush()
            command, expected, start = [line[2:].rstrip("\\").strip()], [], first_line + i
            while lines[i].endswith("\\") and i + 1 < len(lines):   # continued command
                i += 1
                command.append(lines[i].rstrip("\\").strip())
        elif command and line.strip():
            expected.append(line)
        i += 1
    flush()
    return out


def guide_steps(path: Path) -> list[FileBlock | Command]:
    """The files and commands of one guide, in the order a reader meets them."""
    steps: list[FileBlock | Command] = []
    for token in MarkdownIt("commonmark").parse(path.read_text(encoding="utf-8")):
        if token.type != "fence":
            continue
        info = token.info.strip().split()
        if not info or info[0] != "{code-block}":
            continue
        options, body = _options(token.content)
        line = token.map[0] + 1 if token.map else 0
        if len(info) > 1 and info[1] == "console":
            steps.extend(_commands(body, line + 1 + len(options) + bool(options)))
        elif "caption" in options:
            steps.append(FileBlock(options["caption"].strip("`"), body, line))
    return steps


def _pattern(expected: str) -> re.Pattern[str]:
    parts = expected.strip().split("...")
    return re.compile(".*".join(re.escape(p) for p in parts))


def check_output(expected: tuple[str, ...], output: str) -> str | None:
    """None when every expected line matches an output line, in order; else what is missing."""
    lines = [line.strip() for line in output.splitlines()]
    at = 0
    for want in expected:
        if want.strip() == "...":
            continue
        pattern = _pattern(want)
        while at < len(lines) and not pattern.fullmatch(lines[at]):
            at += 1
        if at == len(lines):
            return want
        at += 1
    return None


# -- the reader's environment ---------------------------------------------------------------
@pytest.fixture(scope="session")
def build_backend(tmp_path_factory) -> Path:
    """The build backend of the guides' packages, pip-installed once."""
    folder = tmp_path_factory.mktemp("build_backend")
    proc = subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--target", str(folder),
                           *BUILD_BACKEND], capture_output=True, text=True, timeout=600)
    if proc.returncode != 0:
        pytest.fail(f"pip install of the build backend failed: {proc.stderr[-2000:]}")
    return folder


def _shim(folder: Path, name: str, text: str) -> None:
    path = folder / name
    path.write_text("#!/bin/sh\n" + text + "\n", encoding="utf-8")
    path.chmod(0o755)


def reader_env(base: Path, build_backend: Path) -> dict[str, str]:
    """PATH and PYTHONPATH of a reader who has installed this checkout of probrob."""
    bin_dir, site, startup = base / "bin", base / "site", base / "startup"
    for folder in (bin_dir, site, startup):
        folder.mkdir()
    python = shlex.quote(sys.executable)
    _shim(bin_dir, "python", f'exec {python} "$@"')
    _shim(bin_dir, "probrob", f'exec {python} -m probrob "$@"')
    _shim(bin_dir, "pytest", f'exec {python} -m pytest "$@"')
    backend = shlex.quote(str(build_backend))
    _shim(bin_dir, "pip",
          f'[ "$1" = install ] || {{ echo "the guides only run pip install" >&2; exit 2; }}\n'
          f'shift\nPYTHONPATH={backend}:"$PYTHONPATH" exec {python} -m pip install --no-deps '
          f'--no-build-isolation --disable-pip-version-check --target {shlex.quote(str(site))} "$@"')
    (startup / "sitecustomize.py").write_text(
        f"import site\nsite.addsitedir({str(site)!r})\n", encoding="utf-8")
    path = os.pathsep.join([str(bin_dir), "/usr/local/bin", "/usr/bin", "/bin"])
    pythonpath = os.pathsep.join([str(startup), str(site), str(ROOT)])
    return dict(os.environ, PATH=path, PYTHONPATH=pythonpath, PYTHONWARNINGS="ignore",
                MPLBACKEND="Agg", COLUMNS="200")


def run_guide(name: str, base: Path, build_backend: Path) -> None:
    guide = DOCS / f"{name}.md"
    steps = guide_steps(guide)
    assert any(isinstance(s, Command) for s in steps), f"{guide} has no console block to run"
    env = reader_env(base, build_backend)
    folder = base / "work"
    folder.mkdir()
    for step in steps:
        if isinstance(step, FileBlock):
            target = folder / step.path
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_text(step.text, encoding="utf-8")
            continue
        proc = subprocess.run(["bash", "-c", step.command], cwd=folder, env=env, text=True,
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                              timeout=COMMAND_TIMEOUT_S)
        where = f"{guide.name}:{step.line}: $ {step.command}"
        assert proc.returncode == 0, f"{where}\nexit status {proc.returncode}:\n{proc.stdout[-3000:]}"
        missing = check_output(step.expected, proc.stdout)
        assert missing is None, f"{where}\nthe guide promises the line\n  {missing}\nbut the output " \
                                f"was:\n{proc.stdout[-3000:]}"


#: The guides whose commands render a world (probrob compare on a PyBullet scenario).
RENDERING = ("guide_estimator", "guide_world", "guide_lecture")


@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.sim) if n in RENDERING else n
                                  for n in GUIDES])
def test_guide_works_as_written(name, tmp_path, build_backend):
    run_guide(name, tmp_path, build_backend)


def test_output_matching_is_ordered_and_honours_ellipses():
    out = "corridor: 2 runs\n| grid | 0.03 | 1.77 |\n| kalman | 6.2 | 0.2 |\n"
    assert check_output(("corridor: 2 runs", "...", "| kalman | ... |"), out) is None
    assert check_output(("| kalman | ... |", "| grid | ... |"), out) == "| grid | ... |"
    assert check_output(("| grid | 0.04 | ... |",), out) == "| grid | 0.04 | ... |"


def test_blocks_are_read_as_files_and_commands(tmp_path):
    page = tmp_path / "page.md"
    page.write_text("```{code-block} python\n:caption: `pkg/a.py`\n\nx = 1\n```\n\n"
                    "```python\nnot run\n```\n\n"
                    "```{code-block} console\n$ python a.py \\\n    --flag\nhello\n$ ls\n```\n",
                    encoding="utf-8")
    steps = guide_steps(page)
    assert steps[0] == FileBlock("pkg/a.py", "x = 1\n", 1)
    assert [(s.command, s.expected) for s in steps[1:]] == [("python a.py --flag", ("hello",)),
                                                            ("ls", ())]
