"""``labkit grade --cluster/--scheduler``: the worker gets the notebook's bytes, not its path."""

from pathlib import Path

import pytest

from labkit.executor import Where
from labkit.notebooks.gradebook import Submission, _grade_one, grade_submissions


def test_a_shipped_notebook_is_reported_under_its_own_path(tmp_path):
    path = tmp_path / "alice" / "03_inverse_kinematics_closed_form.ipynb"
    path.parent.mkdir()
    path.write_bytes(b"not a notebook")
    shipped = _grade_one((str(path), "03", 10.0, 0, path.read_bytes()))
    local = _grade_one((str(path), "03", 10.0, 0, None))
    assert "error" in local and shipped == local  # the copy's temporary path is not in it


@pytest.mark.slow
def test_grading_on_a_local_cluster_ships_the_bytes(tmp_path):
    path = tmp_path / "bob" / "03_inverse_kinematics_closed_form.ipynb"
    path.parent.mkdir()
    path.write_bytes(b"{ torn")
    sub = Submission("bob", path, "03")
    (rec,) = grade_submissions([sub], tmp_path / "out", where=Where(cluster=1))
    assert str(path) in rec["error"] and rec["student"] == "bob"
    assert Path(tmp_path / "out" / "records" / "bob").is_dir()
