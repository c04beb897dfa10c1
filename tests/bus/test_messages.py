"""labkit.bus.messages: the lossless encoding and the schema check."""

from __future__ import annotations

import json
import struct

import numpy as np
import pytest

from labkit.bus import messages as m
from labkit.errors import MessageSchemaError


def _same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


def test_arrays_come_back_bit_for_bit():
    rng = np.random.default_rng(19)
    q = rng.normal(size=6)
    q[0] = -0.0  # the sign of zero survives
    q[1] = 5e-324  # and a subnormal
    image = rng.integers(0, 256, size=(4, 5, 3), dtype=np.uint8)
    T = rng.normal(size=(2, 4, 4)).astype(np.float32)
    msg = m.Reply(seq=7, k=0, value={"q": q, "image": image, "T": T, "empty": np.zeros((0, 3))})
    out = m.decode(m.encode(msg))
    for key in ("q", "image", "T", "empty"):
        assert _same_bits(out.value[key], msg.value[key]), key
    assert out.value["q"].flags.writeable  # a copy, not a view of the frame


def test_floats_ints_tuples_and_none_keep_their_types():
    x = 0.1 + 0.2  # not a short decimal
    msg = m.Call(op="grip", seq=2, k=40, args={"a": x, "t": (1, 2.5), "l": [1, None], "b": True})
    out = m.decode(m.encode(msg))
    assert out == msg
    assert struct.pack("<d", out.args["a"]) == struct.pack("<d", x)
    assert isinstance(out.args["t"], tuple) and isinstance(out.args["l"], list)
    assert type(out.args["b"]) is bool and type(out.k) is int


def test_numpy_scalars_travel_as_python_numbers():
    out = m.decode(
        m.encode(
            m.BaseStatus(k=np.int64(3), brake=np.bool_(True), stowed=True, speed=np.float64(0.25))
        )
    )
    assert (type(out.k), type(out.brake), type(out.speed)) == (int, bool, float)


def test_value_dataclasses_and_enums():
    from labkit.sim.bench.controller import MoveResult
    from labkit.sim.bench.coordinator import Failure, PickReport
    from labkit.sim.bench.perception import Detection

    det = Detection(
        "pepper", 0.9, "red", (320.5, 240.25), np.array([0.4, 0.0, -0.3]), 0.3, 0.1, 0.04, 812.0
    )
    rep = PickReport(
        success=False,
        failure=Failure.UNREACHABLE,
        detail="no branch",
        states=[("look", 0.0), ("plan", 0.05)],
        target=det,
        t_motion_start=0.1,
    )
    out = m.decode(m.encode(m.PickDone(rep))).report
    assert isinstance(out, PickReport) and out.failure is Failure.UNREACHABLE
    assert out.states == rep.states and isinstance(out.states[0], tuple)
    assert out.target.pixel == det.pixel and _same_bits(out.target.position, det.position)
    res = m.decode(m.encode(m.Reply(1, 0, MoveResult(True, False, 1.25, 0.003)))).value
    assert res == MoveResult(True, False, 1.25, 0.003)


def test_every_message_type_round_trips():
    samples = [
        m.Power("arm", True, 1),
        m.ProcessState("sim", True, 1, {"dt": 1 / 240}),
        m.Tick(0, 0.0, np.zeros(6), np.full(2, 0.04)),
        m.RowTick(
            3,
            0.06,
            np.zeros(0),
            np.zeros(0),
            encoders=np.array([4, 5]),
            scan=np.full(720, np.inf),
            scan_time=0.1,
        ),  # fmt: skip
        # no scan this tick:
        m.RowTick(4, 0.08, np.zeros(0), np.zeros(0), encoders=np.array([4, 6])),
        m.TickAck("arm", 5, m.COMMAND, 3, np.ones(6), np.zeros(6)),
        m.Call("tool_pose", 4, 9),
        m.Reply(4, 9, None, "UnreachableError", "too far"),
        m.Heartbeat("arm", 17),
        m.BaseStatus(9, True, True, 0.0),
        m.TrialDone({"seed": 1, "success": True}, {}, "ab12"),
    ]
    assert {type(s).__name__ for s in samples} | {"PickDone"} == set(m.MESSAGE_TYPES)
    for s in samples:
        out = m.decode(m.encode(s))
        assert type(out) is type(s)
        assert m.encode(out) == m.encode(s)


