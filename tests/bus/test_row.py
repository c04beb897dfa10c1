"""labkit row --processes: the row harvest as four processes on the bus (labkit.bus.row)."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from labkit.bus import messages as m
from labkit.bus.row import BusRowIO, CoordinatorCalls, _BusPicker, refuse_faults
from labkit.errors import BusError, ConfigurationError

#: Seconds the end-to-end run may take before the test calls it hung (it takes about 20).
RUN_TIMEOUT_S = 300
#: The figures that are the wall clock's, not the run's.
#: The two kills of the combined test: the platform along the first side, then the coordinator
#: after the platform's restart, before the run's end.
T_MOBILE, T_COORDINATOR = 20.0, 30.0
WALL = ("wall_time_s", "cpu_time_s", "real_time_factor", "real_time_factor_cpu")


class _Node:
    """A node that hands out the ticks it is given and records what is put."""

    name = "mobile"

    def __init__(self, ticks=()):
        self.ticks, self.sent = list(ticks), []

    def subscribe(self, key, callback=None):
        pass

    def put(self, key, msg):
        self.sent.append((key, msg))

    def receive(self, match, timeout):
        msg = self.ticks.pop(0)
        assert match(m.KEY_TICK, msg)
        return m.KEY_TICK, msg

    def discard(self, match):
        return 0


def _tick(k, encoders, scan=None, t=None):
    enc = np.asarray(encoders, dtype=np.int64)
    t = k * 0.02 if t is None else t
    wake = ("mobile",)  # the clock waits for the mobile platform's answer
    return m.RowTick(k, t, np.zeros(0), np.zeros(0), wake, encoders=enc, scan=scan, scan_time=0.1)


def _io(ticks):
    io = BusRowIO(_Node(ticks), timeout=1.0)
    io.dt = 0.02
    return io


def test_the_bus_io_drives_a_tick_with_the_twist_and_reports_the_base():
    scan = np.full(720, 3.0)
    io = _io([_tick(0, [0, 0]), _tick(1, [0, 0]), _tick(2, [40, 40], scan)])
    io.next_tick()
    assert io.drive(0.0, 0.0) is None  # no scan completed in that step
    got = io.drive(0.25, 0.0)
    assert got.ranges.tobytes() == scan.tobytes() and got.time == 0.1
    acks = [msg for key, msg in io.node.sent if isinstance(msg, m.TickAck)]
    assert [(a.k, a.action, a.q.tolist()) for a in acks] == [
        (0, m.COMMAND, [0.0, 0.0]),
        (1, m.COMMAND, [0.25, 0.0]),
    ]
    status = [msg for key, msg in io.node.sent if isinstance(msg, m.BaseStatus)]
    assert status[-2].brake and status[-2].speed == 0.0  # braked and still
    assert not status[-1].brake and status[-1].speed > 0.0  # commanded, and the wheels turned
    assert io.encoders().tolist() == [40, 40]


def test_the_bus_io_publishes_its_belief_as_the_status_s_pose():
    io = _io([_tick(0, [0, 0])])
    io.next_tick()
    io.status(True)
    io.belief(np.array([1.0, 2.0, 0.5]))
    st = io.node.sent[-1][1]
    assert isinstance(st, m.BaseStatus) and (st.k, st.until) == (0, -1)  # for this tick only
    assert st.pose.tolist() == [1.0, 2.0, 0.5] and st.brake


def test_the_bus_io_s_time_moves_on_by_a_pick_until_the_next_tick():
    io = _io([_tick(0, [0, 0]), _tick(1, [0, 0], t=30.02)])
    io.next_tick()
    io.passed(30.0)  # a pick took 30 s of simulated time at tick 0
    assert io.time == 30.0
    io.drive(0.0, 0.0)
    assert io.time == 30.02  # the tick's own time from then on


def test_the_clock_keeps_a_power_down_that_comes_ahead_of_the_coordinator_s_report():
    from types import SimpleNamespace

    from labkit.bus.row import RowServer

    server = RowServer(_Node(), SimpleNamespace(io=SimpleNamespace()), timeout=1.0)
    off = m.Power("sim", False, 10)
    assert server._handle(off) is None and server.power_down == off  # answered after the result
    done = m.PickDone({}, [])
    assert server._handle(done) == done


class _Base:
    def __init__(self, parked: bool):
        self.parked, self.asked = parked, []

    def require_parked(self, k):
        self.asked.append(k)
        if not self.parked:
            raise BusError(f"the base is not parked at tick {k}")


class _CoordIO:
    def __init__(self, stowed=True):
        self.tick = _tick(5, [0, 0])
        self.stowed, self.calls = stowed, []

    def call(self, process, op, **args):
        self.calls.append((process, op, args))
        return {"attempts": ["a"], "t": 12.5, "stowed": self.stowed}


def _call(op, seq=1, **args):
    return m.Call(op, seq, 5, args)


def test_the_coordinator_hands_out_the_route_and_picks_only_with_the_base_parked():
    io, base = _CoordIO(), _Base(parked=False)
    calls = CoordinatorCalls([("settle",), ("side", 0, 0)], base, io)
    assert calls.serve(_call("next", leg=0)) == (("settle",), False)
    with pytest.raises(BusError, match="not parked"):
        calls.serve(_call("pick", seq=7, stop=0))
    assert io.calls == [] and base.asked == [5]  # the arm was never asked
    base.parked = True
    value, last = calls.serve(_call("pick", seq=7, stop=0))
    # the arm is told the platform's call: asked again (a restarted coordinator), it is one pick
    assert io.calls == [("arm", "pick", {"stop": 0, "ask": 7})] and value["stowed"] and not last
    assert calls.serve(_call("next", leg=1)) == (("side", 0, 0), False)
    assert calls.serve(_call("next", leg=2)) == (None, False)  # the route's end
    with pytest.raises(BusError, match="no leg 3"):
        calls.serve(_call("next", leg=3))
    assert calls.serve(_call("done", outcome={"looks": 3})) == (None, True)
    assert calls.done == {"outcome": {"looks": 3}}
    with pytest.raises(BusError, match="no operation"):
        calls.serve(_call("dance"))


def test_a_restarted_platform_is_handed_its_leg_again_and_its_counts_carry_on():
    calls = CoordinatorCalls([("settle",), ("side", 0, 0), ("side", 0, 1)], _Base(True), _CoordIO())
    calls.serve(_call("next", outcome={"looks": 0}, leg=0))
    assert calls.serve(_call("next", outcome={"looks": 4, "sensed": 1}, leg=1))[0] == ("side", 0, 0)
    calls.serve(_call("pick", stop=0))
    # died in the side: its counts as it last reported them go to the new platform (power-up)
    carried = calls.restart()
    assert carried == {"sensed": 1, "looks": 4, "safety_stops": 0, "retries": 0, "recoveries": 0}
    assert calls.leg_index == 1  # the leg it is handed at power-up, to ask for again
    assert calls.serve(_call("next", outcome={"looks": 4}, leg=1))[0] == ("side", 0, 0)  # again
    # the new platform reports the run's counts (its own and what it carries): taken as they are
    calls.serve(_call("done", outcome={"looks": 9, "sensed": 3, "completed": True}))
    assert calls.done["outcome"] == {"looks": 9, "sensed": 3, "completed": True}


def test_the_counts_carried_to_a_restarted_platform_outlive_the_coordinator():
    legs = [("settle",), ("side", 0, 0), ("side", 0, 1)]
    first = CoordinatorCalls(legs, _Base(True), _CoordIO())
    first.serve(_call("next", outcome={"looks": 0}, leg=0))
    first.serve(_call("next", outcome={"looks": 4, "sensed": 1}, leg=1))
    carried = first.restart()  # the platform dies; its successor is handed these
    # then the coordinator dies: its successor knows only what the (new) platform reports,
    # which includes what it carries
    successor = CoordinatorCalls(legs, _Base(True), _CoordIO())
    successor.serve(_call("next", outcome={"looks": carried["looks"] + 2}, leg=2))
    successor.serve(_call("done", outcome={"looks": carried["looks"] + 3, "completed": True}))
    assert successor.done["outcome"]["looks"] == 7


def test_a_restarted_coordinator_takes_the_route_up_from_the_platform_s_ask():
    legs = [("settle",), ("side", 0, 0), ("side", 0, 1)]
    first = CoordinatorCalls(legs, _Base(True), _CoordIO())
    first.serve(_call("next", leg=0))
    first.serve(_call("next", leg=1))
    # the coordinator dies; its successor knows nothing of the route but the platform's asks
    successor = CoordinatorCalls(legs, _Base(True), _CoordIO())
    assert successor.serve(_call("next", leg=1))[0] == ("side", 0, 0)  # the ask sent again
    assert successor.serve(_call("next", leg=2))[0] == ("side", 0, 1)
    assert successor.leg_index == 2


def test_the_base_goes_on_only_once_the_gantry_is_stowed_again():
    calls = CoordinatorCalls([], _Base(parked=True), _CoordIO(stowed=False))
    with pytest.raises(BusError, match="gantry out"):
        calls.serve(_call("pick", stop=2))

    class _Mobile:
        def __init__(self, stowed):
            self.stowed, self.later = stowed, None

        def call(self, process, op, **args):
            assert (process, op) == ("coordinator", "pick")
            return {"attempts": ["a", "b"], "t": 40.0, "stowed": self.stowed}

        def passed(self, t):
            self.later = t

    ok = _Mobile(True)
    assert _BusPicker(ok).pick(3) == ["a", "b"] and ok.later == 40.0
    with pytest.raises(BusError, match="stowed"):
        _BusPicker(_Mobile(False)).pick(3)


def test_the_row_takes_a_kill_of_each_process_but_the_simulator_and_no_hang():
    refuse_faults([("mobile", 3.0), ("arm", 1.0), ("coordinator", 5.0)], ())
    with pytest.raises(ConfigurationError, match="does not inject hangs"):
        refuse_faults([], [("arm", 1.0)])
    with pytest.raises(ConfigurationError, match="hangs"):
        refuse_faults([], [("mobile", 3.0)])


class _SimCalls:
    """The arm's BusIO as the gantry's I/O uses it: records each call to the simulator and
    answers it with the next reading."""

    def __init__(self, answers):
        self.answers, self.calls = list(answers), []
        self.tick = _tick(7, [0, 0], t=30.0)

    def call(self, process, op, ack=True, **args):
        self.calls.append((process, op, ack, args))
        return self.answers.pop(0)


def _reading(t, x=0.1, tray=0.0):
    return m.GantryReading(t, np.array([x, 0.0, 0.05]), 0.0, tray)


def test_the_gantry_s_io_is_one_call_a_control_tick_and_reads_what_it_answered():
    from labkit.bus.row import BusGantryIO

    left, right = np.zeros((2, 3, 3), np.uint8), np.ones((2, 3, 3), np.uint8)
    bus = _SimCalls([_reading(0.01, 0.11, 0.2), m.StereoFrame(left, right, np.zeros(3)),
                     _reading(0.5, 0.12)])  # fmt: skip
    io = BusGantryIO(bus, dt=1 / 240)
    io.command_axes([0.11, 0.0, 0.05], 0.02)
    assert (io.time, io.stroke(), io.tray_weight()) == (0.01, 0.0, 0.2)
    ax = io.axes()
    ax[0] = 9.0  # a copy: the reading stays
    assert io.axes()[0] == 0.11 and len(bus.calls) == 1  # readings need no call
    got = io.capture_pair()
    assert got[0] is left and got[1] is right and io.time == 0.01  # no time passed
    io.wait(0.25)
    assert io.time == 0.5 and io.ticks == 1 + 60
    (_, op, ack, args), *_ = bus.calls
    assert (op, ack, args["stroke"]) == ("gantry_command", False, 0.02)  # no acks: the clock stands
    assert [c[1] for c in bus.calls] == ["gantry_command", "gantry_capture", "gantry_wait"]


def test_the_killed_arm_dies_at_its_first_gantry_tick_on_the_pick_s_clock(monkeypatch):
    import os

    from labkit.bus.row import BusGantryIO

    killed = []
    monkeypatch.setattr(os, "kill", lambda pid, sig: killed.append(pid))
    bus = _SimCalls([_reading(k / 240) for k in range(4)])
    io = BusGantryIO(bus, dt=0.5, die_at=31.0)
    io.t0 = 30.0  # the stop's time on the row's clock
    io.command_axes(np.zeros(3))  # at 30.0: alive
    io.command_axes(np.zeros(3))  # at 30.5
    assert killed == []
    io.command_axes(np.zeros(3))  # at 31.0: due
    assert killed == [os.getpid()]


class _Picks:
    """A picking world's stand-in: two picks at a stop, the summaries kept."""

    def __init__(self):
        from types import SimpleNamespace

        self.summaries, self.commanded = [], []
        self.io = SimpleNamespace(
            time=0.0, axes=lambda: np.zeros(3), stroke=lambda: 0.0, tray_weight=lambda: 0.0,
            command_axes=lambda axes, stroke: self.commanded.append(axes),
        )  # fmt: skip

    def stop_picks(self, pose, stop):
        for _ in range(2):
            self.summaries.append((yield))
        return ["a1", "a2"]


