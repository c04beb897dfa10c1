"""Typical student mistakes for every exercise, written as students write them.

Each entry is a wrong implementation of one exercise, as plain student code (NumPy and the
notebook's imports, never the kit's mistake models), with the words a hint must contain to
name the mistake (any one of them). The set covers the classes of mistakes students make:
sign slips, degrees for radians, transposed rotations and wrong frames, standard for modified
DH, units (a length in mm), integer division, operator precedence, off-by-one indices, the
short axis for the long one, finite differences that perturb every input at once, statistics
with z for z squared or percentages, swapped parameters, a forgotten ``return``, inputs changed
in place, lists for arrays and forbidden calls.

``benchmarks/hint_rate.py`` prints how many are caught and named; ``test_typical_mistakes.py``
holds the set to zero wrongly named hints and every mistake named.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from labkit.kinematics import SEED_ARM

Z95 = 1.959963984540054


@dataclass(frozen=True)
class Typical:
    check: str
    fn: Callable
    names: tuple[str, ...]  # a hint naming the mistake contains one of these
    kind: str  # the class of mistake

    @property
    def id(self) -> str:
        return f"{self.check}:{self.fn.__name__}"


MISTAKES: list[Typical] = []


def typical(check: str, kind: str, *names: str):
    def register(fn):
        MISTAKES.append(Typical(check, fn, names, kind))
        return fn

    return register


def _rz(c, s):
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


# -- 00 compose, tool point ----------------------------------------------------------------------
@typical("check_compose", "wrong frames", "other order")
def compose_backwards(T_AB, T_BC):
    return T_BC @ T_AB


@typical("check_compose", "operator", "element by element")
def compose_star(T_AB, T_BC):
    return T_AB * T_BC


@typical("check_compose", "forgot return", "forget `return`")
def compose_no_return(T_AB, T_BC):
    T_AC = T_AB @ T_BC  # noqa: F841


@typical("check_compose", "nested list", "NumPy array")
def compose_list(T_AB, T_BC):
    return (T_AB @ T_BC).tolist()


@typical("check_tool_point_at_zero", "sign slip", "goes down")
def tool_d5_up(d1, d2, d3, d4, d5):
    return np.array([d1 + d2 + d3, 0.0, -d4 + d5])


@typical("check_tool_point_at_zero", "units", "mm")
def tool_in_mm(d1, d2, d3, d4, d5):
    return 1000 * np.array([d1 + d2 + d3, 0.0, -d4 - d5])


@typical("check_tool_point_at_zero", "wrong frame", "stopped at the flange")
def tool_flange(d1, d2, d3, d4, d5):
    return np.array([d1 + d2 + d3, 0.0, -d4])


@typical("check_tool_point_at_zero", "swapped parameters", "d4 is along -z")
def tool_d4_along_x(d1, d2, d3, d4, d5):
    return np.array([d1 + d2 + d3 + d4, 0.0, -d5])


# -- 01 rot_z, inverse_pose, rotation_angle -----------------------------------------------------
@typical("check_rot_z", "sign slip", "clockwise")
def rot_z_minus_sin_low(theta):
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, s, 0, 0], [-s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


@typical("check_rot_z", "degrees for radians", "radians")
def rot_z_deg(theta):
    t = np.deg2rad(theta)
    return _rz(np.cos(t), np.sin(t))


@typical("check_rot_z", "nested list", "NumPy array")
def rot_z_list(theta):
    c, s = math.cos(theta), math.sin(theta)
    return [[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]


@typical("check_rot_z", "wrong shape", "3x3")
def rot_z_small(theta):
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


@typical("check_rot_z", "sign slip", "sign of element")
def rot_z_one_sign(theta):
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s, 0, 0], [-s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


@typical("check_rot_z", "forgot return", "forget `return`")
def rot_z_no_return(theta):
    _rz(np.cos(theta), np.sin(theta))


@typical("check_inverse_pose", "forbidden call", "np.linalg.inv")
def inverse_inv(T):
    return np.linalg.inv(T)


@typical("check_inverse_pose", "transposed rotation", "-R^T p: you wrote -R p")
def inverse_R_not_RT(T):
    R, p = T[:3, :3], T[:3, 3]
    out = np.eye(4)
    out[:3, :3] = R.T
    out[:3, 3] = -R @ p
    return out


@typical("check_inverse_pose", "sign slip", "minus sign")
def inverse_plus(T):
    R, p = T[:3, :3], T[:3, 3]
    out = np.eye(4)
    out[:3, :3] = R.T
    out[:3, 3] = R.T @ p
    return out


@typical("check_inverse_pose", "in place", "in place")
def inverse_in_place(T):
    R = T[:3, :3].T.copy()
    T[:3, :3] = R
    T[:3, 3] = -R @ T[:3, 3]
    return T


@typical("check_inverse_pose", "transposed everything", "transposed the whole 4x4")
def inverse_T(T):
    return np.transpose(T)


@typical("check_inverse_pose", "transposed rotation", "you kept R")
def inverse_keep_rotation(T):
    out = np.array(T, float)
    out[:3, 3] = -T[:3, :3].T @ T[:3, 3]
    return out


@typical("check_rotation_angle", "operator precedence", "precedence")
def angle_precedence(R):
    return np.arccos(np.clip(np.trace(R) - 1 / 2, -1, 1))


@typical("check_rotation_angle", "no clip", "clip")
def angle_no_clip(R):
    return math.acos((np.trace(R) - 1) / 2) if abs((np.trace(R) - 1) / 2) <= 1 else float("nan")


@typical("check_rotation_angle", "degrees for radians", "radians", "degrees")
def angle_in_degrees(R):
    return math.degrees(np.arccos(np.clip((np.trace(R) - 1) / 2, -1, 1)))


@typical("check_rotation_angle", "formula", "forgot the - 1")
def angle_no_minus_one_(R):
    return np.arccos(np.clip(np.trace(R) / 2, -1, 1))


@typical("check_rotation_angle", "forgot return", "forget `return`")
def angle_no_return(R):
    np.arccos(np.clip((np.trace(R) - 1) / 2, -1, 1))


# -- 02 link transform, FK ----------------------------------------------------------------------
def _link(a, alpha, d, theta, s23=-1.0, s24=-1.0):
    ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    return np.array(
        [
            [ct, -st, 0, a],
            [st * ca, ct * ca, s23 * sa, s24 * sa * d],
            [st * sa, ct * sa, ca, ca * d],
            [0, 0, 0, 1.0],
        ]
    )


@typical("check_link_transform", "standard for modified DH", "standard DH")
def link_std(a, alpha, d, theta):
    ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    return np.array(
        [
            [ct, -st * ca, st * sa, a * ct],
            [st, ct * ca, -ct * sa, a * st],
            [0, sa, ca, d],
            [0, 0, 0, 1.0],
        ]
    )


@typical("check_link_transform", "sign typo", "sign of element")
def link_sign_typo(a, alpha, d, theta):
    return _link(a, alpha, d, theta, s23=+1.0)


@typical("check_link_transform", "sign typo", "sign of element")
def link_translation_sign_typo(a, alpha, d, theta):
    return _link(a, alpha, d, theta, s24=+1.0)


@typical("check_link_transform", "swapped parameters", "a and d are swapped")
def link_a_d(a, alpha, d, theta):
    return _link(d, alpha, a, theta)


@typical("check_link_transform", "swapped parameters", "alpha and theta are swapped")
def link_alpha_theta(a, alpha, d, theta):
    return _link(a, theta, d, alpha)


@typical("check_link_transform", "degrees for radians", "radians")
def link_degrees(a, alpha, d, theta):
    return _link(a, np.radians(alpha), d, np.radians(theta))


def _fk(q, offsets=(0, 0, 0, np.pi, np.pi, 0), reverse=False, tool=False, std=False):
    t = SEED_ARM.dh
    T = np.eye(4)
    mats = []
    for a, al, d, off, qi in zip(t.a, t.alpha, t.d, offsets, q):
        mats.append(link_std(a, al, d, qi + off) if std else _link(a, al, d, qi + off))
    if tool:
        mats.append(SEED_ARM.T_67)
    for A in mats[::-1] if reverse else mats:
        T = T @ A
    return T


@typical("check_fk_seed_arm", "missing offsets", "offsets of pi")
def fk_no_offsets_(q):
    return _fk(q, offsets=(0, 0, 0, 0, 0, 0))


@typical("check_fk_seed_arm", "off-by-one index", "offset", "joints 4 and 5")
def fk_offsets_shifted(q):
    return _fk(q, offsets=(0, 0, np.pi, np.pi, 0, 0))


@typical("check_fk_seed_arm", "order", "right to left")
def fk_backwards(q):
    return _fk(q, reverse=True)


@typical("check_fk_seed_arm", "wrong frame", "T_07")
def fk_tool(q):
    return _fk(q, tool=True)


@typical("check_fk_seed_arm", "standard for modified DH", "standard DH")
def fk_standard(q):
    return _fk(q, std=True)


@typical("check_fk_seed_arm", "degrees for radians", "radians")
def fk_degrees(q):
    return _fk(np.radians(q))


# -- 03 theta1, theta3, wrist flip --------------------------------------------------------------
@typical("check_theta1", "missing branch", "branch missing")
def theta1_front_only(px, py):
    return np.array([np.arctan2(py, px)])


@typical("check_theta1", "swapped parameters", "atan2 takes (y, x)")
def theta1_xy(px, py):
    phi = np.arctan2(px, py)
    return np.array([phi, phi - np.pi])


@typical("check_theta1", "quadrant", "quadrant")
def theta1_atan(px, py):
    phi = np.arctan(py / px)
    return np.array([phi, phi - np.pi])


@typical("check_theta1", "degrees for radians", "radians")
def theta1_deg(px, py):
    phi = np.degrees(np.arctan2(py, px))
    return np.array([phi, phi - 180])


@typical("check_theta1", "order", "order is [front, back]", "reverse order")
def theta1_back_first(px, py):
    phi = np.arctan2(py, px)
    return np.array([phi - np.pi, phi])


@typical("check_theta1", "nested list", "NumPy array")
def theta1_list(px, py):
    phi = math.atan2(py, px)
    return [phi, phi - math.pi]


def _th3(p, theta1, arm, d1=1.0, two=2.0, roots=(1, -1), phi=None, k_sq=False):
    a = np.cos(theta1) * p[0] + np.sin(theta1) * p[1] - d1 * arm.d1
    b = p[2]
    rho = arm.d2 * np.sqrt(arm.d3**2 + arm.d4**2)
    k = (a**2 + b**2 - arm.d2**2 - arm.d3**2 - arm.d4**2) / (two * rho)
    ph = np.arctan2(arm.d3, arm.d4) if phi is None else phi
    return np.array([np.arctan2(k, r * np.sqrt(1 - k**2)) - ph for r in roots])


@typical("check_theta3", "sign slip", "added d1")
def theta3_plus_d1(p, theta1, arm):
    return _th3(p, theta1, arm, d1=-1.0)


@typical("check_theta3", "missing term", "shoulder offset d1")
def theta3_without_d1(p, theta1, arm):
    return _th3(p, theta1, arm, d1=0.0)


@typical("check_theta3", "order", "other sign branch")
def theta3_roots_swapped(p, theta1, arm):
    return _th3(p, theta1, arm, roots=(-1, 1))


@typical("check_theta3", "swapped parameters", "atan2(d4, d3)")
def theta3_phi_swapped(p, theta1, arm):
    return _th3(p, theta1, arm, phi=np.arctan2(arm.d4, arm.d3))


@typical("check_theta3", "operator precedence", "factor 2", "precedence")
def theta3_precedence(p, theta1, arm):
    a = np.cos(theta1) * p[0] + np.sin(theta1) * p[1] - arm.d1
    rho = arm.d2 * np.hypot(arm.d3, arm.d4)
    k = (a**2 + p[2] ** 2 - arm.d2**2 - arm.d3**2 - arm.d4**2) / 2 * rho
    ph = np.arctan2(arm.d3, arm.d4)
    return np.array([np.arctan2(k, np.sqrt(1 - k**2)) - ph, np.arctan2(k, -np.sqrt(1 - k**2)) - ph])


@typical("check_theta3", "swapped parameters", "k is the sine")
def theta3_atan_args(p, theta1, arm):
    a = np.cos(theta1) * p[0] + np.sin(theta1) * p[1] - arm.d1
    rho = arm.d2 * np.hypot(arm.d3, arm.d4)
    k = (a**2 + p[2] ** 2 - arm.d2**2 - arm.d3**2 - arm.d4**2) / (2 * rho)
    ph = np.arctan2(arm.d3, arm.d4)
    r = np.sqrt(1 - k**2)
    return np.array([np.arctan2(r, k) - ph, np.arctan2(-r, k) - ph])


@typical("check_wrist_flip", "in place", "in place")
def flip_in_place(q):
    q[3] += np.pi
    q[4] = -q[4]
    q[5] += np.pi
    return q


@typical("check_wrist_flip", "off-by-one index", "off by one", "joints 4 to 6")
def flip_one_based(q):
    q = np.array(q, float)
    q[2] += np.pi
    q[3] = -q[3]
    q[4] += np.pi
    return q


@typical("check_wrist_flip", "degrees for radians", "180 deg")
def flip_180(q):
    q = np.array(q, float)
    q[3] += 180
    q[4] = -q[4]
    q[5] += 180
    return q


@typical("check_wrist_flip", "sign slip", "theta5 must change sign")
def flip_keep_theta5(q):
    q = np.array(q, float)
    q[3] += np.pi
    q[5] += np.pi
    return q


@typical("check_wrist_flip", "missing term", "theta6 also turns")
def flip_not_theta6(q):
    q = np.array(q, float)
    q[3] += np.pi
    q[4] = -q[4]
    return q


@typical("check_wrist_flip", "forgot return", "forget `return`")
def flip_no_return(q):
    q = np.array(q, float)
    q[3] += np.pi
    q[4] = -q[4]
    q[5] += np.pi


# -- 04 central difference, DLS step ------------------------------------------------------------
@typical("check_central_difference", "perturbs every input at once", "every input at once")
def cd_all_at_once(f, x, h):
    x = np.asarray(x, float)
    col = (np.asarray(f(x + h)) - np.asarray(f(x - h))) / (2 * h)
    return np.column_stack([col] * x.size)


@typical("check_central_difference", "operator precedence", "precedence")
def cd_precedence(f, x, h):
    x = np.asarray(x, float)
    cols = []
    for j in range(x.size):
        e = np.zeros(x.size)
        e[j] = h
        cols.append((np.asarray(f(x + e)) - np.asarray(f(x - e))) / 2 * h)
    return np.column_stack(cols)


@typical("check_central_difference", "forward difference", "forward difference")
def cd_forward(f, x, h):
    x = np.asarray(x, float)
    J = []
    for j in range(x.size):
        e = np.zeros(x.size)
        e[j] = h
        J.append((np.asarray(f(x + e)) - np.asarray(f(x))) / h)
    return np.array(J).T


@typical("check_central_difference", "transposed", "transpose")
def cd_rows(f, x, h):
    x = np.asarray(x, float)
    return np.array(
        [(np.asarray(f(x + h * e)) - np.asarray(f(x - h * e))) / (2 * h) for e in np.eye(x.size)]
    )


@typical("check_central_difference", "in place", "in place")
def cd_in_place(f, x, h):
    J = []
    for j in range(len(x)):
        x[j] += h
        fp = np.array(f(x))
        x[j] -= 2 * h
        fm = np.array(f(x))
        x[j] += h + 1e-3  # leaves x changed
        J.append((fp - fm) / (2 * h))
    return np.array(J).T


@typical("check_dls_step", "forbidden call", "np.linalg.inv")
def dls_inv(J, e, lam):
    return J.T @ np.linalg.inv(J @ J.T + lam**2 * np.eye(len(e))) @ e


@typical("check_dls_step", "lam not squared", "enters squared")
def dls_lam(J, e, lam):
    return J.T @ np.linalg.solve(J @ J.T + lam * np.eye(len(e)), e)


@typical("check_dls_step", "no damping", "no damping")
def dls_pinv(J, e, lam):
    return np.linalg.lstsq(J, e, rcond=None)[0]


@typical("check_dls_step", "damping not on the diagonal", "diagonal")
def dls_scalar(J, e, lam):
    return J.T @ np.linalg.solve(J @ J.T + lam**2, e)


@typical("check_dls_step", "missing factor", "J^T in front")
def dls_no_JT(J, e, lam):
    return np.linalg.solve(J @ J.T + lam**2 * np.eye(J.shape[0]), e)


# -- 05 centroid, orientation -------------------------------------------------------------------
@typical("check_centroid", "forbidden call", "cv2.moments")
def centroid_cv2(f):
    import cv2

    m = cv2.moments(np.asarray(f, np.float64))
    return m["m10"] / m["m00"], m["m01"] / m["m00"]


@typical("check_centroid", "swapped axes", "x and y swapped")
def centroid_rows_cols(f):
    f = np.asarray(f, float)
    ys, xs = np.indices(f.shape)
    return (ys * f).sum() / f.sum(), (xs * f).sum() / f.sum()


@typical("check_centroid", "off-by-one index", "start at 0")
def centroid_one_based(f):
    f = np.asarray(f, float)
    ys, xs = np.indices(f.shape) + 1
    return (xs * f).sum() / f.sum(), (ys * f).sum() / f.sum()


@typical("check_centroid", "integer division", "floor division", "//")
def centroid_floor(f):
    f = np.asarray(f, float)
    ys, xs = np.indices(f.shape)
    return (xs * f).sum() // f.sum(), (ys * f).sum() // f.sum()


@typical("check_centroid", "in place", "in place", "each pixel's mass")  # and binarised
def centroid_binarise_in_place(f):
    f[f > 0] = 1
    ys, xs = np.indices(f.shape)
    return (xs * f).sum() / f.sum(), (ys * f).sum() / f.sum()


@typical("check_centroid", "counts pixels", "each pixel's mass")
def centroid_count(f):
    ys, xs = np.nonzero(np.asarray(f))
    return float(np.mean(xs)), float(np.mean(ys))


def _mu(f):
    f = np.asarray(f, float)
    ys, xs = np.indices(f.shape)
    m = f.sum()
    xb, yb = (xs * f).sum() / m, (ys * f).sum() / m
    return ((xs - xb) ** 2 * f).sum(), ((xs - xb) * (ys - yb) * f).sum(), ((ys - yb) ** 2 * f).sum()


@typical("check_orientation", "short axis for the long one", "short axis")
def orientation_minor(f):
    a, b, c = _mu(f)
    w, v = np.linalg.eigh(np.array([[a, b], [b, c]]))
    return float(np.arctan2(v[1, 0], v[0, 0]))


@typical("check_orientation", "quadrant", "quadrant")
def orientation_arctan(f):
    a, b, c = _mu(f)
    return 0.5 * np.arctan(2 * b / (a - c))


@typical("check_orientation", "missing factor", "1/2")
def orientation_full(f):
    a, b, c = _mu(f)
    return np.arctan2(2 * b, a - c)


@typical("check_orientation", "degrees for radians", "radians")
def orientation_deg(f):
    a, b, c = _mu(f)
    return np.degrees(0.5 * np.arctan2(2 * b, a - c))


@typical("check_orientation", "sign slip", "sign of mu11")
def orientation_sign(f):
    a, b, c = _mu(f)
    return 0.5 * np.arctan2(-2 * b, a - c)


# -- 06 projection, table point -----------------------------------------------------------------
@typical("check_project", "wrong frame", "P_C = R^T")
def project_camera_to_base(P_B, K, T_BC):
    P = T_BC[:3, :3] @ P_B + T_BC[:3, 3]
    uvw = K @ P
    return uvw[:2] / uvw[2]


@typical("check_project", "transposed rotation", "R^T", "transpose")
def project_R(P_B, K, T_BC):
    P = T_BC[:3, :3] @ (P_B - T_BC[:3, 3])
    uvw = K @ P
    return uvw[:2] / uvw[2]


@typical("check_project", "no division", "divide by the depth")
def project_no_z(P_B, K, T_BC):
    P = T_BC[:3, :3].T @ (P_B - T_BC[:3, 3])
    return (K @ P)[:2]


@typical("check_project", "swapped u, v", "u and v are swapped")
def project_vu(P_B, K, T_BC):
    P = T_BC[:3, :3].T @ (P_B - T_BC[:3, 3])
    uvw = K @ P
    return uvw[1] / uvw[2], uvw[0] / uvw[2]


@typical("check_project", "forgot return", "forget `return`")
def project_no_return(P_B, K, T_BC):
    P = T_BC[:3, :3].T @ (P_B - T_BC[:3, 3])
    uvw = K @ P
    uv = uvw[:2] / uvw[2]  # noqa: F841


def _ray(uv, K, T_BC, z, rot=None, Kinv=True, plane=None):
    d = np.linalg.solve(K, np.array([uv[0], uv[1], 1.0])) if Kinv else np.array([*uv, 1.0])
    R = T_BC[:3, :3] if rot is None else rot
    dB = R @ d
    o = T_BC[:3, 3]
    zz = z if plane is None else plane
    return o + (zz - o[2]) / dB[2] * dB


@typical("check_table_point", "transposed rotation", "R^T", "transpose")
def table_RT(uv, K, T_BC, z):
    return _ray(uv, K, T_BC, z, rot=T_BC[:3, :3].T)


@typical("check_table_point", "no K inverse", "without K^-1")
def table_no_K(uv, K, T_BC, z):
    return _ray(uv, K, T_BC, z, Kinv=False)


@typical("check_table_point", "wrong plane", "z_B = 0")
def table_floor(uv, K, T_BC, z):
    return _ray(uv, K, T_BC, z, plane=0.0)


@typical("check_table_point", "wrong frame", "do not invert")
def table_inverted(uv, K, T_BC, z):
    Ti = np.eye(4)
    Ti[:3, :3] = T_BC[:3, :3].T
    Ti[:3, 3] = -T_BC[:3, :3].T @ T_BC[:3, 3]
    return _ray(uv, K, Ti, z)


@typical("check_table_point", "unrotated ray", "rotate the ray")
def table_unrotated(uv, K, T_BC, z):
    return _ray(uv, K, T_BC, z, rot=np.eye(3))


# -- 07 stereo ----------------------------------------------------------------------------------
@typical("check_depth_from_pixels", "units", "mm")
def depth_mm(u_left, u_right, f, baseline):
    return f * (baseline * 1000) / (u_left - u_right)


@typical("check_depth_from_pixels", "swapped parameters", "u_left - u_right")
def depth_right_minus_left(u_left, u_right, f, baseline):
    return f * baseline / (u_right - u_left)


@typical("check_depth_from_pixels", "operator precedence", "precedence")
def depth_precedence(u_left, u_right, f, baseline):
    return f * baseline / u_left - u_right


@typical("check_depth_from_pixels", "integer division", "floor division", "//")
def depth_floor(u_left, u_right, f, baseline):
    return f * baseline // (u_left - u_right)


@typical("check_depth_from_pixels", "upside down", "d / (f b)")
def depth_inverse(u_left, u_right, f, baseline):
    return (u_left - u_right) / (f * baseline)


@typical("check_depth_error", "missing square", "forgot the square")
def dz_linear(Z, f, baseline, dd):
    return Z * dd / (f * baseline)


@typical("check_depth_error", "units", "mm")
def dz_mm(Z, f, baseline, dd):
    return Z**2 * dd / (f * baseline * 1000)


@typical("check_depth_error", "operator precedence", "multiplied by the baseline", "precedence")
def dz_precedence(Z, f, baseline, dd):
    return Z**2 * dd / f * baseline


@typical("check_depth_error", "upside down", "upside down")
def dz_upside_down(Z, f, baseline, dd):
    return f * baseline * dd / Z**2


# -- 08 servoing --------------------------------------------------------------------------------
def _Lx(x, y, Z, t=1.0, r=1.0):
    return np.array(
        [
            [-t / Z, 0, t * x / Z, r * x * y, -r * (1 + x**2), r * y],
            [0, -t / Z, t * y / Z, r * (1 + y**2), -r * x * y, -r * x],
        ]
    )


@typical("check_interaction_matrix", "sign slip", "translational block has the wrong sign")
def L_translation_sign(x, y, Z):
    return _Lx(x, y, Z, t=-1.0)


@typical("check_interaction_matrix", "sign slip", "sign of element")
def L_one_sign(x, y, Z):
    L = _Lx(x, y, Z)
    L[1, 5] = x
    return L


@typical("check_interaction_matrix", "swapped parameters", "x and y are swapped")
def L_xy(x, y, Z):
    return _Lx(y, x, Z)


@typical("check_interaction_matrix", "nested list", "NumPy array")
def L_list(x, y, Z):
    return _Lx(x, y, Z).tolist()


@typical("check_interaction_matrix", "transposed", "transpose")
def L_T(x, y, Z):
    return _Lx(x, y, Z).T


@typical("check_interaction_matrix", "depth", "1/Z, not Z")
def L_times_Z(x, y, Z):
    return _Lx(x, y, 1 / Z)


@typical("check_ibvs_velocity", "sign slip", "opposite sign")
def ibvs_plus_lam(s, s_star, L, lam):
    return +lam * np.linalg.pinv(L) @ (s - s_star).reshape(-1)


@typical("check_ibvs_velocity", "error reversed", "opposite sign")
def ibvs_goal_minus_now(s, s_star, L, lam):
    return -lam * np.linalg.pinv(L) @ (s_star - s).reshape(-1)


@typical("check_ibvs_velocity", "in place", "in place")
def ibvs_in_place(s, s_star, L, lam):
    s -= s_star
    return -lam * np.linalg.pinv(L) @ s.reshape(-1)


@typical("check_ibvs_velocity", "stacking order", "stacked point by point")
def ibvs_columns(s, s_star, L, lam):
    return -lam * np.linalg.pinv(L) @ (s - s_star).flatten(order="F")


@typical("check_ibvs_velocity", "transpose for pseudo-inverse", "pseudo-inverse")
def ibvs_LT(s, s_star, L, lam):
    return -lam * L.T @ (s - s_star).ravel()


@typical("check_adaptive_gain", "missing floor", "floor lambda_inf")
def gain_floorless(e, l0, linf, slope):
    return (l0 - linf) * np.exp(-slope * e / (l0 - linf))


@typical("check_adaptive_gain", "swapped parameters", "l0 and linf are swapped")
def gain_swapped(e, l0, linf, slope):
    return (linf - l0) * np.exp(-slope * e / (linf - l0)) + l0


@typical("check_adaptive_gain", "operator precedence", "precedence")
def gain_precedence(e, l0, linf, slope):
    return (l0 - linf) * np.exp(-slope * e / l0 - linf) + linf


@typical("check_adaptive_gain", "sign slip", "must be negative")
def gain_grows(e, l0, linf, slope):
    return (l0 - linf) * np.exp(slope * e / (l0 - linf)) + linf


@typical("check_adaptive_gain", "forgot return", "forget `return`")
def gain_no_return(e, l0, linf, slope):
    lam = (l0 - linf) * np.exp(-slope * e / (l0 - linf)) + linf  # noqa: F841


# -- 09 grasp pose, quickest branch -------------------------------------------------------------
def _grasp(p, x, y, z):
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, y, z, p
    return T


@typical("check_grasp_pose", "degrees for radians", "radians")
def grasp_radians_again(position, yaw):
    c, s = np.cos(np.radians(yaw)), np.sin(np.radians(yaw))
    return _grasp(position, [c, s, 0], [s, -c, 0], [0, 0, -1])


@typical("check_grasp_pose", "sign slip", "points up")
def grasp_up(position, yaw):
    c, s = np.cos(yaw), np.sin(yaw)
    return _grasp(position, [c, s, 0], [-s, c, 0], [0, 0, 1])


@typical("check_grasp_pose", "missing translation", "position is missing")
def grasp_no_position(position, yaw):
    c, s = np.cos(yaw), np.sin(yaw)
    return _grasp([0, 0, 0], [c, s, 0], [s, -c, 0], [0, 0, -1])


@typical("check_grasp_pose", "left-handed", "left-handed")
def grasp_left(position, yaw):
    c, s = np.cos(yaw), np.sin(yaw)
    return _grasp(position, [c, s, 0], [-s, c, 0], [0, 0, -1])


@typical("check_grasp_pose", "short axis", "lies across")
def grasp_across_(position, yaw):
    c, s = np.cos(yaw), np.sin(yaw)
    return _grasp(position, [-s, c, 0], [c, s, 0], [0, 0, -1])


@typical("check_grasp_pose", "nested list", "NumPy array")
def grasp_list(position, yaw):
    c, s = np.cos(yaw), np.sin(yaw)
    return _grasp(position, [c, s, 0], [s, -c, 0], [0, 0, -1]).tolist()


def _time(qs, q_now, v_max):
    return (np.abs(qs - q_now) / v_max).max(axis=1)


@typical("check_quickest_branch", "off-by-one index", "off by one", "counts from 0")
def branch_one_based(qs, ok, q_now, v_max):
    return int(np.argmin(np.where(ok, _time(qs, q_now, v_max), np.inf))) + 1


@typical("check_quickest_branch", "ignores limits", "outside the joint limits")
def branch_no_ok(qs, ok, q_now, v_max):
    return int(np.nanargmin(_time(qs, q_now, v_max)))


@typical("check_quickest_branch", "one speed", "its own speed limit")
def branch_one_speed(qs, ok, q_now, v_max):
    return int(np.argmin(np.where(ok, np.abs(qs - q_now).max(axis=1), np.inf)))


@typical("check_quickest_branch", "sum for max", "not their sum")
def branch_sum(qs, ok, q_now, v_max):
    return int(np.argmin(np.where(ok, (np.abs(qs - q_now) / v_max).sum(axis=1), np.inf)))


@typical("check_quickest_branch", "argmax for argmin", "slowest", "argmax")
def branch_argmax(qs, ok, q_now, v_max):
    return int(np.argmax(np.where(ok, _time(qs, q_now, v_max), -np.inf)))


# -- 10 statistics ------------------------------------------------------------------------------
def _wilson(k, n, z=Z95, zz=None, quarter=True):
    zz = z * z if zz is None else zz
    p = k / n
    d = 1 + zz / n
    c = (p + zz / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + (zz / (4 * n * n) if quarter else 0)) / d
    return c - h, c + h


@typical("check_wilson", "z for z squared", "z^2")
def wilson_z_not_squared(k, n):
    return _wilson(k, n, zz=Z95)


@typical("check_wilson", "percentage", "percentage")
def wilson_percent(k, n):
    lo, hi = _wilson(k, n)
    return 100 * lo, 100 * hi


@typical("check_wilson", "integer division", "floor division", "//")
def wilson_floor(k, n):
    z = Z95
    p = k // n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return c - h, c + h


@typical("check_wilson", "Wald interval", "Wald")
def wilson_is_wald(k, n):
    p = k / n
    h = 1.96 * math.sqrt(p * (1 - p) / n)
    return p - h, p + h


@typical("check_wilson", "90% interval", "90%")
def wilson_z_90(k, n):
    return _wilson(k, n, z=1.645)


@typical("check_wilson", "operator precedence", "precedence")
def wilson_precedence(k, n):
    z = Z95
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / 2 * n) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return c - h, c + h


@typical("check_table2", "percentage", "percentage")
def table2_pct(records):
    ok = [r for r in records if r["success"]]
    return len(ok), 100 * len(ok) / len(records), np.mean([r["move_to_target_s"] for r in ok])


@typical("check_table2", "integer division", "floor division", "//")
def table2_floor(records):
    ok = [r for r in records if r["success"]]
    return len(ok), len(ok) // len(records), np.mean([r["move_to_target_s"] for r in ok])


@typical("check_table2", "mean over all trials", "averaged failed trials")
def table2_all(records):
    ok = [r for r in records if r["success"]]
    return len(ok), len(ok) / len(records), np.mean([r["move_to_target_s"] for r in records])


@typical("check_table2", "in place", "in place")
def table2_pops(records):
    for r in records:
        r.pop("failure")
    ok = [r for r in records if r["success"]]
    return len(ok), len(ok) / len(records), np.mean([r["move_to_target_s"] for r in ok])


@typical("check_table2", "forgot return", "forget `return`")
def table2_no_return(records):
    ok = [r for r in records if r["success"]]
    summary = (len(ok), len(ok) / len(records))  # noqa: F841


# -- a second batch, written after the kit's tables were extended for the first -----------------
# (measured before any change to the kit: 32 of 33 named, none wrongly; the unnamed one, the
# mean of Table 2's other leg, was then added to the kit's table; hint_rate.py prints the batch)
BATCH_2_START = len(MISTAKES)


@typical("check_compose", "transposed rotation", "transpose")
def compose_transposed(T_AB, T_BC):
    return (T_AB @ T_BC).T


@typical("check_compose", "wrong frames", "inverted")
def compose_inverse_second(T_AB, T_BC):
    return T_AB @ np.linalg.inv(T_BC)


@typical("check_tool_point_at_zero", "missing term", "d3")
def tool_no_elbow_offset(d1, d2, d3, d4, d5):
    return np.array([d1 + d2, 0.0, -d4 - d5])


@typical("check_rot_z", "swapped cos and sin", "cos and sin are swapped")
def rot_z_sin_cos(theta):
    return _rz(np.sin(theta), np.cos(theta))


@typical("check_rot_z", "wrong axis", "rotation about x")
def rot_z_is_rot_x(theta):
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])


@typical("check_inverse_pose", "sign slip", "negated p", "only negated")
def inverse_negate_p_only(T):
    out = np.array(T, float)
    out[:3, 3] = -T[:3, 3]
    return out


@typical("check_rotation_angle", "missing factor", "divide by 2")
def angle_no_half_(R):
    return np.arccos(np.clip(np.trace(R) - 1, -1, 1))


@typical("check_link_transform", "sign slip", "sign of sin(alpha)", "sign of element")
def link_alpha_negated(a, alpha, d, theta):
    return _link(a, -alpha, d, theta)


@typical("check_fk_seed_arm", "one offset", "joint 5", "joint 4")
def fk_only_joint4_offset(q):
    return _fk(q, offsets=(0, 0, 0, np.pi, 0, 0))


@typical("check_theta1", "only one value", "branch missing")
def theta1_scalar(px, py):
    return np.arctan2(py, px)


@typical("check_theta3", "missing factor", "factor 2")
def theta3_no_two_(p, theta1, arm):
    return _th3(p, theta1, arm, two=1.0)


@typical("check_wrist_flip", "missing term", "theta4 also turns")
def flip_not_theta4(q):
    q = np.array(q, float)
    q[4] = -q[4]
    q[5] += np.pi
    return q


@typical("check_wrist_flip", "all joints", "theta1, theta2 and theta3 stay")
def flip_everything(q):
    q = np.array(q, float)
    q[:3] += np.pi
    q[3] += np.pi
    q[4] = -q[4]
    q[5] += np.pi
    return q


@typical("check_central_difference", "backward difference", "backward difference")
def cd_backward(f, x, h):
    x = np.asarray(x, float)
    return np.column_stack(
        [(np.asarray(f(x)) - np.asarray(f(x - h * e))) / h for e in np.eye(x.size)]
    )


@typical("check_central_difference", "missing factor", "2 h")
def cd_over_h(f, x, h):
    x = np.asarray(x, float)
    return np.column_stack(
        [(np.asarray(f(x + h * e)) - np.asarray(f(x - h * e))) / h for e in np.eye(x.size)]
    )


@typical("check_dls_step", "gradient step", "gradient")
def dls_transpose_only(J, e, lam):
    return J.T @ e


@typical("check_centroid", "divides by the image size", "M00", "number of pixels")
def centroid_mean_over_image(f):
    f = np.asarray(f, float)
    ys, xs = np.indices(f.shape)
    return (xs * f).mean(), (ys * f).mean()


@typical("check_orientation", "raw moments", "raw instead of central")
def orientation_raw_(f):
    f = np.asarray(f, float)
    ys, xs = np.indices(f.shape)
    return 0.5 * np.arctan2(2 * (xs * ys * f).sum(), (xs**2 * f).sum() - (ys**2 * f).sum())


@typical("check_orientation", "swapped axes", "x and y swapped", "y axis")
def orientation_from_y(f):
    a, b, c = _mu(f)
    return 0.5 * np.arctan2(2 * b, c - a)


@typical("check_project", "homogeneous", "homogeneous")
def project_three(P_B, K, T_BC):
    return K @ (T_BC[:3, :3].T @ (P_B - T_BC[:3, 3]))


@typical("check_table_point", "swapped u, v", "u and v are swapped")
def table_vu(uv, K, T_BC, z):
    return _ray(uv[::-1], K, T_BC, z)


@typical("check_depth_from_pixels", "divides by f", "divided by f")
def depth_over_f(u_left, u_right, f, baseline):
    return baseline / (f * (u_left - u_right))


@typical("check_depth_error", "forgot dd", "disparity error")
def dz_no_dd(Z, f, baseline, dd):
    return Z**2 / (f * baseline)


@typical("check_interaction_matrix", "rotation sign", "rotational block has the wrong sign")
def L_rotation_sign(x, y, Z):
    return _Lx(x, y, Z, r=-1.0)


@typical("check_ibvs_velocity", "no gain", "gain")
def ibvs_no_lam(s, s_star, L, lam):
    return -np.linalg.pinv(L) @ (s - s_star).reshape(-1)


@typical("check_adaptive_gain", "prefactor", "not l0")
def gain_l0_prefactor(e, l0, linf, slope):
    return l0 * np.exp(-slope * e / (l0 - linf)) + linf


@typical("check_adaptive_gain", "undivided exponent", "without the division")
def gain_plain_exponent(e, l0, linf, slope):
    return (l0 - linf) * np.exp(-slope * e) + linf


@typical("check_grasp_pose", "position missing", "position is missing")
def grasp_no_translation_(position, yaw):
    c, s = np.cos(yaw), np.sin(yaw)
    T = np.eye(4)
    T[:3, :3] = [[c, s, 0], [s, -c, 0], [0, 0, -1]]
    return T


@typical("check_quickest_branch", "sum of squares", "sum of squared")
def branch_squares(qs, ok, q_now, v_max):
    return int(np.argmin(np.where(ok, ((qs - q_now) ** 2).sum(axis=1), np.inf)))


@typical("check_wilson", "no quarter term", "z^2/(4 n^2)", "left it out")
def wilson_no_quarter_(k, n):
    return _wilson(k, n, quarter=False)


@typical("check_wilson", "no denominator", "1 + z^2/n")
def wilson_no_denominator(k, n):
    z = Z95
    p = k / n
    c = p + z * z / (2 * n)
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return c - h, c + h


@typical("check_table2", "counts all trials", "counts the successful")
def table2_completed_all(records):
    ok = [r for r in records if r["success"]]
    return len(records), len(ok) / len(records), np.mean([r["move_to_target_s"] for r in ok])


@typical("check_table2", "mean of the other leg", "move_to_target", "mean")
def table2_wrong_leg(records):
    ok = [r for r in records if r["success"]]
    return len(ok), len(ok) / len(records), np.mean([r["target_to_station_s"] for r in ok])


# -- 04b your own arm: the IRB 120's table, standard-DH forward kinematics -----------------------
def _irb120(mm=1.0, deg=False, offset=True, swap_row=None, alpha_sign=1.0, alpha_row=None):
    """The IRB 120's data sheet as a student types it (lengths in m unless ``mm``)."""
    h = 90.0 if deg else np.pi / 2
    rows = [
        dict(a=0.0, alpha=-h, d=290 * mm, offset=0.0),
        dict(a=270 * mm, alpha=0.0, d=0.0, offset=-h if offset else 0.0),
        dict(a=70 * mm, alpha=-h, d=0.0, offset=0.0),
        dict(a=0.0, alpha=h, d=302 * mm, offset=0.0),
        dict(a=0.0, alpha=-h, d=0.0, offset=0.0),
        dict(a=0.0, alpha=0.0, d=72 * mm, offset=0.0),
    ]
    for k, r in enumerate(rows):
        if alpha_row is None or k == alpha_row:
            r["alpha"] *= alpha_sign
    if swap_row is not None:
        r = rows[swap_row]
        r["a"], r["d"] = r["d"], r["a"]
    return rows


