"""``labkit bus echo KEY``: print the messages on a key as they pass, like ``ros2 topic echo``.

The echo joins the bus as one more peer on the loopback interface: it connects to the five
ports of a run started with ``labkit pick --processes --bus-port PORT`` (there is no multicast
discovery to find them) and prints each message's header (type, key, fields; an array as its
dtype and shape) as one JSON line.
"""

from __future__ import annotations

import json
import sys
import threading

from labkit.bus import messages as m
from labkit.bus.node import Node, free_ports
from labkit.bus.trace import readable_body, sender_of
from labkit.errors import ConfigurationError

__all__ = ["echo", "check_key"]

#: Ports of a run: the simulator, mobile platform, arm, coordinator and launcher, in a row.
RUN_PORTS = len(m.PROCESSES) + 1


def check_key(key: str) -> str:
    """A key expression zenoh accepts (``labkit/arm/ack``, ``labkit/**``), else
    :class:`labkit.errors.ConfigurationError`."""
    import zenoh

    try:
        zenoh.KeyExpr(key)
    except Exception as exc:  # noqa: BLE001 - zenoh's error type is its own
        raise ConfigurationError(
            f"{key!r} is not a key expression ({str(exc).split(' at /')[0]}); "
            "try labkit/** or labkit/sim/tick/**"
        ) from None
    return key


def echo(key: str, ports, count: int | None = None, timeout: float = 10.0, out=None) -> int:
    """Print the messages on ``key`` from the nodes listening on ``ports``, one JSON line
    each; stop after ``count`` messages or ``timeout`` seconds. Returns how many it printed."""
    out = sys.stdout if out is None else out
    check_key(key)
    done = threading.Event()
    lock = threading.Lock()
    n = 0

    def on_frame(k: str, frame: bytes) -> None:
        nonlocal n
        with lock:
            if done.is_set():
                return
            try:
                head = m.header(frame)
                row = {"key": k, "type": head.get("type"), "sender": sender_of(k)}
                row["body"] = readable_body(head)
            except Exception as exc:  # noqa: BLE001 - shown, not hidden
                row = {"key": k, "type": "unreadable", "error": str(exc)}
            print(json.dumps(row, separators=(",", ":")), file=out, flush=True)
            n += 1
            if count is not None and n >= count:
                done.set()

    node = Node("echo", free_ports(1)[0], list(ports))
    try:
        node.subscribe_raw(key, on_frame)
        done.wait(timeout)
        done.set()
    finally:
        node.close()
    return n
