"""``labkit row --processes``: the row harvest as the paper's separate processes (section 1.2,
Fig. 1), on the bus and the lockstep clock of ``labkit pick --processes``
(:mod:`labkit.bus.pick`, whose launcher, power-up and supervision this module reuses).

Four OS processes, each started as ``python -m labkit.bus.row ROLE ...``, sharing nothing but
the messages of :mod:`labkit.bus.messages`:

``sim``
    The simulator, standing in for the hardware and its drivers: the row's PyBullet world (the
    base, its wheels and encoders, the lidar, the people walking), the picking world at a stop
    (the gantry's cameras, axes, stroke, pruner and the tray's load cell, in a
    :class:`~labkit.sim.greenhouse.world.GreenhouseWorld` built per plant from the truth) and
    the scorer, which alone sees the truth (:class:`~labkit.sim.row.harvest.HarvestSim`, the
    same object the one-process :func:`~labkit.sim.row.harvest.run_row` uses). Its set-up
    phase, before power-up, is the mapping drive (or the map given) and the gantry cameras'
    calibration (read from its cache file, :func:`~labkit.sim.row.picking.calibration_path`),
    as the bench's is the camera's calibration; their results are handed out at power-up.
    Its lockstep clock (:class:`RowServer`) publishes a
    :class:`~labkit.bus.messages.RowTick` (encoders, and the scan that completed in the step)
    and steps the base with the twist the mobile platform answers it with; it serves the
    picking world to the arm (:class:`PickingService`).
``mobile``
    The mobile platform, doing the driving: the localisation (the particle filter in the map),
    the planning (A*, the stops), the path following, the safety field and the recoveries,
    i.e. :class:`~labkit.sim.row.harvest.RowCoordinator` itself, run over the bus's I/O
    (:class:`BusRowIO`: the same ``drive``, ``encoders``, ``time`` the world's
    :class:`~labkit.sim.row.world.RowIO` offers), so the same code drives in both modes. It
    asks the coordinator for each leg of the route and reports each stop it reached (a pick
    request, which it waits on standing); it publishes a
    :class:`~labkit.bus.messages.BaseStatus` (braked, speed) every tick.
``arm``
    The arm platform, the picking at a stop: the gantry's stereo vision, its calibration (the
    simulator's set-up result, in the arm's power-up), the visual servoing, the gantry's
    trajectories and the cut (:class:`~labkit.sim.row.picking.GantryPicker`: the greenhouse
    scenario's :class:`~labkit.sim.greenhouse.control.GreenhouseCoordinator` and its
    :class:`~labkit.sim.greenhouse.control.GantryController`), run over the bus's greenhouse
    I/O (:class:`BusGantryIO`: the same ``capture_pair``, ``axes``, ``command_axes``,
    ``cutter``, ``wait`` the world's :class:`~labkit.sim.greenhouse.world.GreenhouseIO`
    offers), so the same code picks in both modes. It serves ``look`` to the mobile platform
    (the pictures, :class:`~labkit.bus.messages.StereoFrame`, come from the simulator; the
    stems seen go back) and ``pick(stop)`` to the coordinator: the simulator sets up each pick
    of the stop and scores it (``stop``, ``attempt``), the arm runs it: each of the gantry
    controller's moves (a trapezoidal trajectory, planned in the arm) is one segment the
    simulator's driver plays and settles (``gantry_play``, as the pick's arm hands its moves
    to the driver, :meth:`labkit.bus.lockstep.BusIO.play`), every other control tick one call,
    each answered with the :class:`~labkit.bus.messages.GantryReading` after it (after every
    tick of a segment, too, while the load cell is watched). The picking world has its own clock
    (the gantry's 240 Hz); the row's clock stands while the arm works at a stop, and the
    stop's time passes in the row's world at its end, as in one process.
``coordinator``
    Powers the others up in order (simulator, mobile platform, arm) and down, holds the route
    (:func:`~labkit.sim.row.harvest.row_mission`: settle at the dock, then both sides of each
    row) and hands it out leg by leg, and enforces the coordination rule: a pick goes to the arm
    only when the base's latest status says braked and still, and the base goes on only once
    the arm has reported the gantry stowed again (the mobile platform waits on the pick's reply
    standing: it answers the ticks with ``wait``, and the clock does not step).

The same seed gives the same :class:`~labkit.sim.row.harvest.RowResult` (every field but the
wall and CPU times and the real-time factors) bit for bit as ``labkit row`` in one process:
the processes see the same readings in the same order (:mod:`labkit.bus.lockstep`). The arm and
the coordinator answer the clock with a standing ``idle`` until an event (a call to them, a
death, a power command; :func:`_serve`), so each tick wakes the mobile platform alone, which
answers it with its twist (or, waiting parked on a pick, with a standing ``wait``).

Supervision: the mobile platform, the arm and the coordinator are restarted.
``--kill mobile@T``: the coordinator sees its liveliness token go while the clock stands (it
cannot tick without the platform's answer, so the base holds its last command and the world
waits), the launcher restarts it, and the coordinator powers it up at the tick the clock stands
at with the last belief it published (its :class:`~labkit.bus.messages.BaseStatus` ``pose``,
every scan): the new platform relocalises from there, is handed the leg it was in again (it
drives back to the side's start and along it once more; a pepper already in the tray is not
there to pick twice) and its predecessor's counts carry on. ``--kill arm@T``: the arm kills
itself at its first gantry call at or after ``T`` on the pick's clock (the stop's row time plus
the gantry's ticks since; its work is at the stops), the base braked and the clock standing; the
coordinator powers up its successor at that tick and sends it the pick it was in again (the same
call); the new arm asks the simulator where the stop stands (:class:`PickingService`: the pick
in progress, keyed by the coordinator's call), stows the gantry from its readings (pruner open,
stroke in, carriage home), reports that pick :data:`~labkit.sim.row.picking.INTERRUPTED`
(scored from the truth: a pepper its predecessor put in the tray counts, once) and runs the
stop's remaining picks. ``--kill coordinator@T``: the simulator drops its standing answer (the
clock stands), the launcher restarts it and the new one takes over from the others
(:func:`coordinator_main` with ``resume``): the tick, the map and the picking set-up from the
simulator, the base's status and belief (the platform publishes them again when the new
coordinator's token comes up), its place in the route from the platform's next ask (the
platform holds it; a call it made to the dead coordinator is sent again, the same call) and the
gantry's from the arm (the pick asked for that ask of the platform is not made twice). The
simulator is not restarted: its death ends the run with the log's tail
(:class:`ChildProcessError`).
"""

from __future__ import annotations

import dataclasses
import hashlib
import os
import signal
import threading
import time
from pathlib import Path

import numpy as np

from labkit.bus import messages as m
from labkit.bus.lockstep import BusIO, LockstepServer, error_reply
from labkit.bus.node import ProcessDied
from labkit.bus.pick import (
    PARTICIPANTS,
    STEP_TIMEOUT_S,
    _answer_power,
    _BaseWatch,
    _EventLog,
    _faults,
    _is,
    _node,
    _standing_clock,
    child_exit,
    child_parser,
    child_start,
    launch,
    power_down_sim,
    request_power,
)
from labkit.bus.watchdog import StepLog
from labkit.errors import BusError, ConfigurationError