def _with_header(frame: bytes, **change) -> bytes:
    (n,) = struct.unpack_from("<I", frame)
    head = json.loads(frame[4 : 4 + n])
    head.update(change)
    h = json.dumps(head).encode()
    return struct.pack("<I", len(h)) + h + frame[4 + n :]


def test_decode_refuses_another_schema_version():
    frame = m.encode(m.Power("arm", True, 1))
    assert m.decode(_with_header(frame, v=m.SCHEMA_VERSION)) == m.Power("arm", True, 1)
    with pytest.raises(MessageSchemaError, match="schema version 99"):
        m.decode(_with_header(frame, v=99))


def test_decode_refuses_unknown_types_and_wrong_fields():
    frame = m.encode(m.Power("arm", True, 1))
    with pytest.raises(MessageSchemaError, match="unknown bus message type"):
        m.decode(_with_header(frame, type="Teleport"))
    with pytest.raises(MessageSchemaError, match="fields"):
        m.decode(_with_header(frame, body={"target": "arm", "on": True, "seq": 1}))
    with pytest.raises(MessageSchemaError, match="too short"):
        m.decode(b"\x01")
    with pytest.raises(MessageSchemaError, match="bytes"):
        m.decode(m.encode(m.Tick(0, 0.0, np.zeros(6), np.zeros(2)))[:-8])


def test_encode_refuses_what_cannot_travel():
    with pytest.raises(MessageSchemaError, match="not a bus message"):
        m.encode(object())
    with pytest.raises(MessageSchemaError, match="cannot travel"):
        m.encode(m.Reply(1, 0, {"f": lambda: 0}))
    with pytest.raises(MessageSchemaError, match="dtype object"):
        m.encode(m.Reply(1, 0, np.array([None])))


def test_keys_name_known_processes_only():
    assert m.key_call("arm") == "labkit/arm/call"
    assert m.key_alive("*") == "labkit/alive/*"
    with pytest.raises(MessageSchemaError, match="unknown process"):
        m.key_call("gantry")


def test_a_row_pick_s_attempts_travel_as_themselves():
    from labkit.sim.row.picking import PickAttempt

    a = PickAttempt(2, 5, False, "occluded", None, 12.5, "leaves", True, "occluded")
    b = PickAttempt(2, 6, True, None, (6, 1), 9.25)
    out = m.decode(m.encode(m.Reply(1, 0, {"attempts": [a, b], "t": 40.0}))).value
    assert out["attempts"] == [a, b] and isinstance(out["attempts"][1].pepper, tuple)


def _same(a, b) -> bool:
    """Two messages equal field by field, arrays bit for bit (dtype and shape too)."""
    if type(a) is not type(b):
        return False
    for f in a.__dataclass_fields__:
        x, y = getattr(a, f), getattr(b, f)
        if isinstance(x, np.ndarray) or isinstance(y, np.ndarray):
            if not (isinstance(x, np.ndarray) and isinstance(y, np.ndarray) and _same_bits(x, y)):
                return False
        elif x != y or type(x) is not type(y):
            return False
    return True


