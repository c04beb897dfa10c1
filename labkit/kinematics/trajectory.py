r"""Trajectories: synchronised joint-space moves and straight Cartesian lines, sampled at a control rate.

Every move here is *rest to rest* and follows one normalised profile :math:`s(t)`,
:math:`s(0) = 0`, :math:`s(T) = 1`, shared by all joints:

.. math::

    q(t) = q_0 + (q_1 - q_0)\, s(t), \qquad
    \dot q(t) = (q_1 - q_0)\, \dot s(t), \qquad
    \ddot q(t) = (q_1 - q_0)\, \ddot s(t),

so every joint starts and stops at the same instants and the arm moves along the straight line
from :math:`q_0` to :math:`q_1` in joint space. With :math:`D_j = |q_{1,j} - q_{0,j}|` and per-joint
limits :math:`|\dot q_j| \le v_j`, :math:`|\ddot q_j| \le a_j`, the limits on the common profile are

.. math::

    |\dot s| \le \min_j \frac{v_j}{D_j} = \frac{1}{k_v}, \qquad
    |\ddot s| \le \min_j \frac{a_j}{D_j} = \frac{1}{k_a}, \qquad
    k_v = \max_j \frac{D_j}{v_j}, \quad k_a = \max_j \frac{D_j}{a_j},

and the fastest profile under them gives the minimum duration of a synchronised move
(:func:`trapezoidal`, :func:`quintic`; the derivations are in their docstrings). Joints timed
independently could each finish sooner, but they would not move together along one line.

:func:`cartesian_line` moves the tool along a straight segment (position linear, orientation by
slerp), timed by a trapezoid on the path parameter and converted to joints with the closed-form IK
of eqs. (8)-(26), branch by branch. :func:`concatenate` chains segments.

Samples are taken at the control rate, :data:`CONTROL_RATE_HZ` = 240 Hz by default (PyBullet's
default time step), at :math:`t_k = k / \text{rate}`, plus the end time :math:`T` if it does not
fall on a tick, so the last sample is always exactly :math:`q_1`.

Examples
--------
>>> import numpy as np
>>> from labkit.kinematics import SEED_ARM
>>> from labkit.kinematics.trajectory import trapezoidal
>>> q0 = np.zeros(6)
>>> q1 = np.array([1.0, 0.5, 0.0, 0.0, 0.0, 0.0])
>>> traj = trapezoidal(q0, q1)
>>> round(traj.duration, 4), traj.q.shape[1]
(0.8165, 6)
>>> bool(np.allclose(traj.q[-1], q1)), bool(np.all(np.abs(traj.qd) <= SEED_ARM.v_max + 1e-9))
(True, True)
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from labkit._validate import as_float_array, as_joints, as_poses
from labkit.errors import ConfigurationError, JointLimitError, TrajectoryError
from labkit.kinematics.closed_form import LIMIT_TOL
from labkit.kinematics.rotations import angle_between, matrix_from_rotvec, rotvec_from_matrix

__all__ = [
    "CONTROL_RATE_HZ",
    "MAX_JOINT_STEP_RAD",
    "DEFAULT_V_LIN",
    "DEFAULT_A_LIN",
    "DEFAULT_W_MAX",
    "DEFAULT_DW_MAX",
    "JointTrajectory",
    "minimum_duration",
    "trapezoidal",
    "quintic",
    "cartesian_line",
    "concatenate",
    "slerp",
]

#: Control rate (Hz) at which trajectories are sampled: PyBullet's default time step is 1/240 s.
CONTROL_RATE_HZ = 240.0

#: A move whose largest joint displacement is below this (rad) is a zero-length move.
ZERO_MOVE_RAD = 1e-12

#: Sample times closer than this (s) to the end time are snapped onto it.
TIME_EPS = 1e-9

#: Largest joint step (rad) between two samples of a Cartesian line before the IK is taken to have
#: jumped branches (a singularity or a joint wrapping at +-pi). At 240 Hz it is 48 rad/s, 7 times
#: the fastest joint's speed limit; raise it if you sample at a much lower rate.
MAX_JOINT_STEP_RAD = 0.2

#: Relative slack allowed on the joint speed and acceleration limits of a Cartesian line (rounding).
LIMIT_RTOL = 1e-6

#: Extra slow-down suggested when a Cartesian line is too fast (samples fall differently).
SLOW_DOWN_MARGIN = 1.01

#: How far (m, and rad) ``T_start`` may be from the FK of ``q_start``.
START_POSE_TOL = 1e-6

#: Below this :math:`|\sin q_5|` a sample of a Cartesian line is at the singular wrist: only
#: :math:`q_4 + q_6` is determined, and the line keeps :math:`q_4` from the previous sample.
WRIST_SINGULAR_EPS = 1e-9

#: Largest joint mismatch (rad) and velocity mismatch (rad/s) where :func:`concatenate` joins segments.
JOIN_TOL = 1e-9

#: Default Cartesian limits: linear speed (m/s), linear acceleration (m/s^2), angular speed
#: (rad/s) and angular acceleration (rad/s^2) of the tool. Near the front of the seed arm's
#: work area 1 m/s^2 of the tool already asks about 10 rad/s^2 of the elbow (limit 8), hence 0.5.
DEFAULT_V_LIN = 0.25
DEFAULT_A_LIN = 0.5
DEFAULT_W_MAX = 1.0
DEFAULT_DW_MAX = 2.0

#: Peak of :math:`ds/d\tau` and of :math:`|d^2s/d\tau^2|` of the quintic :math:`10\tau^3 - 15\tau^4 + 6\tau^5`.
QUINTIC_PEAK_VEL = 1.875
QUINTIC_PEAK_ACC = 10.0 / np.sqrt(3.0)


@dataclass(frozen=True)
class JointTrajectory:
    """A sampled joint trajectory.

    Attributes
    ----------
    t : ndarray, shape (M,)
        Sample times (s), from 0 to ``duration``; spaced ``1 / rate`` apart except possibly the last.
    q, qd, qdd : ndarray, shape (M, n)
        Joint positions (rad), velocities (rad/s) and accelerations (rad/s^2) at ``t``.
    duration : float
        Length of the move (s), always ``t[-1]`` (checked on construction); 0 for a zero-length
        move, which has a single sample.
    rate : float
        The control rate (Hz) it was sampled at.
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    duration: float
    rate: float = CONTROL_RATE_HZ

    def __post_init__(self):
        for name in ("t", "q", "qd", "qdd"):
            v = np.asarray(getattr(self, name), dtype=np.float64)
            v.setflags(write=False)
            object.__setattr__(self, name, v)
        m = self.t.shape[0]
        if self.t.ndim != 1 or any(
            getattr(self, k).shape[:1] != (m,) or getattr(self, k).ndim != 2
            for k in ("q", "qd", "qdd")
        ):
            raise ConfigurationError(
                f"JointTrajectory needs t of shape (M,) and q, qd, qdd of shape (M, n); got "
                f"{self.t.shape}, {self.q.shape}, {self.qd.shape}, {self.qdd.shape}"
            )
        object.__setattr__(self, "duration", float(self.duration))
        object.__setattr__(self, "rate", float(self.rate))
        if m and not abs(self.duration - self.t[-1]) <= TIME_EPS:
            raise ConfigurationError(
                f"JointTrajectory duration {self.duration!r} s is not its last sample time t[-1] = "
                f"{float(self.t[-1])!r} s; pass duration=t[-1]"
            )

    def __len__(self) -> int:
        return int(self.t.shape[0])

    @property
    def n_joints(self) -> int:
        return int(self.q.shape[1])

    @property
    def q_start(self) -> np.ndarray:
        return self.q[0]

    @property
    def q_end(self) -> np.ndarray:
        return self.q[-1]


