"""``labkit grade CLASS_DIR``: grade a class's submissions in parallel into a gradebook.

A class folder holds one sub-folder per student (``alice/03_inverse_kinematics_closed_form.ipynb``;
each notebook is the kit notebook its file name's leading number says) or one notebook file per
student (``alice.ipynb``, all of the kit notebook given by ``notebook=``). Each notebook is graded
by :func:`labkit.notebooks.grade.grade_notebook` -- its own kernel, time and memory limit -- in a
pool of worker processes.

Every graded notebook is kept as a record ``OUT/records/<student>/<notebook>-<hash>.json``,
written atomically, with the SHA-256 of the notebook and the grading settings; a later run with
the same settings reuses a record whose notebook has not changed. So grading twice gives the same
gradebook, and a class grading that was interrupted resumes where it stopped, nothing counted
twice: the gradebook (``OUT/gradebook.csv`` and ``OUT/gradebook.json``) is rebuilt from the
records, one per (student, notebook).
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

from labkit.errors import ConfigurationError, LabkitError
from labkit.executor import Executor, Where, WorkerDied
from labkit.notebooks import grade as _grade

__all__ = [
    "CSV_FIELDS",
    "Submission",
    "find_submissions",
    "grade_submissions",
    "gradebook_rows",
    "gradebook_csv",
    "gradebook_doc",
    "write_gradebook",
]

#: Columns of ``gradebook.csv``.
CSV_FIELDS = ("student", "notebook", "exercise", "points", "max_points", "status", "hint")
#: Status of a gradebook row whose notebook could not be graded (not a notebook, unknown name).
NOT_GRADED = "not graded"


@dataclass(frozen=True)
class Submission:
    """One notebook of one student; ``key`` is the kit notebook (``"03"``) or None if the file
    name says none."""

    student: str
    path: Path
    key: str | None


def find_submissions(folder, notebook: str | None = None) -> list[Submission]:
    """The submissions of a class folder, sorted by student and notebook."""
    folder = Path(folder)
    if not folder.is_dir():
        raise ConfigurationError(f"no class folder at {folder}: give a folder of submissions")
    subs = []
    for entry in sorted(folder.iterdir()):
        if entry.name.startswith("."):
            continue
        if entry.is_dir():
            for nb in sorted(entry.rglob("*.ipynb")):
                if ".ipynb_checkpoints" not in nb.parts:
                    subs.append(Submission(entry.name, nb, _grade.notebook_key(nb.name)))
        elif entry.suffix == ".ipynb":
            if notebook is None:
                raise ConfigurationError(
                    f"{entry} is a notebook file at the top of the class folder: say which kit "
                    "notebook the students' files are with --notebook NN, or put each in a "
                    "sub-folder named after its student"
                )
            subs.append(Submission(entry.stem, entry, notebook))
    if not subs:
        raise ConfigurationError(
            f"no notebooks in {folder}: expected one sub-folder or .ipynb file per student"
        )
    return subs


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _record_path(out: Path, sub: Submission) -> Path:
    where = hashlib.sha256(str(sub.path.resolve()).encode()).hexdigest()[:8]
    return out / "records" / (sub.student or "_") / f"{sub.path.stem}-{where}.json"


def _settings(timeout: float, memory_mb: int) -> dict:
    return {"grader": _grade.GRADER_VERSION, "timeout": timeout, "memory_mb": memory_mb}


def _grade_one(job) -> dict:
    """One notebook, in a worker: the report as a dict, or ``{"error": one line}``.

    ``job`` is ``(path, key, timeout, memory_mb, content)``; with ``content`` (the notebook's
    bytes, for a worker on another machine) the notebook is graded from a copy of them under
    its own file name, and the report names ``path`` all the same.
    """
    path, key, timeout, memory_mb, content = job
    if content is None:
        return _grade_file(path, key, timeout, memory_mb)
    with tempfile.TemporaryDirectory(prefix="labkit-submission-") as tmp:
        copy = Path(tmp) / Path(path).name
        copy.write_bytes(content)
        rep = _grade_file(str(copy), key, timeout, memory_mb)
    if "error" in rep:
        rep["error"] = rep["error"].replace(str(copy), path)
    else:
        rep["notebook"] = path
    return rep


def _grade_file(path: str, key: str | None, timeout: float, memory_mb: int) -> dict:
    try:
        rep = _grade.grade_notebook(path, timeout=timeout, memory_mb=memory_mb, notebook=key)
    except LabkitError as exc:
        return {"error": " ".join(str(exc).split())}
    except OSError as exc:
        return {"error": f"cannot read {path}: {exc.strerror or exc}"}
    return rep.to_dict()


def _write_atomic(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


def grade_submissions(
    subs: list[Submission],
    out=None,
    timeout: float = _grade.DEFAULT_TIMEOUT_S,
    memory_mb: int = _grade.DEFAULT_MEMORY_MB,
    workers: int = 1,
    progress=None,
    where: Where | None = None,
) -> list[dict]:
    """Grade ``subs`` (``workers`` at a time, or where ``where`` says: a Dask cluster),
    reusing and writing records under ``out``.

    Returns one record per submission, in the order of ``subs``: ``{"student", "path",
    "sha256", "settings", "report"}`` with ``report`` a :class:`GradeReport` dict, or ``"error"``
    (one line) instead of ``report`` when the notebook could not be graded. ``progress(record,
    reused)`` is called as each one is done.
    """
    settings = _settings(timeout, memory_mb)
    records: dict[int, dict] = {}
    todo = []
    for i, sub in enumerate(subs):
        base = {"student": sub.student, "path": str(sub.path), "settings": settings}
        try:
            base["sha256"] = _digest(sub.path)
        except OSError as exc:
            records[i] = base | {"sha256": None, "error": f"cannot read {sub.path}: {exc}"}
            continue
        if out is not None:
            rp = _record_path(Path(out), sub)
            try:
                old = json.loads(rp.read_text(encoding="utf-8"))
            except (OSError, ValueError):
                old = None
            if (
                isinstance(old, dict)
                and old.get("sha256") == base["sha256"]
                and old.get("settings") == settings
            ):
                records[i] = old
                if progress:
                    progress(old, True)
                continue
        todo.append((i, sub, base))

    def done(i, sub, base, result):
        rec = base | ({"error": result["error"]} if "error" in result else {"report": result})
        records[i] = rec
        if out is not None:
            _write_atomic(_record_path(Path(out), sub), json.dumps(rec, indent=1) + "\n")
        if progress:
            progress(rec, False)

    if not todo:
        return [records[i] for i in range(len(subs))]
    where = where if where is not None else Where(workers=max(1, workers))
    # a Dask worker may be on another machine: it gets the notebook's bytes, not its path
    jobs = [
        (
            str(sub.path),
            sub.key,
            timeout,
            memory_mb,
            sub.path.read_bytes() if where.uses_dask else None,
        )
        for _, sub, _ in todo
    ]
    with Executor(where, tasks=len(todo)) as ex:
        for k, result in ex.as_completed(_grade_one, jobs, name="notebook"):
            if isinstance(result, WorkerDied):
                result = {"error": f"grading it crashed its workers: {result.reason}"}
            done(*todo[k], result)
    return [records[i] for i in range(len(subs))]


def gradebook_rows(records: list[dict]) -> list[dict]:
    """One row per (student, notebook, exercise) -- a notebook not graded is one row."""
    rows = []
    for rec in records:
        rep = rec.get("report")
        if rep is None:
            rows.append(
                {
                    "student": rec["student"],
                    "notebook": Path(rec["path"]).name,
                    "exercise": "",
                    "points": 0.0,
                    "max_points": 0.0,
                    "status": NOT_GRADED,
                    "hint": rec.get("error", ""),
                }
            )
            continue
        for e in rep["exercises"]:
            rows.append(
                {
                    "student": rec["student"],
                    "notebook": rep["kit_notebook"],
                    "exercise": e["exercise"],
                    "points": e["points"],
                    "max_points": e["max_points"],
                    "status": e["status"],
                    # a behaviour problem (an input changed in place, a forbidden call) when
                    # the check has no hint
                    "hint": e.get("hint") or "; ".join(e.get("problems") or ()),
                }
            )
    return rows


def gradebook_csv(records: list[dict]) -> str:
    """The gradebook as CSV text (:data:`CSV_FIELDS`)."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=CSV_FIELDS, lineterminator="\n")
    w.writeheader()
    for row in gradebook_rows(records):
        w.writerow({k: (f"{v:g}" if isinstance(v, float) else v) for k, v in row.items()})
    return buf.getvalue()


def gradebook_doc(records: list[dict]) -> dict:
    """The gradebook as one JSON document: totals per student, rows, and the full records."""
    students: dict[str, dict] = {}
    for row in gradebook_rows(records):
        s = students.setdefault(row["student"], {"points": 0.0, "max_points": 0.0})
        s["points"] += row["points"]
        s["max_points"] += row["max_points"]
    return {
        "students": students,
        "complete": all(r.get("report", {}).get("complete", False) for r in records),
        "not_graded": [
            {"student": r["student"], "path": r["path"], "error": r["error"]}
            for r in records
            if "error" in r
        ],
        "rows": gradebook_rows(records),
        "records": records,
    }


def write_gradebook(out, records: list[dict]) -> tuple[Path, Path]:
    """Write ``OUT/gradebook.csv`` and ``OUT/gradebook.json``; returns their paths."""
    out = Path(out)
    csv_path, json_path = out / "gradebook.csv", out / "gradebook.json"
    _write_atomic(csv_path, gradebook_csv(records))
    _write_atomic(json_path, json.dumps(gradebook_doc(records), indent=1) + "\n")
    return csv_path, json_path
