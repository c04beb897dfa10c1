"""Typical wrong answers fail their check with the matching hint (issue 9: at least two per
exercise).

Each wrong answer below is what a student plausibly writes; the test asserts the check fails
and that its hint names the mistake (a fragment of the hint text is enough).
"""

import math

import numpy as np
import pytest

from labkit import checks
from labkit.kinematics import SEED_ARM, link_transform_modified, link_transform_standard
from labkit.vision import moments
from tests.checks import typical_mistakes as tm


# -- 01 ------------------------------------------------------------------------------------------
def rot_z_clockwise(t):
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, s, 0, 0], [-s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])


def rot_z_3x3(t):
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def rot_z_degrees(t):
    t = np.radians(t)
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])


def inverse_transpose_all(T):
    return np.asarray(T).T


def inverse_minus_p(T):
    Ti = np.eye(4)
    Ti[:3, :3] = T[:3, :3].T
    Ti[:3, 3] = -T[:3, 3]
    return Ti


def inverse_keep_R(T):
    Ti = np.eye(4)
    Ti[:3, :3] = T[:3, :3]
    Ti[:3, 3] = -T[:3, :3].T @ T[:3, 3]
    return Ti


def angle_unclipped(R):
    return np.arccos((np.trace(R) - 1) / 2)


def angle_degrees(R):
    return np.degrees(np.arccos(np.clip((np.trace(R) - 1) / 2, -1, 1)))


def angle_no_minus_one(R):
    return np.arccos(np.clip(np.trace(R) / 2, -1, 1))


def angle_no_half(R):  # on its failing cases the same answers as angle_no_minus_one: 0 or pi
    return np.arccos(np.clip(np.trace(R) - 1, -1, 1))


# -- 02 ------------------------------------------------------------------------------------------
def link_standard(a, alpha, d, theta):
    return link_transform_standard(a, alpha, d, theta)


def link_alpha_sign(a, alpha, d, theta):
    ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    return np.array(
        [
            [ct, -st, 0, a],
            [st * ca, ct * ca, sa, sa * d],
            [-st * sa, -ct * sa, ca, ca * d],
            [0, 0, 0, 1],
        ]
    )


def link_right_to_left(a, alpha, d, theta):
    c, s = np.cos(theta), np.sin(theta)
    Dz, Rz, Dx = np.eye(4), np.eye(4), np.eye(4)
    Dz[2, 3], Dx[0, 3] = d, a
    Rz[:2, :2] = [[c, -s], [s, c]]
    Rx = np.eye(4)
    Rx[1:3, 1:3] = [[np.cos(alpha), -np.sin(alpha)], [np.sin(alpha), np.cos(alpha)]]
    return Dz @ Rz @ Dx @ Rx


def link_a_d_swapped(a, alpha, d, theta):
    return link_transform_modified(d, alpha, a, theta)


def _fk_rows(q, offsets=(0, 0, 0, np.pi, np.pi, 0), tool=False, reverse=False):
    t = SEED_ARM.dh
    Ts = [
        link_transform_modified(a, al, d, qi + off)
        for a, al, d, qi, off in zip(t.a, t.alpha, t.d, q, offsets)
    ]
    if tool:
        Ts.append(SEED_ARM.T_67)
    T = np.eye(4)
    for A in Ts[::-1] if reverse else Ts:
        T = T @ A
    return T


def fk_no_offsets(q):
    return _fk_rows(q, offsets=(0, 0, 0, 0, 0, 0))


def fk_with_tool(q):
    return _fk_rows(q, tool=True)


def fk_reversed(q):
    return _fk_rows(q, reverse=True)


# -- 03 ------------------------------------------------------------------------------------------
def theta1_one_branch(px, py):
    return np.array([math.atan2(py, px)] * 2)


def theta1_single(px, py):
    return math.atan2(py, px)


def theta1_arctan(px, py):
    phi = math.atan(py / px)
    return np.array([phi, phi - math.pi])


def theta1_swapped_args(px, py):
    phi = math.atan2(px, py)
    return np.array([phi, phi - math.pi])


