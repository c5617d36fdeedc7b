"""Closed-form IK of 6R arms with a spherical wrist in the IRB 120's DH layout (Pieper).

An independent check of the eye-in-hand lecture's LM solvers (:mod:`probrob.arm.ik`), the
recovery's way to reach a calibration view, and a way to list every branch (shoulder front /
back, elbow up / down, wrist flip: up to 8, more where axis 6's +-400 deg range holds two
turns). The table must have the IRB 120's structure: twists (-pi/2, 0, -pi/2, pi/2, -pi/2,
0), d2 = d3 = d5 = 0, a4 = a5 = a6 = 0 (a1, d1, a2, a3, d4, d6 and the offsets free).

Derivation (standard DH, theta_i = q_i + offset_i):

* wrist centre p_w = p_6 - d6 z_6;
* theta_1 = atan2(p_wy, p_wx) or that + pi; in frame 1 the wrist centre is
  (X, Y, 0) = A_1(theta_1)^-1 p_w with
  X = a2 c2 + a3 c23 - d4 s23,  Y = a2 s2 + a3 s23 + d4 c23;
* with L = |(a3, d4)| and phi = atan2(d4, a3):
  cos(theta_3 + phi) = (X^2 + Y^2 - a2^2 - L^2) / (2 a2 L)   (two signs: the elbow),
  theta_2 = atan2(Y, X) - atan2(L sin(theta_3 + phi), a2 + L cos(theta_3 + phi));
* the wrist: R_36 = R_03' R_06 = Rz(theta_4) Ry(-theta_5) Rz(theta_6) (since
  Rx(pi/2) Rz(t) Rx(-pi/2) = Ry(-t)), a ZYZ Euler decomposition, and its flip
  (theta_4 + pi, -theta_5, theta_6 + pi).

References
----------
D. L. Pieper, "The kinematics of manipulators under computer control", PhD thesis,
Stanford, 1968; B. Siciliano et al., *Robotics: Modelling, Planning and Control*, sec. 2.12.
"""

from __future__ import annotations

import warnings

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from probrob.core.se3 import check_rigid
from probrob.geometry.dh import DHTable, dh_transforms, forward_kinematics

__all__ = ["analytic_ik", "check_spherical_wrist_layout"]

_ALPHA = np.array([-np.pi / 2, 0.0, -np.pi / 2, np.pi / 2, -np.pi / 2, 0.0])
_TWO_PI = 2 * np.pi


def check_spherical_wrist_layout(dh: DHTable) -> None:
    """Raise ``ValueError`` unless ``dh`` has the layout :func:`analytic_ik` solves."""
    if dh.n_joints != 6:
        raise ValueError(f"dh: expected 6 joints, got {dh.n_joints}")
    if not np.allclose(dh.alpha, _ALPHA, atol=1e-12):
        raise ValueError(f"dh: expected twists alpha = (-pi/2, 0, -pi/2, pi/2, -pi/2, 0), "
                         f"got {np.round(dh.alpha, 6).tolist()}")
    if np.any(np.abs(dh.d[[1, 2, 4]]) > 1e-12) or np.any(np.abs(dh.a[3:]) > 1e-12):
        raise ValueError("dh: expected d2 = d3 = d5 = 0 and a4 = a5 = a6 = 0 (a spherical wrist)")
    if dh.a[1] <= 0 or np.hypot(dh.a[2], dh.d[3]) <= 0:
        raise ValueError("dh: expected a positive upper-arm length a2 and forearm |(a3, d4)|")


def _turns_within(q: NDArray[np.float64], lo: NDArray[np.float64], hi: NDArray[np.float64]
                  ) -> list[NDArray[np.float64]]:
    """Every q + 2 pi k (per joint, k integer) inside [lo, hi]; [] when a joint has none."""
    options = []
    for v, a, b in zip(q, lo, hi):
        a_, b_ = max(a, v - 4 * _TWO_PI), min(b, v + 4 * _TWO_PI)   # unlimited: a few turns
        ks = np.arange(np.ceil((a_ - v) / _TWO_PI - 1e-12), np.floor((b_ - v) / _TWO_PI + 1e-12) + 1)
        if ks.size == 0:
            return []
        options.append(v + _TWO_PI * ks if np.isfinite(a) and np.isfinite(b)
                       else np.array([v + _TWO_PI * ks[np.argmin(np.abs(v + _TWO_PI * ks))]]))
    grids = np.meshgrid(*options, indexing="ij")
    return list(np.stack([g.ravel() for g in grids], axis=1))


