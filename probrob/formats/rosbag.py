"""ROS 1 and ROS 2 bags through ``rosbags`` (pure Python, no ROS install): the messages a
probrob episode needs, written and read with checks.

Messages (ROS 1 Noetic / ROS 2 Humble definitions; the ROS 2 bag is sqlite3, CDR):

* ``sensor_msgs/Image``: ``rgb8`` / ``bgr8`` / ``mono8`` (uint8), ``32FC1`` (float32 depth,
  metres), ``16UC1`` (uint16 depth, millimetres, as the Kinect drivers publish it);
* ``sensor_msgs/CameraInfo``: ``K`` (``k`` in ROS 2), row-major 9, no distortion;
* ``nav_msgs/Odometry``: pose (position, quaternion x y z w) and the twist;
* ``tf2_msgs/TFMessage`` on ``/tf`` and ``/tf_static``: ``geometry_msgs/TransformStamped``,
  the pose of ``child_frame_id`` in ``header.frame_id``.

Times are nanoseconds since the epoch; probrob's writers put step k at k seconds (the
bag's own ``t0`` added).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from probrob.formats.errors import FormatError

__all__ = ["BagWriter", "BagMessages", "read_bag", "image_array", "camera_matrix_of",
           "pose_of", "T0_NS"]

#: The stamp of step 0 of a probrob bag (ns; 2001-09-09, so ROS 1 tools show real dates).
T0_NS = 1_000_000_000 * 1_000_000_000

_TF_MSG = "geometry_msgs/TransformStamped[] transforms"
_ENCODINGS = {"rgb8": (np.uint8, 3), "bgr8": (np.uint8, 3), "mono8": (np.uint8, 1),
              "32FC1": (np.float32, 1), "16UC1": (np.uint16, 1)}


def _typestore(ros: int) -> Any:
    from rosbags.typesys import Stores, get_typestore, get_types_from_msg

    if ros == 1:
        ts = get_typestore(Stores.ROS1_NOETIC)
        if "tf2_msgs/msg/TFMessage" not in ts.types:
            ts.register(get_types_from_msg(_TF_MSG, "tf2_msgs/msg/TFMessage"))
        return ts
    if ros == 2:
        return get_typestore(Stores.ROS2_HUMBLE)
    raise ValueError(f"ros: expected 1 or 2, got {ros!r}")


class BagWriter:
    """Write messages to a new ROS 1 (``.bag`` file) or ROS 2 (folder) bag.

    Use as a context manager; each ``topic`` is created on its first message.

    Parameters
    ----------
    path : path
        Must not exist.
    ros : {1, 2}
    """

    def __init__(self, path: str | os.PathLike, ros: int = 2) -> None:
        self.path, self.ros = Path(path), int(ros)
        self.typestore = _typestore(self.ros)
        if self.path.exists():
            raise ValueError(f"path: {self.path} exists (a bag is written anew)")
        self._connections: dict[str, Any] = {}

    def __enter__(self) -> "BagWriter":
        if self.ros == 1:
            from rosbags.rosbag1 import Writer
            self._writer = Writer(self.path)
        else:
            from rosbags.rosbag2 import Writer
            self._writer = Writer(self.path, version=8)
        self._writer.open()
        return self

    def __exit__(self, *exc: Any) -> None:
        self._writer.close()

    # -- message builders --------------------------------------------------------------------
    def _header(self, t_ns: int, frame_id: str) -> Any:
        T = self.typestore.types
        stamp = T["builtin_interfaces/msg/Time"](sec=int(t_ns // 10**9), nanosec=int(t_ns % 10**9))
        if self.ros == 1:
            return T["std_msgs/msg/Header"](seq=0, stamp=stamp, frame_id=frame_id)
        return T["std_msgs/msg/Header"](stamp=stamp, frame_id=frame_id)

    def _write(self, topic: str, msgtype: str, t_ns: int, msg: Any) -> None:
        if topic not in self._connections:
            self._connections[topic] = self._writer.add_connection(topic, msgtype,
                                                                   typestore=self.typestore)
        ts = self.typestore
        data = ts.serialize_ros1(msg, msgtype) if self.ros == 1 else ts.serialize_cdr(msg, msgtype)
        self._writer.write(self._connections[topic], int(t_ns), data)

    def image(self, topic: str, t_ns: int, image: ArrayLike, encoding: str, frame_id: str) -> None:
        """A ``sensor_msgs/Image`` of ``image`` in ``encoding`` (see the module docstring)."""
        if encoding not in _ENCODINGS:
            raise ValueError(f"encoding: expected one of {sorted(_ENCODINGS)}, got {encoding!r}")
        dtype, channels = _ENCODINGS[encoding]
        a = np.ascontiguousarray(np.asarray(image, dtype=dtype))
        if a.ndim != (2 if channels == 1 else 3) or (channels == 3 and a.shape[2] != 3):
            raise ValueError(f"image: expected {channels} channel(s) for {encoding}, got shape "
                             f"{a.shape}")
        h, w = a.shape[:2]
        msg = self.typestore.types["sensor_msgs/msg/Image"](
            header=self._header(t_ns, frame_id), height=h, width=w, encoding=encoding,
            is_bigendian=0, step=w * channels * a.itemsize,
            data=np.frombuffer(a.astype(a.dtype.newbyteorder("<")).tobytes(), np.uint8))
        self._write(topic, "sensor_msgs/msg/Image", t_ns, msg)

    def camera_info(self, topic: str, t_ns: int, K: ArrayLike, width: int, height: int,
                    frame_id: str) -> None:
        """A ``sensor_msgs/CameraInfo`` (plumb bob, no distortion)."""
        T = self.typestore.types
        K = np.asarray(K, dtype=np.float64).reshape(3, 3)
        P = np.hstack([K, np.zeros((3, 1))])
        roi = T["sensor_msgs/msg/RegionOfInterest"](x_offset=0, y_offset=0, height=0, width=0,
                                                    do_rectify=False)
        arrays = {"D": np.zeros(5), "K": K.ravel(), "R": np.eye(3).ravel(), "P": P.ravel()}
        if self.ros == 2:
            arrays = {k.lower(): v for k, v in arrays.items()}
        msg = T["sensor_msgs/msg/CameraInfo"](header=self._header(t_ns, frame_id),
                                              height=int(height), width=int(width),
                                              distortion_model="plumb_bob", binning_x=0,
                                              binning_y=0, roi=roi, **arrays)
        self._write(topic, "sensor_msgs/msg/CameraInfo", t_ns, msg)

    def _pose(self, T_pose: ArrayLike) -> tuple[Any, Any]:
        T = self.typestore.types
        M = np.asarray(T_pose, dtype=np.float64)
        q = Rotation.from_matrix(M[:3, :3]).as_quat()
        return (T["geometry_msgs/msg/Vector3"](x=M[0, 3], y=M[1, 3], z=M[2, 3]),
                T["geometry_msgs/msg/Quaternion"](x=q[0], y=q[1], z=q[2], w=q[3]))

    def odometry(self, topic: str, t_ns: int, T_pose: ArrayLike, frame_id: str,
                 child_frame_id: str, linear: ArrayLike = (0.0, 0.0, 0.0)) -> None:
        """A ``nav_msgs/Odometry``: ``child_frame_id`` at ``T_pose`` in ``frame_id``, the
        twist's linear part ``linear`` (m/s)."""
        T = self.typestore.types
        v, q = self._pose(T_pose)
        pose = T["geometry_msgs/msg/PoseWithCovariance"](
            pose=T["geometry_msgs/msg/Pose"](position=T["geometry_msgs/msg/Point"](x=v.x, y=v.y,
                                                                                  z=v.z),
                                             orientation=q), covariance=np.zeros(36))
        lin = np.asarray(linear, dtype=np.float64)
        twist = T["geometry_msgs/msg/TwistWithCovariance"](
            twist=T["geometry_msgs/msg/Twist"](
                linear=T["geometry_msgs/msg/Vector3"](x=lin[0], y=lin[1], z=lin[2]),
                angular=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)),
            covariance=np.zeros(36))
        msg = T["nav_msgs/msg/Odometry"](header=self._header(t_ns, frame_id),
                                         child_frame_id=child_frame_id, pose=pose, twist=twist)
        self._write(topic, "nav_msgs/msg/Odometry", t_ns, msg)

    def transforms(self, topic: str, t_ns: int, poses: dict[str, ArrayLike],
                   frame_id: str) -> None:
        """A ``tf2_msgs/TFMessage``: each ``{child: T_frame_child}``."""
        T = self.typestore.types
        items = []
        for child, pose in poses.items():
            v, q = self._pose(pose)
            items.append(T["geometry_msgs/msg/TransformStamped"](
                header=self._header(t_ns, frame_id), child_frame_id=child,
                transform=T["geometry_msgs/msg/Transform"](translation=v, rotation=q)))
        self._write(topic, "tf2_msgs/msg/TFMessage", t_ns,
                    T["tf2_msgs/msg/TFMessage"](transforms=items))


