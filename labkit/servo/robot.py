r"""From a camera twist to joint velocities: frames, damped least squares, limits.

A servo law (:mod:`labkit.servo.laws`) returns the camera's velocity *relative to the target*
:math:`v_c = (v, \omega)` in the camera frame C. What the arm must do depends on where the
camera is.

Eye-in-hand (camera on the hand, ``T_7C`` fixed, the target still). The camera itself moves
with :math:`v_c`; the tool point P_7 is rigidly attached, so in the base frame

.. math::

    \omega_B = R_{BC}\,\omega, \qquad
    v_{7,B} = R_{BC}\,v + \omega_B \times (p_{B7} - p_{BC}),
    \qquad T_{BC} = T_{B7}\,T_{7C}

Eye-to-hand (camera fixed, ``T_BC``; the target -- a marker plate or the gripper -- moves
with the tool). A camera twist relative to the target is the same as the target moving with
the opposite twist in front of a still camera: a point P of the tool, at :math:`P_C` in
the camera frame, must move as :math:`\dot P_C = -v - \omega \times P_C`, so

.. math::

    \omega_B = -R_{BC}\,\omega, \qquad v_{7,B} = R_{BC}\,(-v - \omega \times P_{7,C})

(Chaumette & Hutchinson 2007, Part II, section on eye-to-hand systems). Both use the
controller's *belief* of ``T_7C`` or ``T_BC``: an extrinsic calibration error rotates the
commanded velocity, which the closed loop corrects because the goal is defined in the image.

Joint velocities come from the geometric Jacobian of the tool point
(``arm.jacobian(q, tool=True)``, rows :math:`(v; \omega)` in the base frame) by damped
least squares, then are scaled to the speed limits and clipped so that no joint crosses its
limits within one step (:func:`joint_velocities_from_twist`).

References
----------
F. Chaumette, S. Hutchinson, "Visual servo control, Part II: Advanced approaches", *IEEE
Robotics & Automation Magazine* 14(1), 2007. A. A. Maciejewski, C. A. Klein, "Numerical
filtering for the operation of robotic manipulators through kinematically singular
configurations", *J. Robotic Systems* 5(6), 1988 (the damping schedule).
"""

from __future__ import annotations

import numpy as np

from labkit._validate import (
    as_float_array,
    as_joints,
    as_poses,
    as_rotations,
    as_scalar,
    broadcast_lead,
)
from labkit.errors import ConfigurationError, ShapeError
from labkit.kinematics.rotations import rotvec_from_matrix

__all__ = [
    "CONFIGURATIONS",
    "DAMPING",
    "SINGULAR_VALUE_THRESHOLD",
    "LIMIT_MARGIN",
    "damped_pinv",
    "joint_velocities_from_twist",
    "tool_twist_from_camera_twist",
    "orientation_hold",
]

#: Where the camera is: on the hand (``T_7C``) or fixed above the work area (``T_BC``).
CONFIGURATIONS = ("eye_in_hand", "eye_to_hand")
#: Largest damping factor mu (m or rad), reached at a singularity.
DAMPING = 0.03
#: Below this smallest singular value of J the damping switches on (Maciejewski & Klein).
SINGULAR_VALUE_THRESHOLD = 0.05
#: Joints stop this far (rad) from their limits.
LIMIT_MARGIN = np.radians(2.0)


