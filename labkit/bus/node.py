"""A process's session on the bus: a small stand-in for a ROS 2 node over eclipse-zenoh.

:class:`Node` opens one zenoh session in peer mode on the loopback interface: it listens on its
own TCP port and connects to every other process's port (a full mesh, so no routing and no
gossip are needed), with multicast scouting off, so nothing leaves ``127.0.0.1``. It publishes
and subscribes typed messages (:mod:`labkit.bus.messages`), answers and makes calls (request
and reply over pub/sub, matched by sequence number), and holds a liveliness token that tells
the others it is up (zenoh withdraws it when the process dies, however it dies).

Everything a node receives goes into one inbox, read by the process's own thread
(:meth:`Node.receive`), so a process handles its messages one at a time, in the order they came.

>>> ports = free_ports(2)
>>> a, b = Node("sim", ports[0], ports[1:]), Node("arm", ports[1], ports[:1])
>>> b.subscribe(messages.key_power("arm"))
>>> a.wait_subscribers(messages.key_power("arm"))
>>> a.put(messages.key_power("arm"), messages.Power("arm", True, 1))
>>> b.receive(lambda key, msg: isinstance(msg, messages.Power), timeout=5.0)[1]
Power(target='arm', on=True, seq=1, info={})
>>> a.close(); b.close()
"""

from __future__ import annotations

import collections
import json
import os
import queue
import socket
import sys
import threading
import time

import zenoh

from labkit.bus import messages
from labkit.errors import BusError

__all__ = [
    "Node",
    "ProcessDied",
    "free_ports",
    "zenoh_config",
    "DEFAULT_TIMEOUT_S",
    "HEARTBEAT_PERIOD_S",
    "LOOPBACK",
]

#: The only interface the bus uses.
LOOPBACK = "127.0.0.1"
#: Seconds a :meth:`Node.receive` waits by default before it gives up with a BusError.
DEFAULT_TIMEOUT_S = 30.0
#: How often (s) :meth:`Node.wait_subscribers` looks for a matching subscriber.
_POLL_S = 0.005
#: Fewest wall-clock seconds between two heartbeats a main loop publishes (it beats whenever it
#: turns, :meth:`Node.beat`, and publishes one beat a period): a small fraction of any watchdog's
#: timeout.
HEARTBEAT_PERIOD_S = 0.25


#: Where :func:`free_ports` looks when the system's ephemeral range cannot be read: Linux's
#: default ``ip_local_port_range`` starts at 32768, and the ports below it from here on are
#: neither well-known nor handed out to outgoing connections.
PORT_FLOOR, EPHEMERAL_FALLBACK = 20000, 32768


def _ephemeral_low() -> int:
    """The first port the kernel hands out to outgoing connections (Linux's
    ``ip_local_port_range``; :data:`EPHEMERAL_FALLBACK` elsewhere)."""
    try:
        with open("/proc/sys/net/ipv4/ip_local_port_range", encoding="ascii") as fh:
            return int(fh.read().split()[0])
    except (OSError, ValueError, IndexError):
        return EPHEMERAL_FALLBACK


def free_ports(n: int) -> list[int]:
    """``n`` distinct TCP ports free on the loopback interface now, **below the kernel's
    ephemeral range**: a port the OS picked with ``bind(0)`` is an ephemeral one, which any
    outgoing connection (this run's or another's) may take as its local port once it is free
    again, e.g. while a killed process is restarted, and the restarted process then cannot listen
    on it ("Address already in use"). Ports below the range are only ever taken by a ``bind``.
    The search starts at an offset from this process's id (no random draw), so runs started side
    by side in other processes probe other ports, and goes on from where this process's last
    search ended, so runs started side by side in one process (threads) get distinct ports."""
    low = _ephemeral_low()
    lo = PORT_FLOOR if low - PORT_FLOOR > 4 * n else 1024
    span = max(low - lo, n)
    ports: list[int] = []
    with _PORTS_LOCK:
        if _PORTS_CURSOR[0] is None:
            _PORTS_CURSOR[0] = os.getpid() * 7919 % span
        start = _PORTS_CURSOR[0]
        for i in range(span):
            port = lo + (start + i) % span
            with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
                try:
                    s.bind((LOOPBACK, port))
                except OSError:
                    continue
            ports.append(port)
            if len(ports) == n:
                _PORTS_CURSOR[0] = (start + i + 1) % span
                return ports
    raise BusError(f"no {n} free TCP ports on {LOOPBACK} below {low}: close other servers")


#: :func:`free_ports`'s place in its search (per process), and its lock.
_PORTS_CURSOR: list = [None]
_PORTS_LOCK = threading.Lock()