@dataclass(frozen=True, eq=False)
class BagMessages:
    """Every message of a bag by topic: ``topics[name] = [(t_ns, message), ...]`` in time
    order, and each topic's message type."""

    path: Path
    topics: dict[str, list[tuple[int, Any]]]
    types: dict[str, str]

    def get(self, topic: str, msgtype: str, n: int | None = None) -> list[tuple[int, Any]]:
        """The messages of ``topic``, checked to be of ``msgtype`` (and ``n`` of them)."""
        if topic not in self.topics:
            raise FormatError(self.path, topic, f"no such topic (the bag has "
                                                f"{sorted(self.topics)})")
        if self.types[topic] != msgtype:
            raise FormatError(self.path, topic, f"expected {msgtype}, got {self.types[topic]}")
        msgs = self.topics[topic]
        if n is not None and len(msgs) != n:
            raise FormatError(self.path, topic, f"expected {n} messages, got {len(msgs)}")
        return msgs


def read_bag(path: str | os.PathLike) -> BagMessages:
    """Read a whole ROS 1 or ROS 2 bag (deserialised messages by topic)."""
    from rosbags.highlevel import AnyReader

    path = Path(path)
    if not path.exists():
        raise FormatError(path, "file", "no such bag")
    topics: dict[str, list] = {}
    types: dict[str, str] = {}
    try:
        with AnyReader([path], default_typestore=_typestore(2)) as reader:
            for conn, t, raw in reader.messages():
                types[conn.topic] = conn.msgtype
                topics.setdefault(conn.topic, []).append((int(t), reader.deserialize(raw,
                                                                                     conn.msgtype)))
    except Exception as err:                 # rosbags' own errors: not a bag, truncated
        if isinstance(err, FormatError):
            raise
        raise FormatError(path, "file", f"not a readable ROS bag ({type(err).__name__}: "
                                        f"{err})") from None
    for msgs in topics.values():
        msgs.sort(key=lambda m: m[0])
    return BagMessages(path, topics, types)


