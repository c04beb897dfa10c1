r"""Checks of notebook 09d (the robot's software, section 1.2 and Fig. 1 of the paper): a
heartbeat timeout chosen from the tick rate, the power-up order read from the processes'
dependencies, and the process that stopped the lockstep clock read from a bus trace.

The hints name the classic slips: ticks taken for seconds (or the rate for the period), the
arrival jitter forgotten or added, a timeout of one tick that raises false alarms; the
power-down order for the power-up one, the arm before the simulator, the table's or the
alphabet's order; the first process whose liveliness went (a hung process never goes), the
sender of the last message before the stop, the simulator (which only waits).

>>> def heartbeat_timeout(tick_rate_hz, detect_ticks, jitter_s):   # ticks taken for seconds
...     return detect_ticks - jitter_s
>>> check_heartbeat_timeout(heartbeat_timeout, raise_on_fail=False).hint.split(":")[0]
'ticks taken for seconds'
"""

from __future__ import annotations

import numpy as np

from labkit.checks._core import Case, Mistake, close, exercise, run_check

__all__ = [
    "check_heartbeat_timeout",
    "check_power_up_order",
    "check_process_that_stopped",
    "heartbeat_timeout_reference",
    "power_up_order_reference",
    "process_that_stopped_reference",
    "stop_trace",
    "watchdog_alarms",
    "ValidOrder",
    "PARTICIPANTS",
]

SEED = 1909
N_CASES = 12
TOL = 1e-12


# -- the heartbeat timeout -------------------------------------------------------------------------
def heartbeat_timeout_reference(tick_rate_hz, detect_ticks, jitter_s):
    r"""The longest watchdog timeout :math:`T` (s) that still sees a dead process within
    ``detect_ticks`` ticks of its last heartbeat, for heartbeats sent every tick
    (:math:`\Delta t = 1 / f`) that arrive up to ``jitter_s`` late:

    .. math:: T = N\,\Delta t - j .

    The watchdog restarts when a heartbeat *arrives* (up to :math:`j` after it was sent), so a
    death right after the heartbeat of time :math:`t_0` is seen at :math:`t_0 + j + T \le t_0 +
    N \Delta t`. It raises no false alarm as long as :math:`T > \Delta t + j`: the next
    heartbeat is sent :math:`\Delta t` later and may be :math:`j` late while the last one came
    on time. Both hold when :math:`(N - 1)\,\Delta t > 2 j`.
    """
    return detect_ticks / tick_rate_hz - jitter_s


def watchdog_alarms(arrivals_s, timeout_s, until_s=None) -> np.ndarray:
    """The times (s) a watchdog of ``timeout_s`` raises its alarm, for heartbeats that arrived
    at ``arrivals_s`` (sorted): each gap longer than the timeout raises one, at the last
    arrival plus the timeout; ``until_s`` (default: the last arrival) ends the watch, so a
    process that fell silent before it is seen too.

    >>> watchdog_alarms([0.0, 0.1, 0.2, 0.45], 0.15, until_s=1.0).round(3).tolist()
    [0.35, 0.6]
    """
    a = np.asarray(arrivals_s, dtype=np.float64)
    ends = np.append(a[1:], a[-1] if until_s is None else max(float(until_s), a[-1]))
    late = ends - a > timeout_s
    return a[late] + timeout_s


#: (tick rate Hz, ticks to see a death in) of the cases: the bench's 240 Hz clock and others.
_RATES = (240.0, 100.0, 50.0, 1000.0, 20.0, 125.0)


def _timeout_cases(seed: int) -> list[Case]:
    rng = np.random.default_rng(seed)
    cases = []
    for i in range(N_CASES):
        f = _RATES[i % len(_RATES)]
        n = int(rng.integers(3, 7))
        j = 0.0 if i % 5 == 4 else float(rng.uniform(0.05, 0.45)) / f  # a fraction of a tick
        cases.append(
            Case(
                (f, n, j),
                f"tick_rate_hz = {f:g}, detect_ticks = {n}, jitter_s = {j:.6g} "
                f"(one tick is {1e3 / f:.4g} ms)",
            )
        )
    return cases


