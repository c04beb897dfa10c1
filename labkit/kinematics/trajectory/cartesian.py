r"""Straight Cartesian lines of the tool, sampled at the control rate and solved by the closed-form
IK.

:func:`cartesian_line` moves the tool (or flange) along a straight segment: position linear,
orientation by :func:`~labkit.kinematics.rotations.slerp`, timed by the trapezoid of
:mod:`labkit.kinematics.trajectory.profiles` on the path parameter, and converted to joints with
the closed-form IK of eqs. (8)-(26), branch by branch. It runs in named steps: check the inputs
and the start pose, time the line, sample its poses, solve them, check they are reachable, follow
one branch, check continuity and joint limits, then joint speeds and accelerations. Each check
names the first sample that fails and where on the line it is.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from labkit._validate import as_joints, as_poses
from labkit.errors import ConfigurationError, TrajectoryError, TrajectoryTooFastError
from labkit.kinematics.closed_form import SINGULAR_WRIST_EPS
from labkit.kinematics.rotations import angle_between, rotvec_from_matrix, slerp, wrap_angle
from labkit.kinematics.trajectory.profiles import (
    CONTROL_RATE_HZ,
    ZERO_MOVE_RAD,
    JointTrajectory,
    _check_rate,
    _check_within_limits,
    _limits,
    _sample_times,
    _trapezoid_profile,
    _trapezoid_timing,
    _zero_move,
)

__all__ = [
    "cartesian_line",
    "MAX_JOINT_STEP_RAD",
    "DEFAULT_V_LIN",
    "DEFAULT_A_LIN",
    "DEFAULT_W_MAX",
    "DEFAULT_DW_MAX",
]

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

#: Default Cartesian limits: linear speed (m/s), linear acceleration (m/s^2), angular speed
#: (rad/s) and angular acceleration (rad/s^2) of the tool. Near the front of the seed arm's
#: work area 1 m/s^2 of the tool already asks about 10 rad/s^2 of the elbow (limit 8), hence 0.5.
DEFAULT_V_LIN = 0.25
DEFAULT_A_LIN = 0.5
DEFAULT_W_MAX = 1.0
DEFAULT_DW_MAX = 2.0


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

    (:func:`~labkit.kinematics.rotations.slerp`), so the tool point moves at speed
    :math:`L \dot s` (:math:`L = |p_1 - p_0|`) and turns at :math:`\Theta \dot s`
    (:math:`\Theta = |r|`) about a fixed axis. :math:`s(t)` is the fastest trapezoid under the
    Cartesian limits: exactly :func:`~labkit.kinematics.trajectory.trapezoidal` with
    :math:`D = (L, \Theta)`, :math:`v = (v_{lin}, \omega_{max})`,
    :math:`a = (a_{lin}, \dot\omega_{max})`.

    Each sample is solved with the closed-form IK (eqs. 8-26, :meth:`Arm.ik_tool`, all samples
    at once); the branch is then chosen sample by sample, the one nearest the previous sample,
    starting from ``q_start``. At a singular wrist sample (:math:`|\sin q_5|` below
    :data:`~labkit.kinematics.closed_form.SINGULAR_WRIST_EPS`, where only :math:`q_4 + q_6` is
    determined) :math:`q_4` is kept from the previous sample. ``qd`` and ``qdd`` are second-order
    finite differences of the sampled joints (``numpy.gradient``), which is what a
    position-controlled servo will see; the ends are at rest.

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
        Sampling rate (Hz), default :data:`~labkit.kinematics.trajectory.CONTROL_RATE_HZ`.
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
        If ``T_start`` is not the pose of ``q_start``; if the line leaves the workspace; if a
        joint would leave its limits; if the joints jump (a singularity on the line); if the line
        needs joint speeds or accelerations above the arm's limits (the message says by how much,
        and gives Cartesian limits that slow the same line down enough: joint speeds scale with
        :math:`1/c` and accelerations with :math:`1/c^2` when the line takes :math:`c` times
        longer).
    labkit.errors.JointLimitError
        If ``q_start`` is outside the joint limits.
    labkit.errors.ConfigurationError
        For a bad ``rate`` or ``max_step``, or a line that would need more than
        :data:`~labkit.kinematics.trajectory.MAX_SAMPLES` samples.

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
    T0, T1, q_start, lim, max_step = _checked_inputs(
        T_start, T_goal, q_start, (v_lin, a_lin, w_max, dw_max), max_step
    )
    _check_within_limits(arm, "q_start", q_start)
    _check_start_pose(arm, T0, q_start, tool)
    L, Theta = _path_lengths(T0, T1)
    if max(L, Theta) <= ZERO_MOVE_RAD:
        return _zero_move(q_start, rate)
    T, t_a = _line_timing(L, Theta, lim)
    line = _sample_line(T0, T1, T, t_a, rate, tool)
    sol = arm.ik_tool(line.poses) if tool else arm.ik(line.poses)
    _check_reachable(arm, line, sol)
    q = _walk_branches(sol.q, sol.valid, q_start)
    _check_continuity_and_limits(arm, line, q, max_step)
    qd, qdd = _joint_rates(q, line.t)
    _check_joint_rates(arm, line, qd, qdd, lim, L, Theta, T)
    return JointTrajectory(line.t, q, qd, qdd, T, rate)


# -- the steps ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class _Line:
    """The samples of a line: times ``t`` (M,), path parameter ``s`` (M,), poses (M, 4, 4) of the
    tool (``tool``) or flange."""

    t: np.ndarray
    s: np.ndarray
    poses: np.ndarray
    tool: bool

    @property
    def frame(self) -> str:
        return "T_07 (tool)" if self.tool else "T_06 (flange)"

    @property
    def n(self) -> int:
        return int(self.t.shape[0])

    def where(self, k: int) -> str:
        """Where sample ``k`` is, for a message."""
        return (
            f"at t = {self.t[k]:.3f} s ({100 * self.s[k]:.0f}% along the line, {self.frame[:4]} "
            f"position [{', '.join(f'{v:.3f}' for v in self.poses[k, :3, 3])}] m)"
        )


def _checked_inputs(T_start, T_goal, q_start, limits, max_step):
    """``(T0, T1, q_start, lim, max_step)`` checked: single poses, one joint vector, positive limits
    ``(v_lin, a_lin, w_max, dw_max)`` and a positive ``max_step``."""
    T0 = as_poses(T_start, "T_start")
    T1 = as_poses(T_goal, "T_goal")
    if T0.shape != (4, 4) or T1.shape != (4, 4):
        raise TrajectoryError(
            f"T_start and T_goal must be single poses (4, 4), got {T0.shape} and {T1.shape}"
        )
    q_start = as_joints(q_start, 6, "q_start")
    if q_start.shape != (6,):
        raise TrajectoryError(f"q_start must be one joint vector (6,), got {q_start.shape}")
    lim = _limits("v_lin, a_lin, w_max, dw_max", list(limits), 4)
    try:
        max_step = float(max_step)
    except (TypeError, ValueError):
        raise ConfigurationError(
            f"max_step must be a number of radians, got {max_step!r}"
        ) from None
    if not max_step > 0:
        raise ConfigurationError(f"max_step must be > 0 rad, got {max_step}")
    return T0, T1, q_start, lim, max_step


def _check_start_pose(arm, T0, q_start, tool: bool) -> None:
    """Raise unless ``T0`` is the tool (or flange) pose of ``q_start`` to :data:`START_POSE_TOL`."""
    frame = "T_07 (tool)" if tool else "T_06 (flange)"
    T_q = arm.fk_tool(q_start) if tool else arm.fk(q_start)
    dp = float(np.linalg.norm(T_q[:3, 3] - T0[:3, 3]))
    dr = float(angle_between(T_q[:3, :3], T0[:3, :3]))
    if dp > START_POSE_TOL or dr > START_POSE_TOL:
        other = "tool=False" if tool else "tool=True"
        fk = "arm.fk_tool" if tool else "arm.fk"
        raise TrajectoryError(
            f"T_start is not the {frame} pose of q_start: it is {dp:.3g} m and "
            f"{np.degrees(dr):.3g} deg away from it; pass T_start = {fk}(q_start), or {other} "
            "if T_start is the other frame"
        )


def _path_lengths(T0, T1) -> tuple[float, float]:
    """Length ``L`` (m) and turn ``Theta`` (rad) of the line from ``T0`` to ``T1``."""
    r = rotvec_from_matrix(T0[:3, :3].T @ T1[:3, :3])
    return float(np.linalg.norm(T1[:3, 3] - T0[:3, 3])), float(np.linalg.norm(r))


def _line_timing(L: float, Theta: float, lim) -> tuple[float, float]:
    """``(T, t_a)`` of the fastest trapezoid on the path parameter under the Cartesian limits
    ``lim = (v_lin, a_lin, w_max, dw_max)``: :func:`trapezoidal`'s with :math:`D = (L, \\Theta)`."""
    k_v = max(L / lim[0], Theta / lim[2])
    k_a = max(L / lim[1], Theta / lim[3])
    return _trapezoid_timing(k_v, k_a)


