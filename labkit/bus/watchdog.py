"""The launcher's watchdog: a process that hangs is seen (systemd's ``WatchdogSec``, ROS 2's
liveliness lease).

A process that dies is seen from its liveliness token, which zenoh withdraws however it dies. A
process that *hangs* (a deadlock, a driver call that never returns) keeps its token: its zenoh
threads keep the session up while its main loop stands. So every process's main loop beats
(:meth:`labkit.bus.node.Node.beat`: a :class:`~labkit.bus.messages.Heartbeat`, a count of its
turns), and :class:`Watchdog` calls a process hung when the lockstep clock waits for it and it
has shown no progress for a timeout: no heartbeat, no answer, and no CPU time used by its main
thread (:func:`main_thread_cpu_s`; a process that computes is busy, not hung). The launcher
(:func:`labkit.bus.pick.run_pick`), which owns the OS processes, feeds it the clock's traffic
(:class:`Feed`) and the time, kills a hung process's group and has it restarted as a dead one.
"""

from __future__ import annotations

import itertools
import os
import time
from pathlib import Path

from labkit.bus import messages as m
from labkit.bus.lockstep import DRIVERS
from labkit.bus.node import Node

__all__ = [
    "HANG_TIMEOUT_S",
    "Watchdog",
    "Feed",
    "main_thread_cpu_s",
    "StepLog",
    "STEP_LOG_ENV",
]

#: Wall-clock seconds a process may show no progress while the clock waits for it before the
#: watchdog calls it hung (:class:`Watchdog`). A process that computes is busy, not hung (its
#: main thread's CPU time grows), so this covers only the honest waits that use no CPU (a page
#: read from disk, a message in flight on a loaded machine: well under a second); 20 s is over
#: 40 times the longest seen (README), and a third of the processes' own step timeout
#: (:data:`labkit.bus.pick.STEP_TIMEOUT_S`), so a hung process is killed and restarted before
#: anyone waiting on it gives up.
HANG_TIMEOUT_S = 20.0


def main_thread_cpu_s(pid: int) -> float | None:
    """CPU seconds (user and system) the main thread of process ``pid`` has used, from Linux's
    ``/proc/PID/task/PID/stat`` (the main thread's id is the process's); ``None`` where it
    cannot be read (the process is gone, or no ``/proc``)."""
    try:
        text = Path(f"/proc/{pid}/task/{pid}/stat").read_text()
    except OSError:
        return None
    fields = text.rsplit(")", 1)[1].split()  # after the command's name, which may hold spaces
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