def image_array(msg: Any, where: str, path: Path) -> NDArray:
    """An Image message's pixels: (h, w, 3) RGB uint8, (h, w) uint8, float32 metres
    (``32FC1``) or float32 metres from ``16UC1`` millimetres (0 -> NaN)."""
    enc = msg.encoding
    if enc not in _ENCODINGS:
        raise FormatError(path, f"{where}.encoding", f"expected one of {sorted(_ENCODINGS)}, "
                                                     f"got {enc!r}")
    dtype, ch = _ENCODINGS[enc]
    dt = np.dtype(dtype).newbyteorder(">" if msg.is_bigendian else "<")
    if msg.step != msg.width * ch * dt.itemsize or len(msg.data) != msg.step * msg.height:
        raise FormatError(path, f"{where}.data", f"expected {msg.height} rows of "
                                                 f"{msg.width * ch * dt.itemsize} bytes")
    a = np.frombuffer(bytes(msg.data), dt).reshape((msg.height, msg.width, ch)[:3 if ch > 1 else 2])
    if enc == "bgr8":
        a = a[..., ::-1]
    if enc == "16UC1":
        z = a.astype(np.float32) / np.float32(1000.0)
        z[a == 0] = np.nan
        return z
    return np.ascontiguousarray(a.astype(dtype))


def camera_matrix_of(msg: Any, where: str, path: Path) -> NDArray[np.float64]:
    """K of a CameraInfo message (``K`` in ROS 1, ``k`` in ROS 2)."""
    K = np.asarray(getattr(msg, "K", getattr(msg, "k", None)), dtype=np.float64).reshape(-1)
    if K.size != 9 or not np.all(np.isfinite(K)) or K[0] <= 0 or K[4] <= 0:
        raise FormatError(path, f"{where}.K", "expected a 3 x 3 camera matrix, positive fx, fy")
    return K.reshape(3, 3)


def pose_of(position: Any, orientation: Any) -> NDArray[np.float64]:
    """T (4, 4) from a Point / Vector3 and a Quaternion."""
    T = np.eye(4)
    q = [orientation.x, orientation.y, orientation.z, orientation.w]
    T[:3, :3] = Rotation.from_quat(q).as_matrix()
    T[:3, 3] = [position.x, position.y, position.z]
    return T
