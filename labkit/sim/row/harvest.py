r"""Harvesting a row: the coordinator that drives, stops, picks and moves on (issue 15's last
step; section 1.2's mobile platform process and section 3.2's picking at a stop).

The robot starts at its dock with a map (built by the mapping drive,
:func:`~labkit.sim.row.runs.run_mapping`, or loaded) and localises in it with the particle
filter (:class:`~labkit.mobile.localise.ParticleFilter`) from the dock. It is told the
greenhouse's drawing (where the rows are) and places it in its map
(:func:`~labkit.sim.row.layout.drawing_in_map`: its dock stands a few centimetres off the
drawing's, enough to put a working line 8 cm off its row at the far end). For each row it harvests
both sides, one path each, the gantry on the base's left: down path ``r`` (heading +x), across
the far headland, back up path ``r + 1`` (heading -x). Along a side it drives the *working line*
(:data:`WORK_OFFSET` from the row's axis, so the stems lie in the window's depth) and

1. looks with the gantry's cameras every :data:`LOOK_EVERY` metres while driving (the gantry
   home, the stroke retracted: stowed), turning each ripe pepper seen into a stem point in the
   map frame through its belief of the base's pose;
2. plans the stops ahead with :func:`~labkit.mobile.plan.picking_stops` from those sensed
   points (never from the truth), replanning after every look;
3. drives to the first stop with :class:`~labkit.mobile.follow.RegulatedPurePursuit` (stopping
   within :data:`~labkit.mobile.plan.STOP_TOLERANCE`), waits until the encoders say the wheels
   are still, and hands over to the greenhouse picking pipeline
   (:class:`~labkit.sim.row.picking.RowPicker`), which takes every ripe pepper in reach; if
   the greenhouse controller says a pick failed with the pepper still on its plant
   (:data:`RETRY_ON`), it moves on up to :data:`RETRY_SHIFT` with the stop's stems still in the
   window and picks once more from that second viewpoint;
4. moves on to the next stop, and at the side's end goes round to the next side along an A*
   path on the inflated costmap (:func:`~labkit.mobile.plan.astar`).

Safety runs under all of it: every scan goes to a :class:`~labkit.mobile.safety.SafetyMonitor`,
whose protective field (sized from the speed and the braking) stops the base when anything is in
it and lets it resume once the field has been clear for its hold time, and whose slowdown field
caps the speed before that. A drive the field holds without progress (:data:`STALL_S`) runs
Nav2-style recoveries (:meth:`RowCoordinator._recover`: back out, turn away, wait; then plan
again), at most :data:`MAX_RECOVERIES` a drive, and then fails ``blocked``: never a silent hang.

The coordinator (:class:`RowCoordinator`) is a :class:`labkit.sim.task.StateMachine` and talks to
three interfaces only: the base's I/O (:class:`~labkit.sim.row.world.RowIO`: twist, encoders,
lidar, clock), the picker (``look()`` -> stem points in the base frame, ``pick(stop)`` -> the
attempts' outcomes) and the map; it drives the route (:func:`row_mission`) leg by leg
(:meth:`RowCoordinator.leg`). :func:`run_row` builds the world (:class:`HarvestSim`, the
hardware and the scorer), runs it, and scores it from the truth only (see :class:`RowResult`).
``labkit row --processes`` (:mod:`labkit.bus.row`) runs the same class in the mobile platform's
process, over the bus, with the route handed out by the coordinator's process.
"""

from __future__ import annotations

import time
from collections import Counter
from dataclasses import dataclass, field, replace
from enum import Enum

import numpy as np

from labkit._validate import as_seed
from labkit.errors import ConfigurationError, NoPathError
from labkit.kinematics.rotations import wrap_angle
from labkit.mobile.costmap import INSCRIBED, Costmap, build_costmap
from labkit.mobile.follow import PursuitParams, RegulatedPurePursuit
from labkit.mobile.localise import UPDATE_MIN_A, UPDATE_MIN_D, LikelihoodField, ParticleFilter
from labkit.mobile.odometry import integrate, wheel_travel_from_ticks
from labkit.mobile.plan import DEFAULT_WINDOW, astar, picking_stops
from labkit.mobile.safety import SafetyMonitor
from labkit.mobile.se2 import compose, inverse, points_to, relative
from labkit.sim.row.layout import RowLayout, drawing_in_map
from labkit.sim.task import ERROR, Abort, StateMachine, TaskReport

__all__ = [
    "RowState",
    "RowFailure",
    "RowReport",
    "RowCoordinator",
    "Localiser",
    "side_lines",
    "row_mission",
    "HarvestSim",
    "WORK_OFFSET",
    "LOOK_EVERY",
]

