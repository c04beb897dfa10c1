"""Marks for the simulation tests: ``sim`` on every test that starts PyBullet, by file.

Every test file under tests/sim starts PyBullet unless it is listed in :data:`PYBULLET_FREE`
(``tests/sim/test_layout_imports.py`` checks that those really do not load it). Select with
``pytest -m sim`` / ``-m "not sim"``; the slow ones also carry ``slow`` (``-m "not slow"``).
"""

from pathlib import Path

import pytest

HERE = Path(__file__).parent
#: Test files of tests/sim that never load PyBullet (the scorer, the planner, layouts, faults).
PYBULLET_FREE = (
    "test_task.py",
    "test_cli.py",
    "test_layout_imports.py",
    "bench/test_controller.py",
    "bench/test_faults.py",
    "greenhouse/test_vision.py",
)


def pytest_collection_modifyitems(config, items):
    free = {(HERE / p).resolve() for p in PYBULLET_FREE}
    for item in items:
        path = Path(str(item.fspath)).resolve()
        if HERE in path.parents and path not in free:
            item.add_marker(pytest.mark.sim)
