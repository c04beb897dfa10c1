"""labkit.bus.lockstep: the clock steps once per tick, when every process has answered."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from labkit.bus import messages as m
from labkit.bus.lockstep import BusIO, LockstepServer
from labkit.bus.node import Node, free_ports
from labkit.errors import BusError

pytestmark = [pytest.mark.slow]  # zenoh sessions on the loopback: seconds

DT = 1 / 240


class FakeIO:
    """A rig's I/O that records what it is told (no physics)."""

    dt = DT

    def __init__(self):
        self.steps = 0
        self.log = []

    @property
    def time(self):
        return self.steps * DT

    def joints(self):
        return np.full(6, float(self.steps))

    def fingers(self):
        return np.zeros(2)

    def command(self, q, qd=None):
        self.log.append(("command", self.steps, float(q[0])))
        self.steps += 1

    def wait(self, seconds):
        self.log.append(("hold", self.steps))
        self.steps += int(round(seconds / DT))

    def grip(self, opening):
        self.log.append(("grip", self.steps, opening))


@pytest.fixture
def bus():
    ports = free_ports(3)
    nodes = [
        Node(n, ports[i], ports[:i] + ports[i + 1 :])
        for i, n in enumerate(("sim", "arm", "mobile"))
    ]
    yield nodes
    for n in nodes:
        n.close()


def _all_up(sim, *others):
    """As the processes do: each announces itself once subscribed; the simulator waits for all
    (so each has its subscriptions known before the first tick)."""
    sim.watch_alive()
    for n in others:
        n.announce()
    sim.wait_alive([n.name for n in others], timeout=20)


def _serve(server, out):
    try:
        out.append(server.run())
    except Exception as exc:  # noqa: BLE001 - handed to the test
        out.append(exc)


def test_each_tick_steps_once_with_its_drivers_command(bus):
    sim, arm, mobile = bus
    io = FakeIO()
    server = LockstepServer(sim, io, ("arm", "mobile"), timeout=20)
    arm_io, mob_io = BusIO(arm, DT, 20), BusIO(mobile, DT, 20)
    _all_up(sim, arm, mobile)
    out = []
    t = threading.Thread(target=_serve, args=(server, out))
    t.start()

    def idle():  # the mobile platform answers every tick
        try:
            while True:
                mob_io.next_tick()
                mob_io.ack(m.IDLE)
        except BusError:
            pass

    threading.Thread(target=idle, daemon=True).start()
    arm_io.next_tick()
    seen = []
    for i in range(5):
        seen.append(arm_io.joints()[0])
        arm_io.command(np.full(6, 10.0 + i))
    arm_io.grip(0.01)  # a call within the tick: no step
    arm_io.wait(2 * DT)
    arm.put(m.KEY_PICK_DONE, m.PickDone(None))
    t.join(20)
    assert out and out[0] == m.PickDone(None)
    assert seen == [0.0, 1.0, 2.0, 3.0, 4.0]  # the readings of each tick, in order
    assert io.log == [
        *[("command", i, 10.0 + i) for i in range(5)],
        ("grip", 5, 0.01),
        ("hold", 5),
        ("hold", 6),
    ]


def test_two_drivers_at_once_are_a_protocol_error(bus):
    sim, arm, mobile = bus
    server = LockstepServer(sim, FakeIO(), ("arm", "mobile"), timeout=20)
    ios = [BusIO(arm, DT, 20), BusIO(mobile, DT, 20)]
    _all_up(sim, arm, mobile)
    out = []
    t = threading.Thread(target=_serve, args=(server, out))
    t.start()
    for io in ios:
        io.next_tick()
        io.ack(m.HOLD)
    t.join(20)
    assert isinstance(out[0], BusError) and "driven by" in str(out[0])


def test_free_ports_are_below_the_ephemeral_range_and_distinct_from_call_to_call():
    from labkit.bus.node import _ephemeral_low

    a, b = free_ports(5), free_ports(5)
    assert len(set(a + b)) == 10  # two runs started side by side in one process
    assert all(1024 <= p < _ephemeral_low() for p in a + b)  # no outgoing connection takes them
