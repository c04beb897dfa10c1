r"""The greenhouse robot's controller: the gantry's axis controller and the coordinator.

Like the bench's (:mod:`labkit.sim.bench.coordinator`), the coordinator is an explicit state machine
with typed failures, talking to its parts through small interfaces:

- the vision system (:class:`labkit.sim.greenhouse.vision.StereoVision`): ``detect(left, right)``;
- the gantry controller (:class:`GantryController`): ``move_to``, ``stroke_to``;
- the robot's I/O (:class:`labkit.sim.greenhouse.world.GreenhouseIO`) for the cameras, the pruner,
  the tray's load cell and the clock.

The sequence (section 3.1-3.2):

``POWER_ON -> LOOK -> DETECT -> SELECT -> TRACK -> CUT -> COLLECT -> HOME -> DONE``; any state may
end in ``FAILED`` with a :class:`GreenhouseFailure`.

Visual feedback (TRACK). "The positioning system follows the pepper": the feature is the chosen
pepper's stem point seen in the left camera, :math:`s = (u, v, Z)` (pixel and stereo depth); its
goal :math:`s^*` is where the pruner's blade point will be at the end of its 80 mm stroke. Each look
moves the gantry by the paper's direct mapping, a constant gain matrix on the image error
(:class:`labkit.servo.DirectMapping`'s idea, here for a camera that only translates):

.. math::

    \Delta a = -\lambda\, R_{GC}\, G\, (s - s^*), \qquad
    G = \operatorname{diag}\!\left(-\frac{Z^*}{f_x}, -\frac{Z^*}{f_y}, -1\right)

(G is the inverse of the pixel motion per metre of camera motion *at the goal*; far from the goal
the lateral steps are too short by :math:`Z^*/Z`, the direct mapping's known limit, and the loop
simply takes one or two more looks). The loop stops when the error is below
:data:`CONVERGED_PX` pixels and :data:`CONVERGED_DEPTH` metres.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum

import numpy as np

from labkit.errors import ConfigurationError, NonFiniteError
from labkit.kinematics.trajectory import trapezoidal
from labkit.sim.greenhouse.layout import R_GC
from labkit.sim.task import ERROR, Abort, StateMachine, TaskReport

__all__ = [
    "GreenhouseState",
    "GreenhouseFailure",
    "GreenhouseReport",
    "GantryController",
    "GantryMove",
    "play_segment",
    "GreenhouseCoordinator",
]


class GreenhouseState(str, Enum):
    POWER_ON = "power_on"
    LOOK = "look"
    DETECT = "detect"
    SELECT = "select"
    TRACK = "track"
    CUT = "cut"
    COLLECT = "collect"
    HOME = "home"
    DONE = "done"
    FAILED = "failed"


class GreenhouseFailure(str, Enum):
    """Why a greenhouse pick failed (the bench's :class:`~labkit.sim.bench.coordinator.Failure`
    names, and the gantry's own). The scorer (:func:`labkit.sim.task.score`) adds
    ``not_delivered`` and ``dropped``; it has no ``wrong_object`` here, where every pepper is a
    target. ``error`` is a bug (:mod:`labkit.sim.task`)."""

    NOT_DETECTED = "not_detected"  # no pepper seen by both cameras
    OCCLUDED = "occluded"  # peppers seen, but no stem can be trusted (leaves, image border)
    UNREACHABLE = "unreachable"  # the stem lies outside the gantry's working range
    COLLISION = "collision"  # an axis or the stroke lost track: something blocked it
    TIMEOUT = "timeout"  # the visual feedback did not converge, or the task overran
    CUT_MISSED = "cut_missed"  # the pruner closed, the pepper still hangs there
    DROPPED = "dropped"  # the pepper came free but the tray did not receive it
    NOT_DELIVERED = "not_delivered"  # the controller thinks it succeeded, the tray says no (scorer)
    ERROR = ERROR  # an exception that is not a physical impossibility: a bug (see the traceback)


#: Visual feedback: gain per look, convergence thresholds, looks allowed.
SERVO_GAIN = 1.0
#: Longest gantry move (m) per look: the loop saturates, as a real one would.
MAX_STEP = 0.08
#: Steps shorter than this (m) are taken whole (guards the saturation's division).
_TINY_STEP = 1e-12
CONVERGED_PX = 1.5
CONVERGED_DEPTH = 0.003
MAX_LOOKS = 10
#: Converged at the end of the range (the stem within REACH_MARGIN beyond it): the axes this close
#: (m; x, y, z) to the range's end nearest the stem (about CONVERGED_PX and CONVERGED_DEPTH).
CONVERGED_AT_EDGE = np.array([0.003, 0.0015, 0.0015])
#: Looks in a row that may lose the target (not matched) before giving up, and looks in all where
#: its stem may stay hidden (leaves, image border).
MAX_LOST_LOOKS = 2
MAX_UNCLEAN_LOOKS = 3
#: While its top is hidden, a pepper's stem is guessed this far (m) above its centroid (half a
#: typical pepper plus the cut point's height above the shoulder).
ROUGH_STEM_ABOVE_CENTRE = 0.077
#: Slack (m) on the working range when deciding that a stem is out of reach: the gantry stops at
#: the end of its range and the stem, this close beyond it, is still between the pruner's jaws.
REACH_MARGIN = 0.006
#: A stem seen from afar this far (m) beyond the range may still be within REACH_MARGIN: approach
#: it and judge from close up.
APPROACH_MARGIN = 0.015
#: Sideways offset (m) of the second and third views when the tracked pepper was lost.
LOOK_AROUND = 0.03
#: A detection is the tracked pepper if its stem is within this distance (m) of the estimate.
ASSOCIATION_RADIUS = 0.05
#: ... or of the guess, while the stem was hidden.
ROUGH_ASSOCIATION_RADIUS = 0.09
#: Axis and stroke tracking errors (m) that mean something blocked the motion.
AXIS_TRACKING_LIMIT = 0.006
STROKE_TRACKING_LIMIT = 0.006
#: Settling after a move: position tolerance (m) and time limit (s).
SETTLE_TOL = 5e-4
SETTLE_TIMEOUT = 0.5
#: The pruner is held closed this long (s).
CUT_TIME = 0.15
#: The load cell: a pepper has arrived when the filtered weight has risen by this much (kg) and held
#: steady (within WEIGHT_STEADY kg over WEIGHT_WINDOW s); give up after COLLECT_TIMEOUT s.
MIN_PEPPER_WEIGHT = 0.08
WEIGHT_STEADY = 0.012
WEIGHT_WINDOW = 0.25
COLLECT_TIMEOUT = 3.0
#: Budget for the whole task (simulated s).
TASK_TIMEOUT = 40.0


@dataclass
class GreenhouseReport(TaskReport):
    """What the coordinator did (:class:`labkit.sim.task.TaskReport`): timings (simulated s) and
    the feedback loop's history."""

    looks: int = 0
    #: Image error (u, v in px; Z in m) after each look of the feedback loop.
    errors: list = field(default_factory=list)
    stem_G: np.ndarray | None = None
    t_motion_start: float | None = None
    t_cut: float | None = None
    t_collected: float | None = None
    weight_gain: float | None = None

    @property
    def move_to_target_s(self) -> float | None:
        """Table 1's first column: from the start of motion until the cut."""
        if self.t_cut is None or self.t_motion_start is None:
            return None
        return self.t_cut - self.t_motion_start

    @property
    def target_to_station_s(self) -> float | None:
        """Table 1's second column: from the cut until the tray has weighed the pepper."""
        if self.t_collected is None or self.t_cut is None:
            return None
        return self.t_collected - self.t_cut


@dataclass(frozen=True)
class GantryMove:
    ok: bool
    duration: float
    max_tracking_error: float


class GantryController:
    """Straight-line, synchronised trapezoidal moves of the three axes and of the stroke.

    Parameters
    ----------
    io : GreenhouseIO
    layout : GreenhouseLayout
    """

    def __init__(self, io, layout):
        self.io = io
        self.layout = layout
        self.rate = 1.0 / io.dt
        self.stroke_cmd = 0.0
        #: Called after every tick of a move (the coordinator's load-cell monitor).
        self.on_tick = None

    def _stream(self, q0, q1, v, a, set_point, segment=None) -> GantryMove:
        """Stream a trapezoidal move from ``q0`` to ``q1`` and settle (:func:`play_segment`).
        An I/O that plays segments itself (``io.play_gantry``: a driver that takes a whole
        trajectory, as the bus's does) is handed the set points and ``segment`` (what each
        set point commands) instead, with the same result."""
        t0 = self.io.time
        goal = np.atleast_1d(q1)
        targets = np.zeros((0, goal.size))
        if np.max(np.abs(np.asarray(q1) - np.asarray(q0))) > 1e-9:
            targets = trapezoidal(np.atleast_1d(q0), goal, v, a, rate=self.rate).q[1:]
        settle = int(SETTLE_TIMEOUT * self.rate)
        play = getattr(self.io, "play_gantry", None)
        if play is not None and segment is not None:
            worst = play(segment, targets, goal, settle, self.on_tick)
        else:
            worst = play_segment(targets, goal, set_point, settle, self.on_tick)
        limit = AXIS_TRACKING_LIMIT if goal.size == 3 else STROKE_TRACKING_LIMIT
        return GantryMove(worst < limit, self.io.time - t0, worst)

    def move_to(self, axes) -> GantryMove:
        """Move the carriage to ``axes`` (x, y, z), clipped to the working range."""
        L = self.layout
        r = L.ranges
        goal = np.clip(np.asarray(axes, dtype=np.float64), r[:, 0], r[:, 1])
        io = self.io

        def set_point(q):
            io.command_axes(q, self.stroke_cmd)
            return float(np.max(np.abs(io.axes() - q)))

        segment = {"kind": "axes", "stroke": self.stroke_cmd}
        return self._stream(io.axes(), goal, L.axis_v_max, L.axis_a_max, set_point, segment)

    def stroke_to(self, s: float) -> GantryMove:
        """Move the pruner along its stroke (0 = retracted, ``layout.stroke`` = fully out)."""
        L = self.layout
        if not -1e-9 <= s <= L.stroke + 1e-9:
            raise ConfigurationError(f"the stroke is 0..{L.stroke} m, got {s}")
        io = self.io
        hold = io.axes()

        def set_point(q):
            self.stroke_cmd = float(q[0])
            io.command_axes(hold, self.stroke_cmd)
            return abs(io.stroke() - float(q[0]))

        move = self._stream(
            np.array([io.stroke()]), np.array([s]), L.stroke_v_max, L.stroke_a_max, set_point,
            {"kind": "stroke", "hold": hold},
        )  # fmt: skip
        self.stroke_cmd = float(s)  # the last set point (the settling's, at least one tick)
        return move


def play_segment(targets, goal, set_point, settle_ticks: int, on_tick=None) -> float:
    """Play a move's set points, one a control tick (``set_point(q)`` commands ``q``, steps
    and returns the tracking error), then hold ``goal`` until the error is below
    :data:`SETTLE_TOL` or ``settle_ticks`` have passed; ``on_tick()`` (a monitor that only
    reads) after every tick. Returns the worst tracking error (the settling's counts only above
    :data:`SETTLE_TOL`). The one home of the gantry's segment playing: the controller's own
    streaming and the bus simulator's driver (:mod:`labkit.bus.row`) both run it."""
    worst = 0.0
    for q in targets:
        err = set_point(q)
        worst = max(worst, err)
        if on_tick is not None:
            on_tick()
    for _ in range(settle_ticks):  # settle
        err = set_point(goal)
        worst = max(worst, err) if err > SETTLE_TOL else worst
        if on_tick is not None:
            on_tick()
        if err < SETTLE_TOL:
            break
    return worst


class GreenhouseCoordinator(StateMachine):
    """Runs one greenhouse pick (:meth:`run`, from :class:`labkit.sim.task.StateMachine`).

    Parameters
    ----------
    io : GreenhouseIO
    vision : StereoVision
    layout : GreenhouseLayout
    gantry : GantryController, optional
    """

    State = GreenhouseState
    Failure = GreenhouseFailure
    Report = GreenhouseReport
    timeout_s = TASK_TIMEOUT

    def __init__(self, io, vision, layout, gantry: GantryController | None = None):
        self.io = io
        self.vision = vision
        self.layout = layout
        self.gantry = gantry if gantry is not None else GantryController(io, layout)
        self.camera = cam = vision.camera
        L = layout
        self.c_left = np.asarray(L.left_camera, dtype=np.float64)
        # the goal feature: the blade point at the end of the stroke, seen from the left camera
        P = R_GC.T @ (L.blade_extended - self.c_left)
        self.Z_star = float(P[2])
        self.uv_star = cam.project(P)
        self.G = np.diag([-self.Z_star / cam.fx, -self.Z_star / cam.fy, -1.0])

    # -- frames ---------------------------------------------------------------------------------
    def gantry_from_camera(self, P_C, axes) -> np.ndarray:
        """A point seen by the left camera, in the gantry frame (from the axis readings)."""
        return np.asarray(axes) + self.c_left + R_GC @ np.asarray(P_C)

    def axes_for_stem(self, stem_G) -> np.ndarray:
        """Axes that put the blade point, at the end of its stroke, on ``stem_G``."""
        return np.asarray(stem_G) - self.layout.blade_extended

    def feature(self, P) -> np.ndarray:
        """The image feature s = (u, v, Z) of a stem point ``P`` in the left camera's frame."""
        P = np.asarray(P, dtype=np.float64)
        return np.r_[self.camera.project(P), P[2]]

    # -- the state machine ----------------------------------------------------------------------
    def _recover(self) -> None:
        """Open the pruner, retract it and go home (best effort)."""
        self.gantry.on_tick = None
        self.io.cutter(False)
        self.gantry.stroke_to(0.0)
        self.gantry.move_to(self.layout.home)

    def _look(self):
        left, right = self.io.capture_pair()
        axes = self.io.axes()
        dets = self.vision.detect(left, right)
        _check_detections(dets)
        return dets, axes

    def _check(self, move: GantryMove, what: str) -> None:
        if not move.ok:
            raise Abort(
                GreenhouseFailure.COLLISION,
                f"tracking lost during {what} ({1000 * move.max_tracking_error:.1f} mm)",
            )

    def _run(self, rep: GreenhouseReport) -> None:
        io, L = self.io, self.layout
        S = GreenhouseState
        self._enter(S.POWER_ON)
        io.cutter(False)
        self._enter(S.LOOK)
        dets, axes = self._look()
        self._enter(S.DETECT)
        rep.n_detections = len(dets)
        if not dets:
            raise Abort(GreenhouseFailure.NOT_DETECTED, "no pepper seen by both cameras")
        self._enter(S.SELECT)
        cands = []
        for d in dets:
            stem_G = self.gantry_from_camera(self.stem_estimate(d), axes)
            goal = self.axes_for_stem(stem_G)
            # reachable first, then the ones whose stem was seen, then the nearest
            cands.append(
                (
                    not L.in_range(goal, margin=APPROACH_MARGIN),
                    not L.in_range(goal, margin=REACH_MARGIN),
                    not d.clean,
                    float(np.linalg.norm(goal - axes)),
                    stem_G,
                    d,
                )
            )
        cands.sort(key=lambda c: c[:4])
        if cands[0][0]:
            d, goal = cands[0][5], self.axes_for_stem(cands[0][4])
            raise Abort(
                GreenhouseFailure.UNREACHABLE,
                f"the nearest stem ({d.colour} pepper) needs axes "
                f"{np.round(1000 * goal).astype(int).tolist()} mm, outside the working range",
            )
        rep.t_motion_start = io.time
        self._enter(S.TRACK)
        why: list[Abort] = []
        tracked = False
        for unreachable, _, _, _, stem_G, det in cands:
            if unreachable:
                break
            rep.target = det
            try:
                stem_G, axes = self._track(rep, det, stem_G, axes)
                tracked = True
                break
            except Abort as a:
                if a.failure is GreenhouseFailure.COLLISION:
                    raise
                why.append(a)
                axes = io.axes()
        if not tracked:
            raise Abort(why[0].failure, "; ".join(x.detail for x in why))
        rep.stem_G = stem_G
        self._enter(S.CUT)
        self._check(self.gantry.stroke_to(L.stroke), "the forward stroke")
        w0 = self._mean_weight(0.05)
        io.cutter(True)
        rep.t_cut = io.time
        io.wait(CUT_TIME)
        io.cutter(False)
        self._enter(S.COLLECT)
        monitor = _LoadCell(io, w0)
        self.gantry.on_tick = monitor.tick
        self._check(self.gantry.stroke_to(0.0), "the return stroke")
        while monitor.arrived is None and io.time - rep.t_cut < COLLECT_TIMEOUT:
            io.wait(io.dt)
            monitor.tick()
        self.gantry.on_tick = None
        if monitor.arrived is None:
            dets, axes = self._look()
            still = self._associate(dets, stem_G, axes, rep.target.colour)
            if still is not None:
                raise Abort(
                    GreenhouseFailure.CUT_MISSED,
                    f"the {rep.target.colour} pepper still hangs there after the cut",
                )
            raise Abort(
                GreenhouseFailure.DROPPED,
                f"the pepper came off but the tray weighed "
                f"{1000 * (monitor.level() - w0):.0f} g more in {COLLECT_TIMEOUT} s",
            )
        rep.t_collected = monitor.arrived
        rep.weight_gain = monitor.level() - w0
        self._enter(S.HOME)
        self._check(self.gantry.move_to(L.home), "the return home")

    def stem_estimate(self, det) -> np.ndarray:
        """The stem point (left camera frame): measured from the region's top if the whole pepper is
        in view, else guessed from its centroid (:data:`ROUGH_STEM_ABOVE_CENTRE` above it)."""
        if det.clean:
            return det.stem
        return det.position + np.array([0.0, -ROUGH_STEM_ABOVE_CENTRE, 0.0])

    def _track(self, rep, det, stem_G, axes):
        """The visual feedback loop on one pepper; returns the stem estimate and the axes.

        Each look: measure the image error (:meth:`_image_error`), decide whether the loop has
        converged (:meth:`_converged`), the stem is hidden too long or out of reach
        (:meth:`_check_reach`), and where to go (:meth:`_servo_goal`, :meth:`_look_around_goal`),
        then command the move and look again (:meth:`_look_again`).
        """
        lost = unclean = 0
        for _ in range(MAX_LOOKS):
            if det is None:
                goal = self._look_around_goal(stem_G, lost)
            else:
                e = self._image_error(det)
                rep.errors.append(e.tolist())
                want = self.axes_for_stem(stem_G)
                if self._converged(det, e, want, axes):
                    return stem_G, axes
                if not det.clean:
                    unclean += 1
                    if unclean > MAX_UNCLEAN_LOOKS:
                        raise Abort(
                            GreenhouseFailure.OCCLUDED,
                            f"the {det.colour} pepper's stem stayed hidden: {det.occlusion}",
                        )
                goal = self._servo_goal(det, e, want, axes)
                self._check_reach(det, want, axes)
            # a guessed stem, or one seen from afar just beyond reach: get as close as the range
            # allows and look again
            rough = det is None or not det.clean
            found, axes = self._look_again(rep, goal, stem_G, rough)
            if found is None:
                lost += 1
                if lost > MAX_LOST_LOOKS:
                    raise Abort(
                        GreenhouseFailure.OCCLUDED,
                        f"lost the {rep.target.colour} pepper for {lost} looks",
                    )
                det = None
            else:
                lost, det = 0, found
                stem_G = self.gantry_from_camera(self.stem_estimate(det), axes)
        raise Abort(
            GreenhouseFailure.TIMEOUT,
            f"the visual feedback did not converge in {MAX_LOOKS} looks "
            f"(last error {np.round(rep.errors[-1], 4).tolist() if rep.errors else None})",
        )

    # -- the visual feedback, one concept each: measure, decide, command -------------------------
    def _image_error(self, det) -> np.ndarray:
        """Measure: the feature error :math:`s - s^*` (pixels, pixels, metres) of the stem."""
        return self.feature(self.stem_estimate(det)) - np.r_[self.uv_star, self.Z_star]

    def _range_end(self, want) -> np.ndarray:
        """The axes within the working range nearest ``want`` (``want`` itself if in range)."""
        L = self.layout
        return np.clip(want, L.ranges[:, 0], L.ranges[:, 1])

    def _converged(self, det, e, want, axes) -> bool:
        """Decide: is the blade on the stem? In the image (:data:`CONVERGED_PX`,
        :data:`CONVERGED_DEPTH`), or at the end of the range with the stem just beyond it
        (within :data:`REACH_MARGIN`). Only a stem seen whole counts."""
        L = self.layout
        if not det.clean:
            return False
        if np.all(np.abs(e[:2]) < CONVERGED_PX) and abs(e[2]) < CONVERGED_DEPTH:
            return True
        return bool(
            not L.in_range(want)
            and L.in_range(want, margin=REACH_MARGIN)
            and np.all(np.abs(self._range_end(want) - axes) < CONVERGED_AT_EDGE)
        )

    def _servo_goal(self, det, e, want, axes) -> np.ndarray:
        r"""Decide: the next axes by the direct mapping :math:`-\lambda R_{GC} G (s - s^*)`,
        saturated at :data:`MAX_STEP`. A stem cut by the border or a leaf is centred first at the
        same depth; a stem seen whole beyond the range is approached in metres, towards the range's
        end nearest it (there the pixel goal no longer applies)."""
        if det.clean and not self.layout.in_range(want):
            return _saturated_step(axes, self._range_end(want) - axes)
        if not det.clean:
            e = np.r_[e[:2], 0.0]  # a region cut by the border or a leaf: hold the depth
        return _saturated_step(axes, -SERVO_GAIN * R_GC @ (self.G @ e))

    def _look_around_goal(self, stem_G, lost: int) -> np.ndarray:
        """Decide, the pepper lost (a leaf in front of one camera, say): look from beside the last
        estimate, alternately to either side, instead of taking the same picture again."""
        L = self.layout
        side = LOOK_AROUND * (1.0 if lost % 2 else -1.0)
        goal = self.axes_for_stem(stem_G) + np.array([0.0, side, 0.0])
        return np.clip(goal, L.ranges[:, 0], L.ranges[:, 1])

    def _check_reach(self, det, want, axes) -> None:
        """Decide: give up on a stem seen whole that is certainly beyond reach -- far beyond, or
        beyond :data:`REACH_MARGIN` seen from as close as the range allows (stereo depth is coarse
        from afar: 3-5 mm per pixel at 0.2-0.25 m)."""
        L = self.layout
        if not det.clean:
            return
        if not L.in_range(want, margin=APPROACH_MARGIN) or (
            not L.in_range(want, margin=REACH_MARGIN)
            and np.all(np.abs(self._range_end(want) - axes) < 2 * CONVERGED_AT_EDGE)
        ):
            raise Abort(
                GreenhouseFailure.UNREACHABLE,
                f"the stem needs axes {np.round(1000 * want).astype(int).tolist()} "
                "mm, outside the working range",
            )

    def _look_again(self, rep, goal, stem_G, rough: bool):
        """Command: move the gantry to ``goal``, look, and find the tracked pepper again (within
        :data:`ROUGH_ASSOCIATION_RADIUS` of a guessed stem); returns the detection (None if lost)
        and the axes."""
        self._check(self.gantry.move_to(goal), "the visual feedback")
        dets, axes = self._look()
        rep.looks += 1
        radius = ROUGH_ASSOCIATION_RADIUS if rough else ASSOCIATION_RADIUS
        return self._associate(dets, stem_G, axes, rep.target.colour, radius), axes

    def _associate(self, dets, stem_G, axes, colour=None, radius=ASSOCIATION_RADIUS):
        """The detection of the tracked pepper: its colour, its stem nearest the estimate (in y, z:
        the depth of a region cut by the border is unreliable)."""
        best, best_d = None, radius
        for d in dets:
            if colour is not None and d.colour != colour:
                continue
            dist = float(
                np.linalg.norm((self.gantry_from_camera(self.stem_estimate(d), axes) - stem_G)[1:])
            )
            if dist < best_d:
                best, best_d = d, dist
        return best

    def _mean_weight(self, seconds: float) -> float:
        vals = []
        for _ in range(max(1, int(round(seconds / self.io.dt)))):
            self.io.wait(self.io.dt)
            vals.append(self.io.tray_weight())
        return float(np.mean(vals))


class _LoadCell:
    """Filters the tray's load cell: a pepper has arrived when the weight has risen and settled."""

    def __init__(self, io, baseline: float):
        self.io = io
        self.baseline = baseline
        self.n = max(2, int(round(WEIGHT_WINDOW / io.dt)))
        self.samples: list = []
        self.arrived: float | None = None

    def level(self) -> float:
        return float(np.mean(self.samples[-self.n :])) if self.samples else self.baseline

    def tick(self) -> None:
        self.samples.append(self.io.tray_weight())
        if self.arrived is not None or len(self.samples) < self.n:
            return
        w = np.asarray(self.samples[-self.n :])
        # a box filter of 1/10 of the window smooths the contact solver's force spikes
        k = max(1, self.n // 10)
        s = np.convolve(w, np.ones(k) / k, mode="valid")
        if s.min() - self.baseline > MIN_PEPPER_WEIGHT and s.max() - s.min() < WEIGHT_STEADY:
            self.arrived = self.io.time  # confirmed now (it has been steady for WEIGHT_WINDOW)


def _saturated_step(axes, step) -> np.ndarray:
    """``axes + step``, the step shortened to :data:`MAX_STEP` if longer (the loop saturates)."""
    return axes + step * min(1.0, MAX_STEP / max(float(np.linalg.norm(step)), _TINY_STEP))


def _check_detections(dets) -> None:
    """What the vision hands over must be usable: finite positions and stems (3,) in the left
    camera's frame. Raises :class:`labkit.errors.NonFiniteError` -- a bug in the vision, which the
    trial records as ``error``, never as a physical failure (a NaN stem is "out of range")."""
    for d in dets:
        pos, stem = np.asarray(d.position, np.float64), np.asarray(d.stem, np.float64)
        if pos.shape != (3,) or stem.shape != (3,) or not np.isfinite([pos, stem]).all():
            raise NonFiniteError(
                f"the vision reported a {d.colour} pepper at {pos.tolist()} m, stem "
                f"{stem.tolist()} m: not three finite numbers each; fix the vision"
            )
