"""``labkit exercises`` and ``labkit grade``.

Nothing heavy is imported here (nbformat alone takes seconds to import): each command function
imports what it runs.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from labkit import _cli
from labkit.errors import ConfigurationError

#: Largest ``--memory`` (MiB) and ``--workers`` of ``labkit grade``.
MAX_MEMORY_MB = 1 << 20
MAX_WORKERS = 64


def _repo_dir(name: str) -> Path:
    """``./name`` if it exists, else ``name`` next to the labkit package (a source checkout)."""
    here = Path.cwd() / name
    if here.is_dir():
        return here
    return Path(__file__).resolve().parents[2] / name


def register(sub) -> None:
    p = sub.add_parser(
        "exercises", help="generate exercises/ from notebooks/ (solutions become stubs)"
    )
    p.add_argument(
        "--check",
        action="store_true",
        help="write nothing; exit 1 if exercises/ differs from what notebooks/ would generate",
    )
    p.add_argument(
        "--source",
        default=None,
        type=_cli.input_dir("a directory of notebooks"),
        metavar="DIR",
        help="notebooks directory (default: ./notebooks)",
    )
    p.add_argument(
        "--dest", default=None, metavar="DIR", help="exercises directory (default: ./exercises)"
    )
    p.set_defaults(func=_cmd_exercises)

    g = sub.add_parser(
        "grade",
        help="grade notebooks or a class folder (own kernels, time and memory limits) "
        "into a gradebook",
    )
    g.add_argument(
        "paths",
        nargs="+",
        metavar="PATH",
        help="a student's notebook, or a class folder (one sub-folder or .ipynb per student)",
    )
    g.add_argument(
        "--out",
        default=None,
        type=_cli.output_dir,
        metavar="DIR",
        help="write DIR/gradebook.csv, DIR/gradebook.json and the per-notebook records that a "
        "re-run reuses (default: ./grades when a class folder is given)",
    )
    g.add_argument(
        "--json",
        action="store_true",
        help="print exactly one JSON document (the gradebook) on stdout, nothing else",
    )
    g.add_argument(
        "--timeout",
        type=_cli.timeout,
        default=None,
        metavar="S",
        help="seconds for one notebook's cells, > 0 (default 300)",
    )
    g.add_argument(
        "--memory",
        type=_cli.count(0, MAX_MEMORY_MB, what="MiB", bound_name="MAX_MEMORY_MB"),
        default=None,
        metavar="MB",
        help="address-space limit of each kernel, MiB; 0 for none (default 4096)",
    )
    _cli.add_where_arguments(
        g,
        workers_help="notebooks graded at once here (default: the number of CPUs, at most 4)",
        max_workers=MAX_WORKERS,
        bound_name="MAX_WORKERS",
    )
    g.add_argument(
        "--notebook",
        default=None,
        metavar="NN",
        help="which kit notebook the files are (e.g. 03), when their names do not start with it",
    )
    g.set_defaults(func=_cmd_grade)


def _cmd_exercises(args) -> int:
    src = Path(args.source) if args.source else _repo_dir("notebooks")
    dest = Path(args.dest) if args.dest else _repo_dir("exercises")
    why = _cli.input_dir_problem(str(src), "a directory of notebooks")
    if why:
        raise ConfigurationError(f"argument --source: {why}")
    if args.check:  # reads dest only, but a file there is still a mistake
        if dest.exists() and not dest.is_dir():
            raise ConfigurationError(
                f"argument --dest: {dest} is a file, not a directory; give a directory path"
            )
    else:
        _cli.require_output_dir(dest, "--dest")

    import nbformat

    from labkit.notebooks.exercises import generate

    try:
        changes = generate(src, dest, check=args.check)
    except (nbformat.ValidationError, nbformat.reader.NotJSONError, UnicodeDecodeError) as exc:
        why = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ConfigurationError(
            f"argument --source: a notebook in {src} cannot be read: {why}"
        ) from None
    verb = {
        "new": "missing" if args.check else "wrote",
        "changed": "differs" if args.check else "updated",
        "stale": "has no source" if args.check else "deleted",
    }
    for c in changes:
        print(f"{c.path}: {verb[c.kind]}")
    if args.check:
        if changes:
            print(
                "exercises/ is out of date with notebooks/: "
                f"run `labkit exercises` ({len(changes)} files)"
            )
            return 1
        print(f"{dest} is up to date with {src}")
    elif not changes:
        print(f"{dest} already up to date")
    return 0


def _cmd_grade(args) -> int:
    """Grade notebooks and class folders. A notebook that cannot be graded (not a notebook, an
    unknown name) is one stderr line and a "not graded" row; the others are still graded.
    Exit status: 2 if any input was bad, else 1 if any notebook did not run to its end (timed
    out, kernel died, memory limit), else 0 -- whatever the scores."""
    import os

    from labkit.notebooks.grade import (
        DEFAULT_MEMORY_MB,
        DEFAULT_TIMEOUT_S,
        format_report,
        kit_notebooks,
        notebook_key,
    )
    from labkit.notebooks.gradebook import (
        Submission,
        find_submissions,
        grade_submissions,
        gradebook_doc,
        write_gradebook,
    )

    timeout = DEFAULT_TIMEOUT_S if args.timeout is None else args.timeout
    memory = DEFAULT_MEMORY_MB if args.memory is None else args.memory
    from labkit.executor import Where, where_from_args

    where = where_from_args(args)
    if where.kind == "pool" and where.workers is None:
        where = Where(workers=max(1, min(4, os.cpu_count() or 1)))
    if args.notebook is not None and args.notebook not in kit_notebooks():
        raise ConfigurationError(
            f"argument --notebook: {args.notebook!r} is none of the kit's exercise notebooks "
            f"({', '.join(kit_notebooks())})"
        )
    subs, bad, classes = [], [], False
    for p in args.paths:
        if Path(p).is_dir():
            subs += find_submissions(p, args.notebook)
            classes = True
            continue
        why = _cli.input_file_problem(p, "a Jupyter notebook or a class folder")
        if why:
            bad.append({"student": "", "path": p, "error": why})
            continue
        key = args.notebook if args.notebook is not None else notebook_key(Path(p).name)
        subs.append(Submission("", Path(p), key))
    out = args.out if args.out is not None else ("grades" if classes else None)
    if out is not None:
        _cli.require_output_dir(out, "--out")

    def say_error(rec) -> None:
        who = f"{rec['student']}: " if rec.get("student") else ""
        print(f"labkit grade: error: {who}{rec['error']}; not graded", file=sys.stderr, flush=True)

    for rec in bad:
        say_error(rec)

    def progress(rec, reused) -> None:
        if "error" in rec:
            say_error(rec)
        elif not args.json:
            who = f"{rec['student']}: " if rec["student"] else ""
            print(who + format_report(rec["report"]) + ("  (reused)" if reused else ""), flush=True)

    records = (
        grade_submissions(subs, out, timeout, memory, progress=progress, where=where)
        if subs
        else []
    )
    records = [r | {"settings": None, "sha256": None} for r in bad] + records
    graded = [r["report"] for r in records if "report" in r]
    score = sum(r["score"] for r in graded)
    total = sum(r["max_score"] for r in graded)
    not_graded = [r for r in records if "error" in r]
    incomplete = [r for r in graded if not r["complete"]]
    if args.json:
        doc = {"score": score, "max_score": total} | gradebook_doc(records)
        if out is not None:
            doc["gradebook"] = [str(p) for p in write_gradebook(out, records)]
        print(json.dumps(doc, indent=1))
    else:
        if len(records) > 1:
            parts = [f"{len(not_graded)} of {len(records)} not graded"] * bool(not_graded)
            parts += [f"{len(incomplete)} did not run to the end"] * bool(incomplete)
            print(f"total {score:g}/{total:g}" + (f" ({'; '.join(parts)})" if parts else ""))
        if out is not None:
            csv_path, json_path = write_gradebook(out, records)
            print(f"wrote {csv_path} and {json_path}")
    return 2 if not_graded else 1 if incomplete else 0
