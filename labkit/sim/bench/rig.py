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

import time
from dataclasses import asdict, dataclass, field

import numpy as np

from labkit._validate import as_seed
from labkit.errors import ConfigurationError
from labkit.kinematics.rotations import angle_between
from labkit.sim.bench import DEFAULT_LAYOUT, BenchLayout, BenchWorld, RigIO
from labkit.sim.calibrate import self_calibrate, train_templates_in_rig
from labkit.sim.coordinator import Coordinator, Failure
from labkit.sim.perception import VisionSystem
from labkit.sim.produce import sample_layout

__all__ = ["Faults", "RigSetup", "TrialResult", "BenchRig", "SETTLE_AFTER_S"]

#: Produce settles this long after being laid, and the bin this long after the pick (s).
SETTLE_BEFORE_S = 0.3
SETTLE_AFTER_S = 0.5
#: Items in a scene: target peppers and distractors.
N_TARGETS = 3
N_DISTRACTORS = 1


@dataclass(frozen=True)
class Faults:
    """Conditions a class can vary. All zero is the nominal bench.

    Attributes
    ----------
    pixel_noise : float
        Standard deviation (grey levels) of Gaussian noise added to every camera image.
    calib_mm, calib_deg : float
        Size of an error added to the calibrated camera pose ``T_BC`` (a translation of this many mm
        and a tilt of this many degrees about a seeded random axis in the image plane, through the
        camera's centre), as if the camera had been bumped after calibration. At the bench's
        0.93 m, 1 degree of tilt moves the estimated table position by about 16 mm.
    focal_error : float
        Relative error of the focal length the controller believes (0.02 = 2 % too long).
    n_distractors : int or None
        Clutter: distractors per scene (default :data:`N_DISTRACTORS`).
    colour_shift_deg : float
        Hue shift (degrees) of every produce colour: produce that is not the colour the thresholds
        were set for (a riper or paler crop, other lighting).
    dropped_frames : float
        Probability that a camera frame does not arrive (seeded per trial).
    """

    pixel_noise: float = 0.0
    calib_mm: float = 0.0
    calib_deg: float = 0.0
    focal_error: float = 0.0
    n_distractors: int | None = None
    colour_shift_deg: float = 0.0
    dropped_frames: float = 0.0

    def __post_init__(self):
        for k in ("pixel_noise", "calib_mm", "calib_deg"):
            if getattr(self, k) < 0:
                raise ConfigurationError(f"fault {k} must be >= 0, got {getattr(self, k)}")
        if not -0.5 < self.focal_error < 0.5:
            raise ConfigurationError(f"focal_error must be within +-0.5, got {self.focal_error}")
        if self.n_distractors is not None and not 0 <= self.n_distractors <= 4:
            raise ConfigurationError(f"n_distractors must be 0..4, got {self.n_distractors}")
        if not 0.0 <= self.dropped_frames < 1.0:
            raise ConfigurationError(
                f"dropped_frames is a probability in [0, 1), got {self.dropped_frames}"
            )
        if not -180.0 <= self.colour_shift_deg <= 180.0:
            raise ConfigurationError(
                f"colour_shift_deg must be within +-180, got {self.colour_shift_deg}"
            )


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


