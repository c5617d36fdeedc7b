# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: percent
#       format_version: '1.3'
#       jupytext_version: 1.19.8
#   kernelspec:
#     display_name: Python 3 (ipykernel)
#     language: python
#     name: python3
# ---

# %% [markdown]
# # Lecture 3: multi-view object pose tracking with a Rao-Blackwellised particle filter
#
# A mobile robot drives towards a table to grasp an object. Its camera sees the object from
# far away first, small and from one side; two stationary cameras on the far side of the
# table see it too. How well does the robot know the object's **pose** -- its position *and*
# its orientation -- and how sure is it? L. Naik, T. M. Iversen, A. Kramberger, J. Wilm and
# N. Krüger, *Multi-view object pose distribution tracking for pre-grasp planning on mobile
# robots* (ICRA 2022) extend PoseRBPF (X. Deng et al., T-RO 2021) to fuse the external
# cameras. The belief over the pose is factored (Rao-Blackwellisation):
#
# $$
# P(T_t, R_t \mid Z_{1:t}) = P(T_t \mid Z_{1:t})\; P(R_t \mid T_t, Z_{1:t})
# $$
#
# * $P(T_t \mid Z_{1:t})$: $M$ **translation particles** $T_m$ with weights $w_m$;
# * $P(R_t \mid T_t, Z_{1:t})$: for every particle a **histogram** over a grid of rotations
#   of SO(3), updated in closed form by comparing image crops with a **codebook** of
#   rendered views.
#
# This notebook goes through the pieces one by one: the codebook (section 1), the
# likelihood (section 2), the filter on one episode, single- against multi-view (section 3),
# the histograms over SO(3) (section 4), and the comparison over many episodes (section 5).
# The equations are in the docs chapter (`docs/tracking.md`); everything below uses
# probrob's public API (`probrob.tracking`, `probrob.sim.tracking`,
# `probrob.experiments`). Set `PROBROB_FAST=1` for a short run on a coarse grid (the test
# suite does).

# %%
import os

import matplotlib.pyplot as plt
import numpy as np
from IPython.display import Markdown, display
from scipy.spatial.transform import Rotation

from probrob.viz.notebook import have_sim

FAST = os.environ.get("PROBROB_FAST", "0") == "1"
SIM = have_sim()   # PyBullet installed (probrob[sim])? Without it: the shipped recordings
PROFILE = "fast" if FAST else "full"   # the comparisons' size (`probrob list` shows each's)
SEED = 0
OBJECT = "duck"                      # one of the eight objects of worlds/tracking_table.toml
STEP_DEG = 15.0 if FAST else 10.0    # orientation bins (the paper: 5 degrees)
N_PARTICLES = 20 if FAST else 100    # M translation particles
N_STEPS = 4 if FAST else 12          # steps of the approach after the first frame
RUNS = 2 if FAST else 16             # episodes of the comparison in section 5
print(f"FAST={FAST}: {STEP_DEG:g} degree grid, M = {N_PARTICLES}, {N_STEPS} steps, "
      f"{RUNS} comparison runs")

# %% [markdown]
# ## 0. The scene
#
# `TrackingScenario` reads `worlds/tracking_table.toml`: eight objects from `pybullet_data`
# on a table, a mobile robot whose camera approaches one of them, and two stationary
# external cameras with known poses. Every step the robot drives closer and each camera
# renders a grey image in which only the tracked object's pixels are kept (the
# segmentation stands in for an instance segmenter). The robot knows its own motion only
# from noisy odometry, so the external cameras' poses *in the robot camera's frame*,
# $T^{cr_t}_{ce}$, are noisy too. The truth is only in `info`; the prior, one Gaussian per
# camera that detects the object in the first frame, comes from the detections.

# %%
from probrob.tracking import FULL_GRID, RotationGrid

if SIM:
    from probrob.sim.tracking import TrackingScenario

    grid = RotationGrid(STEP_DEG)
    scenario = TrackingScenario("tracking_table", OBJECT, n_steps=N_STEPS, grid=grid)
    observation, info = scenario.reset(seed=SEED)
    config = scenario.config
    prior = scenario.prior