def _sample_line(T0, T1, T: float, t_a: float, rate: float, tool: bool) -> _Line:
    """The poses of the line at the control ticks: position linear, orientation by slerp; the end
    samples are ``T0`` and ``T1`` exactly."""
    t = _sample_times(T, rate, "the Cartesian line")
    s, _sd, _sdd = _trapezoid_profile(t, T, t_a)
    poses = np.zeros((t.shape[0], 4, 4))
    poses[:, :3, :3] = slerp(T0[:3, :3], T1[:3, :3], s)
    poses[:, :3, 3] = T0[:3, 3] + s[:, None] * (T1[:3, 3] - T0[:3, 3])
    poses[:, 3, 3] = 1.0
    poses[0], poses[-1] = T0, T1
    return _Line(t, s, poses, tool)


def _check_reachable(arm, line: _Line, sol) -> None:
    """Raise at the first sample (the goal first) without an IK branch: the line leaves the
    workspace."""
    reachable = sol.valid.any(axis=-1)
    if reachable.all():
        return
    last = line.n - 1
    k = last if not reachable[-1] else int(np.argmin(reachable))
    T6 = line.poses[k] @ arm.T_76 if line.tool else line.poses[k]
    what = (
        "T_goal" if k == last else f"the line leaves the workspace {line.where(k)}: the pose there"
    )
    raise TrajectoryError(f"{what} {arm.why_unreachable(T6, _single(sol, k))}")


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
        if abs(np.sin(cur[4])) < SINGULAR_WRIST_EPS:  # the IK kernel chose q4 there
            # only q4 + q6 is determined (R_36 depends on it alone when q5 = 0): keep q4
            total = cur[3] + cur[5]
            cur[3] = prev[3]
            cur[5] = prev[5] + wrap_angle(total - prev[3] - prev[5])
        q[k] = cur
        prev = cur
    return q


