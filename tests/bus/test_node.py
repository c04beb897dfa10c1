"""labkit.bus.node: two sessions on the loopback talk; a closed one's token goes."""

from __future__ import annotations

import numpy as np
import pytest

from labkit.bus import messages as m
from labkit.bus.node import Node, free_ports
from labkit.errors import BusError


@pytest.fixture
def pair():
    ports = free_ports(2)
    a, b = Node("sim", ports[0], ports[1:]), Node("arm", ports[1], ports[:1])
    yield a, b
    a.close()
    b.close()


def test_put_subscribe_in_order_and_bit_exact(pair):
    a, b = pair
    b.subscribe(m.KEY_TICK)
    a.wait_subscribers(m.KEY_TICK, timeout=10)
    rng = np.random.default_rng(3)
    sent = [m.Tick(k, k / 240, rng.normal(size=6), rng.normal(size=2)) for k in range(50)]
    for t in sent:
        a.put(m.KEY_TICK, t)
    got = [b.receive(lambda key, msg: True, timeout=10)[1] for _ in sent]
    assert [t.k for t in got] == list(range(50))
    assert all(g.joints.tobytes() == s.joints.tobytes() for g, s in zip(got, sent))


def test_receive_keeps_what_does_not_match(pair):
    a, b = pair
    b.subscribe("labkit/**")
    a.wait_subscribers(m.key_power("arm"), timeout=10)
    a.put(m.key_power("arm"), m.Power("arm", True, 1))
    a.put(m.key_power("arm"), m.Power("arm", False, 2))
    _, second = b.receive(lambda key, msg: msg.seq == 2, timeout=10)
    _, first = b.receive(lambda key, msg: True, timeout=10)
    assert (first.seq, second.seq) == (1, 2)
    with pytest.raises(BusError, match="no answer"):
        b.receive(lambda key, msg: True, timeout=0.05)


def test_liveliness_token_comes_and_goes(pair):
    a, b = pair
    a.watch_alive()
    b.announce()
    a.wait_alive(["arm"], timeout=10)
    b.close()
    import time

    deadline = time.monotonic() + 10
    while "arm" in a.alive() and time.monotonic() < deadline:
        time.sleep(0.01)
    assert "arm" not in a.alive()
    with pytest.raises(BusError, match="arm did not come up"):
        a.wait_alive(["arm"], timeout=0.05)


def test_discard_drops_only_what_matches_and_keeps_the_order(pair):
    a, b = pair
    b.subscribe("labkit/**")
    a.wait_subscribers(m.key_reply("sim"), timeout=10)
    a.put(m.key_reply("sim"), m.Reply(7, 0, "someone else's"))
    a.put(m.key_power("arm"), m.Power("arm", True, 1))
    a.put(m.key_reply("sim"), m.Reply(8, 0, "someone else's too"))
    a.put(m.key_power("arm"), m.Power("arm", False, 2))
    _, last = b.receive(lambda key, msg: isinstance(msg, m.Power) and not msg.on, timeout=10)
    assert last.seq == 2  # the others wait in the inbox
    assert b.discard(lambda key, msg: isinstance(msg, m.Reply)) == 2
    _, first = b.receive(lambda key, msg: True, timeout=10)
    assert first == m.Power("arm", True, 1)
    with pytest.raises(BusError):
        b.receive(lambda key, msg: isinstance(msg, m.Reply), timeout=0.2)