# -- timing ------------------------------------------------------------------------------------
def _default_arm(arm):
    if arm is None:
        from labkit.kinematics.seed_arm import SEED_ARM

        return SEED_ARM
    return arm


def _limits(name: str, value, n: int) -> np.ndarray:
    try:
        v = np.broadcast_to(np.asarray(value, dtype=np.float64), (n,))
    except (TypeError, ValueError):
        raise TrajectoryError(
            f"{name} must be a positive number or {n} positive numbers (one per joint), got {value!r}"
        ) from None
    if not np.all(np.isfinite(v)) or np.any(v <= 0):
        raise TrajectoryError(
            f"{name} must be finite and > 0 for every joint, got {np.asarray(value).tolist()}"
        )
    return v


def _check_rate(rate) -> float:
    try:
        r = float(rate)
    except (TypeError, ValueError):
        raise ConfigurationError(
            f"rate must be a number of samples per second, got {rate!r}"
        ) from None
    if not np.isfinite(r) or r <= 0:
        raise ConfigurationError(
            f"rate must be a finite number of samples per second > 0, got {rate!r}"
        )
    return r


def _sample_times(T: float, rate: float) -> np.ndarray:
    """``k / rate`` for ``k = 0 .. floor(T rate)``, with the end time ``T`` appended (or snapped on)."""
    n = int(np.floor(T * rate + TIME_EPS * rate))
    t = np.arange(n + 1, dtype=np.float64) / rate
    if T - t[-1] > TIME_EPS:
        t = np.append(t, T)
    else:
        t[-1] = T
    return t


def _trapezoid_timing(k_v: float, k_a: float) -> tuple[float, float]:
    """``(T, t_a)`` of the fastest rest-to-rest trapezoid on ``s in [0, 1]`` with
    ``|ds/dt| <= 1/k_v`` and ``|d2s/dt2| <= 1/k_a`` (see :func:`trapezoidal`)."""
    if np.sqrt(k_a) >= k_v:  # cannot reach the speed limit: triangle
        t_a = float(np.sqrt(k_a))
        return 2.0 * t_a, t_a
    t_a = k_a / k_v
    return k_v + t_a, t_a


