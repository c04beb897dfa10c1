r"""meshcat 3D views, one module per thing drawn: the arm, the camera, the bench, a replay.

* :mod:`~labkit.viz.meshcat_views.arm` -- the arm from its DH chain (:func:`show_arm`), its 8 IK
  branches as labelled ghosts (:func:`show_ik_branches`), a trajectory (:func:`animate_trajectory`);
* :mod:`~labkit.viz.meshcat_views.camera` -- a pinhole camera's frustum and image
  (:func:`show_camera`);
* :mod:`~labkit.viz.meshcat_views.bench` -- the bench of section 4.1 and its produce
  (:func:`show_bench`, :func:`show_produce`);
* :mod:`~labkit.viz.meshcat_views.replay` -- a recorded pick, animated (:func:`replay`);
* :mod:`~labkit.viz.meshcat_views.greenhouse` -- a recorded greenhouse pick, animated
  (:func:`show_greenhouse_replay`);
* :mod:`~labkit.viz.meshcat_views.row` -- a recorded row harvest, animated
  (:func:`show_row_replay`);
* :mod:`~labkit.viz.meshcat_views.scene` -- the Visualizer (:func:`scene`, :func:`display`), the
  view camera (:func:`set_view`, :func:`fit_view`) and the plumbing the views share.

Every view draws into a meshcat :class:`~meshcat.Visualizer` ``vis``: the kernel's live viewer
(:func:`labkit.viz.viewer`) or a self-contained static scene (:func:`labkit.viz.static_visualizer`),
chosen by :func:`scene`. :func:`display` shows either in a notebook and
:func:`labkit.viz.export_html` writes either as an HTML file that works offline.

All positions are in the robot's base frame 0 (paper eq. 3), metres; the arm is posed with
:math:`{}^0T_i` of each DH frame (:func:`frame_poses`), so what you see is ``SEED_ARM.fk``.
A scene holds one animation (meshcat's limit): :func:`animate_trajectory` and :func:`replay`
each set it.

Examples
--------
>>> import numpy as np
>>> from labkit.viz import static_visualizer, show_arm, scene_paths
>>> vis = static_visualizer()
>>> arm = show_arm(vis, [0.0, 0.6, 1.6, 0.0, 0.9, 0.0])
>>> "/meshcat/arm/frame3/link3_0" in scene_paths(vis)
True
"""

from labkit.viz.meshcat_views.arm import (
    BRANCH_COLOURS,
    LABEL_HEIGHT,
    LABEL_LIFT,
    animate_trajectory,
    draw_arm,
    frame_poses,
    pose_arm,
    show_arm,
    show_ik_branches,
)
from labkit.viz.meshcat_views.bench import show_bench, show_produce
from labkit.viz.meshcat_views.camera import depth_to_plane, show_camera
from labkit.viz.meshcat_views.greenhouse import show_greenhouse_replay
from labkit.viz.meshcat_views.replay import replay
from labkit.viz.meshcat_views.row import show_row_replay
from labkit.viz.meshcat_views.scene import (
    ANIMATION_FPS,
    DEFAULT_EYE,
    display,
    fit_view,
    live_possible,
    scene,
    set_view,
)

__all__ = [
    "frame_poses",
    "draw_arm",
    "pose_arm",
    "show_arm",
    "show_ik_branches",
    "animate_trajectory",
    "show_camera",
    "depth_to_plane",
    "show_bench",
    "show_produce",
    "replay",
    "show_greenhouse_replay",
    "show_row_replay",
    "set_view",
    "fit_view",
    "scene",
    "display",
    "live_possible",
    "BRANCH_COLOURS",
    "LABEL_HEIGHT",
    "LABEL_LIFT",
    "ANIMATION_FPS",
    "DEFAULT_EYE",
]
