"""The launcher's watchdog: a process is hung when the clock waits for it and it shows no progress.

The watchdog is fed messages and times by the test (no zenoh, no processes, no wall clock), so
each decision is the rule's, not the machine's.
"""

from __future__ import annotations

import os

import numpy as np
import pytest

from labkit.bus import messages as m
from labkit.bus.pick import PARTICIPANTS, RESTARTABLE, run_pick
from labkit.bus.watchdog import Watchdog, main_thread_cpu_s
from labkit.errors import ConfigurationError

T = 10.0  # the hang timeout (s)
K = 40  # the tick the clock stands at


def _watchdog() -> Watchdog:
    return Watchdog(RESTARTABLE, PARTICIPANTS, timeout=T)


def _tick(wd: Watchdog, k: int, now: float) -> None:
    wd.observe(m.KEY_TICK, m.Tick(k, k / 240, np.zeros(6), np.zeros(2)), now)


def _ack(wd: Watchdog, p: str, k: int, action: str, now: float, seq: int = -1) -> None:
    wd.observe(m.key_ack(p), m.TickAck(p, k, action, seq), now)


def _arm_stops_at_tick(wd: Watchdog, now: float = 0.0) -> None:
    """Tick K: the mobile platform and the coordinator have answered, the arm has not."""
    _tick(wd, K, now)
    _ack(wd, "mobile", K, m.IDLE, now)
    _ack(wd, "coordinator", K, m.WAIT, now, seq=7)


def test_a_process_the_clock_waits_for_with_no_progress_is_hung_after_the_timeout_once():
    wd = _watchdog()
    _arm_stops_at_tick(wd, now=100.0)
    assert wd.waited_on() == {"arm"}
    assert wd.hung(100.0 + T - 0.01) == []
    assert wd.hung(100.0 + T) == [("arm", T)]
    assert wd.hung(100.0 + 2 * T) == []  # told once, until it is started again
    wd.started("arm", 100.0 + 2 * T)
    assert wd.hung(100.0 + 3 * T - 0.01) == []  # the new process has a timeout of its own
    assert wd.hung(100.0 + 3 * T) == [("arm", T)]


def test_heartbeats_are_progress_and_a_count_that_stands_is_not():
    wd = _watchdog()
    _arm_stops_at_tick(wd, now=0.0)
    for n, now in enumerate(np.arange(1.0, 4 * T, 0.25 * T), start=1):
        wd.observe(m.key_heartbeat("arm"), m.Heartbeat("arm", n), now)  # its main loop turns
        assert wd.hung(now + 0.9 * T) == []
    last = now
    # a beat that repeats the count (a side thread beating for a stuck main loop) shows nothing
    wd.observe(m.key_heartbeat("arm"), m.Heartbeat("arm", n), last + 0.5 * T)
    assert [p for p, _ in wd.hung(last + T)] == ["arm"]


def test_a_busy_main_thread_is_progress_and_an_idle_one_is_not():
    wd = _watchdog()
    _arm_stops_at_tick(wd, now=0.0)
    cpu = 3.0
    for now in np.arange(0.5 * T, 5 * T, 0.5 * T):  # a long first plan: CPU time grows
        cpu += 0.01
        wd.busy("arm", cpu, now)
        assert wd.hung(now) == []
    stuck = now
    for now in np.arange(stuck + 0.5 * T, stuck + T, 0.1 * T):  # then its main thread sleeps
        wd.busy("arm", cpu, now)
        assert wd.hung(now) == []
    wd.busy("arm", None, stuck + T)  # an unknown reading is no evidence either way
    assert wd.hung(stuck + T) == [("arm", pytest.approx(T))]


def test_a_quiet_process_is_not_hung_while_the_clock_waits_for_another():
    wd = _watchdog()
    _tick(wd, K, 0.0)
    wd.observe(m.key_call("arm"), m.Call("move_line", 7, K - 30), 0.0)  # the arm serves a move
    _ack(wd, "arm", K, m.COMMAND, 0.0, seq=7)  # it drove tick K: its part is done
    _ack(wd, "coordinator", K, m.WAIT, 0.0, seq=7)
    # the mobile platform has not answered (it died, and its restart takes long)
    assert wd.waited_on() == {"mobile"}
    wd.started("mobile", 1.0)
    assert wd.hung(1.0 + 5 * T) == [("mobile", 5 * T)]  # the arm, quiet as long, is not hung