def _trapezoid_profile(t: np.ndarray, T: float, t_a: float):
    """``s, ds/dt, d2s/dt2`` of the trapezoid with acceleration time ``t_a`` and duration ``T``."""
    V = 1.0 / (T - t_a)  # distance 1 = V (T - t_a)
    A = V / t_a
    acc, dec = t < t_a, t > T - t_a
    tr = T - t
    s = np.where(
        acc,
        0.5 * A * t * t,
        np.where(dec, 1.0 - 0.5 * A * tr * tr, 0.5 * A * t_a * t_a + V * (t - t_a)),
    )
    sd = np.where(acc, A * t, np.where(dec, A * tr, V))
    sdd = np.where(acc, A, np.where(dec, -A, 0.0))
    return s, sd, sdd


def _quintic_profile(t: np.ndarray, T: float):
    tau = t / T
    s = tau**3 * (10.0 + tau * (-15.0 + 6.0 * tau))
    sd = 30.0 * tau**2 * (1.0 - tau) ** 2 / T
    sdd = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau) / T**2
    return s, sd, sdd


def _check_within_limits(arm, name: str, q) -> None:
    """Raise :class:`JointLimitError` naming the first joint of ``q`` (n,) outside ``arm``'s
    limits by more than :data:`labkit.kinematics.closed_form.LIMIT_TOL`."""
    out = (q < arm.q_min - LIMIT_TOL) | (q > arm.q_max + LIMIT_TOL)
    if out.any():
        j = int(np.argmax(out))
        raise JointLimitError(
            f"{name}: joint {j + 1} is at {np.degrees(q[j]):.1f} deg, outside its limits "
            f"[{np.degrees(arm.q_min[j]):.0f}, {np.degrees(arm.q_max[j]):.0f}] deg"
        )


def _joint_move(q0, q1, v_max, a_max, arm):
    """Validated ``(q0, q1, delta, k_v, k_a)`` of a synchronised joint move."""
    if np.ndim(q0) != 1:
        raise TrajectoryError(
            f"q0 must be one joint vector of shape (n,), got shape {np.shape(q0)}"
        )
    n = int(np.shape(q0)[0])
    q0 = as_joints(q0, n, "q0")
    q1 = as_joints(q1, n, "q1")
    if q1.ndim != 1:
        raise TrajectoryError(f"q1 must be one joint vector of shape ({n},), got {q1.shape}")
    arm = _default_arm(arm)
    if n == arm.q_min.shape[0]:
        _check_within_limits(arm, "q0", q0)
        _check_within_limits(arm, "q1", q1)
        v_max = arm.v_max if v_max is None else v_max
        a_max = arm.a_max if a_max is None else a_max
    elif v_max is None or a_max is None:
        raise TrajectoryError(
            f"a {n}-joint move needs v_max and a_max: the defaults are {arm.name}'s, for 6 joints"
        )
    v = _limits("v_max", v_max, n)
    a = _limits("a_max", a_max, n)
    delta = q1 - q0
    D = np.abs(delta)
    return q0, q1, delta, float(np.max(D / v)), float(np.max(D / a))


def minimum_duration(
    q0, q1, v_max=None, a_max=None, *, profile: str = "trapezoidal", arm=None
) -> float:
    r"""The shortest duration (s) of a synchronised move from ``q0`` to ``q1``.

    Trapezoid: :math:`2\sqrt{k_a}` if :math:`\sqrt{k_a} \ge k_v`, else :math:`k_v + k_a / k_v`;
    quintic: :math:`\max(1.875\, k_v,\ \sqrt{(10/\sqrt 3)\, k_a})` (see :func:`trapezoidal` and
    :func:`quintic`). Arguments as in :func:`trapezoidal`.

    >>> minimum_duration([0.0], [1.0], v_max=1.0, a_max=1.0)
    2.0
    >>> minimum_duration([0.0], [4.0], v_max=1.0, a_max=1.0)
    5.0
    >>> round(minimum_duration([0.0], [1.0], v_max=1.0, a_max=100.0, profile="quintic"), 6)
    1.875
    """
    _q0, _q1, delta, k_v, k_a = _joint_move(q0, q1, v_max, a_max, arm)
    if np.max(np.abs(delta)) <= ZERO_MOVE_RAD:
        return 0.0
    if profile == "trapezoidal":
        return _trapezoid_timing(k_v, k_a)[0]
    if profile == "quintic":
        return float(max(QUINTIC_PEAK_VEL * k_v, np.sqrt(QUINTIC_PEAK_ACC * k_a)))
    raise ConfigurationError(f"profile must be 'trapezoidal' or 'quintic', got {profile!r}")


def _zero_move(q0, rate):
    z = np.zeros((1, q0.shape[0]))
    return JointTrajectory(np.zeros(1), q0[None].copy(), z, z.copy(), 0.0, rate)


