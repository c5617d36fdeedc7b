"""Print the clean-versus-realistic tables of docs/cooperative.md and docs/arm.md.

Each table is drawn from ``probrob compare ... --json`` documents only (the commands are in
those pages, beside the tables)::

    python docs/realistic_tables.py cooperative coop_clean.json,coop_sensor_only.json \
        coop_realistic.json
    python docs/realistic_tables.py arm arm_realistic.json,arm_move_rot_realistic.json,...

(for the arm, the documents of Move_lin, Move_rot, Move_J and Move_rnd, in that order).
"""

from __future__ import annotations

import json
import math
import sys

from probrob.experiments.cooperative import PAPER_TABLE

#: Our data sets and the paper's data set each is modelled on (the world files' comments).
DATASETS = {"room": 1, "lab": 3, "corridor": 2, "clutter": 4, "far": 5}
COOP_METHODS = ("bidirectional_icp", "forward_icp", "point_to_point_icp", "ransac_only")
#: Table I of the eye-in-hand paper: Joints (mrad) and TR (mm) per motion, then Moves.
ARM_PAPER = {"Move_lin": (13.90, 2.59), "Move_rot": (20.56, 4.22), "Move_J": (29.38, 6.05),
             "Move_rnd": (25.40, 13.09)}
ARM_METHODS = ("slam_ik", "vo_ik", "slam_ik_kalman")


def _mean(doc: dict, estimator: str, key: str) -> float:
    metric = doc["estimators"].get(estimator, {}).get("metrics", {}).get(key)
    return math.nan if metric is None or metric.get("mean") is None else float(metric["mean"])


def _fmt(v: float, digits: int = 3) -> str:
    return "n/a" if not math.isfinite(v) else f"{v:.{digits}g}"


def _key(doc: dict, dataset: str) -> str:
    """The metric prefix of ``dataset`` in ``doc`` (``lab`` or ``lab_realistic``)."""
    first = next(iter(doc["estimators"].values()))["metrics"]
    for prefix in (dataset, f"{dataset}_realistic", f"{dataset}_sensor_only"):
        if f"{prefix}_location_error_mm" in first:
            return prefix
    raise ValueError(f"documents: no data set {dataset!r} in the results")


def cooperative_tables(clean: dict, sensor_only: dict, real: dict) -> str:
    docs = (clean, sensor_only, real)
    rows = ["| data set (paper's) | range mean (m), ours / paper | location (mm), clean / sensor "
            "only / realistic / paper | orientation (deg), clean / sensor only / realistic / paper |",
            "|---|---|---|---|"]
    for d, paper in DATASETS.items():
        _, mean, loc, ori, _ = PAPER_TABLE[paper - 1]

        def cell(key: str) -> str:
            values = [_fmt(_mean(doc, "bidirectional_icp", f"{_key(doc, d)}_{key}")) for doc in docs]
            return f"{values[0]} / {values[1]} / **{values[2]}**"

        rng = _fmt(_mean(real, "bidirectional_icp", f"{_key(real, d)}_range_mean_m"))
        rows.append(f"| {d} ({paper}) | {rng} / {mean} | {cell('location_error_mm')} / {loc} | "
                    f"{cell('orientation_error_deg')} / {ori} |")
    for label, doc in (("sensor only", sensor_only), ("realistic", real)):
        rows += ["", f"| data set ({label}) | " + " | ".join(f"`{m}` (mm / deg)" for m in COOP_METHODS)
                 + " | localized / robots |", "|---|" + "---|" * (len(COOP_METHODS) + 1)]
        for d in DATASETS:
            k = _key(doc, d)
            cells = [f"{_fmt(_mean(doc, m, k + '_location_error_mm'))} / "
                     f"{_fmt(_mean(doc, m, k + '_orientation_error_deg'))}" for m in COOP_METHODS]
            loc = (f"{_fmt(_mean(doc, 'bidirectional_icp', k + '_robots_localized'))} / "
                   f"{_fmt(_mean(doc, 'bidirectional_icp', k + '_robots_total'))}")
            rows.append(f"| {d} | " + " | ".join(cells) + f" | {loc} |")
    return "\n".join(rows) + "\n"


def arm_tables(real: list[dict]) -> str:
    rows = ["| motion | runs | `slam_ik` Joints (mrad), realistic / paper | ratio | "
            "TR (mm), realistic / paper | ratio | bias / std of Joints (mrad) |",
            "|---|---:|---|---:|---|---:|---|"]
    for (name, (pj, pt)), r in zip(ARM_PAPER.items(), real):
        j_r, t_r = _mean(r, "slam_ik", "joints_rms_mrad"), _mean(r, "slam_ik", "tr_rms_mm")
        split = (f"{_fmt(_mean(r, 'slam_ik', 'joints_bias_mrad'))} / "
                 f"{_fmt(_mean(r, 'slam_ik', 'joints_std_mrad'))}")
        rows.append(f"| {name} | {r['runs']} | **{_fmt(j_r)}** / {pj} | {j_r / pj:.2f} | "
                    f"**{_fmt(t_r)}** / {pt} | {t_r / pt:.2f} | {split} |")
    rows += ["", "| motion (realistic) | " + " | ".join(f"`{m}` Joints (mrad) / TR (mm)"
                                                      for m in ARM_METHODS) + " |",
             "|---|" + "---|" * len(ARM_METHODS)]
    for name, r in zip(ARM_PAPER, real):
        cells = [f"{_fmt(_mean(r, m, 'joints_rms_mrad'))} / {_fmt(_mean(r, m, 'tr_rms_mm'))}"
                 for m in ARM_METHODS]
        rows.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(rows) + "\n"


def main(argv: list[str]) -> None:
    def load(paths: str) -> list[dict]:
        return [json.load(open(p)) for p in paths.split(",")]

    if len(argv) == 3 and argv[0] == "cooperative":
        print(cooperative_tables(*load(argv[1]), load(argv[2])[0]), end="")
    elif len(argv) == 2 and argv[0] == "arm":
        print(arm_tables(load(argv[1])), end="")
    else:
        raise SystemExit(__doc__)


if __name__ == "__main__":
    main(sys.argv[1:])
