"""BOP: scenes and PLY models written by the tests themselves (json.dump, struct), the
checks on malformed files, and ADD / ADD-S against a transcription of the toolkit's
formulas (random poses, and a symmetric object)."""

import json
import struct

import cv2
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from probrob.formats import FormatError
from probrob.formats.bop import read_model, read_models_info, read_scene
from probrob.formats.ply import Mesh, read_ply, write_ply
from probrob.formats.pose_error import add, adi, model_info

CUBE = np.array([[x, y, z] for x in (-10, 10) for y in (-10, 10) for z in (-10, 10)], float)
CUBE_FACES = [[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
              [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]]


def _ascii_ply(path, v, faces, colors=True):
    head = ["ply", "format ascii 1.0", "comment by the test", f"element vertex {len(v)}",
            "property float x", "property float y", "property float z"]
    head += ["property uchar red", "property uchar green", "property uchar blue"] if colors else []
    head += [f"element face {len(faces)}", "property list uchar int vertex_indices", "end_header"]
    rows = [" ".join(f"{a:g}" for a in p) + (" 200 100 50" if colors else "") for p in v]
    rows += [f"{len(f)} " + " ".join(str(i) for i in f) for f in faces]
    path.write_text("\n".join(head + rows) + "\n")


def _binary_ply(path, v, faces):
    head = ("ply\nformat binary_little_endian 1.0\nelement vertex %d\nproperty double x\n"
            "property double y\nproperty double z\nproperty float nx\nproperty float ny\n"
            "property float nz\nelement face %d\nproperty list uchar int vertex_indices\n"
            "end_header\n" % (len(v), len(faces))).encode()
    body = b"".join(struct.pack("<3d3f", *p, 0, 0, 1) for p in v)
    body += b"".join(struct.pack("<B3i", 3, *f) for f in faces)
    path.write_bytes(head + body)


def test_ply_ascii_binary_and_roundtrip(tmp_path):
    _ascii_ply(tmp_path / "a.ply", CUBE, CUBE_FACES)
    _binary_ply(tmp_path / "b.ply", CUBE, CUBE_FACES)
    a, b = read_ply(tmp_path / "a.ply"), read_ply(tmp_path / "b.ply")
    for m in (a, b):
        np.testing.assert_array_equal(m.vertices, CUBE)
        np.testing.assert_array_equal(m.faces, CUBE_FACES)
    np.testing.assert_array_equal(a.colors[3], [200, 100, 50])
    assert b.colors is None
    write_ply(tmp_path / "c.ply", a)
    c = read_ply(tmp_path / "c.ply")
    np.testing.assert_array_equal(c.vertices, a.vertices)
    np.testing.assert_array_equal(c.colors, a.colors)


def test_ply_malformed(tmp_path):
    _ascii_ply(tmp_path / "q.ply", CUBE, [[0, 1, 3, 2]])                 # a quad
    with pytest.raises(FormatError, match=r"q.ply: face: expected triangles"):
        read_ply(tmp_path / "q.ply")
    _ascii_ply(tmp_path / "i.ply", CUBE, [[0, 1, 8]])                    # index out of range
    with pytest.raises(FormatError, match=r"i.ply: face: expected vertex indices"):
        read_ply(tmp_path / "i.ply")
    text = (tmp_path / "i.ply").read_text().splitlines()
    (tmp_path / "s.ply").write_text("\n".join(text[:-3]) + "\n")         # body too short
    with pytest.raises(FormatError, match=r"s.ply: element (vertex|face): expected"):
        read_ply(tmp_path / "s.ply")


def _scene(root, *, n=2, drop=None, depth_dtype=np.uint16, R_len=9):
    """A minimal BOP scene: n images of one cube, written with json.dump and cv2."""
    for d in ("rgb", "depth", "mask_visib"):
        (root / d).mkdir(parents=True, exist_ok=True)
    cam, gt, poses = {}, {}, []
    for i in range(n):
        R = Rotation.from_rotvec([0.1 * i, 0.2, -0.3]).as_matrix()
        t = np.array([10.0 * i, -5.0, 700.0])                           # mm
        poses.append((R, t))
        cam[str(i)] = {"cam_K": [500, 0, 32, 0, 500, 24, 0, 0, 1], "depth_scale": 0.1,
                       "cam_R_w2c": np.eye(3).ravel().tolist(), "cam_t_w2c": [0, 0, 100 * i]}
        gt[str(i)] = [{"obj_id": 1, "cam_R_m2c": R.ravel().tolist()[:R_len],
                       "cam_t_m2c": t.tolist()}]
        cv2.imwrite(str(root / "rgb" / f"{i:06d}.png"), np.full((48, 64, 3), 90, np.uint8))
        cv2.imwrite(str(root / "depth" / f"{i:06d}.png"), np.full((48, 64), 7000 + i).astype(depth_dtype))
        m = np.zeros((48, 64), np.uint8)
        m[20:30, 25:40] = 255
        cv2.imwrite(str(root / "mask_visib" / f"{i:06d}_000000.png"), m)
    if drop is not None:
        del gt[drop[0]][0][drop[1]]
    (root / "scene_camera.json").write_text(json.dumps(cam))
    (root / "scene_gt.json").write_text(json.dumps(gt))
    return poses


def test_read_scene_converts_units(tmp_path):
    poses = _scene(tmp_path / "s")
    scene = read_scene(tmp_path / "s")
    assert scene.im_ids == (0, 1)
    T = scene.annotations[1][0].T_camera_object
    np.testing.assert_allclose(T[:3, :3], poses[1][0])                 # row-major 9
    np.testing.assert_allclose(T[:3, 3], poses[1][1] / 1000)           # mm -> m
    np.testing.assert_allclose(scene.cameras[1].T_camera_world[:3, 3], [0, 0, 0.1])
    np.testing.assert_allclose(scene.depth(1)[0, 0], 7001 * 0.1 / 1000, rtol=1e-6)
    assert scene.mask_visib(0, 0).sum() == 150


@pytest.mark.parametrize("kwargs, match", [
    ({"drop": ("1", "cam_t_m2c")}, r"scene_gt.json: 1\[0\].cam_t_m2c: missing"),
    ({"drop": ("0", "obj_id")}, r"scene_gt.json: 0\[0\].obj_id: expected a positive integer"),
    ({"R_len": 8}, r"scene_gt.json: 0\[0\].cam_R_m2c: expected 9 finite numbers"),
])
def test_malformed_scene_names_file_and_field(tmp_path, kwargs, match):
    _scene(tmp_path / "s", **kwargs)
    with pytest.raises(FormatError, match=match) as err:
        read_scene(tmp_path / "s")
    assert "\n" not in str(err.value)


def test_missing_mask_and_wrong_depth_dtype(tmp_path):
    _scene(tmp_path / "s", depth_dtype=np.uint8)
    scene = read_scene(tmp_path / "s")
    with pytest.raises(FormatError, match=r"000001.png: depth: expected a one-channel 16-bit"):
        scene.depth(1)
    (tmp_path / "s" / "mask_visib" / "000001_000000.png").unlink()
    with pytest.raises(FormatError, match=r"000001_000000.png: file: no such mask"):
        read_scene(tmp_path / "s")
    (tmp_path / "s" / "scene_gt.json").write_text('{"0": [}')
    with pytest.raises(FormatError, match=r"scene_gt.json: line 1: not JSON"):
        read_scene(tmp_path / "s")


def test_models_info_and_model_in_metres(tmp_path):
    _ascii_ply(tmp_path / "obj_000001.ply", CUBE, CUBE_FACES)
    (tmp_path / "models_info.json").write_text(json.dumps({"1": {
        "diameter": 34.64, "min_x": -10, "size_x": 20,
        "symmetries_discrete": [Rotation.from_euler("z", 90, degrees=True).as_matrix().tolist()]}}))
    with pytest.raises(FormatError, match=r"models_info.json: 1.symmetries_discrete\[0\].m: "
                                          r"expected 16"):
        read_models_info(tmp_path / "models_info.json")
    (tmp_path / "models_info.json").write_text(json.dumps({"1": {"min_x": -10}}))
    with pytest.raises(FormatError, match=r"models_info.json: 1.diameter: missing"):
        read_models_info(tmp_path / "models_info.json")
    np.testing.assert_allclose(read_model(tmp_path, 1).vertices, CUBE / 1000)
    info = model_info(CUBE)
    np.testing.assert_allclose(info["diameter"], np.sqrt(3) * 20)
    assert info["min_x"] == -10 and info["size_z"] == 20


# -- ADD / ADD-S ---------------------------------------------------------------------------
def _add_direct(R_e, t_e, R_g, t_g, pts):
    """ADD of Hinterstoisser et al. (the toolkit's ``add``), one point at a time."""
    return np.mean([np.linalg.norm((R_e @ x + t_e) - (R_g @ x + t_g)) for x in pts])


def _adi_direct(R_e, t_e, R_g, t_g, pts):
    """ADD-S (the toolkit's ``adi``): from each ground-truth point to the nearest estimated."""
    est = [R_e @ x + t_e for x in pts]
    return np.mean([min(np.linalg.norm((R_g @ x + t_g) - y) for y in est) for x in pts])


def test_add_adi_equal_the_formulas_on_random_poses():
    rng = np.random.default_rng(1)
    pts = rng.normal(0, 30, (60, 3)) * [1, 0.5, 2]                      # asymmetric
    reverse_gap = []
    for _ in range(10):
        R_e, R_g = Rotation.random(2, random_state=rng).as_matrix()
        t_e, t_g = rng.normal(0, 50, (2, 3))
        np.testing.assert_allclose(add(R_e, t_e, R_g, t_g, pts), _add_direct(R_e, t_e, R_g, t_g, pts),
                                   rtol=1e-12)
        d = _adi_direct(R_e, t_e, R_g, t_g, pts)
        np.testing.assert_allclose(adi(R_e, t_e, R_g, t_g, pts), d, rtol=1e-12)
        assert adi(R_e, t_e, R_g, t_g, pts) <= add(R_e, t_e, R_g, t_g, pts) + 1e-9
        # the toolkit's direction (ground truth -> nearest estimated), not the reverse
        reverse_gap.append(abs(d - _adi_direct(R_g, t_g, R_e, t_e, pts)))
    assert max(reverse_gap) > 1e-3


def test_adi_is_zero_on_a_symmetry_and_add_is_not():
    R_g = Rotation.from_rotvec([0.3, -0.2, 0.5]).as_matrix()
    t = np.array([5.0, -3.0, 600.0])
    R_sym = R_g @ Rotation.from_euler("z", 90, degrees=True).as_matrix()   # the cube's turn
    assert adi(R_sym, t, R_g, t, CUBE) < 1e-9
    np.testing.assert_allclose(add(R_sym, t, R_g, t, CUBE), _add_direct(R_sym, t, R_g, t, CUBE))
    assert add(R_sym, t, R_g, t, CUBE) > 10                           # the corners moved
    R_off = R_g @ Rotation.from_euler("z", 30, degrees=True).as_matrix()   # not a symmetry
    assert adi(R_off, t, R_g, t, CUBE) > 1
