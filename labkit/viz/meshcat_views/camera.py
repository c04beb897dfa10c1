"""A pinhole camera in meshcat: its frustum down to a plane, and what it saw on the image plane."""

from __future__ import annotations

import numpy as np

from labkit.errors import ShapeError
from labkit.kinematics.dh import trans
from labkit.viz._meshcat import g
from labkit.viz.geometry import TRIAD_SCALE, material
from labkit.viz.mpl import frustum_corners

__all__ = ["show_camera", "depth_to_plane", "CAMERA_COLOUR"]

#: Colour of a camera's frustum.
CAMERA_COLOUR = 0x202020


def show_camera(
    vis,
    K,
    T_BC,
    width: int,
    height: int,
    path: str = "camera",
    depth: float = 0.3,
    image=None,
    colour: int = CAMERA_COLOUR,
):
    r"""A pinhole camera as a frustum ``depth`` metres deep, with its image plane there.

    The corners of the image, pixels :math:`(-\tfrac12, -\tfrac12)` to
    :math:`(w - \tfrac12, h - \tfrac12)`, are back-projected to depth ``depth``:
    :math:`p = z\,K^{-1}(u, v, 1)^\top` in the OpenCV camera frame (x right, y down, z forward).

    Parameters
    ----------
    vis : meshcat.Visualizer
    K : array_like, shape (3, 3)
        Intrinsics.
    T_BC : array_like, shape (4, 4)
        Camera pose in the base frame (eye-to-hand calibration's result, or the truth).
    width, height : int
        Image size in pixels.
    depth : float
        Distance (m) along the optical axis of the drawn image plane (e.g. down to the table).
    image : ndarray, shape (height, width, 3), uint8, optional
        What the camera saw, shown on the image plane.

    Examples
    --------
    >>> import numpy as np
    >>> from labkit.viz import static_visualizer, scene_paths
    >>> K = np.array([[500.0, 0, 319.5], [0, 500.0, 239.5], [0, 0, 1]])
    >>> vis = static_visualizer()
    >>> corners = show_camera(vis, K, np.eye(4), 640, 480, depth=1.0)
    >>> corners[0].round(3) + 0.0   # the top-left corner of the image, 1 m ahead
    array([-0.64, -0.48,  1.  ])
    >>> scene_paths(vis)
    ['/meshcat/camera/frustum', '/meshcat/camera/image_plane', '/meshcat/camera/triad']
    """
    T_BC, corners = frustum_corners(K, T_BC, width, height, depth, "show_camera")
    w, h = int(width), int(height)
    node = vis[path]
    node.delete()
    node.set_transform(T_BC)
    node["triad"].set_object(g.triad(TRIAD_SCALE))
    segs = np.concatenate(
        [
            np.stack([np.zeros((4, 3)), corners], 1).reshape(-1, 3),
            np.stack([corners, np.roll(corners, -1, 0)], 1).reshape(-1, 3),
        ]
    )
    node["frustum"].set_object(
        g.LineSegments(
            g.PointsGeometry(np.ascontiguousarray(segs.T.astype(np.float32))),
            g.LineBasicMaterial(color=int(colour)),
        )
    )
    plane = node["image_plane"]
    if image is None:
        faces = np.array([[0, 1, 2], [0, 2, 3]])
        plane.set_object(g.TriangularMeshGeometry(corners, faces), material(0x9EC9F0, 0.3))
    else:
        plane.set_object(
            _ImagePlane(corners[1, 0] - corners[0, 0], corners[2, 1] - corners[1, 1]),
            g.MeshBasicMaterial(map=g.ImageTexture(g.PngImage(_png(image, w, h))), side=2),
        )
        T = trans(*corners.mean(axis=0))
        T[:3, :3] = np.diag(
            [1.0, -1.0, -1.0]
        )  # three.js plane: +y up the image, facing +z; camera: y down
        plane.set_transform(T)
    return corners


class _ImagePlane(g.Geometry):
    """three.js PlaneGeometry (in its xy plane, texture's top edge at +y)."""

    def __init__(self, width: float, height: float):
        super().__init__()
        self.width, self.height = float(width), float(height)

    def lower(self, object_data):
        return {
            "uuid": self.uuid,
            "type": "PlaneGeometry",
            "width": self.width,
            "height": self.height,
        }


def _png(image, w: int, h: int) -> bytes:
    import io

    from PIL import Image

    arr = np.asarray(image)
    if arr.shape[:2] != (h, w) or arr.dtype != np.uint8 or arr.ndim not in (2, 3):
        raise ShapeError(
            f"expected an image of shape ({h}, {w}[, 3]) and dtype uint8, got {arr.shape} "
            f"{arr.dtype}"
        )
    buf = io.BytesIO()
    Image.fromarray(arr).save(buf, format="PNG")
    return buf.getvalue()


def depth_to_plane(T_BC, table_z: float, default: float = 0.3) -> float:
    """Distance along the optical axis from the camera down to the table plane (or ``default``)."""
    dz = T_BC[2, 2]
    depth = (table_z - T_BC[2, 3]) / dz if abs(dz) > 1e-6 else -1.0
    return float(depth) if depth > 0 else default