def damped_pinv(
    J, damping: float = DAMPING, threshold: float = SINGULAR_VALUE_THRESHOLD
) -> np.ndarray:
    r"""Damped pseudo-inverse (..., n, m) of J (..., m, n), vectorised over the leading axes.

    .. math::

        J^\# = V\,\mathrm{diag}\!\left(\frac{\sigma_i}{\sigma_i^2 + \mu^2}\right) U^T, \qquad
        \mu^2 = \begin{cases}
        \mu_{\max}^2 \left(1 - (\sigma_{\min}/\epsilon)^2\right) & \sigma_{\min} < \epsilon \\
        0 & \text{otherwise} \end{cases}

    Away from a singularity it is the exact inverse; near one the velocities along the
    vanishing direction stay bounded instead of blowing up.

    Examples
    --------
    >>> import numpy as np
    >>> np.allclose(damped_pinv(np.diag([2.0, 1.0])), np.diag([0.5, 1.0]))
    True
    >>> float(damped_pinv(np.diag([1.0, 0.0]))[1, 1])  # singular: 0, not infinity
    0.0
    """
    J = as_float_array(J, "J", ())
    if J.ndim < 2 or 0 in J.shape[-2:]:
        raise ShapeError(f"J must be a matrix (..., m, n), got shape {J.shape}")
    damping = as_scalar(damping, "damping", minimum=0.0)
    threshold = as_scalar(threshold, "threshold", above=0.0)
    U, S, Vt = np.linalg.svd(J, full_matrices=False)
    smin = S[..., -1]
    mu2 = np.where(smin < threshold, damping**2 * (1.0 - (smin / threshold) ** 2), 0.0)
    denom = S * S + mu2[..., None]
    inv = np.where(denom > 0, S / np.where(denom > 0, denom, 1.0), 0.0)
    return np.einsum("...ji,...j,...kj->...ik", Vt, inv, U)


def joint_velocities_from_twist(
    arm,
    q,
    twist,
    *,
    dt: float | None = None,
    damping: float = DAMPING,
    threshold: float = SINGULAR_VALUE_THRESHOLD,
    limit_margin: float = LIMIT_MARGIN,
    J=None,
) -> np.ndarray:
    r"""Joint velocities (..., 6) that realise the tool twist (..., 6), damped and limit-aware.

    1. :math:`\dot q = J^\#(q)\,V` with :func:`damped_pinv` of ``arm.jacobian(q, tool=True)``;
    2. scaled uniformly (direction kept) so that :math:`|\dot q_j| \le` ``arm.v_max[j]``;
    3. with ``dt`` given, scaled uniformly again so that :math:`q + \dot q\,\Delta t` stays
       ``limit_margin`` inside ``[q_min, q_max]``: when one joint reaches a limit the arm
       slows down and stops along the commanded direction rather than crossing the limit or
       drifting in a distorted direction (clipping that joint alone would do that); the
       simulation reports the stall as ``'joint_limit'``.

    Parameters
    ----------
    arm : labkit.kinematics.Arm
    q : array_like (..., 6)
    twist : array_like (..., 6)
        :math:`(v; \omega)` of the tool point in the base frame, m/s and rad/s.
    dt : float, optional
        Control period, s; enables the limit clipping.
    J : array_like (..., 6, 6), optional
        The Jacobian, if the caller has it already.

    Examples
    --------
    >>> import numpy as np
    >>> from labkit.kinematics import SEED_ARM as arm
    >>> q = np.radians([0, 30, 120, 0, 60, 0])
    >>> V = np.array([0.01, 0, 0, 0, 0, 0])
    >>> qd = joint_velocities_from_twist(arm, q, V)
    >>> np.allclose(arm.jacobian(q, tool=True) @ qd, V)
    True
    """
    from labkit.kinematics.arm import Arm

    if not isinstance(arm, Arm):
        raise ConfigurationError(
            f"arm must be a labkit.kinematics.Arm (e.g. SEED_ARM), got {type(arm).__name__}"
        )
    q = as_joints(q)
    V = as_float_array(twist, "twist", (6,))
    broadcast_lead(q.shape[:-1], V.shape[:-1], "q", "twist")
    limit_margin = as_scalar(limit_margin, "limit_margin", minimum=0.0)
    if dt is not None:
        dt = as_scalar(dt, "dt", above=0.0)
    if J is None:
        J = arm.jacobian(q, tool=True)
    else:
        J = as_float_array(J, "J", (6, 6))
    qd = np.einsum("...ij,...j->...i", damped_pinv(J, damping, threshold), V)
    ratio = np.abs(qd) / arm.v_max
    scale = np.maximum(1.0, ratio.max(axis=-1))
    qd = qd / scale[..., None]
    if dt is not None:
        room_lo = np.minimum(
            arm.q_min + limit_margin - q, 0.0
        )  # <= 0: how far each joint may go down
        room_hi = np.maximum(arm.q_max - limit_margin - q, 0.0)
        step = qd * dt
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):  # tiny steps: inf
            allowed = np.where(step > 0, room_hi / step, np.where(step < 0, room_lo / step, np.inf))
        s = np.clip(np.min(allowed, axis=-1), 0.0, 1.0)
        qd = qd * s[..., None]
    return qd


