"""The machinery every check shares: seeded cases, known mistakes, results, feedback, recording.

A check runs the student's function on many seeded cases and compares each answer with the
kit's reference. When an answer is wrong it does not stop at "assertion failed": it asks a list
of *known mistakes* -- each a function that returns what the mistaken code would return, with a
hint in a student's terms -- whether one of them explains **every** failing case, and reports that
hint. A mistake that predicts an answer must also agree with the student on the cases they got
right, so that a mistake which happens to give the same wrong answers on the failing cases does
not "explain" a different one. When none does, a few *relations* that can be read off the answers
themselves (the transpose, the opposite sign, a constant factor such as 1000 or 180/pi) are tried
the same way, and otherwise the first failing case is shown with what was expected.

Before comparing numbers a check looks at how the function behaves: ``None`` returned (a
forgotten ``return``), a list where an array is asked for, an input changed in place (each call
gets copies, compared with the originals afterwards), and calls the exercise forbids (found in
the names the function's code uses, recursively through the student's own helpers).

The result is a :class:`CheckResult`. In IPython or Jupyter it is shown as a short box -- the
verdict, the case, what was expected and what came back, the hint -- and *not* raised, so that
"Run All" goes on past an unsolved exercise; in a plain script a failed check raises
:class:`ExerciseFailed` unless ``raise_on_fail=False``. Every result is also appended, as one
JSON line, to the file named by the environment variable :data:`RESULTS_ENV` when it is set.
"""

from __future__ import annotations

import builtins
import copy
import html
import json
import math
import os
import sys
import time
import traceback
import types
import warnings
from dataclasses import asdict, dataclass, field
from typing import Any, Callable, Sequence

import numpy as np

from labkit.kinematics.rotations import wrap_angle

__all__ = [
    "RESULTS_ENV",
    "Exercise",
    "EXERCISES",
    "exercise_for_check",
    "check_exercise",
    "Case",
    "Mistake",
    "CheckResult",
    "ExerciseFailed",
    "run_check",
    "forbidden_for",
    "close",
    "close_angles",
    "in_ipython",
]

#: Environment variable naming the JSON-lines file where every check appends its result.
RESULTS_ENV = "LABKIT_CHECK_RESULTS"
#: attribute marking the grader's replay of a student's answers (see _kit_function)
GRADER_REPLAY = "__labkit_grader_replay__"
#: attributes of the grader's replay: the student's parameter names (for "changed its input
#: ``T`` in place"), and the names of a check's ``forbidden`` list that the student's function
#: reaches in its own kernel (the grader's probe walks the function there)
GRADER_PARAMS = "__labkit_grader_params__"
GRADER_USES = "__labkit_grader_uses__"
#: set by nbgrader while it autogrades a notebook
NBGRADER_ENV = "NBGRADER_EXECUTION"

#: Status words, as the grader prints them.
PASSED, FAILED, NOT_ATTEMPTED = "passed", "failed", "not attempted"

#: How deep attribute chains (``np.linalg.inv``) and the student's own helpers are followed when
#: looking for a forbidden call.
FORBIDDEN_SEARCH_DEPTH = 4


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
_CHECKS: dict[str, Callable] = {}
#: the ``forbidden`` list each exercise's check passed to :func:`run_check` (see forbidden_for)
_FORBIDDEN: dict[str, tuple] = {}


def exercise(exercise_id: str, title: str, points: float = 1.0):
    """Register the decorated check function as the check of exercise ``exercise_id``."""

    def register(fn):
        if exercise_id in EXERCISES:
            raise RuntimeError(f"exercise {exercise_id} registered twice")
        EXERCISES[exercise_id] = Exercise(exercise_id, title, fn.__name__, points)
        _CHECKS[exercise_id] = fn
        fn.exercise = EXERCISES[exercise_id]
        return fn

    return register


def exercise_for_check(check_name: str) -> Exercise | None:
    """The exercise whose check function is called ``check_name`` (None if there is none)."""
    for ex in EXERCISES.values():
        if ex.check == check_name:
            return ex
    return None


def check_exercise(exercise_id: str, student: Callable, raise_on_fail: bool = False):
    """Run the check of exercise ``exercise_id`` (a key of :data:`EXERCISES`) on ``student``.

    What a grader calls in its own process: returns the :class:`CheckResult` (``status`` is
    "passed", "failed" or "not attempted"; ``points``, ``to_dict()``), and raises nothing unless
    ``raise_on_fail``.
    """
    if exercise_id not in _CHECKS:
        raise KeyError(f"no exercise {exercise_id!r}; the exercises are {sorted(_CHECKS)}")
    return _CHECKS[exercise_id](student, raise_on_fail=raise_on_fail)


