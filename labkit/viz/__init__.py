"""Pictures: meshcat 3D views and matplotlib figures (fallbacks for exported reports).

The meshcat names are imported on first use, so ``from labkit.viz import plot_arm`` does not
load meshcat.

>>> import labkit.viz as viz
>>> callable(viz.show_arm), callable(viz.plot_arm)
(True, True)
"""

import importlib

from labkit.viz.mpl import joint_positions, plot_arm, plot_camera, plot_ik_branches, plot_trajectory

_LAZY = {
    "labkit.viz.meshcat_views": (
        "frame_poses",
        "draw_arm",
        "pose_arm",
        "show_arm",
        "show_ik_branches",
        "animate_trajectory",
        "show_camera",
        "show_bench",
        "show_produce",
        "replay",
        "set_view",
        "fit_view",
        "scene",
        "display",
        "live_possible",
    ),
    "labkit.viz.static": ("static_visualizer", "export_html", "scene_paths", "html_cell"),
    "labkit.viz.server": ("viewer", "shutdown_viewer", "viewer_running"),
}
_WHERE = {name: mod for mod, names in _LAZY.items() for name in names}

__all__ = [
    "plot_arm",
    "joint_positions",
    "plot_ik_branches",
    "plot_trajectory",
    "plot_camera",
    *_WHERE,
]


def __getattr__(name):
    if name in _WHERE:
        return getattr(importlib.import_module(_WHERE[name]), name)
    raise AttributeError(f"module 'labkit.viz' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_WHERE))
