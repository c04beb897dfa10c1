"""``labkit pick --processes``: the bench's pick as the paper's separate processes (section 1.2).

Four OS processes, each started as ``python -m labkit.bus.pick ROLE ...`` in its own process
group, pinned to its own CPU core where the machine has four or more (:func:`pin`; with fewer,
as on the kit's 2-core machine, all four share the cores), sharing nothing but the messages of
:mod:`labkit.bus.messages`:

``sim``
    The simulator, standing in for the hardware and its drivers (sensors and actuators): the
    PyBullet bench (:class:`labkit.sim.bench.rig.BenchRig`), its set-up phase (the camera's
    calibration and the templates, done before power-up), the lockstep clock
    (:class:`labkit.bus.lockstep.LockstepServer`) and, after the pick, the scorer (it alone sees
    the ground truth).
``mobile``
    The mobile platform. On the bench the base does not move: its process holds the brake,
    and reports the base braked, in its stowed pose and still until further notice
    (:class:`~labkit.bus.messages.BaseStatus` with ``until``), idle until an event wakes it.
    In the row harvest on the bus (:mod:`labkit.bus.row`) the same process does the driving.
``arm``
    The arm platform: kinematics, IK, trajectory planning and interpolation
    (:class:`labkit.sim.bench.controller.ArmController` over the bus's I/O), handing each
    move's joint targets to the simulator's driver as one segment
    (:meth:`labkit.bus.lockstep.BusIO.play`), which wakes it at the segment's end or where
    tracking is lost.
``coordinator``
    Powers the others up in order as each announces itself (simulator, mobile platform, arm),
    runs the pick (:class:`labkit.sim.bench.coordinator.Coordinator`, with the vision system; its
    arm is an :class:`ArmProxy`), moves the arm only while the base reports itself braked and
    stowed, and powers everything down. It supervises the arm and the mobile platform; when it
    dies itself, its successor takes the pick over (``coordinator_main(resume=True)``).

:func:`run_pick` is the launcher (like ``ros2 launch``): it starts the four, waits for the
scored trial and for every process to end, and kills whatever is left (children also die with
the launcher: ``PR_SET_PDEATHSIG``). It supervises them as well: a process that dies is
restarted (``respawn``), and a process that hangs, alive and holding its liveliness token while
its main loop is stuck, is seen by a :class:`~labkit.bus.watchdog.Watchdog` (as systemd's
``WatchdogSec`` sees a service that stops notifying), killed and restarted the same way. The
same seed gives the same trial, bit for bit, as ``labkit pick`` in one process
(:mod:`labkit.bus.lockstep` says why).
"""

from __future__ import annotations

import argparse
import contextlib
import ctypes
import dataclasses
import json
import math
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from labkit.bus import messages as m
from labkit.bus.lockstep import DRIVERS, BusIO, LockstepServer, error_reply
from labkit.bus.node import Node, free_ports
from labkit.bus.watchdog import HANG_TIMEOUT_S, Feed, StepLog, Watchdog, main_thread_cpu_s
from labkit.errors import BusError, ConfigurationError, LabkitError

__all__ = [
    "run_pick",
    "launch",
    "RESTARTABLE",
    "world_digest",
    "ArmProxy",
    "pin",
    "warm_up",
    "CORE_SLOT",
    "LAUNCH_TIMEOUT_S",
    "STEP_TIMEOUT_S",
]

#: Which of the usable cores each process is bound to, where there are at least four
#: (:func:`pin`).
CORE_SLOT = {"sim": 0, "arm": 1, "mobile": 2, "coordinator": 3}
#: Seconds any process waits for one message before it gives up (a peer died or hangs).
STEP_TIMEOUT_S = 60.0
#: Seconds the launcher waits for the whole trial (the set-up phase included).
LAUNCH_TIMEOUT_S = 300.0
#: Seconds the launcher gives the processes to power down after the trial (each says so with
#: its last :class:`~labkit.bus.messages.ProcessState`, ``on=False``).
EXIT_TIMEOUT_S = 20.0
#: Seconds a process that has powered down may take to close its session and exit, before the
#: launcher kills it (its work is done; zenoh's teardown can stall on a loaded machine).
LINGER_S = 5.0
#: The processes that answer the simulator's ticks.
PARTICIPANTS = ("mobile", "arm", "coordinator")
#: The launcher's node name (it only listens for the result).
LAUNCHER = "launcher"
#: The processes the launcher restarts when they die, and how often at most in one run: the
#: paper's three. (The simulator stands for the hardware: its death ends the run.) A restarted
#: coordinator takes the pick over from the readings (``coordinator_main(resume=True)``).
RESTARTABLE = ("arm", "mobile", "coordinator")
MAX_RESTARTS = 1
#: A restarted coordinator numbers its calls from ``restarts * SEQ_BLOCK`` on.
SEQ_BLOCK = 1_000_000
#: How often (s) the launcher looks for a dead or hung process while it waits for the trial.
SUPERVISE_POLL_S = 0.05
_PR_SET_PDEATHSIG = 1