__all__ = [
    "run_row_processes",
    "RowServer",
    "PickingService",
    "PICKING_OPS",
    "BusRowIO",
    "BusGantryIO",
    "arm_pick",
    "CoordinatorCalls",
    "row_digest",
    "refuse_faults",
    "ROW_STEP_TIMEOUT_S",
]

#: Seconds any row process waits for one message (the simulator's set-up, the mapping drive,
#: and a pick at a stop take far longer than a bench pick's longest wait).
ROW_STEP_TIMEOUT_S = max(STEP_TIMEOUT_S, 600.0)
#: The launcher's budget for a whole run: this much, plus :data:`LAUNCH_S_PER_M` per metre of
#: row harvested (both sides; the mapping drive included).
LAUNCH_BASE_S = 600.0
LAUNCH_S_PER_M = 300.0
#: Seconds the power-down may take (the launcher's trace, on a loaded machine, may still be
#: working through the run's messages, each process's last ones behind them).
EXIT_TIMEOUT_S = 90.0
_EMPTY = np.zeros(0)
#: Each process numbers its calls from its own base (the replies of a key reach every process
#: that listens to it, and a number must name one call).
SEQ_BASE = {"coordinator": 0, "mobile": 1_000_000_000, "arm": 2_000_000_000}
#: A restarted mobile platform numbers its calls this far above its base.
RESTART_SEQ = 500_000_000


def _stale(key, msg) -> bool:
    """A reply waiting in the inbox of a process that is waiting on no call: someone else's."""
    return isinstance(msg, m.Reply)


def row_digest(world) -> str:
    """SHA-256 of the row world's physical state at the end: the base's true pose, its wheels'
    turning, the encoders, the distance, the time and the people's positions, as raw float64
    bytes (two runs with the same digest ended in the same state, bit for bit)."""
    h = hashlib.sha256()
    for x in (world.pose, world.wheel_angle, world.encoder_counts(), world.distance, world.time):
        h.update(np.asarray(x, dtype=np.float64).tobytes())
    h.update(np.asarray(world.people_positions(), dtype=np.float64).tobytes())
    return h.hexdigest()


# -- the simulator --------------------------------------------------------------------------------
class RowServer(LockstepServer):
    """The lockstep clock over the row's world (:class:`~labkit.sim.row.harvest.HarvestSim`):
    each tick a :class:`~labkit.bus.messages.RowTick`; the mobile platform's ``command`` (its
    ``q`` the twist ``(v, w)``) steps the base one control tick. Besides the simulator's calls
    (:class:`~labkit.bus.lockstep.LockstepServer`) it serves the picking world's, made by the arm
    process (:data:`PICKING_OPS`, :class:`PickingService`), while the clock stands; a stop's
    time passes in the world at its end, people walking, the base braked. At every scan it
    keeps the base's true pose for the scorer (:attr:`truths`)."""

    def __init__(self, node, hw, timeout: float, info=None):
        super().__init__(node, hw.io, PARTICIPANTS, timeout, info)
        self.hw = hw
        #: The picking world's side of the arm's calls (:data:`PICKING_OPS`).
        self.picking = PickingService(hw)
        self.scan = None
        #: The base's true pose (map frame) at each tick that brought a scan: scoring only.
        self.truths: dict[int, np.ndarray] = {}
        #: The mobile platform's belief at each tick whose scan updated it (its statuses'
        #: ``pose``; a restarted platform's replaces its predecessor's for the same tick).
        self.beliefs: dict[int, np.ndarray] = {}
        self._cond = threading.Condition()
        #: Recording (``labkit row --processes --record``): the world's part of a frame at
        #: each tick that brought a scan, and the particles the platform kept at it
        #: (:class:`~labkit.sim.row.record.RowRecorder`); ``None`` when not recording.
        self.frames: dict[int, dict] | None = None
        self.particles: dict[int, np.ndarray] = {}
        node.subscribe(m.KEY_BASE_STATUS, self._on_status)

    def _on_status(self, key, msg) -> None:
        if isinstance(msg, m.BaseStatus) and msg.pose is not None:
            with self._cond:
                self.beliefs[int(msg.k)] = np.asarray(msg.pose, dtype=np.float64)
                self._cond.notify_all()

    def errors(self, last_k: int) -> list[float]:
        """The localisation error (m) at every scan the platform took, in order (once its
        belief of tick ``last_k``, its last, has arrived): scoring only."""
        from labkit.sim.row.harvest import localisation_error

        with self._cond:
            if not self._cond.wait_for(lambda: last_k in self.beliefs, self.timeout):
                raise BusError(f"the mobile platform's belief of tick {last_k} never arrived")
            beliefs = dict(self.beliefs)
        return [localisation_error(beliefs[k], self.truths[k]) for k in sorted(beliefs)]

    def recording(self, last_k: int):
        """The run's :class:`~labkit.sim.row.record.RowRecorder`, its frames as the
        one-process run's: every :data:`~labkit.sim.row.record.RECORD_EVERY_SCANS`-th scan the
        platform took (its beliefs), each the world at that scan's tick and the platform's
        belief and particles there (once the particles of tick ``last_k`` have arrived)."""
        from labkit.sim.row.record import RECORD_EVERY_SCANS, RowRecorder

        with self._cond:
            if not self._cond.wait_for(lambda: last_k in self.particles, self.timeout):
                raise BusError(f"the mobile platform's particles of tick {last_k} never arrived")
            beliefs, particles = dict(self.beliefs), dict(self.particles)
        rec = RowRecorder()
        for n, k in enumerate(sorted(beliefs)):
            if n % RECORD_EVERY_SCANS == 0:
                rec.add(self.frames[k], beliefs[k], particles[k])
        return rec

    def tick_fields(self) -> dict:
        """The tick the clock stands at, every field of its :class:`~labkit.bus.messages.RowTick`
        (for a restarted mobile platform)."""
        t = self.tick_message()
        return {f.name: getattr(t, f.name) for f in dataclasses.fields(t)}

    def tick_message(self, wake=()) -> m.RowTick:
        sc = self.scan
        return m.RowTick(
            self.k, self.io.time, _EMPTY, _EMPTY, tuple(wake), encoders=self.io.encoders(),
            scan=None if sc is None else sc.ranges, scan_time=0.0 if sc is None else float(sc.time),
        )  # fmt: skip

    def _step(self, driver: m.TickAck) -> None:
        q = None if driver.q is None else np.asarray(driver.q)
        if driver.action != m.COMMAND or q is None or q.shape != (2,):
            raise BusError(
                f"tick {self.k} was driven by {driver.process} with {driver.action} {q!r}; the "
                "row's base takes a command with q = (v, w)"
            )
        self.scan = self.io.drive(float(q[0]), float(q[1]))
        self.k += 1
        if self.scan is not None:
            self.truths[self.k] = self.hw.truth()
            if self.frames is not None:
                from labkit.sim.row.record import RowRecorder

                self.frames[self.k] = RowRecorder.world_frame(
                    self.hw.world, self.scan, self.hw.picker
                )

    def _serve_call(self, call: m.Call) -> None:
        if call.op == "particles":  # the platform's, for the recording: kept, not answered
            with self._cond:
                self.particles[int(call.args["k"])] = np.asarray(call.args["particles"])
                self._cond.notify_all()
            return None
        if call.op not in PICKING_OPS:
            return super()._serve_call(call)
        try:
            reply = m.Reply(call.seq, self.k, self.picking.serve(call.op, call.args))
        except Exception as exc:  # noqa: BLE001 - carried back to the caller
            reply = error_reply(call.seq, self.k, exc)
        self.node.put(m.key_reply("sim"), reply)
        return None


