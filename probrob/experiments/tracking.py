"""``probrob compare tracking``: multi-view against single-view RBPF object pose tracking.

Naik et al., "Multi-view object pose distribution tracking for pre-grasp planning on mobile
robots" (ICRA 2022): the robot's camera approaches an object on a table
(:class:`~probrob.sim.tracking.scenario.TrackingScenario`, ``worlds/tracking_table.toml``); two
stationary external cameras with known poses watch it too. Estimators (the same filter, the
same code path, :class:`~probrob.tracking.MultiViewRBPF`):

* ``multi_view`` -- every camera (the prior has one component per camera that detects the
  object at step 0);
* ``single_view`` -- the robot camera only (``cameras=("robot",)``; PoseRBPF), its prior
  the robot camera's component;
* ``multi_view_dae``, ``single_view_dae`` -- the same two with the de-noising auto-encoder
  (PoseRBPF's encoder, :class:`~probrob.tracking.DenoisingAutoencoder`, trained on
  augmented renders of the object, weights cached as ``.npz``) in place of PCA: options
  :data:`~probrob.sim.tracking.codebook.DAE_OPTIONS` (``--fast``: the small
  :data:`~probrob.sim.tracking.codebook.DAE_FAST_OPTIONS`, trained in seconds). Measured on the 10
  degree grid (``--runs 16 --seed 22``, 6 of the 8 objects drawn): final ADD-S multi view
  8.6 mm with PCA vs 12.9 mm with the DAE, single view 19.0 vs 46.7 mm; PCA stays the
  default. The DAE
  code is steadier under augmentation (clean vs augmented render cosine 0.68 vs 0.14) but
  ranks the true rotation of real scene crops lower (median rank 53 vs 16 of 24,624) and
  separates misplaced crops less (best similarity at 2-5 cm offsets 0.90 vs 0.82 of the
  centred crop's), which costs the single view its translation.

Runs: run ``i`` tracks object ``objects[i % 8]`` (:meth:`TrackingScenario.select_run
<probrob.sim.tracking.TrackingScenario.select_run>` through the spec's ``begin_run``; the
run's seed draws the rest), so 32 runs see each object 4 times;
``--option objects=duck,mug`` restricts the pool (:class:`TrackingOptions`). The profiles
(:data:`TRACKING_PROFILES`): ``fast`` uses duck and cube, 4 steps, the 15 degree grid and 20
particles; ``full`` 12 steps, the paper's 5 degree grid (191,808 rotations; 1 min 22 s for
``--runs 16 --jobs 2`` on 2 cores, codebooks included), 100 particles; M = 50 locks the
three-camera filter into a wrong mode more often).

Metrics per run (errors of ``T^{cr_t}_o`` in the robot camera frame, over the steps
``0..n``): ``translation_error_{final,mean}_mm``, ``orientation_error_{final,mean}_deg``
(geodesic), ``translation_spread_final_mm``, ``orientation_spread_final_deg`` (the
estimate's uncertainty), ``orientation_loglik_{final,mean}`` (log R_t(bin of the true
rotation) + log N, 0 = uniform, floored at -30), ``add_final_mm``, ``adds_final_mm``,
``add_mean_mm``, ``adds_mean_mm`` (ADD / ADD-S over the visual mesh vertices),
``converge_steps`` (first step after which translation < 30 mm and orientation < 30 deg
stay, ``n`` if never), ``translation_coverage_95`` (the fraction of the steps after the translation
converged -- error below 30 mm from then on; the orientation is left out, a symmetric
object's need not converge -- whose true translation lies inside the 95 % ellipsoid of the
filter's particle Gaussian, ``d^2 <= chi2_3(0.95) = 7.81``; NaN if it never converges) with
``coverage_steps`` and ``coverage_inside`` (the counts, for pooling over runs: a calibrated
filter gives 0.95), ``object_index``, ``widened_updates`` / ``skipped_updates``
(updates whose fused likelihood underflowed, retried wider / skipped: the filter's
``underflow_widening``), and the per-step traces ``t_err_mm_kk`` / ``r_err_deg_kk``, the
uncertainties ``t_spread_mm_kk`` / ``r_spread_deg_kk`` and the
orientation log-likelihood ``loglik_kk`` (kk = 00..n) for the figures.

How the runner's channels are used: :class:`TrackingRBPF` (the filter, its prior restricted
to its cameras) records the state ``(t, rotvec, translation spread (m), orientation spread
(deg), widened updates, skipped updates, particle mean (3), upper triangle of the particle
covariance (6, m^2))`` and, as ``log_prob``, the orientation
log-likelihood of the truth.
"""

