"""BusIO's supervision of a death: the tick the clock stands at is answered first (unless this
process's standing answer covers it).

A dead process's token and the tick it died at travel on different connections, so the death
can reach the coordinator before that tick does. Scripted with a node that delivers the
messages in either order (no zenoh: the order is the test's, not the scheduler's).
"""

from __future__ import annotations

import numpy as np
import pytest

from labkit.bus import messages as m
from labkit.bus.lockstep import BusIO
from labkit.bus.node import ProcessDied

DT = 1 / 240


def _tick(k: int, wake=()) -> m.Tick:
    return m.Tick(k, k * DT, np.zeros(6), np.zeros(2), tuple(wake))


class ScriptedNode:
    """What BusIO uses of a :class:`labkit.bus.node.Node`, over a scripted inbox: ``receive``
    hands out the first matching message, raising an exception where it comes first (as a
    Node does); the simulator answers ``tick`` calls with the tick it stands at; the arm
    answers a call once it has been sent twice (the replay after its restart)."""

    name = "coordinator"

    def __init__(self, inbox, clock_k: int):
        self.inbox = list(inbox)
        self.clock_k = clock_k
        self.sent: list = []
        self._seq = 0

    def subscribe(self, key, callback=None):
        pass

    def next_seq(self):
        self._seq += 1
        return self._seq

    def put(self, key, msg):
        self.sent.append((key, msg))
        if isinstance(msg, m.Call) and key == m.key_call("sim") and msg.op == "tick":
            t = _tick(self.clock_k)
            value = {"k": t.k, "t": t.t, "joints": t.joints, "fingers": t.fingers}
            self.inbox.append((m.key_reply("sim"), m.Reply(msg.seq, self.clock_k, value)))
        if isinstance(msg, m.Call) and key == m.key_call("arm"):
            if sum(k == key for k, _ in self.sent) == 2:  # the replay reaches the new arm
                self.inbox.append((m.key_reply("arm"), m.Reply(msg.seq, self.clock_k, "moved")))

    def receive(self, match, timeout=None):
        for i, (key, msg) in enumerate(self.inbox):
            if isinstance(msg, Exception):
                del self.inbox[i]
                raise msg
            if match(key, msg):
                del self.inbox[i]
                return key, msg
        raise AssertionError(f"the coordinator waits for a message the script lacks: {self.sent}")

    def acks(self):
        return [(a.k, a.action) for key, a in self.sent if isinstance(a, m.TickAck)]


@pytest.mark.parametrize("death_first", [True, False], ids=["death-first", "tick-first"])
def test_a_death_is_supervised_at_once_while_this_process_waits_on_a_standing_answer(death_first):
    j = 40  # the coordinator waits on its call from tick j on (its answer stands); the arm dies
    dead = [("labkit/alive/arm", ProcessDied("arm"))]
    tick = [(m.KEY_TICK, _tick(j + 1))]  # a tick that does not wake the coordinator
    node = ScriptedNode(dead + tick if death_first else tick + dead, clock_k=j + 1)
    io = BusIO(node, DT, timeout=1.0)
    io.tick = _tick(j)
    seen = []

    def supervisor(process, now):
        seen.append((process, now["k"], node.acks()))

    io.supervisor = supervisor
    assert io.call("arm", "move_joints", q_goal=np.zeros(6)) == "moved"
    # supervised once, at the tick the clock stands at, which the standing answer covers
    assert seen == [("arm", j + 1, [(j, m.WAIT)])]
    assert node.sent[1][1].until == m.EVENT
    clocks = [c for key, c in node.sent if key == m.key_call("sim")]
    assert [c.args for c in clocks] == [{"dead": "arm"}]  # the clock is told who died
    calls = [c for key, c in node.sent if key == m.key_call("arm")]
    assert len(calls) == 2 and calls[0] == calls[1]  # the same call (same seq) sent again
    assert io.tick.k == j + 1  # the reply's tick, taken


@pytest.mark.parametrize("death_first", [True, False], ids=["death-first", "tick-first"])
def test_a_death_is_supervised_after_the_tick_that_wakes_this_process_is_answered(death_first):
    j = 40  # the coordinator holds through tick j and is woken at j + 1; the mobile dies there
    dead = [("labkit/alive/mobile", ProcessDied("mobile"))]
    tick = [(m.KEY_TICK, _tick(j + 1, wake=["coordinator", "mobile"]))]
    node = ScriptedNode(dead + tick if death_first else tick + dead, clock_k=j + 1)
    io = BusIO(node, DT, timeout=1.0)
    io.tick = _tick(j)
    seen = []
    io.supervisor = lambda process, now: seen.append((process, now["k"], node.acks()))
    io.ack(m.HOLD)  # tick j only
    assert io.next_tick().k == j + 1
    assert seen == []  # not yet: this process has not answered the tick the clock stands at
    io.ack(m.HOLD)
    node.inbox.append((m.KEY_TICK, _tick(j + 2, wake=["coordinator"])))
    assert io.next_tick().k == j + 2
    assert seen == [("mobile", j + 1, [(j, m.HOLD), (j + 1, m.HOLD)])]


def test_a_death_while_the_clock_waits_on_this_process_is_supervised_at_once():
    j = 40  # the coordinator drives (holds) and waits for tick j + 1, which cannot come
    node = ScriptedNode([("labkit/alive/mobile", ProcessDied("mobile"))], clock_k=j)
    io = BusIO(node, DT, timeout=1.0)
    io.tick = _tick(j)
    seen = []
    io.supervisor = lambda process, now: (
        seen.append((process, now["k"])),
        # restarted, it answers: the clock steps, and wakes this process
        node.inbox.append((m.KEY_TICK, _tick(j + 1, wake=["coordinator"]))),
    )
    assert io.next_tick().k == j + 1
    assert seen == [("mobile", j)]