def _theta3(p, theta1, arm, sign=(1, -1), phi=None, d1=True, two=2):
    c1, s1 = math.cos(theta1), math.sin(theta1)
    a = c1 * p[0] + s1 * p[1] - (arm.d1 if d1 else 0.0)
    k = (a**2 + p[2] ** 2 - arm.d2**2 - arm.d3**2 - arm.d4**2) / (
        two * arm.d2 * math.hypot(arm.d3, arm.d4)
    )
    phi = math.atan2(arm.d3, arm.d4) if phi is None else phi(arm)
    return np.array([np.arctan2(k, s * np.sqrt(1 - k * k)) - phi for s in sign])


def theta3_other_branch(p, theta1, arm):
    return _theta3(p, theta1, arm, sign=(-1, 1))


def theta3_atan2_d4_d3(p, theta1, arm):
    return _theta3(p, theta1, arm, phi=lambda a: math.atan2(a.d4, a.d3))


def theta3_no_d1(p, theta1, arm):
    return _theta3(p, theta1, arm, d1=False)


def theta3_no_two(p, theta1, arm):  # k doubles: NaN (both roots) where |k| > 1/2
    return _theta3(p, theta1, arm, two=1)


def flip_no_sign(q):
    q = np.array(q, float)
    q[3] += np.pi
    q[5] += np.pi
    return q


def flip_no_theta6(q):
    q = np.array(q, float)
    q[3] += np.pi
    q[4] = -q[4]
    return q


def flip_degrees(q):
    q = np.array(q, float)
    q[3] += 180
    q[4] = -q[4]
    q[5] += 180
    return q


# -- 04 ------------------------------------------------------------------------------------------
def forward_difference(f, x, h):
    x = np.asarray(x, float)
    f0 = np.asarray(f(x))
    return np.column_stack([(np.asarray(f(x + h * e)) - f0) / h for e in np.eye(x.size)])


def central_no_two(f, x, h):
    x = np.asarray(x, float)
    return np.column_stack(
        [(np.asarray(f(x + h * e)) - np.asarray(f(x - h * e))) / h for e in np.eye(x.size)]
    )


def central_transposed(f, x, h):
    x = np.asarray(x, float)
    return np.array(
        [(np.asarray(f(x + h * e)) - np.asarray(f(x - h * e))) / (2 * h) for e in np.eye(x.size)]
    )


def dls_undamped(J, e, lam):
    return np.linalg.pinv(J) @ e


def dls_lam_not_squared(J, e, lam):
    return J.T @ np.linalg.solve(J @ J.T + lam * np.eye(J.shape[0]), e)


def dls_gradient(J, e, lam):
    return J.T @ e


# -- 04b -----------------------------------------------------------------------------------------
def _irb120(change, convention="standard"):
    from labkit.checks.own_arm import irb120_rows
    from labkit.kinematics import SerialArm

    rows = irb120_rows()
    for r in rows:
        change(r)
    return SerialArm.from_dh(rows, convention=convention)


def irb120_modified():
    return _irb120(lambda r: None, convention="modified")


def irb120_no_offset():
    return _irb120(lambda r: r.update(offset=0.0))


def irb120_degrees():
    return _irb120(lambda r: r.update(alpha=np.degrees(r["alpha"]), offset=np.degrees(r["offset"])))


def _fk_table(rows, q, link, offsets=True):
    T = np.eye(4)
    for r, qi in zip(rows, q):
        T = T @ link(r["a"], r["alpha"], r["d"], qi + (r["offset"] if offsets else 0.0))
    return T


def fk_standard_as_modified(rows, q):
    return _fk_table(rows, q, link_transform_modified)


def fk_standard_no_offset(rows, q):
    return _fk_table(rows, q, link_transform_standard, offsets=False)


# -- 05 ------------------------------------------------------------------------------------------
def centroid_swapped(f):
    f = np.asarray(f, float)
    rows, cols = np.mgrid[: f.shape[0], : f.shape[1]]
    m00 = f.sum()
    return (rows * f).sum() / m00, (cols * f).sum() / m00


def centroid_from_one(f):
    f = np.asarray(f, float)
    y, x = np.mgrid[1 : f.shape[0] + 1, 1 : f.shape[1] + 1]
    return (x * f).sum() / f.sum(), (y * f).sum() / f.sum()


