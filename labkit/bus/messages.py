"""Every key expression and message type on labkit's bus, in one place (schema version 5).

The paper's robot runs three processes bound to their own CPU cores (section 1.2, Fig. 1): the
arm platform (kinematics, trajectory planning, interpolation), the mobile platform and the
coordinator. :mod:`labkit.bus.pick` runs them, with the simulator standing in for the hardware
and its drivers, as separate OS processes that share nothing but the messages below, carried by
eclipse-zenoh (the middleware of ROS 2's ``rmw_zenoh``). Nothing else crosses a process boundary.

Key expressions (``{p}`` is a process name, one of :data:`PROCESSES`):

=============================  ===================  ==========================================
key                            message              meaning
=============================  ===================  ==========================================
``labkit/alive/{p}``           liveliness token     ``p`` is up, subscribed, and ready
``labkit/{p}/power``           :class:`Power`       the coordinator powers ``p`` up or down
``labkit/{p}/state``           :class:`ProcessState` ``p``'s answer to a :class:`Power`
``labkit/sim/tick/{p}/...``    :class:`Tick`        the lockstep clock: tick ``k``'s readings,
                                                    on a key naming whom it wakes (:func:`key_tick`)
``labkit/sim/tick``            :class:`Tick`        a tick that wakes nobody (a summary)
``labkit/{p}/ack``             :class:`TickAck`     ``p`` has answered tick ``k``
``labkit/{p}/heartbeat``       :class:`Heartbeat`   ``p``'s main loop is turning (a watchdog's)
``labkit/{p}/call``            :class:`Call`        a request to ``p`` (``sim``, ``arm``)
``labkit/{p}/reply``           :class:`Reply`       its answer (same ``seq``)
``labkit/mobile/status``       :class:`BaseStatus`  the base's brake and motion, standing
``labkit/coordinator/done``    :class:`PickDone`    the coordinator's report of the pick
``labkit/sim/result``          :class:`TrialDone`   the scored trial (for the launcher)
=============================  ===================  ==========================================

Encoding (:func:`encode`, :func:`decode`) is lossless: a frame is a little-endian ``uint32``
header length, a JSON header ``{"v": SCHEMA_VERSION, "type": ..., "body": ..., "arrays": ...}``
and the raw bytes of every numpy array in the body, in order: the body refers to an array by
its index (``{"__nd__": i}``), ``arrays[i]`` gives its dtype, shape and size
(``{"dtype": "<f8", "shape": [6], "nbytes": 48}``). Python floats travel as their
``repr``, which reads back to the same float bit for bit (IEEE 754 round trip; NaN payloads
apart); tuples, enums and the few value dataclasses of :data:`VALUE_TYPES` (a detection, the
vision's templates, a move's result, the pick's report) are tagged so they come back as what
they were. :func:`decode` refuses a frame of another schema version, an unknown type or the
wrong fields with :class:`labkit.errors.MessageSchemaError`.

The clock's messages, sent every tick that wakes a process (:data:`BINARY_TYPES`:
:class:`Tick`, :class:`RowTick`, :class:`TickAck`, :class:`BaseStatus`, :class:`Heartbeat`),
travel as binary frames (schema 5), as a ROS 2 message travels in CDR rather than as text: the
``uint32`` ``0xFFFFFFFF`` (never a JSON header's length), a ``uint8`` schema version, a
``uint8`` type number, then the fields in their declared order: integers as ``int64``, floats
as IEEE ``float64`` (their bits), flags as one byte, a process or an action as its index in
:data:`PROCESSES` or the actions, ``wake`` as a count and indices (its order kept), an optional
float or array as a presence byte first, an array as its dtype string, its shape (``int64``
each) and its raw bytes. A message of these types whose fields are not of those kinds (a
``played`` dict, a process not of :data:`PROCESSES`) travels as a JSON frame; either way the
decoded message is the one encoded, bit for bit (:func:`header` gives a binary frame's header
as its JSON frame would have it).

>>> import numpy as np
>>> t = Tick(k=3, t=0.0125, joints=np.arange(6.0), fingers=np.zeros(2))
>>> u = decode(encode(t))
>>> u.k, u.t, u.joints.tobytes() == t.joints.tobytes(), u.joints.dtype
(3, 0.0125, True, dtype('float64'))
"""

from __future__ import annotations

import dataclasses
import enum
import functools
import importlib
import json
import math
import struct
from dataclasses import dataclass, field

import numpy as np

from labkit.errors import MessageSchemaError