#: The working line's distance (m) from the row's axis: the base's centre there puts the stems
#: (about 5 cm in front of the plants' main stems) at the window's depth centre (0.55 m).
WORK_OFFSET = 0.60
#: The working line starts and ends this far (m) beyond the row's near and far ends (clear of
#: the end posts by more than the base's circumscribed radius at the near end, where the
#: headland is deep, and by its inscribed radius at the far end).
LINE_START = 0.75
LINE_BEYOND = 0.45
#: A transit's goal is reached within this distance (m) and heading (rad): the working line
#: that follows lines the base up.
TRANSIT_XY_TOLERANCE = 0.05
TRANSIT_YAW_TOLERANCE = float(np.radians(3.0))
#: Look with the cameras every this much travel (m) along a side.
LOOK_EVERY = 0.10
#: Two sensed stems closer than this (m) are the same pepper.
MERGE_RADIUS = 0.04
#: Speed along a side (m/s) and in transit.
ROW_SPEED = 0.3
TRANSIT_SPEED = 0.4
#: A stop this close (m) ahead counts as reached; a stop that needs braking harder than this
#: share of the datasheet's deceleration is dropped (it is planned again from the next look).
REACHED = 0.01
#: Stops are planned no nearer than the base brakes for at this share of its deceleration.
BRAKE_SHARE = 0.8
#: The wheels are still when the encoders have not moved for this many ticks.
STILL_TICKS = 3
#: Returns landing farther than this (m) from the map's obstacles are left out of the filter's
#: update (something that is not on the map; Thrun et al. 6.3's unexplained "short" returns).
UNMAPPED_M = 0.3
#: Particles, and scans the filter takes at the dock before moving.
PARTICLES = 500
SETTLE_SCANS = 10
#: The greenhouse controller's own failures after which the pepper still hangs on its plant
#: and another viewpoint may do (leaves hiding the stem, a stem at the edge of the gantry's
#: reach, a feedback loop that did not settle, a cut that missed): the coordinator moves the
#: base on by up to :data:`RETRY_SHIFT` along the row, keeping the stop's stems in the window,
#: and picks once more there.
RETRY_ON = ("occluded", "unreachable", "timeout", "cut_missed")
RETRY_SHIFT = 0.06
#: A shift shorter than this (m) is no new viewpoint: no retry.
MIN_RETRY_SHIFT = 0.02
#: Budget (simulated s) per metre of row and per row side, for the whole task.
TIMEOUT_PER_SIDE_S = 900.0
#: A drive gives up after this long (simulated s) without reaching its goal.
DRIVE_TIMEOUT_S = 240.0
#: Nav2's progress checker and recoveries: a drive the safety monitor has held (stopped, or
#: slowed below the command) for :data:`STALL_S` simulated seconds while the base moved less
#: than :data:`PROGRESS_M` (or turned less than :data:`PROGRESS_RAD`) is stalled; the
#: coordinator then backs out :data:`BACKUP_M` straight at :data:`BACKUP_SPEED` if the field
#: behind is clear, else turns :data:`SPIN_RAD` on the spot away from what holds it if the ring
#: it sweeps is clear, else waits :data:`WAIT_S`; then it plans the drive again from where it
#: believes it is. After :data:`MAX_RECOVERIES` of them in one drive it gives up (``blocked``).
STALL_S = 8.0
PROGRESS_M = 0.05
PROGRESS_RAD = float(np.radians(10.0))
BACKUP_M = 0.15
BACKUP_SPEED = 0.08
SPIN_RAD = float(np.radians(15.0))
SPIN_W = 0.3
WAIT_S = 2.0
MAX_RECOVERIES = 3


class RowState(str, Enum):
    LOCALISE = "localise"
    TRANSIT = "transit"
    SIDE = "side"
    STOP = "stop"
    PICK = "pick"
    DONE = "done"
    FAILED = "failed"


class RowFailure(str, Enum):
    """Why a row harvest stopped short. ``unreachable``: a goal off the costmap's free space
    (:class:`~labkit.errors.NoPathError` is not physical in :mod:`labkit.sim.task`'s sense, so
    the coordinator turns it into this); ``blocked``: the safety field held a drive through
    :data:`MAX_RECOVERIES` recoveries; ``timeout``: a drive or the task overran; ``error``: a
    bug."""

    UNREACHABLE = "unreachable"
    BLOCKED = "blocked"
    TIMEOUT = "timeout"
    ERROR = ERROR


@dataclass
class RowReport(TaskReport):
    """What the row coordinator did (besides :class:`~labkit.sim.task.TaskReport`'s fields).

    Attributes
    ----------
    stops : list of (x, y, theta)
        The stops it picked at, in the map frame, as it believed them.
    picks : list
        The picker's outcome of every pick attempt, in order.
    sensed : int
        Distinct ripe stems it sensed.
    looks : int
    retries : int
    """

    stops: list = field(default_factory=list)
    picks: list = field(default_factory=list)
    sensed: int = 0
    looks: int = 0
    #: Stops that were a second viewpoint after a failed pick (:data:`RETRY_ON`).
    retries: int = 0