def centroid_binary(f):
    ys, xs = np.nonzero(f)
    return xs.mean(), ys.mean()


def orientation_raw(f):
    m = moments(f)
    return 0.5 * math.atan2(2 * m["m11"], m["m20"] - m["m02"])


def orientation_atan(f):
    m = moments(f)
    return 0.5 * math.atan(2 * m["mu11"] / (m["mu20"] - m["mu02"]))


def orientation_no_half(f):
    m = moments(f)
    return math.atan2(2 * m["mu11"], m["mu20"] - m["mu02"])


# -- 06 ------------------------------------------------------------------------------------------
def project_wrong_frame(P_B, K, T_BC):
    P_C = T_BC[:3, :3] @ P_B + T_BC[:3, 3]
    h = K @ P_C
    return h[:2] / h[2]


def project_no_divide(P_B, K, T_BC):
    P_C = T_BC[:3, :3].T @ (P_B - T_BC[:3, 3])
    return (K @ P_C)[:2]


def project_homogeneous(P_B, K, T_BC):
    return K @ (T_BC[:3, :3].T @ (P_B - T_BC[:3, 3]))


def table_point_unrotated(uv, K, T_BC, z):
    d = np.linalg.solve(K, [uv[0], uv[1], 1.0])
    o = T_BC[:3, 3]
    return o + (z - o[2]) / d[2] * d


def table_point_no_K(uv, K, T_BC, z):
    d = T_BC[:3, :3] @ np.array([uv[0], uv[1], 1.0])
    o = T_BC[:3, 3]
    return o + (z - o[2]) / d[2] * d


def table_point_zero_plane(uv, K, T_BC, z):
    d = T_BC[:3, :3] @ np.linalg.solve(K, [uv[0], uv[1], 1.0])
    o = T_BC[:3, 3]
    return o + (0.0 - o[2]) / d[2] * d


# -- 07 ------------------------------------------------------------------------------------------
def depth_negative(uL, uR, f, b):
    return f * b / (uR - uL)


def depth_inverted(uL, uR, f, b):
    return (uL - uR) / (f * b)


def depth_error_no_square(Z, f, b, dd):
    return Z * dd / (f * b)


def depth_error_no_dd(Z, f, b, dd):
    return Z**2 / (f * b)


def depth_error_upside_down(Z, f, b, dd):
    return f * b * dd / Z**2


# -- 08 ------------------------------------------------------------------------------------------
def _L(x, y, Z, trans=1.0, inv_z=True, rot_xy=(0, 1)):
    iz = 1.0 / Z if inv_z else Z
    a, b = (x, y) if rot_xy == (0, 1) else (y, x)
    return np.array(
        [
            [-trans * iz, 0, trans * x * iz, a * b, -(1 + a * a), b],
            [0, -trans * iz, trans * y * iz, 1 + b * b, -a * b, -a],
        ]
    )


def lx_translation_sign(x, y, Z):
    return _L(x, y, Z, trans=-1.0)


def lx_z_not_inverse(x, y, Z):
    return _L(x, y, Z, inv_z=False)


def lx_rotation_swapped(x, y, Z):
    return _L(x, y, Z, rot_xy=(1, 0))


def ibvs_error_reversed(s, s_star, L, lam):
    return -lam * np.linalg.pinv(L) @ (np.asarray(s_star) - np.asarray(s)).ravel()


def ibvs_transpose(s, s_star, L, lam):
    return -lam * L.T @ (np.asarray(s) - np.asarray(s_star)).ravel()


def ibvs_stacked_by_coordinate(s, s_star, L, lam):
    e = np.asarray(s) - np.asarray(s_star)
    return -lam * np.linalg.pinv(L) @ np.concatenate([e[:, 0], e[:, 1]])


def gain_no_floor(e, l0, linf, slope):
    return (l0 - linf) * math.exp(-slope * e / (l0 - linf))


def gain_exponent_undivided(e, l0, linf, slope):
    return (l0 - linf) * math.exp(-slope * e) + linf


def gain_prefactor_l0(e, l0, linf, slope):
    return l0 * math.exp(-slope * e / (l0 - linf)) + linf