def pin(role: str) -> int | None:
    """Bind this process to a core of its own (as the paper binds each module to its CPU), where
    the machine lets this process use at least one core per process; returns the core, or
    ``None`` where there are fewer (then the processes share the cores the scheduler gives
    them: on 2 cores, pinning them in pairs made a loaded machine's pick 2.3 times slower,
    as a pair cannot spill onto the other core while its own is busy)."""
    cpus = sorted(os.sched_getaffinity(0))
    if len(cpus) < len(CORE_SLOT):
        return None
    cpu = cpus[CORE_SLOT[role]]
    os.sched_setaffinity(0, {cpu})
    return cpu


def _die_with_parent() -> None:
    """Ask Linux to kill this process when the launcher dies (no orphans, however it ends)."""
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)


def _node(role: str, ports: list[int]) -> Node:
    names = [*m.PROCESSES, LAUNCHER]
    i = names.index(role)
    node = Node(role, ports[i], [p for j, p in enumerate(ports) if j != i])
    node.heartbeat = role in m.PROCESSES  # every process's main loop beats; the launcher's not
    return node


def _is(kind, **fields):
    return lambda key, msg: (
        isinstance(msg, kind) and all(getattr(msg, f) == v for f, v in fields.items())
    )


def request_power(node: Node, role: str, on: bool, info, timeout: float) -> dict:
    """The coordinator's side of a power command: tell ``role`` to power up (``on``, with
    ``info``) or down, and return the ``info`` of its answer."""
    seq = node.next_seq()
    node.put(m.key_power(role), m.Power(role, on, seq, info or {}))
    _, st = node.receive(_is(m.ProcessState, process=role, seq=seq), timeout=timeout)
    return st.info


def _answer_power(node: Node, role: str, timeout: float, on: bool, info=None) -> m.Power:
    _, pw = node.receive(_is(m.Power, target=role, on=on), timeout=timeout)
    node.put(m.key_state(role), m.ProcessState(role, on, pw.seq, info or {}))
    return pw


def power_down_sim(node: Node, server: LockstepServer, timeout: float) -> None:
    """The simulator's answer to the power-down, after the result: to the one its clock's loop
    took already (:attr:`LockstepServer.power_down`), else to the one it waits for."""
    pw = server.power_down
    if pw is None:
        _answer_power(node, "sim", timeout, False)
    else:
        node.put(m.key_state("sim"), m.ProcessState("sim", False, pw.seq))


# -- the simulator --------------------------------------------------------------------------------
def world_digest(world) -> str:
    """SHA-256 of the bench's physical state: the arm's and fingers' readings and every item's
    pose, as raw float64 bytes. Two runs with the same digest ended in the same state, bit for
    bit (the JSON's times and scores are much coarser: they count ticks)."""
    import hashlib

    h = hashlib.sha256()
    h.update(np.asarray(world.joint_readings(), dtype=np.float64).tobytes())
    h.update(np.asarray(world.finger_readings(), dtype=np.float64).tobytes())
    for it in world.items:
        h.update(np.asarray(world.sim.body_pose(it.body), dtype=np.float64).tobytes())
    return h.hexdigest()


class _RemoteCoordinator:
    """What :meth:`BenchRig.run_trial` calls the coordinator: here, the lockstep clock serving
    the coordinator process until it reports the pick."""

    def __init__(self, server: LockstepServer):
        self.server = server
        self.events: list = []

    def run(self):
        done = self.server.run()
        self.events = done.events
        return done.report


def sim_main(ports, seed: int, calibration_poses: int, timeout: float, record=None) -> None:
    """The simulator. ``record``: write the recording (``.npz``) of the pick there, as
    ``labkit pick --record`` does in one process (the simulator owns the world, so its
    :class:`labkit.sim.record.Recorder` sees each step as the one-process run's does)."""
    from labkit.sim.bench.rig import BenchRig
    from labkit.sim.record import Recorder

    node = _node("sim", ports)
    try:
        node.subscribe(m.key_power("sim"))
        with BenchRig(calibration_poses=calibration_poses) as rig:
            server = LockstepServer(
                node, rig.io, PARTICIPANTS, timeout, info={"dt": rig.io.dt, "vision": rig.vision}
            )
            steps = StepLog.attach(server)  # a benchmark's measurement only
            node.watch_alive(None if steps is None else steps.token)
            node.announce()
            _answer_power(node, "sim", timeout, True, {"dt": rig.io.dt, "vision": rig.vision})
            node.receive(_is(m.Call, op="start"), timeout=timeout)
            node.wait_alive(PARTICIPANTS, timeout=timeout)  # their subscriptions have arrived
            remote = _RemoteCoordinator(server)
            rec = None if record is None else Recorder()
            res = rig.run_trial(seed, recorder=rec, coordinator=lambda io, vision, layout: remote)
            if rec is not None:
                rec.save(record, res)
            if steps is not None:
                steps.save()
            s = rig.setup_result
            setup = {
                "markers_seen": s.markers_seen,
                "calibration_poses": s.calibration_poses,
                "reprojection_rms_px": s.reprojection_rms_px,
            }
            node.wait_subscribers(m.KEY_RESULT, timeout=timeout)
            digest = world_digest(rig.world)
            node.put(m.KEY_RESULT, m.TrialDone(res.to_json(), setup, digest, remote.events))
            power_down_sim(node, server, timeout)
    finally:
        node.close()


