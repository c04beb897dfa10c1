"""matplotlib fallbacks of the meshcat views (for exported reports)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

from types import SimpleNamespace  # noqa: E402

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from labkit.errors import ConfigurationError, ShapeError  # noqa: E402
from labkit.kinematics import SEED_ARM, trapezoidal  # noqa: E402
from labkit.viz import (  # noqa: E402
    animate_trajectory,
    frame_poses,
    plot_arm,
    plot_camera,
    plot_ik_branches,
    plot_trajectory,
    show_camera,
    static_visualizer,
)
from labkit.viz.cli import DEFAULT_IK_Q  # noqa: E402


def test_plot_arm_draws_the_frame_origins(q_reach):
    ax = plot_arm(q_reach)
    xs, ys, zs = ax.lines[0].get_data_3d()
    P = np.column_stack([xs, ys, zs])
    assert P.shape == (8, 3) and np.allclose(P[0], 0.0)  # the base frame's origin first
    assert np.allclose(P[6], SEED_ARM.fk(q_reach)[:3, 3]) and np.allclose(
        P[7], SEED_ARM.fk_tool(q_reach)[:3, 3]
    )
    assert np.allclose(P[4], P[6]) and np.allclose(
        P[5], P[6]
    )  # frames 4, 5 and 6 share the wrist centre
    # the shoulder and elbow frames as the meshcat view chains them (its own code, checked
    # against fk)
    assert np.allclose(P[1:4], frame_poses(q_reach)[1:4, :3, 3])
    plt.close("all")


@pytest.mark.parametrize("name", ["panda", "ur5"])
def test_plot_arm_draws_any_arm_from_fk_all(name):
    """Another arm is drawn from its own table: frame origins of fk_all, then the tool."""
    from labkit.kinematics import models

    arm = models.get(name)
    q = arm.random_joints(seed=4)
    ax = plot_arm(q, arm=arm)
    xs, ys, zs = ax.lines[0].get_data_3d()
    P = np.column_stack([xs, ys, zs])
    assert P.shape == (arm.n + 2, 3)
    assert np.allclose(P[:-1], arm.fk_all(q)[:, :3, 3])
    assert np.allclose(P[-1], arm.fk_tool(q)[:3, 3])
    with pytest.raises(ShapeError):
        plot_arm(np.zeros(6) if arm.n != 6 else np.zeros(7), arm=arm)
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


K_VGA = np.array([[500.0, 0, 319.5], [0, 500.0, 239.5], [0, 0, 1]])


@pytest.mark.parametrize(
    "kwargs, error, match",
    [
        (dict(depth=-0.1), ConfigurationError, "depth must be a positive distance"),
        (dict(depth=0.0), ConfigurationError, "depth must be a positive distance"),
        (dict(width=0), ConfigurationError, "image size must be positive"),
        (dict(height=-480), ConfigurationError, "image size must be positive"),
        (dict(width="wide"), ConfigurationError, "whole numbers of pixels"),
        (dict(K=np.stack([K_VGA, K_VGA])), ShapeError, "one intrinsics matrix K"),
        (dict(T_BC=np.stack([np.eye(4)] * 2)), ShapeError, "one camera pose T_BC"),
    ],
    ids=[
        "negative depth",
        "zero depth",
        "zero width",
        "negative height",
        "text width",
        "batch K",
        "batch T_BC",
    ],
)
@pytest.mark.parametrize("draw", ["plot_camera", "show_camera"])
def test_camera_views_check_their_input(draw, kwargs, error, match):
    args = dict(K=K_VGA, T_BC=np.eye(4), width=640, height=480, depth=0.3) | kwargs
    with pytest.raises(error, match=f"{draw}: .*{match}"):
        if draw == "plot_camera":
            plot_camera(**args)
        else:
            show_camera(static_visualizer(), **args)
    plt.close("all")


@pytest.mark.parametrize(
    "traj, error, match",
    [
        (np.zeros((5, 6)), ConfigurationError, "needs a trajectory with t"),
        (SimpleNamespace(t=np.zeros(1), q=np.zeros(6)), ShapeError, r"traj.q of shape \(M, 6\)"),
        (
            SimpleNamespace(t=np.zeros(3), q=np.zeros((4, 6))),
            ShapeError,
            r"got \(3,\) and \(4, 6\)",
        ),
        (SimpleNamespace(t=np.zeros(0), q=np.zeros((0, 6))), ShapeError, "M >= 1"),
        (
            SimpleNamespace(t=np.array([0.0, 2.0, 1.0]), q=np.zeros((3, 6))),
            ConfigurationError,
            "must not decrease",
        ),
    ],
    ids=["array", "one q", "lengths", "empty", "decreasing"],
)
@pytest.mark.parametrize("draw", ["plot_trajectory", "animate_trajectory"])
def test_trajectory_views_check_their_input(draw, traj, error, match):
    with pytest.raises(error, match=f"{draw}.*{match}"):
        if draw == "plot_trajectory":
            plot_trajectory(traj)
        else:
            animate_trajectory(static_visualizer(), traj)
    plt.close("all")
