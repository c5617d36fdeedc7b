"""probrob.sim is a world kernel plus one subpackage per capability, and they import so.

The kernel (the modules at the top of ``probrob/sim/``) imports only :mod:`probrob.core`,
the shared layer and itself; ``probrob.sim.<capability>`` imports only the kernel,
:mod:`probrob.core`, the shared layer, its own lecture package ``probrob.<capability>`` and
its own subpackage, never another capability's (helpers every capability needs belong in
the kernel or in :mod:`probrob.core`). Imports are read with :mod:`ast`, including those
inside functions, so a lazy import cannot hide a dependency.
"""

import ast
from pathlib import Path

import pytest

SIM = Path(__file__).resolve().parents[2] / "probrob" / "sim"
#: Subpackage of probrob.sim -> the lecture package it renders for.
CAPABILITIES = {"corridor": "corridor", "localization": "localization", "tracking": "tracking",
                "arm": "arm", "recovery": "recovery", "cooperative": "cooperative"}
#: What every module may import besides the kernel: the core and the shared layer.
SHARED = ("probrob.core", "probrob.geometry")
KERNEL = sorted(p.stem for p in SIM.glob("*.py") if p.stem != "__init__")


def _module_name(path: Path) -> str:
    rel = path.relative_to(SIM.parents[1]).with_suffix("")
    parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
    return ".".join(parts)


def _imports(path: Path) -> list[tuple[int, str]]:
    """(line, absolute module) of every import in ``path``; relative imports resolved."""
    package = _module_name(path).split(".")
    if path.name != "__init__.py":
        package = package[:-1]
    out = []
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = package[:len(package) - node.level + 1] if node.level else []
            module = ".".join([*base, node.module] if node.module else base)
            out.append((node.lineno, module))
            if node.module is None or module in ("probrob.sim", "probrob"):
                out += [(node.lineno, f"{module}.{a.name}") for a in node.names]
    return out


def _within(module: str, prefix: str) -> bool:
    return module == prefix or module.startswith(prefix + ".")


def _allowed(module: str, capability: str | None) -> bool:
    if not _within(module, "probrob") or module in ("probrob", "probrob.sim"):
        return True
    if any(_within(module, p) for p in SHARED):
        return True
    if any(_within(module, f"probrob.sim.{k}") for k in KERNEL):
        return True
    if capability is None:
        return False
    return (_within(module, f"probrob.sim.{capability}")
            or _within(module, f"probrob.{CAPABILITIES[capability]}"))


def _sim_modules():
    for path in sorted(SIM.rglob("*.py")):
        rel = path.relative_to(SIM)
        capability = rel.parts[0] if len(rel.parts) > 1 else None
        yield pytest.param(path, capability, id=str(rel))


def test_every_subpackage_is_a_known_capability():
    subpackages = {p.parent.name for p in SIM.glob("*/__init__.py")}
    assert subpackages == set(CAPABILITIES)
    assert not [p for p in SIM.rglob("*.py") if len(p.relative_to(SIM).parts) > 2], \
        "a capability's modules sit directly in its subpackage"


@pytest.mark.parametrize("path, capability", list(_sim_modules()))
def test_module_imports_the_kernel_core_and_its_own_capability_only(path, capability):
    bad = [f"line {line}: {module}" for line, module in _imports(path)
           if not _allowed(module, capability)]
    where = f"the kernel" if capability is None else f"probrob.sim.{capability}"
    assert not bad, f"{path.relative_to(SIM.parents[1])} ({where}) imports {bad}"


def test_the_checker_catches_a_cross_capability_import(tmp_path):
    assert not _allowed("probrob.sim.localization.database", "tracking")
    assert not _allowed("probrob.localization", "tracking")
    assert not _allowed("probrob.tracking", None)            # the kernel imports no lecture
    assert not _allowed("probrob.sim.corridor", None)
    assert not _allowed("probrob.arm.dh", "recovery")          # kinematics: probrob.geometry
    assert _allowed("probrob.geometry.dh", "recovery")
    assert _allowed("probrob.sim.cache", "tracking") and _allowed("probrob.core.seeding", None)
    assert _allowed("probrob.sim.tracking.codebook", "tracking") and _allowed("numpy", None)
    fake = tmp_path / "probrob" / "sim" / "tracking" / "x.py"
    fake.parent.mkdir(parents=True)
    fake.write_text("def f():\n    from ..corridor.scenario import CorridorScenario\n")
    global SIM
    real, SIM = SIM, tmp_path / "probrob" / "sim"
    try:
        assert _imports(fake) == [(2, "probrob.sim.corridor.scenario")]
    finally:
        SIM = real