# -- the mobile platform --------------------------------------------------------------------------
def mobile_main(
    ports, timeout: float, die_at: float | None = None, hang_at: float | None = None
) -> None:
    from labkit.bus.lockstep import hang_forever

    node = _node("mobile", ports)
    faults = [t for t in (die_at, hang_at) if t is not None]
    until_t = min(faults) if faults else None
    last = [-1]

    def status() -> None:
        node.put(m.KEY_BASE_STATUS, m.BaseStatus(last[0], True, True, 0.0, m.EVENT))

    def answer(k: int) -> None:
        # the base is bolted down: braked, stowed and still until further notice, and nothing to
        # do until an event (a death, a power command) or an injected fault's time wakes it
        last[0] = k
        status()
        node.put(
            m.key_ack("mobile"), m.TickAck("mobile", k, m.IDLE, until=m.EVENT, until_t=until_t)
        )

    try:
        node.subscribe(m.key_power("mobile"))
        node.subscribe(m.key_ticks_for("mobile"))  # the ticks that wake it
        # the status stands until it changes, so a coordinator that comes up (restarted) is
        # told it again (a publication has no history for a late subscriber)
        node.watch_alive(
            lambda name, up: up and name == "coordinator" and last[0] >= 0 and status()
        )
        node.announce()
        # the bench's base is bolted down: the brake holds and the base stays in its parking pose
        pw = _answer_power(node, "mobile", timeout, True, {"brake": True, "stowed": True})
        if "tick" in pw.info:  # restarted mid-run: answer the tick the clock stands at
            answer(pw.info["tick"]["k"])
        while True:
            _, msg = node.receive(
                lambda key, msg: isinstance(msg, m.Tick) or _is(m.Power, on=False)(key, msg),
                timeout=timeout,
            )
            if isinstance(msg, m.Power):
                node.put(m.key_state("mobile"), m.ProcessState("mobile", False, msg.seq))
                return
            if "mobile" not in msg.wake or msg.k <= last[0]:
                continue  # a tick its answer stands for
            if die_at is not None and msg.t >= die_at:  # the injected faults
                os.kill(os.getpid(), signal.SIGKILL)
            if hang_at is not None and msg.t >= hang_at:
                hang_forever()
            answer(msg.k)
    finally:
        node.close()


# -- the arm platform -----------------------------------------------------------------------------
#: The arm's operations on the bus (:class:`ArmProxy` calls them) and their arguments.
#: An operation ending in :data:`TIMED` answers ``{"q": ..., "move_time": ...}``: the joints of
#: the operation without it and the move time from ``q_ref`` to (the first of) them.
TIMED = "_timed"
ARM_OPS = {
    "joints_for": ("T_07", "q_ref"),
    "joints_along": ("poses", "q_ref"),
    "move_time": ("q", "q_ref"),
    "move_joints": ("q_goal",),
    "move_line": ("T_07",),
    "move_to_pose": ("T_07",),
    "tool_pose": (),
    # the same joints, with the move time from q_ref to them (ArmProxy.move_time's next call)
    "joints_for_timed": ("T_07", "q_ref"),
    "joints_along_timed": ("poses", "q_ref"),
}


def _arm_serve(ctrl, call: m.Call):
    if call.op not in ARM_OPS or set(call.args) != set(ARM_OPS[call.op]):
        raise BusError(f"the arm has no operation {call.op}({', '.join(sorted(call.args))})")
    if call.op.endswith(TIMED):
        # a search's joints, and the move time to them that the search asks for next (the
        # coordinator's candidate loops call move_time on each answer): one round trip for two
        q_ref = call.args["q_ref"]
        value = getattr(ctrl, call.op.removesuffix(TIMED))(**call.args)
        first = value if call.op == "joints_for_timed" else value[0]
        return {"q": value, "move_time": None if q_ref is None else ctrl.move_time(first, q_ref)}
    return getattr(ctrl, call.op)(**call.args)


def warm_up(ctrl) -> None:
    """Run each of the arm's planners once, on a move from the bench's home pose, before the
    clock starts (a driver's initialisation at power-up): a new process loads its compiled
    kinematics kernels and first-call caches here (about a second on the kit's machine, which
    the one-process run pays in its set-up phase), not in the pick's first call. Pure
    computations on the controller's own model: nothing is read or commanded, so the run's
    result cannot change."""
    from labkit.sim.bench.layout import DEFAULT_LAYOUT

    q = np.asarray(DEFAULT_LAYOUT.home, dtype=np.float64)
    T_07 = ctrl.arm.fk_tool(q)
    T_down = T_07.copy()
    T_down[2, 3] -= 0.02
    for plan in (
        lambda: ctrl.joints_for(T_down, q),
        lambda: ctrl.joints_along([T_07, T_down], q),
        lambda: ctrl.plan_joints(ctrl.joints_for(T_down, q), q),
        lambda: ctrl.plan_line(T_down, q),
    ):
        with contextlib.suppress(LabkitError):  # an infeasible warm-up move warms up all the same
            plan()