from __future__ import annotations

import functools
import math
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from probrob.core.estimator import Estimate
from probrob.experiments.episode import EpisodeResult
from probrob.experiments.options import option
from probrob.experiments.registry import ScenarioSpec, register_scenario
from probrob.experiments.scenarios import steps_to_threshold
from probrob.experiments.tracking_tables import (per_object, pooled_coverage, single_view_better,
                                                 tracking_table)
from probrob.tracking import MultiViewRBPF, RotationGrid, TranslationPrior

__all__ = ["TrackingRBPF", "make_tracking", "pooled_coverage", "translation_mahalanobis2", "multi_view", "single_view", "multi_view_dae",
           "single_view_dae", "tracking_metrics", "pose_errors", "add_metrics",
           "tracking_table", "single_view_better", "TrackingOptions", "TrackingProfile",
           "TRACKING_PROFILES"]


@dataclass(frozen=True)
class TrackingOptions:
    """What ``probrob compare tracking`` tracks."""

    objects: tuple[str, ...] = option((), "the objects the runs draw from; empty: the profile's "
                                          "pool, else the world's [tracking] objects")


@dataclass(frozen=True)
class TrackingProfile:
    """The scenario's and the filters' sizes of a tracking comparison."""

    n_steps: int = option(12, "steps of the approach after the first view")
    step_deg: float = option(5.0, "rotation grid spacing (deg) of the codebooks")
    n_particles: int = option(100, "particles of every filter")
    dae: str = option("full", "the auto-encoder's size: 'full' (DAE_OPTIONS) or 'fast'")
    objects: tuple[str, ...] = option((), "the object pool when the option objects is empty "
                                          "(empty: the world's)")


TRACKING_PROFILES = {"full": TrackingProfile(),
                     "fast": TrackingProfile(n_steps=4, step_deg=15.0, n_particles=20, dae="fast",
                                             objects=("duck", "cube"))}
TRANSLATION_CONVERGED_MM = 30.0
ORIENTATION_CONVERGED_DEG = 30.0
#: Orientation log-likelihoods below this (a true bin of probability ~0) count as this.
LOGLIK_FLOOR = -30.0


class _OrientationDensity:
    """A belief seen through the orientation marginal: ``log_prob(truth)`` is
    :meth:`~probrob.tracking.RBPFBelief.orientation_log_prob` of ``truth[3:6]``."""

    dim = 6

    def __init__(self, belief: Any):
        self.belief = belief

    def log_prob(self, truth: Any) -> float:
        r = np.array(truth, dtype=np.float64).reshape(-1)[3:6]
        return self.belief.orientation_log_prob(Rotation.from_rotvec(r))

    def mean(self) -> np.ndarray:
        return self.belief.mean()

    def cov(self) -> np.ndarray:
        return self.belief.cov()


class TrackingRBPF(MultiViewRBPF):
    """:class:`~probrob.tracking.MultiViewRBPF` as the comparison records it.

    * ``reset(prior)`` keeps only the prior components of cameras it uses (the single view
      starts from the robot camera's detection);
    * :meth:`estimate` returns the state ``(t (3), rotvec (3), translation spread (m),
      orientation spread (deg), updates with a widened likelihood, updates skipped)`` (the
      filter's counts since reset, see its ``underflow_widening``); its ``log_prob`` is the
      orientation log-likelihood of the truth.
    """

    def _reset(self, prior: Any, rng: np.random.Generator) -> Any:
        if self.cameras is not None and isinstance(prior, TranslationPrior) and prior.names:
            keep = [i for i, n in enumerate(prior.names) if n in self.cameras]
            if keep and len(keep) < len(prior.names):
                w = None if prior.weights is None else np.asarray(prior.weights)[keep]
                prior = TranslationPrior(np.asarray(prior.means)[keep],
                                         np.asarray(prior.covs)[keep], w,
                                         tuple(prior.names[i] for i in keep))
        return super()._reset(prior, rng)

    def estimate(self) -> Estimate:
        e = super().estimate()
        extra = [e.info[k] for k in ("translation_spread_m", "orientation_spread_deg",
                                     "widened_updates", "skipped_updates")]
        cov = np.asarray(e.belief.translation_cov(), dtype=np.float64)
        gauss = [np.asarray(e.belief.translation_mean(), dtype=np.float64), cov[_UPPER]]
        return Estimate(np.concatenate([e.state, extra, *gauss]), None, e.spread,
                        _OrientationDensity(e.belief), e.info)


