"""Denavit-Hartenberg kinematic tables and forward kinematics.

Convention: **standard (distal) DH** (Denavit & Hartenberg 1955; Spong, Hutchinson and
Vidyasagar, *Robot Modeling and Control*, sec. 3.2). Link ``i`` (1-based) carries frame ``i``
at its distal end and

    A_i(q_i) = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i),   theta_i = q_i + theta_offset_i

    T_0n(q) = A_1(q_1) A_2(q_2) ... A_n(q_n)

so joint ``i`` turns about the z axis of frame ``i - 1`` (frame 0 is the robot base). All
joints are revolute. Lengths are in metres, angles in radians.

References
----------
J. Denavit, R. S. Hartenberg, "A kinematic notation for lower-pair mechanisms based on
matrices", J. Applied Mechanics 22(2), 215-221, 1955 (ref. [20] of *Eye-In-Hand Pose
Estimation of Industrial Robots*, the eye-in-hand lecture's paper).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

_EYE4 = np.eye(4)

__all__ = ["DHTable", "IRB120", "XARM6", "KUKA_IIWA", "DH_TABLES", "dh_transforms", "forward_kinematics", "link_frames",
           "within_limits"]


def _vector(values, name: str, n: int | None) -> NDArray[np.float64]:
    try:
        a = np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected a sequence of numbers, got {values!r}") from None
    if a.ndim != 1 or a.size == 0:
        raise ValueError(f"{name}: expected a 1-D sequence with one value per joint, "
                         f"got shape {a.shape}")
    if n is not None and a.size != n:
        raise ValueError(f"{name}: expected {n} values (one per joint, as in a), got {a.size}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: expected finite values, got NaN or inf")
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class DHTable:
    """A serial arm of revolute joints in standard DH parameters, with joint limits.

    Parameters
    ----------
    a : array_like of shape (n_joints,)
        Link lengths a_i along x_i (m).
    alpha : array_like of shape (n_joints,)
        Link twists alpha_i about x_i (rad).
    d : array_like of shape (n_joints,)
        Link offsets d_i along z_{i-1} (m).
    theta_offset : array_like of shape (n_joints,), optional
        theta_i = q_i + theta_offset_i (rad); zeros by default.
    lower, upper : array_like of shape (n_joints,), optional
        Joint limits (rad), ``lower <= upper``; unlimited (-inf, inf) when not given.
    names : sequence of str, optional
        Joint names (``joint_1`` ... by default).
    name : str
        Name of the arm.

    Raises
    ------
    ValueError
        Naming the field: wrong lengths, NaN or inf, ``lower > upper``, duplicate names.
    """

    a: NDArray[np.float64]
    alpha: NDArray[np.float64]
    d: NDArray[np.float64]
    theta_offset: NDArray[np.float64] | None = None
    lower: NDArray[np.float64] | None = None
    upper: NDArray[np.float64] | None = None
    names: tuple[str, ...] | None = None
    name: str = "arm"
    _reach: float = field(init=False, repr=False)
    _B: NDArray[np.float64] = field(init=False, repr=False)

    def __post_init__(self):
        a = _vector(self.a, "a", None)
        n = a.size
        alpha = _vector(self.alpha, "alpha", n)
        d = _vector(self.d, "d", n)
        offset = _vector(np.zeros(n) if self.theta_offset is None else self.theta_offset,
                         "theta_offset", n)
        lower = self._limit(self.lower, "lower", n, -np.inf)
        upper = self._limit(self.upper, "upper", n, np.inf)
        bad = np.flatnonzero(lower > upper)
        if bad.size:
            i = int(bad[0])
            raise ValueError(f"lower/upper: expected lower <= upper, got lower[{i}] = "
                             f"{lower[i]:.6g} > upper[{i}] = {upper[i]:.6g}")
        names = tuple(f"joint_{i + 1}" for i in range(n)) if self.names is None \
            else tuple(self.names)
        if len(names) != n or not all(isinstance(s, str) and s for s in names):
            raise ValueError(f"names: expected {n} non-empty strings, got {self.names!r}")
        if len(set(names)) != n:
            raise ValueError(f"names: expected distinct joint names, got {names}")
        for key, value in (("a", a), ("alpha", alpha), ("d", d), ("theta_offset", offset),
                           ("lower", lower), ("upper", upper), ("names", names)):
            object.__setattr__(self, key, value)
        # |p_n - p_1| <= sum_{i >= 2} |p_i - p_{i-1}| = sum_{i >= 2} sqrt(a_i^2 + d_i^2)
        object.__setattr__(self, "_reach", float(np.sum(np.hypot(a[1:], d[1:]))))
        # B_i = Tz(d_i) Tx(a_i) Rx(alpha_i), so that A_i = Rz(theta_i) B_i
        ca, sa = np.cos(alpha), np.sin(alpha)
        B = np.zeros((n, 4, 4))
        B[:, 0, 0] = 1.0
        B[:, 0, 3] = a
        B[:, 1, 1], B[:, 1, 2] = ca, -sa
        B[:, 2, 1], B[:, 2, 2] = sa, ca
        B[:, 2, 3] = d
        B[:, 3, 3] = 1.0
        B.setflags(write=False)
        object.__setattr__(self, "_B", B)

    @staticmethod
    def _limit(values, name: str, n: int, default: float) -> NDArray[np.float64]:
        if values is None:
            out = np.full(n, default)
            out.setflags(write=False)
            return out
        a = np.asarray(values, dtype=np.float64)
        if a.shape != (n,):
            raise ValueError(f"{name}: expected {n} values (one per joint), got shape {a.shape}")
        if np.any(np.isnan(a)):
            raise ValueError(f"{name}: expected numbers (inf allowed), got NaN")
        a = a.copy()
        a.setflags(write=False)
        return a

    @property
    def n_joints(self) -> int:
        """Number of joints n."""
        return int(self.a.size)

    @property
    def limits(self) -> NDArray[np.float64]:
        """Joint limits as an array of shape (n_joints, 2): columns lower, upper (rad)."""
        return np.stack([self.lower, self.upper], axis=1)

    @property
    def reach(self) -> float:
        """An upper bound on the distance from the origin of frame 1 to the flange (m)."""
        return self._reach

    def check_q(self, q: ArrayLike, name: str = "q") -> NDArray[np.float64]:
        """``q`` as a float array of shape (n_joints,) or (m, n_joints), or ValueError."""
        a = np.asarray(q, dtype=np.float64)
        if a.ndim not in (1, 2) or a.shape[-1] != self.n_joints:
            raise ValueError(f"{name}: expected shape ({self.n_joints},) or "
                             f"(m, {self.n_joints}), got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"{name}: expected finite joint angles, got NaN or inf")
        return a

    def clip(self, q: ArrayLike) -> NDArray[np.float64]:
        """Project ``q`` onto the joint-limit box, ``min(max(q, lower), upper)``."""
        return np.clip(self.check_q(q), self.lower, self.upper)


def within_limits(dh: DHTable, q: ArrayLike, atol: float = 1e-9):
    """Whether ``lower - atol <= q <= upper + atol`` for all joints (bool or (m,) bools)."""
    a = dh.check_q(q)
    ok = np.all((a >= dh.lower - atol) & (a <= dh.upper + atol), axis=-1)
    return bool(ok) if ok.ndim == 0 else ok


def dh_transforms(dh: DHTable, q: ArrayLike) -> NDArray[np.float64]:
    """The link transforms A_i(q_i) = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i).

    Parameters
    ----------
    dh : DHTable
    q : array_like of shape (n_joints,) or (m, n_joints)

    Returns
    -------
    ndarray of shape (n_joints, 4, 4) or (m, n_joints, 4, 4)
        ``A[..., i, :, :]`` maps frame i+1 into frame i (0-based i)::

            [[ct, -st ca,  st sa, a ct],
             [st,  ct ca, -ct sa, a st],
             [ 0,     sa,     ca,    d],
             [ 0,      0,      0,    1]]
    """
    return _dh_transforms(dh, dh.check_q(q))


def _dh_transforms(dh: DHTable, qa: NDArray[np.float64]) -> NDArray[np.float64]:
    """:func:`dh_transforms` without input checks (for the IK inner loop).

    A_i = Rz(theta_i) B_i with the constant B_i = Tz(d_i) Tx(a_i) Rx(alpha_i): only the first
    two rows depend on theta, as rows (ct B_0 - st B_1, st B_0 + ct B_1).
    """
    theta = qa + dh.theta_offset
    ct, st = np.cos(theta)[..., None], np.sin(theta)[..., None]
    B = dh._B
    A = B.copy() if qa.ndim == 1 else np.broadcast_to(B, qa.shape + (4, 4)).copy()
    A[..., 0, :] = ct * B[:, 0] - st * B[:, 1]
    A[..., 1, :] = st * B[:, 0] + ct * B[:, 1]
    return A


def link_frames(dh: DHTable, q: ArrayLike) -> NDArray[np.float64]:
    """All frames T_0i = A_1 ... A_i for i = 0 .. n (T_00 = I, the base).

    Parameters
    ----------
    dh : DHTable
    q : array_like of shape (n_joints,) or (m, n_joints)

    Returns
    -------
    ndarray of shape (n_joints + 1, 4, 4) or (m, n_joints + 1, 4, 4)
        ``frames[..., 0]`` is the base, ``frames[..., -1]`` the flange.
    """
    return _link_frames(dh, dh.check_q(q))


def _link_frames(dh: DHTable, qa: NDArray[np.float64]) -> NDArray[np.float64]:
    """:func:`link_frames` without input checks (for the IK inner loop)."""
    A = _dh_transforms(dh, qa)
    n = dh.n_joints
    frames = np.empty(A.shape[:-3] + (n + 1, 4, 4))
    if qa.ndim == 1:                                     # the IK hot path: no ellipses
        frames[0] = _EYE4
        for i in range(n):                               # T_0(i+1) = T_0i A_(i+1)
            np.matmul(frames[i], A[i], out=frames[i + 1])
        return frames
    frames[..., 0, :, :] = np.eye(4)
    for i in range(n):
        frames[..., i + 1, :, :] = frames[..., i, :, :] @ A[..., i, :, :]
    return frames


def forward_kinematics(dh: DHTable, q: ArrayLike) -> NDArray[np.float64]:
    """Flange pose in the base frame, T_0n(q) = A_1(q_1) ... A_n(q_n).

    Parameters
    ----------
    dh : DHTable
    q : array_like of shape (n_joints,) or (m, n_joints)

    Returns
    -------
    ndarray of shape (4, 4) or (m, 4, 4)

    Examples
    --------
    >>> T = forward_kinematics(IRB120, [0, 0, 0, 0, 0, 0])
    >>> [round(float(v), 3) for v in T[:3, 3]]
    [0.374, 0.0, 0.63]
    """
    A = dh_transforms(dh, q)
    T = A[..., 0, :, :]
    for i in range(1, dh.n_joints):
        T = T @ A[..., i, :, :]
    return T


_DEG = np.pi / 180.0

#: The ABB IRB 120-3/0.58 in standard DH parameters, base frame at the foot of axis 1
#: (ABB's base coordinate system, z up, x forward), flange frame = ROS-Industrial ``tool0``
#: (z out of the flange; at q = 0 it points along base +x and x_flange along base -z).
#:
#: ============  =======  ==========  =======  ============  ==================
#: joint         a (m)    alpha       d (m)    theta_offset  limits (deg)
#: ============  =======  ==========  =======  ============  ==================
#: 1             0        -pi/2       0.290    0             -165 .. +165
#: 2             0.270    0           0        -pi/2         -110 .. +110
#: 3             0.070    -pi/2       0        0             -110 .. +70
#: 4             0        +pi/2       0.302    0             -160 .. +160
#: 5             0        -pi/2       0        0             -120 .. +120
#: 6             0        0           0.072    pi            -400 .. +400
#: ============  =======  ==========  =======  ============  ==================
#:
#: Joint angles and signs are ABB's (and the ROS-Industrial URDF's): at q = 0 the upper arm
#: is vertical, the forearm horizontal and the flange centre is at (0.374, 0, 0.630) m.
#:
#: Sources: ROS-Industrial's ``abb_irb120_support/urdf/irb120_3_58_macro.xacro``
#: (github.com/ros-industrial/abb; joint origins 0.29, 0.27, 0.07, 0.302, 0.072 m, axes z, y,
#: y, x, y, x; limits +-2.87979, +-1.91986, -1.91986/+1.22173, +-2.79253, +-2.094395,
#: +-6.98132 rad), which encodes the dimensions and axis working ranges of ABB's *Product
#: specification IRB 120* (3HAC035960-001); the same lengths appear in the DH table of
#: M. Gaudreault, A. Joubair, I. Bonev, "Self-calibration of an industrial robot using a
#: novel affordable 3D measuring device", Sensors 18(10), 3380, 2018. Axis 3's range is
#: -110 .. +70 deg there (not -90 .. +70). ``tests/geometry/test_dh.py`` checks this table
#: against that URDF's joint chain.
IRB120 = DHTable(
    a=[0.0, 0.270, 0.070, 0.0, 0.0, 0.0],
    alpha=[-np.pi / 2, 0.0, -np.pi / 2, np.pi / 2, -np.pi / 2, 0.0],
    d=[0.290, 0.0, 0.0, 0.302, 0.0, 0.072],
    theta_offset=[0.0, -np.pi / 2, 0.0, 0.0, 0.0, np.pi],
    lower=np.array([-165.0, -110.0, -110.0, -160.0, -120.0, -400.0]) * _DEG,
    upper=np.array([165.0, 110.0, 70.0, 160.0, 120.0, 400.0]) * _DEG,
    names=tuple(f"joint_{i}" for i in range(1, 7)),
    name="ABB IRB 120-3/0.58",
)


# The URDF of pybullet_data's xArm 6 twists its joint frames by +-1.5708 rad (not pi/2);
# the table keeps that value so that it reproduces the URDF to 1e-6, and splits the URDF's
# offsets along y (0.3425 m before joint 4, 0.097 m before joint 6), which follow those
# twists, into d_{i+1} = y sin(1.5708) and the 1.3 um residue d_i = -y cos(1.5708) sin(1.5708).
_XA = 1.5708
_XB = float(np.arctan2(0.2845, 0.0535))                 # joint 3 offset (0.0535, -0.2845) m

#: UFactory xArm 6 as in ``pybullet_data/xarm/xarm6_robot.urdf``, standard DH, base frame =
#: the URDF's ``link_base``, flange frame = the URDF's ``link6`` (no offset between them).
#:
#: ============  ==================  ==========  ==================  ============
#: joint         a (m)               alpha       d (m)               theta_offset
#: ============  ==================  ==========  ==================  ============
#: 1             0                   -1.5708     0.267               0
#: 2             0.28949 (hypot)     0           0                   -1.38496
#: 3             0.0775              -1.5708     1.26e-6             +1.38496
#: 4             0                   +1.5708     0.3425              0
#: 5             0.076               -1.5708     3.6e-7              0
#: 6             0                   0           0.097               0
#: ============  ==================  ==========  ==================  ============
#:
#: Limits are the URDF's (rad). The same table (with pi/2) is UFactory's published xArm 6
#: DH table. ``tests/arm/test_other_arms.py`` checks it against pybullet's FK of the URDF.
XARM6 = DHTable(
    a=[0.0, float(np.hypot(0.0535, 0.2845)), 0.0775, 0.0, 0.076, 0.0],
    alpha=[-_XA, 0.0, -_XA, _XA, -_XA, 0.0],
    d=[0.267, 0.0, -0.3425 * np.cos(_XA) * np.sin(_XA), 0.3425 * np.sin(_XA),
       -0.097 * np.cos(_XA) * np.sin(_XA), 0.097 * np.sin(_XA)],
    theta_offset=[0.0, -_XB, _XB, 0.0, 0.0, 0.0],
    lower=[-6.28318530718, -2.059, -3.927, -6.28318530718, -1.69297, -6.28318530718],
    upper=[6.28318530718, 2.0944, 0.19198, 6.28318530718, 3.14159265359, 6.28318530718],
    names=tuple(f"joint{i}" for i in range(1, 7)),
    name="UFactory xArm 6 (pybullet_data)",
)

_IIWA_LIMIT = np.array([2.96705972839, 2.09439510239, 2.96705972839, 2.09439510239,
                        2.96705972839, 2.09439510239, 3.05432619099])

#: KUKA LBR iiwa 7 R800 as in ``pybullet_data/kuka_iiwa/model.urdf`` (7 DoF), standard DH:
#: a = 0, alpha = (-, +, +, -, -, +, 0) pi/2, d = (0.36, 0, 0.42, 0, 0.40, 0, 0.081) m
#: (0.1575 + 0.2025, 0.2045 + 0.2155, 0.1845 + 0.2155), no theta offsets; base frame = the
#: URDF's ``lbr_iiwa_link_0``, flange frame = ``lbr_iiwa_link_7`` (no offset between them).
#: Limits are the URDF's (+-170, +-120, +-170, +-120, +-170, +-120, +-175 deg).
KUKA_IIWA = DHTable(
    a=[0.0] * 7,
    alpha=np.array([-1, 1, 1, -1, -1, 1, 0]) * (np.pi / 2),
    d=[0.36, 0.0, 0.42, 0.0, 0.40, 0.0, 0.081],
    lower=-_IIWA_LIMIT,
    upper=_IIWA_LIMIT,
    names=tuple(f"lbr_iiwa_joint_{i}" for i in range(1, 8)),
    name="KUKA LBR iiwa 7 R800 (pybullet_data)",
)

#: The tables by the keyword of a world file's ``[arm_cell] dh``.
DH_TABLES = {"irb120": IRB120, "xarm6": XARM6, "kuka_iiwa": KUKA_IIWA}
