r"""The eye-to-hand position-only point servo, simulated: the configuration the PyBullet rig uses.

A camera fixed above the table sees a marker on the gripper (the tool point) and the target
(a pepper). The loop drives the marker's pixel onto the target's pixel and the marker's depth
onto the target's, with :class:`~labkit.servo.laws.PointServo`, holding the tool's
orientation; the commanded velocity is rotated into the base frame with the *believed*
``T_BC``. Depths come from ``depth='plane'`` -- the pixel's ray, through the believed
``T_BC``, meets the horizontal plane of known height (the target's, and the tool's from
forward kinematics) -- or ``'stereo'`` (a simulated pair, same baseline for both points) or
``'true'``.

:func:`look_then_move_error` is the open-loop alternative: one look, the target's pixel mapped
to the table through the believed ``T_BC``, the arm sent there. Its error is about the
calibration error; the closed loop's is not (``tests/servo/test_point.py`` shows both).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from labkit._validate import as_joints
from labkit.errors import ConfigurationError, UnreachableError
from labkit.kinematics.dh import inverse_transform, pose_from_rotation_translation, rot_y
from labkit.servo.laws import AdaptiveGain, PointServo
from labkit.servo.robot import joint_velocities_from_twist, orientation_hold
from labkit.servo.sim import DT, STEREO_BASELINE, Errors
from labkit.vision.camera import (
    PinholeCamera,
    intrinsics_matrix,
    look_at,
    normalised_from_pixel,
    pixel_from_normalised,
)

__all__ = [
    "PointScenario",
    "PointResult",
    "simulate_point_servo",
    "look_then_move_error",
    "POINT_DEPTH_MODES",
]

#: Where the point servo's depths come from.
POINT_DEPTH_MODES = ("plane", "stereo", "true")
#: Stop when the controller's image error is below this (px) and its depth error below
#: ``TOL_Z`` (m).
TOL_PX, TOL_Z = 0.2, 2e-4


@dataclass(frozen=True)
class PointScenario:
    """A fixed camera ``T_BC`` above the table, a target point ``p_target`` (base frame), the arm.

    The tool's orientation at the start is held; the goal is the tool point on the target.
    """

    arm: object
    camera: PinholeCamera
    T_BC: np.ndarray
    p_target: np.ndarray
    R_tool: np.ndarray

    @classmethod
    def default(cls):
        """Camera 0.6 m above the table looking down at the work area; a pepper at
        (0.35, 0.03, -0.38).
        """
        from labkit.kinematics import SEED_ARM as arm

        cam = PinholeCamera(intrinsics_matrix(600.0, 600.0, 320.0, 240.0), 640, 480)
        p = np.array([0.35, 0.03, -0.38])
        T_BC = look_at([0.42, -0.05, 0.20], p, up=[1.0, 0.0, 0.0])
        R_down = look_at([0, 0, 0], [0, 0, -1.0], up=[1.0, 0.0, 0.0])[:3, :3]
        return cls(arm, cam, T_BC, p, rot_y(np.radians(30.0))[:3, :3] @ R_down)

    def random_starts(self, n: int, seed: int = 0) -> np.ndarray:
        """``n`` start joints (n, 6): the tool 4-12 cm above the target and up to 6 cm beside it."""
        rng = np.random.default_rng(seed)
        off = np.column_stack([rng.uniform(-0.06, 0.06, (n, 2)), rng.uniform(0.04, 0.12, n)])
        T = pose_from_rotation_translation(
            np.broadcast_to(self.R_tool, (n, 3, 3)), self.p_target + off
        )
        q_ref = np.radians([0.0, 20.0, -10.0, 0.0, -35.0, 0.0])
        q, found = self.arm.ik_tool(T).nearest(q_ref)
        if not found.all():
            raise UnreachableError(
                f"{int((~found).sum())} of {n} point-servo starts are unreachable"
            )
        return q


@dataclass
class PointResult:
    """Trajectories (T + 1, B, ...) and outcome of :func:`simulate_point_servo`."""

    reason: np.ndarray
    iterations: np.ndarray
    uv: np.ndarray  # (T + 1, B, 2) marker pixel
    uv_target: np.ndarray  # (B, 2) target pixel as measured (the goal)
    error_px: np.ndarray  # (T + 1, B)
    error_m: np.ndarray  # (T + 1, B) true distance tool point - target

    def final(self, name: str) -> np.ndarray:
        a = getattr(self, name)
        return a[self.iterations, np.arange(a.shape[1])]


def _depth(cam_T, ray_uv, K, height):
    """Camera-frame depth Z of the point where the ray of pixel ``ray_uv`` (believed K) meets
    z_B = height.
    """
    xy1 = np.concatenate(
        [normalised_from_pixel(ray_uv, K), np.ones(ray_uv.shape[:-1] + (1,))], axis=-1
    )
    R, t = cam_T[:3, :3], cam_T[:3, 3]
    d_B = xy1 @ R.T  # direction with Z_C = 1
    lam = (height - t[2]) / d_B[..., 2]
    return lam  # = Z_C since the direction has unit camera-frame depth


def simulate_point_servo(
    scenario: PointScenario,
    q0,
    errors: Errors = Errors(),
    *,
    depth: str = "plane",
    gain=None,
    dt: float = DT,
    max_iter: int = 300,
    rot_gain: float = 4.0,
) -> PointResult:
    """Close the loop on the marker and target pixels; see the module docstring.

    Examples
    --------
    >>> import numpy as np
    >>> sc = PointScenario.default()
    >>> res = simulate_point_servo(sc, sc.random_starts(3, seed=0),
    ...                            Errors(extrinsic_m=0.01, extrinsic_deg=2.0))
    >>> res.reason.tolist(), bool(res.final("error_m").max() < 1e-3)
    (['converged', 'converged', 'converged'], True)
    """
    if depth not in POINT_DEPTH_MODES:
        raise ConfigurationError(f"depth must be one of {POINT_DEPTH_MODES}, got {depth!r}")
    arm = scenario.arm
    q = np.array(np.atleast_2d(as_joints(q0, name="q0")), np.float64)
    B = len(q)
    belief = errors.belief(scenario)
    K_hat, T_BC_hat = belief.K, belief.T_BC
    law = PointServo(K_hat, gain=AdaptiveGain(6.0, 3.0, 1.0) if gain is None else gain)
    rng = np.random.default_rng([errors.seed, 2])
    K, T_BC = scenario.camera.K, scenario.T_BC
    T_CB = inverse_transform(T_BC)

    def cam(p):
        return p @ T_CB[:3, :3].T + T_CB[:3, 3]

    def pix(P):
        return pixel_from_normalised(P[..., :2] / P[..., 2:], K)

    def measure(P_C, p_B_height):
        uv = pix(P_C) + errors.pixel_noise * rng.standard_normal(P_C.shape[:-1] + (2,))
        if depth == "plane":
            Z = _depth(T_BC_hat, uv, K_hat, p_B_height)
        elif depth == "stereo":
            disp = K[0, 0] * STEREO_BASELINE / P_C[..., 2] + errors.pixel_noise * np.sqrt(
                2
            ) * rng.standard_normal(P_C.shape[:-1])
            Z = K_hat[0, 0] * STEREO_BASELINE / disp
        else:
            Z = P_C[..., 2] * errors.depth
        return uv, Z

    Pt_C = cam(scenario.p_target)
    reason = np.full(B, "max_iterations", dtype=object)
    iters = np.full(B, max_iter)
    active = np.ones(B, bool)
    rec_uv, rec_px, rec_m = [], [], []
    uv_t = np.broadcast_to(pix(Pt_C), (B, 2))
    prev = None
    for k in range(max_iter + 1):
        T_07 = arm.fk_tool(q)
        p_07 = T_07[:, :3, 3]
        P_C = cam(p_07)
        uv_true = pix(P_C)
        uv_t_meas, Zt = measure(np.broadcast_to(Pt_C, (B, 3)), scenario.p_target[2])
        uv_m, Zm = measure(P_C, p_07[:, 2])
        if prev is not None and errors.drop_rate > 0:
            drop = rng.random(B) < errors.drop_rate
            uv_m, Zm, uv_t_meas, Zt = (
                np.where(drop[:, None], prev[0], uv_m),
                np.where(drop, prev[1], Zm),
                np.where(drop[:, None], prev[2], uv_t_meas),
                np.where(drop, prev[3], Zt),
            )
        prev = (uv_m, Zm, uv_t_meas, Zt)
        e_px_true = np.linalg.norm(uv_true - uv_t, axis=-1)
        e_m = np.linalg.norm(p_07 - scenario.p_target, axis=-1)
        for lst, val in ((rec_uv, uv_true), (rec_px, e_px_true), (rec_m, e_m)):
            lst.append(
                np.where(active.reshape((B,) + (1,) * (val.ndim - 1)), val, lst[-1])
                if lst
                else val.copy()
            )
        e = law.error(uv_m, uv_t_meas, Zm, Zt)
        done = (np.linalg.norm(uv_m - uv_t_meas, axis=-1) < TOL_PX) & (np.abs(e[:, 2]) < TOL_Z)
        w, h = scenario.camera.width, scenario.camera.height
        lost = (
            (P_C[:, 2] <= 0)
            | (uv_true[:, 0] < 0)
            | (uv_true[:, 0] > w - 1)
            | (uv_true[:, 1] < 0)
            | (uv_true[:, 1] > h - 1)
        )
        stop = np.where(
            done, "converged", np.where(lost, "lost_feature", np.where(e_m > 0.5, "diverged", ""))
        )
        newly = active & (stop != "")
        reason[newly], iters[newly] = stop[newly], k
        active &= ~newly
        if not active.any() or k == max_iter:
            break
        V_C = law.velocity(uv_m, uv_t_meas, Zm, Zt)
        v_B = V_C @ T_BC_hat[:3, :3].T
        w_B = orientation_hold(T_07[:, :3, :3], scenario.R_tool, rot_gain)
        qd = joint_velocities_from_twist(arm, q, np.concatenate([v_B, w_B], axis=-1), dt=dt)
        qd[~active] = 0.0
        q = q + qd * dt
    T = len(rec_uv) - 1
    return PointResult(
        reason.astype(str),
        np.minimum(iters, T),
        np.array(rec_uv),
        uv_t.copy(),
        np.array(rec_px),
        np.array(rec_m),
    )


def look_then_move_error(scenario: PointScenario, errors: Errors = Errors()) -> float:
    """Distance (m) between the target and where one look through the believed ``T_BC`` puts it.

    The target's pixel is mapped to the plane of its (known) height with the believed K and
    ``T_BC`` (:meth:`labkit.vision.PinholeCamera.plane_point_from_pixel`); an arm that then
    moves there exactly still misses by this much.
    """
    belief = errors.belief(scenario)
    cam_hat = PinholeCamera(belief.K, scenario.camera.width, scenario.camera.height)
    uv = scenario.camera.project_from_base(scenario.p_target, scenario.T_BC)
    p_hat = cam_hat.plane_point_from_pixel(uv, belief.T_BC, z=float(scenario.p_target[2]))
    return float(np.linalg.norm(p_hat - scenario.p_target))
