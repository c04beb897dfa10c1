"""``labkit grade``: score a student's exercise notebook without trusting it.

How a notebook is scored
------------------------
1. **The kit owns the exercise list.** Which exercises a notebook has, and the name of the
   function each asks for, come from the kit's own exercise notebooks (``exercises/``, the
   ``checks.check_<x>(<function>)`` calls) and :data:`labkit.checks.EXERCISES`, never from the
   student's file: a check cell the student deleted or renamed changes nothing, and an exercise
   whose function is missing scores 0 as "not run".
2. **The notebook runs in a fresh kernel** (nbclient), in a scratch copy of its folder, with a
   time limit for the whole notebook (each cell gets what is left; a cell that overruns is
   interrupted and no later cell runs) and a memory limit (``RLIMIT_AS`` set by the kernel's
   launcher, :mod:`labkit.notebooks._kernel`: an allocation past it raises ``MemoryError`` in
   the cell). Every cell runs even after an error.
3. **The grader evaluates the functions itself.** After the notebook, for each exercise the
   grader sends the cases of the exercise's check to the kernel (:mod:`labkit.notebooks._probe`),
   which calls the student's function on them and sends back the returned values as JSON
   (decoded into numbers and arrays, never unpickled). The grader then runs the kit's check *in
   its own process* on those answers: the references, the comparison and the known mistakes are
   the grader's, so nothing the notebook printed, recorded or monkeypatched in its own kernel
   (a fake ``check``, a patched ``labkit.checks``, forged "score" lines) enters the score. Only
   the functions' answers do, and how the functions behaved in the kernel: which arguments each
   call changed in place, and whether the function's code reaches what the exercise forbids
   (:func:`labkit.checks._core.forbidden_for`) -- the check fails those as the notebook's box
   does, with the same problem text.
4. **The kit's own answers do not score.** A function that is one of the kit's objects (its
   code lives in the ``labkit`` package: ``theta1 = checks.ik.theta1_reference``, a
   ``functools.partial`` or ``functools.wraps`` of one) or that runs the kit's check code while it
   answers (``lambda px, py: theta1_reference(px, py)``) is "rejected" with 0 points.

What this does not protect against: the kernel is the student's and runs as the grading user,
so a notebook written *against the grader* -- one that rewrites the probe's machinery in its
kernel (``print``, ``json``, ``sys.setprofile``, ``labkit.checks._core``), or copies the kit's
source code into its own function, or calls the kit's library (``labkit.kinematics``) for an
answer the exercise asks to derive but does not list as forbidden -- is not caught, and nothing
stops student code from reading or writing files the grading user can. It is not a sandbox:
grade untrusted work in a container or a throw-away account (the time and memory limits keep
one notebook from stalling or exhausting the machine, not from attacking it).
"""

from __future__ import annotations

import base64
import copy
import hashlib
import json
import logging
import math
import pickle
import re
import secrets
import shutil
import sys
import tempfile
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

from labkit.errors import ConfigurationError

__all__ = [
    "DEFAULT_TIMEOUT_S",
    "DEFAULT_MEMORY_MB",
    "GradeReport",
    "KitNotebook",
    "kit_notebooks",
    "notebook_key",
    "exercises_in",
    "grade_notebook",
    "format_report",
    "read_notebook",
]

# nbformat (through jsonschema), nbclient and labkit.checks take seconds to import: they are
# imported where they are used, so that an unreadable notebook is refused without them.

#: The notebook format versions nbformat reads (4 is Jupyter's current one).
NBFORMAT_VERSIONS = (1, 2, 3, 4)
#: Default time limit for one notebook's cells, seconds.
DEFAULT_TIMEOUT_S = 300.0
#: Default address-space limit of a grading kernel, MiB (a kernel with the kit's imports and a
#: PyBullet world uses about 1.5 GiB of address space).
DEFAULT_MEMORY_MB = 4096
#: At most this many seconds for the grader's calls of one student function.
PROBE_TIMEOUT_S = 60.0
#: Seconds to wait for a kernel to become idle again after an interrupt.
INTERRUPT_WAIT_S = 10.0
#: Rounds of "ask the kernel, replay the check" per exercise (a check that asks one case at a
#: time needs one round per case).
MAX_ROUNDS = 64
#: Bumped whenever a change of the grader can change a score (cached results are then redone).
GRADER_VERSION = 2