def _from_profile(q0, q1, t, s, sd, sdd, T, rate) -> JointTrajectory:
    delta = q1 - q0
    q = q0 + s[:, None] * delta
    q[-1] = q1  # exact end point (q0 + delta can differ from q1 in the last bit)
    return JointTrajectory(t, q, sd[:, None] * delta, sdd[:, None] * delta, T, rate)


def trapezoidal(
    q0, q1, v_max=None, a_max=None, *, rate: float = CONTROL_RATE_HZ, arm=None
) -> JointTrajectory:
    r"""Synchronised joint move with a trapezoidal velocity profile, in the minimum time.

    The common profile accelerates at :math:`A` for :math:`t_a`, cruises at :math:`V`, and
    decelerates at :math:`A` for the last :math:`t_a`. Covering :math:`s = 1`:

    .. math::

        V\,(T - t_a) = 1, \qquad A = V / t_a .

    The limits of the module docstring are :math:`V \le 1/k_v`, :math:`A \le 1/k_a`. Without a
    cruise phase (a triangle, :math:`t_a = T/2`), :math:`1 = A t_a^2` so the fastest is
    :math:`t_a = \sqrt{k_a}`, whose peak speed :math:`A t_a = 1/\sqrt{k_a}` respects
    :math:`1/k_v` exactly when :math:`\sqrt{k_a} \ge k_v`:

    .. math:: T = 2\sqrt{k_a} \quad \text{if } \sqrt{k_a} \ge k_v .

    Otherwise the profile cruises at :math:`V = 1/k_v` after accelerating at :math:`A = 1/k_a`
    for :math:`t_a = V/A = k_a/k_v`:

    .. math:: T = k_v + \frac{k_a}{k_v}, \qquad t_a = \frac{k_a}{k_v} .

    Both are the bang-bang (fastest) solutions, so no shorter synchronised move respects the limits:
    the joint with the largest :math:`D_j/a_j` reaches its acceleration limit, and (when there is a
    cruise) the joint with the largest :math:`D_j/v_j` its speed limit.

    Parameters
    ----------
    q0, q1 : array_like, shape (n,)
        Start and goal joints (rad). For 6 joints they are checked against ``arm``'s limits.
    v_max, a_max : float or array_like, shape (n,), optional
        Joint speed (rad/s) and acceleration (rad/s^2) limits; default ``arm.v_max``, ``arm.a_max``.
    rate : float
        Sampling rate (Hz), default :data:`CONTROL_RATE_HZ`.
    arm : Arm, optional
        Whose limits apply; default :data:`labkit.kinematics.SEED_ARM`.

    Returns
    -------
    JointTrajectory
        ``qdd`` is piecewise constant (:math:`\pm A \Delta q` or 0): the velocity is continuous,
        the acceleration is not (use :func:`quintic` for a smooth acceleration).

    Raises
    ------
    labkit.errors.TrajectoryError
        For non-positive limits. :class:`labkit.errors.JointLimitError` if ``q0`` or ``q1`` is
        outside the joint limits.

    References
    ----------
    L. Biagiotti and C. Melchiorri, *Trajectory Planning for Automatic Machines and Robots*,
    Springer 2008, sec. 3.2 (trapezoidal profile) and sec. 5.1 (synchronisation).

    Examples
    --------
    One joint, 1 rad at 1 rad/s and 1 rad/s^2: a triangle of 2 s (1 s up, 1 s down).

    >>> tr = trapezoidal([0.0], [1.0], v_max=1.0, a_max=1.0, rate=10)
    >>> tr.duration, len(tr), float(tr.qd.max())
    (2.0, 21, 1.0)
    >>> trapezoidal([0.0], [4.0], v_max=1.0, a_max=1.0).duration  # 1 s up, 3 s cruise, 1 s down
    5.0
    """
    rate = _check_rate(rate)
    q0, q1, delta, k_v, k_a = _joint_move(q0, q1, v_max, a_max, arm)
    if np.max(np.abs(delta)) <= ZERO_MOVE_RAD:
        return _zero_move(q0, rate)
    T, t_a = _trapezoid_timing(k_v, k_a)
    t = _sample_times(T, rate)
    return _from_profile(q0, q1, t, *_trapezoid_profile(t, T, t_a), T, rate)


