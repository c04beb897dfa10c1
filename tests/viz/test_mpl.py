"""matplotlib fallbacks of the meshcat views (for exported reports)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from labkit.kinematics import SEED_ARM, trapezoidal  # noqa: E402
from labkit.viz import joint_positions, plot_arm, plot_camera, plot_ik_branches, plot_trajectory  # noqa: E402
from labkit.viz.cli import DEFAULT_IK_Q  # noqa: E402


def test_plot_arm_draws_the_frame_origins(q_reach):
    ax = plot_arm(q_reach)
    xs, ys, zs = ax.lines[0].get_data_3d()
    assert np.allclose(np.column_stack([xs, ys, zs]), joint_positions(q_reach))
    plt.close("all")


def test_ik_branches_one_line_each_ending_on_the_target():
    T_06 = SEED_ARM.fk(np.array(DEFAULT_IK_Q))
    ax, sol = plot_ik_branches(T_06)
    assert len(ax.lines) == 8
    for line in ax.lines:
        xs, ys, zs = line.get_data_3d()
        assert np.allclose([xs[6], ys[6], zs[6]], T_06[:3, 3])  # frame 6 (the flange) on the target
    plt.close("all")


def test_trajectory_and_camera_figures():
    traj = trapezoidal(np.zeros(6), np.array([1.0, 0.5, 1.0, 0.0, 0.8, 0.0]))
    ax = plot_trajectory(traj, n_poses=3)
    xs, ys, zs = ax.lines[0].get_data_3d()
    assert np.allclose([xs[-1], ys[-1], zs[-1]], SEED_ARM.fk_tool(traj.q[-1])[:3, 3])
    K = np.array([[500.0, 0, 319.5], [0, 500.0, 239.5], [0, 0, 1]])
    ax = plot_camera(K, np.eye(4), 640, 480, depth=1.0)
    xs, ys, zs = ax.lines[0].get_data_3d()
    assert np.allclose([xs[0], ys[0], zs[0]], [-0.64, -0.48, 1.0])
    plt.close("all")
