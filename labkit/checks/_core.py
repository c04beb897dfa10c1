"""The machinery every check shares: seeded cases, known mistakes, results, recording.

A check runs the student's function on many seeded cases and compares each answer with the
kit's reference. When an answer is wrong it does not stop at "assertion failed": it asks a list
of *known mistakes* -- each a function that returns what the mistaken code would return, with a
hint in a student's terms -- whether one of them explains every failing case, and reports that
hint. A mistake that predicts an answer must also agree with the student on the cases they got
right, so that an earlier mistake which happens to give the same wrong answers on the failing
cases does not "explain" a different one. Only when none does, it reports the first failing case
and the largest difference.

Every result is also appended, as one JSON line, to the file named by the environment variable
:data:`RESULTS_ENV` when it is set: that is how ``labkit grade`` collects the scores of a
notebook it runs in a separate kernel.
"""

from __future__ import annotations

import copy
import json
import math
import os
import time
import warnings
from dataclasses import asdict, dataclass, field
from typing import Any, Callable, Sequence

import numpy as np

__all__ = [
    "RESULTS_ENV",
    "Exercise",
    "EXERCISES",
    "exercise_for_check",
    "Case",
    "Mistake",
    "CheckResult",
    "ExerciseFailed",
    "run_check",
    "close",
    "close_angles",
]

#: Environment variable naming the JSON-lines file where every check appends its result.
RESULTS_ENV = "LABKIT_CHECK_RESULTS"

#: At most this many failing cases are tried against each known mistake.
MAX_FAILURES_DIAGNOSED = 5

#: Status words, as the grader prints them.
PASSED, FAILED, NOT_ATTEMPTED = "passed", "failed", "not attempted"


@dataclass(frozen=True)
class Exercise:
    """One graded exercise: ``id`` is ``"<notebook>.<name>"``, e.g. ``"01.rot_z"``."""

    id: str
    title: str
    check: str
    points: float = 1.0

    @property
    def notebook(self) -> str:
        return self.id.split(".", 1)[0]


#: Every exercise of the sequence, by id, in notebook order (filled by :func:`exercise`).
EXERCISES: dict[str, Exercise] = {}


def exercise(exercise_id: str, title: str, points: float = 1.0):
    """Register the decorated check function as the check of exercise ``exercise_id``."""

    def register(fn):
        if exercise_id in EXERCISES:
            raise RuntimeError(f"exercise {exercise_id} registered twice")
        EXERCISES[exercise_id] = Exercise(exercise_id, title, fn.__name__, points)
        fn.exercise = EXERCISES[exercise_id]
        return fn

    return register


def exercise_for_check(check_name: str) -> Exercise | None:
    """The exercise whose check function is called ``check_name`` (None if there is none)."""
    for ex in EXERCISES.values():
        if ex.check == check_name:
            return ex
    return None


@dataclass(frozen=True)
class Case:
    """Arguments of one call of the student's function, and how to say them to a student."""

    args: tuple
    label: str


@dataclass(frozen=True)
class Mistake:
    """A typical wrong answer: ``predict(*args)`` returns what the mistaken code would return.

    Alternatively ``test(got, expected, *args) -> bool`` says whether ``got`` shows the mistake
    (for mistakes that do not determine one answer, such as "one branch is missing").
    """

    hint: str
    predict: Callable | None = None
    test: Callable | None = None

    def explains(self, got, expected, args, compare) -> int:
        """2 if ``got`` shows the mistake, 1 if both are NaN everywhere (consistent, but no
        evidence), else 0."""
        try:
            with np.errstate(all="ignore"), warnings.catch_warnings():
                warnings.simplefilter("ignore")
                if self.test is not None:
                    return 2 if self.test(got, expected, *args) else 0
                wrong = self.predict(*args)
                if not _same_shape(got, wrong):
                    return 0
                g, w = _as_answer(got), _as_answer(wrong)
                nan_g, nan_w = ~np.isfinite(g), ~np.isfinite(w)
                if np.any(nan_g != nan_w):
                    return 0
                if np.all(nan_g):
                    return 1
                # the same mistake gives NaN in the same places (sqrt of a negative, arccos past 1)
                return 2 if compare(np.where(nan_g, 0.0, g), np.where(nan_w, 0.0, w)) else 0
        except Exception:  # a mistake model that does not apply to this case explains nothing
            return 0


