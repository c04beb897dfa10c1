"""``labkit paper-check``: the printed eqs. 1-26 against the sympy derivation."""

from __future__ import annotations

import json
from pathlib import Path

from labkit import _cli


def register(sub) -> None:
    p = sub.add_parser(
        "paper-check", help="check the paper's printed eqs. 1-26 against the sympy derivation"
    )
    p.add_argument(
        "--json", action="store_true", help="print a JSON list of records instead of a table"
    )
    p.add_argument(
        "--markdown",
        metavar="PATH",
        default=None,
        type=_cli.output_file(),
        help="write the errata page (e.g. docs/errata.md)",
    )
    p.set_defaults(func=_cmd_paper_check)


def _cmd_paper_check(args) -> int:
    from labkit.symbolic import report
    from labkit.symbolic.check import check_paper

    verdicts = check_paper()
    if args.markdown:
        path = Path(args.markdown)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(report.markdown(verdicts), encoding="utf-8")
    if args.json:
        print(json.dumps(report.records(verdicts), indent=2, ensure_ascii=False))
    else:
        print(report.table(verdicts))
        if args.markdown:
            print(f"wrote {args.markdown}")
    return 0