# -- 09 ------------------------------------------------------------------------------------------
def _grasp(position, x_axis, y_axis, z_axis):
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x_axis, y_axis, z_axis, position
    return T


def grasp_across(position, yaw):
    c, s = np.cos(yaw), np.sin(yaw)
    return _grasp(position, [-s, c, 0], [c, s, 0], [0, 0, -1])


def grasp_z_up(position, yaw):
    c, s = np.cos(yaw), np.sin(yaw)
    return _grasp(position, [c, s, 0], [-s, c, 0], [0, 0, 1])


def grasp_left_handed(position, yaw):
    c, s = np.cos(yaw), np.sin(yaw)
    return _grasp(position, [c, s, 0], [-s, c, 0], [0, 0, -1])


def branch_sum_of_squares(qs, ok, q_now, v_max):
    return int(np.argmin(np.where(ok, ((qs - q_now) ** 2).sum(axis=1), np.inf)))


def branch_ignores_speeds(qs, ok, q_now, v_max):
    return int(np.argmin(np.where(ok, np.abs(qs - q_now).max(axis=1), np.inf)))


def branch_sum_of_times(
    qs, ok, q_now, v_max
):  # on its failing cases the same branch as the sum of squares
    return int(np.argmin(np.where(ok, (np.abs(qs - q_now) / v_max).sum(axis=1), np.inf)))


def branch_ignores_limits(qs, ok, q_now, v_max):
    return int(np.nanargmin((np.abs(qs - q_now) / v_max).max(axis=1)))


def wilson_wald(k, n):
    import math

    p = k / n
    h = 1.96 * math.sqrt(p * (1 - p) / n)
    return (p - h, p + h)


def wilson_90(k, n, z=1.6448536269514722):
    import math

    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return (c - h, c + h)


def wilson_no_quarter(k, n, z=1.959963984540054):
    import math

    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n) / d
    return (c - h, c + h)


def table2_all_times(recs):
    ok = [r for r in recs if r["success"]]
    return len(ok), len(ok) / len(recs), float(np.mean([r["move_to_target_s"] for r in recs]))


def table2_percent(recs):
    ok = [r for r in recs if r["success"]]
    return len(ok), 100.0 * len(ok) / len(recs), float(np.mean([r["move_to_target_s"] for r in ok]))


def table2_all_completed(recs):
    ok = [r for r in recs if r["success"]]
    return len(recs), len(ok) / len(recs), float(np.mean([r["move_to_target_s"] for r in ok]))


def compose_reversed(T_AB, T_BC):
    return T_BC @ T_AB


def compose_elementwise(T_AB, T_BC):
    return T_AB * T_BC


def compose_inverted(T_AB, T_BC):
    return np.linalg.inv(T_AB) @ T_BC


def tool_up(d1, d2, d3, d4, d5):
    return (d1 + d2 + d3, 0.0, -d4 + d5)


def tool_flange(d1, d2, d3, d4, d5):
    return (d1 + d2 + d3, 0.0, -d4)


def tool_no_d3(d1, d2, d3, d4, d5):
    return (d1 + d2, 0.0, -d4 - d5)


