"""``labkit exercises`` and ``labkit grade``.

Nothing heavy is imported here (nbformat alone takes seconds to import): each command function
imports what it runs.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from labkit import _cli
from labkit.errors import ConfigurationError, LabkitError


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
        help="run exercise notebooks in a fresh kernel with a time limit and score their checks",
    )
    g.add_argument("notebooks", nargs="+", metavar="NOTEBOOK")
    g.add_argument(
        "--json",
        metavar="PATH",
        default=None,
        type=_cli.output_file(),
        help="also write the scores as JSON",
    )
    g.add_argument(
        "--timeout",
        type=_cli.timeout,
        default=None,
        metavar="S",
        help="seconds per notebook, > 0 (default 300)",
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
    """Grade each notebook in turn; one that cannot be read is reported on its own stderr line
    and the others are still graded. Exit status 2 (bad input) if any notebook was not graded."""
    from labkit.notebooks.grade import DEFAULT_TIMEOUT_S, format_report, grade_notebook

    timeout = DEFAULT_TIMEOUT_S if args.timeout is None else args.timeout
    reports, not_graded = [], []
    for nb in args.notebooks:
        why = _cli.input_file_problem(nb, "a Jupyter notebook")
        if why is None:
            try:
                rep = grade_notebook(nb, timeout=timeout)
            except LabkitError as exc:
                why = str(exc)
            except OSError as exc:
                why = f"cannot read {nb}: {exc.strerror or exc}"
        if why is not None:
            why = " ".join(why.split())
            print(f"labkit grade: error: {why}; not graded", file=sys.stderr, flush=True)
            not_graded.append({"notebook": nb, "error": why})
            continue
        print(format_report(rep), flush=True)
        reports.append(rep)
    score, total = sum(r.score for r in reports), sum(r.max_score for r in reports)
    if len(args.notebooks) > 1:
        failed = f" ({len(not_graded)} of {len(args.notebooks)} not graded)" if not_graded else ""
        print(f"total {score:g}/{total:g}{failed}")
    if args.json:
        path = Path(args.json)
        path.parent.mkdir(parents=True, exist_ok=True)
        doc = {
            "score": score,
            "max_score": total,
            "notebooks": [r.to_dict() for r in reports],
            "not_graded": not_graded,
        }
        path.write_text(json.dumps(doc, indent=2) + "\n", encoding="utf-8")
        print(f"wrote {path}")
    return 2 if not_graded else 0