#: The picking world's operations the simulator serves the arm process (:class:`PickingService`).
PICKING_OPS = (
    "look_frames", "stop", "attempt",
    "gantry_read", "gantry_command", "gantry_play", "gantry_wait", "gantry_cutter",
    "gantry_capture",
)  # fmt: skip


class PickingService:
    """The picking world at a stop, as the simulator serves it to the arm process: the
    hardware and its drivers (the gantry's cameras, axes, stroke, pruner and the tray's load
    cell in the per-stop :class:`~labkit.sim.greenhouse.world.GreenhouseWorld`, built from the
    truth) and the scorer, never the vision or the control
    (:class:`~labkit.sim.row.picking.GantryPicker`, in the arm). The operations:

    ``look_frames()``
        The cameras' look from the gantry's home pose, one
        :class:`~labkit.bus.messages.StereoFrame` per plant in front
        (:meth:`~labkit.sim.row.picking.RowPicker.look_frames`).
    ``stop(stop, call)``
        The stop's picks begin (the base must stand still), for the coordinator's pick call
        ``call``: the first pick's world is built (``{"state": "attempt", "resumed": False,
        "reading": GantryReading}``), or there is nothing to pick (``{"state": "done",
        "attempts": [...], "t": row time}``, the stop's time passed in the row's world). Asked
        again for the same ``call`` (a restarted arm), it answers where the stop stands:
        the pick in progress (``resumed`` true if the gantry was commanded in it: the new arm
        must stow it and report the pick interrupted) or the stop's end again.
    ``attempt(summary)``
        The pick's :class:`~labkit.sim.row.picking.PickSummary`: scored from the truth, and the
        next pick's world built (the same answers as ``stop``).
    ``gantry_command(axes, stroke)``, ``gantry_wait(seconds)``, ``gantry_cutter(close)``,
    ``gantry_read()``
        One control tick with these set points, or ``seconds`` of them held, or the pruner
        closed or opened, or nothing: the :class:`~labkit.bus.messages.GantryReading` after it.
    ``gantry_play(segment, targets, goal, settle, monitor)``
        A move's set points played by the gantry's driver, one a tick, then the goal held
        until it settles (:meth:`_play`): ``{"worst", "n", "reading"}`` (the worst tracking
        error, the ticks played, the sensors after), and with ``monitor`` the sensors after
        every tick (``ticks``: the times, axes, strokes and tray loads, as arrays).
    ``gantry_capture()``
        A :class:`~labkit.bus.messages.StereoFrame` from the gantry's cameras where they are.

    The picking world keeps its own clock (its physics at 240 Hz); the row's clock stands
    while the arm works at a stop, and the stop's time passes in the row's world at its end,
    as in one process (:meth:`~labkit.sim.row.harvest._PickerIO.end`).
    """

    def __init__(self, hw):
        self.hw = hw
        #: The stop in progress: ``(call, stop, picks generator)``.
        self._stop = None
        #: The answer of every stop done, by the coordinator's pick call (for a replay).
        self._done: dict[int, dict] = {}
        #: Whether the gantry was commanded since the pick in progress was set up.
        self.touched = False

    @property
    def _io(self):
        return self.hw.picker.io

    def reading(self) -> m.GantryReading:
        io = self._io
        return m.GantryReading(float(io.time), io.axes(), float(io.stroke()), io.tray_weight())

    def _advance(self, summary=None) -> dict:
        call, stop, picks = self._stop
        try:
            picks.send(summary)
        except StopIteration as done:
            self._stop = None
            attempts = self.hw.bridge.end(done.value)
            self._done[call] = {"state": "done", "attempts": attempts, "t": float(self.hw.io.time)}
            return self._done[call]
        self.touched = False
        return {"state": "attempt", "resumed": False, "reading": self.reading()}

    def _play(self, io, args: dict) -> dict:
        """The gantry's driver plays a segment (``gantry_play``): each set point commanded for
        one control tick, then the goal held until it settles
        (:func:`~labkit.sim.greenhouse.control.play_segment`, the controller's own code), the
        tracking error measured as the controller measures it (the axes', or the stroke's
        with the axes held)."""
        from labkit.sim.greenhouse.control import play_segment

        seg, n, ticks = args["segment"], [0], []
        if seg["kind"] == "axes":
            stroke = seg["stroke"]

            def set_point(q):
                n[0] += 1
                io.command_axes(q, stroke)
                return float(np.max(np.abs(io.axes() - q)))
        else:
            hold = np.asarray(seg["hold"], dtype=np.float64)

            def set_point(q):
                n[0] += 1
                io.command_axes(hold, float(q[0]))
                return abs(io.stroke() - float(q[0]))

        def monitor() -> None:
            ticks.append((io.time, io.axes(), io.stroke(), io.tray_weight()))

        on_tick = monitor if args["monitor"] else None
        worst = play_segment(args["targets"], args["goal"], set_point, int(args["settle"]), on_tick)
        value = {"worst": float(worst), "n": n[0], "reading": self.reading()}
        if on_tick is not None:
            t, axes, stroke, tray = zip(*ticks) if ticks else ((), (), (), ())
            value["ticks"] = (
                np.asarray(t, dtype=np.float64), np.asarray(axes, dtype=np.float64).reshape(-1, 3),
                np.asarray(stroke, dtype=np.float64), np.asarray(tray, dtype=np.float64),
            )  # fmt: skip
        return value

    def serve(self, op: str, args: dict):
        """The value of operation ``op`` (:data:`PICKING_OPS`) with ``args``."""
        io = self._io
        if op == "look_frames":
            frames = self.hw.picker.look_frames(self.hw.world.pose.copy())
            return [m.StereoFrame(left, right, axes) for left, right, axes in frames]
        if op == "stop":
            call, stop = int(args["call"]), int(args["stop"])
            if call in self._done:
                return self._done[call]
            if self._stop is not None:
                if self._stop[0] != call:
                    raise BusError(
                        f"asked to pick at stop {stop} while stop {self._stop[1]} is in progress"
                    )
                return {"state": "attempt", "resumed": self.touched, "reading": self.reading()}
            pose = self.hw.bridge.begin(stop)
            self._stop = (call, stop, self.hw.picker.stop_picks(pose, stop))
            return self._advance()
        if op == "attempt":
            if self._stop is None:
                raise BusError("a pick's summary came with no pick in progress")
            return self._advance(args["summary"])
        if op == "gantry_capture":
            left, right = io.capture_pair()
            return m.StereoFrame(left, right, io.axes())
        self.touched = True
        if op == "gantry_play":
            return self._play(io, args)
        if op == "gantry_command":
            io.command_axes(args["axes"], args["stroke"])
        elif op == "gantry_wait":
            io.wait(float(args["seconds"]))
        elif op == "gantry_cutter":
            io.cutter(bool(args["close"]))
        return self.reading()