def forbidden_for(exercise_id: str) -> tuple:
    """What exercise ``exercise_id`` forbids: its check's ``forbidden`` list of ``(name,
    object)`` pairs, recorded when the check runs (empty before its first run). The grader asks
    the student's kernel whether the function reaches these objects there."""
    return _FORBIDDEN.get(exercise_id, ())


@dataclass(frozen=True)
class Case:
    """Arguments of one call of the student's function, and how to say them to a student."""

    args: tuple
    label: str


@dataclass(frozen=True)
class Mistake:
    """A typical wrong answer: ``predict(*args)`` returns what the mistaken code would return.

    Alternatively ``test(got, expected, *args) -> bool`` says whether ``got`` shows the mistake
    (for mistakes that do not determine one answer, such as "one branch is missing"); such a test
    must be narrow enough that another mistake cannot pass it.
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
                return _agrees(got, wrong, compare)
        except Exception:  # a mistake model that does not apply to this case explains nothing
            return 0


def _agrees(got, wrong, compare) -> int:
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


# -- relations read off the answers: true whenever they match, tried after the known mistakes ----
_FACTORS = (
    (180.0 / math.pi, "every wrong answer is 180/pi times the expected one: degrees for radians?"),
    (
        math.pi / 180.0,
        "every wrong answer is pi/180 times the expected one: radians converted "
        "again (the input is in radians already)?",
    ),
    (1000.0, "every wrong answer is 1000 times the expected one: a length in mm instead of m?"),
    (1e-3, "every wrong answer is 1/1000 of the expected one: a length in m read as mm?"),
    (
        100.0,
        "every wrong answer is 100 times the expected one: a percentage instead of a fraction?",
    ),
    (0.01, "every wrong answer is 1/100 of the expected one: a percentage divided again?"),
    (2.0, "every wrong answer is twice the expected one: a factor 2 too many (or a missing / 2)"),
    (0.5, "every wrong answer is half the expected one: a factor 2 missing (or an extra / 2)"),
    (-1.0, "every wrong answer is the negative of the expected one: a sign is flipped"),
)


def _relations(reference) -> list[Mistake]:
    def transposed(*args):
        e = np.asarray(reference(*args), float)
        if e.ndim != 2 or e.shape[0] == e.shape[1] and np.allclose(e, e.T):
            raise ValueError("no transpose to tell apart")
        return e.T

    def reversed_(*args):
        e = np.asarray(reference(*args), float)
        if e.ndim != 1 or e.size < 2 or np.allclose(e, e[::-1]):
            raise ValueError("no order to tell apart")
        return e[::-1]

    def floored(*args):
        e = np.asarray(reference(*args), float)
        if np.allclose(e, np.round(e)):
            raise ValueError("an integer answer: flooring changes nothing")
        return np.floor(e)

    out = [
        Mistake(
            "every wrong answer is the right one rounded down: `//` is floor division, "
            "use `/` (true division)",
            predict=floored,
        ),
        Mistake(
            "your answer is one more than the expected index: off by one -- Python counts from 0",
            predict=lambda *a: np.asarray(reference(*a)) + 1,
        ),
        Mistake(
            "every wrong answer is the transpose of the expected one: rows and columns swapped "
            "(or R where R^T belongs)",
            predict=transposed,
        ),
        Mistake(
            "every wrong answer holds the expected values in reverse order: check the order "
            "the exercise asks for",
            predict=reversed_,
        ),
    ]
    for k, hint in _FACTORS:
        out.append(Mistake(hint, predict=lambda *a, k=k: k * np.asarray(reference(*a), float)))
    return out


def _sign_flips(failures, passes, compare) -> str | None:
    """A hint when the same elements have the wrong sign on every failing case (a sign typo),
    and flipping them agrees with every passing case too."""
    mask = None
    for _, got, expected in failures:
        g, e = _as_answer(got), _as_answer(expected)
        if (
            g is None
            or e is None
            or g.shape != e.shape
            or g.ndim == 0
            or not np.all(np.isfinite(g))
        ):
            return None
        flipped = np.isclose(g, -e, atol=1e-9, rtol=1e-7) & ~np.isclose(g, e, atol=1e-9, rtol=1e-7)
        if mask is not None and mask.shape != flipped.shape:
            return None
        mask = flipped if mask is None else mask & flipped
    if mask is None or not mask.any():
        return None
    for _, got, expected in failures + passes:
        e = np.asarray(_as_answer(expected), float)
        if not compare(got, np.where(mask, -e, e)):
            return None
    where = ", ".join(
        str([int(k) for k in i]) if len(i) > 1 else str(int(i[0])) for i in np.argwhere(mask)
    )
    return (
        f"the sign of element {where} is flipped (in every case you got wrong), the rest is "
        "right: a sign typo there?"
    )


@dataclass
class CheckResult:
    """What a check found. Shown as a box in Jupyter; ``str(result)`` is the same box as text.

    ``message`` says what is wrong in one line; ``case``, ``expected`` and ``got`` show the
    first failing case; ``hint`` names the mistake when one explains every failing case;
    ``problems`` lists what was wrong with how the function behaves (an input changed in place, a
    list for an array, a forbidden call).
    """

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
    case: str | None = None
    expected: str | None = None
    got: str | None = None
    problems: list = field(default_factory=list)
    extra: dict = field(default_factory=dict)

    @property
    def passed(self) -> bool:
        return self.status == PASSED

    def to_dict(self) -> dict:
        d = asdict(self)
        d["passed"] = self.passed
        return d

    # -- the box ------------------------------------------------------------------------------
    def _verdict(self) -> str:
        if self.status == PASSED:
            return "PASSED"
        if self.status == NOT_ATTEMPTED:
            return "NOT ATTEMPTED YET"
        return "FAILED"

    def _rows(self) -> list[tuple[str, str]]:
        rows = [("", self.message)]
        for p in self.problems:
            rows.append(("problem", p))
        if self.case is not None:
            rows.append(("case", self.case))
        if self.expected is not None:
            rows.append(("expected", self.expected))
        if self.got is not None:
            rows.append(("you gave", self.got))
        if self.hint:
            rows.append(("hint", self.hint))
        return rows

    def __str__(self) -> str:
        lines = [f"[{self._verdict()}] {self.exercise} {self.title}"]
        for label, text in self._rows():
            head = f"  {label + ':':<10}" if label else "  "
            pad = " " * len(head)
            for i, line in enumerate(str(text).split("\n")):
                lines.append((head if i == 0 else pad) + line)
        return "\n".join(lines)

    __repr__ = __str__

    def _repr_html_(self) -> str:
        colour = {PASSED: "#2e7d32", NOT_ATTEMPTED: "#b26a00"}.get(self.status, "#c62828")
        rows = []
        for label, text in self._rows():
            body = html.escape(str(text))
            cell = (
                f"<pre style='margin:0;white-space:pre-wrap'>{body}</pre>" if "\n" in body else body
            )
            rows.append(
                f"<tr><td style='padding:2px 8px 2px 0;vertical-align:top;color:#555'>"
                f"{html.escape(label)}</td><td style='padding:2px 0;text-align:left'>{cell}</td>"
                "</tr>"
            )
        return (
            f"<div class='labkit-check' style='border:2px solid {colour};border-radius:6px;"
            "padding:6px 10px;margin:4px 0;font-family:sans-serif;font-size:13px'>"
            f"<div><b style='color:{colour}'>{self._verdict()}</b> "
            f"<code>{html.escape(self.exercise)}</code> {html.escape(self.title)}</div>"
            f"<table style='border:none;margin:4px 0 0 0'>{''.join(rows)}</table></div>"
        )

    def _repr_pretty_(self, p, cycle) -> None:
        p.text(str(self))

    def _ipython_display_(self) -> None:
        # a check shows its result itself; the same cell's echo of the returned value is skipped
        ip = _ipython()
        count = getattr(ip, "execution_count", None)
        if ip is not None and self.extra.get("_shown_at") == count:
            return
        self.extra["_shown_at"] = count
        from IPython.display import display

        display({"text/plain": str(self), "text/html": self._repr_html_()}, raw=True)


class ExerciseFailed(AssertionError):
    """Raised by a check whose exercise is not yet right (in a script); ``.result`` holds the
    details. IPython shows only the box, never a traceback into the kit."""

    def __init__(self, result: CheckResult):
        super().__init__(str(result))
        self.result = result

    def _render_traceback_(self) -> list[str]:
        return str(self.result).split("\n")


def _ipython():
    mod = sys.modules.get("IPython")
    return mod.get_ipython() if mod is not None else None


def in_ipython() -> bool:
    """True inside IPython or a Jupyter kernel (where a check shows a box instead of raising)."""
    return _ipython() is not None


# -- comparisons ---------------------------------------------------------------------------------
def _as_answer(x):
    if x is None:
        return None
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
        d = wrap_angle(g - e, period)
        return bool(np.all(np.abs(d) <= atol))

    return compare


def _fmt(x) -> str:
    """A value as a student reads it: plain numbers, never ``np.float64(...)``."""
    a = _as_answer(x)
    if a is None:
        return f"{type(x).__name__} {x!r}" if x is not None else "None"
    if a.ndim == 0:
        return f"{float(a):.6g}"
    return np.array2string(a, precision=4, suppress_small=True, max_line_width=100)


def describe_difference(got, expected) -> str:
    """A one-line account of how ``got`` differs from ``expected``."""
    g, e = _as_answer(got), _as_answer(expected)
    if g is None and isinstance(expected, (str, list)) and not _same_shape(expected, expected):
        return f"expected {expected!r}, got {type(got).__name__} {got!r}"[:300]
    if g is None:
        return f"your function returned {type(got).__name__}, expected numbers"
    if g.shape != e.shape:
        return f"your function returned shape {g.shape}, expected shape {e.shape}"
    if not np.all(np.isfinite(g)):
        return "your answer contains NaN or infinity"
    if g.ndim == 0:
        return f"expected {_fmt(e)}, got {_fmt(g)}"
    i = np.unravel_index(int(np.argmax(np.abs(g - e))), g.shape)
    where = f"element {[int(k) for k in i]}" if len(i) > 1 else f"element {int(i[0])}"
    return f"{where} is {float(g[i]):.6g}, expected {float(e[i]):.6g}"


# -- how the function behaves ----------------------------------------------------------------------
def _changed(before, after) -> bool:
    """Whether ``after`` (an argument after the call) differs from ``before`` (its original)."""
    if isinstance(before, np.ndarray):
        return not (
            isinstance(after, np.ndarray)
            and after.shape == before.shape
            and np.array_equal(after, before, equal_nan=before.dtype.kind in "fc")
        )
    if isinstance(before, (list, tuple)):
        return (
            type(after) is not type(before)
            or len(after) != len(before)
            or any(_changed(b, a) for b, a in zip(before, after))
        )
    if isinstance(before, dict):
        return (
            not isinstance(after, dict)
            or after.keys() != before.keys()
            or any(_changed(before[k], after[k]) for k in before)
        )
    return False  # numbers, functions, arm objects: not checked


def _param_names(fn, n: int) -> list[str]:
    given = getattr(fn, GRADER_PARAMS, None) if getattr(fn, GRADER_REPLAY, False) else None
    code = getattr(fn, "__code__", None)
    if given is not None:
        names = [str(x) for x in given]
    else:
        names = list(code.co_varnames[: code.co_argcount]) if code is not None else []
    return names + [f"argument {i + 1}" for i in range(len(names), n)]


def _code_names(code: types.CodeType) -> set[str]:
    names = set(code.co_names)
    for const in code.co_consts:
        if isinstance(const, types.CodeType):
            names |= _code_names(const)
    return names


#: The kit's own source directory: a function whose code lives here is not the student's.
_KIT_DIR = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _in_library(filename: str) -> bool:
    path = os.path.abspath(filename)
    return (
        path.startswith(_KIT_DIR + os.sep) or "site-packages" in path or path.startswith(sys.prefix)
    )


def _is_student_function(obj) -> bool:
    return isinstance(obj, types.FunctionType) and not _in_library(obj.__code__.co_filename)


def _reachable(fn, depth: int = FORBIDDEN_SEARCH_DEPTH) -> list:
    """Objects the code of ``fn`` can name: its globals, closure values and builtins, attribute
    chains of modules and kit objects over its code's names, recursively through the student's own
    helper functions."""
    seen_fns, found = set(), []
    todo = [fn]
    while todo:
        f = todo.pop()
        if id(f) in seen_fns or len(seen_fns) > 50:
            continue
        seen_fns.add(id(f))
        code = getattr(f, "__code__", None)
        if code is None:
            continue
        names = _code_names(code)
        g = getattr(f, "__globals__", {})
        level = [g[n] for n in names if n in g]
        level += [getattr(builtins, n) for n in names if n not in g and hasattr(builtins, n)]
        # a module imported inside the function is a local name, but it is in sys.modules
        level += [sys.modules[n] for n in names if n not in g and n in sys.modules]
        for cell in getattr(f, "__closure__", None) or ():
            try:
                level.append(cell.cell_contents)
            except ValueError:
                pass
        for _ in range(depth):
            found += level
            nxt = []
            for obj in level:
                if _is_student_function(obj):
                    todo.append(obj)
                walk = (
                    isinstance(obj, (types.ModuleType, type))
                    and (getattr(obj, "__name__", "") or "")
                    or type(obj).__module__.startswith("labkit")
                )
                if walk:
                    for n in names:
                        try:
                            nxt.append(getattr(obj, n))
                        except Exception:  # a lazy attribute that fails: not reachable
                            pass
            level = nxt
    return found


def _same_object(a, b) -> bool:
    return a is b or (getattr(a, "__func__", None) is not None and a.__func__ is b)


def _forbidden_reached(fn, forbidden) -> list[str]:
    """The names of ``forbidden`` (``(name, object)`` pairs) whose objects the code of ``fn``
    reaches (:func:`_reachable`); the grader's probe runs this in the student's kernel."""
    found = _reachable(fn) + [fn]
    return [name for name, target in forbidden if any(_same_object(o, target) for o in found)]


def _forbidden_uses(student, forbidden) -> list[str]:
    if getattr(student, GRADER_REPLAY, False):  # walked in the student's kernel by the grader
        used = getattr(student, GRADER_USES, ())
        return [name for name, _ in forbidden if name in used]
    return _forbidden_reached(student, forbidden)


def _kit_function(student) -> bool:
    """Whether ``student`` is one of the kit's functions (its code is in labkit/). The grader's
    replay of a student's answers (``labkit grade``) is marked with :data:`GRADER_REPLAY`; the
    grader checks the student's own function for the kit's code itself."""
    if getattr(student, GRADER_REPLAY, False):
        return False
    func = getattr(student, "__func__", student)
    func = getattr(func, "py_func", func)  # a numba dispatcher
    code = getattr(func, "__code__", None)
    if code is not None:
        return os.path.abspath(code.co_filename).startswith(_KIT_DIR + os.sep)
    return (getattr(func, "__module__", "") or "").split(".")[0] == "labkit"


def _student_frame(exc: BaseException, fn) -> str:
    """Where in the student's code ``exc`` was raised: 'line 3 of theta1: return a / b'."""
    name = getattr(fn, "__name__", "your function")
    frames = [fr for fr in traceback.extract_tb(exc.__traceback__) if not _in_library(fr.filename)]
    if not frames:
        return f"in {name}"
    fr = frames[-1]
    line = f": {fr.line.strip()}" if fr.line else ""
    return f"line {fr.lineno} of {fr.name}{line}"