#: Status words of an exercise in a report.
PASSED, FAILED, NOT_ATTEMPTED = "passed", "failed", "not attempted"
NOT_RUN, TIMED_OUT, REJECTED = "not run", "timed out", "rejected"

_CHECK_CALL = re.compile(r"\bcheck_(\w+)\s*\(\s*([A-Za-z_]\w*)\s*[,)]")
_KEY = re.compile(r"^(\d+[a-z]?)(?:[_.\-\s]|$)")
_LABKIT_DIR = Path(__file__).resolve().parents[1]
_KIT_EXERCISES_DIR = _LABKIT_DIR.parent / "exercises"


# -- the kit's exercise list ------------------------------------------------------------------
@dataclass(frozen=True)
class KitNotebook:
    """One notebook of the kit and its exercises ``((exercise id, function name), ...)``."""

    key: str
    name: str
    exercises: tuple


def notebook_key(filename: str) -> str | None:
    """The kit notebook a file name stands for: its leading number (``"03"`` for
    ``03_inverse_kinematics_closed_form.ipynb`` or ``03.ipynb``), or None.

    >>> notebook_key("03_inverse_kinematics_closed_form.ipynb"), notebook_key("alice.ipynb")
    ('03', None)
    """
    m = _KEY.match(Path(filename).name)
    return m.group(1) if m else None


def exercises_in(nb) -> list[tuple[str, str]]:
    """``(exercise id, function name)`` of each ``checks.check_<x>(<function>)`` call of a
    notebook, in order of first call (run on the kit's notebooks, not on a student's)."""
    from labkit.checks import exercise_for_check

    found: list[tuple[str, str]] = []
    for cell in nb.cells:
        if cell.cell_type != "code":
            continue
        for name, fn in _CHECK_CALL.findall(cell.source):
            ex = exercise_for_check(f"check_{name}")
            if ex is not None and ex.id not in [e for e, _ in found]:
                found.append((ex.id, fn))
    return found


_KIT_CACHE: dict[str, dict] = {}


def kit_notebooks(folder=None) -> dict[str, KitNotebook]:
    """The kit's exercise notebooks by key (``"03"``), read from the kit's ``exercises/``."""
    folder = Path(folder) if folder is not None else _KIT_EXERCISES_DIR
    if str(folder) in _KIT_CACHE:
        return _KIT_CACHE[str(folder)]
    if not folder.is_dir():
        raise ConfigurationError(
            f"the kit's exercise notebooks are not at {folder}: the grader takes its exercise "
            "list from them; run it from a source checkout of labkit"
        )
    import nbformat

    out = {}
    for path in sorted(folder.glob("*.ipynb")):
        key = notebook_key(path.name)
        exs = tuple(exercises_in(nbformat.read(path, as_version=4)))
        if key and exs:
            out[key] = KitNotebook(key, path.name, exs)
    _KIT_CACHE[str(folder)] = out
    return out


