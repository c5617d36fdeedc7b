"""Write the coursework notebooks from the cell sources below (run: python notebooks/_build_notebooks.py).

The notebooks are generated, not edited by hand, so that they stay reviewable as Python and
are committed without outputs. Every cell uses probrob's public API only: no algorithm is
defined in a notebook.
"""

from __future__ import annotations

from pathlib import Path

import nbformat
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

HERE = Path(__file__).resolve().parent


def md(text: str):
    return new_markdown_cell(text.strip("\n"))


def code(text: str):
    return new_code_cell(text.strip("\n"))


CORRIDOR = [
    md(r"""
# Lecture 1: global localization in a corridor

A robot drives back and forth along a 25 m corridor with six doors. It knows the map, it
reads its odometry, and a side camera tells it whether it is in front of a door. It does
**not** know where it started. We run three filters on the same data, side by side:

* the **grid** (histogram) Bayes filter, `probrob.corridor.GridBayesFilter`;
* the **particle** filter (Monte Carlo localization), `probrob.corridor.ParticleFilter`;
* the **Kalman** filter, `probrob.corridor.KalmanFilter` (filterpy's, wrapped).

The equations are in the docs (`docs/corridor.md`), the symbols in `docs/notation.md`.
Everything below uses probrob's public API; no filter is written in this notebook.

Set `PROBROB_FAST=1` in the environment for a short run (the test suite does).
"""),
    code(r"""
import os

import matplotlib.pyplot as plt
import numpy as np
from IPython.display import Markdown, display

FAST = os.environ.get("PROBROB_FAST", "0") == "1"
SEED = 3
N_STEPS = 40 if FAST else 120        # steps of the synthetic episode
RUNS = 2 if FAST else 20             # PyBullet episodes in the comparison
JOBS = 1 if FAST else 2
print(f"FAST={FAST}: {N_STEPS} synthetic steps, {RUNS} PyBullet runs")
"""),
    md(r"""
## 1. The world and the map

The world is the TOML file `worlds/corridor.toml`. The scenario reads it and builds the
PyBullet world; it also carries the *public* models a filter may use: the map
(`corridor_map`), the odometry noise (`odometry_noise`) and the detector's statistics
(`detector_model`). The true position is only ever in `info["truth"]`.
"""),
    code(r"""
from probrob.sim.corridor import CorridorScenario

scenario = CorridorScenario("corridor", keep_images=True)
corridor_map = scenario.corridor_map
odometry_noise = scenario.odometry_noise
detector_model = scenario.detector_model
print(scenario)
print(corridor_map)
print(odometry_noise)
print(detector_model)
"""),
    code(r"""
def shade_doors(ax, corridor_map, **kw):
    # the map as the robot knows it: one grey band per door
    for c in corridor_map.door_centers:
        ax.axvspan(c - corridor_map.door_width / 2, c + corridor_map.door_width / 2,
                   color="0.85", zorder=0, **kw)

fig, ax = plt.subplots(figsize=(10, 1.6))
shade_doors(ax, corridor_map)
ax.set_xlim(0, corridor_map.length)
ax.set_yticks([])
ax.set_xlabel("x along the corridor (m)")
for i, c in enumerate(corridor_map.door_centers):
    ax.text(c, 0.5, f"door {i}", ha="center", va="center", fontsize=8)
ax.set_title("the map: door centres and width")
plt.show()
"""),
    md(r"""
## 2. What the camera sees, and what the detector makes of it

`reset(seed)` places the robot at a random start and renders the side camera's image; the
door detector (`scenario.detector`, a `probrob.corridor.detector.DoorDetector`) turns it into
a `DoorObservation`: is a door on the optical axis (the image's centre column), and where is
its centre relative to the axis, if the whole door is in view. We step until we have one
image with a door and one without.
"""),
    code(r"""
observation, info = scenario.reset(seed=SEED)
frames = [(observation, info)]
while not ({o.door_visible for o, _ in frames} >= {True, False}) and len(frames) < 200:
    control, observation, info = scenario.step()
    frames.append((observation, info))
with_door = next(f for f in frames if f[0].door_visible)
without_door = next(f for f in frames if not f[0].door_visible)

fig, axes = plt.subplots(2, 2, figsize=(9, 5.6))
for row, (obs, inf) in enumerate([with_door, without_door]):
    image = inf["image"]
    axes[row, 0].imshow(image)
    axes[row, 0].axvline(scenario.detector.camera_K[0, 2], color="w", linestyle="--", linewidth=1)
    axes[row, 0].set_title(f"step {inf['t']}: x = {inf['truth'][0]:.2f} m (truth)", fontsize=9)
    axes[row, 1].imshow(scenario.detector.mask(image), cmap="gray")
    axes[row, 1].set_title(f"door mask -> {obs}", fontsize=8)
    for ax in axes[row]:
        ax.set_xticks([]); ax.set_yticks([])
fig.tight_layout()
plt.show()
scenario.close()
"""),
    md(r"""
## 3. A synthetic episode first

Rendering costs time, so we start with an episode drawn from the filters' *own* models
(`probrob.corridor.synthetic.simulate_episode`): the same odometry noise and the same
detector statistics the filters assume. A filter that is right must localize here.
"""),
    code(r"""
from probrob.corridor import GridBayesFilter, KalmanFilter, ParticleFilter
from probrob.corridor.synthetic import simulate_episode

episode = simulate_episode(corridor_map, odometry_noise, detector_model, n_steps=N_STEPS,
                           step_m=0.25, rng=SEED)
print(f"{len(episode.controls)} steps, start at x = {episode.truths[0]:.2f} m, "
      f"{sum(o.door_visible for o in episode.observations)} door detections")

filters = {
    "grid": GridBayesFilter(corridor_map, odometry_noise, detector_model, resolution=0.05),
    "particle": ParticleFilter(corridor_map, odometry_noise, detector_model, n_particles=1000),
    "kalman": KalmanFilter(corridor_map, odometry_noise, detector_model),
}
filters
"""),
    md(r"""
Every filter is driven the same way (the `Estimator` contract): `reset` with the default,
uniform prior (global localization), `update` with the first observation, then
`step(control, observation)` once per step. We keep the estimates and a compact picture of
each belief (`probrob.experiments.snapshot`) at a few steps.
"""),
    code(r"""
from probrob.experiments import snapshot

SNAP_STEPS = sorted({0, 4, 12, N_STEPS // 2, N_STEPS})
states = {name: [] for name in filters}
spreads = {name: [] for name in filters}
snaps = {name: {} for name in filters}

for k, (name, f) in enumerate(filters.items()):
    f.reset(rng=SEED + k)
    est = f.update(episode.observations[0]).estimate()
    for t in range(N_STEPS + 1):
        if t > 0:
            est = f.step(episode.controls[t - 1], episode.observations[t])
        states[name].append(est.state[0])
        spreads[name].append(est.spread)
        if t in SNAP_STEPS:
            snaps[name][t] = snapshot(f.belief_)

errors = {name: np.abs(np.array(states[name]) - episode.truths) for name in filters}
for name in filters:
    print(f"{name:9s} final error {errors[name][-1]:6.3f} m   final spread {spreads[name][-1]:6.3f} m")
"""),
    code(r"""
from probrob.viz import draw_snapshot

colors = {"grid": "C0", "particle": "C1", "kalman": "C2"}
xlim = (0.0, corridor_map.length)
fig, axes = plt.subplots(len(SNAP_STEPS), 1, figsize=(10, 1.9 * len(SNAP_STEPS)), sharex=True)
for ax, t in zip(axes, SNAP_STEPS):
    shade_doors(ax, corridor_map)
    for name in filters:
        draw_snapshot(ax, snaps[name][t], color=colors[name], label=name, xlim=xlim)
    ax.axvline(episode.truths[t], color="k", linestyle="--", linewidth=1, label="truth")
    ax.set_ylabel(f"step {t}")
    ax.set_yscale("symlog", linthresh=0.1)
axes[0].legend(loc="upper right", fontsize=7, ncol=4)
axes[-1].set_xlabel("x (m)")
axes[-1].set_xlim(*xlim)
fig.suptitle("beliefs (density over x) on the synthetic episode; grey: doors")
fig.tight_layout()
plt.show()
"""),
    code(r"""
fig, (ax_err, ax_sd) = plt.subplots(1, 2, figsize=(11, 3.4))
steps = np.arange(N_STEPS + 1)
for name in filters:
    ax_err.plot(steps, errors[name], color=colors[name], label=name)
    ax_sd.plot(steps, spreads[name], color=colors[name], label=name)
ax_err.set_ylabel("|estimate - truth| (m)")
ax_sd.set_ylabel("reported spread (m)")
for ax in (ax_err, ax_sd):
    ax.set_xlabel("step"); ax.set_yscale("log"); ax.grid(alpha=0.3); ax.legend(fontsize=8)
fig.tight_layout()
plt.show()

# A sanity check a wrong filter would fail: on its own models the grid filter localizes.
assert errors["grid"][-1] < 0.5, errors["grid"][-1]
"""),
    md(r"""
### Why the Kalman filter fails here

The grid and the particle filter hold several bumps at once, one per door that fits what
the robot has seen, and the stretches of wall ("no door here") remove the wrong ones. The
Kalman filter has a single Gaussian: at the first door it must commit to one door (the one
nearest its estimate, which starts in the middle of the corridor), and once its variance is
small the validation gate rejects the right association. It often ends **confidently
wrong**: small reported spread, large error. Compare its two panels above.

Given the start, the same filter tracks well: a unimodal belief is fine for *tracking*, not
for *global localization*. (Using the true start is a demonstration of tracking, not
something a filter may do in a comparison.)
"""),
    code(r"""
from probrob.core import GaussianBelief

tracker = KalmanFilter(corridor_map, odometry_noise, detector_model)
tracker.reset(prior=GaussianBelief([episode.truths[0]], [[0.1 ** 2]]))
tracked = [tracker.update(episode.observations[0]).estimate().state[0]]
for u, z in zip(episode.controls, episode.observations[1:]):
    tracked.append(tracker.step(u, z).state[0])
tracking_error = np.abs(np.array(tracked) - episode.truths)
print(f"Kalman from a known start: final error {tracking_error[-1]:.3f} m, "
      f"max error {tracking_error.max():.3f} m")
print(f"Kalman from the uniform prior: final error {errors['kalman'][-1]:.3f} m")
"""),
    md(r"""
## 4. The PyBullet corridor: the comparison

Now the real thing: every episode is rendered by PyBullet, and the filters get the door
detector's output on those images and the noisy odometry. `probrob.experiments.compare`
records each episode once and feeds the same recorded data to every filter; it returns the
results document (a JSON-able dict), from which the table and the figures are drawn. On the
command line the same is `probrob compare corridor --runs 20 --seed 3`.
"""),
    code(r"""
from probrob.experiments import compare, metrics_table, summary_line

doc = compare("corridor", runs=RUNS, seed=SEED, jobs=JOBS, fast=FAST)
print(summary_line(doc))
display(Markdown(metrics_table(doc)))
"""),
    code(r"""
from probrob.viz import belief_snapshots, error_over_time

display(error_over_time(doc))
display(belief_snapshots(doc, n_panels=4))
"""),
    md(r"""
## 5. Where to go next

* Change the world: copy `worlds/corridor.toml`, move a door or make the detector worse
  (`[corridor.detector_model]`), and run
  `probrob compare corridor --world my_corridor.toml`.
* Write the kernels yourself: `probrob exercise start bayes_update mywork/` (the grid
  filter's update) and `probrob exercise start low_variance_resampling mywork/` (the
  particle filter's resampler); `probrob exercise check ...` grades them. A resampler you
  write plugs into `ParticleFilter(..., resampler=your_function)`.
"""),
]