def arm_main(
    ports, timeout: float, die_at: float | None = None, hang_at: float | None = None
) -> None:
    from labkit.sim.bench.controller import ArmController

    node = _node("arm", ports)
    try:
        node.subscribe(m.key_power("arm"))
        node.subscribe(m.key_call("arm"))
        io = BusIO(node, None, timeout, calls_sim=False)  # the coordinator grips and captures
        io.die_at, io.hang_at = die_at, hang_at
        node.announce()
        _, pw = node.receive(_is(m.Power, target="arm", on=True), timeout=timeout)
        io.dt = float(pw.info["dt"])
        ctrl = ArmController(io)
        warm_up(ctrl)
        if "tick" in pw.info:  # restarted mid-run: the state is rebuilt from that tick's readings
            io.tick = m.Tick(**pw.info["tick"])
        node.put(m.key_state("arm"), m.ProcessState("arm", True, pw.seq))
        if io.tick is not None:
            io.ack(m.IDLE, until=m.EVENT)
        while True:
            # idle until an event: a call, a power command, or a tick that wakes it
            _, msg = node.receive(
                lambda key, msg: (
                    isinstance(msg, (m.Tick, m.Call)) or _is(m.Power, on=False)(key, msg)
                ),
                timeout=timeout,
            )
            if isinstance(msg, m.Power):
                node.put(m.key_state("arm"), m.ProcessState("arm", False, msg.seq))
                return
            io.see(msg)  # a tick, or the tick a call was made at
            if isinstance(msg, m.Tick):
                if io._wakes_me(msg):
                    io.set_tick(msg)
                    io.ack(m.IDLE, until=m.EVENT)
                continue
            io.reach_tick(msg.k)
            io.serving = msg.seq
            try:
                value = _arm_serve(ctrl, msg)
                reply = m.Reply(msg.seq, io.tick.k, value)  # the tick where it ended
            except Exception as exc:  # noqa: BLE001 - carried back to the coordinator
                reply = error_reply(msg.seq, io.tick.k, exc)
            if io.tick.k != msg.k:  # a move: it ended at a tick that woke the arm alone
                reply = dataclasses.replace(reply, tick=io.tick)
            io.serving = -1
            node.put(m.key_reply("arm"), reply)
            io.idle()  # (after a call that took no time, its idle answer stands still)
    finally:
        node.close()


# -- the coordinator ------------------------------------------------------------------------------
class ArmProxy:
    """The arm process, as the coordinator sees it (:class:`labkit.sim.bench.coordinator.
    ArmInterface`): each method is a call over the bus. Moves are refused unless the mobile
    platform's latest status says the base is braked, stowed and still (the arm never moves
    while the base does).

    Parameters
    ----------
    io : labkit.bus.lockstep.BusIO
    base : _BaseWatch
        The mobile platform's status, as it arrives.
    """

    def __init__(self, io: BusIO, base):
        self.io, self.base = io, base
        #: The move time the arm sent with the last joints it found (``*_timed``), by the
        #: ``(q, q_ref)`` it is for: :meth:`move_time` of those answers here, with no call.
        self._timed: dict = {}

    def _call(self, op: str, **args):
        return self.io.call("arm", op, **args)

    @staticmethod
    def _arr(x):
        return None if x is None else np.asarray(x, dtype=np.float64)

    @staticmethod
    def _pair(q, q_ref) -> tuple:
        return tuple((a.shape, a.tobytes()) for a in (q, q_ref))

    def _timed_call(self, op: str, first, **args):
        """Call ``op`` + :data:`TIMED` and keep the move time it sends; returns the joints."""
        self._timed.clear()
        out = self._call(op + TIMED, **args)
        if out["move_time"] is not None:
            q = self._arr(first(out["q"]))
            self._timed[self._pair(q, args["q_ref"])] = out["move_time"]
        return out["q"]

    def joints_for(self, T_07, q_ref=None) -> np.ndarray:
        return self._timed_call(
            "joints_for", lambda q: q, T_07=self._arr(T_07), q_ref=self._arr(q_ref)
        )

    def joints_along(self, poses, q_ref=None, prefer=None) -> list:
        if prefer is not None:
            raise ConfigurationError(
                "a preference function cannot travel on the bus: run the closed loop in one "
                "process (labkit pick without --processes)"
            )
        return self._timed_call(
            "joints_along",
            lambda qs: qs[0],
            poses=[self._arr(T) for T in poses],
            q_ref=self._arr(q_ref),
        )

    def move_time(self, q, q_ref):
        """The arm's move time from ``q_ref`` to ``q``: the one it sent with the joints ``q``
        (the same computation in the arm process, so the same float), else a call."""
        q, q_ref = self._arr(q), self._arr(q_ref)
        if q_ref is not None and self._pair(q, q_ref) in self._timed:
            return self._timed[self._pair(q, q_ref)]
        return self._call("move_time", q=q, q_ref=q_ref)

    def tool_pose(self) -> np.ndarray:
        return self._call("tool_pose")

    def move_joints(self, q_goal):
        self.base.require_parked(self.io.tick.k)
        return self._call("move_joints", q_goal=self._arr(q_goal))

    def move_line(self, T_07):
        self.base.require_parked(self.io.tick.k)
        return self._call("move_line", T_07=self._arr(T_07))

    def move_to_pose(self, T_07):
        self.base.require_parked(self.io.tick.k)
        return self._call("move_to_pose", T_07=self._arr(T_07))