def quintic(
    q0, q1, v_max=None, a_max=None, *, rate: float = CONTROL_RATE_HZ, arm=None
) -> JointTrajectory:
    r"""Synchronised joint move along the quintic :math:`s = 10\tau^3 - 15\tau^4 + 6\tau^5`, :math:`\tau = t/T`.

    The quintic is the polynomial of least degree with :math:`s, \dot s, \ddot s` equal to
    :math:`0, 0, 0` at :math:`\tau = 0` and :math:`1, 0, 0` at :math:`\tau = 1`, so velocity and
    acceleration are both continuous (and zero at the ends). Its derivatives are

    .. math::

        \frac{ds}{d\tau} = 30\tau^2 (1 - \tau)^2, \qquad
        \frac{d^2 s}{d\tau^2} = 60\tau (1 - \tau)(1 - 2\tau).

    The first peaks at :math:`\tau = 1/2` at :math:`30/16 = 1.875`; the second at
    :math:`\tau = (3 \mp \sqrt 3)/6` (where :math:`d^3 s/d\tau^3 = 60 - 360\tau + 360\tau^2 = 0`)
    at :math:`\pm 10/\sqrt 3 \approx 5.774`. With :math:`\dot s = s'/T`, :math:`\ddot s = s''/T^2`
    the limits :math:`\dot s \le 1/k_v`, :math:`|\ddot s| \le 1/k_a` give the minimum duration

    .. math:: T = \max\left(1.875\, k_v,\ \sqrt{\tfrac{10}{\sqrt 3}\, k_a}\right).

    For the same limits a quintic takes longer than the trapezoid (it never cruises at the limit).
    Parameters, returns and errors as in :func:`trapezoidal`.

    References
    ----------
    K. M. Lynch and F. C. Park, *Modern Robotics*, Cambridge 2017, sec. 9.2.2 (eq. 9.11).

    Examples
    --------
    >>> tr = quintic([0.0], [1.0], v_max=1.0, a_max=100.0, rate=100)
    >>> tr.duration, round(float(tr.qd.max()), 6)  # speed-bound: T = 1.875 s, peak exactly 1 rad/s
    (1.875, 1.0)
    """
    rate = _check_rate(rate)
    q0, q1, delta, k_v, k_a = _joint_move(q0, q1, v_max, a_max, arm)
    if np.max(np.abs(delta)) <= ZERO_MOVE_RAD:
        return _zero_move(q0, rate)
    T = float(max(QUINTIC_PEAK_VEL * k_v, np.sqrt(QUINTIC_PEAK_ACC * k_a)))
    t = _sample_times(T, rate)
    return _from_profile(q0, q1, t, *_quintic_profile(t, T), T, rate)


# -- rotations (the exp/log maps live in labkit.kinematics.rotations) --------------------------
def slerp(R0, R1, s) -> np.ndarray:
    r"""Rotation(s) a fraction ``s`` of the way from ``R0`` to ``R1`` along the shortest arc.

    .. math:: R(s) = R_0 \exp\!\left(s \log(R_0^\top R_1)\right)

    the matrix form of quaternion slerp: constant angular velocity about a fixed axis
    (:math:`\omega = R_0\, r\, \dot s` in the base frame, :math:`r = \log(R_0^\top R_1)`).

    Parameters
    ----------
    R0, R1 : array_like, shape (3, 3)
        Rotation matrices.
    s : array_like, shape (...)
        Fractions, usually in [0, 1].

    Returns
    -------
    ndarray, shape (..., 3, 3)

    Examples
    --------
    >>> import numpy as np
    >>> from labkit.kinematics import rot_z
    >>> R = slerp(np.eye(3), rot_z(np.pi / 2)[:3, :3], [0.0, 0.5, 1.0])
    >>> bool(np.allclose(R[1], rot_z(np.pi / 4)[:3, :3])), bool(np.allclose(R[2], rot_z(np.pi / 2)[:3, :3]))
    (True, True)
    """
    R0 = as_float_array(R0, "R0", (3, 3))
    R1 = as_float_array(R1, "R1", (3, 3))
    r = rotvec_from_matrix(R0.T @ R1)
    s = np.asarray(s, dtype=np.float64)
    return R0 @ matrix_from_rotvec(s[..., None] * r)