class Watchdog:
    """Which watched processes hang: the launcher's watchdog (systemd's ``WatchdogSec``, ROS 2's
    liveliness lease). It is fed the clock's traffic and the time (it reads no clock), so its
    rule can be checked message by message.

    The clock waits for a process when it stands at tick ``k`` (the latest
    :class:`~labkit.bus.messages.Tick` seen: the simulator publishes every tick it waits at,
    and one in :data:`~labkit.bus.lockstep.SUMMARY_TICKS` while it steps on its own) and
    either (1) the process has no answer that stands for ``k``
    (:class:`~labkit.bus.messages.TickAck`, :func:`~labkit.bus.messages.covers`: an idle
    process's answer may stand until an event, a ``play`` segment's until it stops, and the
    tick names in its ``wake`` whoever's answer stopped standing there), or (2)
    every participant's answer stands for ``k``, none of them drives it, and a call to the
    process is open (made, not yet answered): then the tick waits for that process's reply or
    its command. While the clock
    waits for it, a process shows progress by a new heartbeat count (its main loop turned,
    :class:`~labkit.bus.messages.Heartbeat`), an answer (an ack, a reply) or CPU time used by
    its main thread (:meth:`busy`: a process that computes, a first plan, a restart's imports,
    is busy, not hung). One that shows none for ``timeout`` seconds of the clock's waiting is
    hung (:meth:`hung`). A process the clock does not wait for (it answered, the clock waits on
    someone else) is never hung, however long it is quiet.

    Parameters
    ----------
    watched : sequence of str
        The processes to watch (the launcher's: :data:`labkit.bus.pick.RESTARTABLE`).
    participants : sequence of str
        The processes that answer every tick (:data:`labkit.bus.pick.PARTICIPANTS`).
    timeout : float
        Seconds of no progress while the clock waits (:data:`HANG_TIMEOUT_S`).

    Examples
    --------
    >>> import numpy as np
    >>> wd = Watchdog(["arm"], ["arm", "mobile"], timeout=5.0)
    >>> wd.observe(m.KEY_TICK, m.Tick(7, 0.1, np.zeros(6), np.zeros(2)), now=100.0)
    >>> wd.observe(m.key_ack("mobile"), m.TickAck("mobile", 7, m.IDLE), now=100.0)
    >>> sorted(wd.waited_on()), wd.hung(now=104.0), wd.hung(now=105.0)
    (['arm'], [], [('arm', 5.0)])
    """

    def __init__(self, watched, participants, timeout: float):
        self.watched = tuple(watched)
        self.participants = tuple(participants)
        self.timeout = float(timeout)
        self.k: int | None = None
        self.t = 0.0  # the simulated time of tick k
        self.wake: frozenset = frozenset()  # the processes tick k wakes
        self._acks: dict[str, m.TickAck] = {}  # a process's latest answer
        self._called: dict[str, int] = {}  # a process's latest call's seq
        self._replied: dict[str, int] = {}  # and its latest reply's
        self._turns: dict[str, int] = {}  # a process's latest heartbeat count
        self._cpu: dict[str, float] = {}
        self._heard: dict[str, float] = {}  # when a process last beat or answered
        self._progress: dict[str, float] = {}  # ... or used CPU time
        self._since: dict[str, float] = {}  # when the clock began to wait for it
        self._declared: set[str] = set()
        #: Longest wait (s) with no progress seen so far, by process; and with no heartbeat or
        #: answer (CPU time not counted): the figures a timeout is chosen from.
        self.longest_wait_s = dict.fromkeys(self.watched, 0.0)
        self.longest_silence_s = dict.fromkeys(self.watched, 0.0)

    @staticmethod
    def _process_of(key: str) -> str:
        return key.split("/")[1]  # labkit/<process>/<topic>

    def observe(self, key: str, msg, now: float) -> None:
        """A message seen on the bus at wall time ``now`` (s): a tick, an ack, a call to or a
        reply from a watched process, a heartbeat (others are ignored)."""
        if isinstance(msg, m.Tick):
            if self.k is None or msg.k >= self.k:
                self.k, self.t, self.wake = msg.k, msg.t, frozenset(msg.wake)
        elif isinstance(msg, m.TickAck):
            latest = self._acks.get(msg.process)
            if latest is None or msg.k >= latest.k:  # a later one replaces it
                self._acks[msg.process] = msg
            self._heard_from(msg.process, now)
        elif isinstance(msg, m.Call):
            p = self._process_of(key)
            self._called[p] = max(self._called.get(p, -1), msg.seq)
        elif isinstance(msg, m.Reply):
            p = self._process_of(key)
            self._replied[p] = max(self._replied.get(p, -1), msg.seq)
            self._heard_from(p, now)
        elif isinstance(msg, m.Heartbeat):
            if msg.n > self._turns.get(msg.process, 0):
                self._turns[msg.process] = msg.n
                self._heard_from(msg.process, now)
        self._update(now)

    def busy(self, process: str, cpu_s: float | None, now: float) -> None:
        """Process ``process``'s main thread has used ``cpu_s`` CPU seconds by ``now``
        (:func:`main_thread_cpu_s`; ``None``: unknown, no evidence); more than last time is
        progress."""
        if cpu_s is None:
            return
        before = self._cpu.get(process)
        self._cpu[process] = cpu_s
        if before is not None and cpu_s > before:
            self._progress[process] = now

    def started(self, process: str, now: float) -> None:
        """Process ``process`` was (re)started at ``now``: a new main loop, counting from 0."""
        self._declared.discard(process)
        self._turns.pop(process, None)
        self._cpu.pop(process, None)
        self._heard_from(process, now)

    def _heard_from(self, process: str, now: float) -> None:
        self._heard[process] = max(self._heard.get(process, now), now)
        self._progress[process] = max(self._progress.get(process, now), now)

    def waited_on(self) -> set[str]:
        """The watched processes the clock waits for now (the class's rules (1) and (2))."""
        if self.k is None or any(a.k > self.k for a in self._acks.values()):
            return set()  # no clock yet, or an answer to a tick not seen yet: the clock stepped
        answered = {
            p: a
            for p, a in self._acks.items()
            if m.covers(a, self.k, self.t) and not (p in self.wake and a.k < self.k)
        }
        unanswered = {p for p in self.participants if p not in answered}
        if unanswered:
            return unanswered & set(self.watched)
        if any(a.action in DRIVERS for a in answered.values()):
            return set()  # the simulator steps
        return {p for p in self.watched if self._called.get(p, -1) > self._replied.get(p, -1)}

    def _update(self, now: float) -> None:
        waiting = self.waited_on()
        for p in list(self._since):
            if p not in waiting:
                del self._since[p]
        for p in waiting:
            self._since.setdefault(p, now)

    def hung(self, now: float) -> list[tuple[str, float]]:
        """The processes hung at ``now``, each once (until it is :meth:`started` again), with the
        seconds the clock has waited for it without progress."""
        self._update(now)
        out = []
        for p, since in sorted(self._since.items()):
            quiet = now - max(since, self._progress.get(p, since))
            silent = now - max(since, self._heard.get(p, since))
            self.longest_wait_s[p] = max(self.longest_wait_s[p], quiet)
            self.longest_silence_s[p] = max(self.longest_silence_s[p], silent)
            if quiet >= self.timeout and p not in self._declared:
                self._declared.add(p)
                out.append((p, quiet))
        return out


