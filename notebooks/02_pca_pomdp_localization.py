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
# # Lecture 2: where am I, from one picture? PCA images and a grid POMDP
#
# A robot moves through an 18 m² room divided into 1 m × 1 m cells, each with 8 orientations:
# 144 states (cell, heading). It moves by three actions: forward one cell, turn left 45°, turn
# right 45°, and the moves are noisy. It carries two cameras, one looking forward and one
# looking to the side. The question of Gechter, Thomas and Charpillet (*Robot Localization by
# Stochastic Vision Based Device*) is how to tell the state from the images.
#
# 1. **The eigenspace.** A database of images, one per state, is compressed by a principal
#    component analysis (PCA); an image is compared with the database by the distance of
#    weight vectors in that eigenspace.
# 2. **Six methods** use that distance: the nearest image over the whole database, a static
#    and a growing neighbourhood of the last estimate, a pseudo-MDP (belief from the moves
#    only), and the POMDP with one and with two cameras, where the observation likelihood of a
#    state is the inverse of its distance.
# 3. **Light.** PCA alone is fragile under another light; the paper saw about 36 % correct
#    recognitions under controlled light and 10 % under changed light.
#
# The equations are in the docs (`docs/localization.md`). Everything below uses probrob's
# public API; no method is written in this notebook. Set `PROBROB_FAST=1` for a short run
# (the test suite does).

# %%
import os

import matplotlib.pyplot as plt
import numpy as np
from IPython.display import Markdown, display

from probrob.viz.notebook import have_sim

FAST = os.environ.get("PROBROB_FAST", "0") == "1"
SIM = have_sim()   # PyBullet installed (probrob[sim])? Without it: the shipped recordings
PROFILE = "fast" if FAST else "full"   # the comparisons' size (`probrob list` shows each's)
SEED = 3
N_STEPS = 20 if FAST else 60        # steps of the episode of section 4
RUNS = 2 if FAST else 20            # episodes per comparison in section 5
JOBS = 1 if FAST else 2
print(f"FAST={FAST}: episodes of {N_STEPS} steps, {RUNS} runs per comparison")

# %% [markdown]
# ## 1. The room and its states
#
# `LocalizationScenario` reads `worlds/pca_room.toml` (the grid, the lights, the actuator
# noise, the two cameras) and builds the PyBullet world. It also carries the *public* models
# an estimator may use: the state space, the space model of each camera's database
# (`space_model`) and the transition model T estimated from executed moves
# (`transition_model`). The first call renders the database and fits the PCA; later calls
# read them from the disk cache. The true pose is only ever in `info`.

# %%
if SIM:
    from probrob.sim.localization import LocalizationScenario

    scenario = LocalizationScenario("pca_room", n_steps=N_STEPS)
    space = scenario.state_space
    forward_model = scenario.space_model()              # the forward camera's eigenspace
    transitions = scenario.transition_model()           # T[s'|s, a] from executed moves
    floor_plan = scenario.map_description()
    print(scenario)
    print(f"{space.rows} x {space.cols} cells x {space.n_orientations} headings = {space.n_states} states")
    print(forward_model)
    print(transitions)
else:   # run 0 of the shipped recording of `probrob compare localization --fast`, its models
    from probrob.recordings import EpisodePlayback, shipped

    scenario = EpisodePlayback(shipped("localization"), info=lambda pose, t: {
        "state_index": scenario.state_space.nearest_state(pose)})
    space = scenario.state_space
    forward_model = scenario.space_model()
    transitions = scenario.transition_model()
    floor_plan = scenario.describe["map"]
    N_STEPS = scenario.n_steps         # the recorded episode's (fast mode's) length
    print("PyBullet is not installed: the models and the episode come from the recording "
          "shipped with probrob (the database images of section 2 and section 6 are skipped)")


# %%
from probrob.viz.localization import cell_grid, draw_pose, draw_room, draw_state_values

fig, ax = plt.subplots(figsize=(8, 4.4))
draw_room(ax, floor_plan)
draw_state_values(ax, space, space.headings_of, cmap="twilight", vmin=0, vmax=8)
ax.set_title("the 144 states: one wedge per (cell, heading); grey: walls and furniture")
plt.show()


# %% [markdown]
# ## 2. The eigenspace: mean image and eigen-images
#
# The database holds one grey image per state, taken by the forward camera at the cell's
# centre under the training light. Every image $g$ is normalised to zero mean and unit norm,
# $x = (g - \bar g)/\lVert g - \bar g \rVert$, so that a global change of brightness or contrast
# changes nothing. The PCA of the normalised database gives the mean image $m$, the
# eigenvectors $V$ (rows, by decreasing variance) and one weight vector per database image,
# $w_j = (x_j - m) V^\top$. Below: the mean image and the first eigenvectors shown as images
# (the "eigen-images"), then one database image rebuilt from its first $k$ weights,
# $\hat x = m + w_{1:k} V_{1:k}$ (`EigenspaceModel.reconstruct`).

