"""Standing answers (schema 3): the simulator steps every tick all answers stand for with no
message, plays a segment with the controller's own tracking check, and stands at once for a
process whose answer stops standing (its segment's end, its time bound, its death).

Scripted with a node that hands the simulator a fixed list of messages (no zenoh: what happens
is the protocol's, not the scheduler's).
"""

from __future__ import annotations

import numpy as np

from labkit.bus import messages as m
from labkit.bus.lockstep import SUMMARY_TICKS, LockstepServer
from labkit.sim.bench.controller import Playback, play

DT = 1 / 240
PARTICIPANTS = ("arm", "mobile", "coordinator")


class TrackingIO:
    """A rig's I/O whose joints lag the target by ``lag(step)`` rad (no physics)."""

    dt = DT

    def __init__(self, lag=lambda step: 0.0):
        self.steps = 0
        self.q = np.zeros(6)
        self.lag = lag
        self.log: list = []

    @property
    def time(self):
        return self.steps * DT

    def joints(self):
        return self.q + self.lag(self.steps)

    def fingers(self):
        return np.zeros(2)

    def command(self, q, qd=None):
        self.log.append(("command", self.steps, float(q[0])))
        self.q = np.asarray(q, dtype=np.float64).copy()
        self.steps += 1

    def wait(self, seconds):
        self.log.append(("hold", self.steps))
        self.steps += int(round(seconds / DT))


class ScriptedNode:
    """What LockstepServer uses of a Node: ``receive`` hands out the script's messages in order
    and then the coordinator's PickDone; ``alive`` is every participant until ``dies`` says
    one is gone (``dies(steps) -> set``)."""

    name = "sim"
    watching_alive = True

    def __init__(self, script, io, dies=lambda steps: set()):
        self.script = list(script)
        self.io, self.dies = io, dies
        self.sent: list = []

    def subscribe(self, key, callback=None):
        pass

    def put(self, key, msg):
        self.sent.append((key, msg))

    def pending(self):
        return False

    def alive(self):
        return set(PARTICIPANTS) - self.dies(self.io.steps)

    def receive(self, match, timeout=None):
        if self.script:
            return "labkit/x", self.script.pop(0)
        return m.KEY_PICK_DONE, m.PickDone(None)

    def ticks(self):
        return [(t.k, list(t.wake), t.played) for key, t in self.sent if isinstance(t, m.Tick)]


def _stand(k: int, **bounds):
    return [
        m.TickAck("mobile", k, m.IDLE, until=m.EVENT, **bounds),
        m.TickAck("coordinator", k, m.WAIT, 7, until=m.EVENT),
    ]


def _segment(n: int) -> np.ndarray:
    return np.linspace(0.0, 1.0, n)[:, None] * np.ones(6)


def test_a_segment_is_played_without_messages_and_wakes_its_process_at_its_end():
    io = TrackingIO()
    q = _segment(SUMMARY_TICKS + 6)
    play_ack = m.TickAck("arm", 0, m.PLAY, 7, q, None, m.EVENT, path_tol=0.1)
    node = ScriptedNode([*_stand(0), play_ack], io)
    server = LockstepServer(node, io, PARTICIPANTS, timeout=1.0)
    server.run()
    assert (server.stepped, server.free_ticks) == (len(q), len(q) - 2)  # ticks 0 and 24 told
    assert [c[2] for c in io.log] == q[:, 0].tolist()  # every target once, in order
    n = len(q)
    played = {"process": "arm", "seq": 7, "n": n, "worst": 0.0, "last": 0.0}
    # tick 0 (nobody has answered), one summary, and the tick after the segment (the arm's)
    assert node.ticks() == [
        (0, sorted(PARTICIPANTS), None),
        (SUMMARY_TICKS, [], None),
        (n, ["arm"], played),
    ]


def test_the_simulator_stops_a_segment_where_the_in_process_controller_does_bit_for_bit():
    def lag(step):  # the arm falls behind from step 9 on (it hit something)
        return 0.0 if step < 9 else 0.02 * (step - 8) + 1e-3 * np.arange(6)

    q = _segment(40)
    here = play(TrackingIO(lag), Playback(q, None, path_tol=0.1))
    io = TrackingIO(lag)
    node = ScriptedNode(
        [*_stand(0), m.TickAck("arm", 0, m.PLAY, 7, q, None, m.EVENT, path_tol=0.1)], io
    )
    LockstepServer(node, io, PARTICIPANTS, timeout=1.0).run()
    k, wake, played = node.ticks()[-1]
    assert here.n < len(q) and here.last > 0.1  # tracking lost before the end
    assert (k, wake) == (here.n, ["arm"])  # the arm is woken at the tick after
    assert (played["n"], played["worst"], played["last"]) == (here.n, here.worst, here.last)
    # settling: a goal tolerance stops it at the first error at or below it
    settle = Playback(np.ones((30, 6)), None, goal_tol=2e-3)
    assert play(TrackingIO(lambda s: 0.5**s), settle).n == 9  # 0.5**9 < 2e-3 < 0.5**8


def test_a_process_whose_token_goes_has_its_answer_dropped_and_the_clock_stands():
    io = TrackingIO()
    hold = m.TickAck("coordinator", 0, m.HOLD, until=100)
    node = ScriptedNode(
        [
            m.TickAck("mobile", 0, m.IDLE, until=m.EVENT),
            m.TickAck("arm", 0, m.IDLE, until=m.EVENT),
            hold,
        ],
        io,
        dies=lambda steps: {"mobile"} if steps >= 5 else set(),
    )
    LockstepServer(node, io, PARTICIPANTS, timeout=1.0).run()
    assert io.steps == 5  # it stood at the first tick after the token went
    assert node.ticks()[-1] == (5, ["mobile"], None)