class Localiser:
    """Odometry between scans and the particle filter on every scan: the base's belief of its
    pose in the map frame M at every tick."""

    def __init__(self, io, m, start_M=(0.0, 0.0, 0.0), particles: int = PARTICLES, seed=0):
        self.io = io
        self.pf = ParticleFilter(
            LikelihoodField(m), n=particles, seed=seed,
            update_min_d=UPDATE_MIN_D, update_min_a=UPDATE_MIN_A,
        )  # fmt: skip
        self.pf.init_gaussian(np.asarray(start_M, dtype=np.float64), (0.03, 0.03, 0.01))
        self.last = io.encoders()
        self.odo = np.zeros(3)
        self.odo_at_scan = self.odo.copy()
        self.at_scan, _ = self.pf.estimate()
        self.belief = self.at_scan.copy()

    def mapped(self, scan, pose) -> np.ndarray:
        """The scan's ranges less the returns that land, from the predicted ``pose``, more than
        :data:`UNMAPPED_M` from anything on the map (people, a trolley pushed in: the
        likelihood field would take them for a misfit of the pose)."""
        r = np.array(scan.ranges, dtype=np.float64)
        ok = np.isfinite(r)
        a = scan.spec.angles[ok]
        ends_B = np.column_stack([r[ok] * np.cos(a), r[ok] * np.sin(a)]) + scan.spec.mount
        far = self.pf.field.distance_at(points_to(pose, ends_B)) > UNMAPPED_M
        idx = np.flatnonzero(ok)[far]
        r[idx] = np.inf
        return r

    def tick(self, scan=None) -> np.ndarray:
        """Add the encoders' increments; with a scan, update the filter (on the returns the
        map explains, :meth:`mapped`). Returns the belief."""
        now = self.io.encoders()
        dl, dr = wheel_travel_from_ticks(now - self.last, self.io.base)
        self.last = now
        self.odo = integrate(self.odo, dl, dr, self.io.base)
        if scan is not None:
            pred = compose(self.at_scan, relative(self.odo_at_scan, self.odo))
            self.pf.update(relative(self.odo_at_scan, self.odo), self.mapped(scan, pred))
            self.odo_at_scan = self.odo.copy()
            self.at_scan, _ = self.pf.estimate()
            self.belief = self.at_scan.copy()
        else:
            self.belief = compose(self.at_scan, relative(self.odo_at_scan, self.odo))
        return self.belief


def side_lines(layout: RowLayout, row: int) -> list[tuple[np.ndarray, float]]:
    """The two working lines of row ``row`` in the drawing's frame W: ``[(ends (2, 2),
    heading), ...]``, the path below it heading +x, then the path above it heading -x (the
    gantry, on the base's left, faces the row both times)."""
    y = float(layout.row_y(row))
    x0, x1 = -LINE_START, layout.row_length + LINE_BEYOND
    return [
        (np.array([[x0, y - WORK_OFFSET], [x1, y - WORK_OFFSET]]), 0.0),
        (np.array([[x1, y + WORK_OFFSET], [x0, y + WORK_OFFSET]]), float(np.pi)),
    ]


def row_mission(rows) -> list[tuple]:
    """The route of a harvest, as legs for :meth:`RowCoordinator.leg`: settle at the dock, then
    both sides of each of ``rows`` in order.

    >>> row_mission([0, 1])
    [('settle',), ('side', 0, 0), ('side', 0, 1), ('side', 1, 0), ('side', 1, 1)]
    """
    return [("settle",)] + [("side", int(r), j) for r in rows for j in (0, 1)]