@exercise(
    "09d.heartbeat_timeout",
    "heartbeat_timeout(tick_rate_hz, detect_ticks, jitter_s): a death seen within N ticks",
)
def check_heartbeat_timeout(heartbeat_timeout_student, raise_on_fail: bool | None = None):
    """Check ``heartbeat_timeout_student(tick_rate_hz, detect_ticks, jitter_s) -> float`` (s)
    at tick rates from 20 Hz to 1 kHz, with and without jitter."""
    mistakes = [
        Mistake(
            "ticks taken for seconds: detect_ticks counts ticks, and a tick lasts 1 / "
            "tick_rate_hz seconds, so N ticks are N / tick_rate_hz s: T = N / f - jitter_s",
            predict=lambda f, n, j: n - j,
        ),
        Mistake(
            "the rate taken for the period: a tick lasts 1 / tick_rate_hz seconds, not "
            "tick_rate_hz; T = N / f - jitter_s",
            predict=lambda f, n, j: n * f - j,
        ),
        Mistake(
            "jitter_s is in seconds already: convert the ticks to seconds and subtract the "
            "jitter after, T = N / f - jitter_s (not (N - jitter_s) / f)",
            predict=lambda f, n, j: (n - j) / f,
        ),
        Mistake(
            "the jitter is forgotten: the watchdog restarts when a heartbeat arrives, up to "
            "jitter_s after it was sent, so a death is seen up to jitter_s later; T = N / f - "
            "jitter_s",
            predict=lambda f, n, j: n / f,
        ),
        Mistake(
            "the jitter is added: a late heartbeat restarts the watchdog late and so eats into "
            "the N ticks, it does not add to them; T = N / f - jitter_s",
            predict=lambda f, n, j: n / f + j,
        ),
        Mistake(
            "the timeout is not longer than one tick plus the jitter: the next heartbeat of a "
            "live process comes a tick later and may be late, so this watchdog raises false "
            "alarms; T must exceed 1 / f + jitter_s, the longest is T = N / f - jitter_s",
            test=lambda got, expected, f, n, j: float(got) <= 1.0 / f + j,
        ),
    ]
    return run_check(
        "09d.heartbeat_timeout",
        heartbeat_timeout_student,
        _timeout_cases(SEED),
        heartbeat_timeout_reference,
        mistakes,
        compare=close(atol=TOL, rtol=1e-9),
        raise_on_fail=raise_on_fail,
    )


# -- the power-up order ----------------------------------------------------------------------------
class ValidOrder(list):
    """One power-up order (a list of names) that stands for every valid one: the check accepts
    any order in which each process comes after every process it needs."""

    def __init__(self, order, needs):
        super().__init__(order)
        self.needs = {p: tuple(n) for p, n in needs.items()}

    def accepts(self, got) -> bool:
        return _is_permutation(got, self.needs) and _first_too_early(got, self.needs) is None

    def __repr__(self) -> str:
        return f"{list(self)} (or any order with each process after the ones it needs)"


def _is_permutation(got, needs) -> bool:
    if isinstance(got, (str, bytes)) or not hasattr(got, "__iter__"):
        return False
    got = list(got)
    return all(isinstance(p, str) for p in got) and sorted(got) == sorted(needs)


def _first_too_early(order, needs):
    """The first ``(process, need)`` of ``order`` whose need comes later (None: a valid order)."""
    at = {p: i for i, p in enumerate(order)}
    for p in order:
        for q in needs[p]:
            if at[q] > at[p]:
                return p, q
    return None


def power_up_order_reference(needs):
    """An order to power the processes up in: each after every process it ``needs`` (Kahn's
    topological sort: repeatedly take the processes whose needs are all up; of those ready at
    once, in the order the table lists them). Returns a :class:`ValidOrder`.

    >>> power_up_order_reference({"arm": ["sim", "mobile"], "mobile": ["sim"], "sim": []})
    ['sim', 'mobile', 'arm'] (or any order with each process after the ones it needs)
    """
    up, order = set(), []
    while len(order) < len(needs):
        ready = [p for p in needs if p not in up and all(q in up for q in needs[p])]
        if not ready:
            raise ValueError(f"the dependencies {needs} have a cycle: no order powers them up")
        order += ready
        up |= set(ready)
    return ValidOrder(order, needs)


#: The bench's processes (the coordinator powers these three, section 1.2).
BENCH_NEEDS = {"arm": ("sim", "mobile"), "mobile": ("sim",), "sim": ()}
#: Processes of larger robots (drivers, sensors, the row harvest's platform), for the cases.
_EXTRA = ("lidar", "camera", "localiser", "gantry", "vision", "safety", "planner")