@dataclass
class CheckResult:
    """What a check found. ``str(result)`` is the message shown to the student."""

    exercise: str
    title: str
    status: str
    message: str
    hint: str | None = None
    cases: int = 0
    cases_passed: int = 0
    points: float = 0.0
    max_points: float = 1.0
    elapsed_s: float = 0.0
    extra: dict = field(default_factory=dict)

    @property
    def passed(self) -> bool:
        return self.status == PASSED

    def to_dict(self) -> dict:
        d = asdict(self)
        d["passed"] = self.passed
        return d

    def __str__(self) -> str:
        mark = {PASSED: "PASSED", NOT_ATTEMPTED: "NOT ATTEMPTED"}.get(self.status, "FAILED")
        text = f"[{mark}] {self.exercise} {self.title}: {self.message}"
        if self.hint:
            text += f"\n  hint: {self.hint}"
        return text

    __repr__ = __str__


class ExerciseFailed(AssertionError):
    """Raised by a check whose exercise is not yet right; ``.result`` holds the details."""

    def __init__(self, result: CheckResult):
        super().__init__(str(result))
        self.result = result


# -- comparisons ---------------------------------------------------------------------------------
def _as_answer(x):
    try:
        return np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError):
        return None


def _same_shape(a, b) -> bool:
    a, b = _as_answer(a), _as_answer(b)
    return a is not None and b is not None and a.shape == b.shape


def close(atol: float = 1e-9, rtol: float = 1e-9) -> Callable:
    """Compare answers elementwise: same shape and ``allclose``."""

    def compare(got, expected) -> bool:
        g, e = _as_answer(got), _as_answer(expected)
        if g is None or e is None or g.shape != e.shape:
            return False
        return bool(np.all(np.isfinite(g)) and np.allclose(g, e, atol=atol, rtol=rtol))

    return compare


def close_angles(atol: float = 1e-9, period: float = 2 * math.pi) -> Callable:
    """Compare angles modulo ``period`` (2 pi for joint angles, pi for an axis direction)."""

    def compare(got, expected) -> bool:
        g, e = _as_answer(got), _as_answer(expected)
        if g is None or e is None or g.shape != e.shape or not np.all(np.isfinite(g)):
            return False
        d = np.remainder(g - e + period / 2, period) - period / 2
        return bool(np.all(np.abs(d) <= atol))

    return compare


def _fmt(x) -> str:
    a = _as_answer(x)
    if a is None:
        return repr(x)
    if a.ndim == 0:
        return f"{float(a):.6g}"
    return np.array2string(a, precision=4, suppress_small=True, max_line_width=100)


def describe_difference(got, expected, detail: bool = True) -> str:
    """A student-readable account of how ``got`` differs from ``expected`` (arrays shown if
    ``detail``)."""
    g, e = _as_answer(got), _as_answer(expected)
    if g is None:
        return (
            f"your function returned {type(got).__name__} {got!r}, "
            f"expected numbers of shape {np.shape(expected)}"
        )
    if g.shape != e.shape:
        return f"your function returned shape {g.shape}, expected shape {e.shape}"
    if not np.all(np.isfinite(g)):
        return f"your answer contains NaN or infinity: {_fmt(g)}"
    if g.ndim == 0:
        return f"expected {_fmt(e)}, got {_fmt(g)}"
    i = np.unravel_index(int(np.argmax(np.abs(g - e))), g.shape)
    where = f"element {list(int(k) for k in i)}" if len(i) > 1 else f"element {int(i[0])}"
    text = f"{where} is {g[i]:.6g}, expected {e[i]:.6g}"
    return text + (f"; you returned\n{_fmt(g)}\nexpected\n{_fmt(e)}" if detail else "")