else:   # run 0 of the shipped recording of `probrob compare tracking --fast`, and its models
    from probrob.recordings import EpisodePlayback, shipped

    scenario = EpisodePlayback(shipped("tracking"))
    grid, OBJECT = scenario.grid, scenario.object_name
    N_STEPS = scenario.n_steps         # the recorded episode's (fast mode's) length
    observation, info = scenario.reset()
    config = scenario.config           # what the filters read of it: crop_size_m, robot_camera
    prior = scenario.prior
    print("PyBullet is not installed: the episode and the codebook come from the recording shipped "
          "with probrob (the rendered viewpoints of sections 1 and 2 are skipped)")
print(scenario)
print("prior components (robot camera frame, m):")
for name, mean, cov in zip(prior.names, prior.means, prior.covs):
    print(f"  {name:10s} mean {np.round(mean, 3)}, std {np.round(np.sqrt(np.diag(cov)), 3)}")

truth_t = info["truth"][:3]          # for the pictures only: the filter never sees it
fig, axes = plt.subplots(1, len(observation.views), figsize=(4.2 * len(observation.views), 3.4))
for ax, view in zip(axes, observation.views):
    ax.imshow(view.image, cmap="gray", vmin=0, vmax=1)
    T_c_cr = np.linalg.inv(view.pose)                     # robot camera frame -> this camera
    p = T_c_cr[:3, :3] @ truth_t + T_c_cr[:3, 3]
    u, v = (view.intrinsics @ p)[:2] / p[2]
    side = view.intrinsics[0, 0] * config.crop_size_m / p[2]
    ax.add_patch(plt.Rectangle((u - side / 2, v - side / 2), side, side, fill=False, color="C1"))
    ax.set_title(f"{view.name}: sees the object: {view.sees_object}", fontsize=9)
    ax.set_xticks([]); ax.set_yticks([])
fig.suptitle(f"step 0: the {OBJECT} from the three cameras (orange: the crop about the true position)")
fig.tight_layout()
plt.show()


# %% [markdown]
# ## 1. The orientation grid and the codebook
#
# PoseRBPF discretises SO(3) by **viewpoints** on a sphere around the object (elevation
# $\times$ azimuth) times **in-plane** rotations of the camera about its optical axis. At 5°
# that is $37 \times 72 \times 72 = 191{,}808$ rotations, but only the $37 \times 72 = 2{,}664$
# viewpoints need rendering: an in-plane rotation is a rotation of the crop
# (`rotate_crop`). The object is rendered alone from every viewpoint at a fixed distance
# $T_0$, cropped to a fixed size, and every crop (and each of its in-plane rotations) is
# encoded by an **encoder** $f$ into an embedding: the **codebook** has one unit-length row
# $c_j = f(Z(R^j, T_0))$ per grid rotation $R^j$. The paper's encoder is a de-noising
# auto-encoder; here it is PCA fitted on augmented renders (noise, occlusion, small shifts),
# the simpler option. Codebooks are cached on disk (`.npz`), keyed by object, grid and
# encoder.

# %%
if SIM:
    codebook, encoder = scenario.codebook()              # rendered once, then read from the cache
else:
    codebook, encoder = scenario.codebook("pca")         # as the recorded filters asked for it
print(f"this grid: {grid.shape} = {grid.n_rotations:,} rotations from {grid.n_views:,} renders")
print(f"the paper's grid: {FULL_GRID.shape} = {FULL_GRID.n_rotations:,} rotations from "
      f"{FULL_GRID.n_views:,} renders")
print(f"codebook: {codebook.n_rotations:,} rows x {codebook.embedding_dim} dims, "
      f"{codebook.nbytes / 1e6:.1f} MB (the 5 degree grid: "
      f"{FULL_GRID.n_rotations * codebook.embedding_dim * 4 / 1e6:.1f} MB), key {codebook.key}")