#: The upper triangle of a 3 x 3 covariance (xx, xy, xz, yy, yz, zz), as the state stores it.
_UPPER = np.triu_indices(3)
#: Squared Mahalanobis radius of the 95 % ellipsoid of a 3-D Gaussian (chi-square, 3 dof).
CHI2_3_95 = 7.814727903251178


def translation_mahalanobis2(states: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """Squared Mahalanobis distance of the true translation from the filter's particle
    Gaussian, per row of the recorded state (mean in columns 10-12, the covariance's upper
    triangle in 13-18, metres); a singular covariance is regularised by 1e-12 m^2."""
    s = np.asarray(states, dtype=np.float64)
    d = np.asarray(truth, dtype=np.float64)[:, :3] - s[:, 10:13]
    cov = np.zeros((len(s), 3, 3))
    cov[:, _UPPER[0], _UPPER[1]] = s[:, 13:19]
    cov[:, _UPPER[1], _UPPER[0]] = s[:, 13:19]
    cov += 1e-12 * np.eye(3)
    return np.einsum("ki,ki->k", d, np.linalg.solve(cov, d[:, :, None])[:, :, 0])


# -- scenario and estimators -----------------------------------------------------------------
@functools.cache
def _scenario_class() -> type:
    """TrackingScenario with the comparison's profile (defined lazily: pybullet)."""
    from probrob.sim.tracking import TrackingScenario

    class ComparedTrackingScenario(TrackingScenario):
        """A :class:`~probrob.sim.tracking.TrackingScenario` built for a comparison.

        Attributes
        ----------
        profile : TrackingProfile
            The comparison's sizes; the filters' factories read ``n_particles`` and ``dae``.
        """

        def __init__(self, world: Any, profile: TrackingProfile, **kwargs: Any):
            super().__init__(world, None, **kwargs)
            self.profile = profile

    return ComparedTrackingScenario


def make_tracking(world: str | None, options: TrackingOptions, profile: TrackingProfile) -> Any:
    """The approach of ``world`` (default ``tracking_table``) to an object of the pool."""
    pool = options.objects or profile.objects or None
    return _scenario_class()(world or "tracking_table", profile, n_steps=profile.n_steps,
                             grid=RotationGrid(profile.step_deg), objects=pool)


def _filter(scenario: Any, cameras: Any, encoder: str = "pca") -> TrackingRBPF:
    profile = scenario.profile
    if encoder == "pca":
        codebook, enc = scenario.codebook("pca")       # no simulator import: replays run it
    else:
        from probrob.sim.tracking import DAE_FAST_OPTIONS, DAE_OPTIONS, DAE_TRAIN

        fast = profile.dae == "fast"
        codebook, enc = scenario.codebook("dae", DAE_FAST_OPTIONS if fast else DAE_OPTIONS,
                                          n_train=DAE_TRAIN[profile.dae])
    codebook.check_matches(object_name=scenario.object_name, grid=scenario.grid)
    alpha = 1.0 / (len(scenario.cameras) if cameras is None else len(cameras))
    return TrackingRBPF(codebook, enc, cameras=cameras, n_particles=profile.n_particles,
                        crop_size_m=scenario.config.crop_size_m,
                        likelihood_sigma=tempered_sigma(alpha))


#: The filters' kernel width of one view (PoseRBPF's sigma while tracking).
LIKELIHOOD_SIGMA = 0.05


def tempered_sigma(alpha: float, sigma: float = LIKELIHOOD_SIGMA) -> float:
    """The kernel width that raises the fused likelihood to the power ``alpha``.

    The filter fuses ``log L = sum_c -(s_c / s_max,c - 1)^2 / (2 sigma^2)`` over its views as
    if they were independent; they are not (one object model, one codebook, and the
    external cameras placed in the robot camera frame by the same noisy odometry), and
    with three views the product is so sharp that one translation particle takes all the
    weight (spread 2-3 mm against errors of 7-40 mm). ``alpha log L`` is the same sum with
    ``sigma / sqrt(alpha)``; the comparison uses ``alpha = 1 / K`` for K views (the fused
    evidence counted as one view's), so the single view keeps ``sigma``.
    """
    if not 0 < alpha <= 1:
        raise ValueError(f"alpha: expected a tempering exponent in (0, 1], got {alpha!r}")
    return sigma / math.sqrt(alpha)


def multi_view(scenario: Any) -> TrackingRBPF:
    """Every camera, PCA codebook."""
    return _filter(scenario, None)


def single_view(scenario: Any) -> TrackingRBPF:
    """The robot camera only (PoseRBPF), PCA codebook."""
    return _filter(scenario, (scenario.config.robot_camera,))


def multi_view_dae(scenario: Any) -> TrackingRBPF:
    """Every camera, de-noising auto-encoder codebook."""
    return _filter(scenario, None, "dae")


def single_view_dae(scenario: Any) -> TrackingRBPF:
    """The robot camera only, de-noising auto-encoder codebook."""
    return _filter(scenario, (scenario.config.robot_camera,), "dae")


def select_run(scenario: Any, run: int) -> None:
    """The ``begin_run`` hook: run ``run`` tracks ``objects[run % len(objects)]``."""
    scenario.select_run(run)


def tracking_prior(scenario: Any) -> TranslationPrior:
    """The scenario's prior from the first detection (segmentation + depth at step 0)."""
    return scenario.prior


def tracking_context(scenario: Any) -> dict:
    """Object, its index in the world's list and its model points (for ADD / ADD-S)."""
    return {"object": scenario.object_name,
            "object_index": scenario.config.objects.index(scenario.object_name),
            "model_points": scenario.model_points()}


def describe_tracking(scenario: Any) -> dict:
    return scenario.describe()


#: Translation particles a snapshot keeps (the heaviest), and bins per Euler-angle marginal.
SNAPSHOT_PARTICLES = 60
SNAPSHOT_ANGLE_BINS = 36


def orientation_marginals(belief: Any, bins: int = SNAPSHOT_ANGLE_BINS) -> dict[str, list[float]]:
    """The orientation histogram's marginals over the xyz Euler angles of its bins (degrees).

    ``sum_m w_m P_m(R_k)`` (the marginal histogram, computed here without touching the
    belief's cache) summed into ``bins`` bins of each angle: keys ``roll``, ``pitch``,
    ``yaw`` (probabilities, each sums to one) and ``edges_deg`` of each.
    """
    p = (belief.weights @ np.asarray(belief.histograms, dtype=np.float64)).astype(np.float64)
    p /= p.sum()
    with warnings.catch_warnings():           # bins at pitch +-90 deg: roll absorbs yaw
        warnings.simplefilter("ignore", UserWarning)
        angles = Rotation.from_matrix(belief.bin_matrices(np.arange(p.size))).as_euler("xyz", degrees=True)
    out: dict[str, list[float]] = {}
    for k, (name, lim) in enumerate((("roll", 180.0), ("pitch", 90.0), ("yaw", 180.0))):
        hist, edges = np.histogram(angles[:, k], bins=bins, range=(-lim, lim), weights=p)
        out[name], out[f"{name}_edges_deg"] = hist.tolist(), edges.tolist()
    return out


def snapshot_tracking(belief: Any) -> dict:
    """Generic Gaussian keys (translation x) plus the translation mean and the spreads, the
    heaviest :data:`SNAPSHOT_PARTICLES` translation particles (``particles``, metres, and
    ``particle_weights``) and :func:`orientation_marginals` (for the report's viewer)."""
    b = belief.belief if isinstance(belief, _OrientationDensity) else belief
    mean, cov = np.asarray(b.translation_mean()), np.asarray(b.translation_cov())
    out = {"kind": "gaussian", "mean": float(mean[0]), "std": float(math.sqrt(max(cov[0, 0], 0))),
           "translation_mean": mean.tolist(),
           "translation_spread_m": float(math.sqrt(max(np.trace(cov), 0.0)))}
    if hasattr(b, "translations") and hasattr(b, "histograms"):
        w = np.asarray(b.weights, dtype=np.float64)
        keep = np.argsort(-w, kind="stable")[:SNAPSHOT_PARTICLES]
        out["particles"] = np.asarray(b.translations, dtype=np.float64)[keep].tolist()
        out["particle_weights"] = w[keep].tolist()
        out["orientation"] = orientation_marginals(b)
    return out


# -- metrics ---------------------------------------------------------------------------------
def pose_errors(states: np.ndarray, truth: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Translation (mm) and geodesic orientation (deg) errors per row of ``(t, rotvec, ...)``."""
    s, t = np.array(states, float), np.array(truth, float)          # writable copies
    trans = 1e3 * np.linalg.norm(s[:, :3] - t[:, :3], axis=1)
    rot = (Rotation.from_rotvec(t[:, 3:6]).inv() * Rotation.from_rotvec(s[:, 3:6])).magnitude()
    return trans, np.degrees(rot)


def add_metrics(state: np.ndarray, truth: np.ndarray, points: np.ndarray) -> tuple[float, float]:
    """ADD and ADD-S (mm) of one pose over model points (n, 3):

        ADD   = mean_x || (R_e x + t_e) - (R_t x + t_t) ||
        ADD-S = mean_x min_y || (R_e x + t_e) - (R_t y + t_t) ||
    """
    x = np.asarray(points, float)
    state, truth = np.array(state, float), np.array(truth, float)
    est = Rotation.from_rotvec(state[3:6]).apply(x) + state[:3]
    tru = Rotation.from_rotvec(truth[3:6]).apply(x) + truth[:3]
    add = np.linalg.norm(est - tru, axis=1).mean()
    adds = cKDTree(tru).query(est)[0].mean()
    return 1e3 * float(add), 1e3 * float(adds)


def tracking_metrics(result: EpisodeResult, context: dict) -> dict[str, float]:
    """The metrics of the module docstring for one run."""
    trans, rot = pose_errors(result.states, result.truth)
    adds = np.array([add_metrics(s, t, context["model_points"])
                     for s, t in zip(result.states, result.truth)])
    ll = np.maximum(np.asarray(result.log_probs, float), LOGLIK_FLOOR)
    both = np.maximum(trans / TRANSLATION_CONVERGED_MM, rot / ORIENTATION_CONVERGED_DEG)
    converge = steps_to_threshold(both, 1.0)
    # coverage counts the steps after the translation alone converged (a symmetric object's
    # orientation error need not fall)
    t_converge = steps_to_threshold(trans, TRANSLATION_CONVERGED_MM)
    after = (np.arange(len(trans)) >= t_converge) & (trans < TRANSLATION_CONVERGED_MM)
    inside = translation_mahalanobis2(result.states, result.truth) <= CHI2_3_95
    out = {"object_index": float(context["object_index"]),
           "translation_error_final_mm": trans[-1], "translation_error_mean_mm": trans.mean(),
           "orientation_error_final_deg": rot[-1], "orientation_error_mean_deg": rot.mean(),
           "translation_spread_final_mm": 1e3 * result.states[-1, 6],
           "orientation_spread_final_deg": result.states[-1, 7],
           "orientation_loglik_final": ll[-1], "orientation_loglik_mean": ll.mean(),
           "add_final_mm": adds[-1, 0], "adds_final_mm": adds[-1, 1],
           "add_mean_mm": adds[:, 0].mean(), "adds_mean_mm": adds[:, 1].mean(),
           "converge_steps": float(converge),
           "coverage_steps": float(after.sum()),
           "coverage_inside": float(np.sum(inside & after)),
           "translation_coverage_95": float(np.mean(inside[after])) if after.any() else math.nan,
           "widened_updates": result.states[-1, 8], "skipped_updates": result.states[-1, 9]}
    for k in range(len(trans)):
        out[f"t_err_mm_{k:02d}"] = trans[k]
        out[f"r_err_deg_{k:02d}"] = rot[k]
        out[f"t_spread_mm_{k:02d}"] = 1e3 * result.states[k, 6]
        out[f"r_spread_deg_{k:02d}"] = result.states[k, 7]
        out[f"loglik_{k:02d}"] = ll[k]
    return {k: float(v) for k, v in out.items()}


def translation_error_mm(result: EpisodeResult) -> np.ndarray:
    return pose_errors(result.states, result.truth)[0]


TRACKING = register_scenario(ScenarioSpec(
    name="tracking",
    description="Multi-view RBPF object pose tracking (Naik et al. 2022) against the "
                "single-view PoseRBPF, a robot approaching objects on a table",
    make_scenario=make_tracking,
    estimators={"multi_view": multi_view, "single_view": single_view,
                "multi_view_dae": multi_view_dae, "single_view_dae": single_view_dae},
    default_estimators=("multi_view", "single_view"),
    metrics=tracking_metrics,
    default_world="tracking_table",
    default_runs=16,
    figures="probrob.viz.tracking:tracking_figures",
    table="probrob.experiments.tracking_tables:tracking_table",
    error=translation_error_mm,
    error_label="translation error (mm)",
    describe=describe_tracking,
    prior=tracking_prior,
    metrics_context=tracking_context,
    begin_run=select_run,
    snapshot=snapshot_tracking,
    options=TrackingOptions,
    profiles=TRACKING_PROFILES,
))
