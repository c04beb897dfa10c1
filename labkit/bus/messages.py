"""Every key expression and message type on labkit's bus, in one place (schema version 3).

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
``labkit/sim/tick``            :class:`Tick`        the lockstep clock: tick ``k``'s readings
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
]

#: The schema of every message below; bump it whenever a message's fields change or a message
#: type is added (2: :class:`Heartbeat`; 3: a standing answer, :attr:`TickAck.until` and
#: ``until_t``, the ``play`` action with its tolerances, :attr:`Tick.wake` and
#: :attr:`Tick.played`, :attr:`BaseStatus.until`; 4: :class:`RowTick`, the row harvest's, and
#: :attr:`BaseStatus.pose`; 5: the picking world's values, :class:`StereoFrame`,
#: :class:`GantryReading` and :class:`~labkit.sim.row.picking.PickSummary`).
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
KEY_TICK = f"{ROOT}/sim/tick"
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
    """

    op: str
    seq: int
    k: int
    args: dict = field(default_factory=dict)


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


def encode(msg) -> bytes:
    """One message as a frame of bytes (see the module's docstring for the layout).

    Raises :class:`labkit.errors.MessageSchemaError` for a message type not in
    :data:`MESSAGE_TYPES` or a value that cannot travel.
    """
    name = type(msg).__name__
    if MESSAGE_TYPES.get(name) is not type(msg):
        raise MessageSchemaError(f"{name} is not a bus message type (labkit.bus.messages)")
    blobs: list[np.ndarray] = []
    body = {f: _pack(getattr(msg, f), blobs) for f in _init_fields(type(msg))}
    arrays = [{"dtype": a.dtype.str, "shape": list(a.shape), "nbytes": a.nbytes} for a in blobs]
    head = {"v": SCHEMA_VERSION, "type": name, "body": body, "arrays": arrays}
    h = json.dumps(head, separators=(",", ":")).encode()
    return b"".join([_HEADER.pack(len(h)), h, *(a.tobytes() for a in blobs)])


def header(frame: bytes) -> dict:
    """The JSON header of a frame (its version, type and body with arrays as references), for
    tools that print messages (``labkit bus echo``) without building them."""
    frame = bytes(frame)
    if len(frame) < _HEADER.size:
        raise MessageSchemaError(f"a bus frame of {len(frame)} bytes is too short for a header")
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
