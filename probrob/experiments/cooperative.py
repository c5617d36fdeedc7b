"""``probrob compare cooperative``: Wang et al.'s cooperative pose estimation and its baselines.

The episode runs through the data sets (``worlds/coop_*.toml``; all five by default,
``--world coop_lab`` for one, ``--option datasets=coop_room,coop_far`` for some), a few
snapshots each (profile ``fast``: one snapshot of at most three robots); every method
localizes the whole team from each snapshot's RGB-D views
(:class:`~probrob.cooperative.estimator.CooperativeLocalizer`):

* ``bidirectional_icp`` -- the paper's bidirectionally weighted point-to-plane ICP;
* ``forward_icp`` -- the same, forward direction only;
* ``point_to_point_icp`` -- Kabsch updates on the same correspondences;
* ``ransac_only`` -- the ORB + RANSAC initial poses, no refinement.

Metrics per data set ``d`` (the world name without ``coop_``), as in the paper's table:
``d_range_max_m`` / ``d_range_mean_m`` (sensing range of the depth images), and over the
robots localized in every snapshot ``d_location_error_mm``, ``d_orientation_error_deg``,
``d_relative_error_pct`` (location error / true distance to the reference robot), then
``d_robots_localized`` (reference included, mean over snapshots) of ``d_robots_total``.
:func:`paper_table` lays the document out as the paper does (rows = data sets).

The poses are in the reference robot's camera frame; the reference robot is never
counted in the errors.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from probrob.core.metrics import position_error, rotation_angle_error
from probrob.experiments.episode import EpisodeResult
from probrob.experiments.options import option
from probrob.experiments.registry import ScenarioSpec, register_scenario

__all__ = ["make_cooperative", "cooperative_metrics", "team_errors", "relative_pose_errors", "paper_table",
           "METHODS", "PAPER_TABLE", "CooperativeOptions", "CooperativeProfile", "COOPERATIVE_PROFILES"]

#: The five data sets (:data:`probrob.sim.cooperative.DEFAULT_DATASETS`, named here so that
#: this module stays free of pybullet).
DATASETS = ("coop_room", "coop_lab", "coop_corridor", "coop_clutter", "coop_far")


@dataclass(frozen=True)
class CooperativeOptions:
    """What ``probrob compare cooperative`` runs on."""

    datasets: tuple[str, ...] = option(DATASETS, "the data sets, world files or names, in order")

    def __post_init__(self) -> None:
        if not self.datasets:
            raise ValueError("datasets: expected at least one data set (a coop_* world)")


@dataclass(frozen=True)
class CooperativeProfile:
    """The size of a cooperative run."""

    n_snapshots: int | None = option(None, "snapshots per data set (None: the world file's)")
    max_robots: int | None = option(None, "robots per team at most (None: the whole team)")


COOPERATIVE_PROFILES = {"full": CooperativeProfile(),
                        "fast": CooperativeProfile(n_snapshots=1, max_robots=3)}

#: The paper's Table (indoor, real-world data sets 1-5): range max, mean (m), location (mm),
#: orientation (deg), relative error (%).
PAPER_TABLE = ((1.92, 1.47, 10.0, 1.6, 2.26), (6.23, 1.72, 14.8, 2.3, 1.36),
               (3.95, 1.86, 25.1, 2.7, 1.39), (1.79, 1.41, 12.6, 2.1, 1.12),
               (6.02, 4.14, 64.7, 6.2, 3.81))

METHODS = {"bidirectional_icp": "bidirectional", "forward_icp": "forward",
           "point_to_point_icp": "point_to_point", "ransac_only": "none"}


# -- scenario and estimators ----------------------------------------------------------------
def make_cooperative(world: str | None, options: CooperativeOptions,
                     profile: CooperativeProfile) -> Any:
    """The data sets of ``options`` (or the one data set ``world``, a name or a path).

    Raises
    ------
    ValueError
        If both ``world`` and ``options.datasets`` other than the default name data sets.
    """
    from probrob.sim.cooperative import CooperativeScenario

    if world is not None and options.datasets != DATASETS:
        raise ValueError(f"world: {world!r} and the option datasets both name the data sets; "
                         "give --world for one data set or --option datasets=... for several")
    worlds = options.datasets if world is None else (world,)
    if world is None:
        from probrob.core.errors import WorldError
        from probrob.sim.paths import resolve_world_path

        for name in worlds:
            try:
                resolve_world_path(name)
            except WorldError as err:
                raise ValueError(f"option datasets: {err}") from None
    return CooperativeScenario(worlds, n_snapshots=profile.n_snapshots, max_robots=profile.max_robots)


def _localizer(scenario: Any, refinement: str) -> Any:
    from probrob.cooperative.estimator import CooperativeLocalizer

    return CooperativeLocalizer(scenario.n_robots, refinement)


def bidirectional_icp(scenario: Any) -> Any:
    return _localizer(scenario, "bidirectional")


def forward_icp(scenario: Any) -> Any:
    return _localizer(scenario, "forward")


def point_to_point_icp(scenario: Any) -> Any:
    return _localizer(scenario, "point_to_point")


def ransac_only(scenario: Any) -> Any:
    return _localizer(scenario, "none")


def describe_cooperative(scenario: Any) -> dict:
    """Data sets, team sizes and sensing ranges per step (from the observations)."""
    return scenario.describe()


def snapshot_team(belief: Any) -> dict:
    """The generic Gaussian snapshot keys plus the whole mean, the flags and the tree."""
    mean = np.asarray(belief.mean(), dtype=np.float64)
    return {"kind": "gaussian", "mean": float(mean[0]),
            "std": float(math.sqrt(max(belief.cov()[0, 0], 0.0))),
            "pose_mean": mean.tolist(), "localized": [bool(v) for v in belief.localized],
            "parent": [int(p) for p in belief.parent]}


# -- metrics ------------------------------------------------------------------------------
def team_errors(state: np.ndarray, truth: np.ndarray, n_present: int) -> dict[str, np.ndarray]:
    """Errors of the localized robots among the first ``n_present`` of one step.

    ``state`` and ``truth`` are in the layout of
    :func:`~probrob.cooperative.estimator.team_state_layout` (N robots). Returns
    ``robots`` (indices of the localized robots), ``location_mm``, ``orientation_deg`` and
    ``relative_pct`` (location error / ||t_true||), one entry per localized robot.
    """
    m = (len(state)) // 7
    flags = np.asarray(state[6 * m:6 * m + n_present - 1]) > 0.5
    robots = np.flatnonzero(flags) + 1
    est = np.asarray(state[:6 * m], dtype=np.float64).reshape(m, 6)[robots - 1]
    tru = np.asarray(truth[:6 * m], dtype=np.float64).reshape(m, 6)[robots - 1]
    if robots.size == 0:
        empty = np.zeros(0)
        return {"robots": robots, "location_mm": empty, "orientation_deg": empty,
                "relative_pct": empty}
    # both poses are T_0i; the location error is |t_est - t_true|, the orientation error
    # the geodesic angle |log(R_true^T R_est)|
    loc = np.linalg.norm(est[:, :3] - tru[:, :3], axis=1)
    ang = (Rotation.from_rotvec(tru[:, 3:]).inv() * Rotation.from_rotvec(est[:, 3:])).magnitude()
    return {"robots": robots, "location_mm": 1e3 * loc, "orientation_deg": np.degrees(ang),
            "relative_pct": 100.0 * loc / np.linalg.norm(tru[:, :3], axis=1)}


def relative_pose_errors(T: np.ndarray | None, T_true: np.ndarray) -> tuple[float, float]:
    """Location error (mm) and orientation error (degrees) of one estimated pose.

    ``|t - t_true|`` and the geodesic angle ``|log(R_true^T R)|`` of a pose ``M_ab`` (4 x 4),
    the location and orientation errors of Wang, Şekercioğlu and Drummond's table (as
    :func:`team_errors` computes them per robot); ``(nan, nan)`` when ``T`` is ``None`` (no
    pose returned: a failed ICP, a disconnected robot).
    """
    T_true = np.asarray(T_true, dtype=np.float64)
    if T_true.shape != (4, 4):
        raise ValueError(f"T_true: expected a 4 x 4 transform, got shape {T_true.shape}")
    if T is None:
        return math.nan, math.nan
    T = np.asarray(T, dtype=np.float64)
    if T.shape != (4, 4):
        raise ValueError(f"T: expected a 4 x 4 transform or None, got shape {T.shape}")
    return (1e3 * position_error(T[:3, 3], T_true[:3, 3]),
            math.degrees(rotation_angle_error(T[:3, :3], T_true[:3, :3])))


def dataset_key(name: str) -> str:
    """``coop_lab`` -> ``lab`` (the metric prefix)."""
    return name[5:] if name.startswith("coop_") else name


def cooperative_metrics(result: EpisodeResult, context: dict) -> dict[str, float]:
    """The paper's table columns per data set for one method on one episode (module doc)."""
    out: dict[str, float] = {}
    per: dict[str, dict[str, list]] = {}
    for t, step in enumerate(context["steps"]):
        e = team_errors(result.states[t], result.truth[t], step["n_robots"])
        d = per.setdefault(step["dataset"], {k: [] for k in (
            "location_mm", "orientation_deg", "relative_pct", "localized", "total",
            "range_max", "range_mean")})
        for k in ("location_mm", "orientation_deg", "relative_pct"):
            d[k].extend(e[k].tolist())
        d["localized"].append(1 + e["robots"].size)
        d["total"].append(step["n_robots"])
        d["range_max"].append(step["range_max_m"])
        d["range_mean"].append(step["range_mean_m"])
    for name, d in per.items():
        key = dataset_key(name)

        def mean(v: list) -> float:
            return float(np.mean(v)) if v else float("nan")

        out[f"{key}_range_max_m"] = float(np.max(d["range_max"]))
        out[f"{key}_range_mean_m"] = mean(d["range_mean"])
        out[f"{key}_location_error_mm"] = mean(d["location_mm"])
        out[f"{key}_orientation_error_deg"] = mean(d["orientation_deg"])
        out[f"{key}_relative_error_pct"] = mean(d["relative_pct"])
        out[f"{key}_robots_localized"] = mean(d["localized"])
        out[f"{key}_robots_total"] = mean(d["total"])
    return out