# -- Cartesian lines ---------------------------------------------------------------------------
def cartesian_line(
    arm,
    T_start,
    T_goal,
    q_start,
    v_lin: float = DEFAULT_V_LIN,
    a_lin: float = DEFAULT_A_LIN,
    w_max: float = DEFAULT_W_MAX,
    dw_max: float = DEFAULT_DW_MAX,
    *,
    rate: float = CONTROL_RATE_HZ,
    tool: bool = True,
    max_step: float = MAX_JOINT_STEP_RAD,
) -> JointTrajectory:
    r"""Move the tool (or flange) along the straight segment from ``T_start`` to ``T_goal``.

    The pose at path parameter :math:`s \in [0, 1]` is

    .. math::

        p(s) = p_0 + s\,(p_1 - p_0), \qquad R(s) = R_0 \exp\!\left(s\, [r]_\times\right),
        \quad r = \log(R_0^\top R_1)

    (:func:`slerp`), so the tool point moves at speed :math:`L \dot s` (:math:`L = |p_1 - p_0|`)
    and turns at :math:`\Theta \dot s` (:math:`\Theta = |r|`) about a fixed axis. :math:`s(t)` is
    the fastest trapezoid under the Cartesian limits: exactly :func:`trapezoidal` with
    :math:`D = (L, \Theta)`, :math:`v = (v_{lin}, \omega_{max})`, :math:`a = (a_{lin}, \dot\omega_{max})`.

    Each sample is solved with the closed-form IK (eqs. 8-26, :meth:`Arm.ik_tool`, all samples
    at once); the branch is then chosen sample by sample, the one nearest the previous sample,
    starting from ``q_start``. At a singular wrist sample (:math:`\sin q_5 = 0`, where only
    :math:`q_4 + q_6` is determined) :math:`q_4` is kept from the previous sample. ``qd`` and
    ``qdd`` are second-order finite differences of the sampled joints (``numpy.gradient``), which is
    what a position-controlled servo will see; the ends are at rest.

    Parameters
    ----------
    arm : Arm
        The arm (e.g. :data:`labkit.kinematics.SEED_ARM`); its joint limits apply.
    T_start, T_goal : array_like, shape (4, 4)
        Start and goal poses of the tool :math:`T_{07}` (or of the flange :math:`T_{06}` with
        ``tool=False``).
    q_start : array_like, shape (6,)
        The joints at ``T_start``; they choose the IK branch the line follows.
    v_lin, a_lin : float
        Limits on the tool point's speed (m/s) and acceleration (m/s^2).
    w_max, dw_max : float
        Limits on the angular speed (rad/s) and acceleration (rad/s^2).
    rate : float
        Sampling rate (Hz), default :data:`CONTROL_RATE_HZ`.
    tool : bool
        Plan the tool frame 7 (default) or the flange frame 6.
    max_step : float
        Joint step (rad) between two samples above which the line is said to pass a singularity.

    Returns
    -------
    JointTrajectory

    Raises
    ------
    labkit.errors.TrajectoryError
        If ``T_start`` is not the pose of ``q_start``; if the line leaves the workspace; if a joint
        would leave its limits; if the joints jump (a singularity on the line); if the line needs
        joint speeds or accelerations above the arm's limits (the message says by how much, and gives
        Cartesian limits that slow the same line down enough: joint speeds scale with
        :math:`1/c` and accelerations with :math:`1/c^2` when the line takes :math:`c` times longer).
    labkit.errors.JointLimitError
        If ``q_start`` is outside the joint limits.

    Examples
    --------
    Lower the tool 10 cm straight down:

    >>> import numpy as np
    >>> from labkit.kinematics import SEED_ARM as arm
    >>> q = np.array([0.3, 0.6, 1.9, 0.4, -0.7, 1.1])
    >>> T0 = arm.fk_tool(q)
    >>> T1 = T0.copy(); T1[2, 3] -= 0.10
    >>> tr = cartesian_line(arm, T0, T1, q)
    >>> round(tr.duration, 3)  # a triangle: 2 sqrt(0.10 m / 0.5 m/s^2), peak 0.22 m/s
    0.894
    >>> bool(np.allclose(arm.fk_tool(tr.q[-1]), T1))
    True
    """
    rate = _check_rate(rate)
    T0 = as_poses(T_start, "T_start")
    T1 = as_poses(T_goal, "T_goal")
    if T0.shape != (4, 4) or T1.shape != (4, 4):
        raise TrajectoryError(
            f"T_start and T_goal must be single poses (4, 4), got {T0.shape} and {T1.shape}"
        )
    q_start = as_joints(q_start, 6, "q_start")
    if q_start.shape != (6,):
        raise TrajectoryError(f"q_start must be one joint vector (6,), got {q_start.shape}")
    lim = _limits("v_lin, a_lin, w_max, dw_max", [v_lin, a_lin, w_max, dw_max], 4)
    try:
        max_step = float(max_step)
    except (TypeError, ValueError):
        raise ConfigurationError(
            f"max_step must be a number of radians, got {max_step!r}"
        ) from None
    if not max_step > 0:
        raise ConfigurationError(f"max_step must be > 0 rad, got {max_step}")
    _check_within_limits(arm, "q_start", q_start)
    frame = "T_07 (tool)" if tool else "T_06 (flange)"
    T_q = arm.fk_tool(q_start) if tool else arm.fk(q_start)
    dp = float(np.linalg.norm(T_q[:3, 3] - T0[:3, 3]))
    dr = float(angle_between(T_q[:3, :3], T0[:3, :3]))
    if dp > START_POSE_TOL or dr > START_POSE_TOL:
        other = "tool=False" if tool else "tool=True"
        raise TrajectoryError(
            f"T_start is not the {frame} pose of q_start: it is {dp:.3g} m and {np.degrees(dr):.3g} deg "
            f"away from it; pass T_start = {'arm.fk_tool' if tool else 'arm.fk'}(q_start), or {other} "
            "if T_start is the other frame"
        )

    p0, p1 = T0[:3, 3], T1[:3, 3]
    R0 = T0[:3, :3]
    r = rotvec_from_matrix(R0.T @ T1[:3, :3])
    L, Theta = float(np.linalg.norm(p1 - p0)), float(np.linalg.norm(r))
    k_v = max(L / lim[0], Theta / lim[2])
    k_a = max(L / lim[1], Theta / lim[3])
    if max(L, Theta) <= ZERO_MOVE_RAD:
        return _zero_move(q_start, rate)
    T, t_a = _trapezoid_timing(k_v, k_a)
    t = _sample_times(T, rate)
    s, sd, _sdd = _trapezoid_profile(t, T, t_a)

    poses = np.zeros((t.shape[0], 4, 4))
    poses[:, :3, :3] = slerp(R0, T1[:3, :3], s)
    poses[:, :3, 3] = p0 + s[:, None] * (p1 - p0)
    poses[:, 3, 3] = 1.0
    poses[0], poses[-1] = T0, T1
    sol = arm.ik_tool(poses) if tool else arm.ik(poses)

    def where(k: int) -> str:
        return (
            f"at t = {t[k]:.3f} s ({100 * s[k]:.0f}% along the line, {frame[:4]} position "
            f"[{', '.join(f'{v:.3f}' for v in poses[k, :3, 3])}] m)"
        )

    # 1. the workspace: every sample needs an IK branch
    reachable = sol.valid.any(axis=-1)
    if not reachable.all():
        k = t.shape[0] - 1 if not reachable[-1] else int(np.argmin(reachable))
        T6 = poses[k] @ arm.T_76 if tool else poses[k]
        what = (
            "T_goal"
            if k == t.shape[0] - 1
            else f"the line leaves the workspace {where(k)}: the pose there"
        )
        raise TrajectoryError(f"{what} {arm.why_unreachable(T6, _single(sol, k))}")

    # 2. follow the branch: at each sample the valid one nearest the previous sample
    q = _walk_branches(sol.q, sol.valid, q_start)

    # 3. continuity (singularities, wraps) and joint limits, whichever comes first
    step = np.abs(np.diff(q, axis=0))
    jump = step > max_step
    k_jump = int(np.argmax(jump.any(axis=-1))) + 1 if jump.any() else np.inf
    inside = arm.within_limits(q)
    k_lim = int(np.argmin(inside)) if not inside.all() else np.inf
    if k_lim <= k_jump and np.isfinite(k_lim):
        k = int(k_lim)
        out = np.maximum(arm.q_min - q[k], 0) + np.maximum(q[k] - arm.q_max, 0)
        j = int(np.argmax(out))
        raise TrajectoryError(
            f"the line breaks joint {j + 1}'s limits {where(k)}: it needs {np.degrees(q[k, j]):.2f} deg, "
            f"outside [{np.degrees(arm.q_min[j]):.0f}, {np.degrees(arm.q_max[j]):.0f}] deg; "
            "split the move (e.g. a joint move first) or choose another start configuration"
        )
    if np.isfinite(k_jump):
        k = int(k_jump)
        j = int(np.argmax(step[k - 1]))
        d = float(step[k - 1, j])
        if abs(d - 2 * np.pi) < max_step:
            raise TrajectoryError(
                f"the line takes joint {j + 1} past +-180 deg {where(k)} (the IK wraps it by 360 deg); "
                "split the move or choose another start configuration"
            )
        raise TrajectoryError(
            f"the line passes a singularity {where(k)}: joint {j + 1} jumps by {np.degrees(d):.1f} deg "
            f"in one sample (more than max_step = {np.degrees(max_step):.1f} deg); keep the wrist away "
            "from q5 = 0 and the wrist centre away from the base axis, or move there in joint space"
        )

    # 4. joint speeds and accelerations, by finite differences of the sampled joints
    qd = np.gradient(q, t, axis=0)
    qd[0] = qd[-1] = 0.0  # rest to rest
    qdd = np.gradient(qd, t, axis=0)
    ratio_v = np.abs(qd) / arm.v_max
    ratio_a = np.abs(qdd) / arm.a_max
    worst_v, worst_a = float(ratio_v.max()), float(ratio_a.max())
    if max(worst_v, worst_a) > 1.0 + LIMIT_RTOL:
        # Slowing the same line down in time by c divides joint speeds by c and joint
        # accelerations by c^2, and is the trapezoid of the limits (v/c, a/c^2).
        c = max(worst_v, np.sqrt(worst_a), 1.0) * SLOW_DOWN_MARGIN
        if worst_v > 1.0 + LIMIT_RTOL:
            name, ratio, limit, unit, val = "speed", ratio_v, arm.v_max, "deg/s", qd
        else:
            name, ratio, limit, unit, val = "acceleration", ratio_a, arm.a_max, "deg/s^2", qdd
        k, j = np.unravel_index(int(np.argmax(ratio)), ratio.shape)
        parts = []
        if L > ZERO_MOVE_RAD:
            parts += [
                f"v_lin = {_floor3(lim[0] / c)} m/s",
                f"a_lin = {_floor3(lim[1] / c**2)} m/s^2",
            ]
        if Theta > ZERO_MOVE_RAD:
            parts += [
                f"w_max = {_floor3(lim[2] / c)} rad/s",
                f"dw_max = {_floor3(lim[3] / c**2)} rad/s^2",
            ]
        from labkit.errors import TrajectoryTooFastError  # (kept here: one hunk to merge)

        raise TrajectoryTooFastError(
            f"the line needs joint {j + 1} {name} {np.degrees(abs(val[k, j])):.0f} {unit} {where(int(k))}, "
            f"{float(ratio[k, j]):.2f} times its limit of {np.degrees(limit[j]):.0f} {unit}; slow it down "
            f"{c:.2f} times, to {T * c:.2f} s instead of {T:.2f} s, with " + ", ".join(parts),
            slowdown=float(c),
        )
    return JointTrajectory(t, q, qd, qdd, T, rate)


