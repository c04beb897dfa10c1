"""The README's two commands are the ones CI runs."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def readme_commands():
    text = (ROOT / "README.md").read_text()
    blocks = re.findall(r"```(?:bash|sh)\n(.*?)```", text, flags=re.S)
    return text, blocks


def test_readme_has_the_two_commands_and_ci_runs_the_test_one():
    text, blocks = readme_commands()
    run = next(b for b in blocks if "jupyter lab" in b or "labkit experiment" in b)
    test = next(b for b in blocks if "pytest" in b)
    assert "pip install -e ." in run
    ci = (ROOT / ".ci" / "run").read_text()
    test_line = [ln for ln in test.splitlines() if "pytest" in ln][-1].strip()
    assert test_line in ci, f".ci/run must call the README's test command {test_line!r}"


def test_readme_mentions_the_python_version_constraint():
    text, _ = readme_commands()
    assert "3.11" in text and "PyBullet" in text