def _map_fields(occ) -> dict:
    return {"state": occ.state, "resolution": float(occ.resolution), "origin": tuple(occ.origin)}


def sim_main(ports, seed, rows, length, people, map_dir, timeout, record=None) -> None:
    """The simulator. ``record``: write the harvest's recording (``.npz``) there, as
    ``labkit row --record`` does in one process (:meth:`RowServer.recording`)."""
    from labkit.sim.row.harvest import HarvestSim, check_run, robot_map
    from labkit.sim.row.layout import RowLayout

    node = _node("sim", ports)
    hw = None
    try:
        node.subscribe(m.key_power("sim"))
        check_run(rows, people)
        layout = RowLayout(n_rows=int(rows), row_length=float(length))
        given = None
        if map_dir is not None:
            from labkit.mobile.grid import load_map

            given = load_map(map_dir)
        # the set-up phase: the mapping drive (the robot's map, handed to the mobile platform)
        occ, map_iou, t_map = robot_map(seed, layout, given)
        t0, c0 = time.perf_counter(), time.process_time()
        hw = HarvestSim(seed, layout, people)
        info = {"dt": hw.io.dt, "ticks_per_scan": hw.io.ticks_per_scan, "map": _map_fields(occ)}
        info["record"] = record is not None  # the platform sends its particles
        # the gantry's control period and its cameras' calibration (the set-up's result, for
        # the arm: a fact of the rig, as a robot's stored calibration file is)
        info["picking"] = {"dt": hw.picker.io.dt, "calibration": hw.picker.calibration}
        server = RowServer(node, hw, timeout, info=info)  # also a resumed coordinator's
        steps = StepLog.attach(server)  # a benchmark's measurement only
        if record is not None:
            server.frames = {}
        node.watch_alive(None if steps is None else steps.token)
        node.announce()
        _answer_power(node, "sim", timeout, True, info)
        node.receive(_is(m.Call, op="start"), timeout=timeout)
        node.wait_alive(PARTICIPANTS, timeout=timeout)
        done = server.run()
        if steps is not None:
            steps.save()
        report = done.report
        errors = server.errors(int(report["last_scan_k"]))
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        res = hw.score(report["outcome"], errors, wall=wall, cpu=cpu, map_iou=map_iou,
                       t_map=t_map)  # fmt: skip
        if record is not None:
            server.recording(int(report["last_scan_k"])).save(record, hw.world, hw.bridge, res)
        node.wait_subscribers(m.KEY_RESULT, timeout=timeout)
        node.put(m.KEY_RESULT, m.TrialDone(res.to_json(), {}, row_digest(hw.world), done.events))
        power_down_sim(node, server, timeout)
    finally:
        if hw is not None:
            hw.close()
        node.close()


# -- the mobile platform --------------------------------------------------------------------------
class BusRowIO(BusIO):
    """The base's I/O for the mobile platform process: what :class:`labkit.sim.row.world.RowIO`
    offers its controller (``drive``, ``encoders``, ``time``, ``dt``, ``base``, ``lidar``,
    ``ticks_per_scan``), over the lockstep clock. ``drive(v, w)`` answers the tick with the
    twist and returns the next tick's scan (or ``None``); every tick it publishes the base's
    :class:`~labkit.bus.messages.BaseStatus` (braked: the twist commanded is zero; its speed
    from the encoders). The base's and the lidar's datasheets are the robot's own
    (:data:`~labkit.mobile.odometry.DEFAULT_BASE`, :data:`~labkit.mobile.lidar.DEFAULT_LIDAR`).
    """

    def __init__(self, node, timeout: float):
        from labkit.mobile.lidar import DEFAULT_LIDAR
        from labkit.mobile.odometry import DEFAULT_BASE

        super().__init__(node, None, timeout)
        self.base, self.lidar = DEFAULT_BASE, DEFAULT_LIDAR
        self.ticks_per_scan = 1
        #: ``(k, t)``: at tick ``k`` the time is ``t`` already (a pick's time has passed).
        self._later: tuple[int, float] | None = None
        self._enc = None
        self._status = m.BaseStatus(-1, False, True, 0.0)
        self._belief: m.BaseStatus | None = None

    @property
    def time(self) -> float:
        if self._later is not None and self._later[0] == self.tick.k:
            return self._later[1]
        return self.tick.t

    def passed(self, t: float) -> None:
        """The simulated time is ``t`` now at this tick (a call that took time, a pick)."""
        self._later = (self.tick.k, float(t))

    def encoders(self) -> np.ndarray:
        return np.array(self.tick.encoders, copy=True)

    def status(self, braked: bool) -> None:
        from labkit.mobile.odometry import wheel_travel_from_ticks

        now = self.tick.encoders
        speed = 0.0
        if self._enc is not None:
            dl, dr = wheel_travel_from_ticks(now - self._enc, self.base)
            speed = abs(float(dl + dr)) / 2.0 / self.dt
        self._enc = np.array(now, copy=True)
        self._status = m.BaseStatus(self.tick.k, braked, True, speed)
        self.node.put(m.KEY_BASE_STATUS, self._status)

    def belief(self, pose) -> None:
        """Publish the belief ``pose`` (map frame) of this tick, which a scan updated: a second
        status of the tick, with its ``pose``."""
        last = self._status
        self._belief = m.BaseStatus(
            self.tick.k, last.brake, True, last.speed, pose=np.array(pose, copy=True)
        )
        self.node.put(m.KEY_BASE_STATUS, self._belief)

    def republish(self) -> None:
        """Publish the last status and belief again (for a coordinator that came up late: a
        publication has no history)."""
        for st in (self._status, self._belief):
            if st is not None and st.k >= 0:
                self.node.put(m.KEY_BASE_STATUS, st)

    def drive(self, v: float, w: float):
        from labkit.mobile.lidar import Scan

        self.ack(m.COMMAND, self.serving, np.array([float(v), float(w)]))
        self.node.discard(_stale)
        self.next_tick()
        self.status(v == 0.0 and w == 0.0)
        if self.tick.scan is None:
            return None
        return Scan(np.array(self.tick.scan, copy=True), self.tick.scan_time, self.lidar)


