"""The layouts, the fault registry, the checks and the views load without PyBullet."""

import subprocess
import sys

import pytest

#: What checks and 3D views import instead of the worlds (pybullet-free by contract).
PYBULLET_FREE = (
    "labkit.sim",
    "labkit.sim.task",
    "labkit.sim.produce",
    "labkit.sim.record",
    "labkit.sim.bench",
    "labkit.sim.bench.layout",
    "labkit.sim.bench.faults",
    "labkit.sim.bench.gripper",
    "labkit.sim.bench.coordinator",
    "labkit.sim.greenhouse",
    "labkit.sim.greenhouse.layout",
    "labkit.sim.greenhouse.control",
    "labkit.checks",
    "labkit.viz",
    "labkit.viz.meshcat_views",
    "labkit.experiment.sweep",
)


def _loads_pybullet(modules) -> bool:
    code = (
        f"import importlib, sys\nfor m in {list(modules)!r}:\n    importlib.import_module(m)\n"
        "sys.exit(1 if 'pybullet' in sys.modules else 0)\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode in (0, 1), r.stderr
    return r.returncode == 1


def test_layouts_checks_and_views_do_not_import_pybullet():
    assert not _loads_pybullet(PYBULLET_FREE)


@pytest.mark.slow
@pytest.mark.parametrize("world", ["labkit.sim.bench.world", "labkit.sim.greenhouse.world"])
def test_the_probe_sees_a_world_load_pybullet(world):
    """The probe can fail: a world does import PyBullet."""
    assert _loads_pybullet([world])


@pytest.mark.slow
def test_the_test_files_not_marked_sim_run_without_pybullet():
    """tests/sim/conftest.py leaves these unmarked: running them must not load PyBullet."""
    from pathlib import Path

    from tests.sim.conftest import PYBULLET_FREE

    here = Path(__file__).parent
    files = [str(here / p) for p in PYBULLET_FREE if p != Path(__file__).name]
    code = (
        "import sys, pytest\n"
        f"rc = pytest.main({files!r} + ['-q', '-p', 'no:cacheprovider', '-o', 'addopts='])\n"
        "sys.exit(3 if 'pybullet' in sys.modules else int(rc))\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