# -- running a check -------------------------------------------------------------------------------
def _record(result: CheckResult) -> None:
    path = os.environ.get(RESULTS_ENV)
    if not path:
        return
    d = result.to_dict()
    d["extra"] = {k: v for k, v in d["extra"].items() if not k.startswith("_")}
    with open(path, "a", encoding="utf-8") as fh:
        fh.write(json.dumps(d, default=str) + "\n")


def _quiet_call(fn, args):
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return fn(*args)


def run_check(
    exercise_id: str,
    student: Callable,
    cases: Sequence[Case],
    reference: Callable,
    mistakes: Sequence[Mistake] = (),
    compare: Callable | None = None,
    raise_on_fail: bool | None = None,
    postprocess: Callable[[Any], Any] | None = None,
    returns: str | None = None,
    forbidden: Sequence[tuple[str, Any]] = (),
) -> CheckResult:
    """Run ``student`` on ``cases``, compare with ``reference``, diagnose, record and report.

    Parameters
    ----------
    exercise_id : str
        A key of :data:`EXERCISES`.
    student : callable
        The student's function; it is called with deep copies of each case's arguments, and the
        copies are compared with the originals afterwards (an input changed in place fails).
    cases : sequence of Case
    reference : callable
        The kit's answer for the same arguments.
    mistakes : sequence of Mistake
        Known wrong answers, tried in order; the first that explains every failing case gives
        the hint. A mistake with ``predict`` must also give the student's answer on every
        passing case.
    compare : callable, optional
        ``compare(got, expected) -> bool``; :func:`close` by default.
    raise_on_fail : bool, optional
        Raise :class:`ExerciseFailed` unless every case passes. By default (None) a check raises
        in a plain script and shows its box without raising in IPython or Jupyter, so that the
        cells after it still run; the grader and tests pass False to get the result.
    postprocess : callable, optional
        Applied to the student's return value before comparing (e.g. ``np.sort``).
    returns : {"array"}, optional
        ``"array"``: the exercise asks for a NumPy array; a list or tuple fails.
    forbidden : sequence of (str, object)
        What the exercise asks not to use, e.g. ``[("np.linalg.inv", np.linalg.inv)]``: a
        function whose code reaches one of them fails.

    Returns
    -------
    CheckResult
    """
    ex = EXERCISES[exercise_id]
    _FORBIDDEN[ex.id] = tuple(forbidden)
    compare = compare or close()
    t0 = time.perf_counter()
    res = CheckResult(ex.id, ex.title, FAILED, "", cases=len(cases), max_points=ex.points)
    name = getattr(student, "__name__", "your function")

    def finish() -> CheckResult:
        res.elapsed_s = time.perf_counter() - t0
        res.points = ex.points if res.passed else 0.0
        _record(res)
        ip = _ipython()
        if ip is not None and raise_on_fail is not True:
            res._ipython_display_()
        # nbgrader's autograder fails a test cell only if it raises: under nbgrader the check
        # raises after showing its box (ExerciseFailed renders as the box, not a traceback).
        raising = raise_on_fail is None and (ip is None or NBGRADER_ENV in os.environ)
        if (raise_on_fail or raising) and not res.passed:
            raise ExerciseFailed(res)
        return res

    if not callable(student):
        res.message = f"expected your function, got {type(student).__name__} {student!r}"
        return finish()
    if _kit_function(student):
        res.message = (
            f"{name} is the kit's own function ({getattr(student, '__module__', 'labkit')}): "
            "write yours with `def`"
        )
        return finish()
    failures, passes = [], []
    for case in cases:
        args = copy.deepcopy(case.args)
        try:
            got = _quiet_call(student, args)
        except NotImplementedError:
            res.status = NOT_ATTEMPTED
            res.message = (
                f"replace `raise NotImplementedError(...)` in {name} with your code, run that "
                "cell, then this one"
            )
            return finish()
        except Exception as exc:  # student code: any error is feedback, not a crash of the check
            res.message = (
                f"your function raised {type(exc).__name__}: {exc} ({_student_frame(exc, student)})"
            )
            res.case = case.label
            return finish()
        if got is None:
            res.message = "your function returned None: did you forget `return`?"
            res.case = case.label
            return finish()
        names = _param_names(student, len(args))
        moved = [n for n, b, a in zip(names, case.args, args) if _changed(b, a)]
        if moved and not any("changed" in p for p in res.problems):
            res.problems.append(
                f"your function changed its input {', '.join(moved)} in place: the caller's "
                f"array is not yours to change; work on a copy, e.g. {moved[0]} = "
                f"np.array({moved[0]}, dtype=float)"
            )
        if returns == "array" and isinstance(got, (list, tuple)):
            if not any("NumPy array" in p for p in res.problems):
                res.problems.append(
                    f"your function returned a {type(got).__name__}: this exercise asks for a "
                    "NumPy array (wrap it in np.array(...))"
                )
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
    used = _forbidden_uses(student, forbidden)
    if used:
        res.problems.append(
            f"your function uses {', '.join(used)}, which this exercise asks you not to use"
        )
    if not failures:
        if res.problems:
            res.message = (
                f"all {len(cases)} cases give the right numbers, but see the problem below"
            )
            return finish()
        res.status = PASSED
        res.message = f"all {len(cases)} cases agree with the kit's reference"
        return finish()
    case, got, expected = failures[0]
    for m in list(mistakes) + _relations(reference):
        # a predicted answer must be the student's on every case: failing ones and passing ones
        checked = failures if m.predict is None else failures + passes
        # all-NaN answers agree with a mistake that also gives NaN there, but only a case matched on
        # finite values shows it is this mistake
        verdicts = []
        for c, g, e in checked:
            verdicts.append(m.explains(g, e, c.args, compare))
            if not verdicts[-1]:
                break
        if all(verdicts) and max(verdicts) == 2:
            res.hint = m.hint
            break
    if res.hint is None:
        res.hint = _sign_flips(failures, passes, compare)
    res.message = f"{len(failures)} of {len(cases)} cases wrong; " + describe_difference(
        got, expected
    )
    res.case = case.label
    res.expected = _fmt(expected)
    res.got = _fmt(got)
    return finish()