def _floor3(x: float) -> str:
    """``x`` rounded down to 3 significant figures, as text."""
    if x <= 0:
        return "0"
    e = int(np.floor(np.log10(x))) - 2
    return f"{np.floor(x / 10.0**e) * 10.0**e:.{max(-e, 0)}f}"


def _single(sol, k: int):
    from labkit.kinematics.arm import IKSolution

    return IKSolution(sol.q[k], sol.valid[k], sol.within_limits[k])


def _walk_branches(qs: np.ndarray, valid: np.ndarray, q_start: np.ndarray) -> np.ndarray:
    """Joints (M, 6) following, from ``q_start``, the valid branch nearest each previous sample.

    ``qs`` (M, 8, 6) and ``valid`` (M, 8) are the IK of every sample. A loop over samples
    (each step is one small vectorised choice among 8 branches)."""
    m = qs.shape[0]
    q = np.empty((m, 6))
    q[0] = q_start
    prev = q_start
    for k in range(1, m):
        d = np.where(valid[k], ((qs[k] - prev) ** 2).sum(axis=-1), np.inf)
        cur = qs[k, int(np.argmin(d))].copy()
        if abs(np.sin(cur[4])) < WRIST_SINGULAR_EPS:
            # only q4 + q6 is determined (R_36 depends on it alone when q5 = 0): keep q4
            total = cur[3] + cur[5]
            cur[3] = prev[3]
            cur[5] = prev[5] + _wrap(total - prev[3] - prev[5])
        q[k] = cur
        prev = cur
    return q


