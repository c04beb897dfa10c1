"""One pick trial on the bench rig: set-up once, then lay a scene, pick, and score.

:class:`BenchRig` owns one simulated world (one PyBullet client). Its :meth:`BenchRig.setup`
runs the set-up phase (eye-to-hand calibration with the gripper's marker, template training);
:meth:`BenchRig.run_trial` lays the produce of a seeded scene, lets the coordinator pick, then
scores the trial from the ground truth (what is in the bin). The controller never sees the ground
truth; the scorer sees nothing else. In use (about 3 s of set-up, then a quarter of a second a
trial)::

    with BenchRig() as rig:
        result = rig.run_trial(seed=1)
        result.success, result.move_to_target_s, result.target_to_station_s
"""

from __future__ import annotations

import functools
import time
from dataclasses import dataclass

import numpy as np

from labkit._validate import as_seed
from labkit.kinematics.rotations import angle_between
from labkit.sim.bench.calibrate import self_calibrate, train_templates_in_rig
from labkit.sim.bench.coordinator import Coordinator
from labkit.sim.bench.faults import N_DISTRACTORS, Faults
from labkit.sim.bench.layout import DEFAULT_LAYOUT, BenchLayout
from labkit.sim.bench.perception import VisionSystem
from labkit.sim.bench.world import BenchWorld, RigIO
from labkit.sim.produce import sample_layout
from labkit.sim.task import TrialResult, error_result, score, scored_result

__all__ = ["RigSetup", "BenchRig", "SETTLE_AFTER_S"]

#: Produce settles this long after being laid, and the bin this long after the pick (s).
SETTLE_BEFORE_S = 0.3
SETTLE_AFTER_S = 0.5
#: Target peppers in a scene (the distractors: :data:`labkit.sim.bench.faults.N_DISTRACTORS`).
N_TARGETS = 3


@dataclass(frozen=True)
class RigSetup:
    """What the set-up phase produced, shared by all trials of an experiment (picklable)."""

    T_BC: np.ndarray
    templates: object
    calibration_poses: int
    markers_seen: int
    reprojection_rms_px: float
    calibration_sim_s: float
    training_sim_s: float
    #: Scored against the truth after the fact (report only; the controller never sees these).
    T_BC_error_mm: float
    T_BC_error_deg: float


