"""TUM RGB-D: files the tests write themselves (not probrob's writer), association as
``associate.py``, malformed files, and ATE / RPE against evo's own API on the same files."""

import copy

import cv2
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from probrob.formats import FormatError
from probrob.formats.trajectory_metrics import trajectory_errors
from probrob.formats.tum import associate, read_depth_png, read_sequence, read_trajectory

K = [[200.0, 0, 31.5], [0, 200.0, 23.5], [0, 0, 1]]


def _write_text(path, lines):
    path.write_text("\n".join(lines) + "\n")


def _write_sequence(root, rgb_t, depth_t, gt=None, depths=None):
    """A minimal TUM sequence written with cv2 and plain text (the benchmark's layout)."""
    (root / "rgb").mkdir(parents=True)
    (root / "depth").mkdir()
    for k, t in enumerate(rgb_t):
        cv2.imwrite(str(root / "rgb" / f"{t:.6f}.png"), np.full((48, 64, 3), k, np.uint8))
    for k, t in enumerate(depth_t):
        d = depths[k] if depths is not None else np.full((48, 64), 5000 + k, np.uint16)
        cv2.imwrite(str(root / "depth" / f"{t:.6f}.png"), d)
    _write_text(root / "rgb.txt", ["# color images", "# timestamp filename"]
                + [f"{t:.6f} rgb/{t:.6f}.png" for t in rgb_t])
    _write_text(root / "depth.txt", ["# depth maps", "# timestamp filename"]
                + [f"{t:.6f}\tdepth/{t:.6f}.png" for t in depth_t])
    if gt is not None:
        _write_text(root / "groundtruth.txt", ["# timestamp tx ty tz qx qy qz qw"] + gt)
    return root


def _associate_py(first, second, offset=0.0, max_difference=0.02):
    """``associate.py`` of the TUM benchmark tools, transcribed."""
    first_keys, second_keys = list(first), list(second)
    potential = [(abs(a - (b + offset)), a, b) for a in first_keys for b in second_keys
                 if abs(a - (b + offset)) < max_difference]
    potential.sort()
    matches = []
    for _, a, b in potential:
        if a in first_keys and b in second_keys:
            first_keys.remove(a)
            second_keys.remove(b)
            matches.append((a, b))
    matches.sort()
    return matches


def test_associate_equals_the_benchmark_script(rng=np.random.default_rng(0)):
    for _ in range(20):
        a = np.sort(rng.uniform(0, 2, 40)).round(6)
        b = np.sort(rng.uniform(0, 2, 35)).round(6)
        mine = [(a[i], b[j]) for i, j in associate(a, b)]
        assert mine == _associate_py(list(a), list(b))
        assert len(mine) > 5


def test_read_sequence_associates_and_scales_depth(tmp_path):
    rgb_t = [1.0 + 0.1 * k for k in range(6)]
    depth_t = [t + 0.013 for t in rgb_t[:5]] + [rgb_t[5] + 0.05]       # last one too far
    raw = [np.full((48, 64), 5000 + k, np.uint16) for k in range(6)]
    raw[0][3, 4] = 0                                                    # no depth there
    gt = [f"{1.0 + 0.1 * k:.4f} {k} 0 0 0 0 0.7071068 0.7071068" for k in range(6)]
    root = _write_sequence(tmp_path / "seq", rgb_t, depth_t, gt, raw)
    seq = read_sequence(root, K=K)
    assert len(seq) == 5
    np.testing.assert_allclose(seq.timestamps, rgb_t[:5])
    rgbs, depths = seq.load()
    assert rgbs[2].dtype == np.uint8 and rgbs[2][0, 0, 0] == 2
    np.testing.assert_allclose(depths[2][0, 0], (5000 + 2) / 5000.0, rtol=1e-6)
    assert np.isnan(depths[0][3, 4])
    T = seq.groundtruth.poses
    np.testing.assert_allclose(T[3, :3, 3], [3, 0, 0])
    np.testing.assert_allclose(T[3, :3, :3], Rotation.from_euler("z", 90, degrees=True)
                               .as_matrix(), atol=1e-6)


@pytest.mark.parametrize("file, line, text, where", [
    ("rgb.txt", 3, "1.100000 rgb/1.100000.png extra", "line 3"),
    ("depth.txt", 4, "abc depth/1.100000.png", "line 4"),
    ("groundtruth.txt", 2, "1.0 0 0 0 0 0 1", "line 2"),
    ("groundtruth.txt", 2, "1.0 0 0 0 0 0 0 0", "line 2"),
])
def test_malformed_line_names_file_and_line(tmp_path, file, line, text, where):
    gt = [f"{1.0 + 0.1 * k:.1f} 0 0 0 0 0 0 1" for k in range(3)]
    root = _write_sequence(tmp_path / "seq", [1.0, 1.1, 1.2], [1.0, 1.1, 1.2], gt)
    lines = (root / file).read_text().splitlines()
    lines[line - 1] = text
    _write_text(root / file, lines)
    with pytest.raises(FormatError) as err:
        read_sequence(root, K=K)
    msg = str(err.value)
    assert "\n" not in msg and file in msg and where in msg