def tool_twist_from_camera_twist(v_c, T_BC, p_07, configuration: str = "eye_in_hand") -> np.ndarray:
    r"""Tool-point twist (..., 6) in the base frame from a camera twist (..., 6) in C.

    Parameters
    ----------
    v_c : array_like (..., 6)
        The law's output: camera velocity relative to the target, in the camera frame.
    T_BC : array_like (..., 4, 4)
        The camera pose in the base, as the controller believes it (eye-in-hand:
        ``T_07 @ T_7C`` at the current joints).
    p_07 : array_like (..., 3)
        The tool point in the base (from forward kinematics).
    configuration : {'eye_in_hand', 'eye_to_hand'}

    Examples
    --------
    Eye-in-hand, a camera 0.1 m along x from the tool point turning about z at 1 rad/s:
    the tool point moves at 0.1 m/s along y.

    >>> import numpy as np
    >>> T_BC = np.eye(4); T_BC[0, 3] = -0.1
    >>> tool_twist_from_camera_twist([0, 0, 0, 0, 0, 1.0], T_BC, [0, 0, 0]).round(6) + 0.0
    array([0. , 0.1, 0. , 0. , 0. , 1. ])

    Eye-to-hand: asking the camera to approach the target (+z) moves the target towards it.

    >>> tool_twist_from_camera_twist([0, 0, 0.1, 0, 0, 0], np.eye(4), [0, 0, 1.0],
    ...                              "eye_to_hand") + 0.0
    array([ 0. ,  0. , -0.1,  0. ,  0. ,  0. ])
    """
    v_c = as_float_array(v_c, "v_c", (6,))
    T = as_poses(T_BC, "T_BC")
    p_07 = as_float_array(p_07, "p_07", (3,))
    lead = broadcast_lead(v_c.shape[:-1], T.shape[:-2], "v_c", "T_BC")
    broadcast_lead(lead, p_07.shape[:-1], "v_c and T_BC", "p_07")
    R, pc = T[..., :3, :3], T[..., :3, 3]
    v, w = v_c[..., :3], v_c[..., 3:]
    if not isinstance(configuration, str):
        configuration = repr(configuration)  # refused below with the list of choices
    if configuration == "eye_in_hand":
        wB = np.einsum("...ij,...j->...i", R, w)
        vB = np.einsum("...ij,...j->...i", R, v) + np.cross(wB, p_07 - pc)
    elif configuration == "eye_to_hand":
        p_C7 = np.einsum("...ji,...j->...i", R, p_07 - pc)  # the tool point in the camera
        wB = -np.einsum("...ij,...j->...i", R, w)
        vB = np.einsum("...ij,...j->...i", R, -v - np.cross(w, p_C7))
    else:
        raise ConfigurationError(
            f"configuration must be one of {CONFIGURATIONS}, got {configuration!r}"
        )
    vB, wB = np.broadcast_arrays(vB, wB)
    return np.concatenate([vB, wB], axis=-1)


def orientation_hold(R_07, R_ref, gain: float = 5.0) -> np.ndarray:
    r"""Angular velocity (..., 3) in the base that turns the tool's ``R_07`` back to ``R_ref``:
    :math:`-k\,\theta u(R_{07} R_{ref}^T)`.

    The position-only point servo holds the tool's orientation with it (the image gives no
    orientation for a single point).

    >>> import numpy as np
    >>> from labkit.kinematics.dh import rot_z
    >>> orientation_hold(rot_z(0.1)[:3, :3], np.eye(3), gain=2.0).round(6) + 0.0
    array([ 0. ,  0. , -0.2])
    """
    R_07, R_ref = as_rotations(R_07, "R_07"), as_rotations(R_ref, "R_ref")
    broadcast_lead(R_07.shape[:-2], R_ref.shape[:-2], "R_07", "R_ref")
    gain = as_scalar(gain, "gain", minimum=0.0)
    return -gain * rotvec_from_matrix(R_07 @ np.swapaxes(R_ref, -1, -2))