class RowCoordinator(StateMachine):
    """Harvest the rows (:meth:`run`, from :class:`labkit.sim.task.StateMachine`).

    Parameters
    ----------
    io : RowIO
        The base's I/O (or anything with ``drive``, ``encoders``, ``time``, ``dt``, ``base``).
    localiser : Localiser
    costmap : Costmap
    picker : object
        ``look() -> (N, 3)`` stem points of the ripe peppers in view, base frame;
        ``pick(stop: int) -> list`` the attempts at this stop (each with ``success``).
    layout : RowLayout
        The greenhouse's drawing (where the rows are; the robot is told that much).
    rows : sequence of int
        The rows to harvest, in order.
    safety : SafetyMonitor, optional
    on_scan : callable, optional
        ``on_scan(scan, belief)`` after every scan (the recorder).
    pose_MW : (3,), optional
        Where the drawing lies in the map (:func:`~labkit.sim.row.layout.drawing_in_map`);
        default: where the robot's dock is on the drawing (``inverse(layout.dock)``, which is
        off by the real dock's error).
    mission : iterable of tuple, optional
        The route, leg by leg (:meth:`leg`); default :func:`row_mission` of ``rows``. On the
        bus (``labkit row --processes``) the mobile platform's coordinator is handed each leg
        by the coordinator process as it asks for it (:mod:`labkit.bus.row`): the mission is
        the coordinator's, the driving (this class's) the mobile platform's, one code path.
    """

    State = RowState
    Failure = RowFailure
    Report = RowReport

    def __init__(
        self, io, localiser: Localiser, costmap: Costmap, picker, layout: RowLayout,
        rows=(0,), safety: SafetyMonitor | None = None, on_scan=None, pose_MW=None,
        mission=None,
    ):  # fmt: skip
        self.io, self.loc, self.cm, self.picker = io, localiser, costmap, picker
        self.pose_MW = np.asarray(
            inverse(layout.dock) if pose_MW is None else pose_MW, dtype=np.float64
        )
        self.layout, self.rows = layout, tuple(int(r) for r in rows)
        self.mission = row_mission(self.rows) if mission is None else mission
        self.safety = safety if safety is not None else SafetyMonitor(io.base)
        self.on_scan = on_scan
        self.timeout_s = TIMEOUT_PER_SIDE_S * 2 * len(self.rows)
        self.twist = np.zeros(2)
        #: Recoveries run so far (:meth:`_recover`), over the whole task.
        self.recoveries = 0

    # -- driving ---------------------------------------------------------------------------
    def _tick(self, v: float, w: float):
        """One control tick: the safety monitor's limit on the command, the base, the belief."""
        v, w = self.safety.limit(v, w)
        scan = self.io.drive(v, w)
        self.twist = np.array([v, w])
        belief = self.loc.tick(scan)
        if scan is not None:
            self.safety.update(scan, v)
            if self.on_scan is not None:
                self.on_scan(scan, belief)
        return belief

    def _follower(self, path, heading, speed, transit=False) -> RegulatedPurePursuit:
        params = PursuitParams(desired_linear_vel=speed)
        if transit:
            params = replace(
                params, xy_tolerance=TRANSIT_XY_TOLERANCE, yaw_tolerance=TRANSIT_YAW_TOLERANCE
            )
        f = RegulatedPurePursuit(path, heading, self.io.base, params, self.cm)
        f.twist = self.twist.copy()
        return f

    def _drive(self, follower: RegulatedPurePursuit, during=None, replan=None) -> None:
        """Follow until done (the safety monitor may hold it); ``during(belief)`` each tick may
        return a new follower (a replanned goal).

        A drive held by the safety monitor for :data:`STALL_S` without progress is stalled: a
        recovery (:meth:`_recover`), then ``replan(belief)`` gives the follower to go on with
        (default: the same path from its nearest point). Raises :class:`Abort` (``blocked``)
        after :data:`MAX_RECOVERIES`, (``timeout``) after :data:`DRIVE_TIMEOUT_S`."""
        t0 = self.io.time
        belief = self.loc.belief
        mark, held_s, n = belief.copy(), 0.0, 0
        while not follower.done:
            if self.io.time - t0 > DRIVE_TIMEOUT_S:
                raise Abort(RowFailure.TIMEOUT, f"a drive took over {DRIVE_TIMEOUT_S} s")
            v, w = follower.command(belief, self.io.dt)
            held = self.safety.limit(v, w)
            if held != (v, w):  # held by the safety field: resume from what the base does
                follower.twist = np.asarray(held, dtype=np.float64)
                held_s += self.io.dt
            belief = self._tick(*held)
            if (
                np.hypot(*(belief[:2] - mark[:2])) >= PROGRESS_M
                or abs(wrap_angle(belief[2] - mark[2])) >= PROGRESS_RAD
            ):
                mark, held_s = belief.copy(), 0.0
            if held_s >= STALL_S:
                if n >= MAX_RECOVERIES:
                    raise Abort(
                        RowFailure.BLOCKED,
                        f"the safety field held a drive at {np.round(belief[:2], 2).tolist()} "
                        f"m through {MAX_RECOVERIES} recoveries",
                    )
                n += 1
                belief = self._recover()
                follower = (replan or self._same_path(follower))(belief)
                mark, held_s = belief.copy(), 0.0
                continue
            if during is not None:
                new = during(belief)
                if new is not None:
                    follower = new

    def _same_path(self, follower: RegulatedPurePursuit):
        """The default re-plan: ``follower``'s path on from its point nearest the base."""

        def replan(belief):
            p = follower.path
            k = int(np.argmin(np.linalg.norm(p[:-1] - belief[:2], axis=1)))
            path = np.vstack([belief[:2], p[k + 1 :]])
            f = RegulatedPurePursuit(
                path, follower.goal_heading, follower.spec, follower.params, follower.costmap
            )
            f.twist = self.twist.copy()
            return f

        return replan

    def _recover(self) -> np.ndarray:
        """One Nav2-style recovery from a stall: back out :data:`BACKUP_M` if the field behind
        is clear, else turn :data:`SPIN_RAD` away from what holds the base if its ring is
        clear, else wait :data:`WAIT_S`; the safety monitor limits every tick of it. Returns
        the belief after it, the base braked to rest."""
        self.recoveries += 1
        dt, S = self.io.dt, self.io.base
        start = self.loc.belief.copy()
        if self.safety.rear_clear:
            cmd = (-BACKUP_SPEED, 0.0)
            done = lambda b: np.hypot(*(b[:2] - start[:2])) >= BACKUP_M  # noqa: E731
            budget = 3.0 * BACKUP_M / BACKUP_SPEED
        elif self.safety.turn_clear:
            cmd = (0.0, -(self.safety.side or 1) * SPIN_W)
            done = lambda b: abs(wrap_angle(b[2] - start[2])) >= SPIN_RAD  # noqa: E731
            budget = 3.0 * SPIN_RAD / SPIN_W
        else:
            cmd, done, budget = (0.0, 0.0), (lambda b: False), WAIT_S
        v, w, t_end = 0.0, 0.0, self.io.time + budget
        belief = start
        while self.io.time < t_end and not done(belief):  # ramped within the base's limits
            v = min(max(cmd[0], v - S.a_max * dt), v + S.a_max * dt)
            w = min(max(cmd[1], w - S.alpha_max * dt), w + S.alpha_max * dt)
            v, w = self.safety.limit(v, w)
            belief = self._tick(v, w)
        while abs(v) > 1e-9 or abs(w) > 1e-9:  # brake
            v = float(np.sign(v)) * max(abs(v) - S.a_max * dt, 0.0)
            w = float(np.sign(w)) * max(abs(w) - S.alpha_max * dt, 0.0)
            belief = self._tick(v, w)
        return belief

    def _still(self) -> None:
        """Command zero until the encoders have not moved for :data:`STILL_TICKS` ticks."""
        still, last = 0, self.io.encoders()
        for _ in range(int(5.0 / self.io.dt)):
            self._tick(0.0, 0.0)
            now = self.io.encoders()
            still = still + 1 if np.array_equal(now, last) else 0
            last = now
            if still >= STILL_TICKS:
                return
        raise Abort(RowFailure.TIMEOUT, "the wheels did not come to rest in 5 s")

    def _goto(self, goal_xy, heading: float) -> None:
        """An A* path on the costmap from the belief to ``goal_xy``, followed to ``heading``."""
        self._enter(RowState.TRANSIT)

        def plan_from(start):
            try:
                return astar(self.cm, start, goal_xy)
            except NoPathError as exc:
                raise Abort(RowFailure.UNREACHABLE, str(exc)) from None

        def replan(belief):  # after a recovery: A* again from where the base is
            path = plan_from(belief[:2]).path
            if len(path) < 2 or np.linalg.norm(path[-1] - path[0]) < REACHED:
                ahead = np.array([np.cos(heading), np.sin(heading)])
                path = np.array([belief[:2], belief[:2] + REACHED * ahead])
            return self._follower(path, heading, TRANSIT_SPEED, transit=True)

        plan = plan_from(self.loc.belief[:2])
        if plan.length < REACHED:
            return
        self._drive(self._follower(plan.path, heading, TRANSIT_SPEED, transit=True), None, replan)

    # -- a side of a row ---------------------------------------------------------------------
    def _check_line(self, line) -> None:
        pts = line[0] + np.linspace(0.0, 1.0, 50)[:, None] * (line[1] - line[0])
        cost = self.cm.cost_at(pts)
        if np.any(cost >= INSCRIBED):
            raise Abort(
                RowFailure.UNREACHABLE,
                f"the working line from {np.round(line[0], 2).tolist()} to "
                f"{np.round(line[1], 2).tolist()} m runs within the base's inscribed radius of "
                "an obstacle on the map",
            )

    def _along(self, line, belief) -> float:
        e = line[1] - line[0]
        return float((np.asarray(belief[:2]) - line[0]) @ e / np.linalg.norm(e))

    def _side(self, rep: RowReport, line, heading: float) -> None:
        """Drive one working line, looking, planning the stops ahead, stopping, picking."""
        self._enter(RowState.SIDE)
        self._check_line(line)
        length = float(np.linalg.norm(line[1] - line[0]))
        u = (line[1] - line[0]) / length
        sensed: list[np.ndarray] = []  # stem points in M, not yet served
        counts: list[int] = []
        served: list[np.ndarray] = []
        # the goal along the line (m), whether it is a stop, the stems it serves, the next look
        goal = {"s": length, "stop": False, "serves": [], "look": -np.inf}

        def point(s):
            return line[0] + s * u

        def plan(belief) -> None:
            """Set the goal: the first stop ahead for the sensed stems, else the line's end;
            no nearer than the base can brake for (the stops are centred: one nearer would be
            refused by ``during``, and a stem first seen there passed by)."""
            s_now = max(self._along(line, belief), 0.0) + self._braking()
            goal.update(s=length, stop=False, serves=[])
            if not sensed or s_now >= length - REACHED:
                return
            route = picking_stops(np.array([point(s_now), line[1]]), np.asarray(sensed))
            if len(route.s):
                goal.update(
                    s=s_now + float(route.s[0]), stop=True,
                    serves=[int(k) for k in np.flatnonzero(route.stop_of == 0)],
                )  # fmt: skip

        def look(belief) -> None:
            pts_B = self.picker.look()
            rep.looks += 1
            goal["look"] = self._along(line, belief) + LOOK_EVERY
            pts_M = np.column_stack([points_to(belief, pts_B[:, :2]), pts_B[:, 2]])
            for q in pts_M:
                if any(np.linalg.norm(q - o) < MERGE_RADIUS for o in served):
                    continue
                near = [k for k, o in enumerate(sensed) if np.linalg.norm(q - o) < MERGE_RADIUS]
                if near:  # the same pepper seen again: a running mean
                    k = near[0]
                    counts[k] += 1
                    sensed[k] = sensed[k] + (q - sensed[k]) / counts[k]
                else:
                    sensed.append(q)
                    counts.append(1)
                    rep.sensed += 1

        def follower(belief):
            s_now = self._along(line, belief)
            return self._follower(np.array([point(s_now), point(goal["s"])]), heading, ROW_SPEED)

        def during(belief):
            """Each tick: look every LOOK_EVERY metres and replan; a nearer stop replaces the
            goal if the base can brake for it (at 80 % of its deceleration)."""
            if self._along(line, belief) < goal["look"]:
                return None
            before = dict(goal)
            look(belief)
            plan(belief)
            s_now = self._along(line, belief)
            if goal["s"] >= before["s"] - REACHED or goal["s"] - s_now < self._braking():
                goal.update(s=before["s"], stop=before["stop"], serves=before["serves"])
                return None
            return follower(belief)

        while True:
            belief = self.loc.belief
            look(belief)
            plan(belief)
            if goal["s"] - self._along(line, belief) > REACHED:
                self._drive(follower(belief), during, follower)
            if not goal["stop"]:
                return  # the line's end
            self._enter(RowState.STOP)
            self._still()
            belief = self.loc.belief
            rep.stops.append(belief.tolist())
            self._enter(RowState.PICK)
            attempts = list(self.picker.pick(len(rep.stops) - 1))
            rep.picks += attempts
            if any(getattr(a, "reported", None) in RETRY_ON for a in attempts):
                shift = self._retry_shift(line, belief, [sensed[k] for k in goal["serves"]])
                if shift >= MIN_RETRY_SHIFT:  # a second viewpoint, the same stems in reach
                    s_retry = self._along(line, belief) + shift
                    f = self._follower(np.array([point(s_retry - shift), point(s_retry)]),
                                       heading, ROW_SPEED)  # fmt: skip
                    self._enter(RowState.SIDE)
                    self._drive(f)
                    self._enter(RowState.STOP)
                    self._still()
                    belief = self.loc.belief
                    rep.stops.append(belief.tolist())
                    rep.retries += 1
                    self._enter(RowState.PICK)
                    rep.picks += list(self.picker.pick(len(rep.stops) - 1))
            s_here = self._along(line, belief)
            done = set(goal["serves"])
            keep = [
                k for k, q in enumerate(sensed)
                if k not in done and not self._served(belief, q)
                and self._along(line, q) >= s_here - REACHED
            ]  # fmt: skip
            served.extend(q for k, q in enumerate(sensed) if k not in keep)
            sensed[:] = [sensed[k] for k in keep]
            counts[:] = [counts[k] for k in keep]

    def _braking(self) -> float:
        """The distance (m) the base needs to stop from its speed at :data:`BRAKE_SHARE` of
        the datasheet's deceleration, plus :data:`REACHED`."""
        v = abs(self.twist[0])
        return v * v / (2.0 * BRAKE_SHARE * self.io.base.a_max) + REACHED

    def _retry_shift(self, line, belief, stems) -> float:
        """How far (m, up to :data:`RETRY_SHIFT`) the base may move on along ``line`` from
        ``belief`` with every one of ``stems`` (M) still in the window shrunk by the stop
        tolerance (:func:`~labkit.mobile.plan.picking_stops`' far end of their shared
        interval); 0 if none."""
        if not stems:
            return 0.0
        s_now = self._along(line, belief)
        e = (line[1] - line[0]) / np.linalg.norm(line[1] - line[0])
        ahead = np.array([line[0] + s_now * e, line[1]])
        if np.linalg.norm(ahead[1] - ahead[0]) < MIN_RETRY_SHIFT:
            return 0.0
        route = picking_stops(ahead, np.asarray(stems), centred=False)
        if len(route.s) != 1 or np.any(route.stop_of < 0):
            return 0.0
        return float(min(RETRY_SHIFT, route.s[0]))

    def _served(self, belief, q) -> bool:
        """Did the window hold stem ``q`` (M) at the stop ``belief``, as the robot believes?"""
        p = np.r_[points_to(inverse(belief), q[:2]), q[2]]
        return bool(DEFAULT_WINDOW.holds(p))

    # -- the task ----------------------------------------------------------------------------
    def _run(self, rep: RowReport) -> None:
        for leg in self.mission:  # the route, leg by leg (the coordinator's, on the bus)
            self.leg(rep, leg)
        # the last side ends in the near headland, clear of the dock (whose wall and clutter
        # leave no room to turn the 1 m base within its protective field): the task ends there

    def leg(self, rep: RowReport, leg) -> None:
        """Drive one leg of the route (:func:`row_mission`): ``("settle",)``, the scans
        standing at the dock the filter takes before moving; ``("side", r, j)``, to the start of
        side ``j`` of row ``r`` (:func:`side_lines`, placed in the map) and along it, stopping
        and picking."""
        if leg[0] == "settle":
            self._enter(RowState.LOCALISE)
            for _ in range(SETTLE_SCANS):  # scans standing at the dock
                for _ in range(self.io.ticks_per_scan):
                    self._tick(0.0, 0.0)
            return
        if leg[0] != "side" or len(leg) != 3:
            raise ConfigurationError(f"no such leg of a route {leg!r}: expected settle or side")
        ends_W, heading_W = side_lines(self.layout, int(leg[1]))[int(leg[2])]
        ends = points_to(self.pose_MW, ends_W)
        heading = float(wrap_angle(heading_W + self.pose_MW[2]))
        self._goto(ends[0], heading)
        self._side(rep, ends, heading)


