"""The recordings that ship with probrob: one small recording per lecture's comparison.

They let the coursework notebooks run to the end without PyBullet, in their fast mode: a
cell that would render a live comparison replays the shipped recording of the same
comparison instead (:func:`probrob.recordings.compare_recorded`, the same metrics as the live
run). Each recording is made by :func:`probrob.recordings.record` at the settings in
:data:`SHIPPED` (the notebooks' own fast-mode settings), so it is regenerated, bit for bit
in content, by::

    python -m probrob.recordings.shipped            # all of them (needs probrob[sim])
    python -m probrob.recordings.shipped corridor   # one

Beside each recording, ``metrics.json`` holds the metrics of its replay (per estimator, as
in the results document) at the time it was made; a test replays every shipped recording
and checks its metrics against that file, and re-records the cheapest one and checks it
against the shipped files, so a change to an estimator or a scenario cannot leave them
silently stale. Each episode names its world as ``worlds/NAME.toml`` (the packaged world),
not the folder of the machine that made it.
"""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

__all__ = ["SHIPPED", "ShippedRecording", "shipped", "shipped_metrics", "make_shipped",
           "document_metrics", "DATA_DIR", "METRICS_FILE"]

#: Where the shipped recordings live inside the package (one folder per name).
DATA_DIR = Path(__file__).resolve().parents[1] / "data" / "recordings"
#: The replay's results document, written beside each shipped recording.
METRICS_FILE = "metrics.json"


@dataclass(frozen=True)
class ShippedRecording:
    """The settings a shipped recording is made with (``probrob record`` options).

    ``probrob record SCENARIO --runs RUNS --seed SEED --fast -e ESTIMATORS -o KEY=VALUE``.
    """

    scenario: str
    runs: int
    seed: int
    estimators: tuple[str, ...] | None = None
    options: dict[str, Any] = field(default_factory=dict)

    def command(self, out: str | Path) -> str:
        """The ``probrob record`` command line that makes this recording in ``out``."""
        parts = ["probrob", "record", self.scenario, "--runs", str(self.runs), "--seed",
                 str(self.seed), "--fast"]
        if self.estimators:
            parts += ["-e", ",".join(self.estimators)]
        for key, value in self.options.items():
            text = ",".join(value) if isinstance(value, (tuple, list)) else str(value)
            parts += ["-o", f"{key}={text}"]
        return " ".join(parts + ["--out", str(out)])


_NOTEBOOK_02 = ("nearest", "growing", "pomdp", "pomdp_2cam")

#: name -> settings: the comparisons the notebooks run in fast mode (``PROBROB_FAST=1``).
SHIPPED: dict[str, ShippedRecording] = {
    "corridor": ShippedRecording("corridor", runs=2, seed=3),                     # notebook 01
    "localization": ShippedRecording("localization", runs=2, seed=0),             # notebook 02
    "localization-kidnap": ShippedRecording("localization-kidnap", runs=2, seed=0,
                                            estimators=_NOTEBOOK_02),
    "localization-changed-light": ShippedRecording("localization-changed-light", runs=2, seed=0,
                                                   estimators=_NOTEBOOK_02),
    "tracking": ShippedRecording("tracking", runs=2, seed=0),                     # notebook 03
    "arm": ShippedRecording("arm", runs=1, seed=0),                               # notebook 04
    "cooperative": ShippedRecording("cooperative", runs=1, seed=4,                # notebook 06
                                    options={"datasets": ("coop_room",)}),
}


def _check_name(name: str) -> ShippedRecording:
    if not isinstance(name, str) or name not in SHIPPED:
        raise ValueError(f"name: expected one of the shipped recordings {sorted(SHIPPED)}, "
                         f"got {name!r}")
    return SHIPPED[name]


def shipped(name: str) -> Path:
    """The folder of the shipped recording ``name`` (a key of :data:`SHIPPED`).

    >>> from probrob.recordings import compare_recorded, shipped     # doctest: +SKIP
    >>> doc = compare_recorded("corridor", shipped("corridor"))      # doctest: +SKIP

    Raises
    ------
    ValueError
        ``name`` is not a shipped recording.
    FileNotFoundError
        The package was installed without its data (the folder is missing).
    """
    _check_name(name)
    path = DATA_DIR / name
    if not (path / "recording.json").is_file():
        raise FileNotFoundError(f"{path}: the shipped recording {name!r} is missing (regenerate "
                                "it: python -m probrob.recordings.shipped " + name + ")")
    return path


def shipped_metrics(name: str) -> dict[str, Any]:
    """The metrics stored beside the shipped recording ``name`` when it was made
    (:func:`document_metrics` of its replay's results document)."""
    return json.loads((shipped(name) / METRICS_FILE).read_text(encoding="utf-8"))


def make_shipped(name: str, out: str | Path | None = None) -> Path:
    """(Re)make the shipped recording ``name`` in ``out`` (default: the package's data folder),
    with the replay's results document beside it; return the folder. Needs probrob[sim]."""
    from probrob.recordings.record import record
    from probrob.recordings.replay import compare_recorded

    settings = _check_name(name)
    out = DATA_DIR / name if out is None else Path(out)
    spec_options = dict(settings.options) or None
    record(settings.scenario, out, runs=settings.runs, seed=settings.seed,
           estimators=list(settings.estimators) if settings.estimators else None,
           options=spec_options, fast=True, overwrite=True)
    portable_world_paths(out)
    doc = compare_recorded(settings.scenario, out, settings.estimators)
    (out / METRICS_FILE).write_text(json.dumps(document_metrics(doc), indent=1, sort_keys=True)
                                    + "\n", encoding="utf-8")
    return out


def portable_world_paths(root: str | Path) -> None:
    """Write each episode's ``world_path`` of a packaged world as ``worlds/NAME.toml``, so
    that a shipped recording names no folder of the machine that made it."""
    from probrob.recordings.layout import write_json_file
    from probrob.sim.paths import worlds_dir

    worlds = worlds_dir().resolve()
    for path in sorted(Path(root).glob("episode_*/episode.json")):
        doc = json.loads(path.read_text(encoding="utf-8"))
        where = doc.get("world_path")
        if where is not None and Path(where).resolve().is_relative_to(worlds):
            doc["world_path"] = "worlds/" + Path(where).resolve().relative_to(worlds).as_posix()
            write_json_file(path, doc)


def document_metrics(doc: dict[str, Any]) -> dict[str, Any]:
    """``{estimator: its metrics}`` of a results document, JSON-normalised (what
    ``metrics.json`` holds: the numbers a stale recording or estimator would change)."""
    from probrob.experiments.results import strip_timing

    return {name: entry["metrics"] for name, entry in strip_timing(doc)["estimators"].items()}


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m probrob.recordings.shipped [NAME ...]``: remake the shipped recordings."""
    names = list(argv if argv is not None else sys.argv[1:]) or list(SHIPPED)
    for name in names:
        _check_name(name)
    for name in names:
        path = make_shipped(name)
        size = sum(p.stat().st_size for p in path.rglob("*") if p.is_file())
        print(f"{name}: {SHIPPED[name].command(path)}  ({size / 1e6:.2f} MB)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
