"""matplotlib figures of the arm: the 3D line drawing used where no browser is at hand."""

from __future__ import annotations

import numpy as np

from labkit._validate import as_joints

__all__ = ["joint_positions", "plot_arm", "plot_ik_branches", "plot_trajectory", "plot_camera"]


def joint_positions(q, arm=None) -> np.ndarray:
    """Origins of DH frames 0..n and of the tool frame for joints ``q`` (..., n) of any
    :class:`~labkit.kinematics.SerialArm` (the seed arm by default), from ``arm.fk_all`` and
    ``arm.fk_tool``; shape (..., n + 2, 3).

    For the seed arm frames 4, 5 and 6 share the wrist centre (the paper's remark after eq. 2), so
    the drawing has a kink at the elbow offset d3 and a straight tool.

    >>> import numpy as np
    >>> from labkit.kinematics import SEED_ARM, models
    >>> P = joint_positions(np.zeros(6))
    >>> P.shape, bool(np.allclose(P[6], SEED_ARM.fk(np.zeros(6))[:3, 3]))
    ((8, 3), True)
    >>> joint_positions(np.zeros(7), models.get("panda")).shape
    (9, 3)
    """
    from labkit.kinematics import SEED_ARM

    arm = SEED_ARM if arm is None else arm
    q = as_joints(q, arm.n)
    frames = arm.fk_all(q)[..., :3, 3]
    tool = arm.fk_tool(q)[..., None, :3, 3]
    return np.concatenate([frames, tool], axis=-2)


def plot_arm(q, ax=None, arm=None, color="C0", label=None, frames: bool = True, alpha: float = 1.0):
    """Draw any serial arm at joints ``q`` (n,) as a 3D line through its DH frame origins
    (:func:`joint_positions`, from ``arm.fk_all``); returns the Axes.

    Parameters
    ----------
    q : array_like, shape (n,)
    ax : mpl_toolkits.mplot3d.Axes3D, optional
        Drawn into a new figure if omitted.
    arm : labkit.kinematics.SerialArm, optional
        The seed arm by default; any other arm is drawn from its own table.
    frames : bool
        Draw the tool frame's axes (x red, y green, z blue).

    Examples
    --------
    >>> import numpy as np, matplotlib
    >>> matplotlib.use("Agg")
    >>> ax = plot_arm(np.array([0.0, 0.6, 1.6, 0.0, 0.9, 0.0]))
    >>> len(ax.lines) >= 1
    True
    """
    from labkit.errors import ShapeError
    from labkit.kinematics import SEED_ARM

    arm = SEED_ARM if arm is None else arm
    q = as_joints(q, arm.n)
    if q.shape != (arm.n,):
        raise ShapeError(
            f"plot_arm draws one configuration: expected q of shape ({arm.n},), got {q.shape}"
        )
    ax = _axes3d(ax)
    P = joint_positions(q, arm)
    ax.plot(P[:, 0], P[:, 1], P[:, 2], "-o", color=color, lw=3, ms=4, label=label, alpha=alpha)
    if frames:
        T = arm.fk_tool(q)
        s = 0.06
        for k, c in enumerate("rgb"):
            e = T[:3, 3] + s * T[:3, k]
            ax.plot(*np.stack([T[:3, 3], e]).T, color=c, lw=2, alpha=alpha)
    if hasattr(arm, "reach") and hasattr(arm, "d5"):  # the seed arm's family: its old box
        centre, lim = np.zeros(3), sum(arm.reach[1:]) + arm.d5
    else:  # any arm: a cube around frame 0 holding everything the arm can reach
        centre = arm.base[:3, 3]
        lim = arm.max_reach + float(np.linalg.norm(arm.tool[:3, 3]))
    ax.set_xlim(centre[0] - lim, centre[0] + lim)
    ax.set_ylim(centre[1] - lim, centre[1] + lim)
    ax.set_zlim(centre[2] - lim, centre[2] + lim)
    ax.set_xlabel("x0 / m")
    ax.set_ylabel("y0 / m")
    ax.set_zlabel("z0 / m")
    ax.set_box_aspect((1, 1, 1))
    return ax


