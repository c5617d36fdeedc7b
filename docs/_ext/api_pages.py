"""Write one API page per probrob package into ``docs/generated/`` (called from conf.py).

Every package of probrob gets a page ``generated/api_<package>.md``: the package docstring,
then an autosummary table (with one generated page each) of its public modules, i.e. those
whose name does not start with ``_``. ``docs/api.md`` lists the pages with a glob, so a new
capability package or module appears in the API reference without editing the docs.
Modules are imported by autodoc, so a module that fails to import fails the ``-W`` build.
"""

from __future__ import annotations

import importlib
import pkgutil
from pathlib import Path

#: Page order: the layers as docs/architecture.md lists them; other packages follow.
ORDER = ("core", "geometry", "corridor", "localization", "tracking", "arm", "recovery", "cooperative",
         "sim", "experiments", "viz", "testing", "bench", "exercises")
#: Packages documented by their ``__init__`` only (their sub-packages are exercise folders).
INIT_ONLY = ("exercises",)
#: Packages whose sub-packages' modules are listed on the package's page (probrob.sim: the
#: world kernel and one sub-package per capability).
NESTED = ("sim",)
#: Top-level modules of ``probrob`` documented on the ``probrob`` page.
SKIP_TOP = ("__main__",)


def _public_modules(package: str, nested: bool = False) -> list[str]:
    """Public modules of ``package``; with ``nested``, those of its sub-packages too, as
    dotted names relative to it (``corridor``, ``corridor.scenario``)."""
    module = importlib.import_module(package)
    names = []
    for info in pkgutil.iter_modules(module.__path__):
        if info.name.startswith("_"):
            continue
        names.append(info.name)
        if nested and info.ispkg:
            names += [f"{info.name}.{m}" for m in _public_modules(f"{package}.{info.name}", True)]
    return sorted(names)


def _page(package: str, modules: list[str], members: bool) -> str:
    lines = [f"# {package}", "", "```{eval-rst}", f".. automodule:: {package}",
             "   :members:" if members else "   :no-members:", ""]
    if modules:
        lines += [f".. currentmodule:: {package}", "", ".. autosummary::", "   :toctree: .", ""]
        lines += [f"   {m}" for m in modules]
    lines += ["```", ""]
    return "\n".join(lines)


def write_api_pages(out_dir: Path) -> list[Path]:
    """Write the package pages into ``out_dir``; return their paths (unchanged files are kept)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    top = _public_modules("probrob")
    packages = [m for m in top
                if hasattr(importlib.import_module(f"probrob.{m}"), "__path__")]
    plain = [m for m in top if m not in packages and m not in SKIP_TOP]
    rank = {name: i for i, name in enumerate(ORDER)}
    packages.sort(key=lambda p: (rank.get(p, len(ORDER)), p))
    written = []
    pages = [("probrob", plain, False)] + [
        (f"probrob.{p}", [] if p in INIT_ONLY else _public_modules(f"probrob.{p}", p in NESTED),
         p in INIT_ONLY)
        for p in packages]
    for i, (package, modules, members) in enumerate(pages):
        path = out_dir / f"api_{i:02d}_{package}.md"
        text = _page(package, modules, members)
        if not path.is_file() or path.read_text(encoding="utf-8") != text:
            path.write_text(text, encoding="utf-8")
        written.append(path)
    for stale in set(out_dir.glob("api_*.md")) - set(written):
        stale.unlink()
    return written