# %%
shape = forward_model.image_shape
n_show = 7
fig, axes = plt.subplots(2, 4, figsize=(11, 4.2))
axes = axes.ravel()
axes[0].imshow(forward_model.mean_image.reshape(shape), cmap="gray")
axes[0].set_title("mean image m", fontsize=9)
for i in range(n_show):
    v = forward_model.components[i].reshape(shape)
    lim = np.abs(v).max()
    axes[i + 1].imshow(v, cmap="RdBu_r", vmin=-lim, vmax=lim)
    axes[i + 1].set_title(f"eigenvector {i + 1}", fontsize=9)
for ax in axes:
    ax.set_xticks([]); ax.set_yticks([])
fig.suptitle(f"forward camera: {forward_model.n_components} eigenvectors of {forward_model.n_states} "
             f"database images ({shape[1]} x {shape[0]} pixels)")
fig.tight_layout()
plt.show()


# %%
if SIM:
    from probrob.sim.localization import render_database

    database = render_database(scenario.world, space, cameras=["forward"], rng=0)["forward"]
    state = space.index(1, 2, 0)                  # row 1, column 2, heading 0 (looking along +x)
    w = forward_model.weights[state]
    ks = [1, 3, 8, forward_model.n_components]
    fig, axes = plt.subplots(1, len(ks) + 1, figsize=(12, 2.4))
    axes[0].imshow(database[state], cmap="gray")
    axes[0].set_title(f"database image of state {state}", fontsize=9)
    for ax, k in zip(axes[1:], ks):
        truncated = np.where(np.arange(w.size) < k, w, 0.0)
        ax.imshow(forward_model.reconstruct(truncated), cmap="gray")
        ax.set_title(f"m + first {k} weights", fontsize=9)
    for ax in axes:
        ax.set_xticks([]); ax.set_yticks([])
    fig.tight_layout()
    plt.show()
else:
    print("PyBullet is not installed: the database images are rendered live, skipped")


# %% [markdown]
# ## 3. Distance maps: how far is one image from every state?
#
# Recognition projects the camera's image into the eigenspace, $w = (x - m)V^\top$, and takes
# its distance to every state's weight vector, $d(s) = \lVert w - w_s\rVert$
# (`EigenspaceModel.distances`). We put the robot at a random state, shifted inside its cell
# (like the paper's test base), and draw $d(s)$ on the floor plan: dark wedges are states whose
# database image looks like what the camera sees. The nearest state is often right, but
# other states, in other cells, can be almost as near: this *perceptual aliasing* is why
# recognition alone "teleports" the robot.
#
# The POMDP turns $d$ into a likelihood, $O(s) \propto 1/d(s)$ (the paper's eq. 3), and with
# two cameras multiplies both cameras' likelihoods. The side camera is compared with the
# *forward* database, rotated by 90° (the paper reuses it: "the database is still adapted").

# %%
from probrob.localization.kernels import observation_inverse, two_camera_log_likelihood

observation, info = scenario.reset(seed=SEED)
d_forward = forward_model.distances(observation.forward)
d_side = forward_model.distances(observation.side)[space.rotated(scenario.side_heading_offset)]
log_o = two_camera_log_likelihood(observation_inverse(d_forward), observation_inverse(d_side))
o_one = np.exp(observation_inverse(d_forward)); o_one /= o_one.sum()
o_two = np.exp(log_o - log_o.max()); o_two /= o_two.sum()
true_state = info["state_index"]
print(f"true state {true_state}; nearest image: state {int(np.argmin(d_forward))} (forward), "
      f"rank of the truth: {int(np.sum(d_forward < d_forward[true_state]))} (forward), "
      f"{int(np.sum(o_two > o_two[true_state]))} (both cameras)")

fig, axes = plt.subplots(1, 3, figsize=(15, 3.6))
panels = [(d_forward, "viridis", "forward camera: distance d(s)"),
          (o_one, "magma_r", "O(s) ~ 1/d(s), forward, normalised"),
          (o_two, "magma_r", "O_1(s) O_2(s), both cameras, normalised")]