class _Hw:
    def __init__(self):
        from types import SimpleNamespace

        self.picker = _Picks()
        self.world = SimpleNamespace(pose=np.zeros(3))
        self.io = SimpleNamespace(time=42.0)
        self.begun = []
        self.bridge = SimpleNamespace(begin=self.begun.append, end=lambda attempts: attempts)


def test_the_picking_world_hands_a_restarted_arm_the_pick_it_was_in_and_the_stop_once():
    from labkit.bus.row import PickingService

    hw = _Hw()
    sim = PickingService(hw)
    first = sim.serve("stop", {"stop": 3, "call": 9})
    assert first["state"] == "attempt" and not first["resumed"] and hw.begun == [3]
    again = sim.serve("stop", {"stop": 3, "call": 9})  # a restarted arm, nothing commanded yet
    assert again["state"] == "attempt" and not again["resumed"]
    sim.serve("gantry_command", {"axes": np.ones(3), "stroke": None})
    again = sim.serve("stop", {"stop": 3, "call": 9})  # died with the gantry out: stow it
    assert again["resumed"] and hw.begun == [3]  # the stop began once
    with pytest.raises(BusError, match="in progress"):
        sim.serve("stop", {"stop": 4, "call": 10})
    assert not sim.serve("attempt", {"summary": "s1"})["resumed"]
    done = sim.serve("attempt", {"summary": "s2"})
    assert done == {"state": "done", "attempts": ["a1", "a2"], "t": 42.0}
    assert hw.picker.summaries == ["s1", "s2"]
    assert sim.serve("stop", {"stop": 3, "call": 9}) == done  # a replay after the stop's end
    assert hw.begun == [3] and hw.picker.summaries == ["s1", "s2"]  # nothing picked twice
    with pytest.raises(BusError, match="no pick in progress"):
        sim.serve("attempt", {"summary": "s3"})


