"""The fuzz harness: hostile inputs for every public function, and the counts of what happened.

Each test in this folder describes one public function by a valid call (arguments that work)
and lets hypothesis (seeded: ``derandomize=True``, so every run draws the same inputs) replace
some of the arguments by hostile ones: NaN, infinities, 1e308, wrong shapes and dtypes, empty
arrays, negative or huge counts, lists, strings, None. Every call must either return a normal
result (every float in it finite) or raise a :class:`labkit.errors.LabkitError`; any other
exception (a traceback a student would see) or a call running past :data:`HANG_S` fails.

The session ends (``conftest.py``) with one line, e.g. ``fuzz: 5230 inputs, 2140 typed
errors, 0 tracebacks, 0 hangs, 0 non-finite results``, which ``python
benchmarks/fuzz_counts.py`` prints too.
"""

from __future__ import annotations

import dataclasses
import os
import signal
from collections import Counter
from contextlib import contextmanager

import numpy as np
from hypothesis import HealthCheck, Phase, settings
from hypothesis import strategies as st

from labkit.errors import LabkitError

#: A call running longer than this (s) is a hang (the kit's long loops yield within ~0.1 s).
HANG_S = 10.0
#: Examples per function: enough to try each kind of hostile value on each argument.
EXAMPLES = 40
#: Where the counts go when ``LABKIT_FUZZ_COUNTS`` names a file (benchmarks/fuzz_counts.py).
COUNTS_ENV = "LABKIT_FUZZ_COUNTS"

#: ``LABKIT_FUZZ_SURVEY=1`` records every failure (without shrinking) instead of stopping at
#: the first: for hunting, not for CI.
SURVEY = os.environ.get("LABKIT_FUZZ_SURVEY") == "1"

COUNTS: Counter = Counter()
FAILURES: dict = {}

FUZZ_SETTINGS = settings(
    max_examples=EXAMPLES,
    derandomize=True,
    deadline=None,
    database=None,
    suppress_health_check=list(HealthCheck),
    phases=[Phase.explicit, Phase.generate] if SURVEY else list(Phase),
)


def _fail(what: str, message: str, exc=None):
    if SURVEY:
        FAILURES.setdefault(
            what.split("(")[0] + ": " + message.split(":")[0], what + " -> " + message
        )
        return
    raise AssertionError(what + " " + message) from exc


class Hang(BaseException):
    """Raised by the alarm inside a call that runs past HANG_S (not an Exception: nothing in
    the kit may catch it)."""