for ax, (values, cmap, title) in zip(axes, panels):
    draw_room(ax, floor_plan)
    mappable = draw_state_values(ax, space, values, cmap=cmap)
    draw_pose(ax, info["truth"])
    fig.colorbar(mappable, ax=ax, shrink=0.8)
    ax.set_title(title, fontsize=10)
axes[0].legend(loc="lower right", fontsize=8)
fig.tight_layout()
plt.show()

fig, axes = plt.subplots(1, 2, figsize=(6, 2.2))
for ax, image, name in zip(axes, (observation.forward, observation.side), ("forward", "side")):
    ax.imshow(image, cmap="gray"); ax.set_title(f"{name} camera", fontsize=9)
    ax.set_xticks([]); ax.set_yticks([])
plt.show()


# %% [markdown]
# ## 4. The six methods on one episode
#
# We record one episode of the paper's protocol: the robot leaves a known start (the scenario
# *announces* it, `scenario.announced_start`, as a dock would; it is not read from `info`),
# patrols with noisy moves, and every method gets the same images and the same commanded
# moves. The methods and their parameters:
#
# | name | class | what it does |
# |---|---|---|
# | `nearest` | `NearestImageLocalizer` | nearest image over the whole database (Section 2) |
# | `static` | `StaticNeighbourhoodLocalizer` | nearest image among the 7 states one move away from the last estimate |
# | `growing` | `GrowingNeighbourhoodLocalizer` | the neighbourhood grows while its best distance is above a threshold |
# | `pseudo_mdp` | `PseudoMDPLocalizer` | belief from the moves only (eq. 2), recognition inside its likely states |
# | `pomdp` | `POMDPLocalizer` | eq. 3: $B_t(s) = K\,\frac{1}{d(s)} \sum_{s'} T(s,s',a) B_{t-1}(s')$ |
# | `pomdp_2cam` | `TwoCameraPOMDPLocalizer` | the product of both cameras' $1/d$ |
# | `pomdp_softmax` | `POMDPLocalizer(kernel=SOFTMAX)` | beyond the paper: $O(s) \propto e^{-d(s)/\tau}$ |
#
# The growing neighbourhood's threshold and the softmax temperature $\tau$ are fit on a
# *calibration base* (images shifted inside the cells, another seed than the episodes):
# the threshold as the 90 % quantile of the true states' distances, $\tau$ by maximum
# likelihood (`fit_temperature`). The registered comparison (section 5) fits them the same way.

# %%
from probrob.localization import (GrowingNeighbourhoodLocalizer, NearestImageLocalizer,
                                  ObservationKernel, POMDPLocalizer, PseudoMDPLocalizer,
                                  StaticNeighbourhoodLocalizer, TwoCameraPOMDPLocalizer,
                                  episode_scores, fit_temperature)

calibration = scenario.calibration_distances("training", seed=123)      # (n_states, n_states)
threshold = float(np.quantile(np.diag(calibration), 0.9))
tau = fit_temperature(calibration, np.arange(space.n_states)).scale
print(f"growing threshold {threshold:.3f}, softmax tau {tau:.4f}")

methods = {
    "nearest": NearestImageLocalizer(space, forward_model),
    "static": StaticNeighbourhoodLocalizer(space, forward_model),
    "growing": GrowingNeighbourhoodLocalizer(space, forward_model, threshold),
    "pseudo_mdp": PseudoMDPLocalizer(space, transitions, forward_model),
    "pomdp": POMDPLocalizer(space, transitions, forward_model),
    "pomdp_2cam": TwoCameraPOMDPLocalizer(space, transitions, forward_model,
                                          side_heading_offset=scenario.side_heading_offset),
    "pomdp_softmax": POMDPLocalizer(space, transitions, forward_model,
                                    kernel=ObservationKernel.SOFTMAX, kernel_scale=tau),
}

observation, info = scenario.reset(seed=SEED)
start = scenario.announced_start if SIM else scenario.prior   # recorded as the prior
episode = [(None, observation, info)]
for _ in range(scenario.n_steps):
    episode.append(scenario.step())
truth = np.array([inf["state_index"] for _, _, inf in episode])

estimates, cell_mass = {}, {}
for name, method in methods.items():
    method.reset(prior=start)
    est = [method.update(episode[0][1]).estimate()]
    masses = [method.belief_.p.reshape(-1, space.n_orientations).sum(axis=1)]
    for control, obs, _ in episode[1:]:
        est.append(method.step(control, obs))
        masses.append(method.belief_.p.reshape(-1, space.n_orientations).sum(axis=1))
    estimates[name] = np.array([e.info["state_index"] for e in est])
    cell_mass[name] = np.array(masses)

