r"""Text labels in a 3D view, placed so that the view camera sees no two of them overlap.

A label is meshcat's ``_text`` sprite (:func:`labkit.viz.geometry.text_label`): a square of side
``size`` metres that always faces the camera, on which meshcat writes the text on the middle line
of a 256 px canvas, shrinking the font from 48 px until the text fits the width. So whatever the
text, it lies within a band across the sprite: the full width, at most :data:`TEXT_ABOVE` of the
size above the centre and :data:`TEXT_BELOW` below it.

What the camera sees of that band is its box in *view units*: a point at camera coordinates
:math:`(x_c, y_c, z_c)` (right, up, forward) is at :math:`(u, v) = (x_c, y_c) / (z_c \tan(f/2))`
with :math:`f` meshcat's vertical field of view, so the picture spans :math:`v \in [-1, 1]`
whatever its size, and :math:`u` is in the same units (square pixels). Two labels do not overlap
when their boxes are at least :data:`LABEL_GAP` apart along :math:`u` or along :math:`v`.

:func:`label_positions` starts each label :data:`LABEL_LIFT` above its anchor (a ghost arm's
elbow) and, lowest first, raises it straight up until its box clears every label placed before.

Examples
--------
Two labels on one anchor are stacked, the second clear of the first:

>>> at = label_positions([[0.2, 0.0, 0.1], [0.2, 0.0, 0.1]])
>>> at[:, :2].tolist(), bool(at[1, 2] > at[0, 2])
([[0.2, 0.0], [0.2, 0.0]], True)
>>> bool(labels_apart(at).all())
True
"""

from __future__ import annotations

import numpy as np

from labkit._validate import as_float_array
from labkit.errors import ConfigurationError
from labkit.viz.meshcat_views.scene import DEFAULT_EYE, DEFAULT_TARGET, VIEW_FOV_DEG

__all__ = [
    "label_positions",
    "label_boxes",
    "labels_apart",
    "label_extents",
    "LABEL_SIZE",
    "LABEL_LIFT",
    "LABEL_GAP",
    "TEXT_ABOVE",
    "TEXT_BELOW",
]

#: Side (m) of a label's square sprite; meshcat's text fills its width.
LABEL_SIZE = 0.3
#: Labels start this far (m) above their anchor.
LABEL_LIFT = 0.04
#: Least distance (view units: the picture is 2 tall) between two labels' text boxes, along the
#: picture's width or its height: 1 % of the picture's height.
LABEL_GAP = 0.02
#: meshcat's text canvas (px) and the largest font it writes on it (px, ``text_label``'s default).
TEXT_CANVAS_PX = 256
TEXT_FONT_PX = 48
#: Of a font's size, how far ascenders reach above the baseline and descenders below it (sans
#: serif fonts: about 0.75 and 0.21 em; rounded up).
ASCENT_EM, DESCENT_EM = 0.8, 0.25
#: The text's band on the sprite, as fractions of its side above and below its centre (the
#: baseline is the canvas's middle line).
TEXT_ABOVE = ASCENT_EM * TEXT_FONT_PX / TEXT_CANVAS_PX
TEXT_BELOW = DESCENT_EM * TEXT_FONT_PX / TEXT_CANVAS_PX
#: The most a label is raised above its anchor (m) before the layout gives up.
MAX_RAISE = 5.0
#: Smallest upward tilt of the camera's "up" that lets a raised label climb the picture.
MIN_UP_Z = 0.05