def test_the_clock_s_messages_travel_as_binary_frames_bit_for_bit():
    q = np.array([-0.0, 5e-324, 0.1 + 0.2, np.inf, -1.5, 2.0])
    samples = [
        m.Tick(3, 0.1 + 0.2, q, np.full(2, 0.04), ("coordinator", "arm")),  # the order kept
        m.RowTick(
            4,
            0.08,
            np.zeros(0),
            np.zeros(0),
            ("mobile",),
            encoders=np.array([4, -6]),
            scan=np.full(720, np.inf),
            scan_time=0.1,
        ),  # fmt: skip
        m.RowTick(5, 0.1, np.zeros(0), np.zeros(0), encoders=np.array([4, 6], dtype=np.int32)),
        m.TickAck("arm", 5, m.PLAY, 3, np.ones((7, 6)), None, m.EVENT, 1.25, 0.01, None),
        m.TickAck("mobile", 6, m.COMMAND, -1, np.array([0.25, -0.0])),
        m.BaseStatus(9, False, True, 0.125, -1, np.array([1.0, 2.0, 0.5])),
        m.BaseStatus(9, True, True, 0.0, m.EVENT),
        m.Heartbeat("coordinator", 2**40),
    ]
    for s in samples:
        frame = m.encode(s)
        assert frame[:4] == b"\xff\xff\xff\xff", s  # binary
        out = m.decode(frame)
        assert _same(out, s), (out, s)
        assert out.wake == s.wake if isinstance(s, m.Tick) else True
        assert m.header(frame)["type"] == type(s).__name__  # tools read it as a JSON frame's


def test_a_clock_message_with_fields_out_of_the_plain_kinds_travels_as_json():
    played = {"process": "arm", "seq": 3, "n": 10, "worst": 0.01, "last": 0.002}
    for s in (
        m.Tick(3, 0.5, np.zeros(6), np.zeros(2), ("arm",), played),
        m.TickAck("launcher", 5, m.IDLE),  # not one of the processes
        m.Tick(4, 0.5, np.zeros(6), np.zeros(2), ["arm"]),  # a list, not a tuple
    ):
        frame = m.encode(s)
        assert frame[:4] != b"\xff\xff\xff\xff", s
        assert _same(m.decode(frame), s)


def test_a_binary_frame_of_another_version_or_cut_short_is_refused():
    frame = m.encode(m.Tick(0, 0.0, np.zeros(6), np.zeros(2)))
    with pytest.raises(MessageSchemaError, match="version 4"):
        m.decode(frame[:4] + bytes([4]) + frame[5:])
    with pytest.raises(MessageSchemaError, match="type #99"):
        m.decode(frame[:5] + bytes([99]) + frame[6:])
    for cut in (frame[:-1], frame + b"\x00"):
        with pytest.raises(MessageSchemaError, match="bytes"):
            m.decode(cut)


def test_a_tick_s_key_names_whom_it_wakes_and_reaches_no_one_else():
    import zenoh

    key = m.key_tick(("coordinator", "arm"))
    assert key == "labkit/sim/tick/arm/coordinator" and m.key_tick(()) == m.KEY_TICK

    def reaches(sub: str, k: str) -> bool:
        return zenoh.KeyExpr(sub).intersects(zenoh.KeyExpr(k))

    assert reaches(m.key_ticks_for("arm"), key) and reaches(m.key_ticks_for("coordinator"), key)
    assert not reaches(m.key_ticks_for("mobile"), key)
    assert not reaches(m.key_ticks_for("arm"), m.KEY_TICK)  # a summary wakes nobody
    assert all(reaches(m.KEY_TICKS, k) for k in (key, m.KEY_TICK))  # the launcher sees all
    with pytest.raises(MessageSchemaError):
        m.key_tick(("gripper",))


def test_a_call_and_a_reply_carry_their_tick():
    tick = m.RowTick(4, 0.08, np.zeros(0), np.zeros(0), ("mobile",), encoders=np.array([4, 6]))
    out = m.decode(m.encode(m.Call("pick", 3, 4, {"stop": 2}, tick)))
    assert _same(out.tick, tick)
    out = m.decode(m.encode(m.Reply(3, 9, None, tick=m.Tick(9, 0.5, np.ones(6), np.zeros(2)))))
    assert out.tick.k == 9 and out.tick.joints.tolist() == [1.0] * 6
