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
# # Lecture 6: cooperative pose estimation of robots with RGB-D cameras
#
# Several robots stand in a room, each with a depth camera (a Kinect: colour and depth, noise
# growing with range). They share no map and no GPS. Where their views overlap, two robots can
# find their **relative pose** by aligning their depth images; chained over the team, that
# gives every robot's pose in the frame of one reference robot. This is the scheme of
# X. Wang, Y. A. Şekercioğlu and T. Drummond, *Vision-Based Cooperative Pose Estimation for
# Localization in Multi-Robot Systems Equipped with RGB-D Cameras* (Robotics 4(1), 2015):
#
# 1. a first guess of each pair's relative pose from colour features (ORB) back-projected with
#    depth and a 3-D/3-D RANSAC;
# 2. the **overlap ratio** of each pair as the weight of an edge of the robot dependency graph,
#    and a maximum-weight spanning tree rooted at the reference robot;
# 3. the refinement of every tree edge by **bidirectionally weighted point-to-plane ICP** with
#    projective data association ("project and walk") -- the paper's Algorithm 1;
# 4. global poses composed along the tree.
#
# The equations are in the docs chapter (`docs/cooperative.md`); everything below uses
# probrob's public API (`probrob.cooperative`). Sections 1-6 use views ray-cast by
# `probrob.cooperative.synthetic` (a room of boxes with Kinect-like depth noise), so the truth
# is known exactly; section 7 runs the comparison on the PyBullet data sets. Set
# `PROBROB_FAST=1` for a short run (the test suite does).

# %%
import os

import matplotlib.pyplot as plt
import numpy as np
from IPython.display import Markdown, display

from probrob.core.se3 import exp_se3, invert
from probrob.experiments.cooperative import relative_pose_errors
from probrob.geometry.frames import offset_at_magnitude

FAST = os.environ.get("PROBROB_FAST", "0") == "1"
PROFILE = "fast" if FAST else "full"   # the comparisons' size (`probrob list` shows each's)
SEED = 4
WIDTH, HEIGHT = 320, 240             # Kinect-like depth at half resolution (ORB needs it)
N_TRIALS = 3 if FAST else 12         # random starts per method and magnitude in section 5
print(f"FAST={FAST}: {N_TRIALS} starts per method and magnitude")

# %% [markdown]
# ## 1. The room and the robots' views
#
# `default_room()` is a 6 m x 5 m x 3 m room with three boxes; `TEAM_CAMERAS` places five
# robots' cameras in it: robots 0-3 look at the boxes from different places, robot 4 looks at
# the opposite wall and shares nothing with the others. `render` ray-casts a colour and a
# depth image (z along the optical axis, OpenCV axes); `add_depth_noise` adds the Kinect's
# axial noise sigma_z(z) = 1.2 mm + 1.9 mm (z - 0.4 m)^2 per metre squared and `punch_holes`
# removes 2 % of the pixels, as a real sensor does.

# %%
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

# %% [markdown]
# ## 2. From depth to points and normals
#
# Every pixel (u, v) with depth Z back-projects to the point
# x = ((u - c_x) Z / f_x, (v - c_y) Z / f_y, Z). The normal of the surface there is the cross
# product of the differences to the neighbouring pixels,
# n ~ (V(u+s, v) - V(u-s, v)) x (V(u, v+s) - V(u, v-s)), turned towards the camera; it is
# invalid at holes and across depth jumps (occluding edges). `DepthFrame.from_depth` does both,
# after an edge-preserving bilateral filter on 1/Z (exact on planes). The raw kernel
# `depth_to_points` masks the holes: NaN and 0 never become points.

# %%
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

# %% [markdown]
# ## 3. Data association: project and walk
#
# ICP needs, for every sample point of robot a, the point of robot b's surface it corresponds
# to. Moved into b's frame by the current estimate of M_ab, the point is **projected** into b's
# image (u = f_x x / z + c_x, v = f_y y / z + c_y); from that pixel the association **walks**
# to the pixel of the 3x3 neighbourhood whose vertex is nearest in 3-D, until the centre is the
# nearest. Matches farther than `max_distance`, or whose normals differ by more than
# `max_normal_angle_deg`, are rejected. No search structure is built: the image is the index.
#
# Below, a start pose off by a few centimetres and degrees: the red dots are where the samples
# project, the lines lead to the pixel the walk ends on. The KD-tree search (the textbook
# nearest neighbour over all of b's points) is the baseline. At the true pose the walk finds
# the KD-tree's point for almost every sample; at the wrong start pose less often, because the
# walk stays near the projection (on the surface the ray hits) where the KD-tree jumps to any
# point that happens to be nearer in 3-D. ICP redoes the association every iteration, so both
# work; the walk costs a fraction of the search (`probrob bench cooperative` times both).
#
# This kernel is the exercise `projective_association`
# (`probrob exercise start projective_association mywork/`).