class Feed:
    """The latest frame on each of some keys, kept by a subscription callback (on a zenoh
    thread: one assignment, no decoding, so watching costs the run next to nothing) and handed
    to the launcher's loop, decoded, in the order they came (:meth:`drain`). The watchdog
    needs no more than each key's latest message: a later tick, ack, call or reply supersedes
    the earlier one."""

    def __init__(self, node: Node, keys):
        self._latest: dict[str, tuple[int, float, bytes]] = {}
        self._drained: dict[str, int] = {}
        self._count = itertools.count()
        for key in keys:
            node.subscribe_raw(key, self._on)

    def _on(self, key: str, frame: bytes) -> None:
        self._latest[key] = (next(self._count), time.monotonic(), frame)

    def drain(self) -> list[tuple[str, object, float]]:
        """``(key, message, arrival time)`` of each key's latest frame not drained yet."""
        new = sorted(
            (n, key, t, frame)
            for key, (n, t, frame) in list(self._latest.items())
            if n > self._drained.get(key, -1)
        )
        for n, key, _, _ in new:
            self._drained[key] = n
        return [(key, m.decode(frame), t) for _, key, t, frame in new]


#: The environment variable that makes the simulator keep a :class:`StepLog` (its path: the
#: ``.npz`` written at the run's end, and ``PATH.started`` written at the clock's first step):
#: for ``benchmarks/bus_kill.py``, which maps an outside kill's wall moment to the tick.
STEP_LOG_ENV = "LABKIT_BUS_STEP_LOG"


class StepLog:
    """The wall moment (``time.monotonic_ns``, the machine's clock every process shares) of each
    tick the simulator steps, and of each participant's answer it drops (a death it saw):
    measurement only, kept when :data:`STEP_LOG_ENV` is set (:meth:`attach`), so an outside
    kill's moment can be told as the tick the clock was at. It wraps the server's ``_step`` and
    ``_drop`` (nothing else changes: the run steps the same ticks, in the same order)."""

    def __init__(self, server, path):
        self.path = Path(path)
        self.steps: list[tuple[int, int]] = []  # (ns, the tick stepped)
        self.drops: list[tuple[int, int, str]] = []  # (ns, the tick the clock stands at, who)
        self.tokens: list[tuple[int, str]] = []  # (ns, who): a liveliness token went
        step, drop = server._step, server._drop

        def _step(driver):
            if not self.steps:
                self.path.with_suffix(".started").write_text(str(os.getpid()))
            step(driver)
            self.steps.append((time.monotonic_ns(), server.k))

        def _drop(process):
            if process in server.acks:  # a standing answer dropped: the death seen here
                self.drops.append((time.monotonic_ns(), server.k, process))
            drop(process)

        server._step, server._drop = _step, _drop

    def token(self, name: str, up: bool) -> None:
        """A liveliness callback (``on_change``): keep the moment a token went."""
        if not up:
            self.tokens.append((time.monotonic_ns(), name))

    @classmethod
    def attach(cls, server) -> StepLog | None:
        """A log on ``server`` if :data:`STEP_LOG_ENV` names a path, else ``None``."""
        path = os.environ.get(STEP_LOG_ENV)
        return None if not path else cls(server, path)

    def save(self) -> None:
        """Write ``steps`` (N, 2: ns, k), ``drops`` (ns, k; ``who``) and ``tokens`` (ns;
        ``gone``) to the path."""
        import numpy as np

        steps = np.asarray(self.steps, dtype=np.int64).reshape(-1, 2)
        drops = np.asarray([d[:2] for d in self.drops], dtype=np.int64).reshape(-1, 2)
        who = np.asarray([d[2] for d in self.drops], dtype=str)
        tokens = np.asarray([t[0] for t in self.tokens], dtype=np.int64)
        gone = np.asarray([t[1] for t in self.tokens], dtype=str)
        with open(self.path, "wb") as f:
            np.savez(f, steps=steps, drops=drops, who=who, tokens=tokens, gone=gone)
