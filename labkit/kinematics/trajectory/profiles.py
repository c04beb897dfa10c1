r"""Joint-space moves: the trapezoidal and quintic time laws, the sampled :class:`JointTrajectory`.

Every move here is *rest to rest* and follows one normalised profile :math:`s(t)`,
:math:`s(0) = 0`, :math:`s(T) = 1`, shared by all joints:

.. math::

    q(t) = q_0 + (q_1 - q_0)\, s(t), \qquad
    \dot q(t) = (q_1 - q_0)\, \dot s(t), \qquad
    \ddot q(t) = (q_1 - q_0)\, \ddot s(t),

so every joint starts and stops at the same instants and the arm moves along the straight line
from :math:`q_0` to :math:`q_1` in joint space. With :math:`D_j = |q_{1,j} - q_{0,j}|` and
per-joint limits :math:`|\dot q_j| \le v_j`, :math:`|\ddot q_j| \le a_j`, the limits on the common
profile are

.. math::

    |\dot s| \le \min_j \frac{v_j}{D_j} = \frac{1}{k_v}, \qquad
    |\ddot s| \le \min_j \frac{a_j}{D_j} = \frac{1}{k_a}, \qquad
    k_v = \max_j \frac{D_j}{v_j}, \quad k_a = \max_j \frac{D_j}{a_j},

and the fastest profile under them gives the minimum duration of a synchronised move
(:func:`trapezoidal`, :func:`quintic`; the derivations are in their docstrings). Joints timed
independently could each finish sooner, but they would not move together along one line.
:func:`concatenate` chains moves.

Samples are taken at the control rate, :data:`CONTROL_RATE_HZ` = 240 Hz by default (PyBullet's
default time step), at :math:`t_k = k / \text{rate}`, plus the end time :math:`T` if it does not
fall on a tick, so the last sample is always exactly :math:`q_1`. A move is refused before
anything is allocated if it would need more than :data:`MAX_SAMPLES` samples.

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

from labkit._validate import as_joints
from labkit.errors import ConfigurationError, JointLimitError, TrajectoryError
from labkit.kinematics.closed_form import LIMIT_TOL

__all__ = [
    "CONTROL_RATE_HZ",
    "MAX_SAMPLES",
    "JointTrajectory",
    "minimum_duration",
    "trapezoidal",
    "quintic",
    "concatenate",
]

#: Control rate (Hz) at which trajectories are sampled: PyBullet's default time step is 1/240 s.
CONTROL_RATE_HZ = 240.0

#: Most samples one move may have (over an hour at 240 Hz; a trapezoidal move holds about 230
#: bytes per sample while it is built, a Cartesian line about 1 kB). A longer move or a higher
#: rate is refused with a :class:`~labkit.errors.ConfigurationError` before any allocation.
MAX_SAMPLES = 10**6

#: A move whose largest joint displacement is below this (rad) is a zero-length move.
ZERO_MOVE_RAD = 1e-12

#: Sample times closer than this (s) to the end time are snapped onto it.
TIME_EPS = 1e-9

#: Largest joint mismatch (rad) and velocity mismatch (rad/s) where :func:`concatenate` joins
#: segments.
JOIN_TOL = 1e-9

#: Peak of :math:`ds/d\tau` and of :math:`|d^2s/d\tau^2|` of the quintic
#: :math:`10\tau^3 - 15\tau^4 + 6\tau^5`.
QUINTIC_PEAK_VEL = 1.875
QUINTIC_PEAK_ACC = 10.0 / np.sqrt(3.0)


@dataclass(frozen=True)
class JointTrajectory:
    """A sampled joint trajectory.

    Attributes
    ----------
    t : ndarray, shape (M,)
        Sample times (s), from 0 to ``duration``; spaced ``1 / rate`` apart except possibly the
        last.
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
            f"{name} must be a positive number or {n} positive numbers (one per joint), got "
            f"{value!r}"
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


def _sample_times(T: float, rate: float, what: str = "the move") -> np.ndarray:
    """``k / rate`` for ``k = 0 .. floor(T rate)``, with the end time ``T`` appended (or snapped
    on); refused before allocating if that is more than :data:`MAX_SAMPLES` samples."""
    ticks = np.floor(T * rate + TIME_EPS * rate)
    if not ticks + 2 <= MAX_SAMPLES:  # + 1 for t = 0, + 1 for an end time between ticks
        raise ConfigurationError(
            f"{what} lasts {T:.6g} s: sampled at {rate:.6g} Hz it needs {ticks + 2:.6g} samples, "
            f"more than MAX_SAMPLES = {MAX_SAMPLES}; sample it at a lower rate (the control rate "
            f"is {CONTROL_RATE_HZ:g} Hz) or split the move"
        )
    n = int(ticks)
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
        outside the joint limits. :class:`labkit.errors.ConfigurationError` for a rate that is
        not a positive number, or that would take more than :data:`MAX_SAMPLES` samples.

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
    t = _sample_times(T, rate, "the trapezoidal move")
    return _from_profile(q0, q1, t, *_trapezoid_profile(t, T, t_a), T, rate)


def quintic(
    q0, q1, v_max=None, a_max=None, *, rate: float = CONTROL_RATE_HZ, arm=None
) -> JointTrajectory:
    r"""Synchronised joint move along the quintic :math:`s = 10\tau^3 - 15\tau^4 + 6\tau^5`,
    :math:`\tau = t/T`.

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
    t = _sample_times(T, rate, "the quintic move")
    return _from_profile(q0, q1, t, *_quintic_profile(t, T), T, rate)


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
                f"segment {i} starts {dq:.3g} rad away from where segment {i - 1} ends; plan it "
                f"from segment {i - 1}'s last sample (its .q_end)"
            )
        dqd = float(np.abs(seg.qd[0] - prev.qd[-1]).max())
        if dqd > JOIN_TOL:
            raise TrajectoryError(
                f"segment {i} starts at a joint speed {dqd:.3g} rad/s different from the end of "
                f"segment {i - 1}: the velocity would jump"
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