WRONG = [
    ("check_compose", compose_reversed, "you multiplied in the other order"),
    ("check_compose", compose_elementwise, "not element by element"),
    ("check_compose", compose_inverted, "you inverted one of them"),
    ("check_tool_point_at_zero", tool_up, "the tool length d5 goes down"),
    ("check_tool_point_at_zero", tool_flange, "you stopped at the flange"),
    ("check_tool_point_at_zero", tool_no_d3, "the elbow offset d3 runs along x"),
    ("check_wilson", wilson_wald, "this is the normal (Wald) interval"),
    ("check_wilson", wilson_90, "1.645 gives a 90% interval"),
    ("check_wilson", wilson_no_quarter, "you left it out"),
    ("check_table2", table2_all_times, "you also averaged failed trials"),
    ("check_table2", table2_percent, "not a percentage"),
    ("check_table2", table2_all_completed, "counts the successful trials"),
    ("check_rot_z", rot_z_clockwise, "rotation sense is clockwise: use [[c, -s], [s, c]]"),
    ("check_rot_z", rot_z_3x3, "you returned the 3x3 rotation"),
    ("check_rot_z", rot_z_degrees, "theta is in radians"),
    (
        "check_inverse_pose",
        inverse_transpose_all,
        "you transposed the whole 4x4: the translation must be -R^T p",
    ),
    ("check_inverse_pose", inverse_minus_p, "you wrote -p"),
    ("check_inverse_pose", inverse_keep_R, "the rotation block must be R^T"),
    ("check_rotation_angle", angle_unclipped, "clip it"),
    ("check_rotation_angle", angle_degrees, "do not convert with np.degrees"),
    ("check_rotation_angle", angle_no_minus_one, "you forgot the - 1"),
    ("check_rotation_angle", angle_no_half, "you forgot to divide by 2"),
    (
        "check_link_transform",
        link_standard,
        "this is standard DH: the modified convention rotates about x first",
    ),
    ("check_link_transform", link_alpha_sign, "the sign of sin(alpha) is flipped"),
    (
        "check_link_transform",
        link_right_to_left,
        "the same as multiplying the factors right to left",
    ),
    ("check_link_transform", link_a_d_swapped, "a and d are swapped"),
    (
        "check_fk_seed_arm",
        fk_no_offsets,
        "you forgot the theta offsets of pi on joints 4 and 5 (eq. 3: -c4",
    ),
    ("check_fk_seed_arm", fk_with_tool, "this is T_07"),
    ("check_fk_seed_arm", fk_reversed, "you multiplied right to left"),
    ("check_theta1", theta1_one_branch, "theta1 = phi - pi branch missing"),
    ("check_theta1", theta1_single, "theta1 = phi - pi branch missing"),
    ("check_theta1", theta1_arctan, "loses the quadrant"),
    ("check_theta1", theta1_swapped_args, "atan2 takes (y, x)"),
    ("check_theta3", theta3_other_branch, "theta3 is on the other sign branch"),
    ("check_theta3", theta3_atan2_d4_d3, "you used atan2(d4, d3) instead of atan2(d3, d4)"),
    ("check_theta3", theta3_no_d1, "you forgot to subtract the shoulder offset d1"),
    ("check_theta3", theta3_no_two, "you forgot the factor 2"),
    ("check_wrist_flip", flip_no_sign, "theta5 must change sign"),
    ("check_wrist_flip", flip_no_theta6, "theta6 also turns by pi"),
    ("check_wrist_flip", flip_degrees, "the 180 deg of eq. (25) is pi"),
    ("check_central_difference", forward_difference, "this is a forward difference"),
    ("check_central_difference", central_no_two, "divides by 2 h"),
    ("check_central_difference", central_transposed, "you returned the transpose"),
    ("check_dls_step", dls_undamped, "no damping"),
    ("check_dls_step", dls_lam_not_squared, "the damping enters squared"),
    ("check_dls_step", dls_gradient, "gradient (Jacobian-transpose) step"),
    ("check_irb120_arm", irb120_modified, "this is the modified (Craig) convention"),
    ("check_irb120_arm", irb120_no_offset, "the joint offset is missing"),
    ("check_irb120_arm", irb120_degrees, "the angles are in degrees"),
    ("check_fk_standard", fk_standard_as_modified, "this is the modified (Craig) link transform"),
    ("check_fk_standard", fk_standard_no_offset, "the offsets are missing"),
    ("check_centroid", centroid_swapped, "x and y swapped: M10 is the sum of x = column index"),
    ("check_centroid", centroid_from_one, "pixel coordinates start at 0"),
    ("check_centroid", centroid_binary, "each pixel's mass"),
    (
        "check_orientation",
        orientation_raw,
        "you used raw instead of central moments for the orientation",
    ),
    ("check_orientation", orientation_atan, "loses the quadrant"),
    ("check_orientation", orientation_no_half, "you forgot the factor 1/2"),
    ("check_project", project_wrong_frame, "P_C = R^T (P_B - t)"),
    ("check_project", project_no_divide, "you forgot to divide by the depth Z"),
    ("check_project", project_homogeneous, "you returned the homogeneous 3-vector"),
    (
        "check_table_point",
        table_point_unrotated,
        "you forgot to rotate the ray into the base frame",
    ),
    ("check_table_point", table_point_no_K, "without K^-1"),
    ("check_table_point", table_point_zero_plane, "you intersected z_B = 0"),
    ("check_depth_from_pixels", depth_negative, "the disparity is d = u_left - u_right"),
    ("check_depth_from_pixels", depth_inverted, "you computed d / (f b)"),
    ("check_depth_error", depth_error_no_square, "you forgot the square: dZ = Z^2 dd / (f b)"),
    ("check_depth_error", depth_error_no_dd, "you forgot the disparity error"),
    ("check_depth_error", depth_error_upside_down, "upside down"),
    ("check_interaction_matrix", lx_translation_sign, "the translational block has the wrong sign"),
    ("check_interaction_matrix", lx_z_not_inverse, "scale with 1/Z, not Z"),
    (
        "check_interaction_matrix",
        lx_rotation_swapped,
        "x and y are swapped in the rotational block",
    ),
    ("check_ibvs_velocity", ibvs_error_reversed, "opposite sign"),
    ("check_ibvs_velocity", ibvs_transpose, "IBVS uses the pseudo-inverse"),
    ("check_ibvs_velocity", ibvs_stacked_by_coordinate, "stacked point by point"),
    ("check_adaptive_gain", gain_no_floor, "you left out the floor lambda_inf"),
    ("check_adaptive_gain", gain_exponent_undivided, "without the division"),
    ("check_adaptive_gain", gain_prefactor_l0, "is (l0 - linf), not l0"),
    ("check_grasp_pose", grasp_across, "yours lies across it"),
    ("check_grasp_pose", grasp_z_up, "yours points up"),
    ("check_grasp_pose", grasp_left_handed, "left-handed"),
    (
        "check_quickest_branch",
        branch_sum_of_squares,
        "the sum of squared joint changes is not the time of the move",
    ),
    ("check_quickest_branch", branch_ignores_speeds, "each joint has its own speed limit"),
    ("check_quickest_branch", branch_ignores_limits, "outside the joint limits"),
    (
        "check_quickest_branch",
        branch_sum_of_times,
        "the move takes the largest |dq_j| / v_j, not their sum",
    ),
    ("check_motion_model", tm.move_noise_in_world_frame, "the noise is added in the world frame"),
    ("check_motion_model", tm.move_unrotated, "the increment is in the robot frame"),
    ("check_motion_model", tm.move_with_new_heading, "the heading *before* the move"),
    ("check_log_odds_update", tm.log_odds_adds_probabilities, "you added probabilities"),
    ("check_log_odds_update", tm.log_odds_no_prior, "the prior is forgotten"),
    ("check_resample", tm.resample_keeps_weights, "the weights are kept after resampling"),
    ("check_resample", tm.resample_unnormalised, "normalise the weights before the cumulative"),
    ("check_resample", tm.resample_without_offset, "the pointers start at the random offset r"),
    ("check_curvature", tm.curvature_wrong_sign, "the curvature has the wrong sign"),
    ("check_curvature", tm.curvature_in_map_frame, "the carrot is in the map frame"),
    ("check_curvature", tm.curvature_not_rotated, "moved to the base but not turned"),
    ("check_stopping_distance", tm.field_no_reaction, "the reaction time is forgotten"),
    ("check_stopping_distance", tm.field_no_two, "is v^2 / (2 a), not v^2 / a"),
    ("check_heartbeat_timeout", tm.timeout_in_ticks, "ticks taken for seconds"),
    ("check_heartbeat_timeout", tm.timeout_one_tick, "raises false alarms"),
    ("check_power_up_order", tm.order_reversed, "this is the power-down order"),
    ("check_power_up_order", tm.order_arm_first, "the arm is powered up before the simulator"),
    ("check_process_that_stopped", tm.stopped_first_gone, "a process can hang"),
    ("check_process_that_stopped", tm.stopped_the_simulator, "the simulator does not stop"),
]