# -- the run, scored ---------------------------------------------------------------------------
class _PickerIO:
    """The controller's side of the picker: ``look()`` and ``pick(stop)``. It hands the
    :class:`~labkit.sim.row.picking.RowPicker` the base's true pose (the world is the truth; the
    controller gets only the cameras' stem points and the picks' outcomes), refuses to pick
    while the base moves, and lets the picks' simulated time pass in the row's world."""

    def __init__(self, world, picker):
        self.world, self.picker = world, picker
        #: The base's true pose at every stop it picked at (scoring only).
        self.true_stops: list[np.ndarray] = []
        #: ``(time, attempt)`` of every pick attempt (the recording).
        self.events: list = []

    def look(self) -> np.ndarray:
        return self.picker.look(self.world.pose.copy())

    def pick(self, stop: int) -> list:
        return self.end(self.picker.pick_here(self.begin(stop), stop))

    def begin(self, stop: int) -> np.ndarray:
        """A pick at ``stop`` starts: the base must stand still; its true pose is kept (and
        returned) for the picking world and the scorer."""
        if np.any(np.abs(self.world.twist) > 1e-9):
            raise ConfigurationError(
                f"asked to pick at stop {stop} while the base moves (twist "
                f"{np.round(self.world.twist, 3).tolist()}); stop the wheels first"
            )
        self.true_stops.append(self.world.pose.copy())
        return self.world.pose.copy()

    def end(self, attempts) -> list:
        """The stop's picks are done: their simulated time passes in the row's world."""
        t = self.world.time
        for a in attempts:
            t += a.sim_time_s
            self.events.append((t, a))
        self.world.wait(t - self.world.time)
        return attempts