def _needs_cases(seed: int) -> list[Case]:
    rng = np.random.default_rng(seed)
    cases = [Case((dict(BENCH_NEEDS),), f"needs = {dict(BENCH_NEEDS)} (the bench)")]
    for _ in range(N_CASES - 1):
        extra = list(rng.choice(_EXTRA, size=int(rng.integers(2, 6)), replace=False))
        # a random order of the processes is a valid power-up order; draw needs consistent with it
        names = ["sim"] + list(rng.permutation(["mobile", "arm", *extra]))
        needs = {}
        for i, p in enumerate(names):
            earlier = names[:i]
            k = int(rng.integers(1, min(3, len(earlier)) + 1)) if earlier else 0
            picked = list(rng.choice(earlier, size=k, replace=False)) if k else []
            if p == "arm" and "sim" not in picked:
                picked.append("sim")  # the arm reads the joints and the clock from the drivers
            needs[p] = tuple(str(q) for q in picked)
        listed = {p: needs[p] for p in rng.permutation(names)}  # the table in another order
        cases.append(Case((listed,), f"needs = {listed}"))
    return cases


def _order_compare(got, expected) -> bool:
    return isinstance(expected, ValidOrder) and expected.accepts(got)


def _kahn(needs, reverse_edges=False):
    if reverse_edges:  # "p needs q" read as "q needs p"
        flipped = {p: [] for p in needs}
        for p, qs in needs.items():
            for q in qs:
                flipped[q].append(p)
        needs = flipped
    return list(power_up_order_reference(needs))


@exercise("09d.power_up_order", "power_up_order(needs): each process after the processes it needs")
def check_power_up_order(power_up_order_student, raise_on_fail: bool | None = None):
    """Check ``power_up_order_student(needs) -> list of str`` on the bench's processes and on
    larger robots' (any valid order passes)."""
    perm = _is_permutation
    mistakes = [
        Mistake(
            "every process must appear exactly once: return a list of all the processes "
            "(the keys of needs), none left out and none twice",
            test=lambda got, e, needs: not perm(got, needs),
        ),
        Mistake(
            "this is the power-down order: a process is powered up after the processes it "
            "needs (they come first) and powered down before them, in the reverse order",
            test=lambda got, e, needs: perm(got, needs) and e.accepts(list(got)[::-1]),
        ),
        Mistake(
            "alphabetical order is not the dependency order (the arm would come before the "
            "simulator): put each process after everything it needs",
            test=lambda got, e, needs: list(got) == sorted(needs),
        ),
        Mistake(
            "the processes are in the order the table lists them: that order is arbitrary; "
            "put each process after everything it needs",
            test=lambda got, e, needs: list(got) == list(needs),
        ),
        Mistake(
            "fewer needs does not mean earlier: a process with one need may need one with "
            "two; take, again and again, the processes whose needs are all up already",
            test=lambda got, e, needs: list(got) == sorted(needs, key=lambda p: len(needs[p])),
        ),
        Mistake(
            "the arm is powered up before the simulator: the arm's process needs the drivers' "
            "control period, the joints' readings and the clock before it can hold a pose, "
            "so the simulator (the drivers) comes first",
            test=lambda got, e, needs: (
                perm(got, needs) and list(got).index("arm") < list(got).index("sim")
            ),
        ),
        Mistake(
            "a process comes before one it needs: take, again and again, the processes whose "
            "needs are all up already (a topological sort)",
            test=lambda got, e, needs: perm(got, needs) and _first_too_early(got, needs),
        ),
    ]
    return run_check(
        "09d.power_up_order",
        power_up_order_student,
        _needs_cases(SEED + 1),
        power_up_order_reference,
        mistakes,
        compare=_order_compare,
        raise_on_fail=raise_on_fail,
    )


# -- which process stopped the clock ---------------------------------------------------------------
#: The processes that answer the simulator's ticks (labkit.bus.pick.PARTICIPANTS).
PARTICIPANTS = ("mobile", "arm", "coordinator")
#: Wall-clock seconds between messages in a synthetic trace, and a stop's length.
_MSG_S, _STOP_S = 2e-4, (0.5, 2.5)
#: A standing answer's ``until``: until an event (labkit.bus.messages.EVENT).
EVENT = 2**62


def _ticks(rows):
    return [r for r in rows if r.get("type") == "Tick"]


def _stop_tick(rows):
    """The tick the clock stood at longest: the widest wall-clock gap from a Tick to the next
    (to the trace's end after the last one)."""
    ticks = _ticks(rows)
    ends = [t["wall_s"] for t in ticks[1:]] + [rows[-1]["wall_s"]]
    gaps = [e - t["wall_s"] for t, e in zip(ticks, ends)]
    return ticks[int(np.argmax(gaps))]


def _first_acks(rows, k):
    first = {}
    for r in rows:
        if r.get("type") == "TickAck" and r.get("tick") == k and r["sender"] not in first:
            first[r["sender"]] = r["wall_s"]
    return first