def _from_dh(rows, convention="standard"):
    from labkit.kinematics import SerialArm

    return SerialArm.from_dh(rows, convention=convention, name="irb120")


@typical("check_irb120_arm", "standard for modified DH", "modified")
def irb120_in_modified_dh():
    return _from_dh(_irb120(mm=1e-3), convention="modified")


@typical("check_irb120_arm", "degrees for radians", "degrees")
def irb120_angles_in_degrees():
    return _from_dh(_irb120(mm=1e-3, deg=True))


@typical("check_irb120_arm", "units", "mm", "1000")
def irb120_lengths_in_mm():
    return _from_dh(_irb120(mm=1.0))


@typical("check_irb120_arm", "missing offset", "offset")
def irb120_without_offset():
    return _from_dh(_irb120(mm=1e-3, offset=False))


@typical("check_irb120_arm", "swapped parameters", "swapped")
def irb120_forearm_in_a():
    return _from_dh(_irb120(mm=1e-3, swap_row=3))


@typical("check_irb120_arm", "sign slip", "alpha", "sign")
def irb120_one_twist_flipped():
    return _from_dh(_irb120(mm=1e-3, alpha_sign=-1.0, alpha_row=2))


@typical("check_fk_standard", "standard for modified DH", "modified")
def fk_standard_with_craigs_link(rows, q):
    T = np.eye(4)
    for r, qi in zip(rows, q):
        th = qi + r.get("offset", 0.0)
        ct, st, ca, sa = np.cos(th), np.sin(th), np.cos(r["alpha"]), np.sin(r["alpha"])
        T = T @ np.array(
            [
                [ct, -st, 0, r["a"]],
                [st * ca, ct * ca, -sa, -sa * r["d"]],
                [st * sa, ct * sa, ca, ca * r["d"]],
                [0, 0, 0, 1.0],
            ]
        )
    return T


