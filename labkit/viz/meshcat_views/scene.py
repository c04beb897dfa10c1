"""The scene: which Visualizer to draw into, the view camera, and what every view shares.

:func:`scene` gives the kernel's live viewer or a self-contained static scene, :func:`display`
shows either in a notebook, :func:`set_view` and :func:`fit_view` aim meshcat's view camera. The
helpers below them (a drawn line, an animation clip of poses, resampling at
:data:`ANIMATION_FPS`) are the plumbing the other views build on.
"""

from __future__ import annotations

import os

import numpy as np

from labkit._validate import as_float_array
from labkit.errors import ConfigurationError, ShapeError
from labkit.kinematics.dh import trans
from labkit.kinematics.rotations import quat_xyzw_from_matrix
from labkit.viz._meshcat import g, meshcat

__all__ = [
    "scene",
    "display",
    "live_possible",
    "set_view",
    "fit_view",
    "ANIMATION_FPS",
    "DEFAULT_EYE",
    "DEFAULT_TARGET",
    "MAX_ANIMATION_FRAMES",
    "VIEWER_ENV",
]

#: Frames per second of exported animations.
ANIMATION_FPS = 30.0
#: Most frames one animation may have (55 min at :data:`ANIMATION_FPS`); a longer one is refused
#: before it is resampled.
MAX_ANIMATION_FRAMES = 10**5
#: Where the view camera sits (base frame, m) unless told otherwise, and what it looks at.
DEFAULT_EYE = (1.0, -0.85, 0.45)
DEFAULT_TARGET = (0.18, 0.05, -0.1)
#: meshcat's view camera: vertical field of view (deg), three.js's PerspectiveCamera default there.
VIEW_FOV_DEG = 75.0
#: The environment variable that picks :func:`scene`'s viewer: ``static`` (default) or ``live``.
VIEWER_ENV = "LABKIT_VIEWER"
#: Its values ("" is unset: static).
VIEWER_CHOICES = ("", "static", "live")
#: Colour of drawn paths (the tool's trace).
PATH_COLOUR = 0xD62728


def arm_or_default(arm):
    """``arm``, or the seed arm when it is None."""
    if arm is None:
        from labkit.kinematics import SEED_ARM

        return SEED_ARM
    return arm


def resample(t, X, fps: float) -> tuple[np.ndarray, np.ndarray]:
    """Samples ``X`` (M, ...) at times ``t`` (M,), linearly interpolated at ``k / fps`` from t[0] to
    t[-1]; refused beyond :data:`MAX_ANIMATION_FRAMES`."""
    t = np.asarray(t, dtype=np.float64) - float(t[0])
    X = np.asarray(X, dtype=np.float64)
    frames = np.floor(t[-1] * fps + 1e-9) + 2  # + 1 for t = 0, + 1 for an end between frames
    if not frames <= MAX_ANIMATION_FRAMES:
        raise ConfigurationError(
            f"an animation of {t[-1]:.6g} s at {fps:g} frames/s needs {frames:.6g} frames, more "
            f"than MAX_ANIMATION_FRAMES = {MAX_ANIMATION_FRAMES}; animate a shorter stretch"
        )
    n = int(frames) - 1
    tk = np.arange(n) / fps
    if tk[-1] < t[-1] - 1e-9:
        tk = np.append(tk, t[-1])
    i = np.clip(np.searchsorted(t, tk, side="right") - 1, 0, max(len(t) - 2, 0))
    if len(t) == 1:
        return tk[:1], X[:1]
    w = ((tk - t[i]) / np.maximum(t[i + 1] - t[i], 1e-12)).reshape((-1,) + (1,) * (X.ndim - 1))
    return tk, (1 - w) * X[i] + w * X[i + 1]


def pose_clip(T_seq, frames) -> meshcat.animation.AnimationClip:
    """An animation clip moving one node through poses ``T_seq`` (F, 4, 4) at frame numbers
    ``frames``."""
    A = meshcat.animation
    frames = [int(f) for f in frames]
    pos = T_seq[:, :3, 3].tolist()
    quat = quat_xyzw_from_matrix(T_seq[:, :3, :3]).tolist()
    return A.AnimationClip(
        tracks={
            "position": A.AnimationTrack("position", "vector3", frames, pos),
            "quaternion": A.AnimationTrack("quaternion", "quaternion", frames, quat),
        },
        fps=ANIMATION_FPS,
    )


def draw_line(vis, points, colour=PATH_COLOUR) -> None:
    """A polyline through ``points`` (N, 3) under ``vis``."""
    pts = np.ascontiguousarray(np.asarray(points, dtype=np.float32).T)
    vis.set_object(g.Line(g.PointsGeometry(pts), g.LineBasicMaterial(color=colour)))


def move_grid(vis, z: float) -> None:
    """Move meshcat's ground grid to height ``z`` (it is at z = 0, the shoulder, by default)."""
    vis["/Grid"].set_transform(trans(0.0, 0.0, float(z)))