class _BaseWatch:
    """The mobile platform's latest :class:`~labkit.bus.messages.BaseStatus` (kept by a
    subscription callback, so thousands of them never queue in the inbox)."""

    def __init__(self, node: Node, timeout: float):
        self.timeout = timeout
        self.latest: m.BaseStatus | None = None
        self._cond = threading.Condition()
        node.subscribe(m.KEY_BASE_STATUS, self._on)

    def _on(self, key, msg) -> None:
        if isinstance(msg, m.BaseStatus):
            with self._cond:
                if self.latest is None or msg.k > self.latest.k:
                    self.latest = msg
                self._cond.notify_all()

    def require_parked(self, k: int) -> None:
        """Block until a status that holds for tick ``k - 1`` or later has arrived; raise
        :class:`~labkit.errors.BusError` unless it says braked, stowed and still."""
        with self._cond:
            ok = self._cond.wait_for(
                lambda: self.latest is not None and max(self.latest.k, self.latest.until) >= k - 1,
                self.timeout,
            )
            st = self.latest
        if not ok:
            raise BusError(f"no status from the mobile platform for tick {k - 1}")
        if not (st.brake and st.stowed and st.speed == 0.0):
            raise BusError(f"the base is not parked at tick {st.k} ({st}): the arm may not move")


class _EventLog(list):
    """The supervision's events, each also appended to ``path`` as a JSON line as it happens, so
    a coordinator's successor takes over the events of its predecessor (the paper's processes
    share "system files", too)."""

    def __init__(self, path=None):
        super().__init__()
        self.path = None if path is None else Path(path)
        if self.path is not None and self.path.exists():
            for line in self.path.read_text(encoding="utf-8", errors="replace").splitlines():
                with contextlib.suppress(json.JSONDecodeError):  # a line cut short by a kill
                    self.append(json.loads(line))

    def add(self, **event) -> None:
        self.append(event)
        if self.path is not None:
            with open(self.path, "a", encoding="utf-8") as f:
                f.write(json.dumps(event) + "\n")


def _standing_clock(io: BusIO, timeout: float) -> dict:
    """The simulator's ``info`` (its control period, the vision's set-up, the tick the clock
    stands at and that tick's answers), once every process but the coordinator has answered
    that tick."""
    others = set(PARTICIPANTS) - {"coordinator"}
    deadline = time.monotonic() + timeout
    while True:
        info = io.call("sim", "info", ack=False)
        if others <= set(info["acks"]):
            return info
        if time.monotonic() > deadline:
            missing = ", ".join(sorted(others - set(info["acks"])))
            raise BusError(f"{missing} did not answer tick {info['tick']['k']} within {timeout} s")
        time.sleep(SUPERVISE_POLL_S)


def coordinator_main(
    ports,
    timeout: float,
    die_at: float | None = None,
    resume: bool = False,
    seq_base: int = 0,
    events_path=None,
    hang_at: float | None = None,
) -> None:
    """The coordinator. ``resume``: take over from a predecessor that died (the launcher
    restarted this one): the others are powered up already and the clock stands at the tick it
    did not answer; finish the move it had asked for, then take the pick over from the
    readings and what the gripper was told (the simulator's ``info``, ``grips``:
    :meth:`labkit.sim.bench.coordinator.Coordinator._resume`). ``seq_base``: this
    process's call numbers start above it (its predecessor's calls may still be answered)."""
    from labkit.sim.bench.coordinator import Coordinator
    from labkit.sim.bench.layout import DEFAULT_LAYOUT

    node = _node("coordinator", ports)
    node.skip_seq(seq_base)
    try:
        node.subscribe(f"{m.ROOT}/*/state")
        node.subscribe(m.key_reply("arm"))
        base = _BaseWatch(node, timeout)
        io = BusIO(node, None, timeout)
        io.die_at, io.hang_at = die_at, hang_at
        node.watch_alive(notify=True)
        node.announce()
        node.wait_alive(("sim", "mobile", "arm"), timeout=timeout)
        events = _EventLog(events_path)

        def power(role: str, on: bool, info=None) -> dict:
            return request_power(node, role, on, info, timeout)

        def supervise(role: str, now: dict) -> None:
            """A process died: the clock stands (it cannot tick without that process's
            answer), so the world holds still, the arm on its last targets and the base on its
            brake; wait for the launcher to restart it, power it up at the tick the clock stands
            at (it rebuilds its state from that tick's readings), and go on."""
            if role not in RESTARTABLE:
                raise BusError(
                    f"the {role} process died: it stands for the hardware, so the run ends"
                )
            events.add(process=role, event="died", k=now["k"], t=now["t"])
            node.wait_alive([role], timeout=timeout)
            info = {"tick": now, **({"dt": io.dt} if role == "arm" else {})}
            power(role, True, info)
            events.add(process=role, event="restarted", k=now["k"], t=now["t"])

        io.supervisor = supervise
        io.on_replay = lambda process, op, seq: events.add(
            process=process, event="replayed", op=op, seq=seq
        )

        if resume:
            info = _standing_clock(io, timeout)
            io.dt, vision = float(info["dt"]), info["vision"]
            grips = info["grips"]  # what the gripper was told: the phase, with the readings
            io.tick = m.Tick(**info["tick"])
            now = {"k": io.tick.k, "t": io.tick.t}
            events.add(process="coordinator", event="died", **now)
            events.add(process="coordinator", event="restarted", **now)
            action, seq = info["acks"]["arm"]
            if action in DRIVERS and seq >= 0:  # the arm is in a move its predecessor asked for
                with contextlib.suppress(LabkitError):  # how it ended, the readings will say
                    io.await_reply("arm", seq)
        else:
            grips = None
            # power up in order: the drivers, then the base (its brake holds), then the arm
            sim_info = power("sim", True)
            mobile_info = power("mobile", True)
            if not (mobile_info.get("brake") and mobile_info.get("stowed")):
                raise BusError(f"the mobile platform came up unparked ({mobile_info})")
            power("arm", True, {"dt": sim_info["dt"]})
            io.dt, vision = float(sim_info["dt"]), sim_info["vision"]
            node.put(m.key_call("sim"), m.Call("start", node.next_seq(), -1))
            io.next_tick()
        coordinator = Coordinator(
            io, vision, DEFAULT_LAYOUT, controller=ArmProxy(io, base), resumed=resume, grips=grips
        )
        report = coordinator.run()
        node.put(m.KEY_PICK_DONE, m.PickDone(report, list(events)))
        node.notify_deaths = False  # from here on the processes end because they are told to
        # power down in the reverse order: the arm, the base, the drivers (after scoring)
        for role in ("arm", "mobile", "sim"):
            power(role, False)
        node.put(m.key_state("coordinator"), m.ProcessState("coordinator", False, -1))
    finally:
        node.close()