@typical("check_fk_standard", "missing offset", "offset")
def fk_standard_ignores_offsets(rows, q):
    T = np.eye(4)
    for r, qi in zip(rows, q):
        T = T @ link_std(r["a"], r["alpha"], r["d"], qi)
    return T


@typical("check_fk_standard", "wrong order", "order")
def fk_standard_multiplied_backwards(rows, q):
    T = np.eye(4)
    for r, qi in zip(rows, q):
        T = link_std(r["a"], r["alpha"], r["d"], qi + r.get("offset", 0.0)) @ T
    return T


@typical("check_fk_standard", "forgotten return", "return")
def fk_standard_without_return(rows, q):
    T = np.eye(4)
    for r, qi in zip(rows, q):
        T = T @ link_std(r["a"], r["alpha"], r["d"], qi + r.get("offset", 0.0))


@typical("check_fk_standard", "in place", "in place")
def fk_standard_folds_offsets_into_q(rows, q):
    T = np.eye(4)
    for i, r in enumerate(rows):
        q[i] += r.get("offset", 0.0)
        T = T @ link_std(r["a"], r["alpha"], r["d"], q[i])
    return T


# -- 09b motion model, log odds, resampling -----------------------------------------------------
@typical("check_motion_model", "wrong frames", "world frame")
def move_noise_in_world_frame(particles, delta, eps):
    p = np.array(particles, dtype=float)
    c, s = np.cos(p[:, 2]), np.sin(p[:, 2])
    x = p[:, 0] + c * delta[0] - s * delta[1] + eps[:, 0]
    y = p[:, 1] + s * delta[0] + c * delta[1] + eps[:, 1]
    th = p[:, 2] + delta[2] + eps[:, 2]
    return np.column_stack([x, y, (th + np.pi) % (2 * np.pi) - np.pi])