def location_error_per_step(result: EpisodeResult) -> np.ndarray:
    """Mean location error (mm) of the localized robots at each step (NaN: none localized)."""
    m = result.states.shape[1] // 7
    out = np.full(result.states.shape[0], np.nan)
    for t in range(result.states.shape[0]):
        n_present = 1 + int(np.sum(result.truth[t, 6 * m:] > 0.5))
        e = team_errors(result.states[t], result.truth[t], n_present)["location_mm"]
        if e.size:
            out[t] = float(e.mean())
    return out


# -- the paper's layout ----------------------------------------------------------------------
def paper_table(doc: dict, *, digits: int = 3) -> str:
    """Markdown table in the paper's layout: one row per (data set, method), run means.

    Columns: data set, method, sensing range max / mean (m), location error (mm),
    orientation error (deg), relative error (%), robots localized / total; then the
    paper's real-world rows for reference.
    """
    rows = ["| data set | method | range max (m) | range mean (m) | location (mm) | "
            "orientation (deg) | relative (%) | localized / robots |",
            "|---|---|---:|---:|---:|---:|---:|---:|"]
    names = list(doc["estimators"])
    first = doc["estimators"][names[0]]["metrics"]
    datasets = [k[:-len("_range_max_m")] for k in first if k.endswith("_range_max_m")]

    def get(est: str, key: str) -> float:
        s = doc["estimators"][est]["metrics"].get(key)
        return float("nan") if s is None or s.get("mean") is None else float(s["mean"])

    def fmt(v: float) -> str:
        return "n/a" if not math.isfinite(v) else f"{v:.{digits}g}"

    for d in datasets:
        for est in names:
            rows.append(f"| {d} | {est} | {fmt(get(est, d + '_range_max_m'))} | "
                        f"{fmt(get(est, d + '_range_mean_m'))} | "
                        f"{fmt(get(est, d + '_location_error_mm'))} | "
                        f"{fmt(get(est, d + '_orientation_error_deg'))} | "
                        f"{fmt(get(est, d + '_relative_error_pct'))} | "
                        f"{fmt(get(est, d + '_robots_localized'))} / "
                        f"{fmt(get(est, d + '_robots_total'))} |")
    for i, (hi, mean, loc, ori, rel) in enumerate(PAPER_TABLE, 1):
        rows.append(f"| paper {i} (real) | bidirectional (Wang et al.) | {hi} | {mean} | {loc} | "
                    f"{ori} | {rel} | - |")
    return "\n".join(rows) + "\n"


COOPERATIVE = register_scenario(ScenarioSpec(
    name="cooperative",
    description="Cooperative RGB-D pose estimation of a robot team (Wang et al. 2015): "
                "bidirectional weighted ICP against forward, point-to-point ICP and RANSAC "
                "only, on five data sets",
    make_scenario=make_cooperative,
    estimators={"bidirectional_icp": bidirectional_icp, "forward_icp": forward_icp,
                "point_to_point_icp": point_to_point_icp, "ransac_only": ransac_only},
    default_estimators=("bidirectional_icp", "forward_icp", "point_to_point_icp", "ransac_only"),
    metrics=cooperative_metrics,
    default_world="(option datasets)",     # for probrob list: the worlds are the data sets
    default_runs=3,
    figures="probrob.viz.cooperative:cooperative_figures",
    table="probrob.experiments.cooperative:paper_table",
    error=location_error_per_step,
    error_label="location error of the localized robots (mm)",
    describe=describe_cooperative,
    metrics_context=describe_cooperative,
    snapshot=snapshot_team,
    options=CooperativeOptions,
    profiles=COOPERATIVE_PROFILES,
))