# -- the launcher ---------------------------------------------------------------------------------
def _tail(path: Path, n: int = 6) -> str:
    try:
        lines = path.read_text(errors="replace").strip().splitlines()
    except OSError:
        return ""
    return " | ".join(lines[-n:])


def _faults(kill, hang) -> dict[str, tuple[str, float]]:
    """``{process: (kind, simulated s)}`` from ``run_pick``'s ``kill`` and ``hang``."""
    faults: dict[str, tuple[str, float]] = {}
    for kind, spec in (("die", kill), ("hang", hang)):
        for role, t in spec:
            if role not in RESTARTABLE:
                raise ConfigurationError(
                    f"cannot {'kill' if kind == 'die' else 'hang'} the {role} process: only "
                    f"{', '.join(RESTARTABLE[:-1])} and {RESTARTABLE[-1]} are restarted"
                )
            if role in faults:
                raise ConfigurationError(
                    f"the {role} process is given one fault per run at most (--kill or --hang, "
                    "once)"
                )
            faults[role] = (kind, float(t))
    return faults


def _hung_events(events: list, hung: dict) -> list:
    """The coordinator's events with each death the watchdog caused told as what it was: the
    coordinator saw the token go; the process had hung (and was killed for it)."""
    out, told = [], set()
    for e in events:
        role = e.get("process")
        if e.get("event") == "died" and role in hung and role not in told:
            told.add(role)
            e = {**e, "event": "hung", "no_progress_s": round(hung[role], 3)}
        out.append(e)
    return out


def run_pick(
    seed: int,
    calibration_poses: int = 16,
    kill=(),
    trace=None,
    port: int | None = None,
    timeout: float = LAUNCH_TIMEOUT_S,
    step_timeout: float = STEP_TIMEOUT_S,
    hang=(),
    hang_timeout: float = HANG_TIMEOUT_S,
    record=None,
) -> tuple[dict, dict]:
    """Run one bench pick as four processes; returns the trial
    (:meth:`labkit.sim.task.TrialResult.to_json`) and what the bus adds: the set-up's summary,
    the final :func:`world_digest`, ``process_restarts``, the supervision's ``events`` and the
    ``watchdog``'s figures (its timeout, and the longest wait it saw with no progress, by
    process).

    Parameters
    ----------
    seed, calibration_poses : int
        As for ``labkit pick``.
    kill : sequence of (str, float)
        Faults to inject: each process named (one of :data:`RESTARTABLE`) kills itself at the
        first tick at or after that simulated time; the launcher restarts it (as
        ``ros2 launch``'s ``respawn`` does) and the coordinator brings it back into the run.
    trace : path, optional
        Record every message with its tick (JSON lines, :class:`labkit.bus.trace.TraceWriter`).
    port : int, optional
        The first of five consecutive TCP ports on 127.0.0.1 for the sim, mobile, arm,
        coordinator and launcher (so ``labkit bus echo --port PORT`` can listen in); default:
        ports the OS finds free.
    timeout, step_timeout : float
        Seconds for the whole trial, and for any one message.
    hang : sequence of (str, float)
        Faults to inject: each process named (one of :data:`RESTARTABLE`; not one of ``kill``)
        stops its main loop for good at the first tick at or after that simulated time,
        keeping its token and session; the :class:`~labkit.bus.watchdog.Watchdog` sees it,
        the launcher kills its process group (SIGKILL) and it is restarted as a dead one is
        (the events say ``hung``, then ``restarted``).
    hang_timeout : float
        Seconds a watched process may show no progress while the clock waits for it
        (:data:`~labkit.bus.watchdog.HANG_TIMEOUT_S`); finite, > 0 and at most half
        ``step_timeout`` (the others' patience: the hung process must be back before they give
        up).
    record : path, optional
        Write the pick's recording (``.npz``, ``labkit view --replay``) there: the simulator
        process writes it (:func:`sim_main`), the same as the one-process run's.

    Raises :class:`ChildProcessError` (with the end of the failed process's log) if a process
    fails for good or the trial does not end within ``timeout`` seconds, and
    :class:`~labkit.errors.ConfigurationError` for a fault or a timeout that cannot be. No
    process outlives the call.
    """
    faults = _faults(kill, hang)

    def role_args(role: str, restarted: int, logs: str) -> list[str]:
        if role == "sim":
            args = ["--seed", str(seed), "--calibration-poses", str(calibration_poses)]
            return args + ([] if record is None else ["--record", str(Path(record).resolve())])
        if role == "coordinator":
            args = ["--events", str(Path(logs) / "events.jsonl")]
            if restarted:
                args += ["--resume", "--seq-base", str(restarted * SEQ_BLOCK)]
            return args
        return []

    done, bus = launch(
        "labkit.bus.pick", role_args, faults, trace=trace, port=port, timeout=timeout,
        step_timeout=step_timeout, hang_timeout=hang_timeout,
    )  # fmt: skip
    return done.result, {**done.setup, "world_digest": done.world_digest, **bus}


