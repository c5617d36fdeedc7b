"""probrob episodes as ROS bags, and ROS bags replayed through the Scenario protocol.

**Corridor** (:class:`~probrob.sim.corridor.CorridorScenario`), one message per step k at
``T0_NS + k`` s:

* ``/camera/image_raw`` (``sensor_msgs/Image``, ``rgb8``) and ``/camera/camera_info``;
* ``/odom`` (``nav_msgs/Odometry``): the pose is the summed odometry along x, the twist's
  ``linear.x`` the step's odometry reading over the 1 s step (the control);
* ``/ground_truth/odom``: the true x (for the metrics only).

**Tracking** (:class:`~probrob.sim.tracking.TrackingScenario`), per camera ``c``:
``/c/image_raw`` (``rgb8``), ``/c/mask`` (``mono8``, the tracked object's segmentation,
255 inside), ``/c/depth`` (``32FC1``, m), ``/c/camera_info``; ``/odom``: the robot camera's
pose in the world by its noisy odometry (child frame = the robot camera); ``/tf_static``
(at step 0): the external cameras' calibrated poses in the world; ``/ground_truth/odom``
(the robot camera's true pose) and ``/ground_truth/object`` (the object's) for the metrics.

:class:`CorridorBag` and :class:`TrackingBag` read such a bag and give ``reset()`` /
``step()`` as the live scenarios do, with the public models of the world file (the corridor
map and detector, the tracking world's settings), so the estimators run on a bag unchanged:
the door detector runs on the bag's images, the RBPF gets the masked grey views.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from probrob.formats.errors import FormatError
from probrob.formats.rosbag import (T0_NS, BagWriter, camera_matrix_of, image_array, pose_of,
                                    read_bag)
from probrob.formats.tracking_views import first_prior, masked_view

__all__ = ["export_corridor_bag", "export_tracking_bag", "CorridorBag", "TrackingBag"]

_S = 1_000_000_000


def _x_pose(x: float) -> np.ndarray:
    T = np.eye(4)
    T[0, 3] = x
    return T


def export_corridor_bag(path: str | os.PathLike, *, world: str = "corridor", seed: int = 0,
                        n_steps: int | None = None, ros: int = 2) -> Path:
    """One corridor episode as a bag (module docstring)."""
    from probrob.sim.corridor import CorridorScenario

    sc = CorridorScenario(world, n_steps=n_steps, keep_images=True)
    try:
        _, info = sc.reset(seed=seed)
        with BagWriter(path, ros) as w:
            odo = 0.0
            for k in range(sc.n_steps + 1):
                u = 0.0
                if k > 0:
                    control, _, info = sc.step()
                    u = float(control[0])
                    odo += u
                t = T0_NS + k * _S
                w.image("/camera/image_raw", t, info["image"], "rgb8", "camera")
                w.camera_info("/camera/camera_info", t, sc.camera.K, sc.camera.width,
                              sc.camera.height, "camera")
                w.odometry("/odom", t, _x_pose(odo), "odom", "base_link", (u, 0.0, 0.0))
                w.odometry("/ground_truth/odom", t, _x_pose(float(info["truth"][0])), "map",
                           "base_link")
    finally:
        sc.close()
    return Path(path)


class _BagScenario:
    """reset / step over pre-read steps: ``self._steps[k] = (control, observation, info)``."""

    def _init_steps(self, steps: list) -> None:
        self._steps, self._t = steps, None
        self.n_steps = len(steps) - 1

    def reset(self, seed: Any = None) -> tuple[Any, dict]:
        """The first step's observation and info (``seed`` is ignored: a bag is one episode)."""
        self._t = 0
        _, obs, info = self._steps[0]
        return obs, info

    def step(self) -> tuple[Any, Any, dict]:
        if self._t is None:
            raise RuntimeError("step: call reset() first")
        if self._t >= self.n_steps:
            raise RuntimeError(f"step: the bag has {self.n_steps} steps")
        self._t += 1
        return self._steps[self._t]

    def close(self) -> None:
        """Nothing to release (safe twice)."""