def set_view(vis, eye=DEFAULT_EYE, target=DEFAULT_TARGET) -> None:
    """Place meshcat's view camera at ``eye`` looking at ``target`` (base frame, m).

    meshcat's camera lives under ``/Cameras/default`` (moved to the target) in a y-up frame
    (``rotated``): a base-frame offset (x, y, z) is (x, z, -y) there.
    """
    eye = as_float_array(eye, "eye", (3,))
    target = as_float_array(target, "target", (3,))
    d = eye - target
    vis["/Cameras/default"].set_transform(trans(*target))
    vis["/Cameras/default/rotated/<object>"].set_property(
        "position", [float(d[0]), float(d[2]), float(-d[1])]
    )


def fit_view(vis, points, direction=None, margin: float = 1.1) -> tuple[np.ndarray, np.ndarray]:
    """Aim the view camera so that all ``points`` (N, 3; base frame, m) are in view and fill it.

    The camera looks at the centre of their bounding box from ``direction`` (default: from
    :data:`DEFAULT_EYE` towards :data:`DEFAULT_TARGET`'s side), just far enough back that the
    sphere around them fits the vertical field of view, times ``margin``. Returns (eye, target).

    >>> vis = scene(live=False)
    >>> eye, target = fit_view(vis, [[0, 0, 0], [0.2, 0, 0]], direction=[1, 0, 0])
    >>> target.tolist(), round(float(eye[0] - target[0]), 3)
    ([0.1, 0.0, 0.0], 0.181)
    """
    P = as_float_array(points, "points", (3,)).reshape(-1, 3)
    if P.shape[0] == 0:
        raise ShapeError("fit_view needs at least one point")
    if not margin > 0:
        raise ConfigurationError(f"margin must be > 0 (1 fits the points exactly), got {margin}")
    d = (
        np.subtract(DEFAULT_EYE, DEFAULT_TARGET)
        if direction is None
        else as_float_array(direction, "direction", (3,))
    )
    n = float(np.linalg.norm(d))
    if not n > 0:
        raise ConfigurationError("direction must be a non-zero vector")
    target = 0.5 * (P.min(axis=0) + P.max(axis=0))
    radius = max(float(np.linalg.norm(P - target, axis=1).max()), 0.05)
    eye = target + d / n * margin * radius / np.sin(np.radians(VIEW_FOV_DEG) / 2)
    set_view(vis, eye, target)
    return eye, target


def live_possible() -> bool:
    """Whether :func:`scene` draws into the live viewer: only if asked (``LABKIT_VIEWER=live``).

    By default (``LABKIT_VIEWER`` unset, or ``static``) every view is a static scene embedded in
    the notebook's output, which works wherever the notebook's page works: a browser that reaches
    only the Jupyter server (JupyterHub, a remote server, an SSH tunnel to one port, Binder), two
    views in one notebook each showing its own scene, and a saved notebook reopened without its
    kernel. The live viewer (a meshcat server on 127.0.0.1 in the kernel's machine) needs a
    browser on that machine; ``labkit view`` uses it.

    >>> import os
    >>> os.environ.get(VIEWER_ENV) is None and not live_possible()
    True
    """
    choice = os.environ.get(VIEWER_ENV, "").strip().lower()
    if choice not in VIEWER_CHOICES:
        raise ConfigurationError(
            f"{VIEWER_ENV} must be 'static' (the default: scenes embedded in the notebook) or "
            f"'live' (a meshcat server on 127.0.0.1), got {choice!r}"
        )
    return choice == "live"


def scene(live: bool | None = None, view: bool = True):
    """A Visualizer to draw into, emptied: the kernel's live viewer or a fresh static scene.

    Parameters
    ----------
    live : bool, optional
        True: the kernel's live viewer (:func:`labkit.viz.viewer`, a meshcat server on
        127.0.0.1); False: a static scene that :func:`display` embeds in the notebook. Default
        :func:`live_possible`: static unless ``LABKIT_VIEWER=live``.
    view : bool
        Point the view camera at the arm's workspace (:func:`set_view`).

    Examples
    --------
    >>> vis = scene(live=False)
    >>> type(vis.window).__name__
    'StaticWindow'
    """
    from labkit.viz.server import viewer
    from labkit.viz.static import static_visualizer

    live = live_possible() if live is None else bool(live)
    vis = viewer() if live else static_visualizer()
    if live:
        for name in list(vis.window.tree.get("meshcat", {})):  # meshcat cannot delete the root
            vis[name].delete()
    if view:
        from labkit.kinematics.urdf import PEDESTAL_HEIGHT

        set_view(vis)
        move_grid(vis, -PEDESTAL_HEIGHT)  # the floor the pedestal stands on
    return vis


def display(vis, height: int = 480):
    """Show ``vis`` in a notebook cell: the static scene embedded in the output, or the live viewer.

    A static scene is copied into the output as it is now (:func:`labkit.viz.html_cell`), so the
    view keeps it when ``vis`` is drawn again, and a saved notebook shows it without a kernel. A
    live viewer's cell is an iframe on its server (127.0.0.1), showing whatever was drawn last.
    Make it the last expression of the cell.
    """
    from labkit.viz.static import html_cell

    if getattr(vis.window, "server_proc", None) is not None:
        return vis.jupyter_cell(height=height)
    return html_cell(vis, height=height)
