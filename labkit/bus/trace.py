"""Traces of the bus: every message with its tick, written as JSON lines, and their timeline.

A trace is what ``labkit pick --processes --trace PATH`` records (:class:`TraceWriter`, a
subscriber to ``labkit/**`` and to the liveliness tokens in the launcher): one JSON object a
line, in the order the messages arrived,

``{"i": 0, "wall_s": 0.0012, "key": "labkit/sim/tick", "type": "Tick", "sender": "sim",
"tick": 0, "bytes": 211, "body": {...}}``

with the message's header body (:func:`labkit.bus.messages.header`; an array appears as its
dtype and shape, not its bytes) and its tick: the message's own ``k`` where it has one (ticks,
acks, calls, replies, the base's status), else the last tick the launcher had seen. Liveliness
changes are lines of type ``"alive"`` or ``"gone"``. :func:`read_trace` reads one back and
:func:`plot_timeline` draws the processes' traffic against the tick, one lane per sender.
"""

from __future__ import annotations

import json
import threading
import time
from pathlib import Path

from labkit.bus import messages as m
from labkit.errors import ConfigurationError

__all__ = ["TraceWriter", "read_trace", "readable_body", "sender_of", "plot_timeline", "LANES"]

#: The timeline's lanes, top to bottom (the launcher's own lines go in the last).
LANES = ("coordinator", "arm", "mobile", "sim", "launcher")


def sender_of(key: str) -> str:
    """Which process sent a message on ``key``: the process the key names, except for calls
    and power commands, which only the coordinator sends (``labkit/arm/call``)."""
    parts = key.split("/")
    if len(parts) < 3 or parts[0] != m.ROOT:
        return "?"
    if parts[1] == "alive":
        return parts[2]
    return "coordinator" if parts[2] in ("call", "power") else parts[1]


def readable_body(head: dict) -> dict:
    """A frame header's body made readable: an array as its dtype and shape, the encoding's
    tags (tuples, dicts, enums, value dataclasses) unwrapped."""
    arrays = head.get("arrays", [])

    def strip(x):
        if isinstance(x, list):
            return [strip(v) for v in x]
        if isinstance(x, dict):
            if "__nd__" in x:
                a = arrays[x["__nd__"]]
                return {"array": a["dtype"], "shape": a["shape"]}
            if "__tuple__" in x:
                return strip(x["__tuple__"])
            if "__dict__" in x:
                return strip(x["__dict__"])
            if "__enum__" in x:
                return x["value"]
            if "__dc__" in x:
                return {"type": x["__dc__"], **strip(x["fields"])}
            return {k: strip(v) for k, v in x.items()}
        return x

    return strip(head.get("body", {}))


class TraceWriter:
    """Write every frame handed to :meth:`record` (and every liveliness change) to ``path``.

    Thread-safe (zenoh calls back on its own threads); :meth:`close` flushes the file.
    """

    def __init__(self, path):
        self.path = Path(path)
        self._f = open(self.path, "w", encoding="utf-8")
        self._lock = threading.Lock()
        self._t0 = time.perf_counter()
        self._i = 0
        self._tick = -1

    def _write(self, row: dict) -> None:
        with self._lock:
            if self._f is None:
                return
            row = {"i": self._i, "wall_s": round(time.perf_counter() - self._t0, 6), **row}
            self._i += 1
            self._f.write(json.dumps(row, separators=(",", ":")) + "\n")

    def record(self, key: str, frame: bytes) -> None:
        """One message (a raw frame as it travelled)."""
        try:
            head = m.header(frame)
        except Exception as exc:  # noqa: BLE001 - a trace records what it cannot read, too
            self._write({"key": key, "type": "unreadable", "error": str(exc)})
            return
        body = head.get("body", {})
        k = body.get("k")
        if head.get("type") in ("Tick", "RowTick") and isinstance(k, int):
            self._tick = max(self._tick, k)
        self._write(
            {
                "key": key,
                "type": head.get("type"),
                "sender": sender_of(key),
                "tick": k if isinstance(k, int) and k >= 0 else self._tick,
                "bytes": len(frame),
                "body": readable_body(head),
            }
        )

    def liveliness(self, process: str, up: bool) -> None:
        self._write(
            {
                "key": m.key_alive(process) if process in m.PROCESSES else process,
                "type": "alive" if up else "gone",
                "sender": process,
                "tick": self._tick,
            }
        )

    def close(self) -> None:
        with self._lock:
            if self._f is not None:
                self._f.close()
                self._f = None


def read_trace(path) -> list[dict]:
    """The rows of a trace file (:class:`TraceWriter`).

    Raises :class:`labkit.errors.ConfigurationError` naming the line that is not JSON.
    """
    rows = []
    with open(path, encoding="utf-8", errors="replace") as f:
        for n, line in enumerate(f, 1):
            if not line.strip():
                continue
            try:
                row = json.loads(line)
            except json.JSONDecodeError:
                row = None
            if not (isinstance(row, dict) and "type" in row and isinstance(row.get("tick"), int)):
                raise ConfigurationError(
                    f"{path}: line {n} is not a trace row; is it a trace from --trace?"
                )
            rows.append(row)
    return rows


#: Marker of each message type on the timeline (others: a dot).
_MARKERS = {
    "Tick": "|",
    "RowTick": "|",
    "TickAck": ".",
    "Call": ">",
    "Reply": "<",
    "BaseStatus": "_",
    "Power": "^",
    "ProcessState": "v",
    "alive": "o",
    "gone": "X",
    "PickDone": "*",
    "TrialDone": "*",
}


def plot_timeline(rows, ax=None, ticks: tuple[int, int] | None = None):
    """The processes' traffic against the tick: one lane per sender (:data:`LANES`), one
    marker per message, shaped by its type (a death is a cross).

    Parameters
    ----------
    rows : list of dict
        A trace (:func:`read_trace`).
    ax : matplotlib Axes, optional
    ticks : (int, int), optional
        Show only the ticks in this range (a whole pick has thousands).

    Returns
    -------
    matplotlib.axes.Axes
    """
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=(10, 3.2))
    lane = {name: i for i, name in enumerate(LANES)}
    by_type: dict[str, tuple[list, list]] = {}
    for r in rows:
        k = r.get("tick", -1)
        if ticks is not None and not ticks[0] <= k <= ticks[1]:
            continue
        y = lane.get(r.get("sender"), len(LANES) - 1)
        xs, ys = by_type.setdefault(r.get("type", "?"), ([], []))
        xs.append(k)
        ys.append(y)
    for kind, (xs, ys) in sorted(by_type.items()):
        ax.scatter(xs, ys, marker=_MARKERS.get(kind, "."), s=30, label=f"{kind} ({len(xs)})")
    ax.set_yticks(range(len(LANES)), LANES)
    ax.set_ylim(len(LANES) - 0.5, -0.5)
    ax.set_xlabel("tick (lockstep clock)")
    ax.set_title("messages on the bus, by sender")
    ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize="small")
    return ax
