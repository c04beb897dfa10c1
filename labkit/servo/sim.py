r"""A kinematic servo loop (no physics): the world, the errors the controller does not know,
the result.

Each iteration of :func:`simulate`:

1. the *world* places the target points with the true camera pose and projects them with
   the true K (``T_BC`` fixed for eye-to-hand, ``fk_tool(q) @ T_7C`` for eye-in-hand);
2. the controller *measures* them: pixel noise, dropped frames (the last image is used
   again), depths with a scale error or from a simulated stereo pair;
3. the law (built with the controller's wrong K, depth and target model, see
   :func:`make_law`) returns a camera twist; :mod:`labkit.servo.robot` maps it to joint
   velocities through the controller's wrong extrinsics;
4. the joints integrate :math:`q \leftarrow q + \dot q\,\Delta t`.

It stops, per start, with a ``reason``:

==================  ======================================================================
``converged``       image error < ``tol_px`` AND tool pose error < ``tol_m`` and ``tol_deg``
``lost_feature``    a point left the image or went behind the camera
``local_minimum``   the errors (pixels, position, rotation) stalled: none changed by more
                    than ``STALL_FRACTION`` (up or down) over the last ``STALL_WINDOW``
                    iterations while above the tolerances -- the classic IBVS local minimum,
                    or a noise floor above the tolerance
``joint_limit``     the same stall with a joint held at its limit
``singularity``     the same stall with the arm at a singularity (smallest singular value of
                    the Jacobian below :data:`~labkit.servo.robot.SINGULAR_VALUE_THRESHOLD` / 2):
                    the damping absorbs the commanded twist
``diverged``        the tool went more than ``DIVERGED_M`` from its goal, or non-finite values
``max_iterations``  none of the above within ``max_iter`` iterations
==================  ======================================================================

Shapes: ``B`` starts run as one batch; trajectories are ``(T + 1, B, ...)`` (entries after a
start stopped repeat its last value).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from labkit._validate import as_joints
from labkit.errors import ConfigurationError, UnreachableError
from labkit.kinematics.dh import inverse_transform, pose_from_rotation_translation
from labkit.kinematics.rotations import angle_between, matrix_from_rotvec
from labkit.servo.features import square_target
from labkit.servo.laws import (
    IBVS,
    PBVS,
    AdaptiveGain,
    DirectMapping,
    Switching,
    pixel_error,
)
from labkit.servo.robot import (
    CONFIGURATIONS,
    LIMIT_MARGIN,
    SINGULAR_VALUE_THRESHOLD,
    joint_velocities_from_twist,
    tool_twist_from_camera_twist,
)
from labkit.vision.camera import PinholeCamera, intrinsics_matrix, look_at, pixel_from_normalised

__all__ = [
    "DT",
    "MAX_ITER",
    "TOL_PX",
    "TOL_M",
    "TOL_DEG",
    "STALL_WINDOW",
    "STALL_FRACTION",
    "DIVERGED_M",
    "LAWS",
    "FIXED_POSES",
    "Scenario",
    "Errors",
    "Belief",
    "ServoResult",
    "make_law",
    "simulate",
    "random_starts",
    "start_with_pixel_error",
    "perturb_pose",
]

#: Control period, s (a 25 Hz camera).
DT = 0.04
#: Iterations before a run is given up as ``'max_iterations'``.
MAX_ITER = 400
#: Convergence: largest feature error in pixels, tool position (m) and orientation (deg) errors.
TOL_PX, TOL_M, TOL_DEG = 0.5, 1e-3, 0.5
#: A stall: no error fell by this fraction over this many iterations.
STALL_WINDOW, STALL_FRACTION = 40, 0.05
#: A tool this far (m) from its goal has diverged.
DIVERGED_M = 0.5
#: Baseline (m) of the simulated stereo pair used by ``depth='stereo'``.
STEREO_BASELINE = 0.06
#: The laws :func:`make_law` builds.
LAWS = ("ibvs", "pbvs", "direct", "switching")
_MIN_Z = 1e-3


#: The fixed poses each configuration needs: the camera's mount and the target's.
FIXED_POSES = {"eye_in_hand": ("T_7C", "T_BO"), "eye_to_hand": ("T_BC", "T_7O")}


@dataclass(frozen=True)
class Scenario:
    """The world: the arm, the true camera and where it is, the target, and the goal.

    Each configuration fixes two poses (:data:`FIXED_POSES`); the other two are ``None``. Every
    pose name is the pose of its second frame in its first: B the base (frame 0 of the arm), 7
    the tool, C the camera, O the target.

    Attributes
    ----------
    arm : labkit.kinematics.Arm
    camera : PinholeCamera
        The true camera (no distortion: pixels are taken as undistorted).
    configuration : {'eye_in_hand', 'eye_to_hand'}
    model : ndarray (N, 3)
        Target points in the target frame O.
    q_goal : ndarray (6,)
        Joints at the goal; the desired pixels are the true image there.
    T_7C : ndarray (4, 4) or None
        Eye-in-hand: the camera on the tool.
    T_BO : ndarray (4, 4) or None
        Eye-in-hand: the target on the table, in the base.
    T_BC : ndarray (4, 4) or None
        Eye-to-hand: the camera fixed in the base.
    T_7O : ndarray (4, 4) or None
        Eye-to-hand: the target (a plate) on the tool.
    """

    arm: object
    camera: PinholeCamera
    configuration: str
    model: np.ndarray
    q_goal: np.ndarray
    T_7C: np.ndarray | None = None
    T_BO: np.ndarray | None = None
    T_BC: np.ndarray | None = None
    T_7O: np.ndarray | None = None

    def __post_init__(self):
        if self.configuration not in CONFIGURATIONS:
            raise ConfigurationError(
                f"configuration must be one of {CONFIGURATIONS}, got {self.configuration!r}"
            )
        need = FIXED_POSES[self.configuration]
        given = tuple(
            n for names in FIXED_POSES.values() for n in names if getattr(self, n) is not None
        )
        if set(given) != set(need):
            raise ConfigurationError(
                f"an {self.configuration} scenario fixes exactly {need[0]} and {need[1]}, got "
                f"{', '.join(given) or 'none'}"
            )

    @classmethod
    def eye_in_hand(cls, side: float = 0.05, depth: float = 0.3):
        """A camera on the tool looking down at a ``side`` m square on the table, ``depth`` m
        above it at the goal.
        """
        from labkit.kinematics import SEED_ARM as arm

        cam = PinholeCamera(intrinsics_matrix(600.0, 600.0, 320.0, 240.0), 640, 480)
        T_7C = pose_from_rotation_translation(
            np.eye(3), [0.0, 0.06, -0.02]
        )  # beside the gripper, looking along it
        centre = np.array([0.38, 0.05, -0.42])
        T_BO = pose_from_rotation_translation(np.eye(3), centre)
        T_BC = look_at(centre + [0.0, 0.0, depth], centre, up=[1.0, 0.0, 0.0])
        q_goal = _goal_joints(arm, T_BC @ inverse_transform(T_7C))
        return cls(arm, cam, "eye_in_hand", square_target(side), q_goal, T_7C=T_7C, T_BO=T_BO)

    @classmethod
    def eye_to_hand(cls, side: float = 0.08, depth: float = 0.42):
        """A camera fixed above the table, facing a ``side`` m square plate on the tool from
        ``depth`` m.

        At the goal the tool points down, tilted 30 deg towards the base (which keeps the
        wrist away from its q5 = 0 singularity), and the camera looks along the tool axis.
        """
        from labkit.kinematics import SEED_ARM as arm
        from labkit.kinematics.dh import rot_y

        cam = PinholeCamera(intrinsics_matrix(600.0, 600.0, 320.0, 240.0), 640, 480)
        T_7O = pose_from_rotation_translation(
            np.eye(3), [0.0, 0.0, -0.03]
        )  # plate just above the tool point
        R_down = look_at([0, 0, 0], [0, 0, -1.0], up=[1.0, 0.0, 0.0])[:3, :3]
        T_07 = pose_from_rotation_translation(
            rot_y(np.radians(30.0))[:3, :3] @ R_down, [0.35, 0.03, -0.15]
        )
        q_goal = _goal_joints(arm, T_07)
        plate = (T_07 @ T_7O)[:3, 3]
        T_BC = look_at(plate - depth * T_07[:3, 2], plate, up=[1.0, 0.0, 0.0])
        return cls(arm, cam, "eye_to_hand", square_target(side), q_goal, T_BC=T_BC, T_7O=T_7O)

    # -- the world ------------------------------------------------------------------------------
    def camera_pose(self, q, belief: "Belief | None" = None) -> np.ndarray:
        """``T_BC`` (..., 4, 4) at joints q: the truth, or what ``belief`` holds of the camera's
        mount (``T_07(q) @ T_7C`` eye-in-hand, ``T_BC`` eye-to-hand)."""
        mount = self if belief is None else belief
        if self.configuration == "eye_in_hand":
            return self.arm.fk_tool(q) @ mount.T_7C
        return np.broadcast_to(mount.T_BC, np.shape(q)[:-1] + (4, 4))

    def points_in_camera(self, q) -> np.ndarray:
        """The target points in the true camera frame, (..., N, 3)."""
        P_O = np.concatenate([self.model, np.ones((len(self.model), 1))], axis=-1)
        if self.configuration == "eye_in_hand":
            T_CO = inverse_transform(self.camera_pose(q)) @ self.T_BO
        else:
            T_CO = inverse_transform(self.T_BC) @ self.arm.fk_tool(q) @ self.T_7O
        return np.einsum("...ij,nj->...ni", T_CO[..., :3, :], P_O)

    def pixels(self, P_C, K=None) -> np.ndarray:
        """Pixels (..., N, 2) of camera points, without the behind-the-camera check (see
        :meth:`visible`).
        """
        K = self.camera.K if K is None else K
        Z = np.maximum(P_C[..., 2], _MIN_Z)
        x, y = P_C[..., 0] / Z, P_C[..., 1] / Z
        return pixel_from_normalised(np.stack([x, y], axis=-1), K)

    def visible(self, P_C, uv, margin: float = 0.0) -> np.ndarray:
        """True where a point is in front of the camera and inside the image (..., N)."""
        w, h = self.camera.width, self.camera.height
        return (
            (P_C[..., 2] > _MIN_Z)
            & (uv[..., 0] >= margin)
            & (uv[..., 0] <= w - 1 - margin)
            & (uv[..., 1] >= margin)
            & (uv[..., 1] <= h - 1 - margin)
        )

    @property
    def uv_star(self) -> np.ndarray:
        """The desired pixels (N, 2): the true image at the goal."""
        return self.pixels(self.points_in_camera(self.q_goal))

    @property
    def Z_star(self) -> np.ndarray:
        """The true depths (N,) at the goal."""
        return self.points_in_camera(self.q_goal)[..., 2]


def _goal_joints(arm, T_07) -> np.ndarray:
    q_ref = np.radians([0.0, 40.0, 120.0, 0.0, 60.0, 0.0])
    return arm.ik_nearest(T_07, q_ref, tool=True)


# -- errors ----------------------------------------------------------------------------------
@dataclass(frozen=True)
class Errors:
    """What the controller gets wrong; zeros (and ``depth=1``) is the nominal case.

    Attributes
    ----------
    focal : float
        Relative focal-length error: the controller uses ``(1 + focal) fx`` and ``(1 + focal) fy``.
    principal_point : float
        Principal-point error, pixels (added to cx and cy).
    depth : float
        Depth scale error: measured depths, Z*, and the target model PBVS uses are multiplied by it.
    pixel_noise : float
        Standard deviation of Gaussian noise on every measured pixel coordinate.
    extrinsic_m, extrinsic_deg : float
        Error in the camera's mount ``T_7C`` / ``T_BC``: a translation of this length and a
        rotation of this angle, about seeded random directions.
    drop_rate : float
        Probability that a frame is lost (the controller reuses the previous one).
    seed : int
        Seeds the noise, the drops and the extrinsic error directions.
    """

    focal: float = 0.0
    principal_point: float = 0.0
    depth: float = 1.0
    pixel_noise: float = 0.0
    extrinsic_m: float = 0.0
    extrinsic_deg: float = 0.0
    drop_rate: float = 0.0
    seed: int = 0

    def __post_init__(self):
        if not self.focal > -1 or not self.depth > 0:
            raise ConfigurationError(
                f"need focal error > -1 and depth factor > 0, got {self.focal}, {self.depth}"
            )
        if self.pixel_noise < 0 or not 0 <= self.drop_rate < 1:
            raise ConfigurationError("pixel_noise must be >= 0 px and drop_rate in [0, 1)")

    def belief(self, scenario) -> "Belief":
        """The controller's (wrong) intrinsics, camera mount and depth scale.

        ``scenario`` is a :class:`Scenario` or anything with a ``camera`` and the camera's
        mount, ``T_7C`` or ``T_BC`` (a :class:`~labkit.servo.point.PointScenario`); the same
        seeded error moves whichever mount it has."""
        K = scenario.camera.K.copy()
        K[0, 0] *= 1 + self.focal
        K[1, 1] *= 1 + self.focal
        K[:2, 2] += self.principal_point
        rng = np.random.default_rng([self.seed, 1])
        a, b = rng.normal(size=3), rng.normal(size=3)
        dT = pose_from_rotation_translation(
            matrix_from_rotvec(np.radians(self.extrinsic_deg) * a / np.linalg.norm(a)),
            self.extrinsic_m * b / np.linalg.norm(b),
        )
        T_7C, T_BC = getattr(scenario, "T_7C", None), getattr(scenario, "T_BC", None)
        return Belief(
            K,
            float(self.depth),
            T_7C=None if T_7C is None else T_7C @ dT,
            T_BC=None if T_BC is None else T_BC @ dT,
        )


@dataclass(frozen=True)
class Belief:
    """The controller's intrinsics ``K``, depth scale and camera mount: ``T_7C`` (eye-in-hand)
    or ``T_BC`` (eye-to-hand), the other ``None``."""

    K: np.ndarray
    depth: float = 1.0
    T_7C: np.ndarray | None = None
    T_BC: np.ndarray | None = None


def make_law(
    name: str,
    scenario: Scenario,
    errors: Errors = Errors(),
    gain=None,
    depth: str = "true",
    switch_px: float = 40.0,
):
    """Build law ``name`` (one of :data:`LAWS`) with what the controller believes.

    ``gain`` defaults to :class:`~labkit.servo.laws.AdaptiveGain`; ``depth`` is IBVS's depth
    mode (also the near law of ``'switching'``). The direct mapping's G is calibrated once at
    the goal with the believed K and Z*.
    """
    if name not in LAWS:
        raise ConfigurationError(f"law must be one of {LAWS}, got {name!r}")
    b = errors.belief(scenario)
    gain = AdaptiveGain() if gain is None else gain
    Z_star = scenario.Z_star * b.depth
    if name == "ibvs":
        return IBVS(b.K, Z_star, depth=depth, gain=gain)
    if name == "pbvs":
        return PBVS(b.K, scenario.model * b.depth, gain=gain)
    if name == "direct":
        return DirectMapping.from_goal(b.K, scenario.uv_star, Z_star, gain=gain)
    return Switching(
        PBVS(b.K, scenario.model * b.depth, gain=gain),
        IBVS(b.K, Z_star, depth=depth, gain=gain),
        switch_px=switch_px,
    )


# -- results ---------------------------------------------------------------------------------
@dataclass
class ServoResult:
    """Per-iteration trajectories of a batch of B runs and why each stopped.

    Attributes
    ----------
    reason : ndarray of str (B,)
    iterations : ndarray of int (B,)
        Iterations run (control steps taken) before stopping.
    uv : ndarray (T + 1, B, N, 2)
        True (noise-free) feature pixels.
    error_px, error_m, error_deg : ndarray (T + 1, B)
        Largest pixel error, tool position error (m), tool orientation error (deg).
    twist : ndarray (T, B, 6)
        The law's camera twists.
    qdot, q : ndarray (T, B, 6), (T + 1, B, 6)
    uv_star : ndarray (N, 2)
    """

    reason: np.ndarray
    iterations: np.ndarray
    uv: np.ndarray
    error_px: np.ndarray
    error_m: np.ndarray
    error_deg: np.ndarray
    twist: np.ndarray
    qdot: np.ndarray
    q: np.ndarray
    uv_star: np.ndarray

    @property
    def converged(self) -> np.ndarray:
        return self.reason == "converged"

    def final(self, name: str) -> np.ndarray:
        """The last value (B,) of trajectory ``name`` for each run."""
        a = getattr(self, name)
        return a[self.iterations, np.arange(a.shape[1])]

    def first_below(self, tol_px: float = TOL_PX) -> np.ndarray:
        """First iteration (B,) at which the pixel error fell below ``tol_px``; -1 if never."""
        below = self.error_px < tol_px
        return np.where(below.any(axis=0), np.argmax(below, axis=0), -1)


def simulate(
    scenario: Scenario,
    law,
    q0,
    errors: Errors = Errors(),
    *,
    dt: float = DT,
    max_iter: int = MAX_ITER,
    tol_px: float = TOL_PX,
    tol_m: float = TOL_M,
    tol_deg: float = TOL_DEG,
) -> ServoResult:
    """Run ``law`` from joints ``q0`` (B, 6) or (6,) until each run stops; see the module docstring.

    Examples
    --------
    >>> import numpy as np
    >>> sc = Scenario.eye_in_hand()
    >>> q0 = random_starts(sc, 2, seed=0)
    >>> res = simulate(sc, make_law("ibvs", sc), q0)
    >>> res.reason.tolist()
    ['converged', 'converged']
    """
    arm = scenario.arm
    q = np.array(np.atleast_2d(as_joints(q0, name="q0")), np.float64)
    if not arm.within_limits(q).all():
        raise ConfigurationError("some start joints q0 lie outside the arm's limits")
    B = q.shape[0]
    belief = errors.belief(scenario)
    rng = np.random.default_rng([errors.seed, 2])
    uv_star = scenario.uv_star
    Z_star = scenario.Z_star
    T_07_goal = arm.fk_tool(scenario.q_goal)
    depth_mode = getattr(law, "depth", getattr(getattr(law, "near", None), "depth", "true"))
    law.reset()

    reason = np.full(B, "max_iterations", dtype=object)
    iters = np.full(B, max_iter)
    active = np.ones(B, bool)
    rec = {k: [] for k in ("uv", "px", "m", "deg", "twist", "qdot", "q")}
    uv_meas_prev = Z_prev = None
    for k in range(max_iter + 1):
        T_07 = arm.fk_tool(q)
        P_C = scenario.points_in_camera(q)
        uv = scenario.pixels(P_C)
        e_px = pixel_error(uv, uv_star)
        e_m = np.linalg.norm(T_07[:, :3, 3] - T_07_goal[:3, 3], axis=-1)
        e_deg = np.degrees(angle_between(T_07[:, :3, :3], T_07_goal[:3, :3]))
        for key, val in (("uv", uv), ("px", e_px), ("m", e_m), ("deg", e_deg), ("q", q)):
            rec[key].append(
                np.where(_bcast(active, val), val, rec[key][-1]) if rec[key] else val.copy()
            )
        # -- stop? --
        stop = np.full(B, "", dtype=object)
        stop[(e_px < tol_px) & (e_m < tol_m) & (e_deg < tol_deg)] = "converged"
        free = stop == ""
        lost = ~scenario.visible(P_C, uv).all(axis=-1)
        stop[free & lost] = "lost_feature"
        bad = ~np.isfinite(q).all(axis=-1) | (e_m > DIVERGED_M)
        stop[(stop == "") & bad] = "diverged"
        if k >= STALL_WINDOW:
            old = [np.asarray(rec[n][k - STALL_WINDOW]) for n in ("px", "m", "deg")]
            progress = (
                (e_px < (1 - STALL_FRACTION) * old[0])
                | (e_m < (1 - STALL_FRACTION) * old[1])
                | (e_deg < (1 - STALL_FRACTION) * old[2])
            )
            at_limit = (
                (q <= arm.q_min + LIMIT_MARGIN + 1e-3) | (q >= arm.q_max - LIMIT_MARGIN - 1e-3)
            ).any(axis=-1)
            growing = (
                (e_px > (1 + STALL_FRACTION) * old[0])
                | (e_m > (1 + STALL_FRACTION) * old[1])
                | (e_deg > (1 + STALL_FRACTION) * old[2])
            )
            stall = (stop == "") & ~progress & ~growing
            singular = (
                np.linalg.svd(arm.jacobian(q, tool=True), compute_uv=False)[:, -1]
                < SINGULAR_VALUE_THRESHOLD / 2
            )
            stop[stall & at_limit] = "joint_limit"
            stop[stall & ~at_limit & singular] = "singularity"
            stop[stall & ~at_limit & ~singular] = "local_minimum"
        newly = active & (stop != "")
        reason[newly] = stop[newly]
        iters[newly] = k
        active &= ~newly
        if not active.any() or k == max_iter:
            break
        # -- measure --
        uv_meas = uv + errors.pixel_noise * rng.standard_normal(uv.shape)
        if depth_mode == "stereo":
            f = scenario.camera.fx
            disp = f * STEREO_BASELINE / np.maximum(P_C[..., 2], _MIN_Z)
            disp = disp + errors.pixel_noise * np.sqrt(2.0) * rng.standard_normal(disp.shape)
            Z_meas = belief.K[0, 0] * STEREO_BASELINE / np.maximum(disp, 1e-3) * belief.depth
        else:
            Z_meas = np.maximum(P_C[..., 2], _MIN_Z) * belief.depth
        if uv_meas_prev is not None and errors.drop_rate > 0:
            drop = rng.random(B) < errors.drop_rate
            uv_meas = np.where(drop[:, None, None], uv_meas_prev, uv_meas)
            Z_meas = np.where(drop[:, None], Z_prev, Z_meas)
        uv_meas_prev, Z_prev = uv_meas, Z_meas
        # runs that stopped see their goal, so every law computes a zero twist for them
        uv_in = np.where(active[:, None, None], uv_meas, uv_star)
        Z_in = np.where(active[:, None], Z_meas, Z_star * belief.depth)
        v_c = law.twist(
            uv_in, uv_star, Z=Z_in
        )  # (N, 2): every law broadcasts the goal (PBVS solves its PnP once)
        T_BC_hat = scenario.camera_pose(q, belief)
        V = tool_twist_from_camera_twist(v_c, T_BC_hat, T_07[:, :3, 3], scenario.configuration)
        qd = joint_velocities_from_twist(arm, q, V, dt=dt)
        qd[~active] = 0.0
        q = q + qd * dt
        rec["twist"].append(np.where(active[:, None], v_c, 0.0))
        rec["qdot"].append(qd)
    T = len(rec["uv"]) - 1
    iters = np.minimum(iters, T)
    z6 = np.zeros((0, B, 6))
    return ServoResult(
        reason=reason.astype(str),
        iterations=iters,
        uv=np.array(rec["uv"]),
        error_px=np.array(rec["px"]),
        error_m=np.array(rec["m"]),
        error_deg=np.array(rec["deg"]),
        twist=np.array(rec["twist"]) if rec["twist"] else z6,
        qdot=np.array(rec["qdot"]) if rec["qdot"] else z6,
        q=np.array(rec["q"]),
        uv_star=uv_star,
    )


def _bcast(mask, val):
    return mask.reshape(mask.shape + (1,) * (np.ndim(val) - 1))


# -- starts ----------------------------------------------------------------------------------
def perturb_pose(n: int, seed, max_m=(0.06, 0.06, 0.08), max_deg: float = 25.0) -> np.ndarray:
    """``n`` small rigid motions (n, 4, 4): translations uniform in the box ``+-max_m`` and
    rotations by up to ``max_deg`` about uniformly random axes (seeded)."""
    rng = np.random.default_rng(seed)
    t = rng.uniform(-1.0, 1.0, size=(n, 3)) * np.asarray(max_m, np.float64)
    axis = rng.normal(size=(n, 3))
    axis /= np.linalg.norm(axis, axis=-1, keepdims=True)
    angle = np.radians(max_deg) * rng.uniform(0.0, 1.0, size=(n, 1))
    return pose_from_rotation_translation(matrix_from_rotvec(axis * angle), t)


def _joints_from_perturbation(scenario: Scenario, dT) -> tuple[np.ndarray, np.ndarray]:
    arm = scenario.arm
    T_07_goal = arm.fk_tool(scenario.q_goal)
    if scenario.configuration == "eye_in_hand":  # the camera about its goal pose, in its frame
        T_07 = T_07_goal @ scenario.T_7C @ dT @ inverse_transform(scenario.T_7C)
    else:  # the plate (tool) about its goal pose, in the tool frame
        T_07 = T_07_goal @ dT
    q, found = arm.ik_tool(T_07).nearest(scenario.q_goal)
    found &= arm.within_limits(q, tol=-LIMIT_MARGIN)
    P_C = scenario.points_in_camera(q)
    found &= scenario.visible(P_C, scenario.pixels(P_C), margin=10.0).all(axis=-1)
    return q, found


def random_starts(
    scenario: Scenario, n: int, seed: int = 0, max_m=(0.06, 0.06, 0.08), max_deg: float = 25.0
) -> np.ndarray:
    """``n`` start joints (n, 6) around the goal from which the target is seen (10 px inside
    the image) and that lie within the joint limits; seeded and deterministic.

    Raises :class:`~labkit.errors.UnreachableError` if too few perturbations are usable.
    """
    out, tries = [], 0
    rng = np.random.default_rng(seed)
    while sum(len(o) for o in out) < n and tries < 20:
        q, ok = _joints_from_perturbation(scenario, perturb_pose(4 * n, rng, max_m, max_deg))
        out.append(q[ok])
        tries += 1
    q = np.concatenate(out)[:n]
    if len(q) < n:
        raise UnreachableError(
            f"only {len(q)} of {n} random starts are reachable and see the target; "
            "shrink max_m / max_deg"
        )
    return q


def start_with_pixel_error(
    scenario: Scenario, error_px: float = 250.0, seed: int = 0, max_deg: float = 20.0
) -> np.ndarray:
    """Start joints (6,) whose largest feature error is ``error_px`` pixels (a scaled random
    motion).

    A random motion (translation and rotation of random directions) is scaled by bisection
    until the image error matches; raises if no scale reaches ``error_px`` with the target visible.
    """
    rng = np.random.default_rng(seed)
    for _ in range(50):
        dT0 = perturb_pose(1, rng, (0.2, 0.2, 0.1), max_deg)[0]
        w, t = _log(dT0)
        lo, hi = 0.0, 1.0
        q_hi, ok = _joints_from_perturbation(scenario, _exp(w * hi, t * hi)[None])
        if (
            not ok[0]
            or pixel_error(scenario.pixels(scenario.points_in_camera(q_hi[0])), scenario.uv_star)
            < error_px
        ):
            continue
        for _ in range(50):
            mid = 0.5 * (lo + hi)
            q_mid, ok = _joints_from_perturbation(scenario, _exp(w * mid, t * mid)[None])
            e = pixel_error(scenario.pixels(scenario.points_in_camera(q_mid[0])), scenario.uv_star)
            lo, hi = (mid, hi) if e < error_px else (lo, mid)
        q, ok = _joints_from_perturbation(scenario, _exp(w * hi, t * hi)[None])
        if ok[0]:
            return q[0]
    raise UnreachableError(
        f"found no reachable start with a {error_px} px error; try a smaller error"
    )


def _log(T):
    from labkit.kinematics.rotations import rotvec_from_matrix

    return rotvec_from_matrix(T[:3, :3]), T[:3, 3]


def _exp(w, t):
    return pose_from_rotation_translation(matrix_from_rotvec(w), t)