@typical("check_motion_model", "wrong frames", "robot frame")
def move_unrotated(particles, delta, eps):
    out = particles + delta + eps
    out[:, 2] = np.arctan2(np.sin(out[:, 2]), np.cos(out[:, 2]))
    return out


@typical("check_motion_model", "wrong heading", "before")
def move_with_new_heading(particles, delta, eps):
    d = delta + eps
    th = particles[:, 2] + d[:, 2]
    x = particles[:, 0] + np.cos(th) * d[:, 0] - np.sin(th) * d[:, 1]
    y = particles[:, 1] + np.sin(th) * d[:, 0] + np.cos(th) * d[:, 1]
    return np.column_stack([x, y, np.arctan2(np.sin(th), np.cos(th))])


@typical("check_motion_model", "sign slip", "wrong way")
def move_rotated_backwards(particles, delta, eps):
    d = delta + eps
    th = particles[:, 2]
    x = particles[:, 0] + np.cos(th) * d[:, 0] + np.sin(th) * d[:, 1]
    y = particles[:, 1] - np.sin(th) * d[:, 0] + np.cos(th) * d[:, 1]
    return np.column_stack([x, y, th + d[:, 2]])


@typical("check_motion_model", "in place", "in place")
def move_in_place(particles, delta, eps):
    d = delta + eps
    th = particles[:, 2].copy()
    particles[:, 0] += np.cos(th) * d[:, 0] - np.sin(th) * d[:, 1]
    particles[:, 1] += np.sin(th) * d[:, 0] + np.cos(th) * d[:, 1]
    particles[:, 2] = th + d[:, 2]
    return particles