PCA_POMDP = [
    md(r"""
# Lecture 2: where am I, from one picture? PCA images and a grid POMDP

A robot moves through an 18 m² room divided into 1 m × 1 m cells, each with 8 orientations:
144 states (cell, heading). It moves by three actions: forward one cell, turn left 45°, turn
right 45°, and the moves are noisy. It carries two cameras, one looking forward and one
looking to the side. The question of Gechter, Thomas and Charpillet (*Robot Localization by
Stochastic Vision Based Device*) is how to tell the state from the images.

1. **The eigenspace.** A database of images, one per state, is compressed by a principal
   component analysis (PCA); an image is compared with the database by the distance of
   weight vectors in that eigenspace.
2. **Six methods** use that distance: the nearest image over the whole database, a static
   and a growing neighbourhood of the last estimate, a pseudo-MDP (belief from the moves
   only), and the POMDP with one and with two cameras, where the observation likelihood of a
   state is the inverse of its distance.
3. **Light.** PCA alone is fragile under another light; the paper saw about 36 % correct
   recognitions under controlled light and 10 % under changed light.

The equations are in the docs (`docs/localization.md`). Everything below uses probrob's
public API; no method is written in this notebook. Set `PROBROB_FAST=1` for a short run
(the test suite does).
"""),
    code(r"""
import os

import matplotlib.pyplot as plt
import numpy as np
from IPython.display import Markdown, display

FAST = os.environ.get("PROBROB_FAST", "0") == "1"
SEED = 3
N_STEPS = 20 if FAST else 60        # steps of the episode of section 4
RUNS = 2 if FAST else 20            # episodes per comparison in section 5
JOBS = 1 if FAST else 2
print(f"FAST={FAST}: episodes of {N_STEPS} steps, {RUNS} runs per comparison")
"""),
    md(r"""
## 1. The room and its states

`LocalizationScenario` reads `worlds/pca_room.toml` (the grid, the lights, the actuator
noise, the two cameras) and builds the PyBullet world. It also carries the *public* models
an estimator may use: the state space, the space model of each camera's database
(`space_model`) and the transition model T estimated from executed moves
(`transition_model`). The first call renders the database and fits the PCA; later calls
read them from the disk cache. The true pose is only ever in `info`.
"""),
    code(r"""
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
"""),
    code(r"""
from matplotlib.patches import Wedge

from probrob.viz.localization import cell_grid, draw_floor_plan


def draw_room(ax, floor_plan):
    # the floor plan (walls and furniture, grid lines), with axes in metres
    draw_floor_plan(ax, floor_plan)
    rows, cols, size = floor_plan["rows"], floor_plan["cols"], floor_plan["cell_size_m"]
    ax.set_xlim(-0.3, cols * size + 0.3)
    ax.set_ylim(-0.3, rows * size + 0.3)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")


def draw_state_values(ax, space, values, cmap="viridis", vmin=None, vmax=None):
    # one wedge per state: in its cell, pointing along its heading, coloured by values[s]
    norm = plt.Normalize(np.nanmin(values) if vmin is None else vmin,
                         np.nanmax(values) if vmax is None else vmax)
    colors = plt.get_cmap(cmap)(norm(values))
    half = 180.0 / space.n_orientations
    for s, (x, y, heading) in enumerate(space.centers):
        deg = np.degrees(heading)
        ax.add_patch(Wedge((x, y), 0.45 * space.cell_size, deg - half, deg + half,
                           facecolor=colors[s], edgecolor="white", lw=0.4, zorder=3))
    return plt.cm.ScalarMappable(norm=norm, cmap=cmap)


def draw_pose(ax, pose, color="red", label="truth"):
    x, y, heading = pose
    ax.annotate("", xy=(x + 0.4 * np.cos(heading), y + 0.4 * np.sin(heading)), xytext=(x, y),
                arrowprops=dict(arrowstyle="->", color=color, lw=2), zorder=5)
    ax.plot([x], [y], "o", color=color, ms=5, label=label, zorder=5)


fig, ax = plt.subplots(figsize=(8, 4.4))
draw_room(ax, floor_plan)
draw_state_values(ax, space, space.headings_of, cmap="twilight", vmin=0, vmax=8)
ax.set_title("the 144 states: one wedge per (cell, heading); grey: walls and furniture")
plt.show()
"""),
    md(r"""
## 2. The eigenspace: mean image and eigen-images

The database holds one grey image per state, taken by the forward camera at the cell's
centre under the training light. Every image $g$ is normalised to zero mean and unit norm,
$x = (g - \bar g)/\lVert g - \bar g \rVert$, so that a global change of brightness or contrast
changes nothing. The PCA of the normalised database gives the mean image $m$, the
eigenvectors $V$ (rows, by decreasing variance) and one weight vector per database image,
$w_j = (x_j - m) V^\top$. Below: the mean image and the first eigenvectors shown as images
(the "eigen-images"), then one database image rebuilt from its first $k$ weights,
$\hat x = m + w_{1:k} V_{1:k}$ (`EigenspaceModel.reconstruct`).
"""),
    code(r"""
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
"""),
    code(r"""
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
"""),
    md(r"""
## 3. Distance maps: how far is one image from every state?

Recognition projects the camera's image into the eigenspace, $w = (x - m)V^\top$, and takes
its distance to every state's weight vector, $d(s) = \lVert w - w_s\rVert$
(`EigenspaceModel.distances`). We put the robot at a random state, shifted inside its cell
(like the paper's test base), and draw $d(s)$ on the floor plan: dark wedges are states whose
database image looks like what the camera sees. The nearest state is often right, but
other states, in other cells, can be almost as near: this *perceptual aliasing* is why
recognition alone "teleports" the robot.

The POMDP turns $d$ into a likelihood, $O(s) \propto 1/d(s)$ (the paper's eq. 3), and with
two cameras multiplies both cameras' likelihoods. The side camera is compared with the
*forward* database, rotated by 90° (the paper reuses it: "the database is still adapted").
"""),
    code(r"""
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
"""),
    md(r"""
## 4. The six methods on one episode

We record one episode of the paper's protocol: the robot leaves a known start (the scenario
*announces* it, `scenario.announced_start`, as a dock would; it is not read from `info`),
patrols with noisy moves, and every method gets the same images and the same commanded
moves. The methods and their parameters:

| name | class | what it does |
|---|---|---|
| `nearest` | `NearestImageLocalizer` | nearest image over the whole database (Section 2) |
| `static` | `StaticNeighbourhoodLocalizer` | nearest image among the 7 states one move away from the last estimate |
| `growing` | `GrowingNeighbourhoodLocalizer` | the neighbourhood grows while its best distance is above a threshold |
| `pseudo_mdp` | `PseudoMDPLocalizer` | belief from the moves only (eq. 2), recognition inside its likely states |
| `pomdp` | `POMDPLocalizer` | eq. 3: $B_t(s) = K\,\frac{1}{d(s)} \sum_{s'} T(s,s',a) B_{t-1}(s')$ |
| `pomdp_2cam` | `TwoCameraPOMDPLocalizer` | the product of both cameras' $1/d$ |
| `pomdp_softmax` | `POMDPLocalizer(kernel=SOFTMAX)` | beyond the paper: $O(s) \propto e^{-d(s)/\tau}$ |

The growing neighbourhood's threshold and the softmax temperature $\tau$ are fit on a
*calibration base* (images shifted inside the cells, another seed than the episodes):
the threshold as the 90 % quantile of the true states' distances, $\tau$ by maximum
likelihood (`fit_temperature`). The registered comparison (section 5) fits them the same way.
"""),
    code(r"""
from probrob.localization import (GrowingNeighbourhoodLocalizer, NearestImageLocalizer,
                                  ObservationKernel, POMDPLocalizer, PseudoMDPLocalizer,
                                  StaticNeighbourhoodLocalizer, TwoCameraPOMDPLocalizer,
                                  episode_scores, fit_temperature)

calibration = scenario.calibration_distances(seed=123)      # (n_states, n_states)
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
start = scenario.announced_start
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
"""),
    code(r"""
names = list(methods)
wrong = np.array([estimates[n] != truth for n in names])
fig, (ax_raster, ax_cells) = plt.subplots(2, 1, figsize=(11, 5.6), sharex=True,
                                          gridspec_kw={"height_ratios": [1, 1.4]})
ax_raster.imshow(wrong, aspect="auto", cmap="Greys", interpolation="nearest")
ax_raster.set_yticks(range(len(names)), names)
ax_raster.set_title("wrong state estimates (black) per step")
cell = lambda s: space.rows_of[s] * space.cols + space.cols_of[s]
steps = np.arange(truth.size)
ax_cells.plot(steps, cell(truth), "k-", lw=3, alpha=0.3, label="truth")
for name, style in (("nearest", "C0."), ("pomdp", "C4-"), ("pomdp_2cam", "C5--")):
    ax_cells.plot(steps, cell(estimates[name]), style, label=name)
ax_cells.set_ylabel("cell index (row-major)")
ax_cells.set_xlabel("step")
ax_cells.legend(fontsize=8, ncol=4)
ax_cells.set_title("estimated cell: the nearest image jumps across the room (teleportation)")
fig.tight_layout()
plt.show()

teleports = {n: episode_scores(space, estimates[n], truth).teleports for n in names}
assert teleports["pomdp"] <= teleports["nearest"], teleports
"""),
    md(r"""
### The belief over the map

The POMDP keeps a belief over all 144 states. Summed over the 8 headings of each cell it is
a map of where the robot may be; below, a few steps of the one-camera and the two-camera
POMDP (the red arrow is the true pose).
"""),
    code(r"""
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
"""),
    md(r"""
## 5. The comparison: `probrob compare localization`

One episode says little. `probrob.experiments.compare` records each episode once and feeds
the same data to every method; it returns the results document from which the table is
drawn. On the command line the same is `probrob compare localization --runs 20 --seed 0`.
The registered variants: `localization-changed-light` (the episode's images under the
changed light), `localization-kidnap` (the robot is carried to a random state half-way,
unannounced) and `localization-global` (no announced start). Beside the paper's methods the
comparison runs `pomdp_2cam_softmax`.

The paper (Figures 4 and 5): the POMDP has the fewest bad estimations, two cameras fewer
than one, the static neighbourhood is very bad and the growing one acceptable.
"""),
    code(r"""
from probrob.experiments import compare, metrics_table, summary_line

doc = compare("localization", runs=RUNS, seed=0, jobs=JOBS, fast=FAST)
print(summary_line(doc))
display(Markdown(metrics_table(doc)))
"""),
    code(r"""
from probrob.viz.localization import bad_estimation_bars, recalibration_bars

display(bad_estimation_bars(doc))
display(recalibration_bars(doc))
"""),
    code(r"""
kidnap = compare("localization-kidnap", estimators=["nearest", "growing", "pomdp", "pomdp_2cam"],
                 runs=RUNS, seed=0, jobs=JOBS, fast=FAST)
print(summary_line(kidnap))
display(Markdown(metrics_table(kidnap, timing=False)))
"""),
    md(r"""
The kidnapping in run 0, drawn from the results document (`probrob.viz.localization`):
the belief of each method, summed over headings, just before and a few steps after the
robot was carried away (red: truth, cyan: estimate). The nearest image "relocalizes" at
once because it never trusted its past; the POMDP must first let the old belief fade.
"""),
    code(r"""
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
"""),
    md(r"""
## 6. The lighting experiment

The databases are taken under the *training* light. The paper's PCA alone recognised about
36 % of the states under controlled light and 10 % when the light changed (sun through the
windows). `scenario.recognition_rate(light)` projects the test base (one image per state,
shifted inside its cell, taken under `light`) and counts the states whose nearest database
image is their own. The same view under both lights first: the normalisation removes a
global change of brightness, not shadows and a change of colour.
"""),
    code(r"""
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
"""),
    code(r"""
dark = compare("localization-changed-light", estimators=["nearest", "growing", "pomdp", "pomdp_2cam"],
               runs=RUNS, seed=0, jobs=JOBS, fast=FAST)
print(summary_line(dark))
display(Markdown(metrics_table(dark, timing=False)))
scenario.close()
"""),
    md(r"""
## 7. Where to go next

* Write the kernels yourself: `probrob exercise start eigenspace_distance mywork/` (the
  projection and the distances of section 3) and
  `probrob exercise start pomdp_two_camera_update mywork/` (the update of section 4 with two
  cameras, in log space); `probrob exercise check ...` grades them.
* Try another observation function: `POMDPLocalizer(..., kernel=ObservationKernel.GAUSSIAN,
  kernel_scale=fit_temperature(calibration, np.arange(space.n_states),
  ObservationKernel.GAUSSIAN).scale)`.
* A larger world: `probrob compare localization --world pca_office`.
"""),
]