@pytest.mark.parametrize(
    "check, answer, hint", WRONG, ids=lambda x: getattr(x, "__name__", None) or str(x)[:12]
)
def test_wrong_answer_gets_its_hint(check, answer, hint):
    res = getattr(checks, check)(answer, raise_on_fail=False)
    assert res.status == "failed", res
    assert res.hint is not None and hint in res.hint, (
        f"expected hint containing {hint!r}, got:\n{res}"
    )


def test_every_exercise_has_two_wrong_answers():
    counts = {ex.check: 0 for ex in checks.EXERCISES.values()}
    for check, _, _ in WRONG:
        counts[check] += 1
    assert all(n >= 2 for n in counts.values()), counts


@pytest.mark.parametrize("check", sorted(ex.check for ex in checks.EXERCISES.values()))
def test_failing_check_raises_with_hint_in_message(check):
    answer = next(a for c, a, _ in WRONG if c == check)
    with pytest.raises(checks.ExerciseFailed) as info:
        getattr(checks, check)(answer)
    assert "FAILED" in str(info.value) and "hint:" in str(info.value)
    assert info.value.result.points == 0.0


def test_error_in_student_code_is_reported_not_raised():
    def broken(theta):
        return undefined_name  # noqa: F821

    res = checks.check_rot_z(broken, raise_on_fail=False)
    assert res.status == "failed" and "NameError" in res.message