def _check_continuity_and_limits(arm, line: _Line, q, max_step: float) -> None:
    """Raise at the first sample where a joint leaves its limits or jumps by more than
    ``max_step`` (a singularity, or a joint wrapping at +-180 deg), whichever comes first."""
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
            f"the line breaks joint {j + 1}'s limits {line.where(k)}: it needs "
            f"{np.degrees(q[k, j]):.2f} deg, outside [{np.degrees(arm.q_min[j]):.0f}, "
            f"{np.degrees(arm.q_max[j]):.0f}] deg; split the move (e.g. a joint move first) or "
            "choose another start configuration"
        )
    if np.isfinite(k_jump):
        k = int(k_jump)
        j = int(np.argmax(step[k - 1]))
        d = float(step[k - 1, j])
        if abs(d - 2 * np.pi) < max_step:
            raise TrajectoryError(
                f"the line takes joint {j + 1} past +-180 deg {line.where(k)} (the IK wraps it "
                "by 360 deg); split the move or choose another start configuration"
            )
        raise TrajectoryError(
            f"the line passes a singularity {line.where(k)}: joint {j + 1} jumps by "
            f"{np.degrees(d):.1f} deg in one sample (more than max_step = "
            f"{np.degrees(max_step):.1f} deg); keep the wrist away from q5 = 0 and the wrist "
            "centre away from the base axis, or move there in joint space"
        )


def _joint_rates(q, t) -> tuple[np.ndarray, np.ndarray]:
    """Joint speeds and accelerations (M, 6) by finite differences, at rest at both ends."""
    qd = np.gradient(q, t, axis=0)
    qd[0] = qd[-1] = 0.0  # rest to rest
    return qd, np.gradient(qd, t, axis=0)


def _check_joint_rates(arm, line: _Line, qd, qdd, lim, L: float, Theta: float, T: float) -> None:
    """Raise :class:`~labkit.errors.TrajectoryTooFastError` if a joint speed or acceleration
    exceeds the arm's limit, with the slowdown (and the Cartesian limits) that make the same line
    feasible."""
    ratio_v = np.abs(qd) / arm.v_max
    ratio_a = np.abs(qdd) / arm.a_max
    worst_v, worst_a = float(ratio_v.max()), float(ratio_a.max())
    if max(worst_v, worst_a) <= 1.0 + LIMIT_RTOL:
        return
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
    raise TrajectoryTooFastError(
        f"the line needs joint {j + 1} {name} {np.degrees(abs(val[k, j])):.0f} {unit} "
        f"{line.where(int(k))}, {float(ratio[k, j]):.2f} times its limit of "
        f"{np.degrees(limit[j]):.0f} {unit}; slow it down {c:.2f} times, to {T * c:.2f} s "
        f"instead of {T:.2f} s, with " + ", ".join(parts),
        slowdown=float(c),
    )


def _floor3(x: float) -> str:
    """``x`` rounded down to 3 significant figures, as text."""
    if x <= 0:
        return "0"
    e = int(np.floor(np.log10(x))) - 2
    return f"{np.floor(x / 10.0**e) * 10.0**e:.{max(-e, 0)}f}"


def _single(sol, k: int):
    from labkit.kinematics.arm import IKSolution

    return IKSolution(sol.q[k], sol.valid[k], sol.within_limits[k])