def build(cells, path: Path) -> None:
    nb = new_notebook(cells=cells, metadata={
        "kernelspec": {"name": "python3", "display_name": "Python 3 (ipykernel)", "language": "python"},
        "language_info": {"name": "python"},
    })
    for i, cell in enumerate(nb.cells):
        cell["id"] = f"{path.stem[:2]}-{i:02d}"      # stable ids: rebuilding gives no diff
    nbformat.validate(nb)
    nbformat.write(nb, path)


if __name__ == "__main__":
    build(CORRIDOR, HERE / "01_corridor_localization.ipynb")
    build(PCA_POMDP, HERE / "02_pca_pomdp_localization.ipynb")


def cooperative_icp_cells():
    """Cells of notebooks/06_cooperative_icp.ipynb (issue 7: Wang, Şekercioğlu & Drummond 2015)."""
    return [
        md(r"""
# Lecture 6: cooperative pose estimation of robots with RGB-D cameras

Several robots stand in a room, each with a depth camera (a Kinect: colour and depth, noise
growing with range). They share no map and no GPS. Where their views overlap, two robots can
find their **relative pose** by aligning their depth images; chained over the team, that
gives every robot's pose in the frame of one reference robot. This is the scheme of
X. Wang, Y. A. Şekercioğlu and T. Drummond, *Vision-Based Cooperative Pose Estimation for
Localization in Multi-Robot Systems Equipped with RGB-D Cameras* (Robotics 4(1), 2015):

1. a first guess of each pair's relative pose from colour features (ORB) back-projected with
   depth and a 3-D/3-D RANSAC;
2. the **overlap ratio** of each pair as the weight of an edge of the robot dependency graph,
   and a maximum-weight spanning tree rooted at the reference robot;
3. the refinement of every tree edge by **bidirectionally weighted point-to-plane ICP** with
   projective data association ("project and walk") -- the paper's Algorithm 1;
4. global poses composed along the tree.

The equations are in the docs chapter (`docs/cooperative.md`); everything below uses
probrob's public API (`probrob.cooperative`). Sections 1-6 use views ray-cast by
`probrob.cooperative.synthetic` (a room of boxes with Kinect-like depth noise), so the truth
is known exactly; section 7 runs the comparison on the PyBullet data sets. Set
`PROBROB_FAST=1` for a short run (the test suite does).
"""),
        code(r"""
import os

import matplotlib.pyplot as plt
import numpy as np
from IPython.display import Markdown, display

from probrob.core.metrics import position_error, rotation_angle_error
from probrob.core.se3 import exp_se3, invert

FAST = os.environ.get("PROBROB_FAST", "0") == "1"
SEED = 4
WIDTH, HEIGHT = 320, 240             # Kinect-like depth at half resolution (ORB needs it)
N_TRIALS = 3 if FAST else 12         # random starts per method and magnitude in section 5
print(f"FAST={FAST}: {N_TRIALS} starts per method and magnitude")


def pose_errors(T, T_true):
    # (location error in mm, orientation error in degrees) of an estimated camera pose
    if T is None:
        return np.nan, np.nan
    return (1e3 * position_error(T[:3, 3], T_true[:3, 3]),
            np.degrees(rotation_angle_error(T[:3, :3], T_true[:3, :3])))
"""),
        md(r"""
## 1. The room and the robots' views

`default_room()` is a 6 m x 5 m x 3 m room with three boxes; `TEAM_CAMERAS` places five
robots' cameras in it: robots 0-3 look at the boxes from different places, robot 4 looks at
the opposite wall and shares nothing with the others. `render` ray-casts a colour and a
depth image (z along the optical axis, OpenCV axes); `add_depth_noise` adds the Kinect's
axial noise sigma_z(z) = 1.2 mm + 1.9 mm (z - 0.4 m)^2 per metre squared and `punch_holes`
removes 2 % of the pixels, as a real sensor does.
"""),
        code(r"""
from probrob.cooperative.synthetic import (TEAM_CAMERAS, add_depth_noise, default_room,
                                           intrinsics, look_at, punch_holes, render)

scene = default_room()
K = intrinsics(WIDTH, HEIGHT)                          # 58 degrees horizontal field of view
rng = np.random.default_rng(SEED)
views = [render(scene, look_at(eye, target), K, WIDTH, HEIGHT) for eye, target in TEAM_CAMERAS[:2]]
depths = [punch_holes(add_depth_noise(v.depth, rng), rng, 0.02) for v in views]
M_true = invert(views[0].T_world_camera) @ views[1].T_world_camera   # pose of b in a's frame

fig, axes = plt.subplots(2, 2, figsize=(9, 6))
for row, (view, depth) in enumerate(zip(views, depths)):
    axes[row, 0].imshow(view.rgb)
    axes[row, 0].set_title(f"robot {'ab'[row]}: colour", fontsize=9)
    im = axes[row, 1].imshow(np.where(depth > 0, depth, np.nan), cmap="viridis")
    axes[row, 1].set_title(f"robot {'ab'[row]}: noisy depth with holes (m)", fontsize=9)
    fig.colorbar(im, ax=axes[row, 1], fraction=0.04)
for ax in axes.flat:
    ax.set_xticks([]); ax.set_yticks([])
fig.tight_layout()
plt.show()
print("true relative pose M_ab:\n", np.round(M_true, 3))
"""),
        md(r"""
## 2. From depth to points and normals

Every pixel (u, v) with depth Z back-projects to the point
x = ((u - c_x) Z / f_x, (v - c_y) Z / f_y, Z). The normal of the surface there is the cross
product of the differences to the neighbouring pixels,
n ~ (V(u+s, v) - V(u-s, v)) x (V(u, v+s) - V(u, v-s)), turned towards the camera; it is
invalid at holes and across depth jumps (occluding edges). `DepthFrame.from_depth` does both,
after an edge-preserving bilateral filter on 1/Z (exact on planes). The raw kernel
`depth_to_points` masks the holes: NaN and 0 never become points.
"""),
        code(r"""
from probrob.cooperative import DepthFrame
from probrob.cooperative.kernels import depth_to_points

frame_a, frame_b = (DepthFrame.from_depth(d, K) for d in depths)
raw_points, has_depth = depth_to_points(depths[0], K, min_depth=0.1)
print(frame_a, frame_b)
print(f"robot a: {has_depth.mean():.1%} of the pixels have a depth, "
      f"{frame_a.valid.mean():.1%} have a point and a normal")

fig, axes = plt.subplots(1, 3, figsize=(12, 3.4))
axes[0].imshow(has_depth, cmap="gray"); axes[0].set_title("pixels with a depth", fontsize=9)
axes[1].imshow(frame_a.valid, cmap="gray"); axes[1].set_title("... and a normal (edges removed)", fontsize=9)
axes[2].imshow(np.nan_to_num(0.5 - 0.5 * frame_a.normals, nan=1.0))
axes[2].set_title("normals as colours (x, y, z -> r, g, b)", fontsize=9)
for ax in axes:
    ax.set_xticks([]); ax.set_yticks([])
fig.tight_layout()
plt.show()
"""),
        md(r"""
## 3. Data association: project and walk

ICP needs, for every sample point of robot a, the point of robot b's surface it corresponds
to. Moved into b's frame by the current estimate of M_ab, the point is **projected** into b's
image (u = f_x x / z + c_x, v = f_y y / z + c_y); from that pixel the association **walks**
to the pixel of the 3x3 neighbourhood whose vertex is nearest in 3-D, until the centre is the
nearest. Matches farther than `max_distance`, or whose normals differ by more than
`max_normal_angle_deg`, are rejected. No search structure is built: the image is the index.

Below, a start pose off by a few centimetres and degrees: the red dots are where the samples
project, the lines lead to the pixel the walk ends on. The KD-tree search (the textbook
nearest neighbour over all of b's points) is the baseline. At the true pose the walk finds
the KD-tree's point for almost every sample; at the wrong start pose less often, because the
walk stays near the projection (on the surface the ray hits) where the KD-tree jumps to any
point that happens to be nearer in 3-D. ICP redoes the association every iteration, so both
work; the walk costs a fraction of the search (`probrob bench cooperative` times both).

This kernel is the exercise `projective_association`
(`probrob exercise start projective_association mywork/`).
"""),
        code(r"""
from scipy.spatial import cKDTree

from probrob.cooperative.kernels import kdtree_associate, projective_associate, project_points

M_start = exp_se3(np.array([0.04, -0.03, 0.02, 0.02, -0.03, 0.02])) @ M_true
sample_rng = np.random.default_rng(SEED)
pixels = sample_rng.choice(np.flatnonzero(frame_a.valid), size=300, replace=False)
T_ba = invert(M_start)
x = frame_a.vertices.reshape(-1, 3)[pixels] @ T_ba[:3, :3].T + T_ba[:3, 3]   # in b's frame
nx = frame_a.normals.reshape(-1, 3)[pixels] @ T_ba[:3, :3].T
index, distance = projective_associate(x, nx, frame_b.vertices, frame_b.normals, frame_b.valid,
                                       K, max_distance=0.2, max_normal_angle_deg=30.0)
rows = np.flatnonzero(frame_b.valid)
tree = cKDTree(frame_b.vertices.reshape(-1, 3)[rows])
kd_index, kd_distance = kdtree_associate(x, nx, tree, rows, frame_b.normals, max_distance=0.2,
                                         max_normal_angle_deg=30.0)
ok = index >= 0
print(f"start pose: {ok.mean():.0%} of the samples matched; the walk found the KD-tree's "
      f"nearest neighbour for {np.mean(index[ok] == kd_index[ok]):.0%} of them")

x_true = frame_a.vertices.reshape(-1, 3)[pixels] @ invert(M_true)[:3, :3].T + invert(M_true)[:3, 3]
i_true, _ = projective_associate(x_true, None, frame_b.vertices, None, frame_b.valid, K,
                                 max_distance=0.2)
k_true, _ = kdtree_associate(x_true, None, tree, rows, None, max_distance=0.2)
both = (i_true >= 0) & (k_true >= 0)
print(f"true pose:  {np.mean(i_true >= 0):.0%} matched; the same point as the KD-tree for "
      f"{np.mean(i_true[both] == k_true[both]):.0%} of them")

u, v = project_points(x, K)
mv, mu = np.divmod(index[ok], WIDTH)
fig, (ax, ax_h) = plt.subplots(1, 2, figsize=(12, 3.8), gridspec_kw={"width_ratios": [1.4, 1]})
ax.imshow(np.where(frame_b.valid, frame_b.depth, np.nan), cmap="gray")
ax.plot(np.c_[u[ok], mu].T, np.c_[v[ok], mv].T, color="yellow", linewidth=1.5)
ax.plot(u, v, "r.", markersize=3, label="projection of a's samples")
ax.plot(mu, mv, "c.", markersize=3, label="end of the walk")
ax.set_xlim(0, WIDTH - 1); ax.set_ylim(HEIGHT - 1, 0); ax.legend(fontsize=7, loc="lower right")
ax.set_title("robot b's depth image", fontsize=9)
ax_h.hist([1e3 * distance[ok], 1e3 * kd_distance[kd_index >= 0]], bins=30,
          label=["project and walk", "KD-tree nearest neighbour"])
ax_h.set_xlabel("3-D distance to the match (mm)"); ax_h.legend(fontsize=8)
fig.tight_layout()
plt.show()
"""),
        md(r"""
## 4. One ICP run: the point-to-plane Gauss-Newton update

With the correspondences (p_i on a, q_i on b, the normal n_i of the plane they should share,
a weight w_i), each iteration minimises E = sum_i w_i (n_i . (M q_i - p_i))^2 by one
Gauss-Newton step over a small motion alpha in R^6 (translations and rotations, the six
generators of SE(3)): J_i = [n_i, x_i x n_i], alpha = -(J'WJ)^-1 J'W r,
M <- exp(sum_k alpha_k G_k) M. `BidirectionalICP` samples points on **both** images and
matches them in both directions (a in b and b in a), with the same weight function on both
sets: far, noisy points count less (Kinect noise grows with range).

The update is a pluggable kernel (`gauss_newton_update=`, the exercise
`point_to_plane_step`); here we pass the library's kernel wrapped so that it records the pose
after every step, to plot the error per iteration.
"""),
        code(r"""
from probrob.cooperative import BidirectionalICP
from probrob.cooperative.kernels import point_to_plane_update

steps = []


def recording_update(M, p, q, n, x, w):
    # the library's step, unchanged; we only keep every new pose
    M_new = point_to_plane_update(M, p, q, n, x, w)
    steps.append(M_new)
    return M_new


result = BidirectionalICP(gauss_newton_update=recording_update).align(frame_a, frame_b, M_start, rng=SEED)
print(result)
history = [pose_errors(M, M_true) for M in [M_start] + steps]

fig, (ax_t, ax_r) = plt.subplots(1, 2, figsize=(11, 3.3))
ax_t.semilogy([h[0] for h in history], "o-", label="location error (mm)")
ax_t.semilogy(1e3 * np.array(result.rms_history), "s--", label="weighted RMS residual (mm)")
ax_r.semilogy([h[1] for h in history], "o-", color="C2")
ax_t.set_ylabel("mm"); ax_r.set_ylabel("orientation error (deg)")
for ax in (ax_t, ax_r):
    ax.set_xlabel("iteration"); ax.grid(alpha=0.3); ax.xaxis.get_major_locator().set_params(integer=True)
ax_t.legend(fontsize=8)
fig.suptitle(f"BidirectionalICP from a start {history[0][0]:.0f} mm / {history[0][1]:.1f} deg off")
fig.tight_layout()
plt.show()
assert result.converged and history[-1][0] < 10.0, history[-1]   # converged to < 1 cm
"""),
        md(r"""
## 5. The four methods side by side on one pair

The initial pose comes from the colour images: ORB features matched between the two views,
lifted to 3-D with the depth, and a RANSAC fit of a rigid transform
(`initial_relative_pose`). Then three refinements, all with the same sampling, association
and stopping rules (`ProjectiveICP`):

* `BidirectionalICP` -- the paper's: both directions, bidirectional weights, point-to-plane;
* `ForwardICP` -- samples on a only, matched in b;
* `PointToPointICP` -- forward, with a Kabsch fit of sum w |p - M q|^2 instead of the plane
  distance (it slides slowly along planes);
* and "RANSAC only": no refinement.
"""),
        code(r"""
from probrob.cooperative import ForwardICP, PointToPointICP, initial_relative_pose

ransac = initial_relative_pose(views[0].rgb, frame_a, views[1].rgb, frame_b, rng=SEED)
print(ransac)
METHODS = {"BidirectionalICP": BidirectionalICP, "ForwardICP": ForwardICP,
           "PointToPointICP": PointToPointICP}
lines = ["| method | location error (mm) | orientation error (deg) | iterations | stopped because |",
         "|---|---|---|---|---|"]
e = pose_errors(ransac.T, M_true)
lines.append(f"| RANSAC only | {e[0]:.1f} | {e[1]:.2f} | - | {ransac.reason} |")
for name, method in METHODS.items():
    r = method().align(frame_a, frame_b, ransac.T, rng=SEED)
    e = pose_errors(r.T, M_true)
    lines.append(f"| {name} | {e[0]:.1f} | {e[1]:.2f} | {r.iterations} | {r.reason.value} |")
display(Markdown("\n".join(lines)))
"""),
        md(r"""
A start from RANSAC is already close. How far off may the start be? Below, every method
starts from the same random perturbations of the true pose (a translation of the given
length in a random direction and a rotation of the given angle about a random axis); a run
succeeds when it ends within 5 mm and 0.2 degrees. A run that diverges, finds too few
correspondences or stops at a pose that contradicts the views (points of one view lying in
the other camera's free space) returns **no pose** rather than a made-up one.
"""),
        code(r"""
MAGNITUDES = [(0.03, 2.0), (0.08, 5.0), (0.15, 10.0)]
basin_rng = np.random.default_rng(SEED)
success = {name: [] for name in METHODS}
for t_m, r_deg in MAGNITUDES:
    starts = []
    for _ in range(N_TRIALS):
        d, a = basin_rng.normal(size=3), basin_rng.normal(size=3)
        xi = np.r_[t_m * d / np.linalg.norm(d), np.deg2rad(r_deg) * a / np.linalg.norm(a)]
        starts.append(exp_se3(xi) @ M_true)
    for name, method in METHODS.items():
        errs = [pose_errors(method().align(frame_a, frame_b, T0, rng=k).T, M_true)
                for k, T0 in enumerate(starts)]
        success[name].append(np.mean([t < 5.0 and r < 0.2 for t, r in errs]))

fig, ax = plt.subplots(figsize=(7, 3.2))
width = 0.25
for k, name in enumerate(METHODS):
    ax.bar(np.arange(len(MAGNITUDES)) + (k - 1) * width, success[name], width, label=name)
ax.set_xticks(range(len(MAGNITUDES)), [f"{t * 100:.0f} cm, {r:.0f} deg" for t, r in MAGNITUDES])
ax.set_xlabel("start perturbation"); ax.set_ylabel(f"success rate ({N_TRIALS} starts)")
ax.legend(fontsize=8); ax.set_ylim(0, 1.05)
fig.tight_layout()
plt.show()
print({name: [round(float(s), 2) for s in rates] for name, rates in success.items()})
"""),
        md(r"""
Point-to-point ICP rarely reaches 5 mm within its 30 iterations: on the floor and the walls
its correspondences pull along the plane as much as across it, so each step moves only a
fraction of the way. The plane distance of the other two lets the points slide freely along
the surface, and Gauss-Newton converges in a handful of steps. Forward-only and
bidirectional ICP tie from small starts; from the largest ones, in our runs, matching in
both directions converged more often and ended closer (the docs chapter has the numbers).
"""),
        md(r"""
## 6. The team: dependency graph, spanning tree and a disconnected robot

`localize_team` runs the whole scheme for the five robots: initial poses for every pair,
overlap ratios at those poses, the maximum-weight spanning tree rooted at robot 0, the ICP
refinement of each tree edge (an edge whose refinement fails is dropped and the tree
rebuilt) and the global poses composed along the tree. Robot 4 sees nothing the others see:
no pair with it passes RANSAC, it has no edge, and it is reported **disconnected** -- asking
for its pose raises an error instead of inventing one.

"""),
        code(r"""
from probrob.cooperative import localize_team

team_views = [render(scene, look_at(eye, target), K, WIDTH, HEIGHT) for eye, target in TEAM_CAMERAS]
team_rng = np.random.default_rng(SEED)
team_frames = [DepthFrame.from_depth(punch_holes(add_depth_noise(v.depth, team_rng), team_rng, 0.02), K)
               for v in team_views]
rgbs = [v.rgb for v in team_views]
truth = [invert(team_views[0].T_world_camera) @ v.T_world_camera for v in team_views]

team = {}
for name, icp in [("RANSAC only", None), ("BidirectionalICP", BidirectionalICP()),
                  ("ForwardICP", ForwardICP()), ("PointToPointICP", PointToPointICP())]:
    team[name] = localize_team(rgbs, team_frames, SEED, icp=icp)
paper = team["BidirectionalICP"]
print(paper)
print("tree edges (parent, child, overlap):", [(p, c, round(w, 2)) for p, c, w in paper.tree.edges])
print("disconnected:", paper.poses.disconnected)
try:
    paper.poses.pose(4)
except ValueError as err:
    print("pose(4) ->", err)
"""),
        code(r"""
n = len(team_views)
fig, (ax_w, ax_g) = plt.subplots(1, 2, figsize=(11, 4.2))
im = ax_w.imshow(paper.overlap, cmap="Blues", vmin=0, vmax=1)
for i in range(n):
    for j in range(n):
        ax_w.text(j, i, f"{paper.overlap[i, j]:.2f}", ha="center", va="center", fontsize=8)
ax_w.set_xticks(range(n)); ax_w.set_yticks(range(n))
ax_w.set_title("overlap ratios w_ij (0: not neighbours)", fontsize=9)
fig.colorbar(im, ax=ax_w, fraction=0.04)

# plan view, drawn from the true camera positions (for the picture only)
pos = np.array([v.T_world_camera[:3, 3] for v in team_views])
look = np.array([v.T_world_camera[:3, 2] for v in team_views])
for i in range(n):
    for j in range(i + 1, n):
        if paper.overlap[i, j] > 0:
            ax_g.plot(*pos[[i, j], :2].T, color="0.8", linewidth=1, zorder=1)
for p, c, w in paper.tree.edges:
    ax_g.plot(*pos[[p, c], :2].T, color="C0", linewidth=1 + 4 * w, zorder=2)
for i in range(n):
    colour = "C3" if i in paper.poses.disconnected else ("k" if i == paper.tree.root else "C0")
    ax_g.scatter(*pos[i, :2], s=120, color=colour, zorder=3)
    ax_g.arrow(*pos[i, :2], *(0.5 * look[i, :2]), width=0.02, color=colour, zorder=3)
    ax_g.annotate(f" {i}", pos[i, :2], fontsize=11)
ax_g.set_aspect("equal"); ax_g.set_xlim(-3, 3); ax_g.set_ylim(-2.5, 2.5)
ax_g.set_title("dependency graph (grey), spanning tree (blue), root (black), disconnected (red)",
               fontsize=8)
fig.tight_layout()
plt.show()
"""),
        code(r"""
lines = ["| method | robot | location error (mm) | orientation error (deg) |", "|---|---|---|---|"]
for name, res in team.items():
    for i, T in sorted(res.poses.poses.items()):
        if i != res.tree.root:
            e = pose_errors(T, truth[i])
            lines.append(f"| {name} | {i} | {e[0]:.1f} | {e[1]:.3f} |")
    for i in res.poses.disconnected:
        lines.append(f"| {name} | {i} | disconnected | disconnected |")
display(Markdown("\n".join(lines)))
assert paper.poses.disconnected == (4,)
"""),
        md(r"""
## 7. The PyBullet data sets: `probrob compare cooperative`

The same scheme on rendered worlds: five data sets (`worlds/coop_*.toml`) modelled on the
paper's five indoor data sets, with different rooms, team sizes and sensing ranges (a small
room at 1-3 m up to a hall seen at 3-6 m, where the Kinect's noise is largest). PyBullet
renders each robot's colour and depth image; the scenario adds the Kinect's axial noise, its
disparity quantisation (7 cm steps at 5 m) and dropouts. Each method
(`CooperativeLocalizer` around `localize_team`) sees only the images and the intrinsics; the
truth goes to the metrics. `paper_table` lays the results document out as the paper's
table, with the paper's real-world rows below ours.

On the command line: `probrob compare cooperative --runs 3 --seed 0` (all five data sets;
`--world coop_room,coop_far` for some). The fast run here uses the small room only, with
its first three robots (one of which shares no view with the others).
"""),
        code(r"""
from probrob.experiments import compare, summary_line
from probrob.experiments.cooperative import paper_table
from probrob.viz.cooperative import error_bars, team_poses

doc = compare("cooperative", runs=1, seed=SEED, world="coop_room" if FAST else None, fast=FAST)
print(summary_line(doc))
display(Markdown(paper_table(doc)))
"""),
        code(r"""
display(error_bars(doc))
display(team_poses(doc))
"""),
        md(r"""
## 8. Where to go next

* Write the two kernels yourself: `probrob exercise start projective_association mywork/`
  and `probrob exercise start point_to_plane_step mywork/`; `probrob exercise check ...`
  grades them. Each plugs into the ICP: `BidirectionalICP(associate=your_function)` and
  `BidirectionalICP(gauss_newton_update=your_function)` -- rerun section 4 with yours.
* Make the sensor worse: `add_depth_noise(depth, rng, scale=3.0)` or more holes, and watch
  where point-to-point and forward-only ICP fall behind.
* Move robot 4 (`TEAM_CAMERAS`) so that it sees the boxes, and it joins the tree.
* Timing: `probrob bench cooperative` aligns a 320 x 240 pair against the 20 Hz target and
  times the projective association against a KD-tree.
"""),
    ]


