r"""Visual servo laws: IBVS, PBVS, the paper's direct image-error mapping, and switching.

Every law maps what the camera sees to a camera twist :math:`v_c = (v, \omega)` -- the
velocity of the camera *relative to the target*, expressed in the camera frame C -- through
:meth:`twist`. :mod:`labkit.servo.robot` turns that twist into joint velocities, for a camera
on the hand (eye-in-hand) or fixed above the table (eye-to-hand). All laws impose an
exponential decay of their error, :math:`\dot e = -\lambda e` (C&H 2006 eq. 3), so in
discrete time :math:`e_{k+1} \approx (1 - \lambda\,\Delta t)\,e_k`.

=============  ====================================================  ========================
law            twist                                                 needs
=============  ====================================================  ========================
IBVS           :math:`-\lambda \hat L_x^+ (x - x^*)` (C&H eq. 4)     K, a depth per point
PBVS           :math:`v = -\lambda R^T t,\ \omega = -\lambda\theta u`  K, the target's model
DirectMapping  :math:`-\lambda G (u - u^*)`, G constant              G, once (no L, no depth)
Switching      PBVS far from the goal, IBVS close in (hysteresis)    both
=============  ====================================================  ========================

Pixels given to a law are undistorted (the rig undistorts with
:meth:`labkit.vision.PinholeCamera.normalised_from_pixel`). Shapes: ``uv`` and ``uv_star``
``(..., N, 2)``, depths ``(..., N)``, twists ``(..., 6)``; a leading batch axis runs many
starts at once.

The paper (Du & Xu 2020, abstract and section 0) maps "the image position error vector
directly to the desired end-effector velocity", "without an interaction matrix", inside "a
variable-structure framework" joining image- and position-based servoing, and claims
robustness to calibration error and image noise. :class:`DirectMapping` and
:class:`Switching` are the kit's reading of those two ideas; the paper gives no equations for
them, so the choices below are the kit's and are documented as such.

References
----------
F. Chaumette, S. Hutchinson, "Visual servo control, Part I: Basic approaches", *IEEE Robotics &
Automation Magazine* 13(4), 2006. ViSP's ``vpAdaptiveGain`` for the adaptive gain.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from labkit._validate import (
    as_float_array,
    as_scalar,
    broadcast_lead,
    check_finite_result,
    collinear,
    opencv_errors,
)
from labkit.errors import (
    ConfigurationError,
    DegenerateInputError,
    LabkitError,
    ProjectionError,
    ShapeError,
)
from labkit.kinematics.rotations import rotvec_from_matrix
from labkit.servo.features import (
    check_depths,
    interaction_matrix,
    normalised_from_pixel,
    pixel_interaction_matrix,
)

__all__ = [
    "AdaptiveGain",
    "IBVS",
    "PBVS",
    "DirectMapping",
    "Switching",
    "PointServo",
    "DEPTH_MODES",
    "pixel_error",
    "pose_from_points",
    "depth_from_area",
]

#: The depth the IBVS interaction matrix uses: the measured one (``'true'``: given by the
#: caller, exact in simulation), the stereo pair's (``'stereo'``: given by the caller,
#: triangulated), an online estimate from the apparent size of the target (``'estimated'``),
#: or the desired depth Z* for every point all the time (``'constant'``).
DEPTH_MODES = ("true", "stereo", "estimated", "constant")
#: Where IBVS evaluates its interaction matrix (C&H 2006 section IV-B): at the current
#: features, at the desired ones (a constant matrix), or the mean of both.
MATRIX_AT = ("current", "desired", "mean")


def pixel_error(uv, uv_star) -> np.ndarray:
    """Largest pixel distance between observed and desired features, shape (...).

    >>> float(pixel_error([[0.0, 0.0], [3.0, 4.0]], [[0.0, 1.0], [0.0, 0.0]]))
    5.0
    """
    uv, uv_star = _check_features(uv, uv_star)
    d = uv - uv_star
    return np.sqrt((d * d).sum(axis=-1)).max(axis=-1)


# -- gains ------------------------------------------------------------------------------------
@dataclass(frozen=True)
class AdaptiveGain:
    r"""A gain that is high near the goal and low far away (ViSP's ``vpAdaptiveGain``).

    .. math::

        \lambda(\|e\|) = (\lambda_0 - \lambda_\infty)
        \exp\!\left(-\frac{\lambda'_0\,\|e\|}{\lambda_0 - \lambda_\infty}\right) + \lambda_\infty

    with :math:`\|e\|` the largest feature error in pixels (:func:`pixel_error`). A high
    :math:`\lambda_0` finishes quickly (the exponential decay is slow at the end with a constant
    gain); a low :math:`\lambda_\infty` keeps the first, large velocities within the arm's limits.

    Parameters
    ----------
    l0 : float
        Gain at zero error, 1/s.
    linf : float
        Gain for a very large error, 1/s (0 < linf <= l0).
    slope : float
        :math:`\lambda'_0 = d\lambda/d\|e\|` at zero error, 1/(s px).

    Examples
    --------
    >>> g = AdaptiveGain(l0=6.0, linf=3.0, slope=1.0)
    >>> float(g(0.0)), round(float(g(1e6)), 6)
    (6.0, 3.0)

    The defaults keep :math:`\lambda \Delta t \le 0.24` at the kit's 25 Hz (``DT = 0.04`` s),
    so that a depth believed twice too large (which doubles the translational gain) is
    still stable, and reach 0.5 px from a 250 px start in about 40 iterations.
    """

    l0: float = 6.0
    linf: float = 3.0
    slope: float = 1.0

    def __post_init__(self):
        try:
            l0, linf = as_scalar(self.l0, "l0", above=0.0), as_scalar(self.linf, "linf", above=0.0)
            slope = as_scalar(self.slope, "slope", minimum=0.0)
        except LabkitError:
            l0 = linf = slope = None
        if l0 is None or not linf <= l0:
            raise ConfigurationError(
                f"need finite 0 < linf <= l0 and slope >= 0, got l0={self.l0!r}, "
                f"linf={self.linf!r}, slope={self.slope!r}"
            )
        object.__setattr__(self, "l0", l0)
        object.__setattr__(self, "linf", linf)
        object.__setattr__(self, "slope", slope)

    def __call__(self, e_norm) -> np.ndarray:
        e = as_float_array(e_norm, "e_norm", ())
        if np.any(e < 0):
            raise ConfigurationError(
                f"e_norm is an error magnitude in pixels and must be >= 0, got min {e.min():.3g}"
            )
        d = self.l0 - self.linf
        if d <= 0:
            return np.full(e.shape, float(self.l0))
        return d * np.exp(-self.slope * e / d) + self.linf


def _check_gain(gain):
    """A gain is a number > 0 (1/s) or a callable of the pixel error (an AdaptiveGain)."""
    if callable(gain):
        return gain
    try:
        return as_scalar(gain, "gain", above=0.0)
    except LabkitError:
        raise ConfigurationError(
            f"the gain lambda must be a finite number > 0 (1/s) or a function of the pixel error "
            f"(e.g. AdaptiveGain()), got {gain!r}; a negative gain drives the error up"
        ) from None


def _gain(gain, e_px) -> np.ndarray:
    gain = _check_gain(gain)
    if callable(gain):
        lam = gain(e_px)
        try:
            lam = as_float_array(lam, "the gain", ())
        except LabkitError as exc:
            raise ConfigurationError(f"the gain function returned {lam!r}: {exc}") from None
        if np.any(lam <= 0):
            raise ConfigurationError("the gain function returned a gain <= 0; it must be > 0")
        return np.broadcast_to(lam, np.shape(e_px))
    return np.full(np.shape(e_px), gain)


def _check_features(uv, uv_star):
    uv = as_float_array(uv, "uv", (2,))
    uv_star = as_float_array(uv_star, "uv_star", (2,))
    _check_same_points(uv, uv_star, "uv", "uv_star")
    return uv, uv_star


def _check_same_points(a, b, na, nb) -> None:
    """``a`` and ``b`` are both (..., N, 2) with the same N and broadcastable leading axes."""
    if a.ndim < 2 or b.ndim < 2 or a.shape[-2:] != b.shape[-2:]:
        raise ShapeError(
            f"{na} {a.shape} and {nb} {b.shape} must both be (..., N, 2) with the same N"
        )
    try:
        np.broadcast_shapes(a.shape, b.shape)
    except ValueError:
        raise ShapeError(
            f"{na} {a.shape} and {nb} {b.shape} have leading axes that do not broadcast; "
            f"pass one {nb} (N, 2) for all, or one per {na}"
        ) from None


#: Normalised image area below which a target's points count as collinear.
AREA_EPS = 1e-12


def _pinv(L) -> np.ndarray:
    return np.linalg.pinv(L, rcond=1e-10)


def _flat_error(e: np.ndarray) -> np.ndarray:
    """(..., N, 2) -> (..., 2N), also for an empty batch."""
    return e.reshape(e.shape[:-2] + (2 * e.shape[-2],))


# -- depth ------------------------------------------------------------------------------------
def _quad_area(xy) -> np.ndarray:
    """Shoelace area of the polygon (..., N, 2), absolute."""
    x, y = xy[..., 0], xy[..., 1]
    return 0.5 * np.abs((x * np.roll(y, -1, axis=-1) - np.roll(x, -1, axis=-1) * y).sum(axis=-1))


def depth_from_area(xy, xy_star, Z_star) -> np.ndarray:
    r"""Depth estimate from the apparent size of a planar target: :math:`\hat Z = Z^* \sqrt{a^*/a}`.

    ``a`` is the area of the polygon of the normalised points (..., N, 2); the estimate is
    exact for a target parallel to the image plane and degrades with its tilt (the
    foreshortened area shrinks and the depth is overestimated). Returns (..., N), the same
    depth for every point.

    Examples
    --------
    >>> import numpy as np
    >>> sq = np.array([[-1, 1], [1, 1], [1, -1], [-1, -1]]) * 0.1
    >>> depth_from_area(sq / 2, sq, 0.3)  # half as large: twice as far
    array([0.6, 0.6, 0.6, 0.6])
    """
    xy = as_float_array(xy, "xy", (2,))
    xy_star = as_float_array(xy_star, "xy_star", (2,))
    _check_same_points(xy, xy_star, "xy", "xy_star")
    Z_star = check_depths(Z_star, "Z_star")
    lead = np.broadcast_shapes(xy.shape[:-2], xy_star.shape[:-2])
    points = lead + xy.shape[-2:-1]
    try:
        Zs = np.mean(np.broadcast_to(Z_star, points), axis=-1)
    except ValueError:
        raise ShapeError(
            f"Z_star of shape {Z_star.shape} does not broadcast to the points {points}; pass one "
            "depth, or one per point"
        ) from None
    a = _quad_area(xy)
    a_star = _quad_area(xy_star)
    if np.any(a <= AREA_EPS):
        raise DegenerateInputError(
            "the target's image has no area (points collinear or coincident); cannot estimate "
            "its depth"
        )
    if np.any(a_star <= AREA_EPS):
        raise DegenerateInputError(
            "the desired image xy_star has no area (points collinear or coincident); teach the "
            "goal from a view where the target's points span an area"
        )
    Z = Zs * np.sqrt(a_star / a)
    return check_finite_result(
        np.broadcast_to(Z[..., None], points).copy(),
        "the depth estimate",
        "the target's image is too small against the desired one",
    )


# -- IBVS -------------------------------------------------------------------------------------
@dataclass
class IBVS:
    r"""Image-based visual servoing on point features (C&H 2006 eqs. 4 and 11).

    .. math:: v_c = -\lambda\, \hat L_x^+ (x - x^*)

    with :math:`x = \hat K^{-1} u` the normalised coordinates computed with the intrinsics the
    controller believes, and :math:`\hat L_x` from :func:`~labkit.servo.features.interaction_matrix`
    with the depth chosen by ``depth`` (see :data:`DEPTH_MODES`) evaluated where ``matrix``
    says (see :data:`MATRIX_AT`). The desired pixels ``u*`` are taught by showing the camera
    the goal, so errors in K or in the depth change the path, not the end point: the loop
    stops where the pixels agree.

    Parameters
    ----------
    K : array_like (3, 3)
        The controller's intrinsics (possibly wrong).
    Z_star : float or array_like (N,)
        Desired depths (metres), used by ``'constant'`` and ``'estimated'`` and by
        ``matrix='desired'``.
    depth : str
        One of :data:`DEPTH_MODES`.
    matrix : str
        One of :data:`MATRIX_AT`.
    gain : float or callable
        :math:`\lambda` in 1/s, or a function of the pixel error such as :class:`AdaptiveGain`.

    Examples
    --------
    The points appear 0.1 m further right (+x) than at the goal, so the camera is 0.1 m to
    the left of its goal and is told to move right, along +x, at lambda times 0.1 m:

    >>> import numpy as np
    >>> from labkit.servo.features import square_target, pixel_from_normalised
    >>> K = np.array([[600.0, 0, 320], [0, 600.0, 240], [0, 0, 1]])
    >>> P = square_target(0.05) + [0, 0, 0.3]
    >>> uv_star = pixel_from_normalised(P[:, :2] / P[:, 2:], K)
    >>> uv = pixel_from_normalised((P[:, :2] + [0.1, 0]) / P[:, 2:], K)
    >>> law = IBVS(K, Z_star=0.3, depth="true", gain=2.0)
    >>> np.round(law.twist(uv, uv_star, Z=P[:, 2]), 6) + 0.0
    array([0.2, 0. , 0. , 0. , 0. , 0. ])
    """

    K: np.ndarray
    Z_star: float | np.ndarray = 0.3
    depth: str = "true"
    matrix: str = "current"
    gain: float | AdaptiveGain = 5.0
    name: str = "ibvs"

    def __post_init__(self):
        self.K = as_float_array(self.K, "K", (3, 3))
        if not isinstance(self.depth, str) or self.depth not in DEPTH_MODES:
            raise ConfigurationError(f"depth must be one of {DEPTH_MODES}, got {self.depth!r}")
        if not isinstance(self.matrix, str) or self.matrix not in MATRIX_AT:
            raise ConfigurationError(f"matrix must be one of {MATRIX_AT}, got {self.matrix!r}")
        self.Z_star = check_depths(self.Z_star, "Z_star")
        self.gain = _check_gain(self.gain)

    def reset(self) -> None:
        """IBVS keeps no state; present so every law can be reset."""

    def twist(self, uv, uv_star, Z=None) -> np.ndarray:
        """Camera twist (..., 6) from observed and desired pixels (..., N, 2) and depths Z
        (..., N).
        """
        uv, uv_star = _check_features(uv, uv_star)
        xy = normalised_from_pixel(uv, self.K)
        xy_s = normalised_from_pixel(uv_star, self.K)
        if self.depth in ("true", "stereo"):
            if Z is None:
                raise ConfigurationError(
                    f"IBVS with depth={self.depth!r} needs the measured depth Z of each point; "
                    "pass Z=..., or use depth='estimated' or 'constant'"
                )
            Zc = check_depths(Z, "Z")
        elif self.depth == "estimated":
            Zc = depth_from_area(xy, xy_s, self.Z_star)
        else:
            Zc = np.asarray(self.Z_star, np.float64)
        if self.matrix == "current":
            L = interaction_matrix(xy, Zc)
        elif self.matrix == "desired":
            L = interaction_matrix(xy_s, self.Z_star)
        else:
            L = 0.5 * (interaction_matrix(xy, Zc) + interaction_matrix(xy_s, self.Z_star))
        e = _flat_error(xy - xy_s)
        lam = _gain(self.gain, pixel_error(uv, uv_star))
        return check_finite_result(
            -lam[..., None] * np.einsum("...ij,...j->...i", _pinv(L), e),
            "the IBVS twist",
            "the features or depths are too far from a camera's range",
        )


# -- PBVS -------------------------------------------------------------------------------------
def pose_from_points(uv, model, K) -> np.ndarray:
    """Target pose ``T_CO`` (..., 4, 4) from pixels (..., N, 2) of the model points (N, 3) (PnP).

    Uses OpenCV's IPPE for planar targets (``SOLVEPNP_IPPE``, falling back to ``SOLVEPNP_SQPNP``
    when IPPE returns NaN, which it does for some exactly symmetric views) and SQPnP otherwise;
    loops over the leading axes (OpenCV solves one view at a time).

    Examples
    --------
    >>> import numpy as np
    >>> from labkit.servo.features import square_target, pixel_from_normalised
    >>> K = np.array([[600.0, 0, 320], [0, 600.0, 240], [0, 0, 1]])
    >>> P = square_target(0.05) + [0.01, 0, 0.3]
    >>> T = pose_from_points(pixel_from_normalised(P[:, :2] / P[:, 2:], K), square_target(0.05), K)
    >>> np.round(T[:3, 3], 6)
    array([0.01, 0.  , 0.3 ])
    """
    uv = as_float_array(uv, "uv", (2,))
    model = as_float_array(model, "model", (3,))
    K = as_float_array(K, "K", (3, 3))
    if model.ndim != 2 or uv.shape[-2] != model.shape[0] or model.shape[0] < 4:
        raise ShapeError(
            "need >= 4 model points (N, 3) matching uv (..., N, 2); "
            f"got model {model.shape}, uv {uv.shape}"
        )
    if collinear(model):
        raise DegenerateInputError(
            "the model points are coincident or on one line; PnP needs points spanning a plane"
        )
    planar = np.ptp(model[:, 2]) < 1e-12
    flat = uv.reshape(-1, model.shape[0], 2)
    for pts in flat:
        if collinear(pts):
            raise DegenerateInputError(
                f"the observed points {pts.tolist()} are coincident or on one line: no unique "
                "target pose (is the target seen edge-on, or are the features mismatched?)"
            )
    out = np.zeros((flat.shape[0], 4, 4))
    methods = (
        (cv2.SOLVEPNP_IPPE, cv2.SOLVEPNP_SQPNP)
        if planar
        else (cv2.SOLVEPNP_SQPNP, cv2.SOLVEPNP_ITERATIVE)
    )
    for i, pts in enumerate(flat):
        for method in methods:  # IPPE can return NaN on exactly symmetric views: fall back
            with opencv_errors("solve PnP", DegenerateInputError, "spread the points out"):
                ok, rvec, tvec = cv2.solvePnP(model, pts, K, None, flags=method)
            if ok and np.isfinite(rvec).all() and np.isfinite(tvec).all():
                break
        else:
            raise ProjectionError(
                f"PnP found no pose for the observed points {pts.tolist()} (degenerate image?)"
            )
        out[i, :3, :3] = cv2.Rodrigues(rvec)[0]
        out[i, :3, 3] = tvec.ravel()
        out[i, 3, 3] = 1.0
    return out.reshape(uv.shape[:-2] + (4, 4))


@dataclass
class PBVS:
    r"""Position-based visual servoing from the estimated target pose (C&H 2006 section V).

    The target pose :math:`{}^{C}T_O` is estimated from the image (:func:`pose_from_points`,
    with the controller's K and target model) in the current and the desired view; their
    product is the current camera in the desired camera frame,
    :math:`{}^{C^*}T_C = {}^{C^*}T_O ({}^{C}T_O)^{-1} = (R, t)`. With the error
    :math:`e = (t, \theta u)`, C&H's second choice gives

    .. math:: v = -\lambda R^T t, \qquad \omega = -\lambda\, \theta u

    so the camera moves on a straight line to its goal and the error decays exponentially
    in 3-D; the image path is not controlled and features may leave the image (reported by
    the simulation as ``'lost_feature'``). A wrong K or model scale gives a wrong pose, but
    because the desired pose comes from the desired pixels through the same K, the loop
    still ends where the pixels agree.

    Parameters
    ----------
    K : array_like (3, 3)
        The controller's intrinsics.
    model : array_like (N, 3)
        The target's points in its own frame O (e.g. :func:`~labkit.servo.features.square_target`).
    gain : float or callable

    Examples
    --------
    >>> import numpy as np
    >>> from labkit.servo.features import square_target, pixel_from_normalised
    >>> K = np.array([[600.0, 0, 320], [0, 600.0, 240], [0, 0, 1]])
    >>> P = square_target(0.05) + [0, 0, 0.3]
    >>> uv_star = pixel_from_normalised(P[:, :2] / P[:, 2:], K)
    >>> uv = pixel_from_normalised((P[:, :2] + [0.1, 0]) / P[:, 2:], K)
    >>> law = PBVS(K, square_target(0.05), gain=2.0)
    >>> np.round(law.twist(uv, uv_star), 6) + 0.0
    array([0.2, 0. , 0. , 0. , 0. , 0. ])
    """

    K: np.ndarray
    model: np.ndarray
    gain: float | AdaptiveGain = 5.0
    name: str = "pbvs"

    def __post_init__(self):
        self.K = as_float_array(self.K, "K", (3, 3))
        self.model = as_float_array(self.model, "model", (3,))
        self.gain = _check_gain(self.gain)

    def reset(self) -> None:
        """PBVS keeps no state."""

    def error(self, uv, uv_star) -> tuple[np.ndarray, np.ndarray]:
        """``(t, theta_u)`` of :math:`{}^{C^*}T_C`, each (..., 3), and R (..., 3, 3) as a third
        item."""
        uv, uv_star = _check_features(uv, uv_star)
        T_CO = pose_from_points(uv, self.model, self.K)
        T_SO = pose_from_points(uv_star, self.model, self.K)
        R_CO, t_CO = T_CO[..., :3, :3], T_CO[..., :3, 3]
        R_SO, t_SO = T_SO[..., :3, :3], T_SO[..., :3, 3]
        R = R_SO @ np.swapaxes(R_CO, -1, -2)  # R_{C*C}
        t = t_SO - np.einsum("...ij,...j->...i", R, t_CO)
        return t, rotvec_from_matrix(R), R

    def twist(self, uv, uv_star, Z=None) -> np.ndarray:
        """Camera twist (..., 6); ``Z`` is ignored (the depth comes from the target model)."""
        uv, uv_star = _check_features(uv, uv_star)
        t, tu, R = self.error(uv, uv_star)
        lam = _gain(self.gain, pixel_error(uv, uv_star))[..., None]
        v = -lam * np.einsum("...ji,...j->...i", R, t)
        return np.concatenate([v, -lam * tu], axis=-1)


# -- the paper's direct mapping ---------------------------------------------------------------
@dataclass
class DirectMapping:
    r"""The paper's law: the pixel error mapped to a velocity by a constant gain matrix.

    .. math:: v_c = -\lambda\, G\, (u - u^*), \qquad G \in \mathbb{R}^{6 \times 2N} \text{ constant}

    This is the paper's "no interaction matrix" idea (Du & Xu 2020, abstract and section 0):
    nothing is recomputed on line, no depth is measured and nothing is estimated. How G is
    chosen is the whole story; the paper does not say, so the kit offers two documented ways:

    * :meth:`from_goal` -- calibrated once at the goal: :math:`G = L_u(u^*, Z^*)^+`, the
      pixel interaction matrix at the goal pose (what the robot would measure by small probe
      motions at the goal, :meth:`from_probes`).
    * :meth:`from_probes` -- the same matrix *measured*: move the camera by small known
      twists at the goal and record the pixel changes; no camera model at all.

    Where it breaks: G is exact only at the goal. Far from it -- a large rotation about the
    optical axis (the points swing round and the constant matrix asks for a translation
    instead), or a large change of depth (the true pixel motion per metre scales as 1/Z) --
    the closed loop is only locally stable; the camera can retreat, stall or lose the target.
    The kit's :class:`Switching` law, and the paper's "variable structure", answer exactly
    this: use a law valid far away until the direct mapping's region of validity is reached.

    Examples
    --------
    >>> import numpy as np
    >>> from labkit.servo.features import square_target, pixel_from_normalised
    >>> K = np.array([[600.0, 0, 320], [0, 600.0, 240], [0, 0, 1]])
    >>> P = square_target(0.05) + [0, 0, 0.3]
    >>> uv_star = pixel_from_normalised(P[:, :2] / P[:, 2:], K)
    >>> law = DirectMapping.from_goal(K, uv_star, Z_star=0.3, gain=2.0)
    >>> law.G.shape
    (6, 8)
    >>> uv = pixel_from_normalised((P[:, :2] + [0.01, 0]) / P[:, 2:], K)
    >>> np.round(law.twist(uv, uv_star), 6) + 0.0
    array([0.02, 0.  , 0.  , 0.  , 0.  , 0.  ])
    """

    G: np.ndarray
    gain: float | AdaptiveGain = 5.0
    name: str = "direct"

    def __post_init__(self):
        G = as_float_array(self.G, "G", ())
        if G.ndim != 2 or G.shape[0] != 6 or G.shape[1] % 2 or G.shape[1] == 0:
            raise ShapeError(f"G must be 6 x 2N (a twist per pixel error), got shape {G.shape}")
        self.G = G
        self.gain = _check_gain(self.gain)

    @classmethod
    def from_goal(cls, K, uv_star, Z_star, gain=5.0) -> "DirectMapping":
        """G = L_u(u*, Z*)^+ with the controller's K and desired depths Z* (scalar or (N,))."""
        Lu = pixel_interaction_matrix(uv_star, Z_star, K)
        return cls(_pinv(Lu), gain)

    @classmethod
    def from_probes(cls, observe, uv_star, step: float = 1e-3, gain=5.0) -> "DirectMapping":
        r"""G measured by six probe motions at the goal:
        :math:`J_{:,i} = (u(\delta e_i) - u^*)/\delta`.

        ``observe(dx)`` must return the pixels (N, 2) seen after displacing the camera by the
        small twist-times-time ``dx`` (6,) from the goal (and coming back); then
        :math:`G = J^+`. With central differences, see :func:`labkit.servo.sim.probe_function`.
        """
        uv_star = as_float_array(uv_star, "uv_star", (2,))
        step = as_scalar(step, "step", above=0.0)
        if not callable(observe):
            raise ConfigurationError("observe must be a function dx (6,) -> pixels (N, 2)")
        J = np.zeros((uv_star.size, 6))
        for i in range(6):
            d = np.zeros(6)
            d[i] = step
            plus, minus = (as_float_array(observe(s * d), "observe(dx)", (2,)) for s in (1, -1))
            if plus.shape != uv_star.shape or minus.shape != uv_star.shape:
                raise ShapeError(
                    f"observe(dx) must return pixels shaped like uv_star {uv_star.shape}, got "
                    f"{plus.shape}"
                )
            J[:, i] = (plus - minus).ravel() / (2 * step)
        return cls(_pinv(J), gain)

    def reset(self) -> None:
        """The direct mapping keeps no state."""

    def twist(self, uv, uv_star, Z=None) -> np.ndarray:
        """Camera twist (..., 6); ``Z`` is ignored (no depth is needed)."""
        uv, uv_star = _check_features(uv, uv_star)
        if uv.shape[-2] * 2 != self.G.shape[1]:
            raise ShapeError(f"G maps {self.G.shape[1] // 2} points, got {uv.shape[-2]}")
        e = _flat_error(uv - uv_star)
        lam = _gain(self.gain, pixel_error(uv, uv_star))
        return check_finite_result(
            -lam[..., None] * np.einsum("ij,...j->...i", self.G, e),
            "the direct-mapping twist",
            "G or the pixel errors are too large",
        )


# -- switching (variable structure) -----------------------------------------------------------
@dataclass
class Switching:
    r"""The paper's "variable structure": a far-field law, then a near-field law, with hysteresis.

    Rule (the kit's; the paper gives none): with :math:`\|e\|` the largest pixel error,

    * start with ``far`` (PBVS by default) if :math:`\|e\| >` ``switch_px`` + ``hysteresis_px``,
      otherwise with ``near``;
    * switch to ``near`` (IBVS or the direct mapping) once :math:`\|e\| <` ``switch_px``;
    * go back to ``far`` only if :math:`\|e\|` rises above ``switch_px + hysteresis_px``.

    PBVS moves the camera on a straight line whatever the rotation, where IBVS and the direct
    mapping may retreat or stall; close in, the image-based law is accurate and robust to
    calibration error (the end point is defined in the image). The band between the two
    thresholds stops the law from chattering when noise puts the error near one threshold.
    The state is the current mode per batch element, :attr:`mode` (True = near); call
    :meth:`reset` before a new run.

    Examples
    --------
    >>> import numpy as np
    >>> from labkit.servo.features import square_target, pixel_from_normalised
    >>> K = np.array([[600.0, 0, 320], [0, 600.0, 240], [0, 0, 1]])
    >>> P = square_target(0.05) + [0, 0, 0.3]
    >>> uv_star = pixel_from_normalised(P[:, :2] / P[:, 2:], K)
    >>> law = Switching(PBVS(K, square_target(0.05)), IBVS(K, 0.3, depth="estimated"),
    ...                 switch_px=40.0)
    >>> _ = law.twist(uv_star + [100.0, 0.0], uv_star); law.mode
    array(False)
    >>> _ = law.twist(uv_star + [30.0, 0.0], uv_star); law.mode
    array(True)
    """

    far: object
    near: object
    switch_px: float = 40.0
    hysteresis_px: float = 20.0
    name: str = "switching"
    mode: np.ndarray | None = field(default=None, repr=False)

    def __post_init__(self):
        try:
            self.switch_px = as_scalar(self.switch_px, "switch_px", above=0.0)
            self.hysteresis_px = as_scalar(self.hysteresis_px, "hysteresis_px", minimum=0.0)
        except LabkitError:
            raise ConfigurationError(
                "switch_px must be > 0 and hysteresis_px >= 0 (pixels)"
            ) from None
        for name in ("far", "near"):
            if not callable(getattr(getattr(self, name), "twist", None)):
                raise ConfigurationError(f"{name} must be a servo law (IBVS, PBVS, DirectMapping)")

    def reset(self) -> None:
        """Forget the mode (the next call decides from the error)."""
        self.mode = None
        self.far.reset()
        self.near.reset()

    def twist(self, uv, uv_star, Z=None) -> np.ndarray:
        """Camera twist (..., 6) of ``near`` or ``far`` for each batch element, by the rule above.

        ``uv`` (..., N, 2), ``uv_star`` (N, 2) or (..., N, 2) and ``Z`` (..., N) are passed on to
        the chosen law, whose equations give the twist (C&H 2006 eqs. 4 and 11 for IBVS, section V
        for PBVS). The mode is updated from the largest pixel error first, so an element
        that crosses ``switch_px`` on this call already gets the near law's twist.
        """
        uv, uv_star = _check_features(uv, uv_star)
        e = pixel_error(uv, uv_star)
        high = self.switch_px + self.hysteresis_px
        if self.mode is None or np.shape(self.mode) != e.shape:
            self.mode = e <= high
        self.mode = np.where(self.mode, e <= high, e < self.switch_px)
        near = np.asarray(self.mode)
        out = np.zeros(e.shape + (6,))
        if near.any():
            out[near] = self.near.twist(
                uv[near],
                uv_star[near] if uv_star.ndim == uv.ndim else uv_star,
                None if Z is None else np.asarray(Z)[near],
            )
        if (~near).any():
            out[~near] = self.far.twist(
                uv[~near],
                uv_star[~near] if uv_star.ndim == uv.ndim else uv_star,
                None if Z is None else np.asarray(Z)[~near],
            )
        return out


# -- the eye-to-hand position-only point servo -------------------------------------------------
@dataclass
class PointServo:
    r"""Drive one image point (a marker on the tool) onto another (the target): 3 translational DOF.

    The feature is :math:`s = (x, y, Z)` of the marker in the camera frame -- two normalised
    image coordinates from the image, the depth from the table plane or a stereo pair -- and
    the goal is the target's :math:`s^* = (x^*, y^*, Z^*)` measured the same way. For a
    marker moving with velocity :math:`\dot P = V` in front of a still camera,

    .. math::

        \dot s = L V,\quad
        L = \begin{pmatrix} 1/Z & 0 & -x/Z \\ 0 & 1/Z & -y/Z \\ 0 & 0 & 1 \end{pmatrix},
        \qquad V = -\lambda L^{-1} e
        = -\lambda \begin{pmatrix} Z e_x + x e_Z \\ Z e_y + y e_Z \\ e_Z \end{pmatrix}

    with :math:`e = s - s^*`. The velocity is in the camera frame; the base velocity is
    :math:`R_{BC} V` with the *believed* :math:`R_{BC}`. At the fixed point both the pixels
    and the measured depths agree; when both depths come from the same (wrong) camera pose --
    rays meeting planes of known height, or one stereo pair -- the marker ends exactly on the
    target whatever the extrinsic error, which only bends the path. This is why the rig's
    closed loop beats look-then-move (which is off by about the calibration error).

    Parameters
    ----------
    K : array_like (3, 3)
        The controller's intrinsics.
    gain : float or callable
        1/s, or a function of the pixel error.

    Examples
    --------
    >>> import numpy as np
    >>> K = np.array([[600.0, 0, 320], [0, 600.0, 240], [0, 0, 1]])
    >>> law = PointServo(K, gain=2.0)
    >>> law.velocity([380.0, 240.0], [320.0, 240.0], Z=0.6, Z_star=0.6)  # 0.06 m to the right
    array([-0.12,  0.  ,  0.  ])
    """

    K: np.ndarray
    gain: float | AdaptiveGain = 4.0
    name: str = "point"

    def __post_init__(self):
        self.K = as_float_array(self.K, "K", (3, 3))
        self.gain = _check_gain(self.gain)

    def reset(self) -> None:
        """The point servo keeps no state."""

    def _inputs(self, uv, uv_star, Z, Z_star):
        uv = as_float_array(uv, "uv", (2,))
        uv_star = as_float_array(uv_star, "uv_star", (2,))
        Z = as_float_array(Z, "Z", (), finite=False)
        if not np.isfinite(Z).all() or np.any(Z <= 0):
            raise ProjectionError(
                "the marker's depth must be finite and > 0 (in front of the camera)"
            )
        Z = check_depths(Z, "Z")
        Z_star = as_float_array(Z_star, "Z_star", (), finite=False)
        if not np.isfinite(Z_star).all() or np.any(Z_star <= 0):
            raise ProjectionError(
                f"the target's depth Z_star must be finite and > 0 (in front of the camera), got "
                f"{Z_star}; measure it the same way as Z (table plane or stereo)"
            )
        Z_star = check_depths(Z_star, "Z_star")
        lead = broadcast_lead(uv.shape[:-1], uv_star.shape[:-1], "uv", "uv_star")
        lead = broadcast_lead(lead, Z.shape, "the pixels", "Z")
        broadcast_lead(lead, Z_star.shape, "the pixels", "Z_star")
        return uv, uv_star, Z, Z_star

    def error(self, uv, uv_star, Z, Z_star) -> np.ndarray:
        """:math:`e = s - s^*` (..., 3): normalised image error and depth error (m)."""
        uv, uv_star, Z, Z_star = self._inputs(uv, uv_star, Z, Z_star)
        xy = normalised_from_pixel(uv, self.K)
        xy_s = normalised_from_pixel(uv_star, self.K)
        dz = Z - Z_star
        xy_e = xy - xy_s
        lead = np.broadcast_shapes(xy_e.shape[:-1], dz.shape)
        return np.concatenate(
            [np.broadcast_to(xy_e, lead + (2,)), np.broadcast_to(dz, lead)[..., None]], axis=-1
        )

    def velocity(self, uv, uv_star, Z, Z_star) -> np.ndarray:
        """Marker velocity (..., 3) in the camera frame, m/s, from pixels (..., 2) and depths
        (...)."""
        uv, uv_star, Z, Z_star = self._inputs(uv, uv_star, Z, Z_star)
        e = self.error(uv, uv_star, Z, Z_star)
        xy = normalised_from_pixel(uv, self.K)
        lam = _gain(self.gain, np.linalg.norm(uv - uv_star, axis=-1))[..., None]
        V = np.stack(
            [
                Z * e[..., 0] + xy[..., 0] * e[..., 2],
                Z * e[..., 1] + xy[..., 1] * e[..., 2],
                e[..., 2],
            ],
            axis=-1,
        )
        return -lam * V