def launch(
    module: str,
    role_args,
    faults: dict,
    *,
    restartable=RESTARTABLE,
    trace=None,
    port: int | None = None,
    timeout: float = LAUNCH_TIMEOUT_S,
    step_timeout: float = STEP_TIMEOUT_S,
    hang_timeout: float = HANG_TIMEOUT_S,
    what: str = "the pick",
    exit_timeout: float = EXIT_TIMEOUT_S,
) -> tuple[m.TrialDone, dict]:
    """The launcher that :func:`run_pick` and :func:`labkit.bus.row.run_row_processes` share
    (like ``ros2 launch``): it starts the four processes as ``python -m MODULE ROLE --ports ...
    --timeout S`` plus ``role_args(role, restarts, logs_dir)``, supervises them (a process of
    ``restartable`` that dies or hangs is restarted, at most :data:`MAX_RESTARTS` times; any
    other death ends the run), waits for the simulator's :class:`~labkit.bus.messages.TrialDone`
    and the power-down, and kills whatever is left. ``faults`` is :func:`_faults`' answer; the
    other parameters are :func:`run_pick`'s, ``what`` names the run in errors, and
    ``exit_timeout`` is the seconds the power-down may take. Returns the
    :class:`~labkit.bus.messages.TrialDone` and ``process_restarts``, ``events`` and
    ``watchdog``."""
    restartable = tuple(restartable)
    hang_timeout = float(hang_timeout)
    if not (math.isfinite(hang_timeout) and 0.0 < hang_timeout <= float(step_timeout) / 2):
        raise ConfigurationError(
            f"the hang timeout must be a number of seconds > 0 and at most half the step "
            f"timeout ({float(step_timeout) / 2:g} s: a hung process is killed and restarted "
            f"before the others give up waiting), got {hang_timeout!r}"
        )
    n = len(m.PROCESSES) + 1
    ports = free_ports(n) if port is None else list(range(int(port), int(port) + n))
    procs: dict[str, subprocess.Popen] = {}
    logs = tempfile.TemporaryDirectory(prefix="labkit-bus-")
    restarts = dict.fromkeys(m.PROCESSES, 0)
    hung: dict[str, float] = {}  # process: seconds without progress when it was killed
    killed_hung: set[str] = set()  # killed by the watchdog and not restarted since
    node = _node(LAUNCHER, ports)
    watchdog = Watchdog(restartable, PARTICIPANTS, hang_timeout)

    def log_of(role: str) -> Path:
        return Path(logs.name) / f"{role}.{restarts[role]}.log"

    def start(role: str, fault: tuple[str, float] | None) -> None:
        args = [sys.executable, "-m", module, role, "--ports", ",".join(map(str, ports))]
        args += ["--timeout", repr(float(step_timeout))]
        args += role_args(role, restarts[role], logs.name)
        if fault is not None:
            args += [f"--{fault[0]}-at", repr(fault[1])]
        with open(log_of(role), "wb") as log:
            procs[role] = subprocess.Popen(
                args,
                stdin=subprocess.DEVNULL,
                stdout=subprocess.DEVNULL,  # the --json document is the launcher's alone
                stderr=log,
                start_new_session=True,  # its own process group, killed as one
            )
        watchdog.started(role, time.monotonic())

    def ended(role: str, code: int) -> str:
        if role in killed_hung:
            return (
                f"the {role} process hung (no progress for {hung[role]:.1f} s while the clock "
                f"waited for it) and was killed, after {restarts[role]} restart(s)"
            )
        return f"the {role} process ended with status {code}: {_tail(log_of(role))}"

    writer = None
    try:
        if trace is not None:
            from labkit.bus.trace import TraceWriter

            writer = TraceWriter(trace)
            node.subscribe_raw(m.KEY_ALL, writer.record)
            node.watch_alive(writer.liveliness)
        node.subscribe(m.KEY_RESULT)
        powered_off: set[str] = set()

        def on_state(key, msg) -> None:
            if isinstance(msg, m.ProcessState) and not msg.on:
                powered_off.add(msg.process)

        node.subscribe(f"{m.ROOT}/*/state", on_state)
        watched = [m.KEY_TICKS, *(m.key_ack(p) for p in PARTICIPANTS)]
        for p in RESTARTABLE:
            watched += [m.key_call(p), m.key_reply(p), m.key_heartbeat(p)]
        feed = Feed(node, watched)
        reported = threading.Event()  # the coordinator has reported the pick: all power down
        node.subscribe_raw(m.KEY_PICK_DONE, lambda key, frame: reported.set())
        for role in m.PROCESSES:
            start(role, faults.get(role))
        deadline = time.monotonic() + timeout
        while True:
            try:
                _, done = node.receive(_is(m.TrialDone), timeout=SUPERVISE_POLL_S)
                break
            except BusError:
                pass
            for key, msg, t in feed.drain():
                watchdog.observe(key, msg, t)
            now = time.monotonic()
            for role in restartable:
                if procs[role].poll() is None:
                    watchdog.busy(role, main_thread_cpu_s(procs[role].pid), now)
            for role, quiet in watchdog.hung(now):
                if reported.is_set() or procs[role].poll() is not None:
                    continue
                hung[role] = quiet  # kill it; it is restarted below, as a process that died
                killed_hung.add(role)
                with contextlib.suppress(ProcessLookupError, PermissionError):
                    os.killpg(procs[role].pid, signal.SIGKILL)
                procs[role].wait()
            for role, p in list(procs.items()):
                code = p.poll()
                if code in (None, 0):
                    continue
                if role in restartable and restarts[role] < MAX_RESTARTS:
                    restarts[role] += 1
                    killed_hung.discard(role)
                    start(role, None)  # respawn; the coordinator powers it up again
                    continue
                raise ChildProcessError(ended(role, code))
            if time.monotonic() > deadline:
                raise ChildProcessError(f"{what} on the bus did not finish within {timeout:g} s")
        # the power-down: each process says it is down (or exits); the first to fail is the cause
        ends = time.monotonic() + exit_timeout
        while True:
            codes = {role: p.poll() for role, p in procs.items()}
            failed = [role for role, code in codes.items() if code not in (None, 0)]
            if failed:
                raise ChildProcessError(ended(failed[0], codes[failed[0]]))
            up = [role for role, code in codes.items() if code is None and role not in powered_off]
            if not up:
                break
            if time.monotonic() > ends:
                raise ChildProcessError(
                    f"the {' and '.join(up)} process did not power down within "
                    f"{exit_timeout:g} s: {_tail(log_of(up[0]))}"
                )
            time.sleep(SUPERVISE_POLL_S)
        ends = time.monotonic() + LINGER_S  # then whatever still closes its session is killed
        for p in procs.values():
            with contextlib.suppress(subprocess.TimeoutExpired):
                p.wait(max(ends - time.monotonic(), 0.0))
        extra = {
            "process_restarts": sum(restarts.values()),
            "events": _hung_events(done.events, hung),
            "watchdog": {
                "hang_timeout_s": hang_timeout,
                "longest_wait_s": {p: round(s, 3) for p, s in watchdog.longest_wait_s.items()},
                "longest_silence_s": {
                    p: round(s, 3) for p, s in watchdog.longest_silence_s.items()
                },
            },
        }
        return done, extra
    finally:
        for p in procs.values():
            if p.poll() is None:
                with contextlib.suppress(ProcessLookupError, PermissionError):
                    os.killpg(p.pid, signal.SIGKILL)
                p.wait()
        node.close()
        if writer is not None:
            writer.close()
        logs.cleanup()