@contextmanager
def _deadline(seconds: float):
    def on_alarm(signum, frame):
        raise Hang()

    old = signal.signal(signal.SIGALRM, on_alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def _non_finite(x, path="result", depth=0):
    """Path of the first non-finite float in ``x`` (arrays, numbers, containers, dataclasses)."""
    if depth > 4:
        return None
    if isinstance(x, np.ndarray):
        if x.dtype.kind in "fc" and not np.isfinite(x).all():
            return path
        if x.dtype == object:
            for i, v in enumerate(x.ravel()[:50]):
                p = _non_finite(v, f"{path}[{i}]", depth + 1)
                if p:
                    return p
        return None
    if isinstance(x, (float, np.floating, complex, np.complexfloating)):
        return None if np.isfinite(x) else path
    if isinstance(x, dict):
        for k, v in list(x.items())[:100]:
            p = _non_finite(v, f"{path}[{k!r}]", depth + 1)
            if p:
                return p
        return None
    if isinstance(x, (list, tuple)):
        for i, v in enumerate(x[:100]):
            p = _non_finite(v, f"{path}[{i}]", depth + 1)
            if p:
                return p
        return None
    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        for f in dataclasses.fields(x):
            p = _non_finite(getattr(x, f.name), f"{path}.{f.name}", depth + 1)
            if p:
                return p
    return None


def _short(x) -> str:
    if isinstance(x, np.ndarray):
        flat = x.ravel()
        return f"array(shape={x.shape}, dtype={x.dtype}, first={flat[:3].tolist()})"
    r = repr(x)
    return r if len(r) < 80 else r[:77] + "..."


def fuzz_call(fn, *args, check=None, **kwargs):
    """Call ``fn``: a normal, finite result (also passed to ``check``) or a LabkitError.

    Returns the result, or None after a typed error."""
    COUNTS["inputs"] += 1
    what = (
        f"{getattr(fn, '__qualname__', fn)}("
        + ", ".join([_short(a) for a in args] + [f"{k}={_short(v)}" for k, v in kwargs.items()])
        + ")"
    )
    try:
        with _deadline(HANG_S):
            out = fn(*args, **kwargs)
    except LabkitError as exc:
        COUNTS["typed errors"] += 1
        assert str(exc).strip(), f"{what} raised {type(exc).__name__} without a message"
        return None
    except Hang:
        COUNTS["hangs"] += 1
        return _fail(what, f"ran longer than {HANG_S} s")
    except Exception as exc:
        COUNTS["tracebacks"] += 1
        return _fail(
            what, f"raised {type(exc).__name__}: {exc} (expected a labkit.errors type)", exc
        )
    bad = _non_finite(out)
    if bad:
        COUNTS["non-finite results"] += 1
        return _fail(what, f"returned a non-finite value at {bad}")
    if check is not None:
        try:
            check(out)
        except AssertionError as exc:
            COUNTS["wrong shapes"] += 1
            return _fail(what, f"returned a wrongly shaped result: {exc}")
    COUNTS["normal results"] += 1
    return out


# -- hostile values ---------------------------------------------------------------------------
NAN, INF = float("nan"), float("inf")
#: Numbers that break careless arithmetic.
HOSTILE_NUMBERS = (NAN, INF, -INF, 1e308, -1e308, 1e-308, 5e-324, 0.0, -0.0, -1.0, 1e155)
#: Things that are not numbers at all.
NOT_NUMBERS = (None, "1", "x", b"", [], [[]], {}, (), 1 + 2j, object(), True, False, ..., print)
#: Counts: negative, huge, fractional, non-integer.
HOSTILE_COUNTS = (-1, 0, 1, 10**12, 2**63, -(2**63), 2.5, NAN, INF, True, None, "3")


def hostile_scalar():
    return st.sampled_from(HOSTILE_NUMBERS + NOT_NUMBERS + HOSTILE_COUNTS)


def hostile_array(valid):
    """Arrays that break a function expecting something like ``valid`` (an array or list)."""
    x = np.asarray(valid)
    shape = x.shape
    cands = [
        st.sampled_from(HOSTILE_NUMBERS + NOT_NUMBERS),
        st.just(np.array([])),
        st.just(np.zeros((0,) + shape)),
        st.just(x.astype(complex) if x.dtype.kind in "fiub" else x),
        st.just(x.astype(str)),
        st.just(x.astype(object)),
        st.just(x.astype(bool)),
        st.just(np.full(shape, 1e308)),
        st.just(np.full(shape, -1e308)),
        st.just(np.full(shape, 1e-308)),
        st.just(np.zeros(shape)),
        st.just(x.tolist()),
        st.just(x[None]),
        st.just(np.stack([x, x])),
        st.just(x.reshape(-1)),
        st.just(x[..., None]),
    ]
    if x.ndim:
        cands += [
            st.just(x[..., :-1]),
            st.just(np.concatenate([x, x[..., :1]], axis=-1)),
            st.just(np.swapaxes(x, 0, -1)),
            st.just(x[0]),
        ]
    if x.size and x.dtype.kind in "fiu":
        for v in HOSTILE_NUMBERS[:7] + (1e155,):
            y = x.astype(np.float64).copy()
            y.flat[0] = v
            cands.append(st.just(y))
            z = y.copy()
            z.flat[-1] = v
            cands.append(st.just(z))
        cands.append(st.just(x.astype(np.float64) * 1e300))
        cands.append(st.just(x.astype(np.float64) * 1e-300))
        cands.append(st.just(-x))
    return st.one_of(*cands)


def hostile_for(valid):
    """A hostile replacement for one valid argument, chosen by what the valid one is."""
    if isinstance(valid, (bool, np.bool_)):
        return st.sampled_from((None, "yes", 2, NAN, [True], np.array([True, False])))
    if isinstance(valid, str):
        return st.sampled_from(("", "nonsense", valid.upper(), " " + valid, None, 3, [valid]))
    if isinstance(valid, (int, np.integer)):
        return st.sampled_from(HOSTILE_COUNTS + HOSTILE_NUMBERS + NOT_NUMBERS)
    if isinstance(valid, (float, np.floating)):
        return hostile_scalar()
    if isinstance(valid, (np.ndarray, list, tuple)) and _numeric(valid):
        return hostile_array(valid)
    return st.sampled_from(NOT_NUMBERS + (np.zeros(3), np.eye(4)))


def _numeric(v) -> bool:
    try:
        return np.asarray(v).dtype.kind in "biuf"
    except Exception:
        return False


def arguments(data, args: tuple, kwargs: dict, fixed=()):
    """``args`` and ``kwargs`` with a drawn subset replaced by hostile values (at least one,
    unless the draw keeps them all); names in ``fixed`` (positions or keywords) are kept."""
    slots = [i for i in range(len(args)) if i not in fixed] + [k for k in kwargs if k not in fixed]
    if not slots:
        return args, kwargs
    chosen = data.draw(
        st.lists(st.sampled_from(slots), min_size=0, max_size=min(3, len(slots)), unique=True),
        label="hostile slots",
    )
    args, kwargs = list(args), dict(kwargs)
    for s in chosen:
        if isinstance(s, int):
            args[s] = data.draw(hostile_for(args[s]), label=f"arg {s}")
        else:
            kwargs[s] = data.draw(hostile_for(kwargs[s]), label=s)
    return tuple(args), kwargs


_WARM: set = set()


def fuzz(data, fn, args=(), kwargs=None, fixed=(), check=None):
    """One hypothesis example: ``fn`` called with some of its valid arguments made hostile.

    The valid call runs once first, uncounted and without a deadline, so that compiling a
    numba kernel or building a sympy cache is not taken for a hang."""
    key = (getattr(fn, "__qualname__", repr(fn)), id(getattr(fn, "__self__", None)))
    if key not in _WARM:
        _WARM.add(key)
        fn(*args, **dict(kwargs or {}))
    a, k = arguments(data, tuple(args), dict(kwargs or {}), fixed)
    return fuzz_call(fn, *a, check=check, **k)


# -- the summary ------------------------------------------------------------------------------
def summary_line() -> str:
    c = COUNTS
    return (
        f"fuzz: {c['inputs']} inputs, {c['typed errors']} typed errors, "
        f"{c['tracebacks']} tracebacks, {c['hangs']} hangs, "
        f"{c['non-finite results']} non-finite results"
    )
