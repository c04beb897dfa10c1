"""The lockstep simulated clock: the simulator steps only when every process has answered.

The simulator (:class:`LockstepServer`) publishes :class:`~labkit.bus.messages.Tick` ``k`` (the
time and the sensors' readings) and waits. Every other process answers it with a
:class:`~labkit.bus.messages.TickAck`: ``idle`` (nothing to add), ``wait`` (blocked on a call to
another process), or, for exactly one of them, the one whose code is running the robot now,
``hold`` (a wait: step holding the targets), ``command`` (the arm's joint targets) or ``play``
(a whole segment of them). Only then does the simulator apply the command, step the physics
once and go on to tick ``k + 1``. Calls that take no time (the camera, the gripper's target,
the arm's planning) are served within a tick. So the processes see the same readings, at the
same simulated times, in the same order as the one-process run does, and the trial comes out
the same bit for bit, however slow or loaded the machine is: time is the simulator's, not the
wall clock's.

A round trip through zenoh costs several times a tick of the physics, so most ticks need none
(schema 3): an answer may *stand* for many ticks (``until``, ``until_t``,
:func:`~labkit.bus.messages.covers`), as an idle process ("until an event"), a hold ("for 0.3
s") or a move does. A move is one ``play`` answer carrying its targets, one row a tick, with
its path or goal tolerance, as real arm drivers take a whole trajectory (ros2_control's
``joint_trajectory_controller``); the simulator's driver plays it, checks the tracking after
each step with the in-process controller's own code
(:class:`labkit.sim.bench.controller.Playback`: the same formula on the same floats, so it
stops at the same tick) and wakes the arm at the tick after the segment stops, saying how it
went (:attr:`~labkit.bus.messages.Tick.played`); the arm then does what the one-process
controller does at that tick. The simulator steps every tick all answers stand for on its own,
publishes the ticks it must wait at (``wake`` names who must answer) and one in
:data:`SUMMARY_TICKS` while it runs free (for the trace, ``labkit bus echo`` and the watchdog).
A tick goes on a key that names whom it wakes (:func:`~labkit.bus.messages.key_tick`, schema
5), so no other process's thread is woken by it; a call carries the caller's tick and a reply
made at a later tick the callee's (:attr:`~labkit.bus.messages.Call.tick`), so a process that
serves a call reads the readings it was made at without having been sent that tick.
A process that answers every tick (``until`` left out) is woken every tick, as before.

Supervision while the clock runs free: the simulator checks the participants' liveliness
tokens before every step and drops the answer of a process whose token has gone (so the clock
stands at the first tick it would step after that), as it does when a caller reports a death
(the ``tick`` call's ``dead``); an injected fault bounds its process's answers by its time
(``until_t``), so the process takes its fault's tick, as in a run that answers every tick.

:class:`BusIO` is the rig's I/O (:class:`labkit.sim.bench.world.RigIO`) as a process other than
the simulator sees it: the readings of the last tick, ``command``, ``wait`` and ``play`` that
answer ticks, and ``grip`` and ``capture`` as calls to the simulator.
"""

from __future__ import annotations

import dataclasses
import os
import signal
import threading

import numpy as np

from labkit import errors
from labkit.bus import messages as m
from labkit.bus.node import ProcessDied
from labkit.errors import BusError

__all__ = [
    "LockstepServer",
    "BusIO",
    "remote_error",
    "error_reply",
    "hang_forever",
    "DRIVERS",
    "SUMMARY_TICKS",
]

#: The actions that make the simulator step.
DRIVERS = (m.HOLD, m.COMMAND, m.PLAY)
#: While the simulator steps on its own (every answer stands), it publishes one tick in this
#: many (0.1 s at 240 Hz), with nobody to wake: for the trace, ``labkit bus echo`` and the
#: watchdog's clock.
SUMMARY_TICKS = 24


def hang_forever() -> None:
    """The injected hang (``labkit pick --hang``): this thread, the process's main loop, stops
    for good, as in a deadlock or a driver call that never returns, while the zenoh session's
    threads go on, so the process's liveliness token stays declared. Only a watchdog that
    watches the main loop's progress sees it (:class:`labkit.bus.watchdog.Watchdog`)."""
    never = threading.Event()
    while True:
        never.wait()


