"""Exercise lm_step: the Levenberg-Marquardt step of the eye-in-hand arm's inverse kinematics.

The camera on the flange of an ABB IRB 120 tells where the flange is, T_D (4x4, base frame);
the joint angles q that put it there come from inverse kinematics. *Eye-In-Hand Pose
Estimation of Industrial Robots* (sec. II-C) iterates from the current
joints q_C with the error vector of eq. (2)

    Delta_e = vec(T_D^-1 T_C(q_C) - I)              (12 entries; probrob.arm.kernels.matrix_error)

and its Jacobian J = d Delta_e / d q_C (k x n; ``probrob.arm.kernels.matrix_error_jacobian``).
The Levenberg-Marquardt step, eq. (1), is

    Delta_q = (J' J + lambda I)^-1 J' Delta_e

with the damping lambda >= 0 (I is n x n). Delta_e is a residual (model minus target), so the
solver *subtracts* the step: q_C <- q_C - Delta_q.

Two limits explain the damping. With lambda = 0 and J of full column rank it is the
Gauss-Newton step, the least-squares solution of J Delta_q = Delta_e, which solves a linear
problem in one step. With lambda large it is a short gradient step, Delta_q ~ J' Delta_e /
lambda, that stays finite where J'J is singular (a wrist singularity of the arm, or fewer
error entries than joints). The same step is the least-squares solution of the stacked system

    [J; sqrt(lambda) I] Delta_q = [Delta_e; 0]

which is one way to check your answer. Linearising a nonlinear function by its Jacobian is
the step behind the extended Kalman filter and GraphSLAM's iterations (Thrun, Burgard & Fox,
*Probabilistic Robotics*, 2005, sec. 3.3 and ch. 11); here it is a deterministic solver.

Solve the linear system (``np.linalg.solve``); do not form an explicit inverse.

What the tests check
--------------------
* the shape (n,) and agreement with probrob's ``probrob.arm.kernels.lm_step``;
* agreement with the stacked least-squares problem above (``scipy.linalg.lstsq``);
* lambda = 0: Gauss-Newton, the exact solution of a consistent linear system;
* large lambda: the gradient step J' Delta_e / lambda; the step shrinks as lambda grows;
* a rank-deficient J (more joints than error entries) gives a finite step for lambda > 0;
* on the IRB 120, q - Delta_q reduces the error of eq. (2), and iterating reaches the target;
* the inputs are not changed; mismatched shapes raise ``ValueError``.

Run ``probrob exercise check lm_step DIR`` to grade your file ``DIR/lm_step.py``.
"""

import numpy as np


def lm_step(J, Delta_e, lam):
    """Levenberg-Marquardt step, eq. (1): Delta_q = (J'J + lam I)^-1 J' Delta_e.

    Parameters
    ----------
    J : ndarray of shape (k, n)
        Jacobian of the error vector with respect to the n joints.
    Delta_e : ndarray of shape (k,)
        Error vector (model minus target).
    lam : float
        Damping factor lambda >= 0.

    Returns
    -------
    Delta_q : ndarray of shape (n,)
        The step; the new joints are q_C - Delta_q.

    Raises
    ------
    ValueError
        If the shapes of J and Delta_e do not match.
    """
    raise NotImplementedError("write lm_step (see the module docstring)")
