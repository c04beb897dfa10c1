"""matplotlib figures of the arm: the 3D line drawing used where no browser is at hand."""

from __future__ import annotations

import numpy as np

from labkit._validate import as_joints

__all__ = ["joint_positions", "plot_arm"]


def joint_positions(q, arm=None) -> np.ndarray:
    """Origins of DH frames 0..6 and the tool frame 7 for joints ``q`` (..., 6); shape (..., 8, 3).

    Frames 4, 5 and 6 share the wrist centre (the paper's remark after eq. 2), so the drawing has
    a kink at the elbow offset d3 and a straight tool.

    >>> import numpy as np
    >>> from labkit.kinematics import SEED_ARM
    >>> P = joint_positions(np.zeros(6))
    >>> P.shape, bool(np.allclose(P[6], SEED_ARM.fk(np.zeros(6))[:3, 3]))
    ((8, 3), True)
    """
    from labkit.kinematics import SEED_ARM

    arm = SEED_ARM if arm is None else arm
    q = as_joints(q)
    Ts = arm.dh.link_transforms(q)
    T = np.broadcast_to(np.eye(4), q.shape[:-1] + (4, 4))
    out = [T[..., :3, 3]]
    for A in Ts:
        T = T @ A
        out.append(T[..., :3, 3])
    return np.stack(out, axis=-2)


def plot_arm(q, ax=None, arm=None, color="C0", label=None, frames: bool = True, alpha: float = 1.0):
    """Draw the arm at joints ``q`` (6,) as a 3D line drawing; returns the Axes.

    Parameters
    ----------
    q : array_like, shape (6,)
    ax : mpl_toolkits.mplot3d.Axes3D, optional
        Drawn into a new figure if omitted.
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
    import matplotlib.pyplot as plt

    from labkit.kinematics import SEED_ARM

    arm = SEED_ARM if arm is None else arm
    q = as_joints(q)
    if q.shape != (6,):
        from labkit.errors import ShapeError

        raise ShapeError(f"plot_arm draws one configuration: expected q of shape (6,), got {q.shape}")
    if ax is None:
        fig = plt.figure(figsize=(5, 5))
        ax = fig.add_subplot(projection="3d")
    P = joint_positions(q, arm)
    ax.plot(P[:, 0], P[:, 1], P[:, 2], "-o", color=color, lw=3, ms=4, label=label, alpha=alpha)
    if frames:
        T = arm.fk_tool(q)
        s = 0.06
        for k, c in enumerate("rgb"):
            e = T[:3, 3] + s * T[:3, k]
            ax.plot(*np.stack([T[:3, 3], e]).T, color=c, lw=2, alpha=alpha)
    lim = sum(arm.reach[1:]) + arm.d5
    ax.set_xlim(-lim, lim)
    ax.set_ylim(-lim, lim)
    ax.set_zlim(-lim, lim)
    ax.set_xlabel("x0 / m")
    ax.set_ylabel("y0 / m")
    ax.set_zlabel("z0 / m")
    ax.set_box_aspect((1, 1, 1))
    return ax