def error_reply(seq: int, k: int, exc: BaseException, tick: m.Tick | None = None) -> m.Reply:
    """The :class:`~labkit.bus.messages.Reply` that carries ``exc`` back to the caller (made at
    ``tick``, :attr:`~labkit.bus.messages.Reply.tick`)."""
    extra = {"slowdown": float(exc.slowdown)} if hasattr(exc, "slowdown") else None
    return m.Reply(seq, k, extra, type(exc).__name__, str(exc), tick)


def remote_error(reply: m.Reply) -> BaseException:
    """The exception a failed call raised in the other process, rebuilt here: the same
    :mod:`labkit.errors` type and message (so a report's detail reads the same as in one
    process); anything else (a bug over there) as a :class:`~labkit.errors.BusError`."""
    cls = getattr(errors, reply.error_type or "", None)
    if isinstance(cls, type) and issubclass(cls, errors.LabkitError):
        if cls is errors.TrajectoryTooFastError:
            return cls(reply.error, (reply.value or {}).get("slowdown", 1.0))
        return cls(reply.error)
    return BusError(f"the callee raised {reply.error_type}: {reply.error}")


class LockstepServer:
    """The simulator's side of the clock, over a rig's I/O.

    Every participant's latest answer stands for the ticks it covers
    (:func:`~labkit.bus.messages.covers`); a tick every living participant's answer covers, and
    one of them drives (``hold``, ``command``, ``play``), is stepped at once, with no message
    (the simulator runs free: a ``play`` segment's targets are applied and its tracking checked
    here, :class:`labkit.sim.bench.controller.Playback`). At a tick it cannot step, it
    publishes the :class:`~labkit.bus.messages.Tick`, naming in ``wake`` whoever must answer
    it, and waits for messages; while it runs free it publishes every :data:`SUMMARY_TICKS`-th
    tick with nobody to wake. A participant whose liveliness token has gone (the node watches
    tokens, :meth:`labkit.bus.node.Node.watch_alive`) or that a caller reports dead (the
    ``tick`` call's ``dead``) has its answer dropped, so the clock stands at once, at the
    first tick it steps after the token went, until the process is back and answers.

    Parameters
    ----------
    node : labkit.bus.node.Node
        The simulator's node (subscribed by this object to the acks, its calls and ``done``).
    io : RigIO
        The simulated rig's I/O (the only thing that steps the physics).
    participants : sequence of str
        The processes that must answer every tick.
    timeout : float
        Seconds to wait for any one message before giving up (a process that died).
    """

    def __init__(self, node, io, participants, timeout: float, info=None):
        self.node, self.io = node, io
        self.participants = frozenset(participants)
        self.timeout = float(timeout)
        self.info = dict(info or {})
        self.k = 0
        #: Every participant's standing answer (the latest), by process.
        self.acks: dict[str, m.TickAck] = {}
        #: The ``play`` segment being played (:class:`~labkit.sim.bench.controller.Playback`)
        #: and the answer that sent it.
        self._playing = None
        #: What a stopped segment reports at the tick it stopped (:attr:`Tick.played`).
        self._played: dict | None = None
        self._published = -1
        #: The coordinator's power-down, if this loop took it before the report (:meth:`run`).
        self.power_down: m.Power | None = None
        #: Ticks stepped, and ticks stepped unpublished (the free run's; figures for a trace).
        self.stepped = self.free_ticks = 0
        self._alive_seen = None
        #: The gripper driver's targets as ``[k, t, opening]``, in the order set (the ``info``
        #: call's ``grips``: a coordinator taking over reads what its predecessor commanded).
        self.grips: list[list] = []
        for p in self.participants:
            node.subscribe(m.key_ack(p))
        node.subscribe(m.key_call("sim"))
        node.subscribe(m.KEY_PICK_DONE)

    def tick_message(self, wake=()) -> m.Tick:
        return m.Tick(
            self.k, self.io.time, self.io.joints(), self.io.fingers(), tuple(wake), self._played
        )

    def tick_fields(self) -> dict:
        """The tick the clock stands at, as the fields of its :class:`~labkit.bus.messages.Tick`."""
        return {
            "k": self.k,
            "t": self.io.time,
            "joints": self.io.joints(),
            "fingers": self.io.fingers(),
        }

    def _drop(self, process: str) -> None:
        """``process`` is dead: its answer (and a segment it drives) no longer stands."""
        self.acks.pop(process, None)
        if self._playing is not None and self._playing[1].process == process:
            self._playing = None

    def _standing(self) -> dict[str, m.TickAck]:
        """The answers that stand for the tick the clock is at, by process."""
        t = self.io.time
        return {p: a for p, a in self.acks.items() if m.covers(a, self.k, t)}

    def _serve_call(self, call: m.Call) -> None:
        try:
            if call.op == "grip":
                value = self.io.grip(float(call.args["opening"]))
                self.grips.append([self.k, self.io.time, float(call.args["opening"])])
            elif call.op == "capture":
                value = self.io.capture()
            elif call.op == "tick":
                if call.args.get("dead") in self.participants:
                    self._drop(call.args["dead"])
                value = self.tick_fields()
            elif call.op == "info":
                value = {
                    **self.info,
                    "tick": self.tick_fields(),
                    "acks": {p: [a.action, a.seq] for p, a in sorted(self._standing().items())},
                    "grips": [list(g) for g in self.grips],
                }
            else:
                raise BusError(f"the simulator has no operation {call.op!r}")
            reply = m.Reply(call.seq, self.k, value)
        except Exception as exc:  # noqa: BLE001 - carried back to the caller
            reply = error_reply(call.seq, self.k, exc)
        self.node.put(m.key_reply("sim"), reply)

    def _take(self, ack: m.TickAck) -> None:
        if ack.k != self.k or ack.process not in self.participants:
            return  # an answer to a tick already stepped
        self.acks[ack.process] = ack  # a later answer replaces an earlier one
        if self._playing is not None and self._playing[1].process == ack.process:
            self._playing = None  # a new answer ends its segment
        if ack.action == m.PLAY:
            from labkit.sim.bench.controller import Playback

            self._playing = (Playback(ack.q, ack.qd, ack.path_tol, ack.goal_tol), ack)

    def _driver(self) -> m.TickAck | None:
        """The answer that drives the tick the clock is at, if every participant's answer stands
        for it and one drives; else ``None`` (then the clock waits)."""
        standing = self._standing()
        if len(standing) < len(self.participants):
            return None
        drivers = [a for a in standing.values() if a.action in DRIVERS]
        if len(drivers) > 1:
            who = ", ".join(sorted(a.process for a in drivers))
            raise BusError(f"tick {self.k} driven by {who} at once: a protocol bug")
        return drivers[0] if drivers else None

    def _step(self, driver: m.TickAck) -> None:
        self._played = None
        if driver.action == m.PLAY:
            pb, ack = self._playing
            self.io.command(*pb.target())
            if pb.observe(self.io.joints()):
                # the segment stops: its process is woken at the next tick
                self.acks[ack.process] = dataclasses.replace(ack, until=self.k)
                self._playing = None
                self._played = {
                    "process": ack.process,
                    "seq": ack.seq,
                    "n": pb.n,
                    "worst": pb.worst,
                    "last": pb.last,
                }
        elif driver.action == m.COMMAND:
            self.io.command(driver.q, driver.qd)
        else:
            self.io.wait(self.io.dt)  # one tick, holding the targets
        self.k += 1

    def _check_alive(self) -> None:
        if getattr(self.node, "watching_alive", False):
            changes = getattr(self.node, "alive_changes", None)
            if changes is not None and changes == self._alive_seen:
                return  # no token came or went since the last look
            self._alive_seen = changes
            alive = self.node.alive()
            for p in list(self.acks):
                if p not in alive:
                    self._drop(p)

    def _run_free(self, driver: m.TickAck) -> None:
        """Step with ``driver`` while every answer stands (from the tick the clock is at, where
        :meth:`_driver` found them all standing), as long as no message waits and no token
        goes: the answers' bounds are read once (:func:`~labkit.bus.messages.covers`: every
        answer stands for the next tick while it is at or below its ``until`` and the time is
        below its ``until_t``), not per tick."""
        node, io = self.node, self.io
        last_k = min(max(a.k, a.until) for a in self.acks.values())
        t_end = min((a.until_t for a in self.acks.values() if a.until_t is not None),
                    default=float("inf"))  # fmt: skip
        n = len(self.acks)
        while True:
            if self.k % SUMMARY_TICKS == 0 and self._published < self.k:
                self._publish(())
            self.free_ticks += self._published < self.k
            self.stepped += 1
            self._step(driver)
            if self._played is not None or node.pending():
                return  # a segment stopped (its process is woken), or a message came
            if self.k > last_k or io.time >= t_end:
                return  # an answer no longer stands
            self._check_alive()
            if len(self.acks) != n:
                return  # a process died: its answer was dropped

    def _handle(self, msg):
        if isinstance(msg, m.TickAck):
            self._take(msg)
        elif isinstance(msg, m.Call):
            self._serve_call(msg)
        elif isinstance(msg, m.PickDone):
            return msg
        elif isinstance(msg, m.Power) and not msg.on:
            # the power-down, come ahead of the coordinator's report (the two keys' publishers
            # keep no common order): kept, and answered after the result (power_down)
            self.power_down = msg
        return None

    def run(self):
        """Step and publish ticks until the coordinator's
        :class:`~labkit.bus.messages.PickDone`, and return it."""
        node = self.node
        while True:
            self._check_alive()
            driver = self._driver()
            if driver is not None:  # every answer stands and one drives: step at once
                self._run_free(driver)
                if not node.pending():
                    continue
                _, msg = node.receive(lambda key, msg: True, timeout=self.timeout)
            else:
                if self._published < self.k:
                    wake = sorted(self.participants - set(self._standing()))
                    self._publish(wake)
                _, msg = node.receive(lambda key, msg: True, timeout=self.timeout)
            done = self._handle(msg)
            if done is not None:
                return done

    def _publish(self, wake) -> None:
        self._published = self.k
        self.node.put(m.key_tick(wake), self.tick_message(wake))