@dataclass
class RowResult:
    """A scored row harvest (:func:`run_row`). Everything here comes from the truth except
    ``completed``, ``failure`` and ``detail`` (the coordinator's own report).

    ``ripe`` counts the ripe peppers of the harvested rows; ``reachable`` those whose true cut
    point lay in the working window (:data:`~labkit.mobile.plan.DEFAULT_WINDOW`) at some stop
    the base really stood at; ``harvested`` those that reached the tray; ``failures`` the
    failed pick attempts by the scorer's cause; ``collisions`` the contacts (PyBullet's closest
    points) that began between the base's footprint and anything solid (plants, posts, clutter,
    walls, people), with ``collided_with`` naming them; ``safety_stops`` how often the
    protective field stopped the base; the localisation errors are over every scan of the run
    (belief against the true pose, in the map frame).
    """

    seed: int
    rows: int
    people: int
    ripe: int
    reachable: int
    harvested: int
    harvest_rate: float
    failures: dict
    pick_attempts: int
    stops: int
    sensed: int
    looks: int
    collisions: int
    collided_with: dict
    safety_stops: int
    localisation_rmse_m: float
    max_localisation_error_m: float
    distance_m: float
    sim_time_s: float
    wall_time_s: float
    cpu_time_s: float
    real_time_factor: float
    real_time_factor_cpu: float
    map_iou: float | None
    mapping_wall_time_s: float
    completed: bool
    failure: str | None
    detail: str
    #: Second-viewpoint stops after a failed pick (the coordinator's :data:`RETRY_ON`); a pepper
    #: taken there counts once, as any other.
    retries: int = 0
    #: Recoveries (back out, turn, wait) the coordinator ran when the safety field held a
    #: drive (:data:`STALL_S`); after :data:`MAX_RECOVERIES` in one drive, ``failure`` is
    #: ``blocked``.
    recoveries: int = 0
    errors_m: np.ndarray = field(repr=False, default=None)

    def to_json(self) -> dict:
        """The result as one JSON-able dict (the ``labkit row --json`` document)."""
        out = {k: getattr(self, k) for k in self.__dataclass_fields__ if k != "errors_m"}
        return {k: (float(v) if isinstance(v, np.floating) else v) for k, v in out.items()}