rows = ["| method | bad estimation rate | recalibrations | efficiency | teleports |",
        "| --- | ---: | ---: | ---: | ---: |"]
for name, est in estimates.items():
    s = episode_scores(space, est, truth)
    rows.append(f"| {name} | {s.bad_estimation_rate:.2f} | {s.recalibrations} | "
                f"{s.efficiency:.2f} | {s.teleports} |")
display(Markdown("\n".join(rows)))


# %%
names = list(methods)
wrong = np.array([estimates[n] != truth for n in names])
fig, (ax_raster, ax_cells) = plt.subplots(2, 1, figsize=(11, 5.6), sharex=True,
                                          gridspec_kw={"height_ratios": [1, 1.4]})
ax_raster.imshow(wrong, aspect="auto", cmap="Greys", interpolation="nearest")
ax_raster.set_yticks(range(len(names)), names)
ax_raster.set_title("wrong state estimates (black) per step")
cell = space.rows_of * space.cols + space.cols_of          # the cell index of each state
steps = np.arange(truth.size)
ax_cells.plot(steps, cell[truth], "k-", lw=3, alpha=0.3, label="truth")
for name, style in (("nearest", "C0."), ("pomdp", "C4-"), ("pomdp_2cam", "C5--")):
    ax_cells.plot(steps, cell[estimates[name]], style, label=name)
ax_cells.set_ylabel("cell index (row-major)")
ax_cells.set_xlabel("step")
ax_cells.legend(fontsize=8, ncol=4)
ax_cells.set_title("estimated cell: the nearest image jumps across the room (teleportation)")
fig.tight_layout()
plt.show()

teleports = {n: episode_scores(space, estimates[n], truth).teleports for n in names}
assert teleports["pomdp"] <= teleports["nearest"], teleports


# %% [markdown]
# ### The belief over the map
#
# The POMDP keeps a belief over all 144 states. Summed over the 8 headings of each cell it is
# a map of where the robot may be; below, a few steps of the one-camera and the two-camera
# POMDP (the red arrow is the true pose).