# %%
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

# %% [markdown]
# ## 4. One ICP run: the point-to-plane Gauss-Newton update
#
# With the correspondences (p_i on a, q_i on b, the normal n_i of the plane they should share,
# a weight w_i), each iteration minimises E = sum_i w_i (n_i . (M q_i - p_i))^2 by one
# Gauss-Newton step over a small motion alpha in R^6 (translations and rotations, the six
# generators of SE(3)): J_i = [n_i, x_i x n_i], alpha = -(J'WJ)^-1 J'W r,
# M <- exp(sum_k alpha_k G_k) M. `BidirectionalICP` samples points on **both** images and
# matches them in both directions (a in b and b in a), with the same weight function on both
# sets: far, noisy points count less (Kinect noise grows with range).
#
# The update is a pluggable kernel (`gauss_newton_update=`, the exercise
# `point_to_plane_step`); here we pass the library's kernel wrapped so that it records the pose
# after every step, to plot the error per iteration.

# %%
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
history = [relative_pose_errors(M, M_true) for M in [M_start] + steps]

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

# %% [markdown]
# ## 5. The four methods side by side on one pair
#
# The initial pose comes from the colour images: ORB features matched between the two views,
# lifted to 3-D with the depth, and a RANSAC fit of a rigid transform
# (`initial_relative_pose`). Then three refinements, all with the same sampling, association
# and stopping rules (`ProjectiveICP`):
#
# * `BidirectionalICP` -- the paper's: both directions, bidirectional weights, point-to-plane;
# * `ForwardICP` -- samples on a only, matched in b;
# * `PointToPointICP` -- forward, with a Kabsch fit of sum w |p - M q|^2 instead of the plane
#   distance (it slides slowly along planes);
# * and "RANSAC only": no refinement.

# %%
from probrob.cooperative import ForwardICP, PointToPointICP, initial_relative_pose

ransac = initial_relative_pose(views[0].rgb, frame_a, views[1].rgb, frame_b, rng=SEED)
print(ransac)
METHODS = {"BidirectionalICP": BidirectionalICP, "ForwardICP": ForwardICP,
           "PointToPointICP": PointToPointICP}
lines = ["| method | location error (mm) | orientation error (deg) | iterations | stopped because |",
         "|---|---|---|---|---|"]
e = relative_pose_errors(ransac.T, M_true)
lines.append(f"| RANSAC only | {e[0]:.1f} | {e[1]:.2f} | - | {ransac.reason} |")
for name, method in METHODS.items():
    r = method().align(frame_a, frame_b, ransac.T, rng=SEED)
    e = relative_pose_errors(r.T, M_true)
    lines.append(f"| {name} | {e[0]:.1f} | {e[1]:.2f} | {r.iterations} | {r.reason.value} |")
display(Markdown("\n".join(lines)))

# %% [markdown]
# A start from RANSAC is already close. How far off may the start be? Below, every method
# starts from the same random perturbations of the true pose (a translation of the given
# length in a random direction and a rotation of the given angle about a random axis); a run
# succeeds when it ends within 5 mm and 0.2 degrees. A run that diverges, finds too few
# correspondences or stops at a pose that contradicts the views (points of one view lying in
# the other camera's free space) returns **no pose** rather than a made-up one.