def test_a_callee_is_waited_for_from_the_call_on_not_before():
    wd = _watchdog()
    _tick(wd, K, 0.0)
    for p, action in (("arm", m.IDLE), ("mobile", m.IDLE), ("coordinator", m.WAIT)):
        _ack(wd, p, K, action, 0.0, seq=6)
    assert wd.waited_on() == set()  # every answer in, none drives: the coordinator computes
    assert wd.hung(100.0) == []
    wd.observe(m.key_call("arm"), m.Call("joints_for", 8, K), 100.0)  # now the tick is the arm's
    assert wd.waited_on() == {"arm"}
    assert wd.hung(100.0 + T - 0.01) == []  # its quiet 100 s before the call do not count
    wd.observe(m.key_reply("arm"), m.Reply(8, K, None), 100.0 + T - 0.01)  # answered in time
    assert wd.waited_on() == set() and wd.hung(100.0 + 5 * T) == []
    wd.observe(m.key_call("arm"), m.Call("move_joints", 9, K), 200.0)
    assert wd.hung(200.0 + T) == [("arm", T)]  # a plan that never ends, using no CPU: hung


def test_a_tick_that_is_driven_waits_for_nobody_and_no_tick_yet_for_nobody():
    wd = _watchdog()
    assert wd.waited_on() == set() and wd.hung(1e6) == []  # power-up, calibration: no clock yet
    _tick(wd, K, 0.0)
    wd.observe(m.key_call("arm"), m.Call("move_joints", 7, K), 0.0)
    for p, action in (("arm", m.COMMAND), ("mobile", m.IDLE), ("coordinator", m.WAIT)):
        _ack(wd, p, K, action, 0.0, seq=7)
    assert wd.waited_on() == set()  # the simulator steps
    assert wd.hung(5 * T) == []
    _ack(wd, "arm", K + 1, m.COMMAND, 5 * T, seq=7)  # an answer seen before its tick: the
    assert wd.waited_on() == set()  # clock has stepped past K (the arm is not waited for)
    _tick(wd, K + 1, 5 * T)
    # the mobile platform and the coordinator have not answered K + 1 yet
    assert wd.waited_on() == {"mobile", "coordinator"}


def test_the_main_threads_cpu_time_is_read_and_grows_while_it_computes():
    before = main_thread_cpu_s(os.getpid())
    assert isinstance(before, float) and before > 0.0
    x = 0
    while main_thread_cpu_s(os.getpid()) == before:  # a tick of the kernel's clock at most
        x += sum(range(1000))
    assert main_thread_cpu_s(os.getpid()) > before
    assert main_thread_cpu_s(2**22 + 1) is None  # above Linux's largest pid: no such process


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"hang": [("sim", 1.0)]}, "cannot hang the sim"),
        ({"kill": [("arm", 1.0)], "hang": [("arm", 2.0)]}, "one fault per run"),
        ({"hang_timeout": 0.0}, "hang timeout"),
        ({"hang_timeout": float("nan")}, "hang timeout"),
        ({"hang_timeout": 30.5, "step_timeout": 60.0}, "half the step timeout"),
    ],
)
def test_run_pick_refuses_a_fault_or_hang_timeout_that_cannot_be_before_it_starts(kwargs, match):
    with pytest.raises(ConfigurationError, match=match):
        run_pick(1, **kwargs)


def test_the_command_lines_default_and_bound_are_the_launchers():
    from labkit.bus import pick, watchdog
    from labkit.sim import cli

    assert cli.HANG_TIMEOUT_S == watchdog.HANG_TIMEOUT_S
    assert cli.MAX_HANG_TIMEOUT_S == pick.STEP_TIMEOUT_S / 2
    assert cli.KILLABLE == pick.RESTARTABLE  # --kill/--hang name what the launcher restarts