class _BusPicker:
    """The picker, as the mobile platform sees it: ``look()`` a call to the arm process (the
    gantry's cameras, while it drives, the gantry stowed); ``pick(stop)`` the report of a stop
    reached, a call to the coordinator, which has the arm pick if the base is parked; the
    base waits on it standing."""

    def __init__(self, io: BusRowIO):
        self.io = io

    def look(self) -> np.ndarray:
        return np.asarray(self.io.call("arm", "look"), dtype=np.float64)

    def pick(self, stop: int) -> list:
        value = self.io.call("coordinator", "pick", stop=int(stop))
        if not value.get("stowed"):
            raise BusError(f"the arm did not report the gantry stowed after stop {stop}")
        self.io.passed(value["t"])
        return list(value["attempts"])


def _mission(io: BusIO, so_far, first: int = 0):
    """The route, leg by leg, as the coordinator hands it out: each ask names the leg's index
    (from ``first``: a restarted platform asks for the leg it was in again) and says
    ``so_far()``, the counts of the run so far, which a restarted platform's coordinator
    carries over. The platform holds its place in the route, so a restarted coordinator
    takes it from the asks."""
    i = int(first)
    while True:
        leg = io.call("coordinator", "next", outcome=so_far(), leg=i)
        if leg is None:
            return
        i += 1
        yield tuple(leg)


def _wait_back(node, role: str, timeout: float) -> None:
    """The mobile platform's supervisor (:attr:`BusIO.supervisor`): a peer it calls died while
    it waited (the clock stands); wait until the launcher has restarted it (its token is
    back), then the call is sent again (:meth:`BusIO.await_reply`). The simulator's death
    ends the run."""
    if role == "sim":
        raise BusError("the simulator died: it stands for the hardware, so the run ends")
    node.wait_alive([role], timeout=timeout)


def mobile_main(
    ports, seed: int, rows: int, length: float, timeout: float, die_at: float | None = None
) -> None:
    from labkit.mobile.costmap import build_costmap
    from labkit.mobile.grid import OccupancyMap
    from labkit.sim.row.harvest import Localiser, RowCoordinator, noise_seed_of, outcome_of
    from labkit.sim.row.layout import RowLayout, drawing_in_map
    from labkit.sim.row.record import kept_particles

    node = _node("mobile", ports)
    node.skip_seq(SEQ_BASE["mobile"])
    try:
        node.subscribe(m.key_power("mobile"))
        node.subscribe(m.key_reply("arm"))
        node.subscribe(m.key_reply("coordinator"))
        io = BusRowIO(node, timeout)
        io.die_at = die_at
        # a coordinator that comes up (restarted) is told the last status and belief again; a
        # peer that dies while this process waits on it is waited for and called again
        node.watch_alive(
            lambda name, up: up and name == "coordinator" and io.republish(), notify=True
        )
        io.supervisor = lambda role, now: _wait_back(node, role, timeout)
        node.announce()
        _, pw = node.receive(_is(m.Power, target="mobile", on=True), timeout=timeout)
        io.dt, io.ticks_per_scan = float(pw.info["dt"]), int(pw.info["ticks_per_scan"])
        occ = OccupancyMap(**pw.info["map"])
        node.put(m.key_state("mobile"), m.ProcessState("mobile", True, pw.seq, {"brake": True}))
        start = np.zeros(3)
        if "tick" in pw.info:  # restarted mid-run: at the tick the clock stands at, from the
            io.tick = m.RowTick(**pw.info["tick"])  # last belief its predecessor published
            node.skip_seq(SEQ_BASE["mobile"] + RESTART_SEQ)  # numbered apart from its predecessor
            start = np.asarray(pw.info["belief"], dtype=np.float64)
        else:
            io.next_tick()
            io.status(True)
        layout = RowLayout(n_rows=int(rows), row_length=float(length))
        loc = Localiser(io, occ, start_M=start, seed=noise_seed_of(seed))
        last = {"k": -1}

        def on_scan(scan, belief) -> None:
            io.belief(belief)
            last["k"] = io.tick.k
            if pw.info.get("record"):  # the particles a recording's frame keeps, to the sim
                args = {"k": io.tick.k, "particles": kept_particles(loc.pf.particles)}
                node.put(m.key_call("sim"), m.Call("particles", node.next_seq(), io.tick.k, args))

        co = RowCoordinator(
            io, loc, build_costmap(occ), _BusPicker(io), layout, rows=range(int(rows)),
            on_scan=on_scan, pose_MW=drawing_in_map(occ, layout),
        )  # fmt: skip
        # a restarted platform's counts go on from its predecessor's (given at power-up), so
        # every outcome it reports is the run's so far, whichever coordinator hears it
        carried = {k: int(v) for k, v in (pw.info.get("carried") or {}).items() if k in COUNTS}

        def counts(rep) -> dict:
            out = outcome_of(co, rep)
            return {**out, **{k: int(out[k]) + n for k, n in carried.items()}}

        co.mission = _mission(io, lambda: counts(co.report), pw.info.get("leg", 0))
        rep = co.run()
        node.notify_deaths = False  # from here on the processes end because they are told to
        io.call("coordinator", "done", outcome=counts(rep), last_scan_k=last["k"])
        _, pw = node.receive(_is(m.Power, target="mobile", on=False), timeout=timeout)
        node.put(m.key_state("mobile"), m.ProcessState("mobile", False, pw.seq))
    finally:
        node.close()


# -- the arm platform and the coordinator: serving calls tick by tick -----------------------------
def _serve(io: BusIO, role: str, serve) -> None:
    """Stand ``idle`` until an event and serve the calls to ``role`` (``serve(call)`` returns the
    reply's value, or ``(value, True)`` on the last call) until it says so or a power-down
    comes, as the pick's idle processes do (:func:`labkit.bus.pick.arm_main`): one answer
    stands for every tick (:data:`~labkit.bus.messages.EVENT`), so the clock wakes only the
    mobile platform, and this process answers again only at a tick that names it in ``wake``
    (the first one, or the one after a restart of its peer) and after each call. A call made at
    tick ``k`` is served there (its readings); a death is handed to the supervisor
    (:attr:`BusIO.supervisor`, through :meth:`BusIO._receive`)."""
    node = io.node
    if io.tick is not None:
        io.ack(m.IDLE, until=m.EVENT)
    while True:
        _, msg = io._receive(
            lambda key, msg: (
                io._wakes_me(msg)
                or (isinstance(msg, m.Call) and key == m.key_call(role))
                or _is(m.Power, target=role, on=False)(key, msg)
            )
        )
        if isinstance(msg, ProcessDied):  # supervised (io.supervisor): the run goes on
            continue
        if isinstance(msg, m.Power):
            node.put(m.key_state(role), m.ProcessState(role, False, msg.seq))
            return
        if isinstance(msg, m.Tick):  # woken: this process's answer does not stand for it
            io.set_tick(msg)
            io.ack(m.IDLE, until=m.EVENT)
            continue
        node.discard(_stale)
        io.reach_tick(msg.k)
        io.serving = msg.seq
        last = False
        try:
            value, last = serve(msg)
            reply = m.Reply(msg.seq, io.tick.k, value)
        except Exception as exc:  # noqa: BLE001 - carried back to the caller
            reply = error_reply(msg.seq, io.tick.k, exc)
        io.serving = -1
        node.put(m.key_reply(role), reply)
        if last:
            return
        io.ack(m.IDLE, until=m.EVENT)