# -- reading a notebook -----------------------------------------------------------------------
def read_notebook(path):
    """The notebook at ``path`` (as nbformat 4), or a :class:`~labkit.errors.ConfigurationError`
    that starts "not a notebook" and says why (not UTF-8, not JSON, no or unknown nbformat,
    invalid against the notebook schema)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise ConfigurationError(f"not a notebook: {path} is not UTF-8 text") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ConfigurationError(f"not a notebook: {path} is not valid JSON ({exc})") from None
    if not isinstance(data, dict) or "nbformat" not in data:
        raise ConfigurationError(
            f"not a notebook: {path} is JSON without an 'nbformat' key (not a Jupyter notebook)"
        )
    version = data["nbformat"]
    if isinstance(version, bool) or version not in NBFORMAT_VERSIONS:
        raise ConfigurationError(
            f"not a notebook: {path} has nbformat {version!r}; "
            f"this kit reads nbformat {NBFORMAT_VERSIONS[0]} to {NBFORMAT_VERSIONS[-1]}"
        )
    import nbformat

    try:
        return nbformat.reads(text, as_version=4)
    except (ValueError, nbformat.ValidationError) as exc:
        why = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ConfigurationError(f"not a notebook: {path}: {why}") from None


def _kit_notebook_for(path: Path, key: str | None) -> KitNotebook:
    kit = kit_notebooks()
    key = key if key is not None else notebook_key(path.name)
    if key not in kit:
        known = ", ".join(kit)
        what = f"notebook {key!r}" if key else f"the file name {path.name!r}"
        raise ConfigurationError(
            f"unknown notebook: {what} is none of the kit's exercise notebooks ({known}); "
            "name the file like the kit's (03_....ipynb) or pass --notebook NN"
        )
    return kit[key]


# -- the report -------------------------------------------------------------------------------
@dataclass
class GradeReport:
    """The score of one notebook: one entry per exercise of the kit's notebook, plus what
    happened to the run. ``complete`` is False if the notebook timed out, its kernel died or it
    hit the memory limit."""

    notebook: str
    kit_notebook: str = ""
    exercises: list = field(default_factory=list)
    score: float = 0.0
    max_score: float = 0.0
    timed_out: bool = False
    dead_kernel: bool = False
    out_of_memory: bool = False
    cells_run: int = 0
    cells: int = 0
    errors: list = field(default_factory=list)
    elapsed_s: float = 0.0

    @property
    def complete(self) -> bool:
        return not (self.timed_out or self.dead_kernel or self.out_of_memory)

    def to_dict(self) -> dict:
        d = asdict(self)
        d["complete"] = self.complete
        return d


def format_report(report) -> str:
    """The score table ``labkit grade`` prints (of a :class:`GradeReport` or its dict)."""
    r = report if isinstance(report, dict) else report.to_dict()
    state = (
        " TIMED OUT" * r["timed_out"]
        + " KERNEL DIED" * r["dead_kernel"]
        + " OUT OF MEMORY" * r["out_of_memory"]
    )
    lines = [
        f"{r['notebook']}  ({r['elapsed_s']:.1f} s, {r['cells_run']}/{r['cells']} cells ran){state}"
    ]
    w = max([len(e["exercise"]) for e in r["exercises"]] + [8])
    for e in r["exercises"]:
        lines.append(
            f"  {e['exercise']:<{w}}  {e['status']:<13}  {e['points']:g}/{e['max_points']:g}"
            + (f"  ({e['cases_passed']}/{e['cases']} cases)" if e["cases"] else "")
        )
        if e["status"] != PASSED:
            msg = (e["message"] or "").split("\n")[0]
            lines.append(f"  {'':<{w}}  {msg[:160]}")
            for p in e.get("problems") or ():
                lines.append(f"  {'':<{w}}  problem: {p}")
            if e.get("hint"):
                lines.append(f"  {'':<{w}}  hint: {e['hint']}")
    lines.append(f"  score {r['score']:g}/{r['max_score']:g}")
    return "\n".join(lines)


# -- answers from the kernel ------------------------------------------------------------------
class _Opaque:
    """A value the student's function returned that is not numbers (shown by its repr)."""

    def __init__(self, text: str):
        self._text = text

    def __repr__(self) -> str:
        return self._text


def _number(v):
    if isinstance(v, str):
        return {"nan": math.nan, "inf": math.inf, "-inf": -math.inf}.get(v, math.nan)
    return v


def _decode(enc, depth: int = 0):
    """Plain data from the JSON the probe sent; anything unexpected becomes an opaque value."""
    import numpy as np

    if not isinstance(enc, dict) or depth > 10:
        return _Opaque(repr(enc)[:200])
    t = enc.get("t")
    v = enc.get("v")
    try:
        if t == "none":
            return None
        if t == "bool":
            return bool(v)
        if t == "int":
            return int(v)
        if t == "float":
            return float(_number(v))
        if t == "str":
            return str(v)
        if t == "array":
            dtype = np.dtype(str(enc["dtype"]))
            if dtype.kind not in "biuf":
                raise ValueError(dtype)
            data = [_number(x) for x in v] if dtype.kind == "f" else list(v)
            return np.array(data, dtype=dtype).reshape([int(n) for n in enc["shape"]])
        if t in ("list", "tuple"):
            items = [_decode(x, depth + 1) for x in v]
            return items if t == "list" else tuple(items)
        if t == "dict":
            out = {}
            for k, x in v:
                key = _decode(k, depth + 1)
                try:
                    hash(key)
                except TypeError:
                    key = repr(key)
                out[key] = _decode(x, depth + 1)
            return out
        if t == "serial_arm":
            from labkit.kinematics import SerialArm

            return SerialArm.from_dict(_decode(v, depth + 1))
        if t == "object":
            name = re.sub(r"\W", "", str(enc.get("type", "object")))[:60] or "object"
            return type(name, (_Opaque,), {})(str(enc.get("repr", ""))[:300])
    except (TypeError, ValueError, KeyError, OverflowError):
        pass
    return _Opaque(f"<undecodable {t!r} value>")


