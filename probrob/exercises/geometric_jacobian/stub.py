"""Exercise geometric_jacobian: the analytic geometric Jacobian of a serial arm in DH form.

The inverse kinematics of the eye-in-hand arm (*Eye-In-Hand Pose Estimation of Industrial
Robots*, eq. 1) needs the Jacobian of the flange pose with respect to the joints. For a serial arm of revolute joints
in standard Denavit-Hartenberg parameters (``probrob.geometry.dh``: frame i sits at the distal end
of link i, joint i turns about the z axis of frame i - 1) the geometric Jacobian J(q), of
shape (6, n), maps joint rates to the flange's linear and angular velocity, both in base
coordinates:

    [v; w] = J(q) dq/dt

and its column i is, for revolute joint i (Spong, Hutchinson & Vidyasagar, *Robot Modeling
and Control*, sec. 4.6),

    J_i = [ z_{i-1} x (p_n - p_{i-1}) ;  z_{i-1} ]

with z_{i-1} and p_{i-1} the z axis (third column of the rotation) and origin of frame i - 1
in the base frame (frame 0 is the base: z_0 = (0, 0, 1), p_0 = 0), and p_n the flange
origin. ``probrob.geometry.dh.link_frames(dh, q)`` returns the n + 1 frames T_00 = I, T_01, ...,
T_0n (shape (n + 1, 4, 4)); the forward kinematics is ``forward_kinematics(dh, q)`` = T_0n.

The Jacobian is the linearisation of the kinematics: to first order a small joint change dq
moves the flange origin by J[:3] dq and turns it by the rotation vector J[3:] dq. The same
first-order Taylor expansion linearises the motion and measurement models of the extended
Kalman filter (Thrun, Burgard & Fox, *Probabilistic Robotics*, 2005, sec. 3.3), and getting
an analytic Jacobian right is checked the same way there: against central differences

    J_i ~ (f(q + h e_i) - f(q - h e_i)) / 2h,

for the rotation with the rotation vector of R(q + h e_i) R(q - h e_i)'.

Only q of shape (n,) is graded (the library also accepts a batch (m, n)).

What the tests check
--------------------
* the shape (6, n) and agreement with probrob's ``probrob.geometry.jacobian.geometric_jacobian``
  and ``numerical_jacobian`` on the ABB IRB 120;
* agreement with the tests' own central differences of the forward kinematics;
* the closed form of a planar two-link arm;
* angular rows are unit joint axes, the first is the base z axis;
* rank 5 at the wrist singularity (q_5 = 0), rank 6 away from it;
* ``ValueError`` for a q of the wrong length or with NaN; q is not changed.

Run ``probrob exercise check geometric_jacobian DIR`` to grade ``DIR/geometric_jacobian.py``.
"""

import numpy as np

from probrob.geometry.dh import forward_kinematics, link_frames  # noqa: F401


def geometric_jacobian(dh, q):
    """Analytic geometric Jacobian J(q) of the flange in the base frame.

    Parameters
    ----------
    dh : probrob.geometry.dh.DHTable
        The arm (``probrob.geometry.dh.IRB120`` for the paper's robot).
    q : array_like of shape (n_joints,)
        Joint angles (rad).

    Returns
    -------
    J : ndarray of shape (6, n_joints)
        Rows v_x, v_y, v_z (flange origin velocity), then w_x, w_y, w_z (angular velocity),
        both in base coordinates.

    Raises
    ------
    ValueError
        If q does not have one finite value per joint (``dh.check_q(q)`` does this).
    """
    raise NotImplementedError("write geometric_jacobian (see the module docstring)")