__all__ = [
    "SCHEMA_VERSION",
    "PROCESSES",
    "key_alive",
    "key_power",
    "key_state",
    "key_ack",
    "key_call",
    "key_reply",
    "key_heartbeat",
    "KEY_TICK",
    "KEY_TICKS",
    "key_tick",
    "key_ticks_for",
    "KEY_BASE_STATUS",
    "KEY_PICK_DONE",
    "KEY_RESULT",
    "KEY_ALL",
    "EVENT",
    "covers",
    "Power",
    "ProcessState",
    "Tick",
    "RowTick",
    "TickAck",
    "Call",
    "Reply",
    "Heartbeat",
    "BaseStatus",
    "PickDone",
    "TrialDone",
    "StereoFrame",
    "GantryReading",
    "MESSAGE_TYPES",
    "VALUE_TYPES",
    "encode",
    "decode",
    "load_value_types",
    "BINARY_TYPES",
]

#: The schema of every message below; bump it whenever a message's fields change or a message
#: type is added (2: :class:`Heartbeat`; 3: a standing answer, :attr:`TickAck.until` and
#: ``until_t``, the ``play`` action with its tolerances, :attr:`Tick.wake` and
#: :attr:`Tick.played`, :attr:`BaseStatus.until`; 4: :class:`RowTick`, the row harvest's, and
#: :attr:`BaseStatus.pose`; 5: a tick's key names whom it wakes, :func:`key_tick`,
#: :attr:`Call.tick` and :attr:`Reply.tick` carry the tick they were made at, the hot messages
#: travel as binary frames, and the picking world's values :class:`StereoFrame`,
#: :class:`GantryReading` and :class:`~labkit.sim.row.picking.PickSummary` are added).
SCHEMA_VERSION = 5

#: A :attr:`TickAck.until` (and :attr:`BaseStatus.until`) that stands until an event wakes the
#: process (a tick that names it in :attr:`Tick.wake`, a call to it, a death, a power command).
EVENT = 2**62

#: The processes, in the order the coordinator powers them up: the simulator (the hardware and
#: its drivers) first, then the mobile platform (its brake holds before anything moves), then the
#: arm; the coordinator itself runs the task.
PROCESSES = ("sim", "mobile", "arm", "coordinator")

#: Root of every key; ``labkit/**`` matches every message (``labkit bus echo``, traces).
ROOT = "labkit"
KEY_ALL = f"{ROOT}/**"
#: A tick that wakes nobody (the free run's summary, :data:`labkit.bus.lockstep.SUMMARY_TICKS`);
#: a tick that wakes processes goes on :func:`key_tick`, a key below this one.
KEY_TICK = f"{ROOT}/sim/tick"
#: Every tick, whomever it wakes (the launcher's watchdog, traces, ``labkit bus echo``).
KEY_TICKS = f"{KEY_TICK}/**"
KEY_BASE_STATUS = f"{ROOT}/mobile/status"
KEY_PICK_DONE = f"{ROOT}/coordinator/done"
KEY_RESULT = f"{ROOT}/sim/result"


def _check_process(p: str) -> str:
    if p not in PROCESSES:
        raise MessageSchemaError(f"unknown process {p!r}: expected one of {', '.join(PROCESSES)}")
    return p


def key_alive(p: str) -> str:
    """Liveliness token of process ``p`` (``labkit/alive/arm``); ``labkit/alive/*`` for all."""
    return f"{ROOT}/alive/{p if p == '*' else _check_process(p)}"


def _key(p: str, topic: str) -> str:
    """Process ``p``'s key for ``topic`` (``labkit/arm/call``)."""
    return f"{ROOT}/{_check_process(p)}/{topic}"


def key_power(p: str) -> str:
    return _key(p, "power")


def key_state(p: str) -> str:
    return _key(p, "state")


def key_ack(p: str) -> str:
    return _key(p, "ack")


def key_call(p: str) -> str:
    return _key(p, "call")


def key_reply(p: str) -> str:
    return _key(p, "reply")


def key_heartbeat(p: str) -> str:
    return _key(p, "heartbeat")


def key_tick(wake=()) -> str:
    """The key of a tick that wakes the processes ``wake``: one chunk per process, in the order
    of :data:`PROCESSES`, below :data:`KEY_TICK` (which alone is a tick that wakes nobody), so
    each process subscribes to the ticks that wake it (:func:`key_ticks_for`) and no other
    tick wakes its thread (schema 5).

    >>> key_tick(("coordinator", "arm")), key_tick(())
    ('labkit/sim/tick/arm/coordinator', 'labkit/sim/tick')
    """
    names = set(wake)
    for p in names:
        _check_process(p)
    return "/".join([KEY_TICK, *(p for p in PROCESSES if p in names)])


def key_ticks_for(p: str) -> str:
    """The key expression of every tick that wakes process ``p``
    (``labkit/sim/tick/**/arm/**``)."""
    return f"{KEY_TICK}/**/{_check_process(p)}/**"


