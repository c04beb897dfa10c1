"""The coordinator: the pick task as an explicit state machine (the paper's "coordination
process", section 1.2), with typed failures.

It talks to two parts through small interfaces, so each can be tested alone and could run as a
process of its own, as the paper's three do:

- the vision system (:class:`labkit.sim.bench.perception.VisionSystem`): ``targets(image)``;
- the arm controller (:class:`ArmInterface`; :class:`labkit.sim.bench.controller.ArmController`
  in one process, :class:`labkit.bus.pick.ArmProxy` when the arm is a process of its own);

and to the rig's I/O for the camera, the gripper and the clock. The sequence (section 4.1):

``POWER_ON -> LOOK -> DETECT -> PLAN -> APPROACH -> DESCEND -> GRASP -> LIFT -> TRANSPORT ->
RELEASE -> HOME -> DONE``; any state may end in ``FAILED`` with a :class:`Failure`. The state
machine itself (states with their times, the task's time budget, failure and recovery, and the
line between a physical failure and a bug) is :class:`labkit.sim.task.StateMachine`.

Poses are the tool in the base, ``T_07`` (paper eq. 7; ``T_07_grasp``, ``T_07_lift`` ... name
which one), and the calibrated camera in the base, ``T_BC`` (frames:
:mod:`labkit.sim.bench.world`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from typing import Protocol

import numpy as np

from labkit.errors import NonFiniteError, ShapeError, TrajectoryError, UnreachableError
from labkit.sim.bench.controller import SETTLE_TOL, ArmController, down_pose
from labkit.sim.bench.gripper import FINGER_MAX_OPENING
from labkit.sim.bench.layout import GRASP_Z
from labkit.sim.task import ERROR, Abort, StateMachine, TaskReport

__all__ = ["State", "Failure", "PickReport", "Coordinator"]


class VisionInterface(Protocol):
    """What the coordinator asks of the vision system
    (:class:`labkit.sim.bench.perception.VisionSystem`)."""

    def targets(self, image):  # recognised peppers, best first
        ...

    def finger_clearance(
        self, image, det, yaw: float, opening: float
    ) -> float:  # 0 = fingers clear
        ...


class ArmInterface(Protocol):
    """What the coordinator asks of the arm platform (the paper's arm process, section 1.2):
    :class:`labkit.sim.bench.controller.ArmController` in one process, or
    :class:`labkit.bus.pick.ArmProxy`, the same calls over the message bus. Arguments and
    results are arrays, lists of arrays and :class:`~labkit.sim.bench.controller.MoveResult`
    (so each call can travel as a message); the planning calls raise
    :class:`~labkit.errors.UnreachableError` or :class:`~labkit.errors.TrajectoryError`."""

    def joints_for(self, T_07, q_ref=None) -> np.ndarray: ...

    def joints_along(self, poses, q_ref=None, prefer=None) -> list: ...

    def move_time(self, q, q_ref): ...

    def move_joints(self, q_goal): ...

    def move_line(self, T_07): ...

    def move_to_pose(self, T_07): ...

    def tool_pose(self) -> np.ndarray: ...


class State(str, Enum):
    POWER_ON = "power_on"
    LOOK = "look"
    DETECT = "detect"
    PLAN = "plan"
    APPROACH = "approach"
    SERVO = "servo"
    DESCEND = "descend"
    GRASP = "grasp"
    LIFT = "lift"
    TRANSPORT = "transport"
    RELEASE = "release"
    HOME = "home"
    DONE = "done"
    FAILED = "failed"


class Failure(str, Enum):
    """Why a pick failed. The controller detects the first six; the scorer adds the three after
    them (:class:`labkit.sim.task.ScoreFailure`); ``error`` is a bug (:mod:`labkit.sim.task`)."""

    NOT_DETECTED = "not_detected"  # no recognised target in the image
    UNREACHABLE = "unreachable"  # no IK branch or no feasible trajectory
    COLLISION = "collision"  # tracking lost: the arm or gripper hit something
    GRASP_MISSED = "grasp_missed"  # the fingers closed on nothing
    TIMEOUT = "timeout"  # the task took longer than its budget
    RELEASE_FAILED = "release_failed"  # the fingers could not open over the bin
    DROPPED = "dropped"  # held at lift, not in the bin at the end (scorer)
    WRONG_OBJECT = "wrong_object"  # something other than a target pepper went to the bin (scorer)
    NOT_DELIVERED = "not_delivered"  # the controller thinks it succeeded, the bin says no (scorer)
    ERROR = ERROR  # an exception that is not a physical impossibility: a bug (see the traceback)


#: Height of the pre-grasp pose above the grasp (m) and of the lift.
APPROACH_HEIGHT = 0.09
LIFT_HEIGHT = 0.14
#: Hand turns tried for the release over the bin.
RELEASE_YAWS = 12
#: TCP height above the table when releasing over the bin (m).
RELEASE_HEIGHT = 0.20
#: A gap between the fingers below this after closing (m) means nothing is held.
MIN_GRASP_GAP = 0.016
#: In closed loop, holding the marker away from the robot is worth this much reach time (s): it
#: chooses between the two hand turns, never a reach over the robot's back.
MARKER_PREFERENCE_S = 0.3
#: Largest fraction of the open fingers' footprint that may fall on other objects.
MAX_FINGER_OVERLAP = 0.02
#: A release that leaves a finger shut is retried this often, nudging the fingers this far (m).
RELEASE_RETRIES = 2
RELEASE_NUDGE = 0.005
#: After release both fingers must be open to within this (m).
MAX_RELEASE_GAP = 0.004
#: Time allowed for the fingers to close and open (s).
GRIP_TIME = 0.35
RELEASE_TIME = 0.3
#: Closed-loop servo: gain (1/s) and step (s), stop below this pixel error, at most this many looks.
SERVO_GAIN = 1.0
SERVO_DT = 0.8
SERVO_TOL_PX = 0.5
SERVO_MAX_ITER = 6
#: A dropped camera frame is asked for again this many times, this long apart (s).
MAX_LOOKS = 3
FRAME_RETRY_S = 0.05
#: Budget for the whole task (simulated s).
TASK_TIMEOUT = 30.0
#: A coordinator taking over (``resumed``) with the tool within this of the lift's height
#: (m) carries on from there, without a lift of its own.
RESUME_LIFT_TOL = 0.01


@dataclass
class PickReport(TaskReport):
    """What the coordinator did (:class:`labkit.sim.task.TaskReport`) and its timings
    (simulated s)."""

    t_motion_start: float | None = None
    t_grasped: float | None = None
    t_lift_start: float | None = None
    t_released: float | None = None
    grasp_opening: float | None = None
    servo_errors: list = field(default_factory=list)

    @property
    def move_to_target_s(self) -> float | None:
        """Table 1's first column: from the start of motion until the target is held."""
        if self.t_grasped is None or self.t_motion_start is None:
            return None
        return self.t_grasped - self.t_motion_start

    @property
    def target_to_station_s(self) -> float | None:
        """Table 1's second column: from the lift until the target is released at the station."""
        if self.t_released is None or self.t_lift_start is None:
            return None
        return self.t_released - self.t_lift_start


class Coordinator(StateMachine):
    """Runs one pick (:meth:`run`, from :class:`labkit.sim.task.StateMachine`).

    Parameters
    ----------
    io : RigIO
    vision : VisionInterface
        Usually :class:`labkit.sim.bench.perception.VisionSystem`.
    layout : BenchLayout
    controller : ArmInterface, optional
        The arm controller (default: an :class:`ArmController` on ``io`` with the seed arm's
        model).
    closed_loop : bool
        Look-then-move (False, the paper's section 4.1) or, after the approach, close the loop on
        the image (:meth:`_servo`): the marker on the gripper is driven to where it must appear
        when the tool is right above the target, both seen by the same camera.
    resumed : bool
        This coordinator takes over a pick its predecessor left mid-way (it died): see
        :meth:`_resume`.
    grips : sequence of (k, t, opening), optional
        With ``resumed``: the gripper's targets since the trial began, in order (the gripper
        driver's history, :attr:`labkit.bus.lockstep.LockstepServer.grips`).
    """

    State = State
    Failure = Failure
    Report = PickReport
    timeout_s = TASK_TIMEOUT

    def __init__(
        self,
        io,
        vision,
        layout,
        controller: ArmInterface | None = None,
        closed_loop: bool = False,
        resumed: bool = False,
        grips=None,
    ):
        self.io = io
        self.vision = vision
        self.layout = layout
        self.controller = controller if controller is not None else ArmController(io)
        self.closed_loop = bool(closed_loop)
        self.resumed = bool(resumed)
        self.grips = None if grips is None else [tuple(g) for g in grips]
        self._opened = False  # the hand was opened already (a takeover starting afresh)

    def _recover(self) -> None:
        """Open the hand and go home, whatever happened (best effort)."""
        self.io.grip(FINGER_MAX_OPENING)
        self.io.wait(RELEASE_TIME)
        self.controller.move_joints(self.layout.home)

    def _look(self, what: str):
        """A camera frame, asking again up to :data:`MAX_LOOKS` times if frames are dropped."""
        for _ in range(MAX_LOOKS):
            image = self.io.capture()
            if image is not None:
                return image
            self.io.wait(FRAME_RETRY_S)
        raise Abort(
            Failure.NOT_DETECTED, f"the camera delivered no frame for {what} ({MAX_LOOKS} tries)"
        )

    def _move(self, result, what: str) -> None:
        if not result.ok:
            raise Abort(
                Failure.COLLISION,
                f"tracking lost during {what} ({result.max_tracking_error:.3f} rad)",
            )

    def _run(self, rep: PickReport) -> None:
        if self.resumed:
            self._resume(rep)
            return
        io = self.io
        self._enter(State.POWER_ON)
        if not self._opened:
            io.grip(FINGER_MAX_OPENING)
        self._enter(State.LOOK)
        image = self._look("the picture of the table")
        self._enter(State.DETECT)
        targets = self.vision.targets(image)
        _check_detections(targets)
        rep.n_detections = len(targets)
        if not targets:
            raise Abort(Failure.NOT_DETECTED, "no pepper recognised in the image")
        self._enter(State.PLAN)
        plan = None
        why = ""
        # the first target the arm can reach whose fingers come down clear of its neighbours;
        # failing that, the first it can reach at all
        clear = [
            self.vision.finger_clearance(image, d, d.yaw, FINGER_MAX_OPENING) <= MAX_FINGER_OVERLAP
            for d in targets
        ]
        for det in [d for d, ok in zip(targets, clear) if ok] + [
            d for d, ok in zip(targets, clear) if not ok
        ]:
            try:
                plan = self._plan(det)
                rep.target = det
                break
            except (UnreachableError, TrajectoryError) as exc:
                why = str(exc)
        if plan is None:
            raise Abort(Failure.UNREACHABLE, why)
        q_pre, T_07_grasp, T_07_lift, q_release = plan
        rep.t_motion_start = io.time
        self._enter(State.APPROACH)
        self._move(self.controller.move_joints(q_pre), "the approach")
        if self.closed_loop:
            self._enter(State.SERVO)
            T_07_grasp = self._servo(rep, T_07_grasp)
        self._enter(State.DESCEND)
        try:
            self._move(self.controller.move_line(T_07_grasp), "the descent")
        except (UnreachableError, TrajectoryError) as exc:
            raise Abort(Failure.UNREACHABLE, f"descent: {exc}") from None
        self._grasp(rep)
        self._carry(rep, T_07_lift, q_release)

    def _grasp(self, rep: PickReport) -> None:
        io = self.io
        self._enter(State.GRASP)
        io.grip(0.0)
        io.wait(GRIP_TIME)
        gap = float(io.fingers().sum())  # the distance between the fingers' faces
        rep.grasp_opening = gap
        if gap < MIN_GRASP_GAP:
            raise Abort(
                Failure.GRASP_MISSED,
                f"the fingers closed to a {1000 * gap:.1f} mm gap: nothing is held between them",
            )
        rep.t_grasped = io.time

    def _carry(self, rep: PickReport, T_07_lift, q_release) -> None:
        """From the grasp: lift to ``T_07_lift`` (``None``: lifted already), carry to
        ``q_release`` over the bin, release there and go home."""
        io = self.io
        self._enter(State.LIFT)
        rep.t_lift_start = io.time
        try:
            if T_07_lift is not None:
                self._move(self.controller.move_line(T_07_lift), "the lift")
        except (UnreachableError, TrajectoryError) as exc:
            raise Abort(Failure.UNREACHABLE, f"lift: {exc}") from None
        self._enter(State.TRANSPORT)
        self._move(self.controller.move_joints(q_release), "the transport")
        self._enter(State.RELEASE)
        self._carry_from_release(rep)

    def _carry_from_release(self, rep: PickReport, opened: float | None = None) -> None:
        """Over the bin: open the hand (nudging a stuck finger), then go home. ``opened``: the
        simulated time the hand was told to open already (a takeover): it waits out the rest."""
        io, L = self.io, self.layout
        if opened is None:
            io.grip(FINGER_MAX_OPENING)
            io.wait(RELEASE_TIME)
        else:
            io.wait(max(0.0, opened + _ticks(RELEASE_TIME, io.dt) - io.time))
        for _ in range(RELEASE_RETRIES):  # a finger that did not open: nudge it shut and open again
            if io.fingers().min() >= FINGER_MAX_OPENING - MAX_RELEASE_GAP:
                break
            io.grip(max(0.0, float(io.fingers().min()) - RELEASE_NUDGE))
            io.wait(0.1)
            io.grip(FINGER_MAX_OPENING)
            io.wait(RELEASE_TIME)
        if io.fingers().min() < FINGER_MAX_OPENING - MAX_RELEASE_GAP:
            raise Abort(
                Failure.RELEASE_FAILED,
                f"a finger is stuck at {1000 * io.fingers().min():.1f} mm over the bin",
            )
        rep.t_released = io.time
        self._enter(State.HOME)
        self._move(self.controller.move_joints(L.home), "the return home")

    def _resume(self, rep: PickReport) -> None:
        """Take over a pick mid-way, from the readings and the gripper driver's history alone
        (the predecessor's plan died with it; ``grips`` is what the gripper was told, in order).

        The phase is told by what the gripper was told and where the tool is: the hand closed
        and opened again since (released): over the bin, finish the release, else go home;
        closed and not opened: finish the grasp and carry it on, lifted straight up to the
        lift's height, over the bin; never closed, the tool pointing down at the approach's or
        the grasp's height: descend straight down and grasp there; otherwise go home and pick
        from the start. A target the predecessor set is never set again (nothing is commanded
        twice). Without a history (``grips`` is ``None``) the fingers' readings stand for it.
        """
        io, L = self.io, self.layout
        T_07 = np.asarray(self.controller.tool_pose(), dtype=np.float64)
        over_bin = np.abs(T_07[:2, 3] - np.asarray(L.bin_centre)).max() <= L.bin_half
        grips = None if self.grips is None else [(float(t), float(o)) for _, t, o in self.grips]
        if grips is None:  # the readings alone
            closed = io.fingers().max() < FINGER_MAX_OPENING - MAX_RELEASE_GAP
            released, opened = (not closed), None
            if over_bin:
                self._enter(State.RELEASE)  # over the bin: open (again), then home
                self._carry_from_release(rep)
                return
        else:
            first_close = next((i for i, (_, o) in enumerate(grips) if o <= 0.0), None)
            closed = first_close is not None and grips[-1][1] < FINGER_MAX_OPENING
            released = first_close is not None and any(
                o >= FINGER_MAX_OPENING for _, o in grips[first_close + 1 :]
            )
            opened = grips[-1][0] if grips and grips[-1][1] >= FINGER_MAX_OPENING else None
            if first_close is not None:
                rep.t_grasped = rep.t_lift_start = grips[first_close][0] + _ticks(GRIP_TIME, io.dt)
            if released and over_bin:
                self._enter(State.RELEASE)  # over the bin, opening or open: finish the release
                self._carry_from_release(rep, opened)
                return
            if released:  # released, on the way home or there
                if opened is not None:
                    rep.t_released = opened + _ticks(RELEASE_TIME, io.dt)
                self._enter(State.HOME)
                if not _at(io.joints(), L.home):
                    self._move(self.controller.move_joints(L.home), "the return home")
                return
            if closed and over_bin:  # carried over the bin: release it there
                self._enter(State.RELEASE)
                self._carry_from_release(rep)
                return
        if closed and not (grips is None and released):  # closing or closed on something
            self._enter(State.GRASP)
            if grips is None:
                io.grip(0.0)
                io.wait(GRIP_TIME)
            else:  # the rest of the fingers' time to close
                io.wait(max(0.0, grips[-1][0] + _ticks(GRIP_TIME, io.dt) - io.time))
            gap = float(io.fingers().sum())
            rep.grasp_opening = gap
            if gap < MIN_GRASP_GAP:
                raise Abort(
                    Failure.GRASP_MISSED,
                    f"taking over: the fingers closed to a {1000 * gap:.1f} mm gap, nothing "
                    "held between them",
                )
            rep.t_grasped = io.time if grips is None else rep.t_grasped
            self._lift_and_carry(rep, T_07)
            return
        if grips is not None and first_close is None and _points_down(T_07):
            z = float(T_07[2, 3])
            if abs(z - (GRASP_Z + APPROACH_HEIGHT)) <= RESUME_LIFT_TOL or (
                abs(z - GRASP_Z) <= RESUME_LIFT_TOL
            ):  # at the pre-grasp pose or the grasp: straight down, and grasp
                self._enter(State.DESCEND)
                T_07_grasp = T_07.copy()
                T_07_grasp[2, 3] = GRASP_Z
                if abs(z - GRASP_Z) > RESUME_LIFT_TOL:
                    try:
                        self._move(self.controller.move_line(T_07_grasp), "the descent")
                    except (UnreachableError, TrajectoryError) as exc:
                        raise Abort(Failure.UNREACHABLE, f"descent: {exc}") from None
                self._grasp(rep)
                self._lift_and_carry(rep, np.asarray(self.controller.tool_pose()))
                return
        if grips is None or opened is None or not _at(io.joints(), L.home):
            if grips is None or opened is None:
                self._recover()  # open, home: from there the pick starts afresh
            else:  # open already: home
                self.controller.move_joints(L.home)
        self.resumed = False
        self._opened = True  # opened at power-on or just now: not told again
        self._run(rep)

    def _lift_and_carry(self, rep: PickReport, T_07) -> None:
        """Held at ``T_07``: up to the lift's height, unless there already, then carry it on."""
        io = self.io
        T_07_lift, q_lift = None, io.joints()
        if T_07[2, 3] < GRASP_Z + LIFT_HEIGHT - RESUME_LIFT_TOL:  # not lifted yet: straight up
            T_07_lift = T_07.copy()
            T_07_lift[2, 3] = GRASP_Z + LIFT_HEIGHT
            q_lift = self.controller.joints_for(T_07_lift, q_lift)
        self._carry(rep, T_07_lift, self._release_joints(q_lift))

    def _servo(self, rep: PickReport, T_07_grasp) -> np.ndarray:
        """Close the loop on the image at the pre-grasp pose; returns the corrected grasp pose.

        Eye-to-hand point servo (:class:`labkit.servo.PointServo`): the feature is the marker's
        pixel and depth, the goal the pixel and depth where the marker must be when the tool is
        :data:`APPROACH_HEIGHT` above the pepper -- the pepper's measured pixel, lifted by the
        known offset, projected through the *same* believed camera. Both sides share the
        calibration error, so it cancels (to first order) and the tool ends above the pepper.
        """
        from labkit.servo import PointServo
        from labkit.sim.bench.gripper import MARKER_HSV, MARKER_IN_TOOL
        from labkit.vision import marker_pixel

        cam, T_BC = self.vision.camera, self.vision.T_BC
        T_CB = np.linalg.inv(T_BC)
        law = PointServo(cam.K, gain=SERVO_GAIN)
        det = rep.target
        # the pepper's point as this camera sees it, and where the marker belongs above it
        p_target = det.position
        for it in range(SERVO_MAX_ITER):
            T_07_now = self.controller.tool_pose()
            m_B_fk = T_07_now[:3, :3] @ MARKER_IN_TOOL + T_07_now[:3, 3]
            goal_B = p_target + np.array([0.0, 0.0, APPROACH_HEIGHT]) + (m_B_fk - T_07_now[:3, 3])
            uv = marker_pixel(self._look("the servo's picture"), MARKER_HSV, rgb=True)
            if uv is None:
                raise Abort(Failure.NOT_DETECTED, "servo: the gripper's marker is not visible")
            goal_C = T_CB[:3, :3] @ goal_B + T_CB[:3, 3]
            uv_star = cam.project(goal_C)
            # the marker's depth: its pixel's ray meets the plane at the marker's known height
            m_B = cam.plane_point_from_pixel(np.asarray(uv), T_BC, z=float(m_B_fk[2]))
            Z = float((T_CB[:3, :3] @ m_B + T_CB[:3, 3])[2])
            err_px = float(np.linalg.norm(np.asarray(uv) - uv_star))
            rep.servo_errors.append(err_px)
            if err_px < SERVO_TOL_PX:
                break
            V_B = T_BC[:3, :3] @ law.velocity(np.asarray(uv), uv_star, Z, float(goal_C[2]))
            step = V_B * SERVO_DT
            step[2] = 0.0  # height is held by the arm's own kinematics
            T_07_next = T_07_now.copy()
            T_07_next[:3, 3] += step
            try:
                self._move(self.controller.move_to_pose(T_07_next), "the servo")
            except UnreachableError as exc:
                raise Abort(Failure.UNREACHABLE, f"servo: {exc}") from None
        T_07_now = self.controller.tool_pose()
        T_07_servoed = T_07_grasp.copy()
        T_07_servoed[:2, 3] = T_07_now[:2, 3]
        return T_07_servoed

    def _plan(self, det):
        """Joint targets for the whole pick of ``det``, checked before moving: approach, grasp
        and lift on one IK branch, then the release over the bin (raises if any part is out of
        reach)."""
        x, y, z = det.position
        q_now = self.io.joints()
        prefer = None
        if self.closed_loop:
            from labkit.sim.bench.gripper import MARKER_IN_TOOL

            def marker_outward(
                q,
            ):  # the servo must see the marker: hold it away from the robot, other things equal
                T_07 = self.controller.arm.fk_tool(q)
                m_dir = T_07[:2, :2] @ MARKER_IN_TOOL[:2]
                return -MARKER_PREFERENCE_S * float(
                    m_dir @ np.array([x, y]) / (np.hypot(x, y) * np.linalg.norm(m_dir))
                )

            prefer = marker_outward

        best, why = None, ""
        for yaw in (det.yaw, det.yaw + np.pi):  # the long axis has no head: try both hand turns
            poses = [
                down_pose(x, y, z + APPROACH_HEIGHT, yaw),
                down_pose(x, y, z, yaw),
                down_pose(x, y, z + LIFT_HEIGHT, yaw),
            ]
            try:
                qs = self.controller.joints_along(poses, q_now, prefer)
            except UnreachableError as exc:
                why = str(exc)
                continue
            cost = float(self.controller.move_time(qs[0], q_now)) + (
                0.0 if prefer is None else prefer(qs[0])
            )
            if best is None or cost < best[0]:
                best = (cost, qs, poses)
        if best is None:
            raise UnreachableError(f"the pepper at ({x:.3f}, {y:.3f}) m: {why}")
        _, (q_pre, q_grasp, q_lift), (_, T_07_grasp, T_07_lift) = best
        return q_pre, T_07_grasp, T_07_lift, self._release_joints(q_lift)

    def _release_joints(self, q_lift) -> np.ndarray:
        """The joints over the bin to carry a pepper to from ``q_lift``. Over the bin the
        pepper's heading does not matter: the hand turn quickest to reach from the lift, so the
        wrist hardly turns while it carries (a spin swings the pepper crosswise)."""
        L = self.layout
        cx, cy = L.bin_centre
        best_rel, why = None, ""
        for yaw in np.linspace(-np.pi, np.pi, RELEASE_YAWS, endpoint=False):
            try:
                q = self.controller.joints_for(
                    down_pose(cx, cy, L.table_z + RELEASE_HEIGHT, yaw), q_lift
                )
            except UnreachableError as exc:
                why = str(exc)
                continue
            cost = float(self.controller.move_time(q, q_lift))
            if best_rel is None or cost < best_rel[0]:
                best_rel = (cost, q)
        if best_rel is None:
            raise UnreachableError(f"the bin: {why}")
        return best_rel[1]


def _ticks(seconds: float, dt: float) -> float:
    """``seconds`` as the whole ticks a wait of that long holds (as ``RigIO.wait`` counts)."""
    return int(round(seconds / dt)) * dt


def _at(q, q_goal, tol: float = 2 * SETTLE_TOL) -> bool:
    """The joints ``q`` are at ``q_goal``, to within ``tol`` (rad) each."""
    return bool(np.allclose(np.asarray(q), np.asarray(q_goal), atol=tol))


def _points_down(T_07, tol: float = 0.05) -> bool:
    """The tool's z axis points straight down, to within ``tol`` (the cosine's shortfall)."""
    return float(-np.asarray(T_07)[2, 2]) >= 1.0 - tol


def _check_detections(dets) -> None:
    """What the vision hands over must be usable: a finite position (3,) and yaw for each target.

    Raises :class:`labkit.errors.NonFiniteError` (or :class:`~labkit.errors.ShapeError`) -- a bug
    in the vision, which the trial records as ``error``, never as a physical failure.
    """
    for d in dets:
        pos = np.asarray(d.position, dtype=np.float64)
        if pos.shape != (3,):
            raise ShapeError(
                f"the vision reported a target position of shape {pos.shape}, not (3,)"
            )
        if not (np.isfinite(pos).all() and np.isfinite(d.yaw)):
            raise NonFiniteError(
                f"the vision reported a target at {pos.tolist()} m, yaw {d.yaw}: not finite; "
                "fix the vision (a division by zero, an empty region?)"
            )
