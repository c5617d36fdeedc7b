"""The one pinhole camera: the intrinsics check every lecture uses, projection and pixel rays."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from probrob.core.se3 import make_transform
from probrob.geometry.camera import (check_camera_matrix, intrinsics_parts, pixel_rays, project,
                                     project_from_pose)

K = np.array([[520.0, 0.0, 319.5], [0.0, 515.0, 239.5], [0.0, 0.0, 1.0]])


def _with(**entries):
    out = K.copy()
    for key, value in entries.items():
        out[int(key[1]), int(key[2])] = value
    return out


#: Accepted by every lecture, before and now: the edges of the rule that stay inside it.
GOOD = {
    "square pixels": K,
    "fx != fy": _with(m00=600.0, m11=300.0),
    "principal point outside the image": _with(m02=-40.0, m12=900.0),
    "integers": np.array([[100, 0, 32], [0, 100, 24], [0, 0, 1]]),
    "nested lists": K.tolist(),
}

#: Refused by every lecture now, with the old check (one of arm / recovery, tracking,
#: cooperative, corridor) that used to take it.
BAD = {
    "skew (arm, recovery, tracking took it)": _with(m01=0.5),
    "last row off by 1e-12 (tracking took it)": _with(m22=1.0 + 1e-12),
    "K[2, 1] = 1e-12 (tracking took it)": _with(m21=1e-12),
    "fy < 0 (corridor took it)": _with(m11=-515.0),
    "fx = 0": _with(m00=0.0),
    "K[1, 0] != 0": _with(m10=0.1),
    "not 3x3": np.eye(4),
    "NaN": _with(m02=np.nan),
    "inf": _with(m00=np.inf),
    "missing": None,
    "not numbers": [["a", 0, 0], [0, 1, 0], [0, 0, 1]],
}


@pytest.mark.parametrize("good", GOOD.values(), ids=GOOD.keys())
def test_good_matrices_are_returned_as_float64(good):
    out = check_camera_matrix(good)
    assert out.dtype == np.float64 and out.shape == (3, 3)
    np.testing.assert_array_equal(out, np.asarray(good, dtype=np.float64))


def test_a_float64_matrix_is_returned_without_a_copy():
    assert check_camera_matrix(K) is K


@pytest.mark.parametrize("bad", BAD.values(), ids=BAD.keys())
def test_bad_matrices_raise_naming_the_argument(bad):
    with pytest.raises(ValueError, match=r"^views\[2\]\.intrinsics: "):
        check_camera_matrix(bad, "views[2].intrinsics")


def test_intrinsics_parts():
    assert intrinsics_parts(K) == (520.0, 515.0, 319.5, 239.5)
    assert all(type(v) is float for v in intrinsics_parts(K))
    with pytest.raises(ValueError, match="^K_b: "):
        intrinsics_parts(_with(m01=1.0), "K_b")


def _callers():
    """Every lecture's entry point that takes a camera matrix: ``K -> None`` or ValueError."""
    from probrob.arm.slam.rgbd import RGBDFrame
    from probrob.cooperative.frames import DepthFrame
    from probrob.cooperative.kernels import depth_to_points, project_points
    from probrob.corridor.detector import DoorDetector
    from probrob.recovery.recognition import to_normalised
    from probrob.tracking.observations import CameraView, check_view

    depth = np.full((6, 8), 2.0)
    return {
        "arm RGBDFrame": lambda k: RGBDFrame(np.zeros((6, 8, 3), np.uint8), depth.astype(np.float32), k),
        "tracking check_view": lambda k: check_view(CameraView(np.zeros((6, 8)), k, np.eye(4)), 0),
        "cooperative depth_to_points": lambda k: depth_to_points(depth, k),
        "cooperative DepthFrame": lambda k: DepthFrame.from_depth(depth, k),
        "cooperative project_points": lambda k: project_points(np.array([[0.1, 0.2, 1.0]]), k),
        "corridor DoorDetector": lambda k: DoorDetector(k, 1.0, (1.0, 0.0, 0.0)),
        "recovery to_normalised": lambda k: to_normalised(np.zeros((1, 2, 2)), k),
        "geometry project": lambda k: project(k, [[0.1, 0.2, 1.0]]),
        "geometry pixel_rays": lambda k: pixel_rays(k, [[3.0, 4.0]]),
    }


@pytest.mark.parametrize("name", list(_callers()))
def test_every_lecture_accepts_and_refuses_the_same_matrices(name):
    call = _callers()[name]
    for good in GOOD.values():
        call(good)
    refused = []
    for label, bad in BAD.items():
        try:
            call(bad)
        except ValueError:
            refused.append(label)
    assert refused == list(BAD), f"{name} took {sorted(set(BAD) - set(refused))}"


