"""The arm controller: inverse kinematics, trajectory planning and interpolation (the paper's
"arm platform process", section 1.2), over the rig's I/O only.

It plans with :mod:`labkit.kinematics` (closed-form IK, synchronised trapezoids, Cartesian
lines), streams the samples at the control rate, and watches the joint readings: a tracking
error beyond :data:`TRACKING_LIMIT` means the arm has hit something (a real robot's collision
detection works the same way, from motor currents or position lag).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from labkit.errors import TrajectoryError, TrajectoryTooFastError, UnreachableError
from labkit.kinematics import SEED_ARM
from labkit.kinematics.trajectory import cartesian_line, trapezoidal

__all__ = [
    "ArmController",
    "MoveResult",
    "Playback",
    "play",
    "tracking_error",
    "TRACKING_LIMIT",
    "SPEED_SCALE",
    "down_pose",
]

#: Joint tracking error (rad) that counts as a collision.
TRACKING_LIMIT = 0.12
#: Fraction of the arm's speed and acceleration limits used for joint moves.
SPEED_SCALE = 0.8
#: Tool speed and acceleration limits for straight-line moves (m/s, m/s^2; rad/s, rad/s^2).
LINE_V, LINE_A, LINE_W, LINE_DW = 0.25, 1.0, 1.5, 5.0
#: A line too fast for the joints (near a singular wrist) is slowed down by the factor its
#: :class:`~labkit.errors.TrajectoryTooFastError` names, at most this often ...
LINE_RETRIES = 2
#: ... and never below this fraction of the tool speed and acceleration limits above.
MIN_LINE_SPEED = 0.25
#: A joint-space stand-in for a short line may move no joint further than this (rad).
MAX_FALLBACK_JOINT_STEP = 0.6
#: Joints are considered settled below this error (rad) ...
SETTLE_TOL = 2e-3
#: ... or after this long (s).
SETTLE_TIMEOUT = 0.4


@dataclass(frozen=True)
class MoveResult:
    """Outcome of one move: ``ok``; ``collision`` if tracking was lost; the time it took (s) and the
    largest tracking error seen (rad)."""

    ok: bool
    collision: bool
    duration: float
    max_tracking_error: float


def tracking_error(readings, q) -> float:
    """The tracking error (rad): the largest joint's distance between the readings and the
    target, ``max_j |readings_j - q_j|``."""
    return float(np.abs(readings - q).max())


class Playback:
    """One segment of joint targets, played a tick each, and its tracking check: the one code
    both the in-process controller (:func:`play`) and the bus's driver in the simulator
    (:class:`labkit.bus.lockstep.LockstepServer`) run, so both stop at the same tick with the
    same errors, bit for bit (ros2_control's ``joint_trajectory_controller`` likewise takes the
    whole trajectory with its path and goal tolerances).

    Parameters
    ----------
    q : array (n, 6)
        The targets, one row a tick (rad).
    qd : array (n, 6) or None
        Their feed-forward velocities (rad/s).
    path_tol, goal_tol : float or None
        Stop after the first step whose :func:`tracking_error` is above ``path_tol`` (tracking
        lost), or at or below ``goal_tol`` (settled); ``None``: no such check.

    Examples
    --------
    >>> pb = Playback(np.zeros((3, 6)), None, path_tol=0.1)
    >>> pb.observe(np.full(6, 0.05)), pb.observe(np.full(6, 0.2)), pb.n, pb.worst
    (False, True, 2, 0.2)
    """

    def __init__(self, q, qd=None, path_tol: float | None = None, goal_tol: float | None = None):
        self.q = q
        self.qd = qd
        self.path_tol, self.goal_tol = path_tol, goal_tol
        #: Targets played so far, the largest and the last tracking error seen (rad).
        self.n, self.worst, self.last = 0, 0.0, None

    def target(self):
        """The next tick's target and velocity (``None`` without velocities)."""
        return self.q[self.n], (None if self.qd is None else self.qd[self.n])

    def observe(self, readings) -> bool:
        """The readings after the step that played :meth:`target`; whether the segment stops."""
        err = tracking_error(readings, self.q[self.n])
        self.n += 1
        self.worst = max(self.worst, err)
        self.last = err
        return (
            self.n == len(self.q)
            or (self.path_tol is not None and err > self.path_tol)
            or (self.goal_tol is not None and err <= self.goal_tol)
        )


def play(io, pb: Playback) -> Playback:
    """Play segment ``pb`` on ``io`` a tick at a time (the in-process driver); returns it, its
    counts filled in."""
    if len(pb.q) == 0:
        return pb
    while True:
        io.command(*pb.target())
        if pb.observe(io.joints()):
            return pb


