"""labkit pick --processes: the pick as four processes on the bus, the same trial bit for bit."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

pytestmark = [pytest.mark.slow, pytest.mark.sim]

#: Seconds a run may take before the test calls it hung (each takes seconds).
RUN_TIMEOUT_S = 240
#: The fewest calibration views (the set-up phase is most of a run's time).
ARGS = ["pick", "--seed", "1", "--calibration-poses", "6", "--json"]


def _run(*extra: str) -> dict:
    r = subprocess.run(
        [sys.executable, "-m", "labkit", *ARGS, *extra],
        capture_output=True,
        text=True,
        timeout=RUN_TIMEOUT_S,
    )
    assert r.returncode == 0, r.stderr
    (doc,) = r.stdout.splitlines()  # exactly one JSON document: no child's output leaked
    out = json.loads(doc)
    out.pop("wall_time_s")
    return out


def test_processes_give_the_in_process_trial_bit_for_bit():
    one = _run()
    bus = _run("--processes")
    assert bus["n_detections"] > 0  # a pick that did something
    assert bus == one  # floats compared exactly: json's repr round-trips them


def test_processes_end_in_the_same_physical_state_bit_for_bit():
    from labkit.bus.pick import run_pick, world_digest
    from labkit.sim.bench.rig import BenchRig

    with BenchRig(calibration_poses=6) as rig:
        one = rig.run_trial(1).to_json()
        digest = world_digest(rig.world)
    bus, setup = run_pick(1, calibration_poses=6)
    assert bus["states"] == one["states"]  # every state at the same time
    assert setup["world_digest"] == digest  # every joint, finger and pepper to the last bit
