"""The coordinator: the pick task as an explicit state machine (the paper's "coordination
process", section 1.2), with typed failures.

It talks to two parts through small interfaces, so each can be tested alone and could run as a
process of its own, as the paper's three do:

- the vision system (:class:`labkit.sim.perception.VisionSystem`): ``targets(image)``;
- the arm controller (:class:`labkit.sim.controller.ArmController`): ``joints_for``,
  ``move_joints``, ``move_line``;

and to the rig's I/O for the camera, the gripper and the clock. The sequence (section 4.1):

``POWER_ON -> LOOK -> DETECT -> PLAN -> APPROACH -> DESCEND -> GRASP -> LIFT -> TRANSPORT ->
RELEASE -> HOME -> DONE``; any state may end in ``FAILED`` with a :class:`Failure`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum

import numpy as np

from labkit.errors import TrajectoryError, UnreachableError
from labkit.sim.controller import ArmController, down_pose
from labkit.sim.gripper import FINGER_MAX_OPENING

__all__ = ["State", "Failure", "PickReport", "Coordinator"]


class State(str, Enum):
    POWER_ON = "power_on"
    LOOK = "look"
    DETECT = "detect"
    PLAN = "plan"
    APPROACH = "approach"
    DESCEND = "descend"
    GRASP = "grasp"
    LIFT = "lift"
    TRANSPORT = "transport"
    RELEASE = "release"
    HOME = "home"
    DONE = "done"
    FAILED = "failed"


class Failure(str, Enum):
    """Why a pick failed. The controller detects the first six; the scorer adds the rest."""

    NOT_DETECTED = "not_detected"  # no recognised target in the image
    UNREACHABLE = "unreachable"  # no IK branch or no feasible trajectory
    COLLISION = "collision"  # tracking lost: the arm or gripper hit something
    GRASP_MISSED = "grasp_missed"  # the fingers closed on nothing
    TIMEOUT = "timeout"  # the task took longer than its budget
    RELEASE_FAILED = "release_failed"  # the fingers could not open over the bin
    DROPPED = "dropped"  # held at lift, not in the bin at the end (scorer)
    WRONG_OBJECT = "wrong_object"  # something other than a target pepper went to the bin (scorer)
    NOT_DELIVERED = "not_delivered"  # the controller thinks it succeeded, the bin says no (scorer)


#: Height of the pre-grasp pose above the grasp (m) and of the lift.
APPROACH_HEIGHT = 0.09
LIFT_HEIGHT = 0.14
#: TCP height above the table when releasing over the bin (m).
RELEASE_HEIGHT = 0.20
#: A finger opening below this after closing (m) means nothing is between the fingers.
MIN_GRASP_OPENING = 0.008
#: After release both fingers must be open to within this (m).
MAX_RELEASE_GAP = 0.004
#: Time allowed for the fingers to close and open (s).
GRIP_TIME = 0.35
RELEASE_TIME = 0.3
#: Budget for the whole task (simulated s).
TASK_TIMEOUT = 30.0


@dataclass
class PickReport:
    """What the coordinator did: the states it passed through, its verdict and its timings."""

    success: bool = False
    failure: Failure | None = None
    detail: str = ""
    states: list = field(default_factory=list)
    target: object | None = None
    n_detections: int = 0
    t_motion_start: float | None = None
    t_grasped: float | None = None
    t_lift_start: float | None = None
    t_released: float | None = None
    grasp_opening: float | None = None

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


class Coordinator:
    """Runs one pick.

    Parameters
    ----------
    io : RigIO
    vision : VisionSystem
    layout : BenchLayout
    controller : ArmController, optional
    """

    def __init__(self, io, vision, layout, controller: ArmController | None = None):
        self.io = io
        self.vision = vision
        self.layout = layout
        self.arm = controller if controller is not None else ArmController(io)

    def _enter(self, rep: PickReport, state: State) -> None:
        rep.states.append((state.value, round(self.io.time, 6)))
        if self.io.time > TASK_TIMEOUT and state not in (State.DONE, State.FAILED):
            raise _Abort(Failure.TIMEOUT, f"task exceeded {TASK_TIMEOUT} s in state {state.value}")

    def pick(self) -> PickReport:
        rep = PickReport()
        try:
            self._pick(rep)
            rep.success = True
            self._enter(rep, State.DONE)
        except _Abort as a:
            rep.failure, rep.detail = a.failure, a.detail
            rep.states.append((State.FAILED.value, round(self.io.time, 6)))
            self._recover()
        return rep

    def _recover(self) -> None:
        """Open the hand and go home, whatever happened (best effort)."""
        try:
            self.io.grip(FINGER_MAX_OPENING)
            self.io.wait(RELEASE_TIME)
            self.arm.move_joints(self.layout.home)
        except (UnreachableError, TrajectoryError):
            pass

    def _move(self, result, what: str) -> None:
        if not result.ok:
            raise _Abort(Failure.COLLISION, f"tracking lost during {what} ({result.max_tracking_error:.3f} rad)")

    def _pick(self, rep: PickReport) -> None:
        io, L = self.io, self.layout
        self._enter(rep, State.POWER_ON)
        io.grip(FINGER_MAX_OPENING)
        self._enter(rep, State.LOOK)
        image = io.capture()
        self._enter(rep, State.DETECT)
        targets = self.vision.targets(image)
        rep.n_detections = len(targets)
        if not targets:
            raise _Abort(Failure.NOT_DETECTED, "no pepper recognised in the image")
        self._enter(rep, State.PLAN)
        plan = None
        why = ""
        for det in targets:  # the first target that the arm can reach
            try:
                plan = self._plan(det)
                rep.target = det
                break
            except (UnreachableError, TrajectoryError) as exc:
                why = str(exc)
        if plan is None:
            raise _Abort(Failure.UNREACHABLE, why)
        q_pre, T_grasp, T_lift, q_release = plan
        rep.t_motion_start = io.time
        self._enter(rep, State.APPROACH)
        self._move(self.arm.move_joints(q_pre), "the approach")
        self._enter(rep, State.DESCEND)
        try:
            self._move(self.arm.move_line(T_grasp), "the descent")
        except (UnreachableError, TrajectoryError) as exc:
            raise _Abort(Failure.UNREACHABLE, f"descent: {exc}") from None
        self._enter(rep, State.GRASP)
        io.grip(0.0)
        io.wait(GRIP_TIME)
        opening = float(io.fingers().mean())
        rep.grasp_opening = opening
        if opening < MIN_GRASP_OPENING:
            raise _Abort(Failure.GRASP_MISSED, f"fingers closed to {1000 * opening:.1f} mm: nothing between them")
        rep.t_grasped = io.time
        self._enter(rep, State.LIFT)
        rep.t_lift_start = io.time
        try:
            self._move(self.arm.move_line(T_lift), "the lift")
        except (UnreachableError, TrajectoryError) as exc:
            raise _Abort(Failure.UNREACHABLE, f"lift: {exc}") from None
        self._enter(rep, State.TRANSPORT)
        self._move(self.arm.move_joints(q_release), "the transport")
        self._enter(rep, State.RELEASE)
        io.grip(FINGER_MAX_OPENING)
        io.wait(RELEASE_TIME)
        if io.fingers().min() < FINGER_MAX_OPENING - MAX_RELEASE_GAP:
            raise _Abort(Failure.RELEASE_FAILED, f"a finger is stuck at {1000 * io.fingers().min():.1f} mm over the bin")
        rep.t_released = io.time
        self._enter(rep, State.HOME)
        self._move(self.arm.move_joints(L.home), "the return home")

    def _plan(self, det):
        """Joint targets for the whole pick of ``det``, checked before moving (raises if any part
        is out of reach)."""
        L = self.layout
        x, y, z = det.position
        q_now = self.io.joints()
        best = None
        for yaw in (det.yaw, det.yaw + np.pi):  # the long axis has no head: try both hand turns
            T_grasp = down_pose(x, y, z, yaw)
            T_pre = down_pose(x, y, z + APPROACH_HEIGHT, yaw)
            try:
                q_pre = self.arm.joints_for(T_pre, q_now)
                q_grasp = self.arm.joints_for(T_grasp, q_pre)
            except UnreachableError:
                continue
            cost = float(np.abs(q_pre - q_now).sum())
            if best is None or cost < best[0]:
                best = (cost, q_pre, q_grasp, T_grasp, yaw)
        if best is None:
            raise UnreachableError(f"the pepper at ({x:.3f}, {y:.3f}) m is out of reach in both hand turns")
        _, q_pre, q_grasp, T_grasp, yaw = best
        T_lift = down_pose(x, y, z + LIFT_HEIGHT, yaw)
        q_lift = self.arm.joints_for(T_lift, q_grasp)
        cx, cy = L.bin_centre
        T_rel = down_pose(cx, cy, L.table_z + RELEASE_HEIGHT, np.arctan2(cy, cx) + np.pi / 2)
        q_release = self.arm.joints_for(T_rel, q_lift)
        return q_pre, T_grasp, T_lift, q_release


class _Abort(Exception):
    def __init__(self, failure: Failure, detail: str):
        super().__init__(detail)
        self.failure, self.detail = failure, detail
