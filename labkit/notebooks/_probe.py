"""The kernel side of ``labkit grade``: call the student's functions on the grader's cases.

The grader does not import this file; its source text is sent to the student's kernel, after
the notebook has run, and executed there by :func:`labkit.notebooks.grade` with four globals:

* ``USER_NS`` -- the notebook's namespace (where the student's functions are);
* ``REQUEST`` -- base64 of a pickled ``{"function": name, "calls": [args, ...], "forbidden":
  [dotted name, ...]}`` (``forbidden``: what the exercise forbids, e.g. ``"numpy.linalg.inv"``);
* ``NONCE`` -- a random string, new for every request, that starts the one line of the answer;
* ``CHECK_DIRS`` -- directories of the kit's check code (``labkit/checks``).

The answer is one string ``NONCE + JSON``, published as display data of type
:data:`ANSWER_MIME`: where the function object comes from (module,
qualname and file of it and of what it wraps), and for each call either the returned value,
encoded as JSON that the grader decodes into plain Python and NumPy data (never unpickled), or
the exception it raised; plus the check code the call ran (a wrapper of a reference) and
which arguments the call changed in place (each call's arguments are deep-copied first and
compared afterwards). Also the function's parameter names, and which of the forbidden names its
code reaches here (the walk of :func:`labkit.checks._core._forbidden_reached`, on the objects
those names are in this kernel). Both use the kit's own feedback code, imported in the kernel.

Nothing here is trusted by the grader beyond what it says against the student: a kernel whose
notebook rewrote this machinery can return anything, which is why the grader compares the
returned values itself, against references that live in the grader's process.
"""

import base64
import copy
import functools
import json
import math
import pickle
import sys
import types

import numpy as np

#: At most this many JSON characters of one returned value are sent back.
MAX_VALUE_CHARS = 2_000_000
#: Nesting depth of lists/dicts that is encoded; deeper values are sent as opaque objects.
MAX_DEPTH = 6


def _number(x):
    x = float(x)
    if math.isfinite(x):
        return x
    return "nan" if math.isnan(x) else ("inf" if x > 0 else "-inf")


def _is_serial_arm(value) -> bool:
    mod = sys.modules.get("labkit.kinematics")
    return mod is not None and isinstance(value, mod.SerialArm)


def _encode(value, depth=0):
    if value is None:
        return {"t": "none"}
    if isinstance(value, (bool, np.bool_)):
        return {"t": "bool", "v": bool(value)}
    if isinstance(value, (int, np.integer)):
        return {"t": "int", "v": int(value)}
    if isinstance(value, (float, np.floating)):
        return {"t": "float", "v": _number(value)}
    if isinstance(value, str):
        return {"t": "str", "v": value[:2000]}
    if isinstance(value, np.ndarray) and value.dtype.kind in "biuf" and depth <= MAX_DEPTH:
        flat = value.astype(np.float64).ravel().tolist() if value.dtype.kind == "f" else None
        data = [_number(x) for x in flat] if flat is not None else value.ravel().tolist()
        return {"t": "array", "dtype": value.dtype.str, "shape": list(value.shape), "v": data}
    if _is_serial_arm(value) and depth < MAX_DEPTH:
        # an arm is sent as its table (SerialArm.to_dict), rebuilt by the grader from the data
        try:
            return {"t": "serial_arm", "v": _encode(value.to_dict(), depth + 1)}
        except Exception:  # a broken arm: opaque, below
            pass
    if isinstance(value, (list, tuple)) and depth < MAX_DEPTH:
        kind = "list" if isinstance(value, list) else "tuple"
        return {"t": kind, "v": [_encode(x, depth + 1) for x in value]}
    if isinstance(value, dict) and depth < MAX_DEPTH:
        return {
            "t": "dict",
            "v": [[_encode(k, depth + 1), _encode(v, depth + 1)] for k, v in value.items()],
        }
    try:
        text = repr(value)[:300]
    except Exception:
        text = "<unprintable>"
    return {"t": "object", "type": type(value).__name__, "repr": text}


def _origins(fn):
    """Module, qualname and file of ``fn`` and of everything it wraps."""
    seen, out = set(), []
    todo = [fn]
    while todo and len(out) < 20:
        f = todo.pop()
        if id(f) in seen:
            continue
        seen.add(id(f))
        code = getattr(f, "__code__", None)
        out.append(
            {
                "module": str(getattr(f, "__module__", None)),
                "qualname": str(getattr(f, "__qualname__", type(f).__qualname__)),
                "file": code.co_filename if isinstance(code, types.CodeType) else None,
            }
        )
        if isinstance(f, functools.partial):
            todo.append(f.func)
        for attr in ("__func__", "__wrapped__"):
            inner = getattr(f, attr, None)
            if inner is not None:
                todo.append(inner)
        if not isinstance(f, (types.FunctionType, types.BuiltinFunctionType, types.MethodType)):
            call = getattr(type(f), "__call__", None)
            if isinstance(call, types.FunctionType):
                todo.append(call)
    return out