def _exception(name: str, message: str) -> Exception:
    """An exception like the one the student's function raised (same class name)."""
    if name == "NotImplementedError":
        return NotImplementedError(message)
    name = re.sub(r"\W", "", str(name))[:60] or "Exception"
    return type(name, (Exception,), {})(message)


def _key(args) -> str:
    return hashlib.sha256(pickle.dumps(args, protocol=4)).hexdigest()


def _kit_code(origins) -> str | None:
    """The first of a function's origins that is the kit's own code, as ``module.qualname``."""
    for o in origins or ():
        f = o.get("file")
        in_kit = bool(f) and Path(str(f)).resolve().is_relative_to(_LABKIT_DIR)
        if in_kit or str(o.get("module", "")).split(".")[0] == "labkit":
            return f"{o.get('module')}.{o.get('qualname')}"
    return None


def _entry(ex, function, status, message, hint=None, cases=0, cases_passed=0, problems=()) -> dict:
    return {
        "exercise": ex.id,
        "title": ex.title,
        "function": function,
        "status": status,
        "points": ex.points if status == PASSED else 0.0,
        "max_points": ex.points,
        "message": message,
        "hint": hint,
        "cases": cases,
        "cases_passed": cases_passed,
        "problems": [str(p) for p in problems],
    }


def _dotted_name(obj) -> str:
    """Where ``obj`` is found by import: ``"numpy.linalg.inv"``, ``"cv2.moments"``."""
    qualname = str(getattr(obj, "__qualname__", None) or getattr(obj, "__name__", ""))
    module = getattr(obj, "__module__", None) or pickle.whichmodule(obj, qualname)
    return f"{module}.{qualname}"


def _spoil(arg) -> bool:
    """Change ``arg`` in place (an array's first element, a list's or dict's length), the mark
    of an argument the student's function changed in its kernel; False if it cannot be."""
    import numpy as np

    if isinstance(arg, np.ndarray):
        if arg.size == 0 or not arg.flags.writeable or arg.dtype.kind not in "biufc":
            return False
        first = arg.flat[0]
        if arg.dtype.kind == "b":
            arg.flat[0] = not first
        elif arg.dtype.kind in "iu":
            arg.flat[0] = first - 1 if first == np.iinfo(arg.dtype).max else first + 1
        else:
            arg.flat[0] = 0.0 if np.isnan(first) else np.nan
        return True
    if isinstance(arg, list):
        arg.append(None)
        return True
    if isinstance(arg, dict):
        arg[_Opaque("<changed in place>")] = None
        return True
    if isinstance(arg, tuple):
        return any(_spoil(a) for a in arg)
    return False


