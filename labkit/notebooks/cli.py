"""``labkit exercises`` and ``labkit grade``."""

from __future__ import annotations

import json
from pathlib import Path


def _repo_dir(name: str) -> Path:
    """``./name`` if it exists, else ``name`` next to the labkit package (a source checkout)."""
    here = Path.cwd() / name
    if here.is_dir():
        return here
    return Path(__file__).resolve().parents[2] / name


def register(sub) -> None:
    p = sub.add_parser("exercises", help="generate exercises/ from notebooks/ (solutions become stubs)")
    p.add_argument("--check", action="store_true",
                   help="write nothing; exit 1 if exercises/ differs from what notebooks/ would generate")
    p.add_argument("--source", default=None, help="notebooks directory (default: ./notebooks)")
    p.add_argument("--dest", default=None, help="exercises directory (default: ./exercises)")
    p.set_defaults(func=_cmd_exercises)

    g = sub.add_parser("grade", help="run exercise notebooks in a fresh kernel with a time limit and score their checks")
    g.add_argument("notebooks", nargs="+", metavar="NOTEBOOK")
    g.add_argument("--json", metavar="PATH", default=None, help="also write the scores as JSON")
    g.add_argument("--timeout", type=float, default=None, metavar="S", help="seconds per notebook (default 300)")
    g.set_defaults(func=_cmd_grade)


def _cmd_exercises(args) -> int:
    from labkit.notebooks.exercises import generate

    src = Path(args.source) if args.source else _repo_dir("notebooks")
    dest = Path(args.dest) if args.dest else _repo_dir("exercises")
    changes = generate(src, dest, check=args.check)
    verb = {"new": "missing" if args.check else "wrote", "changed": "differs" if args.check else "updated",
            "stale": "has no source" if args.check else "deleted"}
    for c in changes:
        print(f"{c.path}: {verb[c.kind]}")
    if args.check:
        if changes:
            print(f"exercises/ is out of date with notebooks/: run `labkit exercises` ({len(changes)} files)")
            return 1
        print(f"{dest} is up to date with {src}")
    elif not changes:
        print(f"{dest} already up to date")
    return 0


def _cmd_grade(args) -> int:
    from labkit.notebooks.grade import DEFAULT_TIMEOUT_S, format_report, grade_notebook

    timeout = DEFAULT_TIMEOUT_S if args.timeout is None else args.timeout
    reports = []
    for nb in args.notebooks:
        rep = grade_notebook(nb, timeout=timeout)
        print(format_report(rep))
        reports.append(rep)
    score, total = sum(r.score for r in reports), sum(r.max_score for r in reports)
    if len(reports) > 1:
        print(f"total {score:g}/{total:g}")
    if args.json:
        path = Path(args.json)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps({"score": score, "max_score": total,
                                    "notebooks": [r.to_dict() for r in reports]}, indent=2) + "\n", encoding="utf-8")
        print(f"wrote {path}")
    return 0