# %%
show_steps = sorted({0, 1, 3, N_STEPS // 2, N_STEPS})
fig, axes = plt.subplots(2, len(show_steps), figsize=(3.2 * len(show_steps), 3.6))
for row, name in enumerate(("pomdp", "pomdp_2cam")):
    for ax, t in zip(axes[row], show_steps):
        ax.imshow(cell_grid(floor_plan, cell_mass[name][t]), origin="lower", cmap="Blues", vmin=0, vmax=1,
                  extent=(0, space.cols * space.cell_size, 0, space.rows * space.cell_size))
        draw_pose(ax, episode[t][2]["truth"])
        ax.set_xticks([]); ax.set_yticks([])
        ax.set_title(f"{name}, step {t}", fontsize=9)
fig.tight_layout()
plt.show()


# %% [markdown]
# ## 5. The comparison: `probrob compare localization`
#
# One episode says little. `probrob.experiments.compare` records each episode once and feeds
# the same data to every method; it returns the results document from which the table is
# drawn. On the command line the same is `probrob compare localization --runs 20 --seed 0`.
# The registered variants: `localization-changed-light` (the episode's images under the
# changed light), `localization-kidnap` (the robot is carried to a random state half-way,
# unannounced) and `localization-global` (no announced start). Beside the paper's methods the
# comparison runs `pomdp_2cam_softmax`.
#
# The paper (Figures 4 and 5): the POMDP has the fewest bad estimations, two cameras fewer
# than one, the static neighbourhood is very bad and the growing one acceptable.

# %%
from probrob.experiments import metrics_table, summary_line
from probrob.viz.notebook import compare_or_replay

doc = compare_or_replay("localization", runs=RUNS, seed=0, jobs=JOBS, profile=PROFILE)
print(summary_line(doc))
display(Markdown(metrics_table(doc)))

# %%
from probrob.viz.localization import bad_estimation_bars, recalibration_bars

display(bad_estimation_bars(doc))
display(recalibration_bars(doc))

# %%
kidnap = compare_or_replay("localization-kidnap", estimators=["nearest", "growing", "pomdp", "pomdp_2cam"],
                           runs=RUNS, seed=0, jobs=JOBS, profile=PROFILE)
print(summary_line(kidnap))
display(Markdown(metrics_table(kidnap, timing=False)))

# %% [markdown]
# The kidnapping in run 0, drawn from the results document (`probrob.viz.localization`):
# the belief of each method, summed over headings, just before and a few steps after the
# robot was carried away (red: truth, cyan: estimate). The nearest image "relocalizes" at
# once because it never trusted its past; the POMDP must first let the old belief fade.

# %%
from probrob.viz.localization import draw_belief_map

k = kidnap["scenario_info"]["kidnap_at"]
snap_steps = [s["step"] for s in kidnap["traces"]["snapshots"]["pomdp"]]
panel_steps = [t for t in (k - 1, k, k + 2, k + 5) if t in snap_steps]
names = ["nearest", "pomdp", "pomdp_2cam"]
fig, axes = plt.subplots(len(names), len(panel_steps), figsize=(3.2 * len(panel_steps), 1.9 * len(names)),
                         squeeze=False)
for i, name in enumerate(names):
    for j, t in enumerate(panel_steps):
        draw_belief_map(axes[i, j], kidnap, name, t)
        axes[i, j].set_title(f"{name}, step {t}" + (" (kidnapped)" if t == k else ""), fontsize=8)
fig.tight_layout()
plt.show()

# %% [markdown]
# ## 6. The lighting experiment
#
# The databases are taken under the *training* light. The paper's PCA alone recognised about
# 36 % of the states under controlled light and 10 % when the light changed (sun through the
# windows). `scenario.recognition_rate(light)` projects the test base (one image per state,
# shifted inside its cell, taken under `light`) and counts the states whose nearest database
# image is their own. The same view under both lights first: the normalisation removes a
# global change of brightness, not shadows and a change of colour.

# %%
if SIM:
    changed = LocalizationScenario("pca_room", n_steps=0, light="changed")
    view_training, _ = scenario.reset(seed=SEED)
    view_changed, _ = changed.reset(seed=SEED)          # same seed: same start, same pose
    fig, axes = plt.subplots(1, 2, figsize=(6.5, 2.4))
    for ax, view, light in zip(axes, (view_training, view_changed), ("training", "changed")):
        ax.imshow(view.forward, cmap="gray", vmin=0, vmax=255)
        ax.set_title(f"{light} light", fontsize=9); ax.set_xticks([]); ax.set_yticks([])
    plt.show()

    rates = {light: scenario.recognition_rate(light) for light in ("training", "changed")}
    paper = {"training": 0.36, "changed": 0.10}
    for light, rate in rates.items():
        print(f"PCA alone, {light:8s} light: {rate:6.1%} of {space.n_states} states "
              f"(the paper: about {paper[light]:.0%})")
    assert rates["changed"] < rates["training"], rates
    changed.close()
else:
    print("PyBullet is not installed: the views and the test base under both lights are rendered live, skipped")


# %%
dark = compare_or_replay("localization-changed-light", estimators=["nearest", "growing", "pomdp", "pomdp_2cam"],
                         runs=RUNS, seed=0, jobs=JOBS, profile=PROFILE)
print(summary_line(dark))
display(Markdown(metrics_table(dark, timing=False)))
if SIM:
    scenario.close()

# %% [markdown]
# ## 6b. Interactive: the report's viewers, and a short episode to rerun
#
# `probrob compare localization` also writes `report.html` (one offline page: the sortable table,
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


def short_localization(cameras: int, softmax: bool, seed: int) -> dict:
    """One fast episode of the POMDP localizer with one or two cameras (softmax kernel or not)."""
    name = "pomdp" + ("_2cam" if cameras == 2 else "") + ("_softmax" if softmax else "")
    return compare("localization", estimators=[name, "nearest"], runs=1, seed=seed, profile="fast")


panel = rerun_panel(
    short_localization,
    cameras=widgets.Dropdown(options=[1, 2], value=2, description="cameras"),
    softmax=widgets.Checkbox(value=False, description="softmax kernel (image noise)"),
    seed=widgets.IntSlider(value=0, min=0, max=20, description="seed"))
display(panel)
if SIM:   # the panel renders new episodes: PyBullet
    short = panel.rerun()
    assert "pomdp_2cam" in short["estimators"]
else:
    print("the panel reruns rendered episodes: it needs PyBullet (pip install 'probrob[sim]')")

# %% [markdown]
# ## 7. Where to go next
#
# * Write the kernels yourself: `probrob exercise start eigenspace_distance mywork/` (the
#   projection and the distances of section 3) and
#   `probrob exercise start pomdp_two_camera_update mywork/` (the update of section 4 with two
#   cameras, in log space); `probrob exercise check ...` grades them.
# * Try another observation function: `POMDPLocalizer(..., kernel=ObservationKernel.GAUSSIAN,
#   kernel_scale=fit_temperature(calibration, np.arange(space.n_states),
#   ObservationKernel.GAUSSIAN).scale)`.
# * A larger world: `probrob compare localization --world pca_office`.
