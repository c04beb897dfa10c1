"""What every scenario shares: the report, the abort, the state machine, the trial and the scorer.

A scenario (:mod:`labkit.sim.bench`, :mod:`labkit.sim.greenhouse`) runs one pick as a state
machine built on :class:`StateMachine`: its coordinator enters states (:meth:`StateMachine._enter`,
which also keeps the task's time budget), and a step that cannot go on raises :class:`Abort` with
the scenario's own failure. :meth:`StateMachine.run` turns that into a failed :class:`TaskReport`,
and sorts every other exception into one of two kinds:

- *physically impossible* (:data:`PHYSICAL_ERRORS`: no IK branch, no feasible trajectory, a joint
  limit): the scenario's ``unreachable`` failure, as any robot would report it;
- *anything else* (a NaN from a vision bug, a shape error, a ``KeyError`` ...): a bug, never a
  physical failure. The report's failure is ``error`` and it keeps the formatted traceback.

Then the scenario's rig reads the ground truth at the end of the trial into a :class:`Truth` and
scores it with :func:`score`, a pure function of the truth and the controller's report; the result
is a :class:`TrialResult`, one row of ``trials.jsonl``. The controller never sees the truth; the
scorer sees nothing else of the world.

One scorer for every scenario: both put *items* somewhere (peppers into the bench's bin, peppers
cut from the plant into the greenhouse's tray), so one truth type says which items were targets,
which left their place (lifted off the table, cut from the plant) and which lie at rest at the
station. A trial succeeds if the controller says so *and* the truth agrees (exactly one item at
the station, a target, and nothing taken was lost on the way); else the truth says what went
wrong (:class:`ScoreFailure`).

>>> report = TaskReport(success=True)
>>> score(Truth(delivered={2}, targets={0, 1, 2}, taken={2}), report)
Outcome(success=True, failure=None)
>>> score(Truth(delivered={3}, targets={0, 1, 2}, taken={3}), report)  # a distractor in the bin
Outcome(success=False, failure='wrong_object')
>>> score(Truth(delivered=(), targets={0, 1, 2}, taken=()), report)    # the report lied
Outcome(success=False, failure='not_delivered')
"""

from __future__ import annotations

import traceback as _traceback
from dataclasses import asdict, dataclass, field
from enum import Enum

from labkit.errors import ConfigurationError, JointLimitError, TrajectoryError, UnreachableError

__all__ = [
    "Abort",
    "TaskReport",
    "StateMachine",
    "PHYSICAL_ERRORS",
    "ERROR",
    "ScoreFailure",
    "Truth",
    "Outcome",
    "score",
    "error_detail",
    "TrialResult",
    "error_result",
]

#: The exceptions that mean "cannot be done physically": they end a pick as ``unreachable``.
#: (:class:`~labkit.errors.TrajectoryTooFastError` is a :class:`~labkit.errors.TrajectoryError`.)
PHYSICAL_ERRORS = (UnreachableError, TrajectoryError, JointLimitError)
#: The failure of a trial that raised anything else: a bug, with its traceback kept.
ERROR = "error"


class Abort(Exception):
    """Ends a pick from deep inside a step: :meth:`StateMachine.run` turns it into a failed report.

    Parameters
    ----------
    failure : Enum
        The scenario's failure (its own ``Failure`` enum).
    detail : str
        What happened, in words (also the exception's message).

    >>> class Why(str, Enum):
    ...     LOST = "lost"
    >>> try:
    ...     raise Abort(Why.LOST, "the pepper left the image")
    ... except Abort as a:
    ...     a.failure.value, a.detail
    ('lost', 'the pepper left the image')
    """

    def __init__(self, failure: Enum, detail: str):
        super().__init__(detail)
        self.failure, self.detail = failure, detail


@dataclass
class TaskReport:
    """What a coordinator did: its verdict, the states it passed through (with their simulated
    times), and what it picked. Each scenario's report adds its own timings.

    Attributes
    ----------
    success : bool
        The controller's own verdict (the scorer checks it against the truth).
    failure : Enum or None
        The scenario's failure if the controller gave up, ``Failure.ERROR`` after a bug.
    detail : str
        What happened, in words (``"<ExcType>: message"`` after a bug).
    states : list of (str, float)
        Each state entered and the simulated time (s) it was entered at.
    target : object or None
        The detection the controller went for.
    n_detections : int
        How many targets the vision reported in the first look.
    traceback : str or None
        The formatted traceback of a bug (failure ``error``), else None.
    """

    success: bool = False
    failure: Enum | None = None
    detail: str = ""
    states: list = field(default_factory=list)
    target: object | None = None
    n_detections: int = 0
    traceback: str | None = None

    @property
    def move_to_target_s(self) -> float | None:
        """Table 1's first column (simulated s); None unless the scenario's report times it."""
        return None

    @property
    def target_to_station_s(self) -> float | None:
        """Table 1's second column (simulated s); None unless the scenario's report times it."""
        return None


