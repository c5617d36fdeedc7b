"""The tables of ``probrob compare tracking``: final-step metrics per object and estimator.

The metrics are :func:`probrob.experiments.tracking.tracking_metrics`'s; the translation
coverage is pooled over the converged steps of the runs (:func:`pooled_coverage`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["per_object", "pooled_coverage", "single_view_better", "tracking_table"]


_COLUMNS = (("translation_error_final_mm", "t err (mm)"),
            ("orientation_error_final_deg", "R err (deg)"),
            ("add_final_mm", "ADD (mm)"), ("adds_final_mm", "ADD-S (mm)"),
            ("orientation_loglik_final", "log R(true)"),
            ("translation_spread_final_mm", "t spread (mm)"),
            ("orientation_spread_final_deg", "R spread (deg)"),
            ("converge_steps", "steps to converge"),
            ("translation_coverage_95", "t in 95 %"))


def per_object(doc: dict, estimator: str, key: str) -> dict[str, list[float]]:
    """Per-run values of metric ``key`` grouped by object name (``scenario_info`` objects)."""
    m = doc["estimators"][estimator]["metrics"]
    names = (doc.get("scenario_info") or {}).get("objects") or []
    out: dict[str, list[float]] = {}
    for idx, v in zip(m["object_index"]["runs"], m[key]["runs"]):
        name = names[int(idx)] if int(idx) < len(names) else str(int(idx))
        out.setdefault(name, []).append(float(v))
    return out


def tracking_table(doc: dict, *, digits: int = 3) -> str:
    """Markdown: final-step metrics per (object, estimator), run means, then all runs, then
    the runs where the single view ends with the lower ADD-S."""
    ests = list(doc["estimators"])
    rows = ["| object | estimator | runs | " + " | ".join(c for _, c in _COLUMNS) + " |",
            "|---|---|---:|" + "---:|" * len(_COLUMNS)]

    def fmt(v: float) -> str:
        return "n/a" if not math.isfinite(v) else f"{v:.{digits}g}"

    objects = list(per_object(doc, ests[0], "object_index"))
    for obj in sorted(objects) + ["all"]:
        for est in ests:
            vals = []
            for key, _ in _COLUMNS:
                if key == "translation_coverage_95":        # pooled over converged steps
                    vals.append(fmt(pooled_coverage(doc, est, None if obj == "all" else [obj])))
                    continue
                runs = doc["estimators"][est]["metrics"][key]["runs"] if obj == "all" \
                    else per_object(doc, est, key)[obj]
                vals.append(fmt(float(np.mean(runs))))
            n = len(doc["estimators"][est]["metrics"]["object_index"]["runs"]) if obj == "all" \
                else len(per_object(doc, est, "object_index")[obj])
            rows.append(f"| {obj} | {est} | {n} | " + " | ".join(vals) + " |")
    rows.append("")
    rows.append("True translation inside the filter's 95 % ellipsoid, pooled over the converged "
                "steps of all runs: " + ", ".join(
                    f"{est} {fmt(pooled_coverage(doc, est))}" for est in ests) + ".")
    for multi, single in _PAIRS:
        if {multi, single} <= set(ests):
            better = single_view_better(doc, multi, single)
            n = len(doc["estimators"][multi]["metrics"]["object_index"]["runs"])
            rows.append("")
            rows.append(f"Single view ends with the lower ADD-S in {len(better)} of {n} runs"
                        + ("" if multi == "multi_view" else f" ({single} vs {multi})")
                        + (": " + ", ".join(f"run {i} ({o}: {fmt(s)} vs {fmt(m)} mm)"
                                            for i, o, s, m in better) if better else "."))
    return "\n".join(rows) + "\n"


def pooled_coverage(doc: dict, estimator: str, objects: Any = None) -> float:
    """``sum coverage_inside / sum coverage_steps`` over the runs (of ``objects`` only, if
    given): the fraction of all converged steps with the truth in the 95 % ellipsoid; NaN
    (printed n/a) for a document from before the filters recorded their coverage."""
    if "coverage_inside" not in doc["estimators"][estimator]["metrics"]:
        return math.nan
    inside, steps = (per_object(doc, estimator, k) for k in ("coverage_inside", "coverage_steps"))
    keep = list(inside) if objects is None else [o for o in objects if o in inside]
    n = sum(sum(steps[o]) for o in keep)
    return sum(sum(inside[o]) for o in keep) / n if n else math.nan


_PAIRS = (("multi_view", "single_view"), ("multi_view_dae", "single_view_dae"))


def single_view_better(doc: dict, multi: str = "multi_view", single: str = "single_view",
                       key: str = "adds_final_mm") -> list[tuple[int, str, float, float]]:
    """The runs where ``single`` ends with a lower ``key`` than ``multi``: ``(run, object,
    single's value, multi's value)`` each (the paper's "where single view does better")."""
    for est in (multi, single):
        if est not in doc["estimators"]:
            raise ValueError(f"multi / single: no estimator {est!r} in the document "
                             f"(has {sorted(doc['estimators'])})")
    m = doc["estimators"][multi]["metrics"]
    sv = doc["estimators"][single]["metrics"]
    names = (doc.get("scenario_info") or {}).get("objects") or []
    return [(i, names[int(o)] if int(o) < len(names) else str(int(o)), float(b), float(a))
            for i, (o, a, b) in enumerate(zip(m["object_index"]["runs"], m[key]["runs"],
                                              sv[key]["runs"])) if b < a]