class BusGantryIO:
    """The greenhouse robot's I/O (:class:`~labkit.sim.greenhouse.world.GreenhouseIO`: the
    stereo pair, the axis and stroke readings, the set points, the pruner, the tray's load
    cell, the clock) for the arm process, over calls to the simulator's picking world
    (:class:`PickingService`): a move of the gantry controller is one segment played by the
    simulator's driver (:meth:`play_gantry`), any other control tick or wait one call
    (``gantry_command``, ``gantry_wait``), each answered with the sensors after it
    (:class:`~labkit.bus.messages.GantryReading`), which the readings give until the next;
    a capture is one call, its pictures as raw bytes
    (:class:`~labkit.bus.messages.StereoFrame`). The readings travel exactly (float64), so
    the controller takes the same decisions at the same ticks as on the world's own I/O.

    Parameters
    ----------
    io : BusIO
        The arm process's I/O on the bus (its calls).
    dt : float
        The gantry's control period (s), from the arm's power-up.
    die_at : float, optional
        Fault injection (``--kill arm@T``): the process kills itself at its first gantry call
        at or after ``T`` on the pick's clock (the row's time at the stop, :attr:`t0`, plus
        the gantry's ticks commanded since, :attr:`ticks`).
    """

    def __init__(self, io: BusIO, dt: float, die_at: float | None = None):
        self.bus, self.dt, self.die_at = io, float(dt), die_at
        self.reading: m.GantryReading | None = None
        self.t0, self.ticks = 0.0, 0

    def _call(self, op: str, **args):
        if self.die_at is not None and self.t0 + self.ticks * self.dt >= self.die_at:
            os.kill(os.getpid(), signal.SIGKILL)  # the injected fault, as a crash would
        return self.bus.call("sim", op, ack=False, **args)

    def _read(self, op: str, **args) -> None:
        self.reading = self._call(op, **args)

    @property
    def time(self) -> float:
        return self.reading.t

    def axes(self) -> np.ndarray:
        return np.array(self.reading.axes, dtype=np.float64, copy=True)

    def stroke(self) -> float:
        return self.reading.stroke

    def tray_weight(self) -> float:
        return self.reading.tray

    def capture_pair(self) -> tuple[np.ndarray, np.ndarray]:
        frame = self._call("gantry_capture")
        return frame.left, frame.right

    def command_axes(self, axes, stroke: float | None = None) -> None:
        stroke = None if stroke is None else float(stroke)
        self._read("gantry_command", axes=np.asarray(axes, dtype=np.float64), stroke=stroke)
        self.ticks += 1

    def cutter(self, close: bool) -> None:
        self._read("gantry_cutter", close=bool(close))

    def wait(self, seconds: float) -> None:
        self._read("gantry_wait", seconds=float(seconds))
        self.ticks += int(round(seconds / self.dt))

    def play_gantry(self, segment: dict, targets, goal, settle_ticks: int, on_tick=None) -> float:
        """Play a move's set points on the simulator's driver, as one call (``gantry_play``:
        :func:`~labkit.sim.greenhouse.control.play_segment` there, the same code on the same
        floats); returns the worst tracking error. With ``on_tick`` (the load cell's monitor,
        which only reads) the sensors after every tick come back too, and it is run on each
        in turn, as it would have been during the move."""
        value = self._call(
            "gantry_play", segment=segment, targets=np.asarray(targets, dtype=np.float64),
            goal=np.asarray(goal, dtype=np.float64), settle=int(settle_ticks),
            monitor=on_tick is not None,
        )  # fmt: skip
        if on_tick is not None:
            t, axes, stroke, tray = value["ticks"]
            for i in range(len(t)):
                self.reading = m.GantryReading(
                    float(t[i]), axes[i], float(stroke[i]), float(tray[i])
                )
                on_tick()
        self.reading = value["reading"]
        self.ticks += int(value["n"])
        return float(value["worst"])


def arm_pick(io: BusIO, gantry: BusGantryIO, control, call: m.Call) -> dict:
    """Serve the coordinator's ``pick(stop)`` ``call``: the stop's picks, each run by
    ``control`` (:class:`~labkit.sim.row.picking.GantryPicker`) on ``gantry``, the picking
    world (the simulator) setting up each pick and scoring it. A pick the simulator reports
    ``resumed`` (this process is the restarted arm, and its predecessor died in it) is not
    run again: the gantry is stowed from its readings and the pick reported
    :data:`~labkit.sim.row.picking.INTERRUPTED`; the stop's other picks go on."""
    from labkit.sim.row.picking import INTERRUPTED, PickSummary

    gantry.t0, gantry.ticks = float(io.tick.t), 0
    value = io.call("sim", "stop", stop=int(call.args["stop"]), call=int(call.seq))
    while value["state"] == "attempt":
        gantry.reading = value["reading"]
        if value["resumed"]:
            t = gantry.time
            control.stow(gantry)
            summary = PickSummary(
                False, INTERRUPTED, t, "the arm's process died in this pick; its successor "
                "stowed the gantry from its readings",
            )  # fmt: skip
        else:
            summary = control.pick(gantry)
        value = gantry._call("attempt", summary=summary)
    return {"attempts": value["attempts"], "t": value["t"], "stowed": True}


def arm_main(ports, timeout: float, die_at: float | None = None) -> None:
    from labkit.sim.greenhouse.layout import DEFAULT_GREENHOUSE
    from labkit.sim.row.picking import GantryPicker

    node = _node("arm", ports)
    node.skip_seq(SEQ_BASE["arm"])
    try:
        node.subscribe(m.key_power("arm"))
        node.subscribe(m.key_call("arm"))
        io = BusIO(node, None, timeout)
        node.announce()
        pw = _answer_power(node, "arm", timeout, True, {"stowed": True})
        io.dt = float(pw.info["dt"])
        if "tick" in pw.info:  # restarted mid-run: at the tick the clock stands at
            io.tick = m.RowTick(**pw.info["tick"])
            node.skip_seq(SEQ_BASE["arm"] + RESTART_SEQ)  # numbered apart from its predecessor
        # the gantry's vision and controller: its datasheet and the rig's calibration
        picking = pw.info["picking"]
        control = GantryPicker(DEFAULT_GREENHOUSE, picking["calibration"])
        gantry = BusGantryIO(io, picking["dt"], die_at)
        picked: dict[int, dict] = {}  # the platform's ask: its pick's reply (asked again: it)

        def serve(call: m.Call):
            if call.op == "look":  # the gantry's cameras, the gantry stowed
                frames = io.call("sim", "look_frames")
                return control.stems(gantry, [(f.left, f.right, f.axes) for f in frames]), False
            if call.op == "pick":
                ask = call.args.get("ask")
                if ask is not None and ask in picked:  # asked again by a restarted coordinator
                    return picked[ask], False  # for the same ask of the platform: done already
                reply = arm_pick(io, gantry, control, call)
                if ask is not None:
                    picked[ask] = reply
                return reply, False
            raise BusError(f"the row's arm has no operation {call.op!r}")

        _serve(io, "arm", serve)
    finally:
        node.close()