def test_wrong_depth_dtype_and_missing_files(tmp_path):
    depths = [np.full((48, 64), 50, np.uint8)] * 2                     # 8-bit: not TUM depth
    root = _write_sequence(tmp_path / "seq", [1.0, 1.1], [1.0, 1.1], depths=depths)
    seq = read_sequence(root, K=K)
    with pytest.raises(FormatError, match=r"1.000000.png: depth: expected a one-channel 16-bit"):
        seq.load()
    with pytest.raises(FormatError, match="camera.json: file: no camera.json"):
        read_sequence(root)                                           # no K anywhere
    (root / "depth" / "1.100000.png").unlink()
    with pytest.raises(FormatError, match=r"depth.txt: timestamp 1.100000: no such image"):
        read_sequence(root, K=K)
    with pytest.raises(FormatError, match="groundtruth.txt: file: no such file"):
        read_trajectory(root / "groundtruth.txt")
    with pytest.raises(FormatError, match="x.png: file"):
        read_depth_png(root / "x.png")


def _random_trajectory(rng, n, t0=0.0):
    t = t0 + 0.033 * np.arange(n)
    p = np.cumsum(rng.normal(0, 0.02, (n, 3)), axis=0)
    q = Rotation.from_rotvec(np.cumsum(rng.normal(0, 0.05, (n, 3)), axis=0)).as_quat()
    return t, p, q


def _write_traj(path, t, p, q):
    _write_text(path, ["# timestamp tx ty tz qx qy qz qw"] + [
        f"{a:.6f} {x[0]:.9f} {x[1]:.9f} {x[2]:.9f} {y[0]:.9f} {y[1]:.9f} {y[2]:.9f} {y[3]:.9f}"
        for a, x, y in zip(t, p, q)])


def _evo_errors(ref_path, est_path):
    from evo.core import metrics, sync
    from evo.tools import file_interface

    ref = file_interface.read_tum_trajectory_file(str(ref_path))
    est = file_interface.read_tum_trajectory_file(str(est_path))
    ref, est = sync.associate_trajectories(ref, est, max_diff=0.01)
    aligned = copy.deepcopy(est)
    aligned.align(ref, correct_scale=False)                          # evo_ape --align
    ape = metrics.APE(metrics.PoseRelation.translation_part)
    ape.process_data((ref, aligned))
    rpe = metrics.RPE(metrics.PoseRelation.translation_part, 1, metrics.Unit.frames,
                      all_pairs=False)                               # evo_rpe --delta 1
    rpe.process_data((ref, est))
    rmse = metrics.StatisticsType.rmse
    return ape.get_statistic(rmse), rpe.get_statistic(rmse), len(ape.error), len(rpe.error)


@pytest.mark.parametrize("case", range(4))
def test_ate_rpe_agree_with_evo(tmp_path, case):
    rng = np.random.default_rng(case)
    t, p, q = _random_trajectory(rng, 60)
    _write_traj(tmp_path / "gt.txt", t, p, q)
    # the estimate: another frame, noise, some frames missing, timestamps jittered < 10 ms
    keep = np.sort(rng.choice(60, 45, replace=False))
    A = Rotation.from_rotvec(rng.normal(0, 1, 3))
    te = t[keep] + rng.uniform(-0.008, 0.008, keep.size)
    pe = A.apply(p[keep] + rng.normal(0, 0.01, (keep.size, 3))) + rng.normal(0, 1, 3)
    qe = (A * Rotation.from_quat(q[keep]) * Rotation.from_rotvec(
        rng.normal(0, 0.01, (keep.size, 3)))).as_quat()
    if case == 3:                                    # more estimated than reference poses
        te, pe, qe = t, A.apply(p + rng.normal(0, 0.01, p.shape)), q
        _write_traj(tmp_path / "gt.txt", t[keep], p[keep], q[keep])
    _write_traj(tmp_path / "est.txt", te, pe, qe)
    mine = trajectory_errors(read_trajectory(tmp_path / "gt.txt"),
                             read_trajectory(tmp_path / "est.txt"))
    ate, rpe, n_ate, n_rpe = _evo_errors(tmp_path / "gt.txt", tmp_path / "est.txt")
    assert (mine.n_poses, mine.n_pairs) == (n_ate, n_rpe)
    np.testing.assert_allclose(mine.ate_rmse_m, ate, rtol=1e-9)
    np.testing.assert_allclose(mine.rpe_rmse_m, rpe, rtol=1e-9)
    assert mine.ate_rmse_m > 0.005                   # the noise, not a vanishing error


def test_umeyama_recovers_a_known_motion(rng=np.random.default_rng(5)):
    from probrob.formats.trajectory_metrics import umeyama_alignment

    x = rng.normal(size=(30, 3))
    R = Rotation.from_rotvec([0.3, -1.2, 2.0]).as_matrix()
    R_hat, t_hat = umeyama_alignment(x, x @ R.T + [1, 2, 3])
    np.testing.assert_allclose(R_hat, R, atol=1e-12)
    np.testing.assert_allclose(t_hat, [1, 2, 3], atol=1e-12)