def noise_seed_of(seed: int) -> int:
    """The run's noise seed (the world's wheels, slip and lidar, and the particle filter's) from
    the greenhouse's ``seed``."""
    return int(np.random.SeedSequence([as_seed(seed), 15]).generate_state(1)[0])


def localisation_error(belief, truth) -> float:
    """The localisation error (m) of a ``belief`` (M) against the ``truth`` (the base's true
    pose relative to its dock, the map's frame): the distance between their positions."""
    return float(np.hypot(*(np.asarray(belief)[:2] - np.asarray(truth)[:2])))


def outcome_of(co: RowCoordinator, rep: RowReport) -> dict:
    """What the scorer takes from the coordinator's side of a run (:class:`RowResult`'s fields
    that are not the truth's), as plain data (it travels on the bus, :mod:`labkit.bus.row`)."""
    return {
        "sensed": int(rep.sensed),
        "looks": int(rep.looks),
        "safety_stops": int(co.safety.stops),
        "completed": bool(rep.success),
        "failure": None if rep.failure is None else str(rep.failure.value),
        "detail": rep.detail,
        "retries": int(rep.retries),
        "recoveries": int(co.recoveries),
    }


class HarvestSim:
    """The row harvest's hardware and scorer: the greenhouse of ``seed`` (its PyBullet world, the
    base's I/O, the picking world at a stop) and the truth that scores the run. Both
    :func:`run_row` (one process) and the simulator process of ``labkit row --processes``
    (:mod:`labkit.bus.row`) use it, so the two score the same run the same way.

    Attributes
    ----------
    io : RowIO
        The base's I/O (the controller's side).
    bridge : _PickerIO
        The picker's I/O (``look()``, ``pick(stop)``).
    """

    def __init__(self, seed: int, layout: RowLayout, people: int = 0):
        from labkit.sim.row.harvest_world import HarvestWorld
        from labkit.sim.row.layout import sample_row_scene
        from labkit.sim.row.picking import RowPicker
        from labkit.sim.row.world import RowIO

        self.seed, self.layout, self.people = as_seed(seed), layout, int(people)
        self.scene = sample_row_scene(self.seed, layout, people=self.people)
        self.noise_seed = noise_seed_of(self.seed)
        self.world = HarvestWorld(self.scene, noise_seed=self.noise_seed)
        self.picker = None
        try:
            self.picker = RowPicker(self.scene)
            self.io = RowIO(self.world)
            self.bridge = _PickerIO(self.world, self.picker)
        except BaseException:
            self.close()
            raise
        self._touching: dict = {}
        self.collided: Counter = Counter()
        self.io.tick_hooks.append(self._contacts)

    def _contacts(self) -> None:  # every tick (scoring only)
        now = self.world.contacts()
        for body, kind in now.items():
            if body not in self._touching:
                self.collided[kind] += 1
        self._touching.clear()
        self._touching.update(now)

    def truth(self) -> np.ndarray:
        """The base's true pose in the map's frame (relative to its dock): scoring only."""
        return relative(self.scene.dock, self.world.pose)

    def score(
        self, outcome: dict, errors, *, wall: float, cpu: float, map_iou, t_map: float
    ) -> RowResult:
        """The :class:`RowResult` of the run, from the truth and the coordinator's ``outcome``
        (:func:`outcome_of`); ``errors`` the localisation error (m) at every scan."""
        scene, picker, bridge = self.scene, self.picker, self.bridge
        ripe = [
            (i, k)
            for i, p in enumerate(scene.plants)
            for k, r in enumerate(p.ripe)
            if r
        ]  # fmt: skip
        reachable = set()
        if ripe and bridge.true_stops:
            from labkit.sim.row.picking import cut_point

            cuts = np.array([cut_point(scene.plants[i].peppers[k]) for i, k in ripe])
            for pose in bridge.true_stops:
                q = np.column_stack([points_to(inverse(pose), cuts[:, :2]), cuts[:, 2]])
                reachable |= {ripe[j] for j in np.flatnonzero(DEFAULT_WINDOW.holds(q))}
        tried = [a for a in picker.attempts if a.attempted]
        fails = Counter(a.failure for a in tried if not a.success)
        e = np.asarray(errors, dtype=np.float64)
        world = self.world
        return RowResult(
            seed=self.seed,
            rows=self.layout.n_rows,
            people=self.people,
            ripe=len(ripe),
            reachable=len(reachable),
            harvested=len(picker.harvested),
            harvest_rate=float(len(picker.harvested & reachable) / len(reachable))
            if reachable
            else 1.0,
            failures=dict(sorted(fails.items())),
            pick_attempts=len(tried),
            stops=len(bridge.true_stops),
            collisions=int(sum(self.collided.values())),
            collided_with=dict(sorted(self.collided.items())),
            localisation_rmse_m=float(np.sqrt(np.mean(e**2))) if len(e) else float("inf"),
            max_localisation_error_m=float(e.max()) if len(e) else float("inf"),
            distance_m=float(world.distance),
            sim_time_s=float(world.time),
            wall_time_s=wall,
            cpu_time_s=cpu,
            real_time_factor=float(world.time / wall) if wall > 0 else float("inf"),
            real_time_factor_cpu=float(world.time / cpu) if cpu > 0 else float("inf"),
            map_iou=map_iou,
            mapping_wall_time_s=t_map,
            errors_m=e,
            **outcome,
        )

    def close(self) -> None:
        if self.picker is not None:
            self.picker.close()
        self.world.close()