#: The counts of a run (:func:`~labkit.sim.row.harvest.outcome_of`) that a restarted mobile
#: platform's successor carries on from its predecessor's.
COUNTS = ("sensed", "looks", "safety_stops", "retries", "recoveries")


class CoordinatorCalls:
    """What the row's coordinator serves the mobile platform (:meth:`serve`): ``next(outcome,
    leg)``, the route's leg number ``leg`` (``None`` past its end; ``outcome`` the platform's
    counts so far: the platform holds its place in the route, so a restarted coordinator
    takes it up from the next ask, and an ask sent again after its death gets the same leg);
    ``pick(stop)``, a stop reached: the arm picks only if the base's latest status says braked
    and still (:class:`~labkit.errors.BusError` otherwise, and the arm is not called), and the
    reply goes back (the base goes on) only if the arm reports the gantry stowed again;
    ``done(outcome, last_scan_k)``, the run's end. After :meth:`restart` (the mobile platform
    died and was restarted, and is handed :attr:`leg_index`, the leg it was in, to ask for
    again) the predecessor's counts as it last reported them are handed to the new platform
    (:meth:`restart`'s answer, its power-up's ``carried``), which reports the run's counts from
    there on: they live in the platform, so a coordinator restarted later still has them.

    Parameters
    ----------
    mission : iterable of tuple
        The route (:func:`~labkit.sim.row.harvest.row_mission`).
    base : object
        ``require_parked(k)`` (:class:`labkit.bus.pick._BaseWatch`).
    io : BusIO
        The coordinator's I/O (its ``call`` to the arm, its ``tick``).
    """

    def __init__(self, mission, base, io):
        self.legs = [tuple(leg) for leg in mission]
        self.base, self.io = base, io
        #: The mobile platform's ``done`` call's arguments, once it has made it.
        self.done: dict = {}
        #: The leg last handed out, and its number (the one a restarted platform asks for).
        self.leg = None
        self.leg_index = 0
        self._so_far: dict = {}

    def restart(self) -> dict:
        """The mobile platform was restarted: returns its counts so far (its predecessor's
        last report, which includes what that one carried), for the new platform to go on
        from (it asks for its leg, :attr:`leg_index`, again)."""
        carried = {k: int(self._so_far.get(k, 0)) for k in COUNTS}
        self._so_far = {}
        return carried

    def serve(self, call: m.Call):
        """The value of ``call`` and whether it was the last (:func:`_serve`)."""
        if call.op == "next":
            self._so_far = dict(call.args.get("outcome") or {})
            i = int(call.args["leg"])
            if not 0 <= i <= len(self.legs):
                raise BusError(f"the route has {len(self.legs)} legs: there is no leg {i}")
            self.leg_index = i
            self.leg = self.legs[i] if i < len(self.legs) else None
            return self.leg, False
        if call.op == "pick":
            self.base.require_parked(self.io.tick.k)
            # ``ask``: the platform's call, the same when it is sent again to a restarted
            # coordinator, so the arm picks once for it (its gantry's state)
            value = self.io.call("arm", "pick", stop=int(call.args["stop"]), ask=int(call.seq))
            if not value.get("stowed"):
                raise BusError("the arm ended a pick with its gantry out: the base must hold")
            return value, False
        if call.op == "done":
            self.done = dict(call.args)  # the platform's counts: the run's (restart)
            return None, True
        raise BusError(f"the row's coordinator has no operation {call.op!r}")


class _RowBaseWatch(_BaseWatch):
    """:class:`labkit.bus.pick._BaseWatch`, which also keeps the platform's last published
    belief (a status with a ``pose``): what a restarted platform relocalises from."""

    def __init__(self, node, timeout: float):
        self.belief: np.ndarray | None = None
        super().__init__(node, timeout)

    def _on(self, key, msg) -> None:
        if isinstance(msg, m.BaseStatus) and msg.pose is not None:
            self.belief = np.asarray(msg.pose, dtype=np.float64)
        super()._on(key, msg)


def coordinator_main(
    ports, rows: int, timeout: float, die_at=None, resume: bool = False, events_path=None
) -> None:
    """The row's coordinator. ``resume``: take over from a predecessor that died (the launcher
    restarted this one): the others are powered up and the clock stands at the tick its
    predecessor did not answer; its state is rebuilt from the others: the simulator's
    ``info`` (the tick, the map a restarted platform is given), the base's status and belief
    (the platform publishes them again when this process's token comes up), the route's
    place from the platform's next ask (:class:`CoordinatorCalls`; a call to the dead one is
    sent again, :meth:`BusIO.await_reply`), the gantry's from the arm (a pick of a stop it
    has picked returns that pick: nothing is picked twice) and the events from the log its
    predecessor appended to (:class:`labkit.bus.pick._EventLog`)."""
    from labkit.sim.row.harvest import row_mission

    node = _node("coordinator", ports)
    node.skip_seq(SEQ_BASE["coordinator"] + (RESTART_SEQ if resume else 0))
    try:
        node.subscribe(f"{m.ROOT}/*/state")
        node.subscribe(m.key_call("coordinator"))
        node.subscribe(m.key_reply("arm"))
        base = _RowBaseWatch(node, timeout)
        io = BusIO(node, None, timeout)
        io.die_at = die_at
        node.watch_alive(notify=True)
        node.announce()
        node.wait_alive(("sim", "mobile", "arm"), timeout=timeout)
        events = _EventLog(events_path)

        def power(role: str, on: bool, info=None) -> dict:
            return request_power(node, role, on, info, timeout)

        def supervise(role: str, now: dict) -> None:
            """The mobile platform or the arm died: the clock stands (the base on its last
            command, the gantry as it is); wait for the launcher to restart it and power it up
            at the tick the clock stands at: the platform with its last published belief and
            the leg it was in, the arm with its set-up (its pick, if it was in one, is sent
            again to its successor). The events go in the log file a successor reads."""
            if role not in ("mobile", "arm"):
                raise BusError(
                    f"the {role} process died: only the mobile platform, the arm and the "
                    "coordinator are restarted in the row harvest, so the run ends"
                )
            if role == "mobile" and base.belief is None:
                raise BusError("the mobile platform died before it published a belief")
            events.add(process=role, event="died", k=now["k"], t=now["t"])
            node.wait_alive([role], timeout=timeout)
            if role == "arm":
                info = {**arm_info, "tick": now}
            else:
                carried = calls.restart()
                info = {**sim_info, "tick": now, "belief": base.belief, "leg": calls.leg_index}
                info["carried"] = carried
            power(role, True, info)
            events.add(process=role, event="restarted", k=now["k"], t=now["t"])

        if resume:
            info = _standing_clock(io, timeout)
            keep = ("dt", "ticks_per_scan", "map", "record", "picking")
            sim_info = {k: info[k] for k in keep}
            io.dt = float(info["dt"])
            io.tick = m.RowTick(**info["tick"])
            now = {"k": io.tick.k, "t": io.tick.t}
            events.add(process="coordinator", event="died", **now)
            events.add(process="coordinator", event="restarted", **now)
        else:
            # power up in order: the drivers (and the map of their set-up), the base, the arm
            sim_info = power("sim", True)
            if not power("mobile", True, sim_info).get("brake"):
                raise BusError("the mobile platform came up without its brake")
        arm_info = {"dt": sim_info["dt"], "picking": sim_info["picking"]}
        if not resume:
            if not power("arm", True, arm_info).get("stowed"):
                raise BusError("the arm came up with its gantry out of its stowed pose")
            io.dt = float(sim_info["dt"])
        calls = CoordinatorCalls(row_mission(range(int(rows))), base, io)
        io.supervisor = supervise
        if not resume:
            node.put(m.key_call("sim"), m.Call("start", node.next_seq(), -1))
            io.next_tick()
        _serve(io, "coordinator", calls.serve)
        node.put(m.KEY_PICK_DONE, m.PickDone(calls.done, list(events)))
        node.notify_deaths = False  # from here on the processes end because they are told to
        for role in ("arm", "mobile", "sim"):  # power down in the reverse order
            power(role, False)
        node.put(m.key_state("coordinator"), m.ProcessState("coordinator", False, -1))
    finally:
        node.close()


