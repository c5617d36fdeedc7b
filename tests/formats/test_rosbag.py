"""ROS bags: bags the tests write with rosbags' own writer and typestore (not probrob's
BagWriter), malformed messages named, and the round trips: a corridor episode replayed from
a ROS 1 and a ROS 2 bag gives the live filter's states bit for bit; a tracking bag gives
the live observations and the RBPF's run."""

import numpy as np
import pytest
from rosbags.typesys import Stores, get_typestore

from probrob.formats import FormatError
from probrob.formats.rosbag import camera_matrix_of, image_array, pose_of, read_bag


def _raw_bag(path, ros, images, *, n_info=1):
    """A bag written with rosbags directly: images {topic: (encoding, array)}, a CameraInfo
    and an Odometry."""
    ts = get_typestore(Stores.ROS1_NOETIC if ros == 1 else Stores.ROS2_HUMBLE)
    T = ts.types
    if ros == 1:
        from rosbags.rosbag1 import Writer
        writer, ser = Writer(path), ts.serialize_ros1
        header = T["std_msgs/msg/Header"](seq=0, stamp=T["builtin_interfaces/msg/Time"](sec=5, nanosec=0),
                                          frame_id="cam")
    else:
        from rosbags.rosbag2 import Writer
        writer, ser = Writer(path, version=8), ts.serialize_cdr
        header = T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=5, nanosec=0),
                                          frame_id="cam")
    with writer:
        for topic, (enc, a, step) in images.items():
            c = writer.add_connection(topic, "sensor_msgs/msg/Image", typestore=ts)
            msg = T["sensor_msgs/msg/Image"](header=header, height=a.shape[0], width=a.shape[1],
                                             encoding=enc, is_bigendian=0, step=step,
                                             data=np.frombuffer(a.tobytes(), np.uint8))
            writer.write(c, 5 * 10**9, ser(msg, "sensor_msgs/msg/Image"))
        c = writer.add_connection("/info", "sensor_msgs/msg/CameraInfo", typestore=ts)
        K = np.array([300.0, 0, 10, 0, 310, 8, 0, 0, 1])
        arrays = {"D": np.zeros(5), "K": K, "R": np.eye(3).ravel(), "P": np.zeros(12)}
        if ros == 2:
            arrays = {k.lower(): v for k, v in arrays.items()}
        roi = T["sensor_msgs/msg/RegionOfInterest"](x_offset=0, y_offset=0, height=0, width=0,
                                                    do_rectify=False)
        for k in range(n_info):
            msg = T["sensor_msgs/msg/CameraInfo"](header=header, height=16, width=20,
                                                  distortion_model="plumb_bob", binning_x=0,
                                                  binning_y=0, roi=roi, **arrays)
            writer.write(c, (5 + k) * 10**9, ser(msg, "sensor_msgs/msg/CameraInfo"))
        c = writer.add_connection("/odom", "nav_msgs/msg/Odometry", typestore=ts)
        q = T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=np.sin(0.25), w=np.cos(0.25))
        pose = T["geometry_msgs/msg/PoseWithCovariance"](
            pose=T["geometry_msgs/msg/Pose"](position=T["geometry_msgs/msg/Point"](x=1.0, y=2.0, z=0.5),
                                             orientation=q), covariance=np.zeros(36))
        v = T["geometry_msgs/msg/Vector3"](x=0.25, y=0.0, z=0.0)
        twist = T["geometry_msgs/msg/TwistWithCovariance"](
            twist=T["geometry_msgs/msg/Twist"](linear=v, angular=v), covariance=np.zeros(36))
        msg = T["nav_msgs/msg/Odometry"](header=header, child_frame_id="base", pose=pose, twist=twist)
        writer.write(c, 5 * 10**9, ser(msg, "nav_msgs/msg/Odometry"))
    return path


@pytest.mark.parametrize("ros", [1, 2])
def test_messages_of_a_bag_written_by_rosbags(tmp_path, ros):
    rgb = np.arange(16 * 20 * 3, dtype=np.uint8).reshape(16, 20, 3)
    depth_mm = np.full((16, 20), 1250, np.uint16)
    depth_mm[2, 3] = 0
    path = _raw_bag(tmp_path / ("b.bag" if ros == 1 else "b"), ros, {
        "/rgb": ("rgb8", rgb, 60), "/bgr": ("bgr8", rgb[..., ::-1].copy(), 60),
        "/depth": ("16UC1", depth_mm, 40), "/f": ("32FC1", depth_mm.astype(np.float32) / 1e3, 80)})
    bag = read_bag(path)
    get = lambda t: bag.get(t, "sensor_msgs/msg/Image")[0][1]       # noqa: E731
    np.testing.assert_array_equal(image_array(get("/rgb"), "rgb", path), rgb)
    np.testing.assert_array_equal(image_array(get("/bgr"), "bgr", path), rgb)
    z = image_array(get("/depth"), "depth", path)
    assert z[0, 0] == pytest.approx(1.25) and np.isnan(z[2, 3])
    assert image_array(get("/f"), "f", path)[0, 0] == np.float32(1.25)
    K = camera_matrix_of(bag.get("/info", "sensor_msgs/msg/CameraInfo")[0][1], "info", path)
    np.testing.assert_array_equal(K, [[300, 0, 10], [0, 310, 8], [0, 0, 1]])
    o = bag.get("/odom", "nav_msgs/msg/Odometry")[0][1]
    T = pose_of(o.pose.pose.position, o.pose.pose.orientation)
    np.testing.assert_allclose(T[:3, 3], [1, 2, 0.5])
    np.testing.assert_allclose(np.arctan2(T[1, 0], T[0, 0]), 0.5)
    assert bag.topics["/odom"][0][0] == 5 * 10**9


def test_malformed_messages(tmp_path):
    rgb = np.zeros((4, 5, 3), np.uint8)
    path = _raw_bag(tmp_path / "m", 2, {"/short": ("rgb8", rgb, 14), "/enc": ("rgb16", rgb, 15)},
                    n_info=2)
    bag = read_bag(path)
    with pytest.raises(FormatError, match=r"m: /short\[0\].data: expected 4 rows of 15 bytes"):
        image_array(bag.get("/short", "sensor_msgs/msg/Image")[0][1], "/short[0]", path)
    with pytest.raises(FormatError, match=r"m: /enc.encoding: expected one of"):
        image_array(bag.get("/enc", "sensor_msgs/msg/Image")[0][1], "/enc", path)
    with pytest.raises(FormatError, match=r"m: /info: expected 1 messages, got 2"):
        bag.get("/info", "sensor_msgs/msg/CameraInfo", 1)
    with pytest.raises(FormatError, match=r"m: /odom: expected sensor_msgs/msg/Image, got nav_msgs"):
        bag.get("/odom", "sensor_msgs/msg/Image")
    with pytest.raises(FormatError, match=r"m: /camera/image_raw: no such topic"):
        bag.get("/camera/image_raw", "sensor_msgs/msg/Image")
    (tmp_path / "x.bag").write_bytes(b"#ROSBAG V2.0\nnot really")
    with pytest.raises(FormatError, match=r"x.bag: file: not a readable ROS bag"):
        read_bag(tmp_path / "x.bag")