def _arg_codes(args):
    """Code objects of the callables among ``args`` (the kit's own test functions, such as the
    ``f`` of a finite-difference exercise, may run check code on the student's behalf)."""
    return {a.__code__ for a in args if isinstance(getattr(a, "__code__", None), types.CodeType)}


def _behaviour():
    """The kit's own tests of how a function behaves (in-place changes, forbidden calls), or
    ``(None, None)`` where ``labkit.checks`` cannot be imported."""
    try:
        from labkit.checks._core import _changed, _forbidden_reached
    except Exception:
        return None, None
    return _changed, _forbidden_reached


def _mutated(before, args, changed) -> list:
    """Indices of the arguments the call changed in place."""
    if before is None or changed is None:
        return []
    try:
        return [i for i, (b, a) in enumerate(zip(before, args)) if changed(b, a)]
    except Exception:
        return []


def _call(fn, args, check_dirs, changed=None):
    try:
        before = copy.deepcopy(args)
    except Exception:  # an argument that cannot be copied is not checked for changes
        before = None
    allowed = _arg_codes(args)
    depth = [0]
    ran = {}  # check code the call ran, in order

    def profile(frame, event, arg):
        code = frame.f_code
        if event == "call":
            if code in allowed:
                depth[0] += 1
            elif depth[0] == 0 and code.co_filename.startswith(check_dirs):
                ran.setdefault(f"{code.co_filename}:{code.co_name}", None)
        elif event == "return" and code in allowed:
            depth[0] -= 1

    old = sys.getprofile()
    sys.setprofile(profile)
    try:
        with np.errstate(all="ignore"):
            value = fn(*args)
    except KeyboardInterrupt:  # the grader's time limit: no answer for this function
        sys.setprofile(old)
        raise
    except BaseException as exc:  # student code: any error is an answer, even SystemExit
        sys.setprofile(old)
        return {"raised": type(exc).__name__, "message": str(exc)[:500], "check_code": list(ran)}
    sys.setprofile(old)
    encoded = _encode(value)
    if len(json.dumps(encoded)) > MAX_VALUE_CHARS:
        encoded = {"t": "object", "type": type(value).__name__, "repr": "<too large to send>"}
    return {"value": encoded, "check_code": list(ran), "mutated": _mutated(before, args, changed)}


def _resolve(dotted: str):
    """The object a dotted name (``"numpy.linalg.inv"``) is in this kernel, looked up in the
    modules already imported (one not imported is not used), or None."""
    parts = str(dotted).split(".")
    for i in range(len(parts) - 1, 0, -1):
        obj = sys.modules.get(".".join(parts[:i]))
        if obj is None:
            continue
        try:
            for part in parts[i:]:
                obj = getattr(obj, part)
        except Exception:
            continue
        return obj
    return None


def _forbidden_used(fn, names, reached) -> list:
    """Which of the dotted ``names`` the code of ``fn`` reaches."""
    if not names or reached is None:
        return []
    targets = [(n, obj) for n in names if (obj := _resolve(n)) is not None]
    try:
        return list(reached(fn, targets)) if targets else []
    except Exception:
        return []


def _params(fn) -> list:
    code = getattr(fn, "__code__", None)
    if not isinstance(code, types.CodeType):
        return []
    return [str(n)[:60] for n in code.co_varnames[: code.co_argcount]][:32]


def _answer(user_ns, request, check_dirs):
    req = pickle.loads(base64.b64decode(request))
    name = req["function"]
    if name not in user_ns:
        return {"function": name, "missing": True}
    fn = user_ns[name]
    if not callable(fn):
        return {"function": name, "not_callable": type(fn).__name__}
    changed, reached = _behaviour()
    return {
        "function": name,
        "origins": _origins(fn),
        "params": _params(fn),
        "results": [_call(fn, args, check_dirs, changed) for args in req["calls"]],
        "forbidden_used": _forbidden_used(fn, req.get("forbidden"), reached),
    }


#: MIME type of the answer, sent as display data (not stdout, which a notebook may redirect).
ANSWER_MIME = "application/x-labkit-grade+json"

if "NONCE" in globals():  # run by the grader in the kernel (tests import the functions)
    _text = NONCE + json.dumps(_answer(USER_NS, REQUEST, tuple(CHECK_DIRS)))  # noqa: F821
    try:
        from IPython import get_ipython

        get_ipython().display_pub.publish({ANSWER_MIME: _text}, {})
    except Exception:  # not an IPython kernel: stdout
        print(_text)
