"""labkit.bus.trace and labkit.bus.echo: traces with ticks, their timeline, echo on a live key."""

from __future__ import annotations

import io
import threading

import matplotlib
import numpy as np
import pytest

from labkit.bus import messages as m
from labkit.bus.echo import check_key, echo
from labkit.bus.node import Node, free_ports
from labkit.bus.trace import TraceWriter, plot_timeline, read_trace, sender_of
from labkit.errors import ConfigurationError

matplotlib.use("Agg")


def test_sender_of_names_who_sent_not_who_is_named():
    assert sender_of("labkit/sim/tick") == "sim"
    assert sender_of("labkit/arm/ack") == "arm"
    assert sender_of("labkit/arm/call") == "coordinator"  # calls to the arm come from it
    assert sender_of("labkit/mobile/power") == "coordinator"
    assert sender_of("labkit/alive/arm") == "arm"
    assert sender_of("elsewhere/x") == "?"


def _frames():
    return [
        ("labkit/sim/tick", m.Tick(0, 0.3, np.zeros(6), np.zeros(2))),
        ("labkit/arm/call", m.Call("move_joints", 5, 0, {"q_goal": np.ones(6)})),
        ("labkit/sim/tick", m.Tick(1, 0.3 + 1 / 240, np.zeros(6), np.zeros(2))),
        ("labkit/mobile/status", m.BaseStatus(1, True, True, 0.0)),
        ("labkit/sim/power", m.Power("sim", False, 9)),  # no k: the last tick seen
    ]


def test_a_trace_records_every_message_with_its_tick(tmp_path):
    w = TraceWriter(tmp_path / "t.jsonl")
    for key, msg in _frames():
        w.record(key, m.encode(msg))
    w.liveliness("arm", False)
    w.close()
    rows = read_trace(tmp_path / "t.jsonl")
    assert [r["type"] for r in rows] == ["Tick", "Call", "Tick", "BaseStatus", "Power", "gone"]
    assert [r["tick"] for r in rows] == [0, 0, 1, 1, 1, 1]
    assert [r["i"] for r in rows] == list(range(6))
    assert rows[1]["body"]["args"]["q_goal"] == {"array": "<f8", "shape": [6]}
    assert rows[4]["body"]["info"] == {}  # the encoding's tags unwrapped


def test_read_trace_refuses_what_is_not_a_trace(tmp_path):
    p = tmp_path / "bad.jsonl"
    p.write_text('{"type": "Tick", "tick": 0}\n[1, 2]\n')
    with pytest.raises(ConfigurationError, match="line 2 is not a trace row"):
        read_trace(p)


def test_timeline_has_a_point_per_message_in_its_senders_lane(tmp_path):
    w = TraceWriter(tmp_path / "t.jsonl")
    for key, msg in _frames():
        w.record(key, m.encode(msg))
    w.close()
    rows = read_trace(tmp_path / "t.jsonl")
    ax = plot_timeline(rows)
    points = np.concatenate([c.get_offsets() for c in ax.collections])
    assert len(points) == len(rows)
    lanes = {t.get_text(): y for y, t in zip(ax.get_yticks(), ax.get_yticklabels())}
    ticks = sorted((int(x), int(y)) for x, y in points)
    assert (0, lanes["coordinator"]) in ticks and (1, lanes["mobile"]) in ticks
    assert sum(1 for x, y in ticks if y == lanes["sim"]) == 2
    ax = plot_timeline(rows, ticks=(1, 1))
    assert sum(len(c.get_offsets()) for c in ax.collections) == 3
    matplotlib.pyplot.close("all")


def test_echo_prints_the_messages_on_a_key():
    ports = free_ports(1)
    pub = Node("sim", ports[0])
    out = io.StringIO()
    got = []
    t = threading.Thread(target=lambda: got.append(echo("labkit/sim/tick", ports, 3, 20.0, out)))
    t.start()
    try:
        k = 0
        while t.is_alive() and k < 100000:
            pub.put(m.KEY_TICK, m.Tick(k, k / 240, np.zeros(6), np.zeros(2)))
            pub.put(m.KEY_BASE_STATUS, m.BaseStatus(k, True, True, 0.0))  # another key
            k += 1
            t.join(0.01)
    finally:
        t.join(30)
        pub.close()
    assert got == [3]
    lines = out.getvalue().splitlines()
    assert len(lines) == 3 and all('"type":"Tick"' in line for line in lines)


def test_check_key_refuses_a_bad_key_expression():
    assert check_key("labkit/**") == "labkit/**"
    with pytest.raises(ConfigurationError, match="not a key expression"):
        check_key("labkit//x")