@typical("check_log_odds_update", "probabilities for log odds", "added probabilities")
def log_odds_adds_probabilities(l, p_z, p0):
    return l + p_z - p0


@typical("check_log_odds_update", "forgotten prior", "prior is forgotten")
def log_odds_no_prior(l, p_z, p0):
    return l + np.log(p_z / (1 - p_z))


@typical("check_log_odds_update", "sign slip", "wrong sign")
def log_odds_prior_added(l, p_z, p0):
    return l + np.log(p_z / (1 - p_z)) + np.log(p0 / (1 - p0))


@typical("check_log_odds_update", "wrong formula", "not the log odds")
def log_odds_log_p(l, p_z, p0):
    return l + np.log(p_z) - np.log(p0)


@typical("check_log_odds_update", "in place", "in place")
def log_odds_in_place(l, p_z, p0):
    l += np.log(p_z / (1 - p_z)) - np.log(p0 / (1 - p0))
    return l


def _lvr_indices(weights, r, normalise=True, offset=True):
    w = np.asarray(weights, dtype=float)
    n = len(w)
    if normalise:
        w = w / w.sum()
    out, c, i = [], w[0], 0
    for m in range(n):
        u = (r if offset else 0.0) + m / n
        while u > c and i < n - 1:
            i += 1
            c += w[i]
        out.append(i)
    return np.array(out)


