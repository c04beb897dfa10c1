"""Figures of a servo run: feature paths in the image, error norms (log scale), velocities."""

from __future__ import annotations

import numpy as np

__all__ = ["plot_result"]


def plot_result(result, path=None, run: int = 0, title: str = ""):
    """Three panels for run ``run`` of a :class:`~labkit.servo.sim.ServoResult`; saved to
    ``path`` if given.

    Left: each feature's path in the image (start o, goal x). Middle: the largest pixel
    error, the position error (mm) and the orientation error (deg) per iteration, log scale
    -- an exponential decay is a straight line. Right: the six camera-twist components.

    >>> from labkit.servo.sim import Scenario, make_law, random_starts, simulate
    >>> sc = Scenario.eye_in_hand()
    >>> fig = plot_result(simulate(sc, make_law("ibvs", sc), random_starts(sc, 1)))
    >>> len(fig.axes)
    3
    """
    import matplotlib

    if path is not None:
        matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    n = int(result.iterations[run])
    uv = result.uv[: n + 1, run]
    fig, ax = plt.subplots(1, 3, figsize=(15, 4.5))
    for i in range(uv.shape[1]):
        ax[0].plot(uv[:, i, 0], uv[:, i, 1], "-", lw=1)
        ax[0].plot(uv[0, i, 0], uv[0, i, 1], "o", color="grey")
        ax[0].plot(result.uv_star[i, 0], result.uv_star[i, 1], "x", color="k")
    ax[0].invert_yaxis()
    ax[0].set_aspect("equal")
    ax[0].set(xlabel="u (px)", ylabel="v (px)", title="features in the image")
    k = np.arange(n + 1)
    tiny = 1e-12
    ax[1].semilogy(k, np.maximum(result.error_px[: n + 1, run], tiny), label="image error (px)")
    ax[1].semilogy(
        k, np.maximum(1e3 * result.error_m[: n + 1, run], tiny), label="position error (mm)"
    )
    ax[1].semilogy(
        k, np.maximum(result.error_deg[: n + 1, run], tiny), label="rotation error (deg)"
    )
    ax[1].set(xlabel="iteration", title=f"errors: {result.reason[run]}")
    ax[1].legend()
    tw = result.twist[:n, run]
    for j, name in enumerate(("vx", "vy", "vz", "wx", "wy", "wz")):
        ax[2].plot(np.arange(len(tw)), tw[:, j], label=name)
    ax[2].set(xlabel="iteration", ylabel="m/s, rad/s", title="camera twist")
    ax[2].legend(ncol=2)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=100)
        plt.close(fig)
    return fig