def analytic_ik(dh: DHTable, target: ArrayLike, *, within_limits: bool = True,
                atol: float = 1e-9) -> NDArray[np.float64]:
    """All joint solutions of FK(q) = target, in closed form.

    Parameters
    ----------
    dh : DHTable
        With the IRB 120's layout (:func:`check_spherical_wrist_layout`).
    target : array_like of shape (4, 4)
        Flange pose in the base frame.
    within_limits : bool
        Keep only solutions inside the joint limits, each joint wrapped by 2 pi into its
        range in every way it fits (axis 6 of the IRB 120 can take two turns); otherwise
        every angle in (-pi, pi] plus offsets.
    atol : float
        A branch is kept when its FK matches ``target`` within ``atol`` (singular or
        unreachable branches drop out).

    Returns
    -------
    ndarray of shape (k, 6)
        k = 0 when the target is out of reach (or only reachable outside the limits).
    """
    check_spherical_wrist_layout(dh)
    T = check_rigid(target, "target")
    if T.shape != (4, 4):
        raise ValueError(f"target: expected one 4x4 transform, got shape {T.shape}")
    a2, a3, d4, d6 = dh.a[1], dh.a[2], dh.d[3], dh.d[5]
    off = dh.theta_offset
    p_w = T[:3, 3] - d6 * T[:3, 2]                                   # wrist centre
    L, phi = np.hypot(a3, d4), np.arctan2(d4, a3)
    base = np.arctan2(p_w[1], p_w[0]) if np.hypot(p_w[0], p_w[1]) > 1e-12 else 0.0
    solutions = []
    for theta1 in (base, base + np.pi):
        A1 = dh_transforms(dh, np.r_[theta1 - off[0], np.zeros(5)])[0]
        X, Y, _ = (np.linalg.inv(A1) @ np.r_[p_w, 1.0])[:3]
        c = (X * X + Y * Y - a2 * a2 - L * L) / (2 * a2 * L)
        if abs(c) > 1 + 1e-12:
            continue                                                 # out of reach
        c = float(np.clip(c, -1.0, 1.0))
        for elbow in (np.arccos(c), -np.arccos(c)):
            theta3 = elbow - phi
            theta2 = np.arctan2(Y, X) - np.arctan2(L * np.sin(elbow), a2 + L * np.cos(elbow))
            q123 = np.array([theta1, theta2, theta3]) - off[:3]
            R03 = forward_kinematics(_first_three(dh), q123)[:3, :3]
            R36 = R03.T @ T[:3, :3]
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", UserWarning)            # gimbal lock: theta5 = 0
                t4, b, t6 = Rotation.from_matrix(R36).as_euler("ZYZ")
            for theta4, theta5, theta6 in ((t4, -b, t6), (t4 + np.pi, b, t6 + np.pi)):
                q = np.r_[q123, np.array([theta4, theta5, theta6]) - off[3:]]
                q = (q + np.pi) % _TWO_PI - np.pi                      # (-pi, pi]
                if np.abs(forward_kinematics(dh, q) - T).max() <= atol:
                    solutions.append(q)
    if within_limits:
        inside = [v for q in solutions for v in _turns_within(q, dh.lower, dh.upper)]
        solutions = inside
    if not solutions:
        return np.empty((0, 6))
    return np.unique(np.round(np.array(solutions), 12), axis=0)


def _first_three(dh: DHTable) -> DHTable:
    return DHTable(a=dh.a[:3], alpha=dh.alpha[:3], d=dh.d[:3], theta_offset=dh.theta_offset[:3])