@typical("check_resample", "kept weights", "weights are kept")
def resample_keeps_weights(particles, weights, r):
    i = _lvr_indices(weights, r)
    return particles[i], weights[i] / weights[i].sum()


@typical("check_resample", "kept weights", "weights are kept")
def resample_returns_old_weights(particles, weights, r):
    i = _lvr_indices(weights, r)
    return particles[i], weights


@typical("check_resample", "wrong cumulative sum", "normalise the weights")
def resample_unnormalised(particles, weights, r):
    i = _lvr_indices(weights, r, normalise=False)
    return particles[i], np.full(len(weights), 1 / len(weights))


@typical("check_resample", "missing offset", "random offset")
def resample_without_offset(particles, weights, r):
    i = _lvr_indices(weights, r, offset=False)
    return particles[i], np.full(len(weights), 1 / len(weights))


@typical("check_resample", "weights of one", "1/n")
def resample_weights_one(particles, weights, r):
    i = _lvr_indices(weights, r)
    return particles[i], np.ones(len(weights))


@typical("check_resample", "in place", "in place")
def resample_normalises_in_place(particles, weights, r):
    weights /= weights.sum()
    i = _lvr_indices(weights, r)
    return particles[i], np.full(len(weights), 1 / len(weights))


# -- 09c curvature, stopping distance -----------------------------------------------------------
def _carrot_in_base(pose, carrot):
    dx, dy = carrot[0] - pose[0], carrot[1] - pose[1]
    c, s = np.cos(pose[2]), np.sin(pose[2])
    return c * dx + s * dy, -s * dx + c * dy


