"""labkit pick --processes: the pick as four processes on the bus, the same trial bit for bit."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

pytestmark = [pytest.mark.slow, pytest.mark.sim]

#: Seconds a run may take before the test calls it hung (each takes seconds).
RUN_TIMEOUT_S = 240
#: The fewest calibration views (the set-up phase is most of a run's time).
ARGS = ["pick", "--seed", "1", "--calibration-poses", "6", "--json"]


def _run(*extra: str) -> dict:
    r = subprocess.run(
        [sys.executable, "-m", "labkit", *ARGS, *extra],
        capture_output=True,
        text=True,
        timeout=RUN_TIMEOUT_S,
    )
    assert r.returncode == 0, r.stderr
    (doc,) = r.stdout.splitlines()  # exactly one JSON document: no child's output leaked
    return json.loads(doc)


def test_processes_end_in_the_same_physical_state_bit_for_bit():
    from labkit.bus.pick import run_pick, world_digest
    from labkit.sim.bench.rig import BenchRig

    with BenchRig(calibration_poses=6) as rig:
        one = rig.run_trial(1).to_json()
        digest = world_digest(rig.world)
    bus, extra = run_pick(1, calibration_poses=6)
    assert bus.pop("wall_time_s") > 0 and one.pop("wall_time_s") > 0
    assert bus["n_detections"] > 0  # a pick that did something
    assert bus == one  # every field (floats exactly) and every state at the same time
    assert extra["world_digest"] == digest  # every joint, finger and pepper to the last bit
    assert (extra["process_restarts"], extra["events"]) == (0, [])


def test_each_of_the_three_processes_killed_once_is_restarted_and_the_pick_goes_on(tmp_path):
    import math
    from collections import Counter

    from labkit.bus.trace import read_trace
    from labkit.sim.bench.rig import SETTLE_BEFORE_S
    from labkit.sim.client import TIME_STEP

    # the arm during the approach; the coordinator while the arm moves (the move it asked for
    # goes on, and its successor takes the pick over from the readings); the mobile platform
    # during the transport
    kills = [("arm", 1.0), ("coordinator", 2.0), ("mobile", 3.0)]
    trace = tmp_path / "kills.jsonl"
    out = _run(
        "--processes",
        "--trace",
        str(trace),
        *[a for role, t in kills for a in ("--kill", f"{role}@{t}")],
    )
    res, bus = out, {"process_restarts": out["process_restarts"], "events": out["bus_events"]}
    assert res["success"] and res["failure"] is None  # the pepper reached the bin: nothing lost
    assert res["target_to_station_s"] > 0
    assert bus["process_restarts"] == 3
    ev = bus["events"]
    for role, t_kill in kills:
        k_kill = math.ceil((t_kill - SETTLE_BEFORE_S) / TIME_STEP - 1e-9)  # its last tick
        died = [e for e in ev if e["process"] == role and e["event"] == "died"]
        back = [e for e in ev if e["process"] == role and e["event"] == "restarted"]
        assert len(died) == len(back) == 1
        assert 0 <= died[0]["k"] - k_kill <= 3  # seen within 3 ticks
        assert back[0]["k"] == died[0]["k"]  # the clock stood while it restarted
    replays = [e for e in ev if e["event"] == "replayed"]
    assert [e["process"] for e in replays] == ["arm"]  # the arm's interrupted call, sent once more
    assert replays[0]["op"].startswith("move_")
    # every call went out once, but the one replayed (twice); the coordinator's successor
    # numbered its calls apart from its predecessor's
    calls = Counter((r["key"], r["body"]["seq"]) for r in read_trace(trace) if r["type"] == "Call")
    twice = {key_seq for key_seq, n in calls.items() if n > 1}
    assert twice == {("labkit/arm/call", replays[0]["seq"])} and calls.most_common(1)[0][1] == 2


def test_a_coordinator_killed_while_the_arm_carries_the_pepper_is_followed_by_one_that_carries_on(
    tmp_path,
):
    from labkit.bus.pick import SEQ_BLOCK
    from labkit.bus.trace import read_trace

    trace = tmp_path / "carry.jsonl"
    out = _run("--processes", "--trace", str(trace), "--kill", "coordinator@3.0")
    assert out["success"] and out["process_restarts"] == 1
    ops = [
        r["body"]["op"]
        for r in read_trace(trace)
        if r["type"] == "Call" and r["body"]["seq"] > SEQ_BLOCK  # the successor's calls
    ]
    # the gripper was told to close and not to open since, and the fingers hold a pepper away
    # from the bin: it carries it on (no new picture, no new approach, no second close), then
    # releases it over the bin and goes home
    assert "capture" not in ops and "joints_along" not in ops
    assert ops.count("grip") == 1 and ops[-1] == "move_joints"


#: The pick's commands (the gripper's targets and the arm's moves), each once, in order.
PICK_COMMANDS = ["grip 0.060", "move_joints", "move_line", "grip 0.000", "move_line",
                 "move_joints", "grip 0.060", "move_joints"]  # fmt: skip


@pytest.mark.parametrize(
    "t_kill",
    [1.0, 2.5, 4.7],  # the approach's end (it descends), the grasp's wait, the way home
)
def test_a_coordinator_killed_at_any_phase_is_followed_by_one_that_commands_nothing_twice(
    tmp_path, t_kill
):
    import importlib.util
    from pathlib import Path

    spec = importlib.util.spec_from_file_location(
        "pick_takeover", Path(__file__).parents[2] / "benchmarks" / "pick_takeover.py"
    )
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    trace = tmp_path / "takeover.jsonl"
    out = _run("--processes", "--trace", str(trace), "--kill", f"coordinator@{t_kill}")
    assert out["process_restarts"] == 1 and [e["event"] for e in out["bus_events"]] == [
        "died", "restarted",
    ]  # fmt: skip
    assert out["success"] and out["failure"] is None  # as the unkilled run: delivered
    # every command the unkilled run sends, once each, none more (the successor went on from
    # what the gripper was told and where the tool is)
    assert bench.commands(trace) == PICK_COMMANDS


def test_a_hung_arm_is_seen_by_the_watchdog_killed_restarted_and_the_pick_goes_on():
    import math

    from labkit.sim.bench.rig import SETTLE_BEFORE_S
    from labkit.sim.client import TIME_STEP

    hang_timeout = 3.0  # small, so the test is cheap: a busy process is never hung (CPU time)
    out = _run("--processes", "--hang", "arm@1.0", "--hang-timeout", str(hang_timeout))
    assert out["success"] and out["failure"] is None  # the pepper reached the bin: nothing lost
    assert out["move_to_target_s"] > 0 and out["target_to_station_s"] > 0
    assert out["process_restarts"] == 1
    ev = out["bus_events"]
    k_hang = math.ceil((1.0 - SETTLE_BEFORE_S) / TIME_STEP - 1e-9)  # the tick it stopped at
    assert [(e["process"], e["event"]) for e in ev] == [
        ("arm", "hung"),
        ("arm", "restarted"),
        ("arm", "replayed"),
    ]
    hung, back, replay = ev
    assert hung["k"] == k_hang and back["k"] == hung["k"]  # the clock stood while it was stuck
    assert hung["no_progress_s"] >= hang_timeout
    assert replay["op"].startswith("move_")  # the interrupted call, sent once more
    assert out["watchdog"]["hang_timeout_s"] == hang_timeout


def test_the_simulator_process_records_the_pick_as_the_one_process_run_does(tmp_path):
    import numpy as np

    from labkit.sim.record import load_recording

    one, bus = tmp_path / "one.npz", tmp_path / "bus.npz"
    _run("--record", str(one))
    out = _run("--processes", "--record", str(bus))
    assert out["process_restarts"] == 0
    a, b = np.load(one), np.load(bus)
    assert sorted(a.files) == sorted(b.files) and len(a["t"]) > 10
    for f in a.files:
        if f != "meta":
            assert a[f].dtype == b[f].dtype and a[f].tobytes() == b[f].tobytes(), f
    ma, mb = json.loads(str(a["meta"])), json.loads(str(b["meta"]))
    ra, rb = ma.pop("result"), mb.pop("result")
    assert ma == mb  # the scene, the items
    assert ra.pop("wall_time_s") > 0 and rb.pop("wall_time_s") > 0  # the only timestamp
    assert ra == rb
    load_recording(bus)  # labkit view --replay reads it