# -- the messages -------------------------------------------------------------------------------
@dataclass(frozen=True)
class Power:
    """The coordinator to process ``target``: power up (``on``) or down. ``seq`` counts the
    coordinator's power commands (a repeated one is answered again, not executed twice);
    ``info`` what the process needs to start (for the arm: ``dt``, the control period, s)."""

    target: str
    on: bool
    seq: int
    info: dict = field(default_factory=dict)


@dataclass(frozen=True)
class ProcessState:
    """A process's answer to :class:`Power` ``seq``: it is ``on`` or off now, with what it
    wants the coordinator to know (``info``: for the simulator ``dt``, the control period (s),
    and ``vision``, the set-up's :class:`~labkit.sim.bench.perception.VisionSystem`). A
    process restarted mid-run is given ``info["tick"]``, the fields of the tick the clock stands
    at, in its :class:`Power` (it missed that tick's message)."""

    process: str
    on: bool
    seq: int
    info: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Tick:
    """The lockstep clock: control tick ``k`` begins at simulated time ``t`` (s) with these
    readings (the sensors after the physics step that ended tick ``k - 1``). The simulator
    steps a tick only when every process has an answer standing for it (:class:`TickAck`,
    :func:`covers`) and one of them drives it.

    It publishes tick ``k`` when it must wait there, ``wake`` naming the processes whose answers
    do not stand for ``k`` (they must answer it; with ``until`` left out, every process is
    woken every tick, as in schema 2), and, while it steps on its own, every
    :data:`labkit.bus.lockstep.SUMMARY_TICKS`-th tick with ``wake`` empty (a summary for the
    trace, ``labkit bus echo`` and the watchdog's clock). ``played``: at the tick a ``play``
    segment stops, ``{"process", "seq", "n", "worst", "last"}``: how many of its targets were
    played, the largest and the last tracking error (rad) seen
    (:class:`labkit.sim.bench.controller.Playback`)."""

    k: int
    t: float
    joints: np.ndarray  # (6,) rad
    fingers: np.ndarray  # (2,) m
    wake: tuple = ()
    played: dict | None = None


@dataclass(frozen=True, kw_only=True)
class RowTick(Tick):
    """The row harvest's lockstep clock (``labkit row --processes``, :mod:`labkit.bus.row`):
    tick ``k`` at simulated time ``t`` with the base's readings after the step that ended tick
    ``k - 1``: the wheel ``encoders`` (counts since the start) and the lidar's ``scan`` that
    completed in that step (its ranges, m, ``inf`` for no return, taken at ``scan_time``), or
    ``None`` (the lidar sweeps every few ticks). ``joints`` and ``fingers`` are empty: the
    gantry's readings stay in the picking world. The mobile platform answers it with a
    ``command`` whose ``q`` is the twist ``(v, w)``. Its own fields are keyword-only (they follow
    :class:`Tick`'s defaulted ones)."""

    encoders: np.ndarray  # (2,) counts
    scan: np.ndarray | None = None  # (n_beams,) m
    scan_time: float = 0.0


#: What a :class:`TickAck` says about tick ``k``.
IDLE, HOLD, COMMAND, WAIT, PLAY = "idle", "hold", "command", "wait", "play"


@dataclass(frozen=True)
class TickAck:
    """Process ``process`` has done its work for tick ``k``.

    ``action`` is one of ``"idle"`` (nothing to add), ``"hold"`` (step, holding the targets: a
    wait), ``"command"`` (step with the arm's joint targets ``q`` and feed-forward velocities
    ``qd``) or ``"wait"`` (blocked on call ``seq`` to another process; the tick waits for that
    one). Exactly one process drives a tick (``hold`` or ``command``); a later ack for the same
    tick replaces an earlier one. ``seq`` is the call being served or waited on (``-1``: none).

    A standing answer (schema 3, as a real driver takes a whole trajectory, ros2_control's
    ``FollowJointTrajectory``): the same answer holds for every tick from ``k`` through
    ``until`` (``-1``: ``k`` only; :data:`EVENT`: until an event wakes the process), and only
    while the tick's time is below ``until_t`` (s; ``None``: no such bound; the kit's fault
    injection wakes a process at its fault's time this way); :func:`covers`. ``"play"`` drives
    a segment: ``q`` and ``qd`` hold one row of targets per tick from ``k`` on, played by the
    simulator's driver, which checks the tracking error after each step with the controller's
    own formula (:class:`labkit.sim.bench.controller.Playback`) and stops at the end, at the
    first error above ``path_tol`` or at the first at or below ``goal_tol`` (``None``: no such
    check), waking the process at the next tick (:attr:`Tick.played` says how it went).
    """

    process: str
    k: int
    action: str
    seq: int = -1
    q: np.ndarray | None = None
    qd: np.ndarray | None = None
    until: int = -1
    until_t: float | None = None
    path_tol: float | None = None
    goal_tol: float | None = None


