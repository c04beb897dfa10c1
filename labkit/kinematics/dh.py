"""Elementary transforms (paper eq. 1) and the modified Denavit-Hartenberg table (eq. 2).

Everything here is plain vectorised numpy: it is the readable reference that the compiled
kernels in :mod:`labkit.kinematics._kernels` are tested against.

Frame convention: ``T_AB`` is the pose of frame B expressed in frame A, so
``T_AC = T_AB @ T_BC``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from labkit._validate import (
    MAX_LENGTH,
    as_flag,
    as_float_array,
    as_poses,
    check_finite_result,
)
from labkit.errors import ConfigurationError, NonFiniteError, ShapeError

__all__ = [
    "rot_x",
    "rot_y",
    "rot_z",
    "trans",
    "link_transform_modified",
    "link_transform_standard",
    "inverse_transform",
    "pose_from_rotation_translation",
    "DHTable",
]


def _rot(theta, axis: int) -> np.ndarray:
    theta = as_float_array(theta, "theta", ())
    c, s = np.cos(theta), np.sin(theta)
    T = np.zeros(theta.shape + (4, 4))
    T[..., 3, 3] = 1.0
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    T[..., axis, axis] = 1.0
    T[..., i, i] = c
    T[..., j, j] = c
    T[..., i, j] = -s
    T[..., j, i] = s
    return T


def rot_x(theta) -> np.ndarray:
    r"""Homogeneous rotation about x, paper eq. (1) :math:`T(x, \theta)`; shape ``(..., 4, 4)``.

    >>> import numpy as np
    >>> np.round(rot_x(np.pi / 2)[:3, :3], 12) + 0.0
    array([[ 1.,  0.,  0.],
           [ 0.,  0., -1.],
           [ 0.,  1.,  0.]])
    """
    return _rot(theta, 0)


def rot_y(theta) -> np.ndarray:
    r"""Homogeneous rotation about y, paper eq. (1) :math:`T(y, \theta)`; shape ``(..., 4, 4)``.

    >>> import numpy as np
    >>> np.round(rot_y(np.pi / 2)[:3, :3], 12) + 0.0
    array([[ 0.,  0.,  1.],
           [ 0.,  1.,  0.],
           [-1.,  0.,  0.]])
    """
    return _rot(theta, 1)


def rot_z(theta) -> np.ndarray:
    r"""Homogeneous rotation about z, paper eq. (1) :math:`T(z, \theta)`; shape ``(..., 4, 4)``.

    >>> import numpy as np
    >>> np.round(rot_z(np.pi / 2)[:3, :3], 12) + 0.0
    array([[ 0., -1.,  0.],
           [ 1.,  0.,  0.],
           [ 0.,  0.,  1.]])
    """
    return _rot(theta, 2)


def trans(x=0.0, y=0.0, z=0.0) -> np.ndarray:
    """Homogeneous translation; broadcasts over its arguments, shape ``(..., 4, 4)``.

    >>> trans(1.0, 2.0, 3.0)[:3, 3]
    array([1., 2., 3.])
    """
    x, y, z = _broadcast(x=x, y=y, z=z)
    T = np.zeros(x.shape + (4, 4))
    T[..., [0, 1, 2, 3], [0, 1, 2, 3]] = 1.0
    T[..., 0, 3], T[..., 1, 3], T[..., 2, 3] = x, y, z
    return T


def link_transform_modified(a, alpha, d, theta) -> np.ndarray:
    r"""The modified (Craig) DH link transform :math:`{}^{i-1}T_i`, paper eq. (2).

    .. math::

        {}^{i-1}T_i = R_x(\alpha_{i-1})\, D_x(a_{i-1})\, R_z(\theta_i)\, D_z(d_i) =
        \begin{bmatrix}
        c\theta_i & -s\theta_i & 0 & a_{i-1} \\
        s\theta_i c\alpha_{i-1} & c\theta_i c\alpha_{i-1} & -s\alpha_{i-1} & -s\alpha_{i-1} d_i \\
        s\theta_i s\alpha_{i-1} & c\theta_i s\alpha_{i-1} & c\alpha_{i-1} & c\alpha_{i-1} d_i \\
        0 & 0 & 0 & 1 \end{bmatrix}

    Arguments broadcast; the result has shape ``(..., 4, 4)``.

    References
    ----------
    J. J. Craig, *Introduction to Robotics*, 3rd ed., eq. (3.6).

    Examples
    --------
    >>> import numpy as np
    >>> T = link_transform_modified(0.1, np.pi / 2, 0.2, 0.0)
    >>> np.round(T, 12) + 0.0
    array([[ 1. ,  0. ,  0. ,  0.1],
           [ 0. ,  0. , -1. , -0.2],
           [ 0. ,  1. ,  0. ,  0. ],
           [ 0. ,  0. ,  0. ,  1. ]])
    >>> np.allclose(T, rot_x(np.pi / 2) @ trans(0.1) @ rot_z(0.0) @ trans(z=0.2))
    True
    """
    a, alpha, d, theta = _broadcast(a=a, alpha=alpha, d=d, theta=theta)
    ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    T = np.zeros(theta.shape + (4, 4))
    T[..., 0, 0], T[..., 0, 1], T[..., 0, 3] = ct, -st, a
    T[..., 1, 0], T[..., 1, 1], T[..., 1, 2], T[..., 1, 3] = st * ca, ct * ca, -sa, -sa * d
    T[..., 2, 0], T[..., 2, 1], T[..., 2, 2], T[..., 2, 3] = st * sa, ct * sa, ca, ca * d
    T[..., 3, 3] = 1.0
    return T


def link_transform_standard(a, alpha, d, theta) -> np.ndarray:
    r"""The *standard* (distal) DH link transform, for comparison with eq. (2).

    .. math:: {}^{i-1}T_i = R_z(\theta_i)\, D_z(d_i)\, D_x(a_i)\, R_x(\alpha_i)

    The paper uses the modified convention; a student who multiplies in this order gets a
    different arm. :mod:`labkit.checks` uses this to recognise that mistake.

    >>> import numpy as np
    >>> T = link_transform_standard(0.1, np.pi / 2, 0.2, 0.0)
    >>> np.allclose(T, rot_z(0.0) @ trans(z=0.2) @ trans(0.1) @ rot_x(np.pi / 2))
    True
    """
    a, alpha, d, theta = _broadcast(a=a, alpha=alpha, d=d, theta=theta)
    with np.errstate(over="ignore", invalid="ignore"):
        T = rot_z(theta) @ trans(z=d) @ trans(a) @ rot_x(alpha)
    return check_finite_result(T, "the link transform", "use link lengths of a real arm")


def _broadcast(**values) -> list[np.ndarray]:
    """The named values as finite float64 arrays broadcast together, or a typed error."""
    arrays = [as_float_array(v, k, ()) for k, v in values.items()]
    try:
        return np.broadcast_arrays(*arrays)
    except ValueError:
        shapes = ", ".join(f"{k} {a.shape}" for k, a in zip(values, arrays))
        raise ShapeError(
            f"{shapes} do not broadcast; pass scalars, or arrays of one shape"
        ) from None


def inverse_transform(T) -> np.ndarray:
    r"""Inverse of rigid transform(s) ``(..., 4, 4)``: :math:`T^{-1} = [R^T, -R^T p]`.

    The numeric counterpart of :func:`labkit.symbolic.derivation.rigid_inverse`: the inverses
    the IK is built from are :math:`({}^6T_7)^{-1}` (eq. 8, :attr:`Arm.T_76`),
    :math:`({}^0T_1)^{-1}` (eq. 10), :math:`({}^0T_3)^{-1}` (eq. 14), :math:`({}^3T_4)^{-1}`
    (eq. 16) and :math:`({}^0T_4)^{-1}` (eq. 22).

    >>> import numpy as np
    >>> T = rot_z(0.3) @ trans(1.0, 2.0, 3.0)
    >>> np.allclose(inverse_transform(T) @ T, np.eye(4))
    True
    """
    T = as_poses(T, "T")
    Ti = np.zeros_like(T)
    Rt = np.swapaxes(T[..., :3, :3], -1, -2)
    Ti[..., :3, :3] = Rt
    with np.errstate(over="ignore", invalid="ignore"):
        Ti[..., :3, 3] = -np.einsum("...ij,...j->...i", Rt, T[..., :3, 3])
    Ti[..., 3, 3] = 1.0
    return check_finite_result(Ti, "the inverse transform", "its translation is too large")


def pose_from_rotation_translation(R, p) -> np.ndarray:
    """Homogeneous pose(s) from rotation(s) ``(..., 3, 3)`` and translation(s) ``(..., 3)``.

    >>> import numpy as np
    >>> pose_from_rotation_translation(np.eye(3), [1.0, 2.0, 3.0])[:3, 3]
    array([1., 2., 3.])
    """
    R = as_float_array(R, "R", (3, 3))
    p = as_float_array(p, "p", (3,))
    shape = np.broadcast_shapes(R.shape[:-2], p.shape[:-1])
    T = np.zeros(shape + (4, 4))
    T[..., :3, :3] = R
    T[..., :3, 3] = p
    T[..., 3, 3] = 1.0
    return T


@dataclass(frozen=True)
class DHTable:
    r"""A serial arm in the modified (Craig) DH convention of paper eq. (2).

    Row ``i`` (0-based) holds :math:`a_{i-1}, \alpha_{i-1}, d_i` and the constant offset added to
    the joint value: :math:`\theta_i = q_i + \text{offset}_i`. A fixed tool transform
    :math:`{}^{n}T_{n+1}` (paper eq. 3, :math:`{}^6T_7`) is stored as one more DH row with no joint.

    Attributes
    ----------
    a, alpha, d, offset : ndarray, shape (n,)
        Link length :math:`a_{i-1}` (m), twist :math:`\alpha_{i-1}` (rad), offset :math:`d_i` (m)
        and joint offset (rad).
    tool : ndarray, shape (4,)
        ``(a, alpha, d, theta)`` of the fixed tool row.

    Examples
    --------
    >>> import numpy as np
    >>> planar = DHTable(a=[0.0, 1.0], alpha=[0.0, 0.0], d=[0.0, 0.0], offset=[0.0, 0.0])
    >>> planar.n_joints
    2
    >>> np.round(planar.fk_reference([0.0, np.pi / 2])[:3, :2], 12) + 0.0
    array([[ 0., -1.],
           [ 1.,  0.],
           [ 0.,  0.]])
    """

    a: np.ndarray
    alpha: np.ndarray
    d: np.ndarray
    offset: np.ndarray
    tool: np.ndarray = field(default_factory=lambda: np.zeros(4))

    def __post_init__(self):
        cols = {}
        for name in ("a", "alpha", "d", "offset"):
            try:
                v = np.array(as_float_array(getattr(self, name), f"DH column {name}", ()))
            except (ShapeError, NonFiniteError) as exc:
                raise ConfigurationError(str(exc)) from None
            if v.ndim != 1 or v.shape[0] == 0:
                raise ConfigurationError(
                    f"DH column {name} must be 1-D with one entry per joint, got shape {v.shape}"
                )
            cols[name] = v
        n = cols["a"].shape[0]
        if any(v.shape[0] != n for v in cols.values()):
            raise ConfigurationError(
                "DH columns a, alpha, d, offset must have the same length, got "
                + ", ".join(f"{k}={v.shape[0]}" for k, v in cols.items())
            )
        try:
            tool = np.array(as_float_array(self.tool, "the tool row", ()))
        except (ShapeError, NonFiniteError) as exc:
            raise ConfigurationError(str(exc)) from None
        if tool.shape != (4,):
            raise ConfigurationError(
                f"tool row must be (a, alpha, d, theta), got shape {tool.shape}"
            )
        for name, v in list(cols.items()) + [("tool", tool)]:
            if np.any(np.abs(v) > MAX_LENGTH):
                raise ConfigurationError(
                    f"DH column {name} has a value beyond {MAX_LENGTH:g} (m or rad): {v}"
                )
        for name, v in cols.items():
            v.setflags(write=False)
            object.__setattr__(self, name, v)
        tool.setflags(write=False)
        object.__setattr__(self, "tool", tool)

    @property
    def n_joints(self) -> int:
        return int(self.a.shape[0])

    def rows(self) -> np.ndarray:
        """The table as an ``(n + 1, 4)`` array of ``(a_{i-1}, alpha_{i-1}, d_i, offset_i)``,
        the last row being the fixed tool transform."""
        return np.vstack([np.column_stack([self.a, self.alpha, self.d, self.offset]), self.tool])

    def link_transforms(self, q) -> np.ndarray:
        """All link transforms :math:`{}^{i-1}T_i` of eq. (3) for joints ``q`` of shape
        ``(..., n)``; returns ``(n + 1, ..., 4, 4)``, the last being the tool transform."""
        q = as_float_array(q, "q", (self.n_joints,))
        theta = np.moveaxis(q, -1, 0) + self.offset.reshape((-1,) + (1,) * (q.ndim - 1))
        Ts = link_transform_modified(
            self.a.reshape(theta.shape[:1] + (1,) * (q.ndim - 1)),
            self.alpha.reshape(theta.shape[:1] + (1,) * (q.ndim - 1)),
            self.d.reshape(theta.shape[:1] + (1,) * (q.ndim - 1)),
            theta,
        )
        tool = np.broadcast_to(link_transform_modified(*self.tool), q.shape[:-1] + (4, 4))
        return np.concatenate([Ts, tool[None]], axis=0)

    def fk_reference(self, q, tool: bool = False) -> np.ndarray:
        """Forward kinematics as the plain product of eq. (3)'s matrices, eq. (5) (or eq. 7
        with ``tool=True``). Slow and obvious: the reference the compiled FK is tested against."""
        tool = as_flag(tool, "tool")
        Ts = self.link_transforms(q)
        T = Ts[0]
        for A in Ts[1 : self.n_joints + (1 if tool else 0)]:
            T = T @ A
        return T