@typical("check_curvature", "sign slip", "wrong sign")
def curvature_wrong_sign(pose, carrot):
    x, y = _carrot_in_base(pose, carrot)
    return -2 * y / (x**2 + y**2)


@typical("check_curvature", "wrong frames", "map frame")
def curvature_in_map_frame(pose, carrot):
    return 2 * carrot[1] / (carrot[0] ** 2 + carrot[1] ** 2)


@typical("check_curvature", "wrong frames", "not turned")
def curvature_not_rotated(pose, carrot):
    dx, dy = carrot[0] - pose[0], carrot[1] - pose[1]
    return 2 * dy / (dx**2 + dy**2)


@typical("check_curvature", "transposed rotation", "wrong way")
def curvature_rotated_wrong_way(pose, carrot):
    dx, dy = carrot[0] - pose[0], carrot[1] - pose[1]
    c, s = np.cos(pose[2]), np.sin(pose[2])
    y = s * dx + c * dy
    x = c * dx - s * dy
    return 2 * y / (x**2 + y**2)


@typical("check_curvature", "wrong formula", "not by L")
def curvature_over_L(pose, carrot):
    x, y = _carrot_in_base(pose, carrot)
    return 2 * y / math.hypot(x, y)


@typical("check_curvature", "forgot return", "forget `return`")
def curvature_no_return(pose, carrot):
    x, y = _carrot_in_base(pose, carrot)
    kappa = 2 * y / (x**2 + y**2)  # noqa: F841