def error_detail(exc: BaseException) -> str:
    """How a bug is described in a report's and a trial's ``detail``: ``"<ExcType>: message"``.

    >>> error_detail(KeyError("red"))
    "KeyError: 'red'"
    """
    return f"{type(exc).__name__}: {exc}"


class StateMachine:
    """The skeleton of every scenario's coordinator: states, the time budget, failure and recovery.

    A scenario subclasses it, sets the four class attributes below, gives it ``io`` (the rig's
    I/O; only its clock ``io.time`` is used here) and writes :meth:`_run`, the pick's steps, each
    begun with :meth:`_enter`. :meth:`run` does the rest.

    Attributes
    ----------
    State : Enum class
        The scenario's states; it must have ``DONE`` and ``FAILED``.
    Failure : Enum class
        The scenario's failures; it must have ``UNREACHABLE``, ``TIMEOUT`` and ``ERROR``.
    Report : TaskReport subclass
        The scenario's report.
    timeout_s : float
        The task's budget in simulated seconds (entering a state later aborts with ``TIMEOUT``).
    """

    State: type[Enum]
    Failure: type[Enum]
    Report: type[TaskReport] = TaskReport
    timeout_s: float

    def _enter(self, state: Enum) -> None:
        """Record ``state`` with the time now; past the budget, abort with ``Failure.TIMEOUT``."""
        t = self.io.time
        self.report.states.append((state.value, round(t, 6)))
        if t > self.timeout_s and state not in (self.State.DONE, self.State.FAILED):
            raise Abort(
                self.Failure.TIMEOUT, f"task exceeded {self.timeout_s} s in state {state.value}"
            )

    def _run(self, report: TaskReport) -> None:
        """The pick's steps (the scenario's; raise :class:`Abort` to give up)."""
        raise NotImplementedError

    def _recover(self) -> None:
        """After a failure: leave the robot safe (open the hand, go home ...), best effort.

        Physically impossible moves (:data:`PHYSICAL_ERRORS`) are ignored here; anything else is
        a bug and makes the trial an ``error``.
        """

    def run(self) -> TaskReport:
        """Run one pick; always returns the report (a bug ends it with failure ``error``)."""
        rep = self.report = self.Report()
        try:
            try:
                self._run(rep)
            except PHYSICAL_ERRORS as exc:  # a plan that cannot be made (limits, reach, path)
                raise Abort(self.Failure.UNREACHABLE, error_detail(exc)) from None
            rep.success = True
            self._enter(self.State.DONE)
            return rep
        except Abort as a:
            self._fail(a.failure, a.detail)
        except Exception as exc:  # noqa: BLE001 - a bug: recorded with its traceback, not hidden
            self._fail(self.Failure.ERROR, error_detail(exc), _traceback.format_exc())
        try:
            self._recover()
        except PHYSICAL_ERRORS:
            pass  # best effort: the next trial rebuilds the world anyway
        except Exception as exc:  # noqa: BLE001 - a bug in the recovery is a bug of the trial
            if rep.traceback is None:
                rep.detail = f"while recovering from {rep.failure.value}: {error_detail(exc)}"
                rep.failure, rep.traceback = self.Failure.ERROR, _traceback.format_exc()
        return rep

    def _fail(self, failure: Enum, detail: str, tb: str | None = None) -> None:
        rep = self.report
        rep.success, rep.failure, rep.detail, rep.traceback = False, failure, detail, tb
        rep.states.append((self.State.FAILED.value, round(self.io.time, 6)))


class ScoreFailure(str, Enum):
    """The failures only the scorer can see (every scenario's ``Failure`` has the same values)."""

    WRONG_OBJECT = "wrong_object"  # something that is not a target reached the station
    DROPPED = "dropped"  # an item was taken (lifted, cut) but nothing reached the station
    NOT_DELIVERED = "not_delivered"  # the controller says it succeeded, the station says no


def _indices(values, name: str) -> frozenset:
    out = frozenset(int(v) for v in values)
    if any(v < 0 for v in out):
        raise ConfigurationError(f"{name} holds item indices >= 0, got {sorted(out)}")
    return out


@dataclass(frozen=True)
class Truth:
    """The ground truth at the end of a trial, as the scorer sees it: sets of item indices.

    Parameters
    ----------
    delivered : iterable of int
        Items at rest at the station (in the bench's bin, in the greenhouse's tray).
    targets : iterable of int
        Items the task is after (the bench's peppers, not its distractors; every hanging pepper).
    taken : iterable of int
        Items that left their place during the trial (lifted clear of the table, cut from the
        plant).
    """

    delivered: frozenset
    targets: frozenset
    taken: frozenset

    def __post_init__(self):
        for name in ("delivered", "targets", "taken"):
            object.__setattr__(self, name, _indices(getattr(self, name), name))