class BusIO:
    """The rig's I/O for a process on the bus: what :class:`labkit.sim.bench.world.RigIO` offers
    a controller, over the lockstep clock.

    Parameters
    ----------
    node : labkit.bus.node.Node
        This process's node (subscribed here to the ticks and the simulator's replies).
    dt : float or None
        The control period (s), from the simulator's power-up answer (set :attr:`dt` once it
        is known: the subscriptions are made here, before the process announces itself).
    timeout : float
        Seconds to wait for a tick or a reply.
    calls_sim : bool
        Whether this process calls the simulator (``grip``, ``capture``, :meth:`clock`): only
        then is it subscribed to the simulator's replies (the camera's frames are large, and a
        process that never calls would copy and decode each one for nothing).
    """

    def __init__(self, node, dt: float | None, timeout: float, calls_sim: bool = True):
        self.node = node
        self.dt = None if dt is None else float(dt)
        self.timeout = float(timeout)
        self.tick: m.Tick | None = None
        #: The latest tick seen (this process may stand on an earlier one).
        self.latest: m.Tick | None = None
        #: The last answer this process sent.
        self.standing: m.TickAck | None = None
        #: The call this process is serving (its acks say so), -1 when none.
        self.serving = -1
        #: The calls sent again after their callee died: ``(process, op, seq)``.
        self.replays: list = []
        #: ``on_replay(process, op, seq)``, called as each replay is sent (a log that outlives
        #: this process).
        self.on_replay = None
        #: ``supervisor(process, now)``, called when a watched process dies while this one
        #: waits (:class:`labkit.bus.node.ProcessDied`; ``now`` is the simulator's
        #: :meth:`clock`, the tick it stands at); it returns once the process is back.
        self.supervisor = None
        #: Deaths seen and not yet supervised, ``[ProcessDied, now]`` (``now`` once asked;
        #: :meth:`_receive`).
        self._deaths: list = []
        self._asking_clock = False
        #: Fault injection: this process kills itself at the first tick at or after this
        #: simulated time (s), as a crash would (``labkit pick --kill``).
        self.die_at: float | None = None
        #: Fault injection: this process's main loop stops for good at the first tick at or
        #: after this simulated time (s), keeping its token (``labkit pick --hang``).
        self.hang_at: float | None = None
        node.subscribe(m.key_ticks_for(node.name))  # only the ticks that wake this process
        if calls_sim:
            node.subscribe(m.key_reply("sim"))

    # -- the clock ------------------------------------------------------------------------------
    def set_tick(self, tick: m.Tick) -> None:
        """Take ``tick`` as the current one (and die or hang here if a fault is due)."""
        self.tick = tick
        self._see(tick)
        if self.die_at is not None and tick.t >= self.die_at:
            os.kill(os.getpid(), signal.SIGKILL)
        if self.hang_at is not None and tick.t >= self.hang_at:
            hang_forever()

    def _see(self, tick: m.Tick) -> None:
        if self.latest is None or tick.k >= self.latest.k:
            self.latest = tick

    def see(self, msg) -> None:
        """Take note of the tick ``msg`` is or carries (a call's or a reply's
        :attr:`~labkit.bus.messages.Call.tick`: the ticks that do not wake this process reach
        it only that way)."""
        tick = msg if isinstance(msg, m.Tick) else getattr(msg, "tick", None)
        if tick is not None:
            self._see(tick)

    def _wakes_me(self, msg) -> bool:
        """Whether ``msg`` is a tick this process must answer (it names this process in its
        ``wake``, and it is later than the tick this process stands at)."""
        return (
            isinstance(msg, m.Tick)
            and self.node.name in msg.wake
            and (self.tick is None or msg.k > self.tick.k)
        )

    def _covered(self, now: dict) -> bool:
        """Whether this process has taken the tick ``now`` or its standing answer covers it."""
        if self.tick is not None and self.tick.k >= now["k"]:
            return True
        a = self.standing
        return a is not None and m.covers(a, now["k"], now["t"])

    def clock(self, dead: str | None = None) -> dict:
        """The tick the simulator stands at now (``k``, ``t``, ``joints``, ``fingers``), asked
        without answering any tick: this process's own tick is left where it is. ``dead``: a
        process this one has seen die, whose answer the simulator drops first (so the clock
        stands at the tick returned)."""
        args = {} if dead is None else {"dead": dead}
        return self.call("sim", "tick", ack=False, **args)

    def _receive(self, match):
        """:meth:`Node.receive`, handing a death to the supervisor (then returning
        ``(None, ProcessDied)``); every tick that comes is seen (:attr:`latest`), and returned
        only if ``match`` takes it.

        The token of a process that died and the tick it died at come on different
        connections, so the death can arrive before that tick does. The clock stands at a
        tick every living process must answer (unless its standing answer covers it), this one
        too, and a supervisor that waited for the restart first would leave it unanswered (and
        the process that stopped the clock would look like this one). So a death seen while the
        simulator is a tick ahead of what this process has answered is kept until this process
        has taken that tick (and its caller has answered it, at its next wait), and is
        supervised then.
        """
        while True:
            if self._deaths and not self._asking_clock:
                death = self._deaths[0]
                if death[1] is None:
                    self._asking_clock = True  # a death meanwhile waits its turn
                    try:
                        death[1] = self.clock(death[0].process)
                    finally:
                        self._asking_clock = False
                exc, now = death
                if self._covered(now):
                    self._deaths.pop(0)
                    self.supervisor(exc.process, now)
                    return None, exc
                # else the clock is a tick ahead: take that tick (the caller answers it) first
            if self.latest is not None and match(m.KEY_TICK, self.latest):
                return m.KEY_TICK, self.latest  # seen while the clock was asked
            try:
                key, msg = self.node.receive(
                    lambda key, msg: isinstance(msg, m.Tick) or match(key, msg),
                    timeout=self.timeout,
                )
            except ProcessDied as exc:
                if self.supervisor is None:
                    raise
                self._deaths.append([exc, None])
                continue
            self.see(msg)
            if isinstance(msg, m.Tick) and not match(key, msg):
                continue
            return key, msg

    def next_tick(self) -> m.Tick:
        """Block until the next tick this process must answer arrives (the one after its
        answer stops standing: with an answer for one tick, the next tick)."""
        while True:
            if self._wakes_me(self.latest):  # seen already (while a call was waited on)
                self.set_tick(self.latest)
                return self.tick
            _, msg = self._receive(lambda key, msg: self._wakes_me(msg))
            if isinstance(msg, m.Tick):
                self.set_tick(msg)
                return self.tick

    def reach_tick(self, k: int) -> None:
        """Block until tick ``k`` has been seen and take it (a call made at tick ``k`` starts
        there; the simulator publishes every tick anyone acts at)."""
        while self.tick is None or self.tick.k < k:
            if self.latest is not None and self.latest.k >= k:
                self.set_tick(self.latest)
                return
            self._receive(lambda key, msg: isinstance(msg, m.Tick) and msg.k >= k)

    def ack(
        self,
        action: str,
        seq: int = -1,
        q=None,
        qd=None,
        until: int = -1,
        path_tol: float | None = None,
        goal_tol: float | None = None,
    ) -> None:
        """Answer the current tick (:class:`~labkit.bus.messages.TickAck`); ``until`` makes it
        a standing answer (:data:`~labkit.bus.messages.EVENT`: until woken). A fault due
        (:attr:`die_at`, :attr:`hang_at`) bounds it by time, so this process takes its fault's
        tick."""
        faults = [t for t in (self.die_at, self.hang_at) if t is not None]
        until_t = min(faults) if faults and until > self.tick.k else None
        ack = m.TickAck(
            self.node.name, self.tick.k, action, seq, q, qd, until, until_t, path_tol, goal_tol
        )
        self.standing = ack
        self.node.put(m.key_ack(self.node.name), ack)

    def idle(self) -> None:
        """Answer the current tick ``idle`` until an event, unless this process's standing
        answer is that already and stands for it (after a call that took no time: the
        simulator holds that answer, so a new one would only cost a message)."""
        a = self.standing
        if not (
            a is not None
            and a.action == m.IDLE
            and a.until == m.EVENT
            and a.k <= self.tick.k
            and m.covers(a, self.tick.k, self.tick.t)
        ):
            self.ack(m.IDLE, until=m.EVENT)

    @property
    def time(self) -> float:
        """Simulated seconds, from the last tick."""
        return self.tick.t

    # -- readings -------------------------------------------------------------------------------
    def joints(self) -> np.ndarray:
        return self.tick.joints.copy()

    def fingers(self) -> np.ndarray:
        return self.tick.fingers.copy()

    # -- what takes time ------------------------------------------------------------------------
    def command(self, q, qd=None) -> None:
        """Send the arm's joint targets for this tick and wait for the next one."""
        q = np.asarray(q, dtype=np.float64)
        qd = None if qd is None else np.asarray(qd, dtype=np.float64)
        self.ack(m.COMMAND, self.serving, q, qd)
        self.next_tick()

    def wait(self, seconds: float) -> None:
        """Hold the targets for ``seconds`` of simulated time (whole ticks, as RigIO does): one
        standing ``hold`` for all of them; this process is woken at the tick after."""
        end = self.tick.k + int(round(seconds / self.dt))
        while self.tick.k < end:
            self.ack(m.HOLD, self.serving, until=end - 1)
            self.next_tick()

    def play(self, pb):
        """Play segment ``pb`` (:class:`labkit.sim.bench.controller.Playback`) on the
        simulator's driver: one standing ``play`` answer carries every target and the
        tolerances; the simulator steps, checks the tracking each tick with the same code, and
        wakes this process at the tick after the segment stops; returns ``pb``, its counts
        filled in from the tick's :attr:`~labkit.bus.messages.Tick.played`."""
        if len(pb.q) == 0:
            return pb
        q = np.asarray(pb.q, dtype=np.float64)
        qd = None if pb.qd is None else np.asarray(pb.qd, dtype=np.float64)
        self.ack(m.PLAY, self.serving, q, qd, m.EVENT, pb.path_tol, pb.goal_tol)
        k0 = self.tick.k
        tick = self.next_tick()
        played = tick.played
        if played is None or played["process"] != self.node.name:
            raise BusError(f"the segment sent at tick {k0} was stopped at tick {tick.k} unplayed")
        pb.n, pb.worst, pb.last = played["n"], played["worst"], played["last"]
        return pb

    # -- calls to the simulator (no time passes) ------------------------------------------------
    def call(self, process: str, op: str, ack: bool = True, **args):
        """Call ``op`` on ``process`` at this tick; while it runs, answer each tick with
        ``wait`` (``ack=False``: send no acks, for the supervisor's own calls). Returns its value
        (raises what it raised, :func:`remote_error`).

        If ``process`` dies before it answers, the supervisor restarts it and the same call
        (the same ``seq``) is sent again: every call is idempotent (a move goes to an absolute
        target, planned from the readings of the moment), so a replay cannot do anything twice.
        """
        seq = self.node.next_seq()
        call = m.Call(op, seq, -1 if self.tick is None else self.tick.k, args, self.tick)
        self.node.put(m.key_call(process), call)
        return self.await_reply(process, seq, ack, call)

    def await_reply(self, process: str, seq: int, ack: bool = True, call: m.Call | None = None):
        """Wait for the :class:`~labkit.bus.messages.Reply` to call ``seq`` on ``process``,
        answering each tick with ``wait`` meanwhile (unless ``ack`` is false); ``call`` is sent
        again if ``process`` dies first. Without ``call`` (a call this process took over from
        its predecessor, :func:`labkit.bus.pick.coordinator_main`), that death is a
        :class:`~labkit.errors.BusError`."""
        if ack:
            self._wait(seq)
        want = m.key_reply(process)
        while True:
            if ack and self._wakes_me(self.latest):  # seen already (while a call was waited on)
                key, msg = m.KEY_TICK, self.latest
            else:
                key, msg = self._receive(
                    lambda key, msg: (
                        (isinstance(msg, m.Reply) and key == want and msg.seq == seq)
                        or (ack and self._wakes_me(msg))
                    )
                )
            if isinstance(msg, ProcessDied):
                if msg.process == process:
                    if call is None:
                        raise BusError(
                            f"the {process} process died while serving call {seq}, which its "
                            "caller's predecessor made: it cannot be sent again"
                        )
                    self.replays.append((process, call.op, seq))
                    if self.on_replay is not None:
                        self.on_replay(process, call.op, seq)
                    self.node.put(m.key_call(process), call)  # the replay
                continue
            if isinstance(msg, m.Tick):
                self.set_tick(msg)
                self.ack(m.WAIT, seq, until=m.EVENT)
                continue
            if ack:
                self.reach_tick(msg.k)  # the readings where the callee finished
            if msg.error_type is not None:
                raise remote_error(msg)
            return msg.value

    def _wait(self, seq: int) -> None:
        """Answer the current tick ``wait`` (on call ``seq``) until an event, unless this
        process's standing answer is a ``wait`` until an event at this very tick already (a
        call made after another at the same tick, none of them taking time): the simulator
        holds that one, and a new one would say the same but for the call's number."""
        a = self.standing
        if not (a is not None and a.action == m.WAIT and a.until == m.EVENT and a.k == self.tick.k):
            self.ack(m.WAIT, seq, until=m.EVENT)

    def grip(self, opening: float) -> None:
        """Set the fingers' target opening (m); takes effect at the next step."""
        self.call("sim", "grip", opening=float(opening))

    def capture(self) -> np.ndarray | None:
        """A picture from the fixed camera; ``None`` if the frame was lost."""
        return self.call("sim", "capture")