def covers(ack: TickAck, k: int, t: float) -> bool:
    """Whether answer ``ack`` stands for tick ``k`` at simulated time ``t`` (s): ``ack.k <= k
    <= max(ack.k, ack.until)`` and ``t < ack.until_t`` (an answer to ``k`` itself stands for it
    whatever its bounds).

    >>> a = TickAck("arm", 10, IDLE, until=12)
    >>> [covers(a, k, 0.0) for k in (9, 10, 12, 13)]
    [False, True, True, False]
    >>> covers(TickAck("arm", 10, IDLE, until=EVENT, until_t=1.0), 20, 1.0)
    False
    """
    if k == ack.k:
        return True
    return ack.k < k <= ack.until and (ack.until_t is None or t < ack.until_t)


@dataclass(frozen=True)
class Call:
    """A request to a process: operation ``op`` with ``args``, numbered ``seq`` by the caller,
    made at tick ``k`` (the callee reads the sensors of that tick before it starts).

    Operations of the simulator: ``grip(opening)``, ``capture()`` (an image, or None when the
    frame is lost), ``tick()`` (the current tick's fields, for a restarted process), ``start()``
    (lay the scene and start the clock). Of the arm
    (:class:`labkit.sim.bench.coordinator.ArmInterface`):
    ``joints_for(T_07, q_ref)``, ``joints_along(poses, q_ref)``, ``move_time(q, q_ref)``,
    ``move_joints(q_goal)``, ``move_line(T_07)``, ``move_to_pose(T_07)``, ``tool_pose()``.

    ``tick``: the caller's tick ``k`` itself (schema 5; ``None`` for a call made before the clock
    started): a tick goes only to the processes it wakes (:func:`key_tick`), so the callee takes
    its readings from here.
    """

    op: str
    seq: int
    k: int
    args: dict = field(default_factory=dict)
    tick: Tick | None = None


@dataclass(frozen=True)
class Reply:
    """The answer to :class:`Call` ``seq``, made at tick ``k`` (a move ends ticks after it
    began; the caller reads that tick's sensors before it goes on): its ``value``, or the error
    it raised (the error's class name in :mod:`labkit.errors`, and its message; ``value`` then
    holds what the error carries, such as a ``slowdown``)."""

    seq: int
    k: int
    value: object = None
    error_type: str | None = None
    error: str | None = None
    #: The callee's tick ``k`` (schema 5; ``None``: the caller has it already, the reply came at
    #: the call's tick): a move ends at a tick that woke the callee only.
    tick: Tick | None = None


@dataclass(frozen=True)
class Heartbeat:
    """Process ``process``'s main loop has turned ``n`` times (a count from 0 at its start):
    published by that loop itself (:meth:`labkit.bus.node.Node.beat`, never by a side thread,
    which would beat on while the loop is stuck), at most every
    :data:`labkit.bus.node.HEARTBEAT_PERIOD_S` of wall time. A watchdog that sees ``n`` stand
    while the clock waits for that process calls it hung (:class:`labkit.bus.watchdog.Watchdog`),
    as systemd's ``WatchdogSec`` does a service that stops calling ``sd_notify``."""

    process: str
    n: int


@dataclass(frozen=True)
class BaseStatus:
    """The mobile platform at tick ``k``: the brake holds, the base is in its stowed (parking)
    pose and still (its speed, m/s), and will be through tick ``until`` (``-1``: ``k`` only;
    :data:`EVENT`: until it says otherwise). On the bench the base never moves: its process
    holds the brake and says so once for good, and the coordinator moves the arm only while it
    does. In the row harvest (:mod:`labkit.bus.row`) ``pose`` is the platform's belief of its
    pose in the map frame, ``(x, y, theta)``, at a tick whose scan updated it (``None``
    otherwise): what the scorer measures the localisation by, and what a restarted platform
    relocalises from."""

    k: int
    brake: bool
    stowed: bool
    speed: float
    until: int = -1
    pose: np.ndarray | None = None


@dataclass(frozen=True)
class PickDone:
    """The coordinator's report of the pick (:class:`labkit.sim.bench.coordinator.PickReport`),
    for the simulator's scorer, which alone sees the truth, with the supervision's ``events``
    (dicts: a process ``died`` or was ``restarted``, at which tick and simulated time)."""

    report: object
    events: list = field(default_factory=list)


@dataclass(frozen=True)
class TrialDone:
    """The scored trial, :meth:`labkit.sim.task.TrialResult.to_json`, a summary of the rig's
    set-up phase and a digest of the world's final state (for the launcher)."""

    result: dict
    setup: dict = field(default_factory=dict)
    #: :func:`labkit.bus.pick.world_digest` of the world at the end (the bit-for-bit check).
    world_digest: str = ""
    #: The supervision's events (:class:`PickDone`).
    events: list = field(default_factory=list)