def test_an_answer_bounded_by_a_time_wakes_its_process_at_the_first_tick_at_or_after_it():
    io = TrackingIO()
    node = ScriptedNode(
        [*_stand(0, until_t=10 * DT - 1e-9), m.TickAck("arm", 0, m.HOLD, until=m.EVENT)], io
    )
    LockstepServer(node, io, PARTICIPANTS, timeout=1.0).run()
    assert io.steps == 10 and node.ticks()[-1] == (10, ["mobile"], None)


class CountingNode(ScriptedNode):
    """A ScriptedNode that counts its tokens' changes, as a zenoh Node does
    (:attr:`labkit.bus.node.Node.alive_changes`): the clock reads :meth:`alive` only when the
    count moves."""

    @property
    def alive_changes(self):
        return len(set(PARTICIPANTS) - self.alive())


def test_a_token_that_goes_during_a_free_run_stands_the_clock_at_the_next_tick():
    io = TrackingIO()
    script = [*_stand(0), m.TickAck("arm", 0, m.HOLD, until=100)]
    node = CountingNode(script, io, dies=lambda steps: {"mobile"} if steps >= 7 else set())
    LockstepServer(node, io, PARTICIPANTS, timeout=1.0).run()
    assert io.steps == 7 and node.ticks()[-1] == (7, ["mobile"], None)


class CallNode:
    """What BusIO uses of a Node, for a process that is sent no tick (only what it puts is
    recorded; a receive would be a tick it waits for in vain)."""

    name = "arm"

    def __init__(self):
        self.sent: list = []

    def subscribe(self, key, callback=None):
        pass

    def put(self, key, msg):
        self.sent.append((key, msg))

    def receive(self, match, timeout):
        raise AssertionError("the callee waited for a tick its call carried")


def test_a_callee_takes_the_tick_its_call_was_made_at_from_the_call():
    from labkit.bus.lockstep import BusIO

    io = BusIO(CallNode(), DT, timeout=1.0)
    tick = m.Tick(7, 7 * DT, np.arange(6.0), np.zeros(2), ("coordinator",))
    call = m.Call("tool_pose", 3, 7, {}, tick)
    io.see(call)
    io.reach_tick(call.k)
    assert io.tick.k == 7 and io.joints().tolist() == [0.0, 1.0, 2.0, 3.0, 4.0, 5.0]


def test_an_idle_answer_that_stands_is_not_sent_again_but_one_after_a_move_is():
    from labkit.bus.lockstep import BusIO

    io = BusIO(CallNode(), DT, timeout=1.0)
    io.tick = m.Tick(7, 7 * DT, np.zeros(6), np.zeros(2), ("arm",))

    def acks():
        return [msg for _, msg in io.node.sent if isinstance(msg, m.TickAck)]

    io.idle()
    io.idle()  # a call that took no time: the answer stands
    assert [(a.k, a.action, a.until) for a in acks()] == [(7, m.IDLE, m.EVENT)]
    io.tick = m.Tick(9, 9 * DT, np.zeros(6), np.zeros(2), ())
    io.idle()  # it stands for tick 9, too
    assert len(acks()) == 1
    io.ack(m.PLAY, 3, _segment(4), None, m.EVENT, 0.1, None)  # a move's segment
    io.tick = m.Tick(13, 13 * DT, np.zeros(6), np.zeros(2), ("arm",))
    io.idle()  # after it, idle is said again
    assert [(a.k, a.action) for a in acks()][1:] == [(9, m.PLAY), (13, m.IDLE)]


class ReplyingNode(CallNode):
    """A CallNode whose every call is answered at once (a call that takes no time)."""

    name = "coordinator"

    def receive(self, match, timeout):
        call = [msg for _, msg in self.sent if isinstance(msg, m.Call)][-1]
        reply = m.Reply(call.seq, call.k, None)
        assert match(m.key_reply("sim"), reply)
        return m.key_reply("sim"), reply

    def next_seq(self):
        return len(self.sent) + 1


def test_a_wait_that_stands_at_its_tick_is_not_sent_again_for_the_next_call():
    from labkit.bus.lockstep import BusIO

    io = BusIO(ReplyingNode(), DT, timeout=1.0)
    io.tick = m.Tick(7, 7 * DT, np.zeros(6), np.zeros(2), ("coordinator",))

    def acks():
        return [(msg.k, msg.action) for _, msg in io.node.sent if isinstance(msg, m.TickAck)]

    io.grip(0.05)
    io.grip(0.02)  # the same tick: the first call's wait stands for it
    assert acks() == [(7, m.WAIT)]
    assert [msg.op for _, msg in io.node.sent if isinstance(msg, m.Call)] == ["grip", "grip"]
    io.ack(m.HOLD, -1, until=7)
    io.tick = m.Tick(8, 8 * DT, np.zeros(6), np.zeros(2), ("coordinator",))
    io.grip(0.05)  # a later tick: said again
    assert acks() == [(7, m.WAIT), (7, m.HOLD), (8, m.WAIT)]


class SubscribingNode(CallNode):
    def __init__(self):
        super().__init__()
        self.keys: list = []

    def subscribe(self, key, callback=None):
        self.keys.append(key)


def test_a_process_that_never_calls_the_simulator_is_not_sent_its_replies():
    from labkit.bus.lockstep import BusIO

    caller, callee = SubscribingNode(), SubscribingNode()
    BusIO(caller, DT, timeout=1.0)
    BusIO(callee, DT, timeout=1.0, calls_sim=False)  # the arm: its camera frames go elsewhere
    assert m.key_reply("sim") in caller.keys and m.key_reply("sim") not in callee.keys
    assert m.key_ticks_for("arm") in callee.keys