@typical("check_stopping_distance", "forgotten reaction time", "reaction time")
def field_no_reaction(v, reaction_time, brake_decel, margin):
    return v**2 / (2 * brake_decel) + margin


@typical("check_stopping_distance", "missing factor 2", "not v^2 / a")
def field_no_two(v, reaction_time, brake_decel, margin):
    return abs(v) * reaction_time + v**2 / brake_decel + margin


@typical("check_stopping_distance", "missing square", "square of the speed")
def field_no_square(v, reaction_time, brake_decel, margin):
    return abs(v) * reaction_time + abs(v) / (2 * brake_decel) + margin


@typical("check_stopping_distance", "missing margin", "margin")
def field_no_margin(v, reaction_time, brake_decel, margin):
    return abs(v) * reaction_time + v**2 / (2 * brake_decel)


@typical("check_stopping_distance", "sign slip", "|v|")
def field_signed_speed(v, reaction_time, brake_decel, margin):
    return v * reaction_time + v**2 / (2 * brake_decel) + margin


@typical("check_stopping_distance", "operator precedence", "precedence")
def field_precedence(v, reaction_time, brake_decel, margin):
    return abs(v) * reaction_time + v**2 / 2 * brake_decel + margin


# -- 09d heartbeat timeout, power-up order, the process that stopped the clock --------------------
@typical("check_heartbeat_timeout", "units", "ticks taken for seconds")
def timeout_in_ticks(tick_rate_hz, detect_ticks, jitter_s):
    return detect_ticks - jitter_s


@typical("check_heartbeat_timeout", "units", "rate taken for the period")
def timeout_rate_as_period(tick_rate_hz, detect_ticks, jitter_s):
    return detect_ticks * tick_rate_hz - jitter_s


@typical("check_heartbeat_timeout", "forgotten term", "jitter is forgotten")
def timeout_no_jitter(tick_rate_hz, detect_ticks, jitter_s):
    return detect_ticks / tick_rate_hz


@typical("check_heartbeat_timeout", "sign slip", "jitter is added")
def timeout_plus_jitter(tick_rate_hz, detect_ticks, jitter_s):
    return detect_ticks / tick_rate_hz + jitter_s


@typical("check_heartbeat_timeout", "false alarms", "false alarms")
def timeout_one_tick(tick_rate_hz, detect_ticks, jitter_s):
    return 1 / tick_rate_hz - jitter_s  # "a heartbeat every tick, so one tick"


@typical("check_heartbeat_timeout", "operator precedence", "seconds already")
def timeout_precedence(tick_rate_hz, detect_ticks, jitter_s):
    return (detect_ticks - jitter_s) / tick_rate_hz


def _topological(needs, key=None):
    up, out = set(), []
    while len(out) < len(needs):
        ready = [p for p in needs if p not in up and all(q in up for q in needs[p])]
        out += ready
        up |= set(ready)
    return out


@typical("check_power_up_order", "reversed order", "power-down order")
def order_reversed(needs):
    return _topological(needs)[::-1]


@typical("check_power_up_order", "wrong order", "alphabetical")
def order_alphabetical(needs):
    return sorted(needs)


@typical("check_power_up_order", "wrong order", "the table lists")
def order_as_listed(needs):
    return list(needs)


@typical("check_power_up_order", "wrong heuristic", "fewer needs")
def order_by_count(needs):
    return sorted(needs, key=lambda p: len(needs[p]))


@typical("check_power_up_order", "arm before the simulator", "arm is powered up before")
def order_arm_first(needs):
    rest = {p: [q for q in qs if q != "arm"] for p, qs in needs.items() if p != "arm"}
    return ["arm"] + _topological(rest)


@typical("check_power_up_order", "missing items", "exactly once")
def order_only_the_needed(needs):
    return [p for p in _topological(needs) if needs[p]]  # "sim needs nothing: nothing to do"


def _ticks_of(rows):
    return [r for r in rows if r["type"] == "Tick"]


@typical("check_process_that_stopped", "wrong signal", "hang")
def stopped_first_gone(rows):
    for r in rows:
        if r["type"] == "gone":
            return r["sender"]


@typical("check_process_that_stopped", "wrong signal", "power-down")
def stopped_last_gone(rows):
    return [r["sender"] for r in rows if r["type"] == "gone"][-1]


@typical("check_process_that_stopped", "wrong process", "waits")
def stopped_the_simulator(rows):
    ticks = _ticks_of(rows)
    gaps = [b["wall_s"] - a["wall_s"] for a, b in zip(ticks, ticks[1:])]
    return ticks[int(np.argmax(gaps))]["sender"] if gaps else "sim"  # the tick came late


@typical("check_process_that_stopped", "wrong process", "still working")
def stopped_last_before_gap(rows):
    wall = np.array([r["wall_s"] for r in rows])
    return rows[int(np.argmax(np.diff(wall)))]["sender"]


@typical("check_process_that_stopped", "min for max", "answered the tick the clock stood at first")
def stopped_earliest_answer(rows):
    ticks = _ticks_of(rows)
    ends = [t["wall_s"] for t in ticks[1:]] + [rows[-1]["wall_s"]]
    k = max(zip(ticks, ends), key=lambda te: te[1] - te[0]["wall_s"])[0]["tick"]
    for r in rows:
        if r["type"] == "TickAck" and r["tick"] == k:
            return r["sender"]