@dataclass(frozen=True)
class StereoFrame:
    """One picture of each of the gantry's two cameras (:mod:`labkit.sim.greenhouse.rig`),
    taken at the same instant, and the axis readings they were taken at: what the picking
    world's cameras answer the arm's ``gantry_capture`` and ``look_frames`` calls with
    (:mod:`labkit.bus.row`). ``left`` and ``right`` are ``(H, W, 3)`` RGB ``uint8``, as the
    renderer gives them, travelling as their raw bytes; ``axes`` is ``(3,)`` float64 (m)."""

    left: np.ndarray
    right: np.ndarray
    axes: np.ndarray


@dataclass(frozen=True)
class GantryReading:
    """The gantry's sensors in the picking world after a command or a wait (the greenhouse
    robot's :class:`~labkit.sim.greenhouse.world.GreenhouseIO` readings, as the arm process
    of ``labkit row --processes`` gets them): the picking world's time ``t`` (s), the three
    axis readings ``axes`` (m; x depth, y horizontal, z vertical), the stroke (m; 0
    retracted) and the tray's load cell (kg, unfiltered)."""

    t: float
    axes: np.ndarray
    stroke: float
    tray: float


#: Message types by name (the header's ``type``).
MESSAGE_TYPES: dict[str, type] = {
    c.__name__: c
    for c in (
        Power,
        ProcessState,
        Tick,
        RowTick,
        TickAck,
        Call,
        Reply,
        Heartbeat,
        BaseStatus,
        PickDone,
        TrialDone,
    )
}

#: The value types a message body may hold (dataclasses and enums, tagged by name), imported
#: only when a frame needs them (so this module stays free of PyBullet and OpenCV).
VALUE_TYPES: dict[str, str] = {
    "Detection": "labkit.sim.bench.perception:Detection",
    "VisionSystem": "labkit.sim.bench.perception:VisionSystem",
    "Template": "labkit.vision.template:Template",
    "TemplateSet": "labkit.vision.template:TemplateSet",
    "PinholeCamera": "labkit.vision.camera:PinholeCamera",
    "MoveResult": "labkit.sim.bench.controller:MoveResult",
    "PickReport": "labkit.sim.bench.coordinator:PickReport",
    "Failure": "labkit.sim.bench.coordinator:Failure",
    "PickAttempt": "labkit.sim.row.picking:PickAttempt",
    "Tick": "labkit.bus.messages:Tick",
    "RowTick": "labkit.bus.messages:RowTick",
    "PickSummary": "labkit.sim.row.picking:PickSummary",
    "StereoFrame": "labkit.bus.messages:StereoFrame",
    "GantryReading": "labkit.bus.messages:GantryReading",
}
_NAME_OF = {path: name for name, path in VALUE_TYPES.items()}

_HEADER = struct.Struct("<I")
#: Array dtypes that travel as raw bytes (no object arrays).
_ARRAY_KINDS = "biufc"


def _value_type(name: str):
    try:
        module, qual = VALUE_TYPES[name].split(":")
    except KeyError:
        raise MessageSchemaError(
            f"unknown value type {name!r} in a bus message: expected one of "
            f"{', '.join(VALUE_TYPES)}; run every process from the same labkit"
        ) from None
    return getattr(importlib.import_module(module), qual)


def load_value_types(*names: str) -> None:
    """Import the modules of the value types ``names`` (:data:`VALUE_TYPES`) now: a process
    calls it at power-up for the types it will be sent, so decoding the first one does not
    import its module (PyBullet's picking world: most of a second) while the clock waits."""
    for name in names:
        _value_type(name)


