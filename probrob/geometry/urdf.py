"""A URDF of a DH arm (text only), for the simulation layer to load.

Standard DH chains as T_0n = Rz(q_1) C_1 Rz(q_2) C_2 ... Rz(q_n) C_n with the constant
C_i = Rz(theta_offset_i) Tz(d_i) Tx(a_i) Rx(alpha_i). URDF applies a joint's rotation after
its fixed origin, so the URDF groups the product as

    [Rz(q_1)] [C_1 Rz(q_2)] ... [C_{n-1} Rz(q_n)] [C_n]

joint i has origin C_{i-1} (identity for joint 1) and axis z; a fixed joint with origin C_n
carries the ``flange`` link, whose frame is the DH flange frame of
:func:`probrob.geometry.dh.forward_kinematics`. Link frames in between are not the DH frames
(each sits on its joint axis). Each link gets a cylinder from its origin to the next joint
(visual and collision) and a small inertia, enough for PyBullet with a fixed base.
"""

from __future__ import annotations

import warnings
from xml.sax.saxutils import quoteattr

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial.transform import Rotation

from probrob.geometry.dh import DHTable

__all__ = ["dh_to_urdf", "IRB120_MAX_SPEED"]

#: IRB 120 axis speeds (rad/s): 250, 250, 250, 320, 320, 420 deg/s (ABB product
#: specification, as in ROS-Industrial's URDF).
IRB120_MAX_SPEED = np.radians([250.0, 250.0, 250.0, 320.0, 320.0, 420.0])


def _origin(T: np.ndarray) -> str:
    """``<origin>`` of T: URDF rpy is fixed-axis, R = Rz(yaw) Ry(pitch) Rx(roll) (scipy "xyz")."""
    xyz = " ".join(f"{v:.12g}" for v in T[:3, 3])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)         # gimbal lock: still exact
        angles = Rotation.from_matrix(T[:3, :3]).as_euler("xyz")
    rpy = " ".join(f"{v:.12g}" for v in angles)
    return f'<origin xyz="{xyz}" rpy="{rpy}"/>'


def _cylinder(p: np.ndarray, radius: float, colour: str) -> str:
    """A cylinder from the link origin to p (along z, rotated onto p)."""
    length = float(np.linalg.norm(p))
    if length < 1e-6:
        return ""
    z = p / length
    R = Rotation.align_vectors([z], [[0.0, 0.0, 1.0]])[0].as_matrix()
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, p / 2
    geom = f'<geometry><cylinder radius="{radius:.6g}" length="{length:.12g}"/></geometry>'
    return (f"    <visual>{_origin(T)}{geom}<material name={quoteattr(colour)}/></visual>\n"
            f"    <collision>{_origin(T)}{geom}</collision>\n")


def _link(name: str, body: str, mass: float) -> str:
    inertia = f"{mass * 1e-3:.6g}"
    return (f"  <link name={quoteattr(name)}>\n"
            f'    <inertial><mass value="{mass:.6g}"/><origin xyz="0 0 0" rpy="0 0 0"/>'
            f'<inertia ixx="{inertia}" ixy="0" ixz="0" iyy="{inertia}" iyz="0" izz="{inertia}"/>'
            f"</inertial>\n{body}  </link>\n")


def dh_to_urdf(dh: DHTable, *, name: str | None = None, radius: float = 0.04,
               max_speed: ArrayLike | None = None, effort: float = 100.0,
               link_mass: float = 1.0) -> str:
    """The URDF (XML text) of ``dh``: links ``base_link``, ``link_1`` .. ``link_n``, ``flange``.

    Parameters
    ----------
    dh : DHTable
        Its limits become the joints' ``lower``/``upper`` (an unlimited joint becomes
        ``continuous``).
    name : str, optional
        Robot name (``dh.name`` by default).
    radius : float
        Radius of the link cylinders (m).
    max_speed : array_like of shape (n_joints,), optional
        Joint speed limits (rad/s), ``velocity`` in the URDF (3.0 by default).
    effort : float
        Joint effort limit (N m).
    link_mass : float
        Mass of each link (kg); the inertia is a small sphere-like diagonal.

    Returns
    -------
    str
        Joint names are ``dh.names``.
    """
    n = dh.n_joints
    speed = np.full(n, 3.0) if max_speed is None else np.asarray(max_speed, dtype=np.float64)
    if speed.shape != (n,) or not np.all(np.isfinite(speed) & (speed > 0)):
        raise ValueError(f"max_speed: expected {n} positive speeds (rad/s), got {max_speed!r}")
    for key, v in (("radius", radius), ("effort", effort), ("link_mass", link_mass)):
        if not (np.isfinite(v) and v > 0):
            raise ValueError(f"{key}: expected a positive number, got {v!r}")
    C = []                                               # C_i = Rz(offset) Tz(d) Tx(a) Rx(alpha)
    for i in range(n):
        Rz = np.eye(4)
        Rz[:3, :3] = Rotation.from_euler("z", dh.theta_offset[i]).as_matrix()
        C.append(Rz @ dh._B[i])
    links = ["base_link"] + [f"link_{i + 1}" for i in range(n)]
    parts = [f"<?xml version=\"1.0\"?>\n<robot name={quoteattr(name or dh.name)}>\n",
             '  <material name="grey"><color rgba="0.6 0.6 0.6 1"/></material>\n',
             '  <material name="orange"><color rgba="0.95 0.45 0.1 1"/></material>\n',
             _link("base_link", _cylinder(np.array([0.0, 0.0, max(dh.d[0], 0.05) * 0.5]),
                                          1.5 * radius, "grey"), 5.0 * link_mass)]
    for i in range(n):
        body = _cylinder(C[i][:3, 3], radius, "orange")
        parts.append(_link(links[i + 1], body, link_mass))
        origin = np.eye(4) if i == 0 else C[i - 1]
        lo, hi = dh.lower[i], dh.upper[i]
        limited = np.isfinite(lo) and np.isfinite(hi)
        limit = (f'<limit lower="{lo:.12g}" upper="{hi:.12g}" effort="{effort:.6g}" '
                 f'velocity="{speed[i]:.6g}"/>' if limited else
                 f'<limit effort="{effort:.6g}" velocity="{speed[i]:.6g}"/>')
        parts.append(f"  <joint name={quoteattr(dh.names[i])} "
                     f"type=\"{'revolute' if limited else 'continuous'}\">\n"
                     f"    <parent link={quoteattr(links[i])}/><child link={quoteattr(links[i + 1])}/>\n"
                     f"    {_origin(origin)}<axis xyz=\"0 0 1\"/>{limit}\n  </joint>\n")
    parts.append(_link("flange", "", 0.01 * link_mass))
    parts.append(f'  <joint name="flange_joint" type="fixed">\n'
                 f"    <parent link={quoteattr(links[-1])}/><child link=\"flange\"/>\n"
                 f"    {_origin(C[-1])}\n  </joint>\n</robot>\n")
    return "".join(parts)