# %%
MAGNITUDES = [(0.03, 2.0), (0.08, 5.0), (0.15, 10.0)]
basin_rng = np.random.default_rng(SEED)
success = {name: [] for name in METHODS}
for t_m, r_deg in MAGNITUDES:
    starts = [offset_at_magnitude(M_true, t_m, np.deg2rad(r_deg), basin_rng) for _ in range(N_TRIALS)]
    for name, method in METHODS.items():
        errs = [relative_pose_errors(method().align(frame_a, frame_b, T0, rng=k).T, M_true)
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

# %% [markdown]
# Point-to-point ICP rarely reaches 5 mm within its 30 iterations: on the floor and the walls
# its correspondences pull along the plane as much as across it, so each step moves only a
# fraction of the way. The plane distance of the other two lets the points slide freely along
# the surface, and Gauss-Newton converges in a handful of steps. Forward-only and
# bidirectional ICP tie from small starts; from the largest ones, in our runs, matching in
# both directions converged more often and ended closer (the docs chapter has the numbers).

# %% [markdown]
# ## 6. The team: dependency graph, spanning tree and a disconnected robot
#
# `localize_team` runs the whole scheme for the five robots: initial poses for every pair,
# overlap ratios at those poses, the maximum-weight spanning tree rooted at robot 0, the ICP
# refinement of each tree edge (an edge whose refinement fails is dropped and the tree
# rebuilt) and the global poses composed along the tree. Robot 4 sees nothing the others see:
# no pair with it passes RANSAC, it has no edge, and it is reported **disconnected** -- asking
# for its pose raises an error instead of inventing one.

# %%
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

# %%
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

# %%
lines = ["| method | robot | location error (mm) | orientation error (deg) |", "|---|---|---|---|"]
for name, res in team.items():
    for i, T in sorted(res.poses.poses.items()):
        if i != res.tree.root:
            e = relative_pose_errors(T, truth[i])
            lines.append(f"| {name} | {i} | {e[0]:.1f} | {e[1]:.3f} |")
    for i in res.poses.disconnected:
        lines.append(f"| {name} | {i} | disconnected | disconnected |")
display(Markdown("\n".join(lines)))
assert paper.poses.disconnected == (4,)

# %% [markdown]
# ## 7. The PyBullet data sets: `probrob compare cooperative`
#
# The same scheme on rendered worlds: five data sets (`worlds/coop_*.toml`) modelled on the
# paper's five indoor data sets, with different rooms, team sizes and sensing ranges (a small
# room at 1-3 m up to a hall seen at 3-6 m, where the Kinect's noise is largest). PyBullet
# renders each robot's colour and depth image; the scenario adds the Kinect's axial noise, its
# disparity quantisation (7 cm steps at 5 m) and dropouts. Each method
# (`CooperativeLocalizer` around `localize_team`) sees only the images and the intrinsics; the
# truth goes to the metrics. `paper_table` lays the results document out as the paper's
# table, with the paper's real-world rows below ours.
#
# On the command line: `probrob compare cooperative --runs 3 --seed 0` (all five data sets;
# `--option datasets=coop_room,coop_far` for some). The fast run here uses the small room only, with
# its first three robots (one of which shares no view with the others).

# %%
from probrob.experiments import summary_line
from probrob.experiments.cooperative import paper_table
from probrob.viz.notebook import compare_or_replay
from probrob.viz.cooperative import error_bars, team_poses

datasets = ("coop_room",) if FAST else ("coop_room", "coop_lab", "coop_corridor", "coop_clutter", "coop_far")
doc = compare_or_replay("cooperative", runs=1, seed=SEED, options={"datasets": datasets}, profile=PROFILE)
print(summary_line(doc))
display(Markdown(paper_table(doc)))

# %%
display(error_bars(doc))
display(team_poses(doc))

# %% [markdown]
# ## 7b. Interactive: the report's viewers, and a short episode to rerun
#
# `probrob compare cooperative` also writes `report.html` (one offline page: the sortable table,
# the errors and spreads over time, the belief with a step slider and a play button, the
# world in 3-D); `probrob report results.json` rebuilds it from the results document.
# `show_report` shows the same figures here (zoom, hover, click the legend to toggle an
# estimator). The panel below reruns a short episode with the values you pick.

# %%
from probrob.report.notebook import rerun_panel, show_report

show_report(doc, ["belief"]);

# %%
import ipywidgets as widgets

from probrob.experiments import compare
from probrob.viz.notebook import have_sim


def short_team(dataset: str, seed: int) -> dict:
    """The fast cooperative comparison on one data set (its first snapshot, three robots)."""
    return compare("cooperative", runs=1, seed=seed, profile="fast", options={"datasets": (dataset,)})


panel = rerun_panel(
    short_team,
    dataset=widgets.Dropdown(options=["coop_room", "coop_lab", "coop_corridor", "coop_clutter", "coop_far"],
                             value="coop_room", description="data set"),
    seed=widgets.IntSlider(value=SEED, min=0, max=20, description="seed"))
display(panel)
if have_sim():   # the panel renders new episodes: PyBullet
    short = panel.rerun()
    assert short["estimators"]
else:
    print("the panel reruns rendered episodes: it needs PyBullet (pip install 'probrob[sim]')")

# %% [markdown]
# ## 8. Where to go next
#
# * Write the two kernels yourself: `probrob exercise start projective_association mywork/`
#   and `probrob exercise start point_to_plane_step mywork/`; `probrob exercise check ...`
#   grades them. Each plugs into the ICP: `BidirectionalICP(associate=your_function)` and
#   `BidirectionalICP(gauss_newton_update=your_function)` -- rerun section 4 with yours.
# * Make the sensor worse: `add_depth_noise(depth, rng, scale=3.0)` or more holes, and watch
#   where point-to-point and forward-only ICP fall behind.
# * Move robot 4 (`TEAM_CAMERAS`) so that it sees the boxes, and it joins the tree.
# * Timing: `probrob bench cooperative` aligns a 320 x 240 pair against the 20 Hz target and
#   times the projective association against a KD-tree.
