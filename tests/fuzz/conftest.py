"""Prints the fuzz counts at the end of the session (see :mod:`tests.fuzz.harness`)."""

import json
import os

from tests.fuzz.harness import COUNTS, COUNTS_ENV, FAILURES, summary_line


def pytest_terminal_summary(terminalreporter):
    if COUNTS["inputs"]:
        terminalreporter.write_line(summary_line())
        for key in sorted(FAILURES):
            terminalreporter.write_line("  " + FAILURES[key][:400])
        path = os.environ.get(COUNTS_ENV)
        if path:
            with open(path, "w") as f:
                json.dump(dict(COUNTS), f, indent=1)