class ArmController:
    """Plans and executes arm motions through a :class:`labkit.sim.bench.world.RigIO`.

    Parameters
    ----------
    io : RigIO
    arm : Arm
        The kinematic model the controller believes in (default the seed arm).
    """

    def __init__(self, io, arm=SEED_ARM):
        self.io = io
        self.arm = arm
        self.rate = 1.0 / io.dt  # the control rate: one trajectory sample per control tick

    # -- planning -------------------------------------------------------------------------------
    def joints_for(self, T_07, q_ref=None) -> np.ndarray:
        r"""The within-limits IK branch for tool pose ``T_07`` that is quickest to reach from
        ``q_ref`` (default: the joints now).

        "Quickest" is the synchronised move's duration, :math:`\max_j |\Delta q_j| / v_j`: the
        sum of squared joint differences can prefer reaching over the robot's back (a 170 degree
        turn of the base beats a large elbow change), which then swings the load round.

        Raises :class:`labkit.errors.UnreachableError` with the reason.
        """
        q_ref = self.io.joints() if q_ref is None else np.asarray(q_ref, dtype=np.float64)
        sol = self.arm.ik_tool(T_07)
        if not sol.within_limits.any():
            return self.arm.ik_nearest(T_07, q_ref, tool=True)  # raises with the reason
        qs = sol.closest_representatives(q_ref)  # the short way round for joints spanning 2 pi
        cost = np.where(sol.within_limits, self.move_time(qs, q_ref), np.inf)
        return qs[int(np.argmin(cost))]

    def move_time(self, q, q_ref) -> np.ndarray:
        r"""Seconds a synchronised joint move from ``q_ref`` to ``q`` (..., 6) takes at full
        joint speed, :math:`\max_j |q_j - q_{\mathrm{ref},j}| / v_j` (shape ``(...)``): the slowest
        joint sets the pace."""
        return (np.abs(np.asarray(q) - q_ref) / self.arm.v_max).max(axis=-1)

    def joints_along(self, poses, q_ref=None, prefer=None) -> list[np.ndarray]:
        """Joints for a sequence of tool poses (approach, grasp, lift ...) on *one* IK branch.

        Every pose of the sequence must be reachable within the limits on the same branch (same
        shoulder, elbow and wrist choice), so the moves between them are small and never
        reconfigure the arm with a load in the hand. Among such branches the one quickest to reach
        from ``q_ref`` is taken (``prefer(q_first) -> float`` is added to that cost, in seconds).

        Raises :class:`labkit.errors.UnreachableError` if no branch serves the whole sequence.
        """
        q_ref = self.io.joints() if q_ref is None else np.asarray(q_ref, dtype=np.float64)
        sols = [self.arm.ik_tool(T_07) for T_07 in poses]
        ok = np.logical_and.reduce([s.within_limits for s in sols])
        if not ok.any():
            for T_07, s in zip(poses, sols):
                if not s.within_limits.any():
                    self.arm.ik_nearest(T_07, q_ref, tool=True)  # raises with the reason
            raise UnreachableError(
                "no single IK branch reaches every pose of the pick within the joint limits"
            )
        best, best_cost = None, np.inf
        for b in np.flatnonzero(ok):
            qs, prev = [], q_ref
            for s in sols:
                q = s.closest_representatives(prev)[b]
                qs.append(q)
                prev = q
            cost = float(self.move_time(qs[0], q_ref))
            if prefer is not None:
                cost += float(prefer(qs[0]))
            if cost < best_cost:
                best, best_cost = qs, cost
        return best

    def _start(self, q_start=None) -> np.ndarray:
        """Planning starts from the readings, clipped into the limits (a servo may overshoot a
        limit by a hair)."""
        q = self.io.joints() if q_start is None else np.asarray(q_start, dtype=np.float64)
        return np.clip(q, self.arm.q_min, self.arm.q_max)

    def plan_joints(self, q_goal, q_start=None):
        q_start = self._start(q_start)
        return trapezoidal(
            q_start,
            q_goal,
            self.arm.v_max * SPEED_SCALE,
            self.arm.a_max * SPEED_SCALE,
            rate=self.rate,
            arm=self.arm,
        )

    def plan_line(self, T_07_goal, q_start=None):
        """A straight tool line to ``T_07_goal``.

        Near a singular wrist the line needs joint rates beyond the limits: the planner's
        :class:`~labkit.errors.TrajectoryTooFastError` says how many times slower it must go
        (``slowdown``; speeds scale with it, accelerations with its square), and the line is
        planned again that much slower (:data:`LINE_RETRIES` times at most, never below
        :data:`MIN_LINE_SPEED`) before giving up. Any other trajectory error is raised at once:
        slowing down cannot help.
        """
        q_start = self._start(q_start)
        T_07_start = self.arm.fk_tool(q_start)
        k = 1.0  # the fraction of the tool's speed limits
        for attempt in range(LINE_RETRIES + 1):
            try:
                return cartesian_line(
                    self.arm,
                    T_07_start,
                    T_07_goal,
                    q_start,
                    LINE_V * k,
                    LINE_A * k * k,
                    LINE_W * k,
                    LINE_DW * k * k,
                    rate=self.rate,
                )
            except TrajectoryTooFastError as exc:
                if attempt == LINE_RETRIES or k <= MIN_LINE_SPEED:
                    raise
                k = max(k / exc.slowdown, MIN_LINE_SPEED)

    # -- execution ------------------------------------------------------------------------------
    def _play(self, pb: Playback) -> Playback:
        """Play a segment: through the I/O's own driver where it has one (the bus's
        :meth:`labkit.bus.lockstep.BusIO.play`, one message for the whole segment), else tick by
        tick here (:func:`play`)."""
        driver = getattr(self.io, "play", None)
        return play(self.io, pb) if driver is None else driver(pb)

    def execute(self, traj) -> MoveResult:
        """Stream a trajectory to the joint servos; stop at once if tracking is lost."""
        t0 = self.io.time
        pb = self._play(Playback(traj.q, traj.qd, path_tol=TRACKING_LIMIT))
        worst = pb.worst
        if pb.last is not None and pb.last > TRACKING_LIMIT:
            self.io.command(self.io.joints())  # hold where it is
            return MoveResult(False, True, self.io.time - t0, worst)
        settled = self.settle(traj.q[-1])
        worst = max(worst, settled)
        return MoveResult(
            settled <= TRACKING_LIMIT, settled > TRACKING_LIMIT, self.io.time - t0, worst
        )

    def settle(self, q_goal) -> float:
        """Hold ``q_goal`` until the joints are within :data:`SETTLE_TOL` or the timeout; returns
        the remaining error (rad)."""
        n = int(round(SETTLE_TIMEOUT / self.io.dt))
        err = tracking_error(self.io.joints(), q_goal)
        if err <= SETTLE_TOL or n == 0:
            return err
        targets = np.repeat(np.asarray(q_goal, dtype=np.float64)[None], n, axis=0)
        return self._play(Playback(targets, None, goal_tol=SETTLE_TOL)).last

    def move_joints(self, q_goal) -> MoveResult:
        return self.execute(self.plan_joints(q_goal))

    def move_to_pose(self, T_07) -> MoveResult:
        """Joint-space move to a tool pose (nearest IK branch)."""
        return self.move_joints(self.joints_for(T_07))

    def move_line(self, T_07, fallback: bool = True) -> MoveResult:
        """Straight-line tool move to ``T_07``; where no line is feasible (it passes the singular
        wrist, where joint 4 would have to flip) and ``fallback`` is set, a joint-space move to
        the same pose, which leaves the line by millimetres over a short move."""
        try:
            traj = self.plan_line(T_07)
        except TrajectoryError:
            if not fallback:
                raise
            q_now = self.io.joints()
            q_goal = self.joints_for(T_07, q_now)
            if np.abs(q_goal - q_now).max() > MAX_FALLBACK_JOINT_STEP:
                raise  # reaching it in joint space would reconfigure the arm: not a short move
            return self.move_joints(q_goal)
        return self.execute(traj)

    def tool_pose(self) -> np.ndarray:
        """Where the controller believes the tool is: FK of the joint readings."""
        return self.arm.fk_tool(self.io.joints())


def down_pose(x: float, y: float, z: float, yaw: float) -> np.ndarray:
    """Tool pose ``T_07`` at (x, y, z) pointing straight down, fingers closing across ``yaw``.

    The tool's z axis points down (-z of the base), its x axis along ``yaw`` (the pepper's long
    axis), so the fingers (which close along the tool's y) close across it.

    >>> import numpy as np
    >>> T = down_pose(0.4, 0.0, -0.25, 0.0)
    >>> T[:3, 2].tolist(), T[:3, 0].tolist()
    ([0.0, 0.0, -1.0], [1.0, 0.0, 0.0])
    """
    c, s = np.cos(yaw), np.sin(yaw)
    T = np.eye(4)
    T[:3, 0] = [c, s, 0.0]
    T[:3, 1] = [s, -c, 0.0]
    T[:3, 2] = [0.0, 0.0, -1.0]
    T[:3, 3] = [x, y, z]
    return T