def child_parser(module: str, timeout: float) -> argparse.ArgumentParser:
    """The options every child of :func:`launch` takes: ``python -m MODULE ROLE --ports
    P,P,P,P,P --timeout S``."""
    ap = argparse.ArgumentParser(prog=f"python -m {module}")
    ap.add_argument("role", choices=m.PROCESSES)
    ap.add_argument("--ports", required=True)
    ap.add_argument("--timeout", type=float, default=timeout)
    return ap


def child_start(args) -> list[int]:
    """A child's first steps: die with the launcher, pin to its core; returns the ports."""
    _die_with_parent()
    pin(args.role)
    return [int(p) for p in args.ports.split(",")]


def child_exit(main, module: str) -> None:
    """Run a child's ``main`` and end the process with its status (a labkit error as one line
    on stderr and status 1)."""
    try:
        code = main()
    except LabkitError as exc:
        print(f"{module}: {exc}", file=sys.stderr)
        code = 1
    # the session is closed: end here, skipping the interpreter's teardown, where the zenoh
    # binding's threads can deadlock (eclipse-zenoh/zenoh-python#434)
    sys.stderr.flush()
    os._exit(code)


def main(argv=None) -> int:
    """A child's entry point: ``python -m labkit.bus.pick ROLE --ports P,P,P,P,P ...``."""
    ap = child_parser("labkit.bus.pick", STEP_TIMEOUT_S)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--calibration-poses", type=int, default=16)
    ap.add_argument("--die-at", type=float, default=None)
    ap.add_argument("--resume", action="store_true")
    ap.add_argument("--seq-base", type=int, default=0)
    ap.add_argument("--events", default=None)
    ap.add_argument("--hang-at", type=float, default=None)
    ap.add_argument("--record", default=None)
    args = ap.parse_args(argv)
    ports = child_start(args)
    if args.role == "sim":
        sim_main(ports, args.seed, args.calibration_poses, args.timeout, args.record)
    elif args.role == "mobile":
        mobile_main(ports, args.timeout, args.die_at, args.hang_at)
    elif args.role == "arm":
        arm_main(ports, args.timeout, args.die_at, args.hang_at)
    else:
        coordinator_main(
            ports, args.timeout, args.die_at, args.resume, args.seq_base, args.events, args.hang_at
        )
    return 0


if __name__ == "__main__":
    child_exit(main, "labkit.bus.pick")
