"""The exercise machinery: exercises/ is generated from notebooks/, solutions pass, stubs fail
(grading: tests/notebooks/test_grade*.py).

Exercise notebooks are not run by nbval (their stubs raise); they are tested here: every solution
cell of notebooks/ and every stub cell of exercises/ is executed on its own (after the notebook's
import cell) and handed to the check its notebook calls.
"""

import json
import re
import subprocess
import sys
from pathlib import Path

import nbformat
import pytest

from labkit import checks
from labkit.errors import ExerciseFormatError
from labkit.notebooks import SOLUTION_BEGIN, exercises_in, generate, strip_solutions

ROOT = Path(__file__).resolve().parents[2]
SOURCES = sorted(p for p in (ROOT / "notebooks").glob("*.ipynb") if SOLUTION_BEGIN in p.read_text())
CALL = re.compile(r"checks\.(check_\w+)\((\w+)\)")


def _exercise_cells(path):
    """(import-cell source, [(check name, function name, defining cell source)]) of a notebook."""
    nb = nbformat.read(path, as_version=4)
    code = [c.source for c in nb.cells if c.cell_type == "code"]
    found = []
    for i, src in enumerate(code):
        for check, fn in CALL.findall(src):
            definer = next(s for s in reversed(code[:i]) if re.search(rf"^def {fn}\(", s, re.M))
            found.append((check, fn, definer))
    return code[0], found


def _run(path, expect):
    imports, found = _exercise_cells(path)
    assert found, f"{path.name} calls no checks"
    for check, fn, definer in found:
        ns = {}
        exec(compile(imports, f"{path.name}:imports", "exec"), ns)
        exec(compile(definer, f"{path.name}:{fn}", "exec"), ns)
        res = getattr(checks, check)(ns[fn], raise_on_fail=False)
        assert res.status == expect, f"{path.name} {fn}: {res}"


def test_exercises_are_up_to_date():
    changes = generate(ROOT / "notebooks", ROOT / "exercises", check=True)
    assert not changes, "exercises/ drifted from notebooks/: run `labkit exercises`\n" + "\n".join(
        f"{c.path.name}: {c.kind}" for c in changes
    )


@pytest.mark.slow
def test_cli_check_reports_drift(tmp_path):
    src, dest = tmp_path / "notebooks", tmp_path / "exercises"
    src.mkdir()
    (src / SOURCES[0].name).write_text(SOURCES[0].read_text())
    run = lambda *a: subprocess.run(  # noqa: E731
        [
            sys.executable,
            "-m",
            "labkit.cli",
            "exercises",
            "--source",
            str(src),
            "--dest",
            str(dest),
            *a,
        ],
        capture_output=True,
        text=True,
    )
    assert run("--check").returncode == 1  # nothing generated yet
    assert run().returncode == 0 and (dest / SOURCES[0].name).exists()
    assert run("--check").returncode == 0
    nb = nbformat.read(src / SOURCES[0].name, as_version=4)
    nb.cells[-1].source += "\nedited"
    nbformat.write(nb, src / SOURCES[0].name)
    out = run("--check")
    assert out.returncode == 1 and "differs" in out.stdout
    (dest / "99_orphan.ipynb").write_text((dest / SOURCES[0].name).read_text())
    assert "has no source" in run("--check").stdout


def test_every_exercise_is_in_a_notebook():
    called = set()
    for path in SOURCES:
        called |= {ex for ex, _ in exercises_in(nbformat.read(path, as_version=4))}
    assert called == set(checks.EXERCISES), set(checks.EXERCISES) ^ called


def test_two_to_four_exercises_per_notebook():
    for path in SOURCES:
        n = len(exercises_in(nbformat.read(path, as_version=4)))
        assert 2 <= n <= 4, f"{path.name} has {n} exercises"


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: p.name)
def test_solutions_pass(path):
    _run(path, "passed")


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: p.name)
def test_stubs_are_not_attempted(path):
    _run(ROOT / "exercises" / path.name, "not attempted")


def test_strip_solutions_keeps_indentation_and_rejects_bad_markers():
    src = "x = 1\ndef f():\n    ### BEGIN SOLUTION\n    return 2\n    ### END SOLUTION\ny = 3"
    out, n = strip_solutions(src)
    assert n == 1 and out == (
        "x = 1\ndef f():\n    # YOUR CODE HERE\n"
        '    raise NotImplementedError("write your solution here")\ny = 3'
    )
    for bad in ("### END SOLUTION", "### BEGIN SOLUTION\n### BEGIN SOLUTION\n### END SOLUTION"):
        with pytest.raises(ExerciseFormatError):
            strip_solutions(bad)


def _student_notebook(path, cells):
    nb = nbformat.v4.new_notebook()
    nb.metadata = {
        "kernelspec": {"display_name": "Python 3", "language": "python", "name": "python3"}
    }
    nb.cells = [nbformat.v4.new_code_cell(c) for c in cells]
    nbformat.write(nb, path)
    return path


IMPORTS = "import numpy as np\nfrom labkit import checks"
GOOD = "def depth_error(Z, f, baseline, dd):\n    return Z**2 * dd / (f * baseline)"
WRONG = (
    "def depth_from_pixels(u_left, u_right, f, baseline):\n"
    "    return f * baseline / (u_right - u_left)"
)


def test_banner_says_what_to_edit_without_contradiction():
    nb = nbformat.read(ROOT / "exercises" / SOURCES[0].name, as_version=4)
    banner = nb.cells[1].source
    assert "raise NotImplementedError" in banner and "do not edit" not in banner


@pytest.mark.slow
def test_run_all_with_nothing_solved_runs_every_cell(tmp_path, monkeypatch):
    """Run All on an unsolved exercise notebook runs every cell: each check shows its box
    (HTML and text, no error output, no traceback) and records "not attempted"."""
    from nbclient import NotebookClient

    results = tmp_path / "results.jsonl"
    monkeypatch.setenv(checks.RESULTS_ENV, str(results))
    nb = nbformat.read(ROOT / "exercises" / "01_rotations_and_transforms.ipynb", as_version=4)
    NotebookClient(nb, timeout=300, kernel_name="python3", allow_errors=False).execute()
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert all(c.execution_count for c in code)
    boxes = [
        o
        for c in code
        for o in c.outputs
        if "NOT ATTEMPTED" in o.get("data", {}).get("text/plain", "")
    ]
    assert len(boxes) == 3 and all("text/html" in o["data"] for o in boxes)
    assert all(o["output_type"] != "error" for c in code for o in c.outputs)
    status = [json.loads(line)["status"] for line in results.read_text().splitlines()]
    assert status == ["not attempted"] * 3