# -- running a check -------------------------------------------------------------------------------
def _record(result: CheckResult) -> None:
    path = os.environ.get(RESULTS_ENV)
    if not path:
        return
    with open(path, "a", encoding="utf-8") as fh:
        fh.write(json.dumps(result.to_dict(), default=str) + "\n")


def _call(fn, args):
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return fn(*copy.deepcopy(args))


def run_check(
    exercise_id: str,
    student: Callable,
    cases: Sequence[Case],
    reference: Callable,
    mistakes: Sequence[Mistake] = (),
    compare: Callable | None = None,
    raise_on_fail: bool = True,
    postprocess: Callable[[Any], Any] | None = None,
) -> CheckResult:
    """Run ``student`` on ``cases``, compare with ``reference``, diagnose, record and report.

    Parameters
    ----------
    exercise_id : str
        A key of :data:`EXERCISES`.
    student : callable
        The student's function; it is called with deep copies of each case's arguments.
    cases : sequence of Case
    reference : callable
        The kit's answer for the same arguments.
    mistakes : sequence of Mistake
        Known wrong answers, tried in order; the first that explains every failing case
        (at most :data:`MAX_FAILURES_DIAGNOSED`) gives the hint. A mistake with ``predict``
        must also give the student's answer on every passing case.
    compare : callable, optional
        ``compare(got, expected) -> bool``; :func:`close` by default.
    raise_on_fail : bool
        Raise :class:`ExerciseFailed` unless every case passes (what a notebook wants);
        tests pass False to inspect the result.
    postprocess : callable, optional
        Applied to the student's return value before comparing (e.g. ``np.sort``).

    Returns
    -------
    CheckResult
    """
    ex = EXERCISES[exercise_id]
    compare = compare or close()
    t0 = time.perf_counter()
    res = CheckResult(ex.id, ex.title, FAILED, "", cases=len(cases), max_points=ex.points)

    def finish() -> CheckResult:
        res.elapsed_s = time.perf_counter() - t0
        res.points = ex.points if res.passed else 0.0
        _record(res)
        if raise_on_fail and not res.passed:
            raise ExerciseFailed(res)
        return res

    if not callable(student):
        res.message = f"expected your function, got {type(student).__name__} {student!r}"
        return finish()
    failures, passes = [], []
    for case in cases:
        try:
            got = _call(student, case.args)
        except NotImplementedError:
            res.status = NOT_ATTEMPTED
            res.message = (
                "not attempted yet: replace `raise NotImplementedError` with your code "
                "and run this cell again"
            )
            return finish()
        except Exception as exc:  # student code: any error is feedback, not a crash of the check
            res.message = f"your function raised {type(exc).__name__}: {exc} (for {case.label})"
            return finish()
        if postprocess is not None:
            try:
                got = postprocess(got)
            except Exception:
                pass
        expected = reference(*case.args)
        if compare(got, expected):
            res.cases_passed += 1
            passes.append((case, got, expected))
        else:
            failures.append((case, got, expected))
    if not failures:
        res.status = PASSED
        res.message = f"all {len(cases)} cases agree with the kit's reference"
        return finish()
    case, got, expected = failures[0]
    tried = failures[:MAX_FAILURES_DIAGNOSED]
    for m in mistakes:
        # a predicted answer must be the student's on every case: failing ones and passing ones
        checked = tried if m.predict is None else tried + passes
        # all-NaN answers agree with a mistake that also gives NaN there, but only a case matched on
        # finite values shows it is this mistake
        verdicts = [m.explains(g, e, c.args, compare) for c, g, e in checked]
        if all(verdicts) and max(verdicts) == 2:
            res.hint = m.hint
            break
    res.message = (
        f"{len(failures)} of {len(cases)} cases wrong; first for {case.label}: "
        + describe_difference(got, expected, detail=res.hint is None)
    )
    return finish()
