"""Checks of notebook 06: the pinhole projection and the pixel-to-table ray-plane intersection."""

from __future__ import annotations

import numpy as np

from labkit.checks._core import Case, Mistake, close, exercise, run_check
from labkit.kinematics import inverse_transform
from labkit.vision import PinholeCamera, intrinsics_matrix, look_at

__all__ = ["check_project", "check_table_point"]

N_CASES = 16
SEED = 6
WIDTH, HEIGHT = 640, 480


def _setups(seed: int):
    """Cameras 0.6-1.2 m above the table looking down at it, slightly tilted, and a table height."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(N_CASES):
        f = rng.uniform(450, 700)
        K = intrinsics_matrix(
            f, f * rng.uniform(0.98, 1.02), rng.uniform(300, 340), rng.uniform(220, 260)
        )
        target = np.array([rng.uniform(0.25, 0.45), rng.uniform(-0.15, 0.15), 0.0])
        eye = target + np.array(
            [rng.uniform(-0.25, 0.25), rng.uniform(-0.25, 0.25), rng.uniform(0.6, 1.2)]
        )
        T_BC = look_at(eye, target, up=(1.0, 0.0, 0.0))
        z = 0.0 if i % 2 == 0 else float(rng.uniform(0.02, 0.08))
        out.append((K, T_BC, z, rng))
    return out


def project_reference(P_B, K, T_BC):
    """Pixel (u, v) of a base-frame point: ``P_C = R_BC^T (P_B - t_BC)``, then
    ``K (X/Z, Y/Z, 1)``."""
    return PinholeCamera(K, WIDTH, HEIGHT).project_from_base(P_B, T_BC)


def _project_with(P_B, K, T, *, wrong_frame=False, no_divide=False, swap=False):
    R, t = T[:3, :3], T[:3, 3]
    P_C = R @ P_B + t if wrong_frame else R.T @ (P_B - t)
    h = K @ P_C
    uv = h[:2] if no_divide else h[:2] / h[2]
    return uv[::-1] if swap else uv


@exercise("06.project", "project(P_B, K, T_BC): the pixel of a point given in the robot base")
def check_project(project_student, raise_on_fail: bool | None = None):
    """Check ``project_student(P_B, K, T_BC) -> (u, v)`` against
    :meth:`PinholeCamera.project_from_base`."""
    cases = []
    for K, T_BC, z, rng in _setups(SEED):
        P_B = np.array([rng.uniform(0.2, 0.5), rng.uniform(-0.2, 0.2), z + rng.uniform(0.0, 0.1)])
        cases.append(
            Case(
                (P_B, K, T_BC),
                f"P_B = {np.round(P_B, 4).tolist()} m, K =\n{np.round(K, 1)},\n"
                f"T_BC =\n{np.round(T_BC, 4)}",
            )
        )
    mistakes = [
        Mistake(
            "T_BC is the camera's pose in the base: a base point maps to the camera as P_C = R^T "
            "(P_B - t), you used R P_B + t (that is T_BC applied, camera to base)",
            predict=lambda P, K, T: _project_with(P, K, T, wrong_frame=True),
        ),
        Mistake(
            "P_C = R^T (P_B - t): you rotated with R, not its transpose R^T",
            predict=lambda P, K, T: (lambda h: h[:2] / h[2])(K @ (T[:3, :3] @ (P - T[:3, 3]))),
        ),
        Mistake(
            "you forgot to divide by the depth Z: (u, v) = (x / z, y / z) of K P_C",
            predict=lambda P, K, T: _project_with(P, K, T, no_divide=True),
        ),
        Mistake(
            "you returned the homogeneous 3-vector: "
            "return (u, v) = the first two entries divided by the third",
            predict=lambda P, K, T: K @ (T[:3, :3].T @ (P - T[:3, 3])),
        ),
        Mistake(
            "u and v are swapped: u runs along the columns (x), v along the rows (y)",
            predict=lambda P, K, T: _project_with(P, K, T, swap=True),
        ),
    ]
    return run_check(
        "06.project",
        project_student,
        cases,
        project_reference,
        mistakes,
        compare=close(atol=1e-6, rtol=1e-9),
        raise_on_fail=raise_on_fail,
        forbidden=[("PinholeCamera.project_from_base", PinholeCamera.project_from_base)],
    )


def table_point_reference(uv, K, T_BC, z):
    """Base point where the ray of pixel ``uv`` meets the plane ``z_B = z``."""
    return PinholeCamera(K, WIDTH, HEIGHT).plane_point_from_pixel(uv, T_BC, z=z)


def _ray_plane(uv, K, T, z, *, rotate=True, use_K=True, invert=False, swap=False):
    u, v = (uv[1], uv[0]) if swap else (uv[0], uv[1])
    T = inverse_transform(T) if invert else T
    d = np.linalg.solve(K, [u, v, 1.0]) if use_K else np.array([u, v, 1.0])
    R, o = T[:3, :3], T[:3, 3]
    dB = R @ d if rotate else d
    lam = (z - o[2]) / dB[2]
    return o + lam * dB


@exercise(
    "06.table_point",
    "table_point(uv, K, T_BC, z): a pixel's point on the table by ray-plane intersection",
)
def check_table_point(table_point_student, raise_on_fail: bool | None = None):
    """Check ``table_point_student(uv, K, T_BC, z) -> (3,)`` against
    :meth:`PinholeCamera.plane_point_from_pixel`."""
    cases = []
    for K, T_BC, z, rng in _setups(SEED + 1):
        uv = np.array([rng.uniform(60, WIDTH - 60), rng.uniform(60, HEIGHT - 60)])
        cases.append(
            Case(
                (uv, K, T_BC, z),
                f"uv = {np.round(uv, 2).tolist()}, z = {z:.3f} m, K =\n{np.round(K, 1)},\n"
                f"T_BC =\n{np.round(T_BC, 4)}",
            )
        )
    mistakes = [
        Mistake(
            "you forgot to rotate the ray into the base frame: "
            "d_B = R_BC d_C before intersecting with z_B = z",
            predict=lambda uv, K, T, z: _ray_plane(uv, K, T, z, rotate=False),
        ),
        Mistake(
            "the ray turns into the base frame with R_BC itself: you used its transpose R^T",
            predict=lambda uv, K, T, z: _ray_plane(
                uv, K, np.block([[T[:3, :3].T, T[:3, 3:]], [T[3:]]]), z
            ),
        ),
        Mistake(
            "the ray through a pixel is K^-1 (u, v, 1): you used (u, v, 1) without K^-1",
            predict=lambda uv, K, T, z: _ray_plane(uv, K, T, z, use_K=False),
        ),
        Mistake(
            "T_BC is already the camera's pose in the base (its origin is the camera centre): "
            "do not invert it",
            predict=lambda uv, K, T, z: _ray_plane(uv, K, T, z, invert=True),
        ),
        Mistake(
            "the plane is z_B = z: solve o_z + lam d_z = z; you intersected z_B = 0",
            predict=lambda uv, K, T, z: _ray_plane(uv, K, T, 0.0),
        ),
        Mistake(
            "u and v are swapped: u runs along the columns (x), v along the rows (y)",
            predict=lambda uv, K, T, z: _ray_plane(uv, K, T, z, swap=True),
        ),
    ]
    return run_check(
        "06.table_point",
        table_point_student,
        cases,
        table_point_reference,
        mistakes,
        compare=close(atol=1e-9, rtol=1e-9),
        raise_on_fail=raise_on_fail,
        forbidden=[("PinholeCamera.plane_point_from_pixel", PinholeCamera.plane_point_from_pixel)],
    )