if __name__ == "__main__":
    build(cooperative_icp_cells(), HERE / "06_cooperative_icp.ipynb")


def eye_in_hand_arm_cells():
    """Cells of notebooks/04_eye_in_hand_arm.ipynb (issue 5: Eye-In-Hand Pose Estimation of Industrial Robots)."""
    return [
        md(r"""
# Lecture 4: eye-in-hand pose estimation of an industrial arm

An ABB IRB 120 carries an RGB-D camera on its flange. Can the camera alone tell the arm's
joint angles? *Eye-In-Hand Pose Estimation of Industrial Robots* (seed paper 002) answers
with a pipeline of four steps, which this notebook runs one by one in the PyBullet cell:

1. a **ChArUco board** on the base plate anchors the first camera pose;
2. **RGB-D SLAM** tracks the camera from then on (ORB features, a map of keyframes);
3. the known **camera-to-flange** transform gives the flange pose;
4. a **Levenberg-Marquardt inverse kinematics** (eqs. 1-2) turns the flange pose into joints.

The encoders are the ground truth. The equations and the full results (Table I beside the
paper's real robot, and the calibration-error bias analysis) are in the docs chapter
`docs/arm.md`. Everything below uses probrob's public API (`probrob.arm`,
`probrob.sim.arm`). Set `PROBROB_FAST=1` for a short run (the test suite does).
"""),
        code(r"""
import os

import matplotlib.pyplot as plt
import numpy as np
from IPython.display import Markdown, display

from probrob.arm.charuco import estimate_board_pose
from probrob.arm.dh import IRB120, forward_kinematics, link_frames
from probrob.arm.evaluation import evaluate_scenario
from probrob.arm.ik import MatrixErrorLM
from probrob.arm.jacobian import geometric_jacobian, numerical_jacobian
from probrob.arm.kernels import lm_step, matrix_error, matrix_error_jacobian
from probrob.arm.slam.pipeline import VisualJointEstimator
from probrob.arm.trajectories import Trajectory
from probrob.core.se3 import invert
from probrob.sim.arm import ArmCellScenario

FAST = os.environ.get("PROBROB_FAST", "0") == "1"
SEED = 0
STRIDE = 6                          # every 6th sample of the 30 Hz motion: 5 frames per second
N_STEPS = 12 if FAST else 80        # frames after the first (the whole Move_lin is 330)
print(f"FAST={FAST}: {N_STEPS} steps of Move_lin at stride {STRIDE}")
"""),
        md(r"""
## 1. The cell and the flange camera

`ArmCellScenario` loads `worlds/arm_cell.toml`: the IRB 120, a 7 x 5 ChArUco board on the
base plate, crates and textured walls, and a Kinect-like camera on the flange (320 x 240,
pixel and depth noise). The scenario gives the estimator only calibrations -- the board's
pose in the base frame `T_base_board`, the camera on the flange `T_flange_camera`, the
intrinsics `K` and the DH table -- never the truth, which goes to `info`.

The first step of the pipeline: find the board in the image and solve for its pose
(`estimate_board_pose`: OpenCV's ChArUco detector, then PnP). Composed with the board's known
pose, it gives the camera pose: $T_{bc} = T_{bB}\, T_{cB}^{-1}$.
"""),
        code(r"""
scenario = ArmCellScenario("arm_cell", "move_lin", n_steps=N_STEPS, stride=STRIDE)
frame, info = scenario.reset(seed=SEED)
print(scenario, "\nK =\n", scenario.K)

board_pose = estimate_board_pose(frame.rgb[..., ::-1], scenario.board, scenario.K)  # OpenCV wants BGR
assert board_pose is not None, "the head-down camera must see the board"
T_base_camera = scenario.T_base_board @ invert(board_pose.T_camera_board)
T_true = info["T_base_camera"]
anchor_mm = 1e3 * np.linalg.norm(T_base_camera[:3, 3] - T_true[:3, 3])
print(f"{board_pose.n_corners} corners, reprojection RMS {board_pose.reprojection_rms_px:.3f} px; "
      f"anchor position error {anchor_mm:.2f} mm")

# the detected corners, reprojected with the estimated board pose
P = scenario.board.corner_points()[board_pose.corner_ids]
Pc = P @ board_pose.T_camera_board[:3, :3].T + board_pose.T_camera_board[:3, 3]
uv = Pc @ scenario.K.T
uv = uv[:, :2] / uv[:, 2:]
fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(11, 4))
ax0.imshow(frame.rgb)
ax0.plot(uv[:, 0], uv[:, 1], "r+", ms=8, label="ChArUco corners (reprojected)")
ax0.set_title("flange camera, colour"); ax0.legend(loc="lower right", fontsize=8)
im = ax1.imshow(frame.depth, cmap="viridis")
ax1.set_title("flange camera, depth (m)"); fig.colorbar(im, ax=ax1)
for ax in (ax0, ax1):
    ax.set_xticks([]); ax.set_yticks([])
plt.show()
assert anchor_mm < 10.0
"""),
        md(r"""
## 2. Forward kinematics and the geometric Jacobian

The IRB 120 in standard DH parameters: $T_{0n}(q) = A_1(q_1) \cdots A_6(q_6)$ with
$A_i = R_z(\theta_i) T_z(d_i) T_x(a_i) R_x(\alpha_i)$. `link_frames` returns all seven frames
$T_{00} = I, T_{01}, \dots, T_{06}$; the flange is the last. The geometric Jacobian has
one column per joint, $J_i = [z_{i-1} \times (p_6 - p_{i-1});\ z_{i-1}]$: how fast the flange
moves and turns per unit rate of joint $i$. We check it against central differences and see
it lose rank at the wrist singularity ($q_5 = 0$: joints 4 and 6 turn about one axis).
"""),
        code(r"""
q = info["truth"]
frames = link_frames(IRB120, q)
J = geometric_jacobian(IRB120, q)
print("flange position (m):", np.round(forward_kinematics(IRB120, q)[:3, 3], 4),
      " simulator:", np.round(info["T_base_flange"][:3, 3], 4))
print("max |J - central differences| =", np.abs(J - numerical_jacobian(IRB120, q)).max())
q_sing = q.copy(); q_sing[4] = 0.0
print("singular values at q:      ", np.round(np.linalg.svd(J, compute_uv=False), 4))
print("singular values at q5 = 0: ", np.round(np.linalg.svd(geometric_jacobian(IRB120, q_sing),
                                                          compute_uv=False), 4))

fig, ax = plt.subplots(figsize=(5, 4))
p = frames[:, :3, 3]
ax.plot(p[:, 0], p[:, 2], "o-", lw=3, color="tab:orange", label="DH frame origins")
ax.plot(*T_true[[0, 2], 3], "ks", label="camera")
ax.set_xlabel("x (m)"); ax.set_ylabel("z (m)"); ax.set_aspect("equal"); ax.legend()
ax.set_title("the IRB 120 head-down (side view)")
plt.show()
"""),
        md(r"""
## 3. LM inverse kinematics on one target

Given a desired flange pose $T_D$ and the current joints $q_C$, the paper's error vector is
$\Delta_e = \operatorname{vec}(T_D^{-1} T_C(q_C) - I)$ (12 entries, eq. 2), its Jacobian $J$
comes from the geometric Jacobian (`matrix_error_jacobian`), and the LM step (eq. 1) is

$$\Delta_q = (J^\top J + \lambda I)^{-1} J^\top \Delta_e, \qquad q_C \leftarrow q_C - \Delta_q .$$

Below: a few steps by hand from a start 0.1 rad off in every joint, then the library's
solver `MatrixErrorLM` (adaptive $\lambda$, joint limits, restarts) on the same target.
"""),
        code(r"""
rng = np.random.default_rng(SEED)
T_D = info["T_base_flange"]                 # the target: the true flange pose
q_C = q + rng.normal(0.0, 0.1, 6)
norms = []
for _ in range(6):
    T_C = forward_kinematics(IRB120, q_C)
    e = matrix_error(T_D, T_C)
    norms.append(np.linalg.norm(e))
    J_e = matrix_error_jacobian(T_D, T_C, geometric_jacobian(IRB120, q_C))
    q_C = q_C - lm_step(J_e, e, 1e-3)
print("|Delta_e| per step:", " ".join(f"{v:.1e}" for v in norms))
result = MatrixErrorLM(IRB120).solve(T_D, q + rng.normal(0.0, 0.1, 6))
print(result.reason.value, f"after {result.iterations} iterations;",
      f"joint error {1e3 * np.abs(result.q - q).max():.2e} mrad")
assert result.success and norms[-1] < 1e-6
"""),
        md(r"""
## 4. SLAM against frame-to-frame VO on a short Move_lin

`VisualJointEstimator` is the whole pipeline behind probrob's `Estimator` interface:
`tracker="slam"` (`RGBDSlam`: a map of keyframes, tracking against it, local bundle
adjustment) or `tracker="vo"` (`FrameToFrameVO`: each frame against the previous one only,
so its errors add up). Both start from the board. We run both on the first frames of
Move_lin (the flange moves along its x axis at 10 mm/s) and compare the camera positions
with the truth.
"""),
        code(r"""
def run(tracker):
    est = VisualJointEstimator(scenario.board, scenario.T_base_board, scenario.T_flange_camera,
                               scenario.dh, tracker=tracker)
    frame, info = scenario.reset(seed=SEED)
    est.reset()
    est.update(frame)
    cams, truth, joints = [est.last_track_.T_world_camera], [info["T_base_camera"]], [est.estimate().state]
    for _ in range(scenario.n_steps):
        dt, frame, info = scenario.step()
        est.step(dt, frame)
        cams.append(est.last_track_.T_world_camera)
        truth.append(info["T_base_camera"])
        joints.append(est.estimate().state)
    return np.array(cams), np.array(truth), np.array(joints)


runs = {tracker: run(tracker) for tracker in ("slam", "vo")}
t = np.arange(scenario.n_steps + 1) * scenario.dt
fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(11, 3.8))
cams, truth, _ = runs["slam"]
ax0.plot(truth[:, 0, 3], truth[:, 1, 3], "k-", lw=3, alpha=0.4, label="truth")
for tracker, (cams, truth, _) in runs.items():
    ax0.plot(cams[:, 0, 3], cams[:, 1, 3], ".-", label=tracker)
    ax1.plot(t, 1e3 * np.linalg.norm(cams[:, :3, 3] - truth[:, :3, 3], axis=1), label=tracker)
ax0.set_xlabel("x (m)"); ax0.set_ylabel("y (m)"); ax0.set_title("camera position, top view")
ax0.legend(); ax0.axis("equal")
ax1.set_xlabel("t (s)"); ax1.set_ylabel("camera position error (mm)"); ax1.legend()
plt.show()
"""),
        md(r"""
## 5. Table I's columns for this run

`evaluate_scenario` computes the paper's Table I column for one run: the RMS error of each
joint and over the joints (eq. 3), of the flange position per axis and combined (TR), and of
the orientation (angles between the estimated and true flange axes), plus the split of each
RMS error into bias and standard deviation (eqs. 5-6) and the crosstalk between the active
translation and the orientation (mrad per m). The flange poses are the forward kinematics of
the estimated joints. The paper's real-robot Move_lin column is beside ours. These few
frames are only a taste: `probrob compare arm` runs the whole motion (docs/arm.md has the
numbers).
"""),
        code(r"""
tr = scenario.trajectory
i = np.arange(scenario.n_steps + 1) * scenario.stride        # the samples the episode rendered
episode = Trajectory(tr.name, tr.t[i], tr.q[i], tr.T_flange[i], tr.segment[i], tr.active[i])
reports = {tracker: evaluate_scenario(episode, joints, forward_kinematics(IRB120, joints))
           for tracker, (_, _, joints) in runs.items()}

PAPER_MOVE_LIN = [7.27, 13.78, 21.34, 3.41, 20.11, 7.00, 13.90, 2.60, 2.23, 2.90, 2.59,
                  11.88, 1.23, 12.60]
ROWS = [f"Joint_{j} (mrad)" for j in range(1, 7)] + ["Joints (mrad)", "X (mm)", "Y (mm)",
        "Z (mm)", "TR (mm)", "Phi (mrad)", "Psi (mrad)", "Theta (mrad)"]
columns = {tracker: r.metrics.column() for tracker, r in reports.items()}
lines = ["| | slam_ik | vo_ik | paper, Move_lin (whole motion) |", "|---|---:|---:|---:|"]
for k, row in enumerate(ROWS):
    lines.append(f"| {row} | {columns['slam'][k]:.2f} | {columns['vo'][k]:.2f} | {PAPER_MOVE_LIN[k]:.2f} |")
split = {tracker: f"{np.mean(np.abs(r.joints_split.bias)):.2f} / {np.mean(r.joints_split.std):.2f}"
         for tracker, r in reports.items()}
lines.append(f"| joint bias / std (mrad, mean over joints) | {split['slam']} | {split['vo']} | 16 / 13.6 (all moves) |")
display(Markdown("\n".join(lines)))
print({tracker: None if r.crosstalk is None else round(r.crosstalk, 1) for tracker, r in reports.items()},
      "crosstalk (mrad/m)")
assert reports["slam"].metrics.joints_mrad < 20.0, "SLAM + IK should stay well under the paper's 23 mrad here"
"""),
        md(r"""
## 6. Where to go next

* Write the kernels yourself: `probrob exercise start lm_step mywork/` (eq. 1),
  `probrob exercise start error_split mywork/` (eqs. 3-6) and
  `probrob exercise start geometric_jacobian mywork/`; `probrob exercise check <id> mywork/`
  grades them. Rerun section 3 with your `lm_step`.
* Break a calibration: pass `offset_pose(scenario.T_flange_camera, (0, 0.002, 0.001, 0.004, 0, 0))`
  (`probrob.arm.frames.offset_pose`) to `VisualJointEstimator` and watch the error move into
  the bias; `probrob compare arm -e slam_ik,slam_ik_board_offset,slam_ik_handeye_offset`
  does it for the whole motion.
* The other motions: `ArmCellScenario("arm_cell", "move_rot")`, `"move_j"`, `"move_rnd"`,
  and `probrob compare arm_move_rot` etc.
* Timing: `probrob bench arm` (SLAM at 640 x 480, IK against PyBullet's).
"""),
    ]


if __name__ == "__main__":
    build(eye_in_hand_arm_cells(), HERE / "04_eye_in_hand_arm.ipynb")
