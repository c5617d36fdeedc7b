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
# # Lecture 1: global localization in a corridor
#
# A robot drives back and forth along a 25 m corridor with six doors. It knows the map, it
# reads its odometry, and a side camera tells it whether it is in front of a door. It does
# **not** know where it started. We run three filters on the same data, side by side:
#
# * the **grid** (histogram) Bayes filter, `probrob.corridor.GridBayesFilter`;
# * the **particle** filter (Monte Carlo localization), `probrob.corridor.ParticleFilter`;
# * the **Kalman** filter, `probrob.corridor.KalmanFilter` (filterpy's, wrapped).
#
# The equations are in the docs (`docs/corridor.md`), the symbols in `docs/notation.md`.
# Everything below uses probrob's public API; no filter is written in this notebook.
#
# Set `PROBROB_FAST=1` in the environment for a short run (the test suite does).

# %%
import os

import matplotlib.pyplot as plt
import numpy as np
from IPython.display import Markdown, display

FAST = os.environ.get("PROBROB_FAST", "0") == "1"
PROFILE = "fast" if FAST else "full"   # the comparisons' size (`probrob list` shows each's)
SEED = 3
N_STEPS = 40 if FAST else 120        # steps of the synthetic episode
RUNS = 2 if FAST else 20             # PyBullet episodes in the comparison
JOBS = 1 if FAST else 2
print(f"FAST={FAST}: {N_STEPS} synthetic steps, {RUNS} PyBullet runs")

# %% [markdown]
# ## 1. The world and the map
#
# The world is the TOML file `worlds/corridor.toml`. The scenario reads it and builds the
# PyBullet world; it also carries the *public* models a filter may use: the map
# (`corridor_map`), the odometry noise (`odometry_noise`) and the detector's statistics
# (`detector_model`). The true position is only ever in `info["truth"]`.

# %%
from probrob.viz.notebook import have_sim

SIM = have_sim()   # PyBullet installed (probrob[sim])? Without it: the shipped recording
if SIM:
    from probrob.sim.corridor import CorridorScenario

    scenario = CorridorScenario("corridor", keep_images=True)
else:
    from probrob.recordings import Recording, shipped

    scenario = Recording(shipped("corridor")).scenario(0)    # its public models, recorded
    print("PyBullet is not installed: the models come from the recording shipped with probrob")
corridor_map = scenario.corridor_map
odometry_noise = scenario.odometry_noise
detector_model = scenario.detector_model
print(scenario)
print(corridor_map)
print(odometry_noise)
print(detector_model)

# %%
from probrob.viz import shade_doors

fig, ax = plt.subplots(figsize=(10, 1.6))
shade_doors(ax, corridor_map.door_centers, corridor_map.door_width)   # the map as the robot knows it
ax.set_xlim(0, corridor_map.length)
ax.set_yticks([])
ax.set_xlabel("x along the corridor (m)")
for i, c in enumerate(corridor_map.door_centers):
    ax.text(c, 0.5, f"door {i}", ha="center", va="center", fontsize=8)
ax.set_title("the map: door centres and width")
plt.show()

# %% [markdown]
# ## 2. What the camera sees, and what the detector makes of it
#
# `reset(seed)` places the robot at a random start and renders the side camera's image; the
# door detector (`scenario.detector`, a `probrob.corridor.detector.DoorDetector`) turns it into
# a `DoorObservation`: is a door on the optical axis (the image's centre column), and where is
# its centre relative to the axis, if the whole door is in view. We step until we have one
# image with a door and one without.

# %%
if SIM:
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
else:
    print("PyBullet is not installed: no camera images to show (the recording holds the detector's output)")

# %% [markdown]
# ## 3. A synthetic episode first
#
# Rendering costs time, so we start with an episode drawn from the filters' *own* models
# (`probrob.corridor.synthetic.simulate_episode`): the same odometry noise and the same
# detector statistics the filters assume. A filter that is right must localize here.

# %%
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

# %% [markdown]
# Every filter is driven the same way (the `Estimator` contract): `reset` with the default,
# uniform prior (global localization), `update` with the first observation, then
# `step(control, observation)` once per step. We keep the estimates and a compact picture of
# each belief (`probrob.experiments.snapshot`) at a few steps.

# %%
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

# %%
from probrob.viz import draw_snapshot

colors = {"grid": "C0", "particle": "C1", "kalman": "C2"}
xlim = (0.0, corridor_map.length)
fig, axes = plt.subplots(len(SNAP_STEPS), 1, figsize=(10, 1.9 * len(SNAP_STEPS)), sharex=True)
for ax, t in zip(axes, SNAP_STEPS):
    shade_doors(ax, corridor_map.door_centers, corridor_map.door_width)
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

# %%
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

