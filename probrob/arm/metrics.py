"""The error measures of the paper's Table I and sec. IV-C, as pure functions.

* RMS per joint (mrad), TCP X / Y / Z RMS (mm) and orientation Phi / Psi / Theta RMS (mrad),
  eq. (3), per scenario: :func:`scenario_metrics`.
* The combined columns and rows of eq. (4): "Moves" combines scenarios weighted by their
  sample counts n_x, "Joints" and "TR" combine the joints and the X, Y, Z axes (equal
  counts): :func:`table_one`.
* Bias and standard deviation, eqs. (5)-(6): :func:`error_split` (on
  :func:`probrob.core.metrics.bias_std_split`).
* Crosstalk between translation and rotation (mrad/m, mm/rad) and interference between
  axes of the same kind (%), sec. IV-C1 to C3: :func:`coupling_slopes`, :func:`crosstalk`,
  :func:`interference_percent`.

Phi, Psi and Theta are, as in the paper's Fig. 3, "the angle enclosed by the axes of the
current end-effector frame and the end-effector frame of the initial orientation": the
angles between the x, y and z axes of R_k and those of a reference R_ref (by default the
true initial orientation, shared by estimate and truth so that a start-up bias shows).

The paper does not spell out how crosstalk and interference are computed; here both are the
least-squares slope of an error component against the commanded (true) motion of the
active axis, with an intercept (so a constant bias does not count):

    slope_j = sum_k (a_k - mean a)(e_kj - mean e_j) / sum_k (a_k - mean a)^2

crosstalk is the largest |slope| from translation to rotation error (rad/m -> mrad/m) or
from rotation to translation error (m/rad -> mm/rad); interference is the largest |slope|
between different axes of one kind, in percent.

References
----------
*Eye-In-Hand Pose Estimation of Industrial Robots*, eqs. (3)-(6),
Table I, sec. IV-C.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

import numpy as np
from numpy.typing import ArrayLike, NDArray

from probrob.core.metrics import BiasStd, angle_error, bias_std_split, combine_rms, rms
from probrob.core.se3 import check_rigid

__all__ = ["joint_errors", "axis_angles", "orientation_errors", "ScenarioMetrics",
           "scenario_metrics", "TableOne", "table_one", "error_split", "coupling_slopes",
           "crosstalk", "interference_percent", "JOINT_ROWS", "TCP_ROWS"]

JOINT_ROWS = ("Joint_1", "Joint_2", "Joint_3", "Joint_4", "Joint_5", "Joint_6", "Joints")
TCP_ROWS = ("X", "Y", "Z", "TR", "Phi", "Psi", "Theta")


def _pair(estimate: ArrayLike, truth: ArrayLike, name: str, width: int | None = None):
    a = np.asarray(estimate, dtype=np.float64)
    b = np.asarray(truth, dtype=np.float64)
    if a.shape != b.shape or a.ndim != 2 or a.shape[0] < 1 or (width and a.shape[1] != width):
        want = f"(n_samples, {width})" if width else "(n_samples, n_components)"
        raise ValueError(f"{name}: expected estimate and truth of equal shape {want}, "
                         f"got {a.shape} and {b.shape}")
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
        raise ValueError(f"{name}: expected finite values, got NaN or inf")
    return a, b


def joint_errors(q_est: ArrayLike, q_true: ArrayLike) -> NDArray[np.float64]:
    """Joint errors q_hat_k - q_k wrapped to (-pi, pi], shape (n_samples, n_joints) (rad)."""
    a, b = _pair(q_est, q_true, "q_est/q_true")
    return angle_error(a, b)


def axis_angles(R: ArrayLike, R_ref: ArrayLike) -> NDArray[np.float64]:
    """Angles (Phi, Psi, Theta) between the x, y, z axes of R_k and of R_ref, (n, 3) rad.

    Phi_k = arccos(x_k . x_ref), Psi_k = arccos(y_k . y_ref), Theta_k = arccos(z_k . z_ref),
    the axes being the columns of the rotation matrices.

    Parameters
    ----------
    R : array_like of shape (n, 3, 3)
    R_ref : array_like of shape (3, 3)
    """
    R = np.asarray(R, dtype=np.float64)
    R_ref = np.asarray(R_ref, dtype=np.float64)
    if R.ndim != 3 or R.shape[1:] != (3, 3) or R_ref.shape != (3, 3):
        raise ValueError(f"R/R_ref: expected shapes (n, 3, 3) and (3, 3), got {R.shape} and "
                         f"{R_ref.shape}")
    cosines = np.einsum("kij,ij->kj", R, R_ref)          # column j of R_k . column j of R_ref
    return np.arccos(np.clip(cosines, -1.0, 1.0))


def orientation_errors(T_est: ArrayLike, T_true: ArrayLike,
                       R_ref: ArrayLike | None = None) -> NDArray[np.float64]:
    """Errors of (Phi, Psi, Theta), estimate minus truth, shape (n, 3) (rad).

    ``R_ref`` defaults to the true initial orientation ``T_true[0, :3, :3]``.
    """
    Te = check_rigid(T_est, "T_est")
    Tt = check_rigid(T_true, "T_true")
    if Te.shape != Tt.shape or Te.ndim != 3:
        raise ValueError(f"T_est/T_true: expected equal shapes (n, 4, 4), got {Te.shape} "
                         f"and {Tt.shape}")
    ref = Tt[0, :3, :3] if R_ref is None else np.asarray(R_ref, dtype=np.float64)
    return axis_angles(Te[:, :3, :3], ref) - axis_angles(Tt[:, :3, :3], ref)


@dataclass(frozen=True)
class ScenarioMetrics:
    """One column of Table I: one scenario's RMS errors (eq. 3).

    Attributes
    ----------
    n_samples : int
        n_x, the weight of this scenario in eq. (4).
    joint_rms_mrad : ndarray of shape (n_joints,)
    tcp_rms_mm : ndarray of shape (3,)
        X, Y, Z.
    orientation_rms_mrad : ndarray of shape (3,)
        Phi, Psi, Theta.
    """

    n_samples: int
    joint_rms_mrad: NDArray[np.float64]
    tcp_rms_mm: NDArray[np.float64]
    orientation_rms_mrad: NDArray[np.float64]

    @property
    def joints_mrad(self) -> float:
        """The "Joints" row: RMS over all joints (eq. 4, equal counts)."""
        return combine_rms(self.joint_rms_mrad)

    @property
    def tr_mm(self) -> float:
        """The "TR" row: RMS over X, Y, Z (eq. 4, equal counts)."""
        return combine_rms(self.tcp_rms_mm)

    def column(self) -> NDArray[np.float64]:
        """Values in the order ``JOINT_ROWS + TCP_ROWS`` (for 6 joints)."""
        return np.concatenate([self.joint_rms_mrad, [self.joints_mrad], self.tcp_rms_mm,
                               [self.tr_mm], self.orientation_rms_mrad])


def scenario_metrics(q_est: ArrayLike, q_true: ArrayLike, T_est: ArrayLike, T_true: ArrayLike,
                     R_ref: ArrayLike | None = None) -> ScenarioMetrics:
    """Table I's column for one scenario from estimated and true joints and flange poses.

    Parameters
    ----------
    q_est, q_true : array_like of shape (n, n_joints)
        Joints (rad): from the IK, and from the encoders.
    T_est, T_true : array_like of shape (n, 4, 4)
        Flange (TCP) poses in the base frame (m).
    R_ref : array_like of shape (3, 3), optional
        Reference of Phi, Psi, Theta (the true initial orientation by default).
    """
    e_q = joint_errors(q_est, q_true)
    Te = check_rigid(T_est, "T_est")
    Tt = check_rigid(T_true, "T_true")
    if Te.ndim != 3 or Te.shape != Tt.shape or Te.shape[0] != e_q.shape[0]:
        raise ValueError(f"T_est/T_true: expected shape ({e_q.shape[0]}, 4, 4) each, got "
                         f"{Te.shape} and {Tt.shape}")
    e_p = Te[:, :3, 3] - Tt[:, :3, 3]
    e_r = orientation_errors(Te, Tt, R_ref)
    return ScenarioMetrics(int(e_q.shape[0]), 1e3 * rms(e_q, axis=0), 1e3 * rms(e_p, axis=0),
                           1e3 * rms(e_r, axis=0))


@dataclass(frozen=True)
class TableOne:
    """The paper's Table I: rows ``JOINT_ROWS + TCP_ROWS``, columns scenarios + "Moves".

    Attributes
    ----------
    rows, columns : tuple of str
    values : ndarray of shape (n_rows, n_columns)
        mrad for joints and Phi / Psi / Theta, mm for X / Y / Z / TR.
    n_samples : tuple of int
        n_x per scenario column.
    """

    rows: tuple[str, ...]
    columns: tuple[str, ...]
    values: NDArray[np.float64]
    n_samples: tuple[int, ...]

    def __getitem__(self, key: tuple[str, str]) -> float:
        row, column = key
        return float(self.values[self.rows.index(row), self.columns.index(column)])

    def as_dict(self) -> dict[str, dict[str, float]]:
        """``{row: {column: value}}`` of plain floats (for the results JSON)."""
        return {r: {c: float(v) for c, v in zip(self.columns, self.values[i])}
                for i, r in enumerate(self.rows)}


def table_one(scenarios: Mapping[str, ScenarioMetrics]) -> TableOne:
    """Assemble Table I with the combined "Moves" column of eq. (4).

    Moves = sqrt((1/n) sum_x n_x Move_x^2),  n = sum_x n_x,  row by row (the "Joints" and
    "TR" rows of Moves are then the RMS over all pooled samples too).
    """
    if not scenarios:
        raise ValueError("scenarios: expected at least one scenario")
    names = tuple(scenarios)
    cols = [scenarios[n].column() for n in names]
    if len({c.size for c in cols}) != 1:
        raise ValueError("scenarios: expected the same number of joints in every scenario")
    values = np.stack(cols, axis=1)
    counts = np.array([scenarios[n].n_samples for n in names], dtype=np.float64)
    moves = np.sqrt(values ** 2 @ counts / counts.sum())                  # eq. (4)
    n_joints = cols[0].size - 8
    rows = tuple(f"Joint_{i + 1}" for i in range(n_joints)) + ("Joints",) + TCP_ROWS
    return TableOne(rows, names + ("Moves",), np.column_stack([values, moves]),
                    tuple(int(c) for c in counts))


def error_split(errors: ArrayLike, scale: float = 1.0) -> BiasStd:
    """RMS (3), mean error e_mu (5) and standard deviation e_sigma (6) per component.

    Parameters
    ----------
    errors : array_like of shape (n_samples,) or (n_samples, n_components)
        Errors f_hat_k - f_k.
    scale : float
        Unit factor applied first (1e3 for mm from m or mrad from rad).

    Returns
    -------
    BiasStd
        With ``ddof=1`` as in eq. (6). The paper's single figures ("mu_J = 16 mrad",
        "a standard deviation of 13.6 mrad in each joint") are averages over components:
        ``np.mean(np.abs(s.bias))`` and ``np.mean(s.std)``.
    """
    return bias_std_split(scale * np.asarray(errors, dtype=np.float64), ddof=1)


def coupling_slopes(active: ArrayLike, errors: ArrayLike) -> NDArray[np.float64]:
    """Least-squares slope (with intercept) of each error component on the active motion.

    Parameters
    ----------
    active : array_like of shape (n_samples,)
        The commanded (true) motion of the active axis, e.g. displacement along X (m) or
        the rotation angle (rad).
    errors : array_like of shape (n_samples,) or (n_samples, k)
        Error components (estimate - truth).

    Returns
    -------
    ndarray of shape (k,) (or float for 1-D errors)
        Error units per active unit.
    """
    a = np.asarray(active, dtype=np.float64)
    e = np.asarray(errors, dtype=np.float64)
    one = e.ndim == 1
    e = e[:, None] if one else e
    if a.ndim != 1 or e.ndim != 2 or e.shape[0] != a.size or a.size < 2:
        raise ValueError(f"active/errors: expected shapes (n,) and (n,) or (n, k) with n >= 2, "
                         f"got {a.shape} and {np.shape(errors)}")
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(e))):
        raise ValueError("active/errors: expected finite values, got NaN or inf")
    da = a - a.mean()
    var = float(da @ da)
    if not var > 1e-12 * max(1.0, float(np.abs(a).max()) ** 2):
        raise ValueError("active: expected a moving axis (its variance is zero)")
    slopes = da @ (e - e.mean(axis=0)) / var
    return float(slopes[0]) if one else slopes


def crosstalk(active: ArrayLike, errors: ArrayLike) -> float:
    """Largest |slope| of the other kind's error components on the active motion.

    For a pure translation along one axis: ``1e3 * crosstalk(displacement_m, rot_err_rad)``
    in mrad/m (paper: at most 34 mrad/m). For a pure rotation: ``1e3 *
    crosstalk(angle_rad, pos_err_m)`` in mm/rad (paper: about 14 mm/rad).
    """
    return float(np.max(np.abs(np.atleast_1d(coupling_slopes(active, errors)))))


def interference_percent(active: ArrayLike, errors: ArrayLike, active_index: int) -> float:
    """Largest |slope| (in %) of the *other* components of one kind on the active one.

    Parameters
    ----------
    active : array_like of shape (n_samples,)
        True motion of component ``active_index`` (e.g. joint i's angle, X displacement).
    errors : array_like of shape (n_samples, k)
        Errors of all k components of that kind (joints, or X / Y / Z, or Phi / Psi / Theta).
    active_index : int
        The column of ``errors`` that is the active axis itself (left out).

    Returns
    -------
    float
        Paper: 0.3 % (translation), 1.5 % (rotation), 12 % (joint 6 on joint 2, Move_J).
    """
    slopes = np.atleast_1d(coupling_slopes(active, errors))
    k = slopes.size
    if int(active_index) != active_index or not 0 <= active_index < k or k < 2:
        raise ValueError(f"active_index: expected an integer in [0, {k}) with k >= 2 "
                         f"components, got {active_index!r}")
    others = np.delete(slopes, int(active_index))
    return float(100.0 * np.max(np.abs(others)))
