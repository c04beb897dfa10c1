"""``labkit grade`` with several notebooks, some of which cannot be read; ``labkit exercises``."""

import json
import subprocess
import sys

import pytest

from tests.notebooks.test_exercises import GOOD, IMPORTS, _student_notebook


@pytest.mark.slow
def test_one_bad_notebook_is_reported_and_the_others_are_graded(tmp_path):
    good = _student_notebook(
        tmp_path / "07_good.ipynb", [IMPORTS, GOOD, "checks.check_depth_error(depth_error)"]
    )
    (tmp_path / "garbage.ipynb").write_text("{ not json")
    (tmp_path / "v99.ipynb").write_text(json.dumps({"nbformat": 99, "cells": []}))
    names = [str(tmp_path / "garbage.ipynb"), str(good), str(tmp_path / "v99.ipynb")]
    run = subprocess.run(
        [sys.executable, "-m", "labkit", "grade", *names, "--json", "--timeout", "120"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 2
    errors = run.stderr.splitlines()
    assert len(errors) == 2 and "Traceback" not in run.stderr
    assert "garbage.ipynb is not valid JSON" in errors[0] and "not graded" in errors[0]
    assert "v99.ipynb has nbformat 99" in errors[1]
    rep = json.loads(run.stdout)
    # the kit's notebook 07 has two exercises: the one the student left out scores 0 of 1
    assert (rep["score"], rep["max_score"]) == (1.0, 2.0)
    assert [r["path"] for r in rep["records"] if "report" in r] == [str(good)]
    assert [r["path"] for r in rep["not_graded"]] == [names[0], names[2]]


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