# -- the launcher ---------------------------------------------------------------------------------
def run_row_processes(
    seed: int,
    *,
    rows: int = 1,
    length: float = 6.0,
    people: int = 0,
    map_dir=None,
    trace=None,
    port: int | None = None,
    timeout: float | None = None,
    step_timeout: float = ROW_STEP_TIMEOUT_S,
    kill=(),
    record=None,
) -> tuple[dict, dict]:
    """Harvest the rows as four processes (:func:`labkit.bus.pick.launch`); returns the
    :meth:`~labkit.sim.row.harvest.RowResult.to_json` of the run and what the bus adds
    (``world_digest``: :func:`row_digest`; ``process_restarts``, ``events``, ``watchdog``).

    Parameters
    ----------
    seed, rows, length, people
        As for :func:`labkit.sim.row.harvest.run_row`.
    map_dir : path, optional
        A map written by ``labkit map`` (else the simulator's set-up maps first).
    trace, port
        As for :func:`labkit.bus.pick.run_pick`.
    timeout : float, optional
        Seconds for the whole run (default :data:`LAUNCH_BASE_S` plus :data:`LAUNCH_S_PER_M`
        per metre of row).
    step_timeout : float
        Seconds any process waits for one message.
    kill : sequence of (str, float)
        Faults to inject (:func:`refuse_faults`: the mobile platform, the arm or the
        coordinator): the mobile platform and the coordinator kill themselves at the first tick
        at or after that simulated time, the arm at its first gantry call at or after it in a
        pick; the launcher restarts it, and it takes up its work from the readings and the
        others (the module says how).

    record : path, optional
        Write the harvest's recording (``.npz``, ``labkit view --replay``) there: the
        simulator process writes it, the same as the one-process run's.

    Raises :class:`ChildProcessError` if a process fails (the mobile platform, the arm and the
    coordinator are restarted, once each; the simulator is not) or the run does not end in
    time. No process outlives the call.
    """
    refuse_faults(kill, ())
    if timeout is None:
        timeout = LAUNCH_BASE_S + LAUNCH_S_PER_M * float(rows) * float(length)

    def role_args(role: str, restarted: int, logs: str) -> list[str]:
        args = ["--seed", str(int(seed)), "--rows", str(int(rows)), "--length", repr(float(length))]
        if role == "coordinator":
            args += ["--events", str(Path(logs) / "events.jsonl")] + ["--resume"] * bool(restarted)
        if role == "sim":
            args += ["--people", str(int(people))]
            if map_dir is not None:
                args += ["--map", str(Path(map_dir))]
            if record is not None:
                args += ["--record", str(Path(record).resolve())]
        return args

    done, bus = launch(
        "labkit.bus.row", role_args, _faults(kill, ()), restartable=RESTARTABLE, trace=trace,
        port=port,
        timeout=timeout, step_timeout=step_timeout, what="the row harvest",
        exit_timeout=EXIT_TIMEOUT_S,
    )  # fmt: skip
    return done.result, {"world_digest": done.world_digest, **bus}


def main(argv=None) -> int:
    """A child's entry point: ``python -m labkit.bus.row ROLE --ports P,P,P,P,P ...``."""
    ap = child_parser("labkit.bus.row", ROW_STEP_TIMEOUT_S)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--rows", type=int, default=1)
    ap.add_argument("--length", type=float, default=6.0)
    ap.add_argument("--people", type=int, default=0)
    ap.add_argument("--map", default=None)
    ap.add_argument("--die-at", type=float, default=None)
    ap.add_argument("--resume", action="store_true")
    ap.add_argument("--events", default=None)
    ap.add_argument("--record", default=None)
    args = ap.parse_args(argv)
    ports = child_start(args)
    if args.role != "sim":  # a pick's reply holds its attempts: their module is imported at
        m.load_value_types("PickAttempt")  # start-up, not at the first stop, clock waiting
    if args.role == "sim":
        sim_main(
            ports, args.seed, args.rows, args.length, args.people, args.map, args.timeout,
            args.record,
        )  # fmt: skip
    elif args.role == "mobile":
        mobile_main(ports, args.seed, args.rows, args.length, args.timeout, args.die_at)
    elif args.role == "arm":
        arm_main(ports, args.timeout, args.die_at)
    else:
        coordinator_main(ports, args.rows, args.timeout, args.die_at, args.resume, args.events)
    return 0


#: The row's processes the launcher restarts (and ``--kill`` may kill).
RESTARTABLE = ("mobile", "arm", "coordinator")


def refuse_faults(kill, hang) -> None:
    """Refuse the faults the row cannot take yet (:class:`~labkit.errors.ConfigurationError`):
    a kill of a process the row does not restart (:data:`RESTARTABLE`: the mobile platform,
    the arm and the coordinator), and any hang."""
    if hang:
        raise ConfigurationError(
            "labkit row --processes does not inject hangs yet: drop --hang, or use labkit pick "
            "--processes --hang to see the watchdog"
        )
    other = sorted({p for p, _ in kill if p not in RESTARTABLE})
    if other:
        raise ConfigurationError(
            f"labkit row --processes restarts only the mobile platform, the arm and the "
            f"coordinator, not the {' or '.join(other)} process"
        )


if __name__ == "__main__":
    child_exit(main, "labkit.bus.row")