def check_run(rows: int, people: int) -> None:
    """Refuse a run that cannot be (:class:`~labkit.errors.ConfigurationError`)."""
    if rows < 1 or people < 0:
        raise ConfigurationError(f"rows must be >= 1 and people >= 0, got {rows} and {people}")


def robot_map(seed: int, layout: RowLayout, map=None):  # noqa: A002 - the robot's map
    """The robot's map, its IoU against the truth and the mapping's wall time (s): ``map`` as
    given (``None`` and 0), else the mapping drive's (:func:`~labkit.sim.row.runs.run_mapping`)."""
    if map is not None:
        return map, None, 0.0
    from labkit.sim.row.runs import run_mapping

    t = time.perf_counter()
    mres = run_mapping(as_seed(seed), layout)
    return mres.map, float(mres.iou), time.perf_counter() - t


def run_row(
    seed: int,
    *,
    rows: int = 1,
    people: int = 0,
    record=None,
    length: float = 6.0,
    map=None,  # noqa: A002 - the map the robot is given (default: it maps first)
    particles: int = PARTICLES,
) -> RowResult:
    """Harvest ``rows`` rows of the greenhouse of ``seed`` with ``people`` walking; score it.

    Parameters
    ----------
    seed : int
        The greenhouse (its plants, clutter, people) and the run's noise.
    rows : int
        Rows of the greenhouse, all harvested (both sides of each).
    people : int
        People walking to and fro across the far headland.
    record : str or Path, optional
        Write a recording (``.npz``) that ``labkit view --replay`` plays.
    length : float
        Length of each row (m).
    map : OccupancyMap, optional
        The robot's map (its frame: the base at the dock). Default: the mapping drive
        (:func:`~labkit.sim.row.runs.run_mapping`) builds it first (its time is
        ``mapping_wall_time_s``, not in ``sim_time_s``).
    particles : int

    Returns
    -------
    RowResult
    """
    s = as_seed(seed)
    check_run(rows, people)
    layout = RowLayout(n_rows=int(rows), row_length=float(length))
    map, map_iou, t_map = robot_map(s, layout, map)
    t0, c0 = time.perf_counter(), time.process_time()
    hw = HarvestSim(s, layout, people)
    try:
        world, picker, io, bridge = hw.world, hw.picker, hw.io, hw.bridge
        loc = Localiser(io, map, particles=particles, seed=hw.noise_seed)
        errors: list[float] = []
        rec = None
        if record is not None:
            from labkit.sim.row.record import RowRecorder

            rec = RowRecorder()

        def on_scan(scan, belief) -> None:  # scoring (and recording) only
            errors.append(localisation_error(belief, hw.truth()))
            if rec is not None:
                rec.scan(world, scan, belief, loc.pf.particles, picker)

        co = RowCoordinator(
            io, loc, build_costmap(map), bridge, layout, rows=range(int(rows)),
            on_scan=on_scan, pose_MW=drawing_in_map(map, layout),
        )  # fmt: skip
        rep = co.run()
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        result = hw.score(outcome_of(co, rep), errors, wall=wall, cpu=cpu, map_iou=map_iou,
                          t_map=t_map)  # fmt: skip
        if rec is not None:
            rec.save(record, world, bridge, result)
        return result
    finally:
        hw.close()