def _pack(x, blobs: list):
    """``x`` as JSON-able data, its arrays appended to ``blobs``."""
    if isinstance(x, enum.Enum):  # before str: the kit's enums are str enums
        name = _NAME_OF.get(f"{type(x).__module__}:{type(x).__qualname__}")
        if name is None:
            raise MessageSchemaError(f"the enum {type(x).__qualname__} is not in VALUE_TYPES")
        return {"__enum__": name, "value": x.value}
    if x is None or isinstance(x, (bool, str)):
        return x
    if isinstance(x, (int, np.integer)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        return float(x)
    if isinstance(x, np.bool_):
        return bool(x)
    if isinstance(x, np.ndarray):
        if x.dtype.kind not in _ARRAY_KINDS:
            raise MessageSchemaError(f"an array of dtype {x.dtype} cannot travel on the bus")
        a = np.ascontiguousarray(x)
        blobs.append(a)
        return {"__nd__": len(blobs) - 1}
    if isinstance(x, tuple):
        return {"__tuple__": [_pack(v, blobs) for v in x]}
    if isinstance(x, list):
        return [_pack(v, blobs) for v in x]
    if isinstance(x, dict):
        if not all(isinstance(k, str) for k in x):
            raise MessageSchemaError("a dict in a bus message must have str keys")
        return {"__dict__": {k: _pack(v, blobs) for k, v in x.items()}}
    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        name = _NAME_OF.get(f"{type(x).__module__}:{type(x).__qualname__}")
        if name is None:
            raise MessageSchemaError(
                f"{type(x).__qualname__} is not a bus value type (labkit.bus.messages.VALUE_TYPES)"
            )
        fields = {f.name: _pack(getattr(x, f.name), blobs) for f in dataclasses.fields(x) if f.init}
        return {"__dc__": name, "fields": fields}
    raise MessageSchemaError(f"a {type(x).__qualname__} cannot travel on the bus")


def _unpack(x, arrays: list):
    if isinstance(x, list):
        return [_unpack(v, arrays) for v in x]
    if not isinstance(x, dict):
        return x
    if "__nd__" in x:
        return arrays[x["__nd__"]]
    if "__tuple__" in x:
        return tuple(_unpack(v, arrays) for v in x["__tuple__"])
    if "__dict__" in x:
        return {k: _unpack(v, arrays) for k, v in x["__dict__"].items()}
    if "__enum__" in x:
        return _value_type(x["__enum__"])(x["value"])
    if "__dc__" in x:
        cls = _value_type(x["__dc__"])
        return _build(cls, {k: _unpack(v, arrays) for k, v in x["fields"].items()})
    raise MessageSchemaError(f"a bus message holds an untagged object {sorted(x)}")


@functools.lru_cache(maxsize=None)
def _init_fields(cls) -> tuple[str, ...]:
    """The fields a dataclass is built from, in their declared order."""
    return tuple(f.name for f in dataclasses.fields(cls) if f.init)


@functools.lru_cache(maxsize=None)
def _field_set(cls) -> frozenset:
    return frozenset(_init_fields(cls))


def _build(cls, kwargs: dict):
    names = _field_set(cls)
    if kwargs.keys() != names:
        raise MessageSchemaError(
            f"a {cls.__name__} on the bus has fields {sorted(kwargs)}, expected {sorted(names)}; "
            "run every process from the same labkit"
        )
    return cls(**kwargs)


# -- the binary frames of the clock's messages (schema 5) -----------------------------------------
#: The first four bytes of a binary frame (a JSON header's length is never this).
_BINARY = 0xFFFFFFFF
_B_HEAD = struct.Struct("<IBB")  # the mark, the schema version, the type's number
_Q, _D, _U8 = struct.Struct("<q"), struct.Struct("<d"), struct.Struct("<B")
#: The clock's message types that travel as binary frames, by number.
BINARY_TYPES: dict[int, type] = {1: Tick, 2: RowTick, 3: TickAck, 4: BaseStatus, 5: Heartbeat}
_BINARY_NUMBER = {cls: n for n, cls in BINARY_TYPES.items()}
_ACTIONS = (IDLE, HOLD, COMMAND, WAIT, PLAY)
_INT64 = (-(2**63), 2**63 - 1)


class _NotBinary(Exception):
    """A message of a binary type whose fields are not the plain ones (a ``played`` dict, a
    process or action unknown, a value of another type): it travels as a JSON frame."""


def _w_int(out: list, x) -> None:
    if isinstance(x, (bool, np.bool_)) or not isinstance(x, (int, np.integer)):
        raise _NotBinary
    if not _INT64[0] <= int(x) <= _INT64[1]:
        raise _NotBinary
    out.append(_Q.pack(int(x)))


def _w_float(out: list, x) -> None:
    if not isinstance(x, (float, np.floating)) or isinstance(x, np.longdouble):
        raise _NotBinary
    out.append(_D.pack(float(x)))


def _w_opt_float(out: list, x) -> None:
    out.append(b"\x00" if x is None else b"\x01")
    if x is not None:
        _w_float(out, x)


def _w_bool(out: list, x) -> None:
    if not isinstance(x, (bool, np.bool_)):
        raise _NotBinary
    out.append(b"\x01" if x else b"\x00")


def _w_name(out: list, x, names) -> None:
    if not isinstance(x, str) or x not in names:
        raise _NotBinary
    out.append(_U8.pack(names.index(x)))


def _w_array(out: list, x) -> None:
    """``None``, or an array as its dtype (``<f8``), shape and raw bytes."""
    if x is None:
        out.append(b"\x00")
        return
    if not isinstance(x, np.ndarray) or x.dtype.kind not in _ARRAY_KINDS:
        raise _NotBinary
    a = np.ascontiguousarray(x)
    dt = a.dtype.str.encode()
    out += [b"\x01", _U8.pack(len(dt)), dt, _U8.pack(a.ndim)]
    out += [_Q.pack(n) for n in a.shape]
    out.append(a.tobytes())


def _encode_binary(msg) -> bytes:
    cls = type(msg)
    out = [_B_HEAD.pack(_BINARY, SCHEMA_VERSION, _BINARY_NUMBER[cls])]
    if cls is Tick or cls is RowTick:
        if msg.played is not None or not isinstance(msg.wake, tuple):
            raise _NotBinary
        _w_int(out, msg.k)
        _w_float(out, msg.t)
        _w_array(out, msg.joints)
        _w_array(out, msg.fingers)
        out.append(_U8.pack(len(msg.wake)))
        for p in msg.wake:
            _w_name(out, p, PROCESSES)
        if cls is RowTick:
            _w_array(out, msg.encoders)
            _w_array(out, msg.scan)
            _w_float(out, msg.scan_time)
    elif cls is TickAck:
        _w_name(out, msg.process, PROCESSES)
        _w_int(out, msg.k)
        _w_name(out, msg.action, _ACTIONS)
        _w_int(out, msg.seq)
        _w_array(out, msg.q)
        _w_array(out, msg.qd)
        _w_int(out, msg.until)
        for x in (msg.until_t, msg.path_tol, msg.goal_tol):
            _w_opt_float(out, x)
    elif cls is BaseStatus:
        _w_int(out, msg.k)
        _w_bool(out, msg.brake)
        _w_bool(out, msg.stowed)
        _w_float(out, msg.speed)
        _w_int(out, msg.until)
        _w_array(out, msg.pose)
    else:  # Heartbeat
        _w_name(out, msg.process, PROCESSES)
        _w_int(out, msg.n)
    return b"".join(out)


#: dtypes by their code in a frame (``b"<f8"``), as read.
_DTYPES: dict[bytes, np.dtype] = {}


class _Reader:
    """Reads a binary frame's fields in order (:func:`_encode_binary`'s inverse)."""

    def __init__(self, frame: bytes):
        self.frame, self.at = frame, _B_HEAD.size

    def _take(self, st: struct.Struct):
        (x,) = st.unpack_from(self.frame, self.at)
        self.at += st.size
        return x

    def int(self) -> int:
        return self._take(_Q)

    def float(self) -> float:
        return self._take(_D)

    def flag(self) -> bool:
        x = self._take(_U8)
        if x > 1:
            raise MessageSchemaError(f"a binary bus frame holds a flag of {x}")
        return bool(x)

    def opt_float(self) -> float | None:
        return self.float() if self.flag() else None

    def name(self, names) -> str:
        i = self._take(_U8)
        if i >= len(names):
            raise MessageSchemaError(f"a binary bus frame names #{i} of {len(names)}")
        return names[i]

    def array(self) -> np.ndarray | None:
        if not self.flag():
            return None
        n = self._take(_U8)
        code = self.frame[self.at : self.at + n]
        self.at += n
        dt = _DTYPES.get(code)
        if dt is None:
            dt = _DTYPES[code] = np.dtype(code.decode())
        shape = tuple(self.int() for _ in range(self._take(_U8)))
        count = math.prod(shape)
        if dt.kind not in _ARRAY_KINDS or min(shape, default=0) < 0:
            raise MessageSchemaError(f"a binary bus frame holds an array of {dt} {shape}")
        a = np.frombuffer(self.frame, dtype=dt, count=count, offset=self.at).reshape(shape)
        self.at += count * dt.itemsize
        return a.copy()


def _decode_binary(frame: bytes):
    _, version, number = _B_HEAD.unpack_from(frame)
    if version != SCHEMA_VERSION:
        raise MessageSchemaError(
            f"a bus message of schema version {version!r}; this labkit speaks version "
            f"{SCHEMA_VERSION}: run every process from the same labkit"
        )
    cls = BINARY_TYPES.get(number)
    if cls is None:
        raise MessageSchemaError(f"unknown binary bus message type #{number}")
    r = _Reader(frame)
    if cls is Tick or cls is RowTick:
        k, t, joints, fingers = r.int(), r.float(), r.array(), r.array()
        wake = tuple(r.name(PROCESSES) for _ in range(r._take(_U8)))
        if cls is Tick:
            msg = Tick(k, t, joints, fingers, wake)
        else:
            msg = RowTick(k, t, joints, fingers, wake, encoders=r.array(), scan=r.array(),
                          scan_time=r.float())  # fmt: skip
    elif cls is TickAck:
        msg = TickAck(
            r.name(PROCESSES), r.int(), r.name(_ACTIONS), r.int(), r.array(), r.array(),
            r.int(), r.opt_float(), r.opt_float(), r.opt_float(),
        )  # fmt: skip
    elif cls is BaseStatus:
        msg = BaseStatus(r.int(), r.flag(), r.flag(), r.float(), r.int(), r.array())
    else:
        msg = Heartbeat(r.name(PROCESSES), r.int())
    if r.at != len(frame):
        raise MessageSchemaError(
            f"a {cls.__name__} frame of {len(frame)} bytes, its fields take {r.at}"
        )
    return msg


def encode(msg) -> bytes:
    """One message as a frame of bytes (see the module's docstring for the layout): the
    clock's messages (:data:`BINARY_TYPES`) with plain fields as a binary frame, any other as
    a JSON one.

    Raises :class:`labkit.errors.MessageSchemaError` for a message type not in
    :data:`MESSAGE_TYPES` or a value that cannot travel.
    """
    name = type(msg).__name__
    if MESSAGE_TYPES.get(name) is not type(msg):
        raise MessageSchemaError(f"{name} is not a bus message type (labkit.bus.messages)")
    if type(msg) in _BINARY_NUMBER:
        try:
            return _encode_binary(msg)
        except _NotBinary:
            pass  # a field out of the plain kinds: the JSON frame says it all
    blobs: list[np.ndarray] = []
    body = {f: _pack(getattr(msg, f), blobs) for f in _init_fields(type(msg))}
    arrays = [{"dtype": a.dtype.str, "shape": list(a.shape), "nbytes": a.nbytes} for a in blobs]
    head = {"v": SCHEMA_VERSION, "type": name, "body": body, "arrays": arrays}
    h = json.dumps(head, separators=(",", ":")).encode()
    return b"".join([_HEADER.pack(len(h)), h, *(a.tobytes() for a in blobs)])


def _json_head(msg) -> dict:
    blobs: list[np.ndarray] = []
    body = {f: _pack(getattr(msg, f), blobs) for f in _init_fields(type(msg))}
    arrays = [{"dtype": a.dtype.str, "shape": list(a.shape), "nbytes": a.nbytes} for a in blobs]
    return {"v": SCHEMA_VERSION, "type": type(msg).__name__, "body": body, "arrays": arrays}


def _is_binary(frame: bytes) -> bool:
    return len(frame) >= _B_HEAD.size and _HEADER.unpack_from(frame)[0] == _BINARY


def header(frame: bytes) -> dict:
    """The JSON header of a frame (its version, type and body with arrays as references), for
    tools that print messages (``labkit bus echo``) without building them; a binary frame's
    is the header its JSON frame would have."""
    frame = bytes(frame)
    if len(frame) < _HEADER.size:
        raise MessageSchemaError(f"a bus frame of {len(frame)} bytes is too short for a header")
    if _is_binary(frame):
        return _json_head(decode(frame))
    (n,) = _HEADER.unpack_from(frame)
    try:
        return json.loads(frame[_HEADER.size : _HEADER.size + n].decode())
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise MessageSchemaError(f"a bus frame whose header is not JSON ({exc})") from None


def decode(frame: bytes):
    """The message a frame holds (:func:`encode`'s inverse).

    Raises :class:`labkit.errors.MessageSchemaError` if the frame is of another schema version,
    an unknown type, or does not hold the type's fields.

    >>> decode(encode(Power("arm", True, 1)))
    Power(target='arm', on=True, seq=1, info={})
    """
    frame = bytes(frame)
    if _is_binary(frame):
        try:
            return _decode_binary(frame)
        except MessageSchemaError:
            raise
        except (struct.error, ValueError, TypeError, UnicodeDecodeError) as exc:
            raise MessageSchemaError(
                f"a binary bus frame of {len(frame)} bytes that cannot be read ({exc})"
            ) from None
    head = header(frame)
    if head.get("v") != SCHEMA_VERSION:
        raise MessageSchemaError(
            f"a bus message of schema version {head.get('v')!r}; this labkit speaks version "
            f"{SCHEMA_VERSION}: run every process from the same labkit"
        )
    cls = MESSAGE_TYPES.get(head.get("type"))
    if cls is None:
        raise MessageSchemaError(f"unknown bus message type {head.get('type')!r}")
    (n,) = _HEADER.unpack_from(frame)
    offset = _HEADER.size + n
    refs = head.get("arrays", [])
    if offset + sum(r["nbytes"] for r in refs) != len(frame):
        raise MessageSchemaError(
            f"a {cls.__name__} frame of {len(frame)} bytes, its header says "
            f"{offset + sum(r['nbytes'] for r in refs)}"
        )
    arrays = []
    for r in refs:
        dtype = np.dtype(r["dtype"])
        a = np.frombuffer(frame, dtype=dtype, count=r["nbytes"] // dtype.itemsize, offset=offset)
        arrays.append(a.reshape(r["shape"]).copy())
        offset += r["nbytes"]
    body = {k: _unpack(v, arrays) for k, v in head["body"].items()}
    return _build(cls, body)
