"""How the library takes hostile input: run the fuzz suite and print its counts.

    python benchmarks/fuzz_counts.py

Runs ``tests/fuzz`` (hypothesis, derandomised: the same inputs on every run) and prints one
line, ``fuzz: N inputs, M typed errors, 0 tracebacks, 0 hangs, 0 non-finite results``, then
the counts per outcome. Every input either gives a normal, finite result or a
``labkit.errors`` error; a traceback, a hang or a NaN would fail the suite. No assertions
here: figures only.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main() -> int:
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "counts.json"
        env = dict(os.environ, LABKIT_FUZZ_COUNTS=str(out))
        t0 = time.perf_counter()
        proc = subprocess.run(
            [sys.executable, "-m", "pytest", "tests/fuzz", "-q", "-p", "no:cacheprovider"],
            cwd=ROOT,
            env=env,
            capture_output=True,
            text=True,
        )
        seconds = time.perf_counter() - t0
        counts = json.loads(out.read_text()) if out.exists() else {}
    get = counts.get
    print(
        f"fuzz: {get('inputs', 0)} inputs, {get('typed errors', 0)} typed errors, "
        f"{get('tracebacks', 0)} tracebacks, {get('hangs', 0)} hangs, "
        f"{get('non-finite results', 0)} non-finite results"
    )
    print(f"normal results: {get('normal results', 0)}; suite {seconds:.0f} s; pytest says:")
    print("  " + (proc.stdout.strip().splitlines() or ["(no output)"])[-1])
    return proc.returncode


if __name__ == "__main__":
    sys.exit(main())
