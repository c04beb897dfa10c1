"""``labkit grade`` with several notebooks, some of which cannot be read; ``labkit exercises``."""

import json
import subprocess
import sys

import pytest

from tests.notebooks.test_exercises import GOOD, IMPORTS, _student_notebook


@pytest.mark.slow
def test_one_bad_notebook_is_reported_and_the_others_are_graded(tmp_path):
    good = _student_notebook(
        tmp_path / "good.ipynb", [IMPORTS, GOOD, "checks.check_depth_error(depth_error)"]
    )
    (tmp_path / "garbage.ipynb").write_text("{ not json")
    (tmp_path / "v99.ipynb").write_text(json.dumps({"nbformat": 99, "cells": []}))
    out = tmp_path / "scores.json"
    names = [str(tmp_path / "garbage.ipynb"), str(good), str(tmp_path / "v99.ipynb")]
    run = subprocess.run(
        [sys.executable, "-m", "labkit", "grade", *names, "--json", str(out), "--timeout", "120"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 2
    errors = run.stderr.splitlines()
    assert len(errors) == 2 and "Traceback" not in run.stderr
    assert "garbage.ipynb is not valid JSON" in errors[0] and "not graded" in errors[0]
    assert "v99.ipynb has nbformat 99" in errors[1]
    assert "07.depth_error" in run.stdout and "total 1/1 (2 of 3 not graded)" in run.stdout
    rep = json.loads(out.read_text())
    assert (rep["score"], rep["max_score"]) == (1.0, 1.0)
    assert [r["notebook"] for r in rep["notebooks"]] == [str(good)]
    assert [r["notebook"] for r in rep["not_graded"]] == [names[0], names[2]]


def test_exercises_refuses_a_file_as_dest_before_writing(tmp_path):
    dest = tmp_path / "exercises"
    dest.write_text("a file")
    run = subprocess.run(
        [sys.executable, "-m", "labkit", "exercises", "--dest", str(dest)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert run.returncode == 2 and run.stdout == ""
    assert run.stderr == (
        f"labkit exercises: error: argument --dest: {dest} is a file, not a directory; "
        "give a directory path\n"
    )
    assert dest.read_text() == "a file"