def zenoh_config(port: int, peers) -> zenoh.Config:
    """Peer mode, listening on ``tcp/127.0.0.1:port``, connecting to each port of ``peers``;
    multicast scouting and gossip off (the mesh is given in full)."""
    c = zenoh.Config()
    c.insert_json5("mode", '"peer"')
    c.insert_json5("listen/endpoints", json.dumps([f"tcp/{LOOPBACK}:{int(port)}"]))
    c.insert_json5("connect/endpoints", json.dumps([f"tcp/{LOOPBACK}:{int(p)}" for p in peers]))
    c.insert_json5("scouting/multicast/enabled", "false")
    c.insert_json5("scouting/gossip/enabled", "false")
    return c


class ProcessDied(BusError):
    """A process's liveliness token went: it died (or closed its session). Raised by
    :meth:`Node.receive` in the process that watches (:meth:`Node.watch_alive` with
    ``notify=True``), so whatever it was waiting for can be supervised."""

    def __init__(self, process: str):
        super().__init__(f"the {process} process died")
        self.process = process


class Node:
    """One process's session on the bus.

    Parameters
    ----------
    name : str
        The process (one of :data:`labkit.bus.messages.PROCESSES`, or any name for a tool such
        as ``labkit bus echo``).
    port : int
        The TCP port this node listens on (127.0.0.1).
    peers : list of int
        The other nodes' ports, connected to at once (and retried by zenoh until they listen).
    """

    def __init__(self, name: str, port: int, peers=()):
        self.name = name
        self.session = zenoh.open(zenoh_config(port, peers))
        self._inbox: queue.Queue = queue.Queue()
        self._pending: collections.deque = collections.deque()
        self._pubs: dict = {}
        self._subs: list = []
        self._token = None
        self._alive: set[str] = set()
        self._alive_lock = threading.Condition()
        self._alive_sub = None
        #: Whether this node follows the liveliness tokens (:meth:`watch_alive`).
        self.watching_alive = False
        #: How many times a token has come or gone (so a loop that checks them every step
        #: reads :meth:`alive` only when this count moves).
        self.alive_changes = 0
        self._seq = 0
        #: Whether a token that goes is reported as :class:`ProcessDied` (``watch_alive``).
        self.notify_deaths = True
        #: Called with ``(key, frame)`` for every message sent and received (a trace's hook).
        self.taps: list = []
        #: Whether this node's main loop publishes heartbeats (:meth:`beat`; the processes of
        #: a run do, tools do not).
        self.heartbeat = False
        self._turns = 0
        self._beat_at = -float("inf")

    # -- publish and subscribe ------------------------------------------------------------------
    def _publisher(self, key: str):
        """The one publisher of ``key`` (declared on first use): reliable, and a full queue
        blocks the sender rather than dropping the message."""
        pub = self._pubs.get(key)
        if pub is None:
            pub = self._pubs[key] = self.session.declare_publisher(
                key,
                congestion_control=zenoh.CongestionControl.BLOCK,
                reliability=zenoh.Reliability.RELIABLE,
                express=True,
            )
        return pub

    def put(self, key: str, msg) -> None:
        """Publish ``msg`` (a :mod:`labkit.bus.messages` type) on ``key``, reliably (a full
        queue blocks the sender rather than dropping the message)."""
        pub = self._publisher(key)
        frame = messages.encode(msg)
        for tap in self.taps:
            tap(key, frame)
        pub.put(frame)

    def subscribe(self, key: str, callback=None) -> None:
        """Receive the messages on ``key`` (a key expression; ``*`` and ``**`` match) into the
        inbox, or hand each ``(key, msg)`` to ``callback`` (called on a zenoh thread)."""

        def on_sample(sample):
            k = str(sample.key_expr)
            frame = sample.payload.to_bytes()
            for tap in self.taps:
                tap(k, frame)
            try:
                item = (k, messages.decode(frame))
            except Exception as exc:  # noqa: BLE001 - handed to the reader, never lost
                item = (k, exc)
            if callback is None:
                self._inbox.put(item)
            else:
                callback(*item)

        self._subs.append(self.session.declare_subscriber(key, on_sample))

    def subscribe_raw(self, key: str, callback) -> None:
        """Hand every frame on ``key`` undecoded to ``callback(key, frame)`` (tools, traces)."""
        self._subs.append(
            self.session.declare_subscriber(
                key, lambda s: callback(str(s.key_expr), s.payload.to_bytes())
            )
        )

    def wait_subscribers(self, key: str, timeout: float = DEFAULT_TIMEOUT_S) -> None:
        """Block until some node subscribes to ``key`` (a message put before would be lost)."""
        pub = self._publisher(key)
        deadline = time.monotonic() + timeout
        while not pub.matching_status.matching:
            if time.monotonic() > deadline:
                raise BusError(f"{self.name}: no process subscribed to {key} within {timeout} s")
            time.sleep(_POLL_S)

    def receive(self, match, timeout: float = DEFAULT_TIMEOUT_S):
        """The first ``(key, msg)`` in the inbox for which ``match(key, msg)`` is true.

        Messages that do not match stay in the inbox, in order, for a later call. Raises
        :class:`labkit.errors.BusError` after ``timeout`` seconds, and re-raises a message that
        could not be decoded (:class:`labkit.errors.MessageSchemaError`). Each call, and each
        message it takes, is a turn of the main loop (:meth:`beat`).
        """
        self.beat()
        for i, (k, m) in enumerate(self._pending):
            if isinstance(m, Exception):
                del self._pending[i]
                raise m
            if match(k, m):
                del self._pending[i]
                return k, m
        deadline = time.monotonic() + timeout
        while True:
            left = deadline - time.monotonic()
            try:
                k, m = self._inbox.get(timeout=max(left, 0.0))
            except queue.Empty:
                raise BusError(
                    f"{self.name}: no answer within {timeout} s; is every process running?"
                ) from None
            self.beat()
            if isinstance(m, Exception):
                raise m
            if match(k, m):
                return k, m
            self._pending.append((k, m))

    def pending(self) -> bool:
        """Whether a message waits to be received (a check that never blocks)."""
        return bool(self._pending) or not self._inbox.empty()

    def discard(self, match) -> int:
        """Drop the messages waiting in the inbox for which ``match(key, msg)`` is true (the
        replies to other processes' calls, which a process that is waiting on none never takes);
        returns how many."""
        while True:
            try:
                self._pending.append(self._inbox.get_nowait())
            except queue.Empty:
                break
        keep = [(k, x) for k, x in self._pending if isinstance(x, Exception) or not match(k, x)]
        n = len(self._pending) - len(keep)
        self._pending = collections.deque(keep)
        return n

    def skip_seq(self, base: int) -> None:
        """Number this node's next calls from ``base + 1`` on (never back)."""
        self._seq = max(self._seq, int(base))

    def beat(self) -> None:
        """The main loop has turned once more: count it, and publish the count
        (:class:`~labkit.bus.messages.Heartbeat` on ``labkit/<name>/heartbeat``) if
        :data:`HEARTBEAT_PERIOD_S` has passed since the last one. :meth:`receive`, which only
        the process's own thread calls, beats as it enters and as it takes each message, so a
        main loop that stops (a deadlock, a call that never returns) stops beating, while the
        zenoh threads that keep the session and its liveliness token up go on."""
        if not self.heartbeat:
            return
        self._turns += 1
        now = time.monotonic()
        if now - self._beat_at >= HEARTBEAT_PERIOD_S:
            self._beat_at = now
            self.put(messages.key_heartbeat(self.name), messages.Heartbeat(self.name, self._turns))

    def next_seq(self) -> int:
        """A new sequence number for a call or command from this node (1, 2, ...)."""
        self._seq += 1
        return self._seq

    # -- liveliness ------------------------------------------------------------------------------
    def announce(self) -> None:
        """Declare this node's liveliness token ``labkit/alive/<name>``: it is ready."""
        self._token = self.session.liveliness().declare_token(f"{messages.ROOT}/alive/{self.name}")

    def watch_alive(self, on_change=None, notify: bool = False) -> None:
        """Follow the liveliness tokens of every process; ``on_change(name, alive)`` is called
        (on a zenoh thread) when one appears or goes. With ``notify``, a token that goes puts a
        :class:`ProcessDied` into the inbox (:meth:`receive` raises it)."""

        def on_sample(sample):
            name = str(sample.key_expr).rsplit("/", 1)[-1]
            up = sample.kind == zenoh.SampleKind.PUT
            with self._alive_lock:
                (self._alive.add if up else self._alive.discard)(name)
                self.alive_changes += 1
                self._alive_lock.notify_all()
            if notify and not up and self.notify_deaths:
                self._inbox.put((str(sample.key_expr), ProcessDied(name)))
            if on_change is not None:
                on_change(name, up)

        self._alive_sub = self.session.liveliness().declare_subscriber(
            messages.key_alive("*"), on_sample, history=True
        )
        self.watching_alive = True

    def alive(self) -> set[str]:
        with self._alive_lock:
            return set(self._alive)

    def wait_alive(self, names, timeout: float = DEFAULT_TIMEOUT_S) -> None:
        """Block until every process in ``names`` has announced itself (:meth:`watch_alive`
        first)."""
        deadline = time.monotonic() + timeout
        with self._alive_lock:
            while not set(names) <= self._alive:
                left = deadline - time.monotonic()
                if left <= 0:
                    missing = ", ".join(sorted(set(names) - self._alive))
                    raise BusError(f"{self.name}: {missing} did not come up within {timeout} s")
                self._alive_lock.wait(left)

    def close(self) -> None:
        """Withdraw the token and close the session (idempotent)."""
        if self.session is None:
            return
        try:
            self.session.close()
        except zenoh.ZError as exc:  # its work is done: a teardown that times out is not a fault
            print(f"{self.name}: the zenoh session did not close cleanly: {exc}", file=sys.stderr)
        finally:
            self.session = None
            self._pubs.clear()
            self._subs.clear()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
