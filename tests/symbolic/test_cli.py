"""``labkit paper-check``: the table, --json and the committed errata page."""

import json
from pathlib import Path

from labkit.cli import main

ROOT = Path(__file__).resolve().parents[2]


def test_table_has_summary(capsys):
    assert main(["paper-check"]) == 0
    out = capsys.readouterr().out
    assert "7 erratum" in out and "r12" in out
    assert out.strip().splitlines()[-1].startswith("94 printed items")


def test_json_records(capsys):
    assert main(["paper-check", "--json"]) == 0
    recs = json.loads(capsys.readouterr().out)
    assert all({"eq", "item", "status", "printed", "corrected"} <= set(r) for r in recs)
    r12 = [r for r in recs if r["eq"] == "6" and r["item"] == "r12"][0]
    assert r12["status"] == "erratum" and "- s1*(s4*c5*s6 - c4*c6)" in r12["corrected"]
    assert {r["status"] for r in recs} == {"holds", "erratum", "unverifiable"}


def test_committed_errata_page_is_current(tmp_path, capsys):
    out = tmp_path / "errata.md"
    assert main(["paper-check", "--markdown", str(out)]) == 0
    capsys.readouterr()
    assert out.read_text(encoding="utf-8") == (ROOT / "docs" / "errata.md").read_text(
        encoding="utf-8"
    ), "docs/errata.md is stale: run `labkit paper-check --markdown docs/errata.md`"