def test_project_matches_opencv_without_distortion(rng):
    R = Rotation.from_rotvec(rng.normal(0, 0.3, 3))
    t = np.array([0.05, -0.1, 2.0])
    P = rng.uniform(-0.5, 0.5, (50, 3))
    ref, _ = cv2.projectPoints(P, R.as_rotvec(), t, K, np.zeros(5))
    uv, z = project_from_pose(make_transform(R, t), K, P)
    np.testing.assert_allclose(uv, ref.reshape(-1, 2), atol=1e-9)
    np.testing.assert_allclose(z, (P @ R.as_matrix().T + t)[:, 2], atol=1e-15)
    np.testing.assert_allclose(project(K, P @ R.as_matrix().T + t), uv, atol=1e-12)
    ref, _ = cv2.projectPoints(P + [0, 0, 3], np.zeros(3), np.zeros(3), K, None)
    np.testing.assert_allclose(project(K, P + [0, 0, 3]), ref.reshape(-1, 2), atol=1e-9)


def test_project_takes_one_point_and_rejects_other_shapes():
    np.testing.assert_allclose(project(K, [0.0, 0.0, 2.0]), [[319.5, 239.5]])
    with pytest.raises(ValueError, match="points_camera"):
        project(K, np.ones((4, 2)))
    with pytest.raises(ValueError, match="points"):
        project_from_pose(np.eye(4), K, np.ones(6))
    with pytest.raises(ValueError, match="T_camera_points"):
        project_from_pose(np.eye(3), K, np.ones((2, 3)))


def test_a_point_on_the_camera_plane_gives_no_warning():
    with np.errstate(all="raise"):
        uv = project(K, [[0.1, 0.0, 0.0], [0.0, 0.0, 0.0]])
    assert np.isinf(uv[0, 0]) and np.isnan(uv[1]).all()


def test_pixel_rays_invert_the_projection(rng):
    uv = rng.uniform([0, 0], [640, 480], (4, 5, 2))
    rays = pixel_rays(K, uv)
    assert rays.shape == (4, 5, 3)
    np.testing.assert_allclose(rays[..., 2], 1.0, atol=1e-15)
    z = rng.uniform(0.3, 5.0, (4, 5, 1))
    np.testing.assert_allclose(project(K, (rays * z).reshape(-1, 3)), uv.reshape(-1, 2), atol=1e-9)
    x = (uv[..., 0] - K[0, 2]) / K[0, 0]                       # x = (u - c_x) / f_x
    np.testing.assert_allclose(rays[..., 0], x, atol=1e-15)
    with pytest.raises(ValueError, match="uv"):
        pixel_rays(K, np.ones((3, 3)))


def test_the_cooperative_kernel_projects_like_the_shared_one(rng):
    from probrob.cooperative.kernels import project_points

    P = np.column_stack([rng.uniform(-1, 1, (30, 2)), rng.uniform(0.2, 4.0, 30)])
    P[:3, 2] = [0.0, -1.0, -1e-3]                              # on or behind the camera
    u, v = project_points(P, K)
    ahead = P[:, 2] > 0
    np.testing.assert_allclose(np.column_stack([u, v])[ahead], project(K, P[ahead]), atol=1e-9)
    assert np.isnan(u[~ahead]).all() and np.isnan(v[~ahead]).all()


def test_image_size_against_the_principal_point():
    """K's principal point (319.5, 239.5) is the centre of a 480 x 640 image, within 10 %."""
    from probrob.geometry.camera import check_image_size, check_not_transposed

    for shape in ((480, 640), (480, 640, 3), (450, 600), (500, 700)):
        check_image_size(shape, K, "rgb")
        check_not_transposed(shape, K, "rgb")
    with pytest.raises(ValueError, match=r"^rgb: expected an image of about 480 x 640 pixels "
                                         r"\(H x W\).*\(640, 480, 3\) \(transposed"):
        check_image_size((640, 480, 3), K, "rgb")
    with pytest.raises(ValueError, match="transposed"):
        check_not_transposed((640, 480), K, "rgb")
    with pytest.raises(ValueError, match=r"got shape \(240, 320\)$"):
        check_image_size((240, 320), K, "rgb")              # another camera: not a swap
    check_not_transposed((240, 320), K)                     # a crop may be any size
    check_not_transposed((6, 8), _with(m02=-40.0, m12=900.0))