def test_the_death_the_watchdog_caused_is_told_as_a_hang_and_nothing_else_changes():
    from labkit.bus.pick import _hung_events

    events = [
        {"process": "mobile", "event": "died", "k": 9, "t": 0.5},
        {"process": "mobile", "event": "restarted", "k": 9, "t": 0.5},
        {"process": "arm", "event": "died", "k": 40, "t": 1.0},
        {"process": "arm", "event": "restarted", "k": 40, "t": 1.0},
        {"process": "arm", "event": "replayed", "op": "move_joints", "seq": 7},
    ]
    out = _hung_events(events, {"arm": 3.02})
    assert out[2] == {"process": "arm", "event": "hung", "k": 40, "t": 1.0, "no_progress_s": 3.02}
    assert out[:2] + out[3:] == events[:2] + events[3:]  # the killed mobile platform still died
    assert events[2]["event"] == "died"  # the coordinator's list is left as it was


def test_standing_answers_wait_for_nobody_until_a_tick_wakes_their_process():
    wd = _watchdog()
    wd.observe(m.key_call("arm"), m.Call("move_joints", 7, K - 30), 0.0)
    wd.observe(m.key_ack("mobile"), m.TickAck("mobile", 0, m.IDLE, until=m.EVENT), 0.0)
    wd.observe(
        m.key_ack("coordinator"), m.TickAck("coordinator", K - 30, m.WAIT, 7, until=m.EVENT), 0.0
    )
    wd.observe(m.key_ack("arm"), m.TickAck("arm", K - 30, m.PLAY, 7, until=m.EVENT), 0.0)
    _tick(wd, K, 0.0)  # a summary tick: the simulator plays the arm's segment on its own
    assert wd.waited_on() == set() and wd.hung(5 * T) == []
    # the segment stops: the tick wakes the arm, whose answer no longer stands
    wd.observe(m.KEY_TICK, m.Tick(K + 5, (K + 5) / 240, np.zeros(6), np.zeros(2), ("arm",)), 5 * T)
    assert wd.waited_on() == {"arm"}
    assert wd.hung(6 * T) == [("arm", T)]
    # an answer bounded by a time stops standing at the first tick at or after it
    wd = _watchdog()
    wd.observe(m.key_ack("arm"), m.TickAck("arm", 0, m.IDLE, until=m.EVENT, until_t=0.5), 0.0)
    for p in ("mobile", "coordinator"):
        wd.observe(m.key_ack(p), m.TickAck(p, 0, m.IDLE, until=m.EVENT), 0.0)
    wd.observe(m.KEY_TICK, m.Tick(119, 119 / 240, np.zeros(6), np.zeros(2)), 0.0)
    assert wd.waited_on() == set()
    wd.observe(m.KEY_TICK, m.Tick(120, 120 / 240, np.zeros(6), np.zeros(2), ("arm",)), 0.0)
    assert wd.waited_on() == {"arm"}


def test_the_step_log_tells_each_step_and_each_dropped_answer_by_the_wall_clock(
    tmp_path, monkeypatch
):
    from types import SimpleNamespace

    from labkit.bus.watchdog import STEP_LOG_ENV, StepLog

    def step(driver):
        server.k += 1

    server = SimpleNamespace(k=0, acks={"arm": object()})
    server._step, server._drop = step, lambda p: server.acks.pop(p, None)
    monkeypatch.delenv(STEP_LOG_ENV, raising=False)
    assert StepLog.attach(server) is None  # kept only for a benchmark
    path = tmp_path / "steps.npz"
    monkeypatch.setenv(STEP_LOG_ENV, str(path))
    log = StepLog.attach(server)
    server._step(None)
    assert path.with_suffix(".started").exists()  # the clock's first step
    server._step(None)
    server._drop("arm")
    server._drop("arm")  # dropped already: not a death seen again
    log.token("arm", False)
    log.token("arm", True)
    log.save()
    z = np.load(path)
    assert z["steps"][:, 1].tolist() == [1, 2] and np.all(np.diff(z["steps"][:, 0]) >= 0)
    assert z["drops"][:, 1].tolist() == [2] and z["who"].tolist() == ["arm"]
    assert z["drops"][0, 0] >= z["steps"][-1, 0]
    assert z["gone"].tolist() == ["arm"] and len(z["tokens"]) == 1