def test_a_restarted_arm_stows_the_gantry_and_reports_the_pick_interrupted():
    from labkit.bus.row import BusGantryIO, arm_pick
    from labkit.sim.row.picking import INTERRUPTED, PickSummary

    class _Control:
        def __init__(self):
            self.did = []

        def stow(self, io):
            self.did.append(("stow", io.time))

        def pick(self, io):
            self.did.append(("pick", io.time))
            return PickSummary(True, None, 0.3)

    bus = _SimCalls([
        {"state": "attempt", "resumed": True, "reading": _reading(1.5)},
        {"state": "attempt", "resumed": False, "reading": _reading(0.0)},
        {"state": "done", "attempts": ["x", "y"], "t": 40.0},
    ])  # fmt: skip
    control = _Control()
    value = arm_pick(bus, BusGantryIO(bus, 1 / 240), control, m.Call("pick", 5, 7, {"stop": 2}))
    assert value == {"attempts": ["x", "y"], "t": 40.0, "stowed": True}
    assert control.did == [("stow", 1.5), ("pick", 0.0)]  # the next pick goes on afresh
    stop, first, second = bus.calls
    assert stop[1:] == ("stop", True, {"stop": 2, "call": 5})  # keyed by the coordinator's call
    assert first[3]["summary"].failure == INTERRUPTED and first[3]["summary"].t_motion_start == 1.5
    assert second[3]["summary"].success


