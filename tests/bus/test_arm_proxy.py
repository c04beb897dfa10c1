"""labkit.bus.pick.ArmProxy: the coordinator's arm calls, each answered as the arm process
answers it (through the bus's codec, no zenoh), and the move times the arm sends with the
joints it finds (one round trip for a candidate search's two calls)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from labkit.bus import messages as m
from labkit.bus.pick import ArmProxy, _arm_serve
from labkit.sim.bench.controller import ArmController
from labkit.sim.bench.layout import DEFAULT_LAYOUT

DT = 1 / 240
HOME = np.asarray(DEFAULT_LAYOUT.home, dtype=np.float64)


class LoopbackIO:
    """What ArmProxy uses of a BusIO: each call encoded, served by the arm's own code and its
    reply decoded, as on the bus; the operations called are recorded."""

    def __init__(self, ctrl):
        self.ctrl, self.ops = ctrl, []

    def call(self, process, op, **args):
        assert process == "arm"
        self.ops.append(op)
        call = m.decode(m.encode(m.Call(op, len(self.ops), 0, args)))
        return m.decode(m.encode(m.Reply(call.seq, 0, _arm_serve(self.ctrl, call)))).value


def _rig():
    ctrl = ArmController(SimpleNamespace(dt=DT, joints=lambda: HOME.copy()))
    io = LoopbackIO(ctrl)
    return ctrl, io, ArmProxy(io, base=None)


def _poses(ctrl, dz=(-0.02, -0.04)):
    T = ctrl.arm.fk_tool(HOME)
    out = []
    for d in dz:
        P = T.copy()
        P[2, 3] += d
        out.append(P)
    return out


def test_the_move_time_to_joints_just_found_comes_with_them_bit_for_bit():
    ctrl, io, arm = _rig()
    T = _poses(ctrl)[0]
    q_ref = HOME + 0.01
    q = arm.joints_for(T, q_ref)
    assert np.array_equal(q, ctrl.joints_for(T, q_ref))
    t = arm.move_time(q, q_ref)
    assert t == float(ctrl.move_time(q, q_ref))
    assert io.ops == ["joints_for_timed"]  # no second round trip


def test_a_move_time_for_other_joints_is_a_call():
    ctrl, io, arm = _rig()
    q_ref = HOME + 0.01
    q = arm.joints_for(_poses(ctrl)[0], q_ref)
    assert arm.move_time(q, HOME) == float(ctrl.move_time(q, HOME))  # another start
    assert arm.move_time(HOME, q_ref) == float(ctrl.move_time(HOME, q_ref))
    assert io.ops == ["joints_for_timed", "move_time", "move_time"]


def test_a_sequence_sends_the_move_time_to_its_first_joints():
    ctrl, io, arm = _rig()
    poses = _poses(ctrl)
    qs = arm.joints_along(poses, HOME)
    want = ctrl.joints_along(poses, HOME)
    assert all(np.array_equal(a, b) for a, b in zip(qs, want, strict=True))
    assert arm.move_time(qs[0], HOME) == float(ctrl.move_time(qs[0], HOME))
    assert io.ops == ["joints_along_timed"]
    arm.move_time(qs[1], HOME)  # not the first: asked
    assert io.ops[-1] == "move_time"