def _who_held(rows, woken: bool = True) -> str:
    """The process that kept the clock waiting: at the tick the clock stood at longest, the
    participant the tick woke (its ``wake``; with ``woken`` false, any sender of acks, the
    mistake of forgetting that answers stand) whose first answer to that tick came last, or
    never."""
    tick = _stop_tick(rows)
    first = _first_acks(rows, tick["tick"])
    wake = (tick.get("body") or {}).get("wake")
    if woken and wake:
        who = sorted(wake)
    else:
        who = sorted({r["sender"] for r in rows if r.get("type") == "TickAck"})
    return max(who, key=lambda p: first.get(p, np.inf))


def process_that_stopped_reference(rows) -> str:
    """Which process stopped the lockstep clock in the trace ``rows``
    (:func:`labkit.bus.trace.read_trace`): the clock steps only when every participant's answer
    stands for the tick, so the tick it stood at longest (the widest wall-clock gap to the next
    Tick, or to the trace's end) is one some process did not answer; the Tick names in its
    ``wake`` the processes that had to answer it (the others' answers stood), and the culprit
    is the one of them whose first :class:`~labkit.bus.messages.TickAck` of that tick came last
    (a process that died answers only once it is restarted; one that hangs, late or never)."""
    return _who_held(rows)


def stop_trace(case: int, seed: int = SEED + 2) -> list[dict]:
    """The synthetic trace of :func:`check_process_that_stopped`'s case ``case`` (rows as
    :func:`labkit.bus.trace.read_trace` gives them): a lockstep run of the four processes in
    which one participant dies (and is restarted, or not) or hangs for a while, then the
    power-down. The arm and the coordinator answer every tick; the mobile platform's answer
    stands (``until``) from tick 0 on, so the ticks do not wake it, unless it is the one that
    stops (its fault's tick wakes it, as the kit's fault injection does)."""
    rng = np.random.default_rng([seed, case])
    culprit = PARTICIPANTS[(case // 3) % len(PARTICIPANTS)]
    how = ("restarted", "hangs", "dies")[case % 3]
    n_ticks = int(rng.integers(30, 60))
    k_stop = int(rng.integers(8, n_ticks - 5))
    k_mobile = k_stop if culprit == "mobile" else -1
    rows: list[dict] = []
    clock = [0.0]

    def put(kind, sender, tick, key=None, body=None, dt=None):
        clock[0] += _MSG_S * (1 + rng.random()) if dt is None else dt
        rows.append(
            {
                "i": len(rows),
                "wall_s": round(clock[0], 6),
                "key": key or f"labkit/{sender}/{kind.lower()}",
                "type": kind,
                "sender": sender,
                "tick": tick,
                "bytes": int(rng.integers(60, 400)),
                "body": body if body is not None else {"k": tick},
            }
        )

    def ack(p, k, action):
        put("TickAck", p, k, f"labkit/{p}/ack", {"process": p, "k": k, "action": action})

    def alive(p, up, k):
        put("alive" if up else "gone", p, k, f"labkit/alive/{p}", {})

    for p in ("sim", *PARTICIPANTS):
        alive(p, True, -1)
    for p in ("sim", "mobile", "arm"):
        put("Power", "coordinator", -1, f"labkit/{p}/power", {"target": p, "on": True})
        put("ProcessState", p, -1, f"labkit/{p}/state", {"process": p, "on": True})
    driver = "arm"
    for k in range(n_ticks):
        woken = [p for p in PARTICIPANTS if p != "mobile" or k == 0 or (k == k_stop == k_mobile)]
        put("Tick", "sim", k, "labkit/sim/tick", {"k": k, "wake": woken})
        if k % 7 == 0:
            put("Call", "coordinator", k, "labkit/arm/call", {"op": "move_joints", "k": k})
        order = [str(p) for p in rng.permutation(woken)]
        if k == k_stop:
            order.remove(culprit)
            order.append(culprit)  # its answer is what the clock waits for
        for p in order:
            if k == k_stop and p == culprit:
                stop = float(rng.uniform(*_STOP_S))
                if how == "hangs":
                    clock[0] += stop
                else:
                    alive(p, False, k)
                    if how == "dies":  # not restarted: the run ends here, the others time out
                        clock[0] += stop
                        put("gone", "coordinator", k, "labkit/alive/coordinator", {})
                        rows[-1]["body"] = {}
                        return rows
                    clock[0] += stop
                    alive(p, True, k)
                    put("Power", "coordinator", k, f"labkit/{p}/power", {"target": p, "on": True})
                    put("ProcessState", p, k, f"labkit/{p}/state", {"process": p, "on": True})
            if p == "mobile":
                put("BaseStatus", "mobile", k, "labkit/mobile/status")
                put(
                    "TickAck",
                    p,
                    k,
                    f"labkit/{p}/ack",
                    {"process": p, "k": k, "action": "idle", "until": EVENT},
                )
                continue
            ack(p, k, "command" if p == driver else ("wait" if p == "coordinator" else "idle"))
    put("PickDone", "coordinator", n_ticks - 1, "labkit/coordinator/done", {})
    for p in ("arm", "mobile", "sim"):
        put("Power", "coordinator", n_ticks - 1, f"labkit/{p}/power", {"target": p, "on": False})
        put("ProcessState", p, n_ticks - 1, f"labkit/{p}/state", {"process": p, "on": False})
        alive(p, False, n_ticks - 1)
    alive("coordinator", False, n_ticks - 1)
    return rows


def _stop_cases(seed: int) -> list[Case]:
    cases = []
    for i in range(N_CASES):
        rows = stop_trace(i, seed)
        n = len(_ticks(rows))
        cases.append(
            Case(
                (rows,),
                f"trace {i}: {n} ticks, {len(rows)} rows (checks.robots_software.stop_trace({i}))",
            )
        )
    return cases


def _first_gone(rows):
    return next((r["sender"] for r in rows if r.get("type") == "gone"), None)


def _last_gone(rows):
    return next((r["sender"] for r in reversed(rows) if r.get("type") == "gone"), None)


def _last_before_stop(rows):
    """The sender of the message before the widest wall-clock gap of the trace."""
    wall = np.array([r["wall_s"] for r in rows])
    return rows[int(np.argmax(np.diff(wall)))]["sender"]


def _earliest_answer(rows):
    first = _first_acks(rows, _stop_tick(rows)["tick"])
    return min(first, key=first.get) if first else None


def _fewest_messages(rows):
    n = {p: sum(r["sender"] == p for r in rows) for p in ("sim", *PARTICIPANTS)}
    return min(n, key=n.get)


@exercise(
    "09d.process_that_stopped",
    "process_that_stopped(rows): which process held the lockstep clock, from a trace",
)
def check_process_that_stopped(process_that_stopped_student, raise_on_fail: bool | None = None):
    """Check ``process_that_stopped_student(rows) -> str`` on synthetic traces in which a
    process dies and is restarted, dies for good, or hangs."""
    mistakes = [
        Mistake(
            "the simulator does not stop the clock, it waits: it publishes the next tick "
            "once every process has answered this one; name the process it waited for",
            test=lambda got, e, rows: got == "sim",
        ),
        Mistake(
            "you took the first process whose liveliness went (a 'gone' row): a process can "
            "hang and hold the clock without dying, and the processes that go at the end are "
            "the power-down; find the tick the clock stood at and who answered it last",
            test=lambda got, e, rows: got == _first_gone(rows),
        ),
        Mistake(
            "the last process to go is the end of the power-down, not the stop: find the tick "
            "the clock stood at (the widest gap between two Ticks) and who answered it last",
            test=lambda got, e, rows: got == _last_gone(rows),
        ),
        Mistake(
            "the last message before the stop came from a process that was still working (it "
            "had answered); the one that stopped the clock is the one whose answer to that "
            "tick came last, or never",
            test=lambda got, e, rows: got == _last_before_stop(rows),
        ),
        Mistake(
            "that process had no answer to give: its answer stood (a TickAck with 'until' "
            "covers many ticks), so the tick did not wake it; look only at the processes the "
            "Tick names in its 'wake'",
            test=lambda got, e, rows: got == _who_held(rows, woken=False) != e,
        ),
        Mistake(
            "that process answered the tick the clock stood at first: the clock waits for the "
            "*last* answer, so look for the latest first TickAck of that tick (or none)",
            test=lambda got, e, rows: got == _earliest_answer(rows),
        ),
        Mistake(
            "counting messages over the whole run does not say who held the clock: look at "
            "the tick the clock stood at, and who answered it last",
            test=lambda got, e, rows: got == _fewest_messages(rows),
        ),
    ]
    return run_check(
        "09d.process_that_stopped",
        process_that_stopped_student,
        _stop_cases(SEED + 2),
        process_that_stopped_reference,
        mistakes,
        compare=lambda got, expected: isinstance(got, str) and got == expected,
        raise_on_fail=raise_on_fail,
    )