class BenchRig:
    """The bench picking rig: one world, its I/O, a controller set up by calibration.

    Parameters
    ----------
    calibration_poses : int
        Marker views for the eye-to-hand calibration.
    template_views : int
        Example views per class for template training.
    setup_seed : int
        Seed of the set-up phase (calibration poses, training layouts).
    faults : Faults
    setup : RigSetup, optional
        Reuse a set-up (every worker of an experiment gets the same one).
    layout : BenchLayout
    closed_loop : bool
        Close the loop on the image before the grasp (see
        :class:`labkit.sim.bench.coordinator.Coordinator`).
    gui : bool
    """

    def __init__(
        self,
        calibration_poses: int = 16,
        template_views: int = 4,
        setup_seed: int = 0,
        faults: Faults = Faults(),
        setup: RigSetup | None = None,
        layout: BenchLayout = DEFAULT_LAYOUT,
        closed_loop: bool = False,
        gui: bool = False,
    ):
        self.closed_loop = bool(closed_loop)
        self.world = BenchWorld(layout=layout, gui=gui)
        try:  # a set-up that fails must not leave the world (its client, its temp dir) behind
            self.io = RigIO(self.world)
            self.layout = layout
            self.faults = faults
            self.calibration_poses = int(calibration_poses)
            self.template_views = int(template_views)
            self.setup_seed = as_seed(setup_seed, "setup_seed")
            self.camera = self._controller_camera()
            self.setup_result = setup if setup is not None else self.setup()
            self.vision = self._vision()
        except BaseException:
            self.world.close()
            raise

    # -- set-up ---------------------------------------------------------------------------------
    def _controller_camera(self):
        cam = self.layout.datasheet_camera()
        if self.faults.focal_error:
            K = cam.K.copy()
            K[0, 0] *= 1 + self.faults.focal_error
            K[1, 1] *= 1 + self.faults.focal_error
            cam = type(cam)(K, cam.width, cam.height, cam.dist)
        return cam

    def setup(self) -> RigSetup:
        """Calibrate the camera with the marker and train the templates (the set-up phase)."""
        self.world.reset()
        self.io.wait(0.1)
        t0 = self.io.time
        run = self_calibrate(
            self.io, self.camera, self.layout, self.calibration_poses, seed=self.setup_seed
        )
        t_cal = self.io.time - t0
        templates, t_train, _ = train_templates_in_rig(
            self.world, self.io, self.template_views, seed=self.setup_seed
        )
        T_BC_true = self.world.true_T_BC()
        return RigSetup(
            T_BC=run.T_BC,
            templates=templates,
            calibration_poses=self.calibration_poses,
            markers_seen=run.n_seen,
            reprojection_rms_px=run.calibration.reprojection_rms,
            calibration_sim_s=t_cal,
            training_sim_s=t_train,
            T_BC_error_mm=float(1000 * np.linalg.norm(run.T_BC[:3, 3] - T_BC_true[:3, 3])),
            T_BC_error_deg=float(np.degrees(angle_between(run.T_BC[:3, :3], T_BC_true[:3, :3]))),
        )

    def _vision(self) -> VisionSystem:
        T_BC = self.setup_result.T_BC.copy()
        f = self.faults
        if f.calib_mm or f.calib_deg:
            from labkit.kinematics.rotations import matrix_from_rotvec

            rng = np.random.default_rng([self.setup_seed, 7919])
            axis_t = rng.normal(size=3)
            axis_r = np.r_[rng.normal(size=2), 0.0]  # a tilt: about an axis in the image plane
            dT_C = np.eye(4)
            dT_C[:3, :3] = matrix_from_rotvec(
                axis_r / np.linalg.norm(axis_r) * np.radians(f.calib_deg)
            )
            dT_C[:3, 3] = axis_t / np.linalg.norm(axis_t) * f.calib_mm / 1000.0
            T_BC = T_BC @ dT_C  # in the camera's own frame: a camera bumped about its own centre
        return VisionSystem(
            self.camera,
            T_BC,
            self.layout.table_z,
            self.layout.pick_area,
            self.setup_result.templates,
        )

    # -- trials ---------------------------------------------------------------------------------
    def scene(self, seed: int):
        rng = np.random.default_rng([as_seed(seed), 1])
        n_d = N_DISTRACTORS if self.faults.n_distractors is None else self.faults.n_distractors
        return sample_layout(rng, self.layout.pick_area, N_TARGETS, n_d)

    def run_trial(
        self, seed: int, trial: int | None = None, recorder=None, coordinator=None
    ) -> TrialResult:
        """Lay scene ``seed``, pick once, score. The same seed gives the same result bit for bit.

        Parameters
        ----------
        seed : int
            The scene's seed (and the seed of its faults' random draws).
        trial : int, optional
            The trial's number in an experiment (default: the seed).
        recorder : labkit.sim.record.Recorder, optional
        coordinator : callable, optional
            ``coordinator(io, vision, layout)`` makes the state machine that picks
            (:class:`labkit.sim.task.StateMachine`; default :class:`Coordinator`, closed loop if
            the rig is). It gets only the rig's I/O, the vision system and the layout.

        Returns
        -------
        TrialResult
            Scored by :func:`labkit.sim.task.score` from the world's truth. A trial that raised
            anything but a physical impossibility has failure ``"error"`` and the traceback.
        """
        t_wall = time.perf_counter()
        items = self.scene(seed)
        if coordinator is None:
            coordinator = functools.partial(Coordinator, closed_loop=self.closed_loop)
        self.world.reset(items, faults=self.faults.for_world(seed))
        if recorder is not None:
            recorder.attach(self.world, self.io)
        try:
            self.io.wait(SETTLE_BEFORE_S)
            self.world.sleep_resting_items()
            t0 = self.io.time
            rep = coordinator(self.io, self.vision, self.layout).run()
            self.io.wait(SETTLE_AFTER_S)
            t_sim = self.io.time - t0
            # -- scoring from the ground truth ---------------------------------------------------
            outcome = score(self.world.truth(), rep)
            pos_err = None
            if rep.target is not None:
                truth = np.array([[it.x, it.y] for it in items])
                pos_err = float(
                    1000 * np.min(np.linalg.norm(truth - rep.target.position[:2], axis=1))
                )
            kind = None if rep.target is None else f"{rep.target.colour}_{rep.target.kind}"
            result = scored_result(
                seed,
                trial,
                rep,
                outcome,
                target_kind=kind,
                position_error_mm=pos_err,
                sim_time_s=t_sim,
                wall_time_s=time.perf_counter() - t_wall,
            )
        except Exception as exc:  # noqa: BLE001 - a bug outside the coordinator: recorded, not hidden
            result = error_result(seed, trial, exc, time.perf_counter() - t_wall)
        finally:
            if recorder is not None:
                recorder.detach()
        return result

    def close(self) -> None:
        self.world.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