# %% [markdown]
# ### Why the Kalman filter fails here
#
# The grid and the particle filter hold several bumps at once, one per door that fits what
# the robot has seen, and the stretches of wall ("no door here") remove the wrong ones. The
# Kalman filter has a single Gaussian: at the first door it must commit to one door (the one
# nearest its estimate, which starts in the middle of the corridor), and once its variance is
# small the validation gate rejects the right association. It often ends **confidently
# wrong**: small reported spread, large error. Compare its two panels above.
#
# Given the start, the same filter tracks well: a unimodal belief is fine for *tracking*, not
# for *global localization*. (Using the true start is a demonstration of tracking, not
# something a filter may do in a comparison.)

# %%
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

# %% [markdown]
# ## 4. The PyBullet corridor: the comparison
#
# Now the real thing: every episode is rendered by PyBullet, and the filters get the door
# detector's output on those images and the noisy odometry. `probrob.experiments.compare`
# records each episode once and feeds the same recorded data to every filter; it returns the
# results document (a JSON-able dict), from which the table and the figures are drawn. On the
# command line the same is `probrob compare corridor --runs 20 --seed 3`.

# %%
from probrob.experiments import metrics_table, summary_line
from probrob.viz.notebook import compare_or_replay

doc = compare_or_replay("corridor", runs=RUNS, seed=SEED, jobs=JOBS, profile=PROFILE)
print(summary_line(doc))
display(Markdown(metrics_table(doc)))

# %%
from probrob.viz import belief_snapshots, error_over_time

display(error_over_time(doc))
display(belief_snapshots(doc, n_panels=4))

# %% [markdown]
# ## 4a. The filters on recorded episodes
#
# `probrob record` writes the episodes of a comparison to files (the observations as the
# filters receive them, the controls, the public models; the ground truth in a file of its
# own), in a documented layout of JSON and `.npz` that any tool can read (`docs/your_own_data.md`).
# `compare_recorded` (on the command line `probrob compare corridor --episodes DIR`) runs
# the filters on those files without the simulator, and scores them exactly as the live
# run: at the same seed the metrics are the live ones, bit for bit. Without PyBullet the
# recording that ships with probrob (the notebooks' fast-mode episodes) is used.

# %%
import tempfile
from pathlib import Path

from probrob.experiments import metrics_equal
from probrob.recordings import Recording, compare_recorded, record, shipped

if SIM:
    rec_dir = Path(tempfile.mkdtemp(prefix="probrob_corridor_")) / "recording"
    record("corridor", rec_dir, runs=RUNS, seed=SEED, profile=PROFILE, jobs=JOBS)
else:
    rec_dir = shipped("corridor")
recording = Recording(rec_dir)
first = sorted(rec_dir.glob("episode_*"))[0]
print(f"{len(recording)} recorded episodes; {first.name}: " + ", ".join(p.name for p in sorted(first.iterdir()))
      + " (truth.* only for the metrics)")
replayed = compare_recorded("corridor", rec_dir)
display(Markdown(metrics_table(replayed)))
same = metrics_equal(replayed, doc)
print("the same metrics as the comparison above:", same)
assert same or (replayed["runs"], replayed["seed"]) != (doc["runs"], doc["seed"])

# %% [markdown]
# ## 4b. Interactive: the report's viewers, and a short episode to rerun
#
# `probrob compare corridor` also writes `report.html` (one offline page: the sortable table,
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

from probrob.corridor import ParticleFilter


def short_corridor(n_particles: int, bandwidth_m: float, seed: int) -> dict:
    """One fast corridor episode: the grid filter and a particle filter of your size and kernel."""
    def my_particle(scenario):          # the factory's name is the estimator's name
        return ParticleFilter(scenario.corridor_map, scenario.odometry_noise, scenario.detector_model,
                              n_particles=n_particles, bandwidth_m=bandwidth_m)

    return compare("corridor", estimators=["grid", my_particle], runs=1, seed=seed, profile="fast")


panel = rerun_panel(
    short_corridor,
    n_particles=widgets.IntSlider(value=300 if FAST else 3000, min=50, max=5000, step=50, description="particles"),
    bandwidth_m=widgets.FloatSlider(value=0.02, min=0.0, max=0.3, step=0.01, description="kernel (m)"),
    seed=widgets.IntSlider(value=SEED, min=0, max=20, description="seed"))
display(panel)
if SIM:   # the panel renders new episodes: PyBullet
    short = panel.rerun()
    assert set(short["estimators"]) == {"grid", "my_particle"}
else:
    print("the panel reruns rendered episodes: it needs PyBullet (pip install 'probrob[sim]')")

# %% [markdown]
# ## 5. Where to go next
#
# * Change the world: copy `worlds/corridor.toml`, move a door or make the detector worse
#   (`[corridor.detector_model]`), and run
#   `probrob compare corridor --world my_corridor.toml`.
# * Write the kernels yourself: `probrob exercise start bayes_update mywork/` (the grid
#   filter's update) and `probrob exercise start low_variance_resampling mywork/` (the
#   particle filter's resampler); `probrob exercise check ...` grades them. A resampler you
#   write plugs into `ParticleFilter(..., resampler=your_function)`.
