"""Recognition by templates: tell the target produce from distractors.

The paper recognises workpieces "by comparing the workpiece image with a template image",
and reports a training time (its Table 1). Here a template is learnt from example masks of
each class (:func:`train_templates`), and a new blob is compared with every template in one
of two ways:

``"template"``
    Normalise the blob's pose -- move its centroid (eq. 29) to the patch centre, turn its
    long axis to horizontal and scale its major axis to a fixed length -- then correlate the
    patch with each class's mean patch (:func:`cv2.matchTemplate`, ``TM_CCOEFF_NORMED``; 1 is
    a perfect match). The long axis has no head or tail, so the patch is also tried turned by
    180 degrees and mirrored, and the best score is kept. A blob with no long axis (a
    square, a disc) is also tried turned in small steps.
``"hu"``
    Compare the seven Hu invariants (:func:`labkit.vision.hu_moments`) on a log scale,
    ``score = -sum_i |log10|h_i| - log10|t_i||`` (invariants below :data:`HU_EPS` count as
    that floor) -- what :func:`cv2.matchShapes` calls
    ``CONTOURS_MATCH_I1`` up to the reciprocal; 0 is a perfect match.

Pose normalisation makes the template method invariant to position, rotation and scale,
like the Hu invariants, but it keeps far more of the shape.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Mapping, Sequence

import cv2
import numpy as np

from labkit._validate import as_count, as_scalar, opencv_errors
from labkit.errors import ConfigurationError, InvalidImageError
from labkit.vision._image import as_mask
from labkit.vision.blobs import Blob, find_blobs
from labkit.vision.moments import hu_moments, moments

__all__ = [
    "PATCH_SIZE",
    "MAJOR_AXIS_FRACTION",
    "HU_EPS",
    "ISOTROPIC_ELONGATION",
    "ISOTROPIC_STEP_DEG",
    "Template",
    "TemplateSet",
    "Recognition",
    "normalised_patch",
    "log_hu",
    "train_templates",
]

#: Side of a pose-normalised patch, pixels.
PATCH_SIZE = 48
#: The blob's major axis spans this fraction of the patch side.
MAJOR_AXIS_FRACTION = 0.7
#: Below this elongation (major / minor axis) a blob has no reliable long axis (a square, a
#: disc): its patch is then also tried at every :data:`ISOTROPIC_STEP_DEG` turn.
ISOTROPIC_ELONGATION = 1.15
#: Rotation step (degrees, over a quarter turn) for blobs without a long axis.
ISOTROPIC_STEP_DEG = 7.5
#: Hu invariants smaller in magnitude than this count as zero: pixelisation alone gives a
#: rotated square invariants of ~1e-6 that an exact square has as 0, and on a log scale
#: that noise would dominate the comparison.
HU_EPS = 1e-5
#: Largest patch side (pixels).
MAX_PATCH_SIZE = 1024


def _patch_size(size) -> int:
    return as_count(size, "size", MAX_PATCH_SIZE, minimum=8)


def _check_blob(blob) -> Blob:
    if not isinstance(blob, Blob):
        raise ConfigurationError(
            f"blob must be a labkit.vision.Blob (from find_blobs on the same mask) or None, "
            f"got {type(blob).__name__}"
        )
    return blob


def _largest(mask) -> tuple[np.ndarray, Blob]:
    m = as_mask(mask)
    blobs = find_blobs(m)
    if not blobs:
        raise InvalidImageError("the mask has no foreground; each example must show one object")
    return m, max(blobs, key=lambda b: b.area)


def normalised_patch(mask, blob: Blob | None = None, size: int = PATCH_SIZE) -> np.ndarray:
    """The blob as a float32 patch (size, size): centred, long axis horizontal, fixed scale.

    The affine map sends the centroid (eq. 29) to the patch centre, turns by minus the
    orientation and scales the major axis to ``MAJOR_AXIS_FRACTION * size`` pixels.

    Parameters
    ----------
    mask : array_like, (H, W)
        Binary mask holding the object.
    blob : Blob, optional
        Which object (from :func:`labkit.vision.find_blobs` on ``mask``); default the largest.

    Examples
    --------
    >>> from labkit.vision.synthetic import shape_mask
    >>> p1 = normalised_patch(shape_mask("pepper", angle=0.0, size=30))
    >>> p2 = normalised_patch(shape_mask("pepper", angle=1.0, size=20, shape=(80, 90)))
    >>> p1.shape, bool(np.abs(p1 - p2).mean() < 0.05)
    ((48, 48), True)
    """
    size = _patch_size(size)
    if blob is None:
        m, blob = _largest(mask)
    else:
        blob = _check_blob(blob)
        m = as_mask(mask)
        x, y, w, h = blob.bbox
        if x < 0 or y < 0 or x + w > m.shape[1] or y + h > m.shape[0]:
            raise ConfigurationError(
                f"blob {blob.label}'s box {blob.bbox} is outside the {m.shape[1]} x {m.shape[0]} "
                "mask; pass the mask the blob was found in"
            )
    if blob.major_axis <= 0:
        raise InvalidImageError(f"blob {blob.label} has no extent; it cannot be normalised")
    scale = MAJOR_AXIS_FRACTION * size / blob.major_axis
    cx, cy = blob.centroid
    M = cv2.getRotationMatrix2D((cx, cy), math.degrees(blob.orientation), scale)
    M[0, 2] += (size - 1) / 2.0 - cx
    M[1, 2] += (size - 1) / 2.0 - cy
    src = np.zeros(m.shape, np.float32)
    x, y, w, h = blob.bbox
    src[y : y + h, x : x + w] = _own_roi(m, blob)  # only this object, not others in its box
    with opencv_errors("normalise the blob's patch", InvalidImageError):
        return cv2.warpAffine(src, M, (size, size), flags=cv2.INTER_LINEAR, borderValue=0)


def _own_roi(m: np.ndarray, blob: Blob) -> np.ndarray:
    """The blob's bounding box of ``m`` as uint8 0/1 holding only the blob's own pixels.

    Other objects that reach into the box are dropped: the blob's pixels are the
    8-connected component of the box (as :func:`find_blobs` labels it) that spans the whole
    box and has the blob's area (m00, eq. 28). A blob that is no such component (e.g. a part
    split off by :func:`~labkit.vision.split_touching`) gets the largest component in its box.
    """
    x, y, w, h = blob.bbox
    roi = np.ascontiguousarray(m[y : y + h, x : x + w] != 0).view(np.uint8)
    n, labels, stats, _ = cv2.connectedComponentsWithStats(roi, connectivity=8, ltype=cv2.CV_32S)
    if n <= 2:
        return roi  # at most one object in the box
    fg = stats[1:]
    match = np.flatnonzero(
        (fg[:, 0] == 0)
        & (fg[:, 1] == 0)
        & (fg[:, 2] == w)
        & (fg[:, 3] == h)
        & (fg[:, 4] == int(round(blob.area)))
    )
    i = 1 + (int(match[0]) if match.size else int(np.argmax(fg[:, 4])))
    return (labels == i).view(np.uint8)


def log_hu(mask) -> np.ndarray:
    """Signed log10 of the Hu invariants of a mask, shape (7,): ``sign(h) log10|h|``.

    >>> from labkit.vision.synthetic import shape_mask
    >>> np.round(log_hu(shape_mask("disc"))[:2], 2).tolist()   # a disc: h1 = 1/(2 pi), h2 = 0
    [-0.8, -5.0]
    """
    h = hu_moments(moments(as_mask(mask), binary=True))
    return np.where(
        np.abs(h) < HU_EPS, np.log10(HU_EPS), np.sign(h) * np.log10(np.maximum(np.abs(h), HU_EPS))
    )


@dataclass(frozen=True)
class Template:
    """One class: its mean pose-normalised patch and mean log-Hu vector."""

    name: str
    patch: np.ndarray
    log_hu: np.ndarray
    n_examples: int


@dataclass(frozen=True)
class Recognition:
    """Result of :meth:`TemplateSet.recognise`: best class (or None), its score, all scores."""

    name: str | None
    score: float
    scores: dict = field(default_factory=dict)


def _variants(p: np.ndarray):
    return (p, p[::-1, ::-1], p[::-1, :], p[:, ::-1])


def _turns(p: np.ndarray, isotropic: bool):
    """The patch, and if the blob has no long axis, the patch turned in steps over 90 deg."""
    if not isotropic:
        return [p]
    c = ((p.shape[1] - 1) / 2.0, (p.shape[0] - 1) / 2.0)
    return [p] + [
        cv2.warpAffine(p, cv2.getRotationMatrix2D(c, a, 1.0), p.shape[::-1], flags=cv2.INTER_LINEAR)
        for a in np.arange(ISOTROPIC_STEP_DEG, 90.0, ISOTROPIC_STEP_DEG)
    ]


def _ncc(a: np.ndarray, b: np.ndarray) -> float:
    return float(
        cv2.matchTemplate(np.ascontiguousarray(a), np.ascontiguousarray(b), cv2.TM_CCOEFF_NORMED)[
            0, 0
        ]
    )


def _isotropic(blob: Blob) -> bool:
    return blob.minor_axis <= 0 or blob.major_axis / blob.minor_axis < ISOTROPIC_ELONGATION


@dataclass(frozen=True)
class TemplateSet:
    """Templates of several classes, from :func:`train_templates`.

    Attributes
    ----------
    templates : tuple of Template
    size : int
        Patch side.
    training_time_s : float
        Wall-clock time the training took (cf. the paper's Table 1).
    """

    templates: tuple
    size: int
    training_time_s: float

    @property
    def names(self) -> list[str]:
        return [t.name for t in self.templates]

    def scores(self, mask, blob: Blob | None = None, method: str = "template") -> dict[str, float]:
        """Score of the blob against every class (higher is better)."""
        if blob is not None:
            blob = _check_blob(blob)
        if method == "template":
            if blob is None:
                mask, blob = _largest(mask)
            patch = normalised_patch(mask, blob, self.size)
            if not patch.any():
                raise InvalidImageError("the blob vanished when normalised; is it a single pixel?")
            tries = [v for q in _turns(patch, _isotropic(blob)) for v in _variants(q)]
            return {t.name: max(_ncc(v, t.patch) for v in tries) for t in self.templates}
        if method == "hu":
            if blob is None:
                m, blob = _largest(mask)
            else:
                m = as_mask(mask)
            lh = log_hu(_own_roi(m, blob))
            return {t.name: -float(np.abs(lh - t.log_hu).sum()) for t in self.templates}
        raise ConfigurationError(f"method must be 'template' or 'hu', got {method!r}")

    def recognise(
        self,
        mask,
        blob: Blob | None = None,
        method: str = "template",
        min_score: float | None = None,
    ) -> Recognition:
        """The class whose template best matches the blob.

        Parameters
        ----------
        mask : array_like, (H, W)
            Binary mask with the object (e.g. from :func:`labkit.vision.pepper_mask`).
        blob : Blob, optional
            Which object in ``mask``; default the largest.
        method : {"template", "hu"}
        min_score : float, optional
            Below this score the answer is ``None`` (no class matches).

        Examples
        --------
        >>> from labkit.vision.synthetic import shape_mask
        >>> ts = train_templates({k: [shape_mask(k, angle=a) for a in (0.0, 0.7, 1.9)]
        ...                       for k in ("pepper", "disc", "triangle")})
        >>> ts.recognise(shape_mask("pepper", angle=2.5, size=22)).name
        'pepper'
        >>> ts.recognise(shape_mask("triangle", angle=0.4), method="hu").name
        'triangle'
        """
        if min_score is not None:
            min_score = as_scalar(min_score, "min_score")
        s = self.scores(mask, blob, method)
        name = max(s, key=s.get)
        if min_score is not None and s[name] < min_score:
            return Recognition(None, s[name], s)
        return Recognition(name, s[name], s)


def train_templates(examples: Mapping[str, Sequence], size: int = PATCH_SIZE) -> TemplateSet:
    """Learn one template per class from example masks.

    For each example the largest object is pose-normalised (:func:`normalised_patch`) and
    its log-Hu vector computed; a class's template is the mean over its examples. Training
    time is measured and returned, as the paper reports it (Table 1).

    Parameters
    ----------
    examples : mapping name -> sequence of masks
        Binary masks (uint8 or bool), each holding one example object.
    size : int
        Patch side, pixels.

    Returns
    -------
    TemplateSet

    Examples
    --------
    >>> from labkit.vision.synthetic import shape_mask
    >>> ts = train_templates({"pepper": [shape_mask("pepper")], "disc": [shape_mask("disc")]})
    >>> ts.names, ts.templates[0].patch.shape, ts.training_time_s > 0
    (['pepper', 'disc'], (48, 48), True)
    """
    if not isinstance(examples, Mapping) or not examples:
        raise ConfigurationError("examples must be a non-empty mapping {class name: [mask, ...]}")
    size = _patch_size(size)
    t0 = time.perf_counter()
    templates = []
    for name, masks in examples.items():
        if isinstance(masks, np.ndarray) and masks.ndim == 2:
            masks = [masks]  # one example mask
        try:
            n = len(masks)
        except TypeError:
            n = 0
        if not n or isinstance(masks, (str, bytes, dict)):
            raise ConfigurationError(f"class {name!r} has no examples; give a list of masks")
        patches, hus = [], []
        for mask in masks:
            m, blob = _largest(mask)
            p = normalised_patch(m, blob, int(size))
            if patches and _isotropic(blob):
                # no long axis to align on: turn it to best match the class's first example
                p = max(_turns(p, True), key=lambda q: _ncc(q, patches[0]))
            patches.append(p)
            hus.append(log_hu(_own_roi(m, blob)))
        # average over the four symmetric variants as well, so the template has no head/tail
        stack = np.stack([v for p in patches for v in _variants(p)])
        templates.append(
            Template(
                str(name),
                np.ascontiguousarray(stack.mean(axis=0), np.float32),
                np.mean(hus, axis=0),
                len(patches),
            )
        )
    return TemplateSet(tuple(templates), int(size), time.perf_counter() - t0)
