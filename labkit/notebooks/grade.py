"""``labkit grade``: score a student's exercise notebook by running it, untrusted, in a new kernel.

Each notebook is copied into a temporary directory and run there by a separate process
(:mod:`labkit.notebooks._runner`) in a new session, with a time limit: the runner gives each
cell the time that is left, and if the whole process overruns (a kernel that will not die) it
and its kernel are killed. Every check the notebook calls (:mod:`labkit.checks`) appends its
result to a JSON-lines file named by ``$LABKIT_CHECK_RESULTS``; the grader reads that file,
keeps the last result of each exercise, and scores every exercise the notebook *calls a check
for* -- one that never reported (the notebook stopped, timed out) scores 0 as "not run".

What this protects: the grading machine, from code that loops, crashes its kernel, or writes
files (it runs in a scratch directory). What it does not: a student who forges a result line
can fake a score -- the solutions are in the kit's own notebooks anyway; grading is feedback,
not an exam lock.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

from labkit.errors import ConfigurationError

__all__ = [
    "DEFAULT_TIMEOUT_S",
    "GradeReport",
    "exercises_in",
    "grade_notebook",
    "format_report",
    "read_notebook",
]

# nbformat (through jsonschema) and labkit.checks take seconds to import: they are imported
# where they are used, so that an unreadable notebook is refused without them.

#: The notebook format versions nbformat reads (4 is Jupyter's current one).
NBFORMAT_VERSIONS = (1, 2, 3, 4)
#: Default time limit for one notebook, seconds.
DEFAULT_TIMEOUT_S = 300.0
#: Extra seconds the runner process gets beyond the notebook's limit (kernel start and shutdown).
GRACE_S = 30.0

_CHECK_CALL = re.compile(r"\b(check_\w+)\s*\(")


def exercises_in(nb) -> list[str]:
    """Ids of the exercises whose checks a notebook calls, in order of first call."""
    from labkit.checks import exercise_for_check

    found: list[str] = []
    for cell in nb.cells:
        if cell.cell_type != "code":
            continue
        for name in _CHECK_CALL.findall(cell.source):
            ex = exercise_for_check(name)
            if ex is not None and ex.id not in found:
                found.append(ex.id)
    return found


@dataclass
class GradeReport:
    """The score of one notebook: one entry per exercise, plus what happened to the run."""

    notebook: str
    exercises: list = field(default_factory=list)
    score: float = 0.0
    max_score: float = 0.0
    timed_out: bool = False
    dead_kernel: bool = False
    errors: list = field(default_factory=list)
    elapsed_s: float = 0.0

    def to_dict(self) -> dict:
        return asdict(self)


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


def _kill(pid: int, group: bool) -> None:
    try:
        (os.killpg if group else os.kill)(pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass


def grade_notebook(path, timeout: float = DEFAULT_TIMEOUT_S) -> GradeReport:
    """Run notebook ``path`` in a fresh kernel in a child process and score its checks.

    Parameters
    ----------
    path : path-like
        An exercise notebook (or any notebook that calls :mod:`labkit.checks`).
    timeout : float
        Seconds the whole notebook may take.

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
    from labkit.checks import EXERCISES, RESULTS_ENV

    expected = exercises_in(nb)
    report = GradeReport(notebook=str(path))
    t0 = time.monotonic()
    with tempfile.TemporaryDirectory(prefix="labkit-grade-") as tmp:
        tmp = Path(tmp)
        work = tmp / "work"
        work.mkdir()
        copy = work / path.name
        shutil.copyfile(path, copy)
        results, log, pid_file = tmp / "results.jsonl", tmp / "log.json", tmp / "kernel.pid"
        env = dict(os.environ)
        env[RESULTS_ENV] = str(results)
        env.setdefault("MPLBACKEND", "Agg")
        cmd = [
            sys.executable,
            "-m",
            "labkit.notebooks._runner",
            str(copy),
            str(log),
            str(float(timeout)),
            str(pid_file),
        ]
        proc = subprocess.Popen(
            cmd,
            cwd=work,
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            start_new_session=True,
        )
        try:
            _, stderr = proc.communicate(timeout=timeout + GRACE_S)
        except subprocess.TimeoutExpired:
            _kill(proc.pid, group=True)
            _, stderr = proc.communicate()
            report.timed_out = True
        finally:
            if pid_file.exists():  # the kernel runs in its own session: make sure it is gone
                try:
                    _kill(int(pid_file.read_text().strip()), group=False)
                except ValueError:
                    pass
        if log.exists():
            rec = json.loads(log.read_text(encoding="utf-8"))
            report.timed_out |= bool(rec.get("timed_out"))
            report.dead_kernel = bool(rec.get("dead_kernel"))
            report.errors = rec.get("errors", [])
        elif not report.timed_out:
            report.errors.append(
                {
                    "cell": None,
                    "ename": "RunnerError",
                    "evalue": stderr.decode(errors="replace")[-500:],
                }
            )
        got: dict[str, dict] = {}
        if results.exists():
            for line in results.read_text(encoding="utf-8").splitlines():
                try:
                    r = json.loads(line)
                except json.JSONDecodeError:
                    continue
                if isinstance(r, dict) and r.get("exercise") in EXERCISES:
                    got[r["exercise"]] = r
    why_missing = (
        "the notebook timed out before this check ran"
        if report.timed_out
        else "the kernel died before this check ran"
        if report.dead_kernel
        else "this check did not run "
        "(was its cell deleted, or did an earlier cell stop the notebook?)"
    )
    for ex_id in expected + [k for k in got if k not in expected]:
        ex = EXERCISES[ex_id]
        r = got.get(ex_id)
        if r is None:
            entry = {
                "exercise": ex_id,
                "title": ex.title,
                "status": "not run",
                "score": 0.0,
                "max_score": ex.points,
                "message": why_missing,
                "hint": None,
                "cases": 0,
                "cases_passed": 0,
            }
        else:
            passed = r.get("status") == "passed"
            entry = {
                "exercise": ex_id,
                "title": ex.title,
                "status": r.get("status", "failed"),
                "score": ex.points if passed else 0.0,
                "max_score": ex.points,
                "message": r.get("message", ""),
                "hint": r.get("hint"),
                "cases": r.get("cases", 0),
                "cases_passed": r.get("cases_passed", 0),
            }
        report.exercises.append(entry)
    report.score = sum(e["score"] for e in report.exercises)
    report.max_score = sum(e["max_score"] for e in report.exercises)
    report.elapsed_s = time.monotonic() - t0
    return report


def format_report(report: GradeReport) -> str:
    """The score table ``labkit grade`` prints."""
    state = " TIMED OUT" if report.timed_out else " KERNEL DIED" if report.dead_kernel else ""
    lines = [f"{report.notebook}  ({report.elapsed_s:.1f} s){state}"]
    if not report.exercises:
        lines.append("  no exercise checks found in this notebook")
    w = max([len(e["exercise"]) for e in report.exercises] + [8])
    for e in report.exercises:
        lines.append(
            f"  {e['exercise']:<{w}}  {e['status']:<13}  {e['score']:g}/{e['max_score']:g}"
            + (f"  ({e['cases_passed']}/{e['cases']} cases)" if e["cases"] else "")
        )
        if e["status"] not in ("passed",):
            msg = (e["message"] or "").split("\n")[0]
            lines.append(f"  {'':<{w}}  {msg[:160]}")
            if e.get("hint"):
                lines.append(f"  {'':<{w}}  hint: {e['hint']}")
    lines.append(f"  score {report.score:g}/{report.max_score:g}")
    return "\n".join(lines)