@dataclass(frozen=True)
class Outcome:
    """A scored trial: ``success``, and ``failure`` (None on success) as a string."""

    success: bool
    failure: str | None


def score(truth: Truth, report: TaskReport) -> Outcome:
    """Score a trial from the ground truth and the controller's report (a pure function).

    - The controller gave up (``report.success`` False): its own failure passes through
      (``error`` after a bug).
    - It says it succeeded: a success if exactly one item is at the station, it is a target, and
      every item taken is there; otherwise, in this order, ``wrong_object`` (a non-target at the
      station), ``dropped`` (something taken, nothing at the station) or ``not_delivered``.

    Parameters
    ----------
    truth : Truth
    report : TaskReport
        Only ``success`` and ``failure`` are read.

    Returns
    -------
    Outcome

    >>> score(Truth({1}, {0, 1}, {1, 0}), TaskReport(success=True))  # item 0 fell on the way
    Outcome(success=False, failure='not_delivered')
    >>> score(Truth((), {0}, {0}), TaskReport(success=True))
    Outcome(success=False, failure='dropped')
    """
    if not report.success:
        if report.failure is None:
            raise ConfigurationError("a failed report must name its failure (report.failure)")
        return Outcome(False, str(getattr(report.failure, "value", report.failure)))
    delivered, targets, taken = truth.delivered, truth.targets, truth.taken
    if len(delivered) == 1 and delivered <= targets and taken <= delivered:
        return Outcome(True, None)
    if delivered - targets:
        return Outcome(False, ScoreFailure.WRONG_OBJECT.value)
    if taken and not delivered:
        return Outcome(False, ScoreFailure.DROPPED.value)
    return Outcome(False, ScoreFailure.NOT_DELIVERED.value)


@dataclass(frozen=True)
class TrialResult:
    """One scored trial (a row of ``trials.jsonl``).

    ``failure`` is the scenario's failure value, or ``"error"`` (:data:`ERROR`) when the trial
    raised something that is not a physical impossibility: then ``detail`` is
    ``"<ExcType>: message"`` and ``traceback`` the formatted traceback. Such a trial is a bug, not
    a data point (the experiment leaves it out of Table 2 and exits non-zero).
    """

    trial: int
    seed: int
    success: bool
    failure: str | None
    move_to_target_s: float | None
    target_to_station_s: float | None
    detail: str = ""
    n_detections: int = 0
    target_kind: str | None = None
    position_error_mm: float | None = None
    sim_time_s: float = 0.0
    #: The only field that varies between runs of the same trial.
    wall_time_s: float = field(default=0.0, compare=False)
    states: list = field(default_factory=list)
    traceback: str | None = None

    def to_json(self) -> dict:
        return asdict(self)


def scored_result(
    seed: int,
    trial: int | None,
    rep,
    outcome,
    *,
    target_kind: str | None,
    position_error_mm: float | None,
    sim_time_s: float,
    wall_time_s: float,
) -> TrialResult:
    """The :class:`TrialResult` of a trial that ran: the scorer's ``outcome`` (:func:`score`), the
    coordinator's report ``rep`` (its timings, detail, states) and what the scenario measured."""
    return TrialResult(
        trial=int(seed if trial is None else trial),
        seed=int(seed),
        success=outcome.success,
        failure=outcome.failure,
        move_to_target_s=rep.move_to_target_s,
        target_to_station_s=rep.target_to_station_s,
        detail=rep.detail,
        n_detections=rep.n_detections,
        target_kind=target_kind,
        position_error_mm=position_error_mm,
        sim_time_s=sim_time_s,
        wall_time_s=wall_time_s,
        states=rep.states,
        traceback=rep.traceback,
    )


def error_result(seed: int, trial: int | None, exc: BaseException, wall_time_s: float = 0.0):
    """The :class:`TrialResult` of a trial that raised ``exc`` outside its coordinator (a bug).

    >>> r = error_result(7, None, KeyError("red"))
    >>> r.success, r.failure, r.detail, r.traceback.splitlines()[-1]
    (False, 'error', "KeyError: 'red'", "KeyError: 'red'")
    """
    return TrialResult(
        trial=int(seed if trial is None else trial),
        seed=int(seed),
        success=False,
        failure=ERROR,
        move_to_target_s=None,
        target_to_station_s=None,
        detail=error_detail(exc),
        wall_time_s=wall_time_s,
        traceback="".join(_traceback.format_exception(exc)),
    )