def camera_axes(eye, target) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The view camera's right, up and forward unit vectors (base frame) for meshcat's camera at
    ``eye`` looking at ``target``, whose up is the base frame's z (meshcat's y-up camera frame)."""
    eye = as_float_array(eye, "eye", (3,))
    target = as_float_array(target, "target", (3,))
    forward = target - eye
    n = float(np.linalg.norm(forward))
    if not n > 0:
        raise ConfigurationError("the camera's eye and target coincide; move the eye back")
    forward = forward / n
    right = np.cross(forward, [0.0, 0.0, 1.0])
    r = float(np.linalg.norm(right))
    if r < MIN_UP_Z:
        raise ConfigurationError(
            "the camera looks straight up or down, so labels cannot be spread in height; "
            "look from the side (a direction with a horizontal part)"
        )
    right = right / r
    return right, np.cross(right, forward), forward


def label_boxes(at, eye=DEFAULT_EYE, target=DEFAULT_TARGET, size: float = LABEL_SIZE):
    """The text boxes of labels centred at ``at`` (n, 3) as the camera sees them: (n, 4) rows
    ``(left, right, bottom, top)`` in view units (the picture spans v in [-1, 1]).

    Seen from 1 m, a 0.3 m label spans 0.15 m either side of the middle, which is
    0.15 / tan(37.5 deg) = 0.195 view units:

    >>> box = label_boxes([[0.0, 0.0, 0.0]], eye=[1.0, 0.0, 0.0], target=[0.0, 0.0, 0.0])
    >>> box[0, :2].round(3).tolist()
    [-0.195, 0.195]
    """
    at = as_float_array(at, "label positions", (3,)).reshape(-1, 3)
    right, up, forward = camera_axes(eye, target)
    d = at - np.asarray(eye, dtype=np.float64)
    depth = d @ forward
    if not (depth > 0).all():
        raise ConfigurationError("a label is behind the camera; aim the view at the labels")
    scale = 1.0 / (depth * np.tan(np.radians(VIEW_FOV_DEG) / 2))
    u, v = (d @ right) * scale, (d @ up) * scale
    half, above, below = size / 2 * scale, TEXT_ABOVE * size * scale, TEXT_BELOW * size * scale
    return np.stack([u - half, u + half, v - below, v + above], axis=-1)


def labels_apart(at, eye=DEFAULT_EYE, target=DEFAULT_TARGET, size: float = LABEL_SIZE, gap=None):
    """(n, n) booleans: whether labels ``i`` and ``j`` at ``at`` are at least ``gap`` (default
    :data:`LABEL_GAP`) apart in the picture, across or up; the diagonal is True."""
    gap = LABEL_GAP if gap is None else float(gap)
    b = label_boxes(at, eye, target, size)
    l, r, lo, hi = (b[:, k] for k in range(4))
    across = np.maximum(l[:, None] - r[None, :], l[None, :] - r[:, None]) >= gap
    up = np.maximum(lo[:, None] - hi[None, :], lo[None, :] - hi[:, None]) >= gap
    return across | up | np.eye(len(b), dtype=bool)


def label_positions(
    anchors,
    eye=DEFAULT_EYE,
    target=DEFAULT_TARGET,
    size: float = LABEL_SIZE,
    lift: float = LABEL_LIFT,
    gap=None,
) -> np.ndarray:
    """Where labels of the points ``anchors`` (n, 3) go so that the camera at ``eye`` looking at
    ``target`` sees every two at least ``gap`` apart (:func:`labels_apart`); shape (n, 3).

    Each label is straight above its anchor, at least ``lift`` metres up. Lowest anchor first
    (as the camera sees them), each is raised until its box clears those placed before it: a box
    must climb above a box it meets, by the height the two overlap, which a rise of
    :math:`\\Delta z` gives at :math:`\\Delta v \\approx \\Delta z \\, up_z / (z_c \\tan(f/2))`.
    """
    gap = LABEL_GAP if gap is None else float(gap)
    anchors = as_float_array(anchors, "anchors", (3,)).reshape(-1, 3)
    _, up, forward = camera_axes(eye, target)
    at = anchors + [0.0, 0.0, float(lift)]
    order = np.argsort(label_boxes(at, eye, target, size)[:, 2], kind="stable")
    tan = np.tan(np.radians(VIEW_FOV_DEG) / 2)
    placed: list[int] = []
    for k in order:  # at most 8 labels: the loop is over labels, not poses
        while placed:
            boxes = label_boxes(at[[k, *placed]], eye, target, size)
            me, others = boxes[0], boxes[1:]
            across = np.maximum(others[:, 0] - me[1], me[0] - others[:, 1]) >= gap
            climb = np.where(across, -np.inf, others[:, 3] + gap - me[2])
            need = float(climb.max())
            if need <= 0:
                break
            depth = float((at[k] - np.asarray(eye, dtype=np.float64)) @ forward)
            at[k, 2] += need * depth * tan / up[2] + 1e-6
            if at[k, 2] - anchors[k, 2] > MAX_RAISE:
                raise ConfigurationError(
                    f"cannot place {len(anchors)} labels apart within {MAX_RAISE:g} m above "
                    "their anchors; view them from further away or use fewer labels"
                )
        placed.append(int(k))
    return at


def label_extents(at, eye=DEFAULT_EYE, target=DEFAULT_TARGET, size: float = LABEL_SIZE):
    """The corners (4n, 3; base frame) of the text boxes of labels at ``at`` (n, 3), as the camera
    at ``eye`` sees them: what :func:`~labkit.viz.meshcat_views.scene.fit_view` must keep in
    view."""
    at = as_float_array(at, "label positions", (3,)).reshape(-1, 3)
    right, up, _ = camera_axes(eye, target)
    w, hi, lo = size / 2 * right, TEXT_ABOVE * size * up, -TEXT_BELOW * size * up
    corners = np.array([-w + lo, w + lo, -w + hi, w + hi])
    return (at[:, None, :] + corners).reshape(-1, 3)