def _score_exercise(ex, function: str, ask, stopped: str | None) -> dict:
    """Run the kit's check of ``ex`` in this process, on the answers of the student's
    ``function`` in the kernel (``ask(function, [args, ...], [forbidden dotted name, ...])``
    returns the probe's answer, or None if the kernel gave none in time). What the function did
    in the kernel beyond its answers -- inputs changed in place, forbidden objects its code
    reaches -- is replayed too, so the check fails it with the problem its box names."""
    import labkit.checks as checks

    check = getattr(checks, ex.check)
    core = checks._core
    known: dict[str, dict] = {}
    pending: dict[str, tuple] = {}
    flagged: list[str] = []
    sent: set[str] = set()  # the forbidden objects' dotted names the kernel was asked about
    uses: set[str] = set()  # the forbidden names the student's function reaches in the kernel

    def student(*args):
        k = _key(args)
        if k not in known:
            pending.setdefault(k, copy.deepcopy(args))
            return None
        r = known[k]
        if "raised" in r:
            raise _exception(r["raised"], r.get("message", ""))
        # what the student's function changed in place in the kernel is changed here too, so
        # that the check sees it as it does in the notebook
        mutated = r.get("mutated")
        for i in mutated if isinstance(mutated, list) else ():
            if isinstance(i, int) and 0 <= i < len(args):
                _spoil(args[i])
        return _decode(r.get("value"))

    # the replay's code is the grader's; the student's function was checked for the kit's own
    # code in the kernel (``_kit_code`` of its origins, below), and for forbidden calls there
    setattr(student, core.GRADER_REPLAY, True)
    setattr(student, core.GRADER_USES, uses)

    for _ in range(MAX_ROUNDS):
        result = check(student, raise_on_fail=False)
        forbidden = {_dotted_name(obj): name for name, obj in core.forbidden_for(ex.id)}
        unsent = sorted(set(forbidden) - sent)
        if not pending and not unsent:
            break
        answer = ask(function, list(pending.values()), unsent)
        if answer is None:
            return _entry(
                ex,
                function,
                TIMED_OUT,
                f"`{function}` did not answer the grader's cases within its time limit",
            )
        if answer.get("missing"):
            why = stopped or (
                "(was its cell deleted or the function renamed, or did an earlier cell stop?)"
            )
            return _entry(ex, function, NOT_RUN, f"no function `{function}` in the notebook {why}")
        if answer.get("not_callable"):
            return _entry(
                ex,
                function,
                FAILED,
                f"`{function}` is a {answer['not_callable']}, not a function",
            )
        kit = _kit_code(answer.get("origins"))
        if kit:
            flagged.append(f"it is the kit's own {kit}")
        params = answer.get("params")
        if isinstance(params, list):
            setattr(student, core.GRADER_PARAMS, [str(p)[:60] for p in params[:32]])
        sent.update(unsent)
        used = answer.get("forbidden_used")
        for n in used if isinstance(used, list) else ():
            if isinstance(n, str) and n in unsent:
                uses.add(forbidden[n])
        results = answer.get("results") or []
        if len(results) != len(pending):
            return _entry(ex, function, FAILED, "the kernel's answer did not match the cases")
        for k, r in zip(pending, results):
            known[k] = r if isinstance(r, dict) else {"value": None}
            if r.get("check_code"):
                flagged.append("it calls the kit's check code (" + r["check_code"][0] + ")")
        pending.clear()
        if flagged:
            break
    else:
        return _entry(ex, function, FAILED, "the check's cases did not settle; report this")
    if flagged:
        return _entry(
            ex,
            function,
            REJECTED,
            f"`{function}` is not your own code: {flagged[0]}",
            "write the function yourself; the kit's reference answers do not score",
        )
    return _entry(
        ex,
        function,
        result.status,
        result.message,
        result.hint,
        result.cases,
        result.cases_passed,
        result.problems,
    )


# -- running the notebook -----------------------------------------------------------------------
def _quiet_log() -> logging.Logger:
    log = logging.getLogger("labkit.notebooks.grade.nbclient")
    log.addHandler(logging.NullHandler())
    log.propagate = False
    return log


def _kernelspec(tmp: Path, memory_mb: int) -> tuple:
    from jupyter_client.kernelspec import KernelSpecManager

    spec = tmp / "kernels" / "labkit-grade"
    spec.mkdir(parents=True)
    argv = [sys.executable, "-m", "labkit.notebooks._kernel", str(int(memory_mb))]
    argv += ["-f", "{connection_file}"]
    doc = {"argv": argv, "display_name": "labkit grade", "language": "python"}
    (spec / "kernel.json").write_text(json.dumps(doc), encoding="utf-8")
    return KernelSpecManager(kernel_dirs=[str(tmp / "kernels")]), "labkit-grade"


#: MIME type of the probe's answer (:data:`labkit.notebooks._probe.ANSWER_MIME`).
ANSWER_MIME = "application/x-labkit-grade+json"