class CorridorBag(_BagScenario):
    """A corridor bag through the Scenario protocol, with the world's public models.

    Attributes
    ----------
    corridor_map, odometry_noise, detector_model
        From the world file (what the corridor filters are built from).
    n_steps : int
    """

    name = "corridor"

    def __init__(self, bag: str | os.PathLike, *, world: str = "corridor") -> None:
        from probrob.corridor.models import DoorObservation
        from probrob.sim.corridor import CorridorScenario

        msgs = read_bag(bag)
        images = msgs.get("/camera/image_raw", "sensor_msgs/msg/Image")
        n = len(images)
        odom = msgs.get("/odom", "nav_msgs/msg/Odometry", n)
        truth = msgs.get("/ground_truth/odom", "nav_msgs/msg/Odometry", n)
        live = CorridorScenario(world, n_steps=max(n - 1, 0))    # the public models only
        try:
            self.corridor_map, self.odometry_noise = live.corridor_map, live.odometry_noise
            self.detector_model, detector = live.detector_model, live.detector
            sign = float(np.sign(live.camera.pose[0, 0]))       # door_x - camera_x along x
        finally:
            live.close()
        steps = []
        for k, ((t, img), (t_o, o), (_, g)) in enumerate(zip(images, odom, truth)):
            obs = detector.detect(image_array(img, f"/camera/image_raw[{k}]", msgs.path))
            if sign < 0 and obs.offset is not None:
                obs = DoorObservation(True, -obs.offset)
            dt = (t_o - odom[k - 1][0]) / _S if k else 0.0
            control = np.array([o.twist.twist.linear.x * dt])
            steps.append((control, obs, {"truth": np.array([g.pose.pose.position.x]), "t": k}))
        if not steps:
            raise FormatError(msgs.path, "/camera/image_raw", "expected at least one image")
        self._init_steps(steps)


def export_tracking_bag(path: str | os.PathLike, *, world: str = "tracking_table",
                        seed: int = 0, n_steps: int = 4, object_name: str | None = None,
                        ros: int = 2) -> Path:
    """One tracking episode as a bag (module docstring)."""
    from probrob.sim.tracking import TrackingScenario

    sc = TrackingScenario(world, object_name, n_steps=n_steps)
    robot = sc.config.robot_camera
    try:
        _, info = sc.reset(seed=seed)
        body = sc.world.bodies[sc.object_name]
        with BagWriter(path, ros) as w:
            for k in range(sc.n_steps + 1):
                if k > 0:
                    _, _, info = sc.step()
                t = T0_NS + k * _S
                for name in sc.cameras:
                    cam, frame = sc.world.camera(name), sc.rendered_[name]
                    w.image(f"/{name}/image_raw", t, frame.rgb, "rgb8", name)
                    w.image(f"/{name}/mask", t, 255 * (frame.seg == body).astype(np.uint8),
                            "mono8", name)
                    w.image(f"/{name}/depth", t, frame.depth, "32FC1", name)
                    w.camera_info(f"/{name}/camera_info", t, cam.K, cam.width, cam.height, name)
                if k == 0:
                    w.transforms("/tf_static", t, {n: sc.world.camera(n).pose
                                                   for n in sc.cameras if n != robot}, "world")
                w.odometry("/odom", t, info["T_world_camera_odometry"], "world", robot)
                w.odometry("/ground_truth/odom", t, info["T_world_camera"], "world", robot)
                w.odometry("/ground_truth/object", t, sc.T_world_object, "world",
                           sc.object_name)
    finally:
        sc.close()
    return Path(path)


