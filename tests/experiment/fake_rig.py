"""A rig factory for the runner's tests: no simulation, results a fixed function of the seed.

The runner builds its rigs with ``rig_factory(**keywords)`` (see
:func:`labkit.experiment.runner.bench_rig`). These fakes follow that contract; their behaviour is
set through environment variables so that spawned pool workers see it too:

- ``FAKE_RIG_RAISE_ON``: comma-separated trial indices whose ``run_trial`` raises;
- ``FAKE_RIG_ERROR_RESULT_ON``: trial indices that return an error result (``failure ==
  "error"`` with a traceback, as the rig does for a bug it catches itself);
- ``FAKE_RIG_SETUP_RAISES``: the set-up raises (a rig that cannot be calibrated);
- ``FAKE_RIG_LOG``: a file to which every trial run appends its index (one per line).
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from labkit.sim.task import TrialResult


class FakeRigBug(RuntimeError):
    """What a fake trial raises (a stand-in for a kit bug)."""


@dataclass(frozen=True)
class FakeSetup:
    T_BC: np.ndarray
    templates: object
    calibration_poses: int
    markers_seen: int
    reprojection_rms_px: float
    calibration_sim_s: float
    training_sim_s: float
    T_BC_error_mm: float
    T_BC_error_deg: float


@dataclass(frozen=True)
class FakeResult:
    """An error result as the rig makes it when it catches a bug itself (``traceback`` field)."""

    record: dict

    def to_json(self) -> dict:
        return dict(self.record)


def _trials(var: str) -> set[int]:
    return {int(v) for v in os.environ.get(var, "").split(",") if v.strip()}


def result_for(trial: int, seed: int, calibration_poses: int = 24) -> dict:
    """The fake's record of a trial: one pick in seven misses, fixed by the seed."""
    ok = seed % 7 != 0
    return dict(
        trial=trial,
        seed=seed,
        success=ok,
        failure=None if ok else "grasp_missed",
        move_to_target_s=5.0 + (seed % 100) / 100 if ok else None,
        target_to_station_s=3.0 + (seed % 10) / 10 if ok else None,
        detail="" if ok else "fingers closed on nothing",
        n_detections=3,
        target_kind="red_pepper",
        position_error_mm=float(seed % 13) / calibration_poses,
        sim_time_s=9.0,
        wall_time_s=0.001,
        states=["approach", "grasp"],
    )


class FakeRig:
    def __init__(self, *, setup, calibration_poses, template_views, setup_seed, faults, **kw):
        if setup is None and os.environ.get("FAKE_RIG_SETUP_RAISES"):
            raise FakeRigBug("the fake set-up cannot calibrate")
        self.calibration_poses = calibration_poses
        self.setup_result = setup or FakeSetup(
            T_BC=np.eye(4),
            templates={"views": template_views},
            calibration_poses=calibration_poses,
            markers_seen=calibration_poses,
            reprojection_rms_px=0.3,
            calibration_sim_s=2.0 * calibration_poses,
            training_sim_s=1.0,
            T_BC_error_mm=10.0 / calibration_poses,
            T_BC_error_deg=1.0 / calibration_poses,
        )
        self.closed = False

    def run_trial(self, seed: int, trial: int):
        log = os.environ.get("FAKE_RIG_LOG")
        if log:
            with open(log, "a") as fh:
                fh.write(f"{trial}\n")
        if trial in _trials("FAKE_RIG_RAISE_ON"):
            raise FakeRigBug(f"fake bug in trial {trial}")
        rec = result_for(trial, seed, self.calibration_poses)
        if trial not in _trials("FAKE_RIG_ERROR_RESULT_ON"):
            return TrialResult(**rec)
        rec.update(
            success=False,
            failure="error",
            move_to_target_s=None,
            target_to_station_s=None,
            detail="ZeroDivisionError: caught by the rig",
            traceback="Traceback (most recent call last):\n  ...\nZeroDivisionError\n",
        )
        return FakeResult(rec)

    def close(self) -> None:
        self.closed = True


def fake_rig(**kw) -> FakeRig:
    """The factory (module level, so pool workers can unpickle it)."""
    return FakeRig(**kw)
