"""The layers of DESIGN.md: each imports only the layers before it, with no exemption.

1. probrob.core  1.5. probrob.geometry (what two or more lectures share)  2. capability
packages, none importing another  3. probrob.sim  4. probrob.experiments (and probrob.recordings)
4.5. probrob.formats (the field's recording formats: runs the experiments' estimators)
5. probrob.viz, probrob.cli, probrob.testing, probrob.bench (and probrob.exercises).
"""

import ast
import json
import subprocess
import sys
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / "probrob"
CAPABILITIES = ("corridor", "localization", "tracking", "arm", "recovery", "cooperative")
LAYER = {"core": 1, "geometry": 1.5, **{c: 2 for c in CAPABILITIES}, "sim": 3, "experiments": 4,
         "recordings": 4, "formats": 4.5, "viz": 5, "cli": 5, "testing": 5, "bench": 5,
         "exercises": 5, "report": 5}
#: What the shared layer may import besides probrob.core: numpy, scipy and the standard library.
GEOMETRY_THIRD_PARTY = ("numpy", "scipy")
# probrob.testing is imported by exercise tests only; capability *tests* live in tests/.


def _layer_of(module: str) -> float | None:
    parts = module.split(".")
    if parts[0] != "probrob" or len(parts) < 2:
        return None
    return LAYER.get(parts[1])


def _imports(path: Path) -> list[tuple[int, str]]:
    tree = ast.parse(path.read_text(), filename=str(path))
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.append((node.lineno, node.module))
    return out


def _modules():
    for path in sorted(PKG.rglob("*.py")):
        rel = path.relative_to(PKG)
        top = rel.parts[0].removesuffix(".py")
        if top in LAYER and "exercises" not in rel.parts:   # exercise tests import the plugin
            yield path, top


MODULES = list(_modules())


@pytest.mark.parametrize("path, top", MODULES, ids=lambda v: str(v) if isinstance(v, str) else None)
def test_module_imports_only_earlier_layers(path, top):
    own = LAYER[top]
    bad = []
    for line, module in _imports(path):
        layer = _layer_of(module)
        if layer is not None and layer > own:
            bad.append(f"line {line}: {module} (layer {layer})")
        if own <= 2 and module.split(".")[0] in ("pybullet", "matplotlib"):
            bad.append(f"line {line}: {module}")
    assert not bad, f"{path.relative_to(PKG.parent)} imports a later layer: {bad}"


@pytest.mark.parametrize("capability", CAPABILITIES)
def test_no_capability_imports_another(capability):
    bad = []
    for path, top in MODULES:
        if top != capability:
            continue
        for line, module in _imports(path):
            parts = module.split(".")
            if parts[0] == "probrob" and len(parts) > 1 and parts[1] in CAPABILITIES and parts[1] != top:
                bad.append(f"{path.relative_to(PKG.parent)} line {line}: {module}")
    assert not bad, f"probrob.{capability} imports another capability (shared maths belongs in " \
                    f"probrob.geometry): {bad}"


def test_the_shared_layer_imports_only_core_numpy_and_scipy():
    allowed = set(sys.stdlib_module_names) | set(GEOMETRY_THIRD_PARTY)
    bad = []
    for path, top in MODULES:
        if top != "geometry":
            continue
        for line, module in _imports(path):
            parts = module.split(".")
            if parts[0] == "probrob":
                ok = parts[1:2] in (["core"], ["geometry"])
            else:
                ok = parts[0] in allowed
            if not ok:
                bad.append(f"{path.relative_to(PKG.parent)} line {line}: {module}")
    assert MODULES and not bad, f"probrob.geometry imports more than core, numpy, scipy: {bad}"


@pytest.mark.parametrize("package", ["core", "geometry", *CAPABILITIES])
def test_importing_core_and_capabilities_loads_neither_pybullet_nor_matplotlib(package):
    if not (PKG / package).is_dir():
        pytest.skip(f"probrob.{package} not built yet")
    code = (f"import sys, json, probrob.{package}; "
            "print(json.dumps([m for m in ('pybullet', 'matplotlib') if m in sys.modules]))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert json.loads(out.stdout.strip().splitlines()[-1]) == []