@dataclass(frozen=True)
class TrialResult:
    """One scored trial (a row of ``trials.jsonl``)."""

    trial: int
    seed: int
    success: bool
    failure: str | None
    move_to_target_s: float | None
    target_to_station_s: float | None
    detail: str = ""
    n_detections: int = 0
    target_kind: str | None = None
    position_error_mm: float | None = None
    sim_time_s: float = 0.0
    wall_time_s: float = field(
        default=0.0, compare=False
    )  # the only field that varies between runs
    states: list = field(default_factory=list)

    def to_json(self) -> dict:
        d = asdict(self)
        return d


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
        Close the loop on the image before the grasp (see :class:`labkit.sim.coordinator.Coordinator`).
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
        self.io = RigIO(self.world)
        self.layout = layout
        self.faults = faults
        self.calibration_poses = int(calibration_poses)
        self.template_views = int(template_views)
        self.setup_seed = as_seed(setup_seed, "setup_seed")
        self.camera = self._controller_camera()
        self.setup_result = setup if setup is not None else self.setup()
        self.vision = self._vision()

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
        T_true = self.world.true_T_BC()
        return RigSetup(
            T_BC=run.T_BC,
            templates=templates,
            calibration_poses=self.calibration_poses,
            markers_seen=run.n_seen,
            reprojection_rms_px=run.calibration.reprojection_rms,
            calibration_sim_s=t_cal,
            training_sim_s=t_train,
            T_BC_error_mm=float(1000 * np.linalg.norm(run.T_BC[:3, 3] - T_true[:3, 3])),
            T_BC_error_deg=float(np.degrees(angle_between(run.T_BC[:3, :3], T_true[:3, :3]))),
        )

    def _vision(self) -> VisionSystem:
        T_BC = self.setup_result.T_BC.copy()
        f = self.faults
        if f.calib_mm or f.calib_deg:
            from labkit.kinematics.rotations import matrix_from_rotvec

            rng = np.random.default_rng([self.setup_seed, 7919])
            axis_t = rng.normal(size=3)
            axis_r = np.r_[rng.normal(size=2), 0.0]  # a tilt: about an axis in the image plane
            E = np.eye(4)
            E[:3, :3] = matrix_from_rotvec(
                axis_r / np.linalg.norm(axis_r) * np.radians(f.calib_deg)
            )
            E[:3, 3] = axis_t / np.linalg.norm(axis_t) * f.calib_mm / 1000.0
            T_BC = T_BC @ E  # in the camera's own frame: a camera bumped about its own centre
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

    def run_trial(self, seed: int, trial: int | None = None, recorder=None) -> TrialResult:
        """Lay scene ``seed``, pick once, score. The same seed gives the same result bit for bit."""
        t_wall = time.perf_counter()
        items = self.scene(seed)
        self.world.hue_shift_deg = self.faults.colour_shift_deg
        self.world.reset(items)
        if self.faults.dropped_frames > 0:
            self.world.drop_probability = self.faults.dropped_frames
            self.world.drop_rng = np.random.default_rng([int(seed), 3])
        if self.faults.pixel_noise > 0:
            noise_rng = np.random.default_rng([int(seed), 2])
            sigma = self.faults.pixel_noise
            self.world.image_filter = lambda img: np.clip(
                img + noise_rng.normal(0.0, sigma, img.shape), 0, 255
            ).astype(np.uint8)
        if recorder is not None:
            recorder.attach(self.world, self.io)
        self.io.wait(SETTLE_BEFORE_S)
        self.world.sleep_resting_items()
        t0 = self.io.time
        rep = Coordinator(self.io, self.vision, self.layout, closed_loop=self.closed_loop).pick()
        self.io.wait(SETTLE_AFTER_S)
        t_sim = self.io.time - t0
        # -- scoring from the ground truth -------------------------------------------------------
        in_bin = [i for i in range(len(items)) if self.world.in_bin(i)]
        targets_in = [i for i in in_bin if items[i].spec.target]
        failure = rep.failure.value if rep.failure else None
        success = rep.success and len(in_bin) == 1 and len(targets_in) == 1
        if rep.success and not success:
            if any(not items[i].spec.target for i in in_bin):
                failure = Failure.WRONG_OBJECT.value
            elif rep.t_grasped is not None and not in_bin:
                failure = Failure.DROPPED.value
            else:
                failure = Failure.NOT_DELIVERED.value
        pos_err = None
        if rep.target is not None:
            truth = np.array([[it.x, it.y] for it in items])
            pos_err = float(1000 * np.min(np.linalg.norm(truth - rep.target.position[:2], axis=1)))
        if recorder is not None:
            recorder.detach()
        return TrialResult(
            trial=int(seed if trial is None else trial),
            seed=int(seed),
            success=bool(success),
            failure=failure,
            move_to_target_s=rep.move_to_target_s,
            target_to_station_s=rep.target_to_station_s,
            detail=rep.detail,
            n_detections=rep.n_detections,
            target_kind=None
            if rep.target is None
            else rep.target.colour + "_" + str(rep.target.kind),
            position_error_mm=pos_err,
            sim_time_s=t_sim,
            wall_time_s=time.perf_counter() - t_wall,
            states=rep.states,
        )

    def close(self) -> None:
        self.world.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