def test_not_a_function():
    res = checks.check_rot_z(None, raise_on_fail=False)
    assert res.status == "failed" and "expected your function" in res.message


def test_results_are_recorded(tmp_path, monkeypatch):
    path = tmp_path / "results.jsonl"
    monkeypatch.setenv(checks.RESULTS_ENV, str(path))
    checks.check_rot_z(rot_z_clockwise, raise_on_fail=False)
    import json

    rec = [json.loads(line) for line in path.read_text().splitlines()]
    assert (
        rec[0]["exercise"] == "01.rot_z"
        and rec[0]["status"] == "failed"
        and rec[0]["points"] == 0.0
    )


def test_all_nan_answers_alone_do_not_name_a_mistake():
    from labkit.checks._core import Case, Mistake, run_check

    cases = [Case((x,), f"x = {x}") for x in (2.0, 3.0)]
    mistakes = [Mistake("NaN everywhere, like you", predict=lambda x: math.nan)]
    res = run_check(
        "01.rot_z", lambda x: math.nan, cases, lambda x: x, mistakes, raise_on_fail=False
    )
    assert res.status == "failed" and res.hint is None, res
    # one case matched on a finite value is enough evidence for the NaN ones
    cases.append(Case((4.0,), "x = 4.0"))
    res = run_check(
        "01.rot_z",
        lambda x: math.nan if x < 4 else -x,
        cases,
        lambda x: x,
        [Mistake("the sign", predict=lambda x: math.nan if x < 4 else -x)],
        raise_on_fail=False,
    )
    assert res.hint == "the sign", res


def _captured_checks(monkeypatch):
    """Every exercise's cases, reference, mistakes, compare and postprocess, as its check passes
    them to run_check."""
    import importlib

    from labkit.checks import _core

    captured = {}

    def capture(exercise_id, student, cases, reference, mistakes=(), compare=None, **kw):
        postprocess = kw.get("postprocess")
        captured[exercise_id] = (cases, reference, mistakes, compare, postprocess)
        return _core.run_check(
            exercise_id, student, cases[:1], reference, (), compare, False, postprocess
        )

    for ex in checks.EXERCISES.values():
        check = getattr(checks, ex.check)
        monkeypatch.setattr(importlib.import_module(check.__module__), "run_check", capture)
        check(lambda *args: None, raise_on_fail=False)
    return captured


def test_every_predicted_mistake_gets_its_own_hint(monkeypatch):
    """A student who makes exactly a predicted mistake is told that mistake (none is shadowed by
    another)."""
    from labkit.checks._core import run_check

    captured = _captured_checks(monkeypatch)
    assert set(captured) == set(checks.EXERCISES)
    shadowed = []
    for eid, (cases, reference, mistakes, compare, postprocess) in captured.items():
        for m in mistakes:
            if m.predict is not None:

                def student(*args, predict=m.predict):  # a student's function, not the kit's
                    return predict(*args)

                res = run_check(
                    eid, student, cases, reference, mistakes, compare, False, postprocess
                )
                if res.hint != m.hint:
                    shadowed.append((eid, m.hint[:60], res.hint and res.hint[:60]))
    assert not shadowed, shadowed