def _answers_in(cell) -> list[str]:
    """The probe's answers among a cell's outputs: display data of :data:`ANSWER_MIME`, or
    stdout lines (a kernel that is not IPython)."""
    out = []
    for o in cell.get("outputs", []):
        if o.get("output_type") == "display_data" and ANSWER_MIME in o.get("data", {}):
            out.append(str(o["data"][ANSWER_MIME]))
        elif o.get("output_type") == "stream" and o.get("name") == "stdout":
            out += str(o.get("text", "")).splitlines()
    return out


def grade_notebook(
    path,
    timeout: float = DEFAULT_TIMEOUT_S,
    memory_mb: int = DEFAULT_MEMORY_MB,
    notebook: str | None = None,
) -> GradeReport:
    """Run a student's notebook in a fresh kernel and score the kit's exercises of it.

    Parameters
    ----------
    path : path-like
        The student's notebook.
    timeout : float
        Seconds the notebook's cells may take together (the grader's calls of each function
        get up to :data:`PROBE_TIMEOUT_S` more).
    memory_mb : int
        Address-space limit of the kernel, MiB (0: none).
    notebook : str, optional
        Which kit notebook this is (``"03"``); by default the file name's leading number.

    Returns
    -------
    GradeReport
    """
    path = Path(path)
    if not path.is_file():
        raise ConfigurationError(f"no notebook at {path}")
    if not 0 < timeout < float("inf"):
        raise ConfigurationError(f"timeout must be a finite number of seconds > 0, got {timeout}")
    nb = read_notebook(path)
    kit = _kit_notebook_for(path, notebook)
    from nbclient import NotebookClient
    from nbclient.exceptions import DeadKernelError
    from nbformat.v4 import new_code_cell

    from labkit.checks import EXERCISES

    report = GradeReport(notebook=str(path), kit_notebook=kit.name)
    t_start = time.monotonic()
    probe_src = (Path(__file__).with_name("_probe.py")).read_text(encoding="utf-8")
    check_dirs = [str(_LABKIT_DIR / "checks")]
    with tempfile.TemporaryDirectory(prefix="labkit-grade-") as tmp:
        tmp = Path(tmp)
        work = tmp / "work"
        work.mkdir()
        ksm, kernel_name = _kernelspec(tmp, memory_mb)
        from jupyter_client.manager import AsyncKernelManager

        def new_kernel_manager():
            return AsyncKernelManager(  # IPC sockets in the scratch folder: no ports to collide
                kernel_name=kernel_name,
                kernel_spec_manager=ksm,
                transport="ipc",
                ip=str(tmp / "kernel"),
                connection_file=str(tmp / "kernel.json"),
            )

        client = NotebookClient(
            nb,
            km=new_kernel_manager(),
            kernel_name=kernel_name,
            shutdown_kernel="immediate",
            timeout=max(1, int(timeout)),
            allow_errors=True,
            # on a time-out nbclient interrupts the kernel and waits (iopub_timeout) for the
            # cell's last output, so that no stale reader is left to eat the next cell's output
            interrupt_on_timeout=True,
            error_on_timeout={"ename": "CellTimeoutError", "evalue": "", "traceback": []},
            record_timing=False,
            log=_quiet_log(),
            resources={"metadata": {"path": str(work)}},
        )
        overran = []
        handle_timeout = client._async_handle_timeout

        async def note_timeout(*a, **k):
            overran.append(True)
            return await handle_timeout(*a, **k)

        client._async_handle_timeout = note_timeout
        code_cells = [(i, c) for i, c in enumerate(nb.cells) if c.cell_type == "code"]
        report.cells = len(code_cells)
        nb.cells.append(new_code_cell(""))  # where the grader's own cells run
        own = len(nb.cells) - 1

        def execute(cell, index, seconds: float) -> bool:
            """Run one cell; False if it overran ``seconds`` (nbclient then interrupted it)."""
            overran.clear()
            client.timeout = max(1, math.ceil(seconds))
            client.execute_cell(cell, index)
            return not overran

        def execute_own(source: str, seconds: float):
            """Run a cell of the grader's; the cell, or None if it overran."""
            cell = new_code_cell(source)
            nb.cells[own] = cell
            return cell if execute(cell, own, seconds) else None

        def answers_again() -> bool:
            """True if the kernel runs a cell again after an interrupt."""
            return execute_own("pass", INTERRUPT_WAIT_S) is not None

        try:
            completed = []  # the cells that ran to their end, in order
            spent = [0.0]  # seconds of cell time so far (kernel start-up not counted)

            def run_cells(cells, record: bool) -> str:
                """Run cells within what is left of the time limit: "ok", "timeout" or "dead"."""
                for index, cell in cells:
                    left = timeout - spent[0]
                    if left <= 0:
                        return "timeout"
                    t_cell = time.monotonic()
                    try:
                        finished = execute(cell, index, left)
                    except DeadKernelError:
                        return "dead"
                    finally:
                        spent[0] += time.monotonic() - t_cell
                    if not finished:
                        return "timeout"
                    if not record:
                        continue
                    completed.append((index, cell))
                    report.cells_run += 1
                    for out in cell.get("outputs", []):
                        if out.get("output_type") == "error":
                            report.out_of_memory |= out.get("ename") == "MemoryError"
                            report.errors.append(
                                {
                                    "cell": index,
                                    "ename": out.get("ename", ""),
                                    "evalue": str(out.get("evalue", ""))[:300],
                                }
                            )
                return "ok"

            # a kernel that dies (a crash, os._exit) is started again and given the cells that
            # had finished, so that what the notebook finished is still scored
            for attempt in (1, 2):
                if client.km is None:
                    client.km = new_kernel_manager()
                # cleanup_kc: the kernel is shut down when the block ends (nbclient keeps a
                # kernel it did not start alive otherwise)
                with client.setup_kernel(cleanup_kc=True):
                    if attempt == 1:
                        outcome = run_cells(code_cells, record=True)
                    else:
                        outcome = run_cells(list(completed), record=False)
                    report.dead_kernel |= outcome == "dead"
                    if outcome == "dead" and attempt == 1 and completed:
                        continue
                    alive = outcome != "dead"
                    if outcome == "timeout":
                        report.timed_out = True
                        alive = answers_again()
                    stopped = (
                        "(the notebook timed out before defining it)"
                        if report.timed_out
                        else "(the kernel died before it was defined)"
                        if report.dead_kernel
                        else None
                    )

                    def ask(function, calls, forbidden=()):
                        nonlocal alive
                        if not alive:
                            return {"missing": True}
                        nonce = secrets.token_hex(16)
                        request = base64.b64encode(
                            pickle.dumps(
                                {"function": function, "calls": calls, "forbidden": forbidden},
                                protocol=4,
                            )
                        ).decode()
                        src = (
                            "exec(__import__('base64').b64decode("
                            f"'{base64.b64encode(probe_src.encode()).decode()}').decode(), "
                            f"{{'USER_NS': globals(), 'REQUEST': '{request}', "
                            f"'NONCE': '{nonce}', 'CHECK_DIRS': {check_dirs!r}}})"
                        )
                        try:
                            probe = execute_own(src, min(timeout, PROBE_TIMEOUT_S))
                        except DeadKernelError:
                            alive = False
                            report.dead_kernel = True
                            return None
                        if probe is None:
                            alive = answers_again()
                            return None
                        lines = [t for t in _answers_in(probe) if t.startswith(nonce)]
                        if not lines:
                            return None
                        try:
                            return json.loads(lines[-1][len(nonce) :])
                        except json.JSONDecodeError:
                            return None

                    for ex_id, function in kit.exercises:
                        ex = EXERCISES[ex_id]
                        report.exercises.append(_score_exercise(ex, function, ask, stopped))
                    break
        except DeadKernelError:
            report.dead_kernel = True
        except RuntimeError as exc:  # the kernel did not start
            report.errors.append({"cell": None, "ename": "KernelError", "evalue": str(exc)[:300]})
        finally:
            shutil.rmtree(work, ignore_errors=True)
    done = {e["exercise"] for e in report.exercises}
    for ex_id, function in kit.exercises:  # the kernel died or never started: nothing ran
        if ex_id not in done:
            report.exercises.append(
                _entry(EXERCISES[ex_id], function, NOT_RUN, "the kernel did not run the notebook")
            )
    report.score = sum(e["points"] for e in report.exercises)
    report.max_score = sum(e["max_points"] for e in report.exercises)
    report.elapsed_s = time.monotonic() - t_start
    return report