def trajectory_arrays(traj, who: str) -> tuple[np.ndarray, np.ndarray]:
    """``(t (M,), q (M, 6))`` of a trajectory, checked; ``who`` names the caller in the error.

    >>> from labkit.kinematics import trapezoidal
    >>> t, q = trajectory_arrays(trapezoidal(np.zeros(6), np.ones(6)), "plot_trajectory")
    >>> t.shape[0] == q.shape[0], q.shape[1]
    (True, 6)
    >>> trajectory_arrays(np.zeros((5, 6)), "plot_trajectory")
    Traceback (most recent call last):
    ...
    labkit.errors.ConfigurationError: plot_trajectory needs a trajectory with t (M,) and q (M, 6),
    e.g. labkit.kinematics.trapezoidal(q0, q1); got ndarray
    """
    from labkit._validate import as_float_array
    from labkit.errors import ConfigurationError, ShapeError

    try:
        t, q = traj.t, traj.q
    except AttributeError:
        raise ConfigurationError(
            f"{who} needs a trajectory with t (M,) and q (M, 6), "
            f"e.g. labkit.kinematics.trapezoidal(q0, q1); got {type(traj).__name__}"
        ) from None
    t = as_float_array(t, "traj.t", ())
    q = as_joints(q, name="traj.q")
    if t.ndim != 1 or q.ndim != 2 or q.shape[0] != t.shape[0] or t.shape[0] < 1:
        raise ShapeError(
            f"{who}: expected traj.t of shape (M,) and traj.q of shape (M, 6) with M >= 1, "
            f"got {t.shape} and {q.shape}"
        )
    if np.any(np.diff(t) < 0):
        raise ConfigurationError(f"{who}: traj.t must not decrease (sort the samples by time)")
    return t, q


def frustum_corners(K, T_BC, width, height, depth, who: str) -> tuple[np.ndarray, np.ndarray]:
    r"""``(T_BC (4, 4), corners (4, 3))``: the image corners, pixels
    :math:`(-\tfrac12, -\tfrac12)` to :math:`(w - \tfrac12, h - \tfrac12)`, back-projected to
    ``depth`` m in the camera frame, after checking the inputs (``who`` names the caller in the
    error).

    >>> K = np.array([[500.0, 0, 319.5], [0, 500.0, 239.5], [0, 0, 1]])
    >>> frustum_corners(K, np.eye(4), 640, 480, 1.0, "plot_camera")[1][0].round(3) + 0.0
    array([-0.64, -0.48,  1.  ])
    """
    from labkit._validate import as_float_array, as_poses
    from labkit.errors import ConfigurationError, ShapeError

    K = as_float_array(K, "K", (3, 3))
    if K.shape != (3, 3):
        raise ShapeError(f"{who}: expected one intrinsics matrix K of shape (3, 3), got {K.shape}")
    T_BC = as_poses(T_BC, "T_BC")
    if T_BC.shape != (4, 4):
        raise ShapeError(f"{who}: expected one camera pose T_BC of shape (4, 4), got {T_BC.shape}")
    try:
        w, h, depth = int(width), int(height), float(depth)
    except (TypeError, ValueError):
        raise ConfigurationError(
            f"{who}: width and height must be whole numbers of pixels and depth a "
            f"number (m), got {width!r}, {height!r}, {depth!r}"
        ) from None
    if w < 1 or h < 1:
        raise ConfigurationError(
            f"{who}: image size must be positive, got {width} x {height} pixels"
        )
    if not depth > 0 or not np.isfinite(depth):
        raise ConfigurationError(
            f"{who}: depth must be a positive distance (m) along the optical axis, got {depth}"
        )
    uv = np.array([[-0.5, -0.5], [w - 0.5, -0.5], [w - 0.5, h - 0.5], [-0.5, h - 0.5]])
    rays = np.linalg.solve(K, np.column_stack([uv, np.ones(4)]).T).T
    return T_BC, depth * rays / rays[:, 2:]


def _axes3d(ax):
    import matplotlib.pyplot as plt

    if ax is None:
        fig = plt.figure(figsize=(5, 5))
        ax = fig.add_subplot(projection="3d")
    return ax