@pytest.fixture(scope="module")
def row_map(tmp_path_factory):
    """The map of greenhouse seed 1's one 1 m row, as ``labkit map`` writes it (built once)."""
    from labkit.mobile.grid import save_map
    from labkit.sim.row.layout import RowLayout
    from labkit.sim.row.runs import run_mapping

    d = tmp_path_factory.mktemp("map")
    save_map(run_mapping(1, RowLayout(n_rows=1, row_length=1.0)).map, d)
    (d / "greenhouse.json").write_text(json.dumps({"seed": 1, "rows": 1, "length": 1.0}))
    return d


@pytest.mark.slow
@pytest.mark.sim
def test_the_row_as_four_processes_is_the_one_process_run_bit_for_bit(tmp_path, row_map):
    from labkit.bus.trace import read_trace
    from labkit.mobile.grid import load_map
    from labkit.sim.row.harvest import run_row

    one = run_row(1, length=1.0, map=load_map(row_map)).to_json()
    trace = tmp_path / "row.jsonl"
    r = subprocess.run(
        [sys.executable, "-m", "labkit", "row", "--seed", "1", "--length", "1", "--processes",
         "--json", "--trace", str(trace), "--map", str(row_map)],
        capture_output=True, text=True, timeout=RUN_TIMEOUT_S,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    (doc,) = r.stdout.splitlines()  # exactly one JSON document: no child's output leaked
    bus = json.loads(doc)
    assert (bus.pop("process_restarts"), bus.pop("bus_events")) == (0, [])
    for k in WALL:
        assert bus.pop(k) > 0 and one.pop(k) > 0
    assert one["completed"] and one["stops"] >= 1 and one["harvested"] >= 1  # it did something
    assert bus == one  # every figure, floats exactly: harvest, failures, errors, distance, time
    rows = read_trace(trace)
    assert {r["sender"] for r in rows} >= {"sim", "mobile", "arm", "coordinator"}
    drivers = {r["sender"] for r in rows if r["type"] == "TickAck" and r["body"]["action"] != "idle"
               and r["body"]["action"] != "wait"}  # fmt: skip
    assert drivers == {"mobile"}  # the mobile platform alone drives the clock
    for who in ("arm", "coordinator"):  # they stand idle until an event: woken at tick 0 only
        acks = [r["body"] for r in rows if r["type"] == "TickAck" and r["sender"] == who]
        assert acks and all(a["until"] == m.EVENT for a in acks)
        woken = [r["tick"] for r in rows if r["type"] == "RowTick" and who in r["body"]["wake"]]
        assert woken == [0]
    picks = [i for i, r in enumerate(rows) if r["key"] == "labkit/arm/call"
             and r["body"]["op"] == "pick"]  # fmt: skip
    assert len(picks) == one["stops"]
    for i in picks:
        k, seq = rows[i]["tick"], rows[i]["body"]["seq"]
        (end,) = [j for j, r in enumerate(rows) if r["key"] == "labkit/arm/reply"
                  and r["body"]["seq"] == seq]  # fmt: skip
        status = [r["body"] for r in rows[:i] if r["type"] == "BaseStatus"]
        assert status[-1]["k"] == k and status[-1]["brake"] and status[-1]["speed"] == 0.0
        during = rows[i:end]  # the clock stood and nothing drove while the arm picked
        assert not [r for r in during if r["type"] == "RowTick"]
        assert not [
            r for r in during if r["type"] == "TickAck" and r["body"]["action"] == "command"
        ]


@pytest.fixture(scope="module")
def mobile_killed(tmp_path_factory, row_map):
    """``labkit row --processes --kill mobile@T_MOBILE``: its JSON and its trace (run once)."""
    trace = tmp_path_factory.mktemp("kill") / "kill.jsonl"
    r = subprocess.run(
        [sys.executable, "-m", "labkit", "row", "--seed", "1", "--length", "1", "--processes",
         "--json", "--trace", str(trace), "--kill", f"mobile@{T_MOBILE}", "--map", str(row_map)],
        capture_output=True, text=True, timeout=RUN_TIMEOUT_S,
    )  # fmt: skip
    return r, trace


@pytest.mark.slow
@pytest.mark.sim
def test_a_killed_mobile_platform_is_restarted_relocalises_and_the_harvest_goes_on(mobile_killed):
    from labkit.bus.trace import read_trace
    from labkit.sim.row.world import CONTROL_DT

    t_kill = T_MOBILE  # along the first side, between two looks
    r, trace = mobile_killed
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["completed"] and out["harvested"] >= 1 and out["collisions"] == 0
    assert out["process_restarts"] == 1
    died, back = out["bus_events"]
    assert (died["process"], died["event"], back["event"]) == ("mobile", "died", "restarted")
    assert 0 <= died["k"] - math.floor(t_kill / CONTROL_DT) <= 3  # seen within 3 ticks
    assert back["k"] == died["k"]  # the clock stood while it restarted
    assert out["max_localisation_error_m"] < 0.05  # relocalised from its last belief
    rows = read_trace(trace)
    ticks = [r["body"]["k"] for r in rows if r["type"] == "RowTick"]
    assert len(ticks) == len(set(ticks))  # every tick stepped once: no command twice, none lost
    picks = [r["body"]["seq"] for r in rows if r["key"] == "labkit/arm/call"
             and r["body"]["op"] == "pick"]  # fmt: skip
    assert len(picks) == len(set(picks)) == out["stops"]  # every pick asked once


@pytest.mark.slow
@pytest.mark.sim
def test_a_killed_coordinator_is_restarted_rebuilds_its_state_and_the_harvest_is_the_same(
    tmp_path, row_map
):
    from labkit.bus.trace import read_trace
    from labkit.mobile.grid import load_map
    from labkit.sim.row.harvest import run_row
    from labkit.sim.row.world import CONTROL_DT

    t_kill = 20.0  # along the first side, between two looks
    trace = tmp_path / "kill.jsonl"
    r = subprocess.run(
        [sys.executable, "-m", "labkit", "row", "--seed", "1", "--length", "1", "--processes",
         "--json", "--trace", str(trace), "--kill", f"coordinator@{t_kill}", "--map",
         str(row_map)],
        capture_output=True, text=True, timeout=RUN_TIMEOUT_S,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    bus = json.loads(r.stdout)
    assert bus.pop("process_restarts") == 1
    died, back = bus.pop("bus_events")
    assert (died["process"], died["event"], back["event"]) == ("coordinator", "died", "restarted")
    assert died["k"] == back["k"]  # the clock stood while it restarted
    assert 0 <= died["k"] - math.floor(t_kill / CONTROL_DT) <= 1  # at the tick it died at
    # the coordinator stands idle while the base drives: its successor took the run up where it
    # was, so the harvest is the one-process run's, every figure
    one = run_row(1, length=1.0, map=load_map(row_map)).to_json()
    for k in WALL:
        assert bus.pop(k) > 0 and one.pop(k) > 0
    assert one["completed"] and one["harvested"] >= 1
    assert bus == one
    rows = read_trace(trace)
    ticks = [r["body"]["k"] for r in rows if r["type"] == "RowTick"]
    assert len(ticks) == len(set(ticks))  # every tick stepped once: no command twice, none lost
    picks = [r["body"]["args"]["call"] for r in rows if r["key"] == "labkit/sim/call"
             and r["body"]["op"] == "stop"]  # fmt: skip
    assert len(picks) == len(set(picks)) == one["stops"]  # every stop picked once
    legs = [r["body"]["args"]["leg"] for r in rows if r["key"] == "labkit/coordinator/call"
            and r["body"]["op"] == "next"]  # fmt: skip
    assert legs == list(range(len(legs)))  # each leg asked for once, in order


@pytest.mark.slow
@pytest.mark.sim
def test_the_counts_survive_a_restarted_platform_and_then_a_restarted_coordinator(
    row_map, mobile_killed
):
    from labkit.bus.row import COUNTS
    from labkit.mobile.grid import load_map
    from labkit.sim.row.harvest import run_row

    r = subprocess.run(
        [sys.executable, "-m", "labkit", "row", "--seed", "1", "--length", "1", "--processes",
         "--json", "--kill", f"mobile@{T_MOBILE}", "--kill", f"coordinator@{T_COORDINATOR}",
         "--map", str(row_map)],
        capture_output=True, text=True, timeout=RUN_TIMEOUT_S,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    bus = json.loads(r.stdout)
    assert bus["process_restarts"] == 2
    assert [(e["process"], e["event"]) for e in bus["bus_events"]] == [
        ("mobile", "died"), ("mobile", "restarted"),
        ("coordinator", "died"), ("coordinator", "restarted"),
    ]  # fmt: skip
    # the platform's counts, carried over its restart, outlive the coordinator's: the same as
    # with the platform's restart alone
    mobile = json.loads(mobile_killed[0].stdout)
    assert {k: bus[k] for k in COUNTS} == {k: mobile[k] for k in COUNTS}
    # and the one-process run's, but for the looks the new platform took again on the leg it
    # drove once more (it starts it from where it is: a real look, counted)
    one = run_row(1, length=1.0, map=load_map(row_map)).to_json()
    assert one["looks"] > 0 and one["sensed"] > 0  # counts to lose
    assert {k: bus[k] for k in COUNTS if k != "looks"} == {
        k: one[k] for k in COUNTS if k != "looks"
    }
    assert one["looks"] <= bus["looks"] <= one["looks"] + 2
    assert bus["completed"] and bus["harvested"] == one["harvested"]


@pytest.mark.slow
@pytest.mark.sim
def test_the_simulator_process_records_the_harvest_as_the_one_process_run_does(tmp_path, row_map):
    from labkit.sim.record import load_recording

    paths = {mode: tmp_path / f"{mode}.npz" for mode in ("one", "bus")}
    for mode, extra in (("one", []), ("bus", ["--processes"])):
        r = subprocess.run(
            [sys.executable, "-m", "labkit", "row", "--seed", "1", "--length", "1", "--json",
             "--map", str(row_map), "--record", str(paths[mode]), *extra],
            capture_output=True, text=True, timeout=RUN_TIMEOUT_S,
        )  # fmt: skip
        assert r.returncode == 0, r.stderr
    a, b = np.load(paths["one"]), np.load(paths["bus"])
    assert sorted(a.files) == sorted(b.files) and len(a["t"]) > 10
    for f in a.files:  # the world's frames (the sim's) and the belief and particles (the base's)
        if f != "meta":
            assert a[f].dtype == b[f].dtype and a[f].tobytes() == b[f].tobytes(), f
    ma, mb = json.loads(str(a["meta"])), json.loads(str(b["meta"]))
    ra, rb = ma.pop("result"), mb.pop("result")
    assert ma == mb  # the scene, the picks, the stops
    for k in WALL:  # the only timestamps
        assert ra.pop(k) > 0 and rb.pop(k) > 0
    assert ra == rb
    load_recording(paths["bus"])  # labkit view --replay reads it


@pytest.mark.slow
@pytest.mark.sim
def test_a_killed_arm_is_restarted_in_its_pick_stows_and_the_stop_s_picks_go_on(tmp_path, row_map):
    from labkit.bus.trace import read_trace

    t_kill = 38.8  # a second into the pick at the first stop (tick 1890, 37.8 s): tracking
    trace = tmp_path / "kill.jsonl"
    r = subprocess.run(
        [sys.executable, "-m", "labkit", "row", "--seed", "1", "--length", "1", "--processes",
         "--json", "--trace", str(trace), "--kill", f"arm@{t_kill}", "--map", str(row_map)],
        capture_output=True, text=True, timeout=RUN_TIMEOUT_S,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["completed"] and out["collisions"] == 0 and out["process_restarts"] == 1
    died, back = out["bus_events"]
    assert (died["process"], died["event"], back["event"]) == ("arm", "died", "restarted")
    assert back["k"] == died["k"]  # the clock stood while it restarted
    rows = read_trace(trace)
    (pick,) = [r["body"] for r in rows if r["key"] == "labkit/coordinator/call"
               and r["body"]["op"] == "pick"]  # fmt: skip
    to_arm = [r["body"]["seq"] for r in rows if r["key"] == "labkit/arm/call"
              and r["body"]["op"] == "pick"]  # fmt: skip
    assert len(to_arm) == 2 and len(set(to_arm)) == 1  # the same pick, sent again to the new arm
    stops = [r["body"]["args"]["call"] for r in rows if r["key"] == "labkit/sim/call"
             and r["body"]["op"] == "stop"]  # fmt: skip
    assert stops == to_arm  # the new arm asked the picking world where the stop stood
    summaries = [r["body"]["args"]["summary"] for r in rows if r["key"] == "labkit/sim/call"
                 and r["body"]["op"] == "attempt"]  # fmt: skip
    assert summaries[0]["failure"] == "interrupted"  # stowed by the successor
    assert summaries[1]["success"]  # and the stop's picks went on: the pepper was taken
    assert out["failures"] == {"interrupted": 1} and out["pick_attempts"] == len(summaries)
    assert out["harvested"] == sum(s["success"] for s in summaries) == 1  # counted once
    ticks = [r["body"]["k"] for r in rows if r["type"] == "RowTick"]
    assert len(ticks) == len(set(ticks))  # every tick stepped once


@pytest.mark.slow
@pytest.mark.sim
def test_the_arm_s_restart_outlives_a_later_coordinator_death_in_the_events(tmp_path, row_map):
    r = subprocess.run(
        [sys.executable, "-m", "labkit", "row", "--seed", "1", "--length", "1", "--processes",
         "--json", "--kill", "arm@38.8", "--kill", "coordinator@45", "--map", str(row_map)],
        capture_output=True, text=True, timeout=RUN_TIMEOUT_S,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["completed"] and out["process_restarts"] == 2
    seen = [(e["process"], e["event"]) for e in out["bus_events"]]
    # the arm's events, logged by the first coordinator, reach the report its successor makes
    assert seen == [("arm", "died"), ("arm", "restarted"),
                    ("coordinator", "died"), ("coordinator", "restarted")]  # fmt: skip


class _Gantry:
    """A greenhouse I/O's stand-in: axes and stroke that lag their set points, a load cell."""

    dt = 1 / 240

    def __init__(self):
        self.time, self._axes, self._stroke, self.log = 0.0, np.zeros(3), 0.0, []

    def axes(self):
        return self._axes.copy()

    def stroke(self):
        return self._stroke

    def tray_weight(self):
        return 0.1 * self.time

    def command_axes(self, axes, stroke=None):
        axes = np.asarray(axes, dtype=np.float64)
        self.log.append((axes.tolist(), stroke))
        self._axes = self._axes + 0.5 * (axes - self._axes)
        if stroke is not None:
            self._stroke += 0.5 * (stroke - self._stroke)
        self.time += self.dt


def test_a_move_played_by_the_simulator_s_driver_is_the_controller_s_own_tick_for_tick():
    from types import SimpleNamespace

    from labkit.bus.row import BusGantryIO, PickingService
    from labkit.sim.greenhouse.control import GantryController
    from labkit.sim.greenhouse.layout import DEFAULT_GREENHOUSE

    here = _Gantry()  # the controller on the world's own I/O (one process)
    ctrl = GantryController(here, DEFAULT_GREENHOUSE)
    seen_here = []
    ctrl.on_tick = lambda: seen_here.append((here.time, here.tray_weight()))
    moves = [ctrl.move_to([0.05, 0.02, 0.03]), ctrl.stroke_to(0.04)]

    world = _Gantry()  # the same world behind the simulator's driver
    sim = PickingService(SimpleNamespace(picker=SimpleNamespace(io=world)))

    class _Bus:
        calls = []

        def call(self, process, op, ack=True, **args):
            self.calls.append(op)
            return sim.serve(op, args)

    bus = _Bus()
    io = BusGantryIO(bus, _Gantry.dt)
    io.reading = sim.reading()
    remote = GantryController(io, DEFAULT_GREENHOUSE)
    seen = []
    remote.on_tick = lambda: seen.append((io.time, io.tray_weight()))
    got = [remote.move_to([0.05, 0.02, 0.03]), remote.stroke_to(0.04)]
    assert got == moves  # the same worst tracking error and duration, bit for bit
    assert world.log == here.log and seen == seen_here  # every set point, every monitor tick
    assert bus.calls == ["gantry_play", "gantry_play"] and io.ticks == len(here.log)
    assert remote.stroke_cmd == ctrl.stroke_cmd == 0.04
    np.testing.assert_array_equal(io.axes(), here.axes())
