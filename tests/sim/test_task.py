"""labkit.sim.task on its own (no PyBullet): the scorer for every outcome, and the state machine's
line between a physical failure and a bug."""

from enum import Enum

import numpy as np
import pytest

from labkit.errors import (
    ConfigurationError,
    JointLimitError,
    NonFiniteError,
    ShapeError,
    TrajectoryError,
    TrajectoryTooFastError,
    UnreachableError,
)
from labkit.sim.bench.coordinator import Failure
from labkit.sim.greenhouse.control import GreenhouseFailure
from labkit.sim.task import (
    ERROR,
    Abort,
    Outcome,
    ScoreFailure,
    StateMachine,
    TaskReport,
    TrialResult,
    Truth,
    error_result,
    score,
)

#: A bench scene: peppers 0-2 are targets, item 3 is a distractor.
TARGETS = {0, 1, 2}


def _report(success=True, failure=None):
    return TaskReport(success=success, failure=failure)


# -- the scorer, one outcome at a time -------------------------------------------------------------
def test_one_target_taken_and_delivered_is_a_success():
    assert score(Truth({1}, TARGETS, {1}), _report()) == Outcome(True, None)


def test_a_delivered_target_need_not_be_seen_taken():
    # the truth of "taken" is sampled (BenchWorld.watch); what is in the bin was carried there
    assert score(Truth({1}, TARGETS, ()), _report()) == Outcome(True, None)


def test_a_distractor_at_the_station_is_the_wrong_object():
    assert score(Truth({3}, TARGETS, {3}), _report()) == Outcome(False, "wrong_object")
    # ... also next to a target
    assert score(Truth({1, 3}, TARGETS, {1, 3}), _report()) == Outcome(False, "wrong_object")


def test_taken_but_nothing_at_the_station_is_dropped():
    assert score(Truth((), TARGETS, {2}), _report()) == Outcome(False, "dropped")


def test_a_success_the_station_does_not_show_is_not_delivered():
    # nothing moved at all: the controller's claim is all there is
    assert score(Truth((), TARGETS, ()), _report()) == Outcome(False, "not_delivered")
    # two targets in the bin is not "one pick"
    assert score(Truth({0, 1}, TARGETS, {0, 1}), _report()) == Outcome(False, "not_delivered")
    # one delivered, but another one taken was lost on the way
    assert score(Truth({0}, TARGETS, {0, 1}), _report()) == Outcome(False, "not_delivered")


@pytest.mark.parametrize("failure", list(Failure), ids=lambda f: f.value)
def test_the_controllers_own_bench_failures_pass_through(failure):
    # whatever the truth says: a controller that gave up failed, for its own reason
    for truth in (Truth({1}, TARGETS, {1}), Truth((), TARGETS, ())):
        assert score(truth, _report(False, failure)) == Outcome(False, failure.value)


@pytest.mark.parametrize("failure", list(GreenhouseFailure), ids=lambda f: f.value)
def test_the_controllers_own_greenhouse_failures_pass_through(failure):
    assert score(Truth({0}, {0, 1}, {0}), _report(False, failure)) == Outcome(False, failure.value)


def test_a_failed_report_without_a_failure_is_refused():
    with pytest.raises(ConfigurationError, match="must name its failure"):
        score(Truth((), TARGETS, ()), _report(False, None))


def test_every_scorer_failure_is_a_bench_failure_and_the_greenhouse_has_all_it_can_see():
    bench = {f.value for f in Failure}
    greenhouse = {f.value for f in GreenhouseFailure}
    assert {f.value for f in ScoreFailure} <= bench
    # every pepper on the plant is a target: wrong_object cannot happen there
    assert {"dropped", "not_delivered", ERROR} <= greenhouse
    assert ERROR in bench


def test_truth_takes_any_iterable_and_refuses_negative_indices():
    t = Truth([2, 2], range(3), np.array([1]))
    assert t.delivered == frozenset({2}) and t.targets == frozenset({0, 1, 2})
    assert t.taken == frozenset({1})
    with pytest.raises(ConfigurationError, match="taken"):
        Truth((), (), (-1,))


# -- the state machine --------------------------------------------------------------------------
class _Clock:
    def __init__(self):
        self.time = 0.0


