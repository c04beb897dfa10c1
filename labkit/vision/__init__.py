"""Vision for the picking robot: pre-processing, segmentation, moments (eqs. 27-29), blobs,
template recognition, the camera model, calibration and parallel stereo.

The paper's chain (Section 3): smooth, binarise, split the image into one region per
workpiece, take each region's geometric moments (eq. 27), its mass (eq. 28) and centroid
(eq. 29) for the position and its long axis for the orientation, then map the centroid to
the robot frame through the calibration "relation matrix".

Conventions. Colour images are OpenCV's BGR unless a function is told ``rgb=True``
(PyBullet and matplotlib use RGB; PyBullet's RGBA is accepted). Masks are uint8 0/255 (bool
and 0/1 accepted). Pixels are (x, y) = (column, row) with centres at integers and y down;
angles run from +x towards +y. The camera frame is OpenCV's (x right, y down, z forward);
``T_BC`` is the camera in the robot base.

>>> import labkit.vision as lv
>>> img, truth = lv.synthetic.pepper_scene(320, 240, n=3, seed=0)
>>> blobs = lv.find_blobs(lv.clean_mask(lv.pepper_mask(img)), min_area=50)
>>> len(blobs)
3
"""

from labkit.vision import synthetic
from labkit.vision.blobs import Blob, blobs_from_labels, find_blobs, marker_pixel
from labkit.vision.calibration import (
    EyeToHandCalibration,
    IntrinsicCalibration,
    calibrate_eye_to_hand,
    calibrate_eye_to_hand_from_poses,
    calibrate_intrinsics,
    checkerboard_points,
    find_checkerboard,
    homography_from_correspondences,
    table_from_pixel,
    table_homography,
)
from labkit.vision.camera import (
    PinholeCamera,
    camera_from_pybullet,
    intrinsics_matrix,
    look_at,
    normalised_from_pixel,
    pixel_from_normalised,
    pybullet_from_camera,
)
from labkit.vision.moments import (
    axes_from_moments,
    centroid_from_moments,
    hu_moments,
    moments,
    orientation_from_moments,
)
from labkit.vision.preprocess import (
    PEPPER_HSV,
    HSVRange,
    clean_mask,
    hsv_threshold,
    otsu_threshold,
    pepper_mask,
    smooth,
)
from labkit.vision.segment import label_components, split_touching
from labkit.vision.stereo import StereoPair, depth_error, depth_from_disparity, disparity_from_depth
from labkit.vision.template import (
    Recognition,
    Template,
    TemplateSet,
    normalised_patch,
    train_templates,
)

__all__ = [
    "synthetic",
    "Blob",
    "find_blobs",
    "blobs_from_labels",
    "marker_pixel",
    "IntrinsicCalibration",
    "EyeToHandCalibration",
    "calibrate_intrinsics",
    "calibrate_eye_to_hand",
    "calibrate_eye_to_hand_from_poses",
    "checkerboard_points",
    "find_checkerboard",
    "table_homography",
    "table_from_pixel",
    "homography_from_correspondences",
    "PinholeCamera",
    "camera_from_pybullet",
    "pybullet_from_camera",
    "intrinsics_matrix",
    "look_at",
    "normalised_from_pixel",
    "pixel_from_normalised",
    "moments",
    "hu_moments",
    "centroid_from_moments",
    "orientation_from_moments",
    "axes_from_moments",
    "PEPPER_HSV",
    "HSVRange",
    "smooth",
    "hsv_threshold",
    "pepper_mask",
    "otsu_threshold",
    "clean_mask",
    "label_components",
    "split_touching",
    "StereoPair",
    "depth_from_disparity",
    "disparity_from_depth",
    "depth_error",
    "Template",
    "TemplateSet",
    "Recognition",
    "train_templates",
    "normalised_patch",
]