if SIM:
    from probrob.sim.tracking import render_view_crops

    views = render_view_crops(scenario.spec, OBJECT, grid, distance_m=config.codebook_distance_m,
                              crop_size_m=config.crop_size_m, crop_pixels=config.crop_pixels)
    elev_rows = np.linspace(0, grid.n_elevation - 1, 5).astype(int)
    az_cols = np.arange(0, grid.n_azimuth, max(1, grid.n_azimuth // 8))
    fig, axes = plt.subplots(len(elev_rows), len(az_cols), figsize=(1.3 * len(az_cols), 1.4 * len(elev_rows)))
    for r, e in enumerate(elev_rows):
        for c_, a in enumerate(az_cols):
            axes[r, c_].imshow(views[e * grid.n_azimuth + a], cmap="gray", vmin=0, vmax=1)
            axes[r, c_].set_xticks([]); axes[r, c_].set_yticks([])
            if c_ == 0:
                axes[r, c_].set_ylabel(f"el {np.degrees(grid.elevations()[e]):.0f}", fontsize=8)
            if r == 0:
                axes[r, c_].set_title(f"az {np.degrees(grid.azimuths()[a]):.0f}", fontsize=8)
    fig.suptitle("rendered viewpoints (in-plane 0), the codebook's input")
    fig.tight_layout()
    plt.show()
else:
    print("PyBullet is not installed: the viewpoints are rendered live, skipped")


# %% [markdown]
# One viewpoint's in-plane bins are rotations of its crop; the encoder's first principal
# components ("eigen-crops") are what a code measures. Below right, the cosine similarity
# between the codebook rows of the viewpoints of one elevation ring (in-plane 0): nearby
# azimuths look alike (the bright band along the diagonal), and bright spots far from it are
# viewpoints that look alike although they are far apart -- the ambiguities the filter
# has to carry as several modes.

# %%
if SIM:
    from probrob.tracking import rotate_crop
    from probrob.tracking.kernels import cosine_similarity

    view = (grid.n_elevation // 2 + 1) * grid.n_azimuth + grid.n_azimuth // 6
    fig, axes = plt.subplots(2, 6, figsize=(11, 4))
    for k, ax in enumerate(axes[0]):
        i = k * grid.n_inplane // 6
        ax.imshow(rotate_crop(views[view], grid.crop_angle_deg(i)), cmap="gray", vmin=0, vmax=1)
        ax.set_title(f"in-plane bin {i}", fontsize=8)
    components = encoder.pca_.components_
    for k, ax in enumerate(axes[1]):
        v = components[k].reshape(encoder.crop_shape)
        ax.imshow(v, cmap="RdBu_r", vmin=-np.abs(v).max(), vmax=np.abs(v).max())
        ax.set_title(f"component {k + 1}", fontsize=8)
    for ax in axes.ravel():
        ax.set_xticks([]); ax.set_yticks([])
    fig.tight_layout()
    plt.show()

    ring = grid.index(grid.n_elevation // 2 + 1, np.arange(grid.n_azimuth), 0)   # one elevation, in-plane 0
    S_ring = cosine_similarity(codebook.embeddings[ring], codebook.embeddings[ring])
    fig, ax = plt.subplots(figsize=(4.4, 3.8))
    im = ax.imshow(S_ring, cmap="viridis", extent=(0, 360, 360, 0))
    ax.set_xlabel("azimuth (deg)"); ax.set_ylabel("azimuth (deg)")
    ax.set_title("cosine similarity of codebook rows, one elevation ring", fontsize=9)
    fig.colorbar(im, ax=ax)
    plt.show()
else:
    print("PyBullet is not installed: the in-plane crops are rendered live, skipped")


# %% [markdown]
# ## 2. The likelihood: cosine similarity, the mapping $\Phi$ and the sum over the codebook
#
# For a translation particle $T_m$, the filter crops the image about the particle's
# projection (a square of `crop_size_m` at the particle's distance, scaled to the crop size)
# and encodes it, $f_m = f(Z_t(T_m))$. Its **cosine similarity** with every codebook row,
#
# $$
# s_{mj} = \frac{f_m \cdot c_j}{\lVert f_m\rVert\,\lVert c_j\rVert},
# $$
#
# is one float32 matrix product for all particles and rotations. PoseRBPF maps it to a
# likelihood of the rotation,
# $P(R^j \mid T_m, Z_t) = \Phi(s_{mj}) = \exp\!\big(-(s_{mj}/s_{\max} - 1)^2 / (2\sigma^2)\big)$,
# with $s_{\max}$ the best similarity of the frame and $\sigma = 0.05$, and the likelihood of
# the crop given the translation alone is the **sum over the codebook**,
# $P(Z_t \mid T_m) \propto \sum_j P(R^j \mid T_m, Z_t)$. With several cameras the
# likelihoods multiply (each camera's codebook rows are looked up for the orientation the
# object shows *that* camera).
#
# First, how distinctive are the codes? We take crops of known grid rotations, spoil them
# (`CropAugmenter`) and compare each with the whole codebook: its similarity to its own row
# against all the others, and how far the most similar row's rotation is from the truth.
# Twice: with pixel noise and a slightly misplaced crop only (what the filter's crops look
# like here), and with a change of light and an occluding patch as well. PCA codes are not
# made for the second case; the paper's de-noising auto-encoder is trained for it
# (`DenoisingAutoencoder`, the `*_dae` estimators of the comparison).

# %%
if SIM:
    from probrob.tracking import CropAugmenter

    rng = np.random.default_rng(SEED)
    picks = rng.integers(0, grid.n_rotations, 200)
    e_bin, a_bin, i_bin = grid.unravel(picks)
    clean = np.stack([rotate_crop(views[e * grid.n_azimuth + a], grid.crop_angle_deg(i))
                      for e, a, i in zip(e_bin, a_bin, i_bin)])
    spoilers = {
        "noise, misplaced crop": CropAugmenter(noise_std=0.03, gain_range=(1.0, 1.0), bias_range=(0.0, 0.0),
                                               occlusion_prob=0.0, clutter_prob=0.0, shift_fraction=0.05,
                                               scale_range=(0.95, 1.05)),
        "+ light change, occluder": CropAugmenter(noise_std=0.03, gain_range=(0.7, 1.3), bias_range=(-0.1, 0.1),
                                                  occlusion_prob=0.5, clutter_prob=0.0, shift_fraction=0.05,
                                                  scale_range=(0.95, 1.05)),
    }
    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(11, 3.2))
    for k, (label, spoil) in enumerate(spoilers.items()):
        S = cosine_similarity(encoder.encode(spoil(clean, rng)), codebook.embeddings)   # (200, n_rotations)
        own = S[np.arange(len(picks)), picks]
        mask = np.ones(S.shape, dtype=bool)
        mask[np.arange(len(picks)), picks] = False
        best = np.argmax(S, axis=1)
        angle = np.degrees((grid.rotations(best) * grid.rotations(picks).inv()).magnitude())
        print(f"{label}: similarity to its own row, median {np.median(own):.3f}; to every other row, "
              f"median {np.median(S[mask]):.3f}; the most similar row is the truth's bin or a neighbour "
              f"(within {1.5 * grid.step_deg:g} deg) for {np.mean(angle <= 1.5 * grid.step_deg):.0%} of "
              f"the crops, more than 120 deg off for {np.mean(angle > 120):.0%}")
        if k == 0:
            ax0.hist(S[mask], bins=80, density=True, color="0.7", label="other rows")
        ax0.hist(own, bins=30, density=True, histtype="step", lw=2, color=f"C{k}", label=f"own row: {label}")
        ax1.hist(angle, bins=np.arange(0, 181, grid.step_deg / 2), histtype="step", lw=2, color=f"C{k}",
                 label=label)
    ax0.set_xlabel("cosine similarity"); ax0.legend(fontsize=7)
    ax0.set_title("spoiled crops against the codebook", fontsize=9)
    ax1.set_xlabel("angle between the most similar row and the truth (deg)"); ax1.legend(fontsize=7)
    ax1.set_title("right, a neighbour, or an ambiguity", fontsize=9)
    fig.tight_layout()
    plt.show()
else:
    print("PyBullet is not installed: the augmented crops are rendered live, skipped")


# %% [markdown]
# A miss by one bin costs little: the blur and the next frames fix it. Misses far away --
# often near 180°, a view from the other side whose grey silhouette, turned, looks much the
# same -- are why the orientation belief must be a histogram that can hold several modes, and
# why one frame is not enough.
#
# Now the real thing: the robot camera's crop about the object's true position in the first
# frame. The codebook renders sit on the optical axis; an object off the axis shows the
# camera a rotated view (by the rotation of the viewing ray, `ray_rotation`), so the grid
# rotation the crop should match is $R_{\text{ray}}^\top R^{cr}_o$. Below, the similarity and
# the likelihood $\Phi$ over the viewpoints (elevation $\times$ azimuth) at the true in-plane
# bin: the likelihood keeps only the few viewpoints whose similarity is near the best.

# %%
from probrob.tracking.crops import crop_at, crop_boxes, ray_rotation
from probrob.tracking.kernels import cosine_similarity, observation_likelihood, rotation_likelihood

robot = observation.views[0]
R_true = Rotation.from_rotvec(info["truth"][3:6])
centers, sides = crop_boxes(robot.intrinsics, truth_t[None], config.crop_size_m)
crop = crop_at(robot.image, centers, sides, encoder.crop_shape)
s = cosine_similarity(encoder.encode(crop), codebook.embeddings)          # (1, n_rotations)
lik = rotation_likelihood(s, 0.05)                                        # P(R^j | T, Z)
k_true = int(grid.nearest(ray_rotation(truth_t).T @ R_true.as_matrix()))
e_t, a_t, i_t = (int(x) for x in grid.unravel(k_true))
print(f"true bin {k_true}: similarity {s[0, k_true]:.3f}, rank {int(np.sum(s[0] > s[0, k_true]))} "
      f"of {grid.n_rotations:,}; best similarity {s.max():.3f}")

# P(Z | T) at the true position against positions a few centimetres off
offsets = np.array([[0, 0, 0], [0.03, 0, 0], [0, 0.03, 0], [-0.05, 0.02, 0], [0, 0, 0.15]])
c2, s2 = crop_boxes(robot.intrinsics, truth_t + offsets, config.crop_size_m)
S_off = cosine_similarity(encoder.encode(crop_at(robot.image, c2, s2, encoder.crop_shape)),
                          codebook.embeddings)
p_z = observation_likelihood(rotation_likelihood(S_off, 0.05))
for off, pz in zip(offsets, p_z / p_z[0]):
    print(f"  particle at truth + {off} m: P(Z | T) / P(Z | T_true) = {pz:.3g}")

extent = (0, 360, -90 - grid.step_deg / 2, 90 + grid.step_deg / 2)
fig, axes = plt.subplots(1, 3, figsize=(13, 3.2), gridspec_kw={"width_ratios": [0.5, 1, 1]})
axes[0].imshow(crop[0], cmap="gray"); axes[0].set_title("robot crop at the truth", fontsize=9)
axes[0].set_xticks([]); axes[0].set_yticks([])
for ax, values, title in ((axes[1], s, "cosine similarity s_j"),
                          (axes[2], lik, "P(R_j | T, Z) = Phi(s_j)")):
    sl = values[0].reshape(grid.shape)[:, :, i_t]
    im = ax.imshow(sl, origin="lower", aspect="auto", extent=extent, cmap="magma")
    ax.plot(np.degrees(grid.azimuths()[a_t]), np.degrees(grid.elevations()[e_t]), "c+", ms=14, mew=2)
    ax.set_xlabel("azimuth (deg)"); ax.set_ylabel("elevation (deg)")
    ax.set_title(f"{title}, in-plane bin {i_t} (cyan: truth)", fontsize=9)
    fig.colorbar(im, ax=ax)
fig.tight_layout()
plt.show()


# %% [markdown]
# ## 3. The filter on one episode: single view against multi-view
#
# `MultiViewRBPF` is the whole filter (an update whose fused likelihood underflows is retried
# with a wider $\sigma$, its `underflow_widening`); the comparison's `TrackingRBPF` is the same
# with two additions for bookkeeping (its state also carries the spreads and those retries, and
# its prior keeps only its cameras' components). One step:
#
# 1. **resample** the translation particles by their weights (low variance), then
#    **propagate** them through the transform chains of the slides: a particle that came
#    from the robot camera by $T^{cr_t}_{o_t} = T^{cr_t}_{cr_{t-1}}\, T^{cr_{t-1}}_{o_{t-1}}$
#    (odometry), one that came from an external camera through that camera's known pose,
#    plus Gaussian noise; the histograms are moved with the camera's rotation and **blurred**
#    (orientation motion noise);
# 2. **update**: every particle's crops in every camera that sees the object give
#    $P(R^j \mid T_m, Z_t)$ (product over cameras); each histogram is multiplied by it and
#    renormalised, and the normaliser $\eta_m = \sum_j P(R^j \mid T_m, Z_t)\,P_m(R^j)$ -- the
#    **marginal** of the particle's histogram -- is its new weight;
# 3. **estimate**: $E(T_t)$ is the weighted mean when the Henze-Zirkler test finds the
#    particles unimodal, else the best particle; $E(R_t)$ comes from the $L$ best bins of
#    $\sum_m w_m P_m(R)$ (a quaternion average if unimodal), fused with the previous estimate.
#
# The single-view baseline (PoseRBPF) is the same class with `cameras=("robot",)`: same code
# path, the robot camera only, its prior the robot camera's component. Both run on the same
# recorded episode.

# %%
from probrob.experiments.tracking import LOGLIK_FLOOR, TrackingRBPF, pose_errors

episode = [(None, observation, info)] + [scenario.step() for _ in range(N_STEPS)]
truth = np.array([inf["truth"] for _, _, inf in episode])
filters = {"multi_view": None, "single_view": (config.robot_camera,)}
runs = {}
for name, cameras in filters.items():
    f = TrackingRBPF(codebook, encoder, cameras=cameras, n_particles=N_PARTICLES,
                     crop_size_m=config.crop_size_m)
    f.reset(prior=prior, rng=SEED)
    estimates, beliefs = [f.update(episode[0][1]).estimate()], [f.belief_]
    for control, obs, _ in episode[1:]:
        estimates.append(f.step(control, obs))
        beliefs.append(f.belief_)
    t_err, r_err = pose_errors(np.array([e.state for e in estimates]), truth)
    runs[name] = {
        "t_err": t_err, "r_err": r_err,
        "t_spread": np.array([1e3 * e.info["translation_spread_m"] for e in estimates]),
        "r_spread": np.array([e.info["orientation_spread_deg"] for e in estimates]),
        "loglik": np.maximum([e.belief.log_prob(x) for e, x in zip(estimates, truth)], LOGLIK_FLOOR),
        "info": [e.info for e in estimates], "first": beliefs[0], "last": beliefs[-1]}

rows = ["| step | cameras used (multi) | t err multi / single (mm) | R err multi / single (deg) "
        "| T unimodal (multi) | fusion case (multi) |", "|---:|---|---:|---:|---|---|"]
mv, sv = runs["multi_view"], runs["single_view"]
for k in range(len(episode)):
    inf = mv["info"][k]
    rows.append(f"| {k} | {', '.join(inf.get('cameras_used', ()))} | {mv['t_err'][k]:.1f} / "
                f"{sv['t_err'][k]:.1f} | {mv['r_err'][k]:.1f} / {sv['r_err'][k]:.1f} | "
                f"{inf['translation_unimodal']} | {inf.get('fusion_case', '-')} |")
display(Markdown("\n".join(rows)))


# %%
fig, axes = plt.subplots(1, 5, figsize=(17, 3.2), sharex=True)
panels = [("t_err", "translation error (mm)"), ("r_err", "orientation error (deg)"),
          ("t_spread", "translation spread (mm)"), ("r_spread", "orientation spread (deg)"),
          ("loglik", "log P(true orientation)")]
for ax, (key, label) in zip(axes, panels):
    for name, style in (("multi_view", "C0-o"), ("single_view", "C1--s")):
        ax.plot(runs[name][key], style, ms=4, label=name)
    ax.set_title(label, fontsize=9); ax.set_xlabel("step"); ax.grid(alpha=0.3)
axes[0].legend(fontsize=8)
axes[4].axhline(0.0, color="0.5", lw=0.8)            # 0: as likely as under a uniform histogram
fig.suptitle(f"one approach to the {OBJECT} (seed {SEED}): robot camera only against all three cameras")
fig.tight_layout()
plt.show()


# %% [markdown]
# The uncertainty panels are the estimate's own spreads: the square root of the trace of the
# translation covariance of the particles, and of the covariance of the heaviest orientation
# bins about the estimate. The last panel is the paper's "log likelihood of the ground-truth
# orientation": the log of the histogram's mass at the true rotation's bin plus $\log N$, so
# 0 means "no better than a uniform histogram" (floored at -30 as in the comparison). A
# filter can be wrong *and* sure -- a small spread with a large error -- which this panel
# shows and the error panels do not.
#
# ## 4. The orientation histograms over SO(3), as slices
#
# The belief over orientation is $R_{i,j,k,t} = \sum_m w_m P_m(R_{i,j,k})$, a 3-D histogram
# (elevation $\times$ azimuth $\times$ in-plane). We cut it at the in-plane bin of its
# maximum and show elevation against azimuth (log scale), and the in-plane marginal summed
# over the viewpoints, for the first frame and the last, both filters (cyan: the bin that
# stands for the true orientation, `RBPFBelief.bin_of`; a cross where the true bin lies
# in another in-plane slice). On the right, the translation
# particles seen from above (x right, z forward in the robot camera's frame), coloured by
# weight.

# %%
fig, axes = plt.subplots(4, 3, figsize=(13, 12), gridspec_kw={"width_ratios": [1.3, 1, 0.9]})
row = 0
for name in runs:
    for when in ("first", "last"):
        b = runs[name][when]
        step = 0 if when == "first" else N_STEPS
        p = b.marginal_histogram().reshape(b.grid.shape)
        e_m, a_m, i_m = np.unravel_index(int(np.argmax(p)), p.shape)
        e_t, a_t, i_t = (int(x) for x in b.grid.unravel(b.bin_of(Rotation.from_rotvec(truth[step, 3:6]))))
        ax = axes[row, 0]
        im = ax.imshow(np.log10(p[:, :, i_m] + 1e-12), origin="lower", aspect="auto", extent=extent,
                       cmap="viridis", vmin=np.log10(p.max()) - 4, vmax=np.log10(p.max()))
        ax.plot(np.degrees(b.grid.azimuths()[a_t]), np.degrees(b.grid.elevations()[e_t]),
                "c+" if i_t == i_m else "cx", ms=12, mew=2)      # x: the truth is in another slice
        ax.set_title(f"{name}, step {step}: log10 R at in-plane bin {i_m} (truth's: {i_t})", fontsize=9)
        ax.set_xlabel("azimuth (deg)"); ax.set_ylabel("elevation (deg)")
        fig.colorbar(im, ax=ax)
        ax = axes[row, 1]
        inplane = p.sum(axis=(0, 1))
        ax.bar(np.degrees(b.grid.inplanes()), inplane, width=0.9 * b.grid.step_deg)
        ax.axvline(np.degrees(b.grid.inplanes()[i_t]), color="c", lw=2)
        ax.set_xlabel("in-plane angle (deg)"); ax.set_title("in-plane marginal", fontsize=9)
        ax = axes[row, 2]
        order = np.argsort(b.weights)
        ax.scatter(b.translations[order, 0], b.translations[order, 2], c=b.weights[order], s=12,
                   cmap="plasma")
        ax.plot(truth[step, 0], truth[step, 2], "c+", ms=14, mew=2)
        ax.set_xlabel("x (m)"); ax.set_ylabel("z (m)")
        ax.set_title(f"translation particles (M = {b.n})", fontsize=9)
        row += 1
fig.tight_layout()
plt.show()


# %% [markdown]
# ## 5. The comparison: `probrob compare tracking`
#
# One episode says little: the comparison runs both filters on the same recorded episodes,
# one object per run (the run's seed chooses it), and reports per object the final errors,
# ADD and ADD-S (the mean distance of the model's points under the estimated and the true
# pose; ADD-S takes the nearest point, so it forgives symmetries), the log-likelihood of the
# true orientation, the spreads and the steps to converge (translation within 30 mm and
# orientation within 30° from then on). Its last line lists the runs in which the single view
# ends with the lower ADD-S: the paper saw such cases too, when the robot camera's view is
# much better than the external ones. The same on the command line:
# `probrob compare tracking --runs 16 --seed 0`; the docs chapter has the full run with its
# machine.

# %%
from probrob.experiments import summary_line
from probrob.experiments.tracking import tracking_table
from probrob.viz.notebook import compare_or_replay
from probrob.viz.tracking import add_bars, errors_over_time

doc = compare_or_replay("tracking", runs=RUNS, seed=0, jobs=1, profile=PROFILE)
print(summary_line(doc))
display(Markdown(tracking_table(doc)))

# %%
display(errors_over_time(doc))
display(add_bars(doc))
if SIM:
    scenario.close()

# %% [markdown]
# ## 5b. The tracker on a BOP scene
#
# BOP (Hodan et al., "BOP: Benchmark for 6D object pose estimation") is the field's format
# for object-pose data: per scene `scene_camera.json` (K and the camera poses),
# `scene_gt.json` (the object's true pose in every image), `scene_gt_info.json`, the images
# in `rgb/`, `depth/` and `mask_visib/`, and the objects as PLY meshes in `models/` with
# `models_info.json`. Here a tracking episode is exported to a BOP scene in a temporary
# folder, read back as any BOP scene would be, and tracked: the codebook is built from the
# model's mesh (not from the world's URDF), and the errors are ADD and ADD-S as the BOP
# toolkit defines them. `probrob formats bop-export` and `probrob formats bop-run` do the same
# on the command line, and `bop-run` takes a scene of a BOP data set (`docs/your_own_data.md`).

# %%
import tempfile
from pathlib import Path

from probrob.viz.notebook import show_table

if SIM:
    from probrob.formats.bop import read_models_info, read_scene
    from probrob.formats.bop_export import export_tracking_scenes
    from probrob.formats.bop_run import run_scene

    bop_dir = Path(tempfile.mkdtemp(prefix="probrob_bop_"))
    (scene_dir,) = export_tracking_scenes(bop_dir, seeds=[SEED], n_steps=2 if FAST else N_STEPS,
                                          object_name=OBJECT)
    bop_scene = read_scene(scene_dir)
    print(f"{scene_dir.relative_to(bop_dir)}:", ", ".join(sorted(p.name for p in scene_dir.iterdir())),
          f"| models: {sorted(read_models_info(bop_dir / 'models' / 'models_info.json'))}")
    # the codebook of the mesh on a coarse grid in fast mode (seconds; cached afterwards)
    bop = run_scene(bop_scene, step_deg=45.0 if FAST else STEP_DEG, n_particles=N_PARTICLES,
                    n_train=200 if FAST else 3000, seed=SEED)
    names = [n for n in ("multi_view", "single_view") if n in bop]
    show_table(["step", *[f"{n} ADD (mm)" for n in names], *[f"{n} ADD-S (mm)" for n in names]],
               [[t, *[f"{bop[n]['add_mm'][t]:.1f}" for n in names], *[f"{bop[n]['adds_mm'][t]:.1f}" for n in names]]
                for t in range(bop["n_steps"])])
    print(f"object {bop['obj_id']} ({OBJECT}), diameter {bop['diameter_mm']:.0f} mm")
    assert all(np.isfinite(bop[n]["adds_final_mm"]) for n in names)
else:
    print("skipped: the BOP codebook is rendered from the model's mesh with PyBullet's "
          "TinyRenderer, and the tracking world is a PyBullet world (pip install 'probrob[sim]')")

# %% [markdown]
# ## 6. Where to go next
#
# * Write the kernels yourself, then rerun section 2 with yours (import them in place of
#   `probrob.tracking.kernels`'):
#   `probrob exercise start cosine_codebook_likelihood mywork/` (the cosine similarity, the
#   mapping $\Phi$ and the sum over the codebook of section 2),
#   `probrob exercise start marginal_resampling mywork/` (the histogram update whose
#   normaliser weighs a particle, and the low-variance resampling by those marginals) and
#   `probrob exercise start translation_expectation mywork/` (the Henze-Zirkler switched
#   translation estimate); `probrob exercise check ...` grades them.
# * The paper's grid: `RotationGrid(5.0)` (191,808 rotations; the codebook takes a while to
#   build the first time, then comes from the cache). `probrob bench tracking` times one
#   filter step on it against the machine's own float32 matrix-multiply rate.
# * A harder object: `OBJECT = "mug"` (its handle is hidden from some sides) or a nearly
#   symmetric one, `"cube"` or `"soccerball"`, whose orientation error is large while ADD-S
#   stays small.

# %% [markdown]
# ## 9. Interactive: the report's viewers, and a short episode to rerun
#
# `probrob compare tracking` also writes `report.html` (one offline page: the sortable table,
# the errors and spreads over time, the belief with a step slider and a play button, the
# world in 3-D); `probrob report results.json` rebuilds it from the results document.
# `show_report` shows the same figures here (zoom, hover, click the legend to toggle an
# estimator). The panel below reruns a short episode with the values you pick.

# %%
from probrob.report.notebook import rerun_panel, show_report

show_report(doc, ["belief", "world"]);

# %%
import ipywidgets as widgets

from probrob.experiments import compare


def short_tracking(cameras: int, obj: str, seed: int) -> dict:
    """One fast tracking episode: the single-view filter (1 camera) or the multi-view (3)."""
    name = "single_view" if cameras == 1 else "multi_view"
    return compare("tracking", estimators=[name], runs=1, seed=seed, profile="fast",
                   options={"objects": (obj,)})


panel = rerun_panel(
    short_tracking,
    cameras=widgets.Dropdown(options=[1, 3], value=3, description="cameras"),
    obj=widgets.Dropdown(options=["duck", "cube", "mug", "teddy"], value="duck", description="object"),
    seed=widgets.IntSlider(value=0, min=0, max=20, description="seed"))
display(panel)
if SIM:   # the panel renders new episodes: PyBullet
    short = panel.rerun()
    assert list(short["estimators"]) == ["multi_view"]
else:
    print("the panel reruns rendered episodes: it needs PyBullet (pip install 'probrob[sim]')")