class _State(str, Enum):
    START = "start"
    WORK = "work"
    DONE = "done"
    FAILED = "failed"


class _Failure(str, Enum):
    UNREACHABLE = "unreachable"
    TIMEOUT = "timeout"
    LOST = "lost"
    ERROR = ERROR


class _Machine(StateMachine):
    """Enters START and WORK, then does ``step`` (a function of the I/O); records recoveries."""

    State, Failure, timeout_s = _State, _Failure, 10.0

    def __init__(self, step, recover=None):
        self.io, self.step, self.recover, self.recovered = _Clock(), step, recover, 0

    def _run(self, rep):
        self._enter(_State.START)
        self.io.time += 1.0
        self._enter(_State.WORK)
        self.step(self.io)

    def _recover(self):
        self.recovered += 1
        if self.recover is not None:
            self.recover()


def _raise(exc):
    def step(*_):
        raise exc

    return step


def test_a_finished_run_is_a_success_with_its_states_and_times():
    rep = _Machine(lambda io: None).run()
    assert rep.success and rep.failure is None and rep.traceback is None
    assert rep.states == [("start", 0.0), ("work", 1.0), ("done", 1.0)]


def test_an_abort_fails_with_its_reason_and_recovers():
    m = _Machine(_raise(Abort(_Failure.LOST, "gone")))
    rep = m.run()
    assert not rep.success and rep.failure is _Failure.LOST and rep.detail == "gone"
    assert rep.states[-1] == ("failed", 1.0) and m.recovered == 1 and rep.traceback is None


@pytest.mark.parametrize(
    "exc",
    [
        UnreachableError("0.1 m beyond reach"),
        TrajectoryError("the line passes a singularity"),
        TrajectoryTooFastError("joint 4 is 3 times too fast", slowdown=3.0),
        JointLimitError("joint 2 outside its limits"),
    ],
    ids=lambda e: type(e).__name__,
)
def test_only_a_physical_impossibility_is_unreachable(exc):
    rep = _Machine(_raise(exc)).run()
    assert rep.failure is _Failure.UNREACHABLE and rep.traceback is None
    assert rep.detail == f"{type(exc).__name__}: {exc}"


@pytest.mark.parametrize(
    "exc",
    [
        NonFiniteError("position is NaN"),
        ShapeError("expected (3,), got (2,)"),
        ConfigurationError("the stroke is 0..0.08 m"),
        KeyError("red"),
        ZeroDivisionError("float division by zero"),
    ],
    ids=lambda e: type(e).__name__,
)
def test_any_other_exception_is_an_error_with_its_traceback(exc):
    m = _Machine(_raise(exc))
    rep = m.run()
    assert not rep.success and rep.failure is _Failure.ERROR
    assert rep.detail == f"{type(exc).__name__}: {exc}"
    assert "Traceback" in rep.traceback and "in step" in rep.traceback
    assert m.recovered == 1  # the robot is still left safe
    assert score(Truth((), {0}, ()), rep) == Outcome(False, "error")


def test_a_bug_in_the_recovery_is_an_error_and_a_physical_one_is_ignored():
    lost = _raise(Abort(_Failure.LOST, "gone"))
    rep = _Machine(lost, recover=_raise(KeyError("home"))).run()
    assert rep.failure is _Failure.ERROR and "while recovering from lost: KeyError" in rep.detail
    assert "home" in rep.traceback
    rep = _Machine(lost, recover=_raise(UnreachableError("home is out of reach"))).run()
    assert rep.failure is _Failure.LOST and rep.traceback is None


def test_the_budget_is_kept_when_a_state_is_entered():
    def slow(io):
        io.time = 11.0
        m._enter(_State.WORK)

    m = _Machine(slow)
    rep = m.run()
    assert rep.failure is _Failure.TIMEOUT and "exceeded 10.0 s in state work" in rep.detail


def test_an_error_trial_result_carries_the_traceback():
    try:
        {}["red"]
    except KeyError as exc:
        r = error_result(5, 2, exc, 0.1)
    assert isinstance(r, TrialResult) and (r.trial, r.seed, r.success) == (2, 5, False)
    assert r.failure == "error" and r.detail == "KeyError: 'red'"
    assert "KeyError: 'red'" in r.traceback and "test_task.py" in r.traceback
    assert r.to_json()["traceback"] == r.traceback
