"""Every scenario's results at fixed seeds equal the ones recorded before the redesign.

The fixtures (``tests/fixtures/baseline/<case>.json``) were written by
``python tests/test_recorded_metrics.py`` on the commit before the framework was opened
(plug-ins, ``probrob.sim`` per capability, recovery behind the Estimator interface): each is
a results document without timing, versions and belief snapshots. A refactoring that changes
a number fails here with the paths of what changed; a deliberate change re-records the case
(``python tests/test_recorded_metrics.py CASE``) in its own commit and says why.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import pytest

BASELINE = Path(__file__).resolve().parent / "fixtures" / "baseline"

#: case -> (scenario, compare() keyword arguments). Fast mode for every scenario; the
#: corridor and the localization room also at 4 full runs (15 cases, about 80 s in all).
CASES: dict[str, tuple[str, dict]] = {
    "corridor_fast": ("corridor", {"runs": 2, "seed": 0, "fast": True}),
    "corridor_full4": ("corridor", {"runs": 4, "seed": 3}),
    "localization_fast": ("localization", {"runs": 2, "seed": 0, "fast": True}),
    "localization_full4": ("localization", {"runs": 4, "seed": 0}),
    "localization-changed-light_fast": ("localization-changed-light", {"runs": 2, "seed": 0, "fast": True}),
    "localization-kidnap_fast": ("localization-kidnap", {"runs": 2, "seed": 0, "fast": True}),
    "localization-global_fast": ("localization-global", {"runs": 2, "seed": 0, "fast": True}),
    "cooperative_fast": ("cooperative", {"runs": 1, "seed": 0, "fast": True}),
    "arm_fast": ("arm", {"runs": 1, "seed": 0, "fast": True}),
    "arm_move_rot_fast": ("arm_move_rot", {"runs": 1, "seed": 0, "fast": True}),
    "arm_move_j_fast": ("arm_move_j", {"runs": 1, "seed": 0, "fast": True}),
    "arm_move_rnd_fast": ("arm_move_rnd", {"runs": 1, "seed": 0, "fast": True}),
    "tracking_fast": ("tracking", {"runs": 2, "seed": 0, "fast": True}),
    "recovery_fast": ("recovery", {"runs": 2, "seed": 0, "fast": True}),
    "recovery_nbv_fast": ("recovery_nbv", {"runs": 2, "seed": 0, "fast": True}),
}

#: Parts of ``traces`` that are drawings of the run (belief snapshots) rather than results.
FIGURE_KEYS = ("snapshots",)
#: Top-level keys the document gained after the recording (the run's configuration, typed
#: options and the profile's name, and the world's 3-D scene that ``probrob compare`` adds
#: for its report); ``fast`` was recorded and stays compared.
ADDED_KEYS = ("options", "profile", "scene")


def stripped(doc: dict) -> dict:
    """``doc`` without timing, versions, belief snapshots and :data:`ADDED_KEYS`; the world
    by file name only (the absolute path differs between clones)."""
    from probrob.experiments import strip_timing

    clean = strip_timing(doc)
    for key in ADDED_KEYS:
        clean.pop(key, None)
    for key in FIGURE_KEYS:
        clean.get("traces", {}).pop(key, None)
    if isinstance(clean.get("world"), str):
        clean["world"] = Path(clean["world"]).name
    return clean


def record_versions() -> None:
    """Write ``VERSIONS.json``: the libraries the fixtures are exact for."""
    from importlib import metadata
    import platform

    versions = {pkg: metadata.version(pkg) for pkg in ("numpy", "scipy", "scikit-learn",
                                                       "opencv-python-headless", "numba", "filterpy")}
    versions["python"] = platform.python_version()
    (BASELINE / "VERSIONS.json").write_text(json.dumps(versions, indent=1, sort_keys=True) + "\n",
                                            encoding="utf-8")


def record(case: str) -> Path:
    """Run ``case`` and write its fixture."""
    from probrob.experiments import compare

    scenario, kwargs = CASES[case]
    t0 = time.perf_counter()
    doc = stripped(compare(scenario, **kwargs))
    out = BASELINE / f"{case}.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(doc, indent=1, sort_keys=True, allow_nan=False) + "\n", encoding="utf-8")
    record_versions()
    print(f"{case}: {time.perf_counter() - t0:.1f} s -> {out} ({out.stat().st_size} bytes)", flush=True)
    return out


def library_change() -> str | None:
    """Why exact equality cannot hold here, or None: the fixtures were recorded with the
    libraries in ``VERSIONS.json``; another minor version of numpy, scipy, scikit-learn,
    OpenCV, numba or filterpy (or of Python) rounds differently, and the metrics move in
    their last digits."""
    from importlib import metadata
    import platform

    recorded = json.loads((BASELINE / "VERSIONS.json").read_text(encoding="utf-8"))
    for pkg, version in recorded.items():
        here = platform.python_version() if pkg == "python" else metadata.version(pkg)
        if here.split(".")[:2] != version.split(".")[:2]:
            return f"the fixtures were recorded with {pkg} {version}; this is {here}"
    return None


@pytest.mark.parametrize("case", sorted(CASES))
def test_metrics_equal_the_recorded_ones(case):
    from probrob.experiments import compare, diff_results, metrics_equal

    if (why := library_change()) is not None:
        pytest.skip(why)

    path = BASELINE / f"{case}.json"
    recorded = json.loads(path.read_text(encoding="utf-8"))
    scenario, kwargs = CASES[case]
    now = json.loads(json.dumps(stripped(compare(scenario, **kwargs)), allow_nan=False))
    assert metrics_equal(now, recorded), (
        f"{case}: results differ from {path.name} at {diff_results(now, recorded)[:12]}")


if __name__ == "__main__":
    for name in sys.argv[1:] or list(CASES):
        record(name)