def _wrap(x):
    return (np.asarray(x) + np.pi) % (2 * np.pi) - np.pi


# -- chaining ----------------------------------------------------------------------------------
def concatenate(segments: Sequence[JointTrajectory]) -> JointTrajectory:
    """Chain trajectories end to start into one, shifting their times.

    Each segment must start where the previous one ends (joints and velocities within
    :data:`JOIN_TOL`); the duplicated junction sample is dropped. Zero-length segments vanish.

    Raises
    ------
    labkit.errors.TrajectoryError
        For an empty list, mismatched joint counts or rates, or a segment that does not start
        where the previous one ends.

    Examples
    --------
    >>> import numpy as np
    >>> a = trapezoidal([0.0], [1.0], v_max=1.0, a_max=1.0, rate=10)
    >>> b = quintic([1.0], [0.0], v_max=1.0, a_max=1.0, rate=10)
    >>> ab = concatenate([a, b])
    >>> bool(np.isclose(ab.duration, a.duration + b.duration)), len(ab) == len(a) + len(b) - 1
    (True, True)
    """
    segs = list(segments)
    if not segs:
        raise TrajectoryError("concatenate needs at least one trajectory")
    for i, seg in enumerate(segs):
        if not isinstance(seg, JointTrajectory):
            raise TrajectoryError(f"segment {i} is a {type(seg).__name__}, not a JointTrajectory")
    first = segs[0]
    ts, qs, qds, qdds = [first.t], [first.q], [first.qd], [first.qdd]
    offset = first.duration
    prev = first
    for i, seg in enumerate(segs[1:], start=1):
        if seg.n_joints != first.n_joints:
            raise TrajectoryError(
                f"segment {i} has {seg.n_joints} joints, segment 0 has {first.n_joints}"
            )
        if not np.isclose(seg.rate, first.rate):
            raise TrajectoryError(
                f"segment {i} is sampled at {seg.rate} Hz, segment 0 at {first.rate} Hz"
            )
        dq = float(np.abs(seg.q[0] - prev.q[-1]).max())
        if dq > JOIN_TOL:
            raise TrajectoryError(
                f"segment {i} starts {dq:.3g} rad away from where segment {i - 1} ends; plan it from "
                f"segment {i - 1}'s last sample (its .q_end)"
            )
        dqd = float(np.abs(seg.qd[0] - prev.qd[-1]).max())
        if dqd > JOIN_TOL:
            raise TrajectoryError(
                f"segment {i} starts at a joint speed {dqd:.3g} rad/s different from the end of segment "
                f"{i - 1}: the velocity would jump"
            )
        if len(seg) > 1:
            ts.append(seg.t[1:] + offset)
            qs.append(seg.q[1:])
            qds.append(seg.qd[1:])
            qdds.append(seg.qdd[1:])
            offset += seg.duration
        prev = seg
    return JointTrajectory(
        np.concatenate(ts),
        np.concatenate(qs),
        np.concatenate(qds),
        np.concatenate(qdds),
        offset,
        first.rate,
    )