class TrackingBag(_BagScenario):
    """A tracking bag through the Scenario protocol.

    ``reset()`` gives the first :class:`~probrob.tracking.MultiViewObservation` and sets
    :attr:`prior` (the first detection); ``step()`` gives ``(CameraMotion, observation,
    info)``; ``info["truth"]`` is ``(t, rotvec)`` of T^{cr_t}_o. The cameras are the bag's
    ``/<name>/image_raw`` topics; the robot camera, ``min_object_pixels`` and the crop size
    come from the world file's ``[tracking]`` table.

    Attributes
    ----------
    cameras : tuple of str
    robot_camera : str
    object_name : str
        The child frame of ``/ground_truth/object``.
    prior : TranslationPrior
    config : TrackingConfig
    """

    name = "tracking"

    def __init__(self, bag: str | os.PathLike, *, world: str = "tracking_table") -> None:
        from probrob.sim.paths import resolve_world_path
        from probrob.sim.tracking import read_tracking_config
        from probrob.sim.worldfile import read_world_file
        from probrob.tracking import CameraMotion, MultiViewObservation

        self.config = read_tracking_config(read_world_file(resolve_world_path(world)))
        msgs = read_bag(bag)
        self.robot_camera = robot = self.config.robot_camera
        others = sorted(t.split("/")[1] for t in msgs.topics
                        if t.endswith("/image_raw") and t != f"/{robot}/image_raw")
        self.cameras = cams = (robot, *others)
        rgb = {c: msgs.get(f"/{c}/image_raw", "sensor_msgs/msg/Image") for c in cams}
        n = len(rgb[robot])
        mask = {c: msgs.get(f"/{c}/mask", "sensor_msgs/msg/Image", n) for c in cams}
        depth = {c: msgs.get(f"/{c}/depth", "sensor_msgs/msg/Image", n) for c in cams}
        info = {c: msgs.get(f"/{c}/camera_info", "sensor_msgs/msg/CameraInfo", n) for c in cams}
        odom = msgs.get("/odom", "nav_msgs/msg/Odometry", n)
        gt_cam = msgs.get("/ground_truth/odom", "nav_msgs/msg/Odometry", n)
        gt_obj = msgs.get("/ground_truth/object", "nav_msgs/msg/Odometry", n)
        self.object_name = gt_obj[0][1].child_frame_id
        static = {tf.child_frame_id: pose_of(tf.transform.translation, tf.transform.rotation)
                  for _, m in msgs.get("/tf_static", "tf2_msgs/msg/TFMessage")
                  for tf in m.transforms}
        for c in others:
            if c not in static:
                raise FormatError(msgs.path, "/tf_static", f"no transform of camera {c!r}")
        min_px = self.config.min_object_pixels
        W = [pose_of(o.pose.pose.position, o.pose.pose.orientation) for _, o in odom]
        steps, first = [], {}
        for k in range(n):
            views = []
            for c in cams:
                m = image_array(mask[c][k][1], f"/{c}/mask[{k}]", msgs.path) > 0
                pose = np.eye(4) if c == robot else np.linalg.inv(W[k]) @ static[c]
                views.append(masked_view(image_array(rgb[c][k][1], f"/{c}/image_raw[{k}]",
                                                     msgs.path), m,
                                         camera_matrix_of(info[c][k][1], f"/{c}/camera_info[{k}]",
                                                          msgs.path), pose, c, min_px))
                if k == 0:
                    first[c] = (m, image_array(depth[c][k][1], f"/{c}/depth[0]", msgs.path))
            T_c = pose_of(gt_cam[k][1].pose.pose.position, gt_cam[k][1].pose.pose.orientation)
            T_o = pose_of(gt_obj[k][1].pose.pose.position, gt_obj[k][1].pose.pose.orientation)
            T_co = np.linalg.inv(T_c) @ T_o
            truth = np.r_[T_co[:3, 3], Rotation.from_matrix(T_co[:3, :3]).as_rotvec()]
            control = None
            if k > 0:
                ext = {c: (np.linalg.inv(W[k - 1]) @ static[c], np.linalg.inv(W[k]) @ static[c])
                       for c in others}
                control = CameraMotion(np.linalg.inv(W[k]) @ W[k - 1], None, ext)
            steps.append((control, MultiViewObservation(tuple(views)),
                          {"truth": truth, "T_world_camera": T_c}))
        self.prior = first_prior(steps[0][1].views, first, min_px)
        if self.prior is None:
            raise FormatError(msgs.path, f"/{robot}/mask", "the object is seen by no camera at "
                                                           "the first step")
        self._init_steps(steps)