def plot_ik_branches(T_06, ax=None, arm=None, only_within_limits: bool = False):
    """Every closed-form IK branch of flange pose ``T_06`` (4, 4) as a line drawing, one colour
    each, labelled in the legend (the matplotlib version of :func:`labkit.viz.show_ik_branches`).

    Returns ``(ax, sol)`` with the :class:`~labkit.kinematics.IKSolution`.

    >>> import numpy as np, matplotlib
    >>> matplotlib.use("Agg")
    >>> from labkit.kinematics import SEED_ARM
    >>> ax, sol = plot_ik_branches(SEED_ARM.fk([0.2, 0.6, 1.6, 0.3, 0.9, 0.1]))
    >>> len(ax.get_legend().get_texts()) == int(sol.valid.sum())
    True
    """
    from labkit._validate import as_poses
    from labkit.errors import ShapeError
    from labkit.kinematics import SEED_ARM

    arm = SEED_ARM if arm is None else arm
    T_06 = as_poses(T_06, "T_06")
    if T_06.shape != (4, 4):
        raise ShapeError(
            f"plot_ik_branches draws one pose: expected T_06 of shape (4, 4), got {T_06.shape}"
        )
    sol = arm.ik(T_06)
    ax = _axes3d(ax)
    for b in range(sol.q.shape[-2]):
        if sol.valid[b] and (sol.within_limits[b] or not only_within_limits):
            label = sol.labels[b] + ("" if sol.within_limits[b] else " (limits)")
            plot_arm(sol.q[b], ax=ax, arm=arm, color=f"C{b}", label=label, frames=False, alpha=0.8)
    ax.legend(fontsize="small", loc="upper left")
    return ax, sol


def plot_trajectory(traj, ax=None, arm=None, n_poses: int = 5):
    """A joint trajectory (``t`` (M,), ``q`` (M, 6)) as ``n_poses`` arm drawings fading in and
    the tool path.

    >>> import numpy as np, matplotlib
    >>> matplotlib.use("Agg")
    >>> from labkit.kinematics import trapezoidal
    >>> ax = plot_trajectory(trapezoidal(np.zeros(6), np.array([1.0, 0.5, 1.0, 0.0, 0.8, 0.0])))
    >>> len(ax.lines) > 5
    True
    """
    from labkit.kinematics import SEED_ARM

    arm = SEED_ARM if arm is None else arm
    _, q = trajectory_arrays(traj, "plot_trajectory")
    ax = _axes3d(ax)
    P = joint_positions(q, arm)[:, -1]
    ax.plot(P[:, 0], P[:, 1], P[:, 2], color="C3", lw=1.5, label="tool path")
    picks = np.unique(np.linspace(0, len(q) - 1, max(int(n_poses), 2)).round().astype(int))
    for k, i in enumerate(picks):
        plot_arm(
            q[i],
            ax=ax,
            arm=arm,
            color="C0",
            frames=i == picks[-1],
            alpha=0.25 + 0.75 * k / max(len(picks) - 1, 1),
        )
    return ax


def plot_camera(K, T_BC, width: int, height: int, ax=None, depth: float = 0.3, color="k"):
    """A pinhole camera as its frustum ``depth`` m deep (the matplotlib version of
    :func:`labkit.viz.show_camera`).

    >>> import numpy as np, matplotlib
    >>> matplotlib.use("Agg")
    >>> K = np.array([[500.0, 0, 319.5], [0, 500.0, 239.5], [0, 0, 1]])
    >>> len(plot_camera(K, np.eye(4), 640, 480).lines)
    2
    """
    T_BC, C = frustum_corners(K, T_BC, width, height, depth, "plot_camera")
    P = (T_BC[:3, :3] @ C.T).T + T_BC[:3, 3]
    o = T_BC[:3, 3]
    ax = _axes3d(ax)
    loop = np.vstack([P, P[:1]])
    ax.plot(loop[:, 0], loop[:, 1], loop[:, 2], color=color, lw=1.5)
    rays_xyz = np.stack([np.broadcast_to(o, P.shape), P, np.full(P.shape, np.nan)], 1).reshape(
        -1, 3
    )
    ax.plot(rays_xyz[:, 0], rays_xyz[:, 1], rays_xyz[:, 2], color=color, lw=0.8)
    return ax
