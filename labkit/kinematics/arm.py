r"""The paper's 6-DOF arm: lengths :math:`d_1 \dots d_5`, limits, FK, IK and the Jacobian.

The arm of eq. (3) in the modified DH convention of eq. (2):

=====  ===============  ======================  =========  ===============
joint  :math:`a_{i-1}`  :math:`\alpha_{i-1}`    :math:`d_i`  theta offset
=====  ===============  ======================  =========  ===============
1      0                0                       0          0
2      :math:`d_1`      :math:`\pi/2`           0          0
3      :math:`d_2`      0                       0          0
4      :math:`d_3`      :math:`\pi/2`           :math:`d_4`  :math:`\pi`
5      0                :math:`\pi/2`           0          :math:`\pi`
6      0                :math:`\pi/2`           0          0
tool   0                0                       :math:`d_5`  :math:`\pi/2` (fixed)
=====  ===============  ======================  =========  ===============

The paper names every length :math:`d`; in Craig's terms :math:`d_1, d_2, d_3` are link
lengths (:math:`a_1, a_2, a_3`: shoulder offset, upper arm, elbow offset), :math:`d_4` the
forearm (a true :math:`d_4`) and :math:`d_5` the tool length.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from labkit._validate import (
    MAX_LENGTH,
    as_count,
    as_flag,
    as_float_array,
    as_joints,
    as_poses,
    as_scalar,
    broadcast_lead,
)
from labkit.errors import ConfigurationError, ShapeError, UnreachableError
from labkit.kinematics import closed_form
from labkit.kinematics.dh import DHTable, inverse_transform, link_transform_modified
from labkit.kinematics.serial import SerialArm

__all__ = ["Arm", "IKSolution"]

#: Largest joint limit magnitude :class:`Arm` accepts (rad), about 16 turns.
MAX_JOINT_ANGLE = 100.0

Joints = np.ndarray  # (..., 6) float64, radians
Poses = np.ndarray  # (..., 4, 4) float64, homogeneous transforms


@dataclass(frozen=True)
class IKSolution:
    """All closed-form IK branches of a batch of poses (eqs. 8-26).

    Attributes
    ----------
    q : ndarray, shape (..., 8, 6)
        Joint values of each branch, radians; branch ``b = 4*shoulder + 2*elbow + wrist``
        (see :data:`labkit.kinematics.closed_form.BRANCH_LABELS`). Entries of branches that do not
        exist are 0, never NaN.
    valid : ndarray of bool, shape (..., 8)
        The branch exists (the pose is within reach for that shoulder/elbow choice).
    within_limits : ndarray of bool, shape (..., 8)
        The branch exists and every joint lies within the arm's limits.
    """

    q: np.ndarray
    valid: np.ndarray
    within_limits: np.ndarray
    q_min: np.ndarray | None = None
    q_max: np.ndarray | None = None

    labels = closed_form.BRANCH_LABELS

    @property
    def n_valid(self) -> np.ndarray:
        """Number of existing branches per pose, shape (...)."""
        return self.valid.sum(axis=-1)

    def nearest(self, q_ref) -> tuple[np.ndarray, np.ndarray]:
        """The within-limits branch closest to ``q_ref`` (sum of squared joint differences).

        Returns ``(q, found)`` of shapes (..., 6) and (...); where nothing is found, ``q`` is
        ``q_ref``. :meth:`Arm.ik_nearest` raises instead.
        """
        q_ref = as_joints(q_ref, name="q_ref")
        lead = broadcast_lead(self.q.shape[:-2], q_ref.shape[:-1], "the poses", "q_ref")
        q_ref_b = np.broadcast_to(q_ref, lead + (6,))
        sol = self if lead == self.q.shape[:-2] else self._broadcast(lead)
        qs = sol.closest_representatives(q_ref_b)
        with np.errstate(over="ignore"):  # a q_ref of 1e155 rad: every branch is as far
            dist = ((qs - q_ref_b[..., None, :]) ** 2).sum(axis=-1)
        dist = np.where(sol.within_limits, dist, np.inf)
        best = np.argmin(dist, axis=-1)
        found = np.take_along_axis(sol.within_limits, best[..., None], axis=-1)[..., 0]
        q = np.take_along_axis(qs, best[..., None, None], axis=-2)[..., 0, :]
        return np.where(found[..., None], q, q_ref_b), found

    def _broadcast(self, lead: tuple) -> "IKSolution":
        return IKSolution(
            np.broadcast_to(self.q, lead + self.q.shape[-2:]),
            np.broadcast_to(self.valid, lead + self.valid.shape[-1:]),
            np.broadcast_to(self.within_limits, lead + self.within_limits.shape[-1:]),
            self.q_min,
            self.q_max,
        )

    def closest_representatives(self, q_ref) -> np.ndarray:
        r"""Every branch with each joint shifted by a multiple of :math:`2\pi`, within the limits,
        to the value nearest ``q_ref``; shape (..., 8, 6).

        A joint whose range is :math:`2\pi` or more (the seed arm's q6 spans [-180, 180] deg)
        reaches some angles in two ways; moving to the far one turns the wrist the long way round.
        """
        q_ref = as_joints(q_ref, name="q_ref")
        lead = broadcast_lead(self.q.shape[:-2], q_ref.shape[:-1], "the poses", "q_ref")
        q = np.broadcast_to(self.q, lead + (8, 6))
        if self.q_min is None:
            return q
        ref = np.broadcast_to(q_ref, lead + (6,))[..., None, :]
        cand = q[..., None] + np.array([-2.0, 0.0, 2.0]) * np.pi  # (..., 8, 6, 3)
        tol = closed_form.LIMIT_TOL
        inside = (cand >= self.q_min[:, None] - tol) & (cand <= self.q_max[:, None] + tol)
        inside[..., 1] |= ~inside.any(axis=-1)  # nothing inside: keep the value as solved
        d = np.where(inside, np.abs(cand - ref[..., None]), np.inf)
        return np.take_along_axis(cand, np.argmin(d, axis=-1)[..., None], axis=-1)[..., 0]


def _solution(q, valid, within, q_min, q_max) -> IKSolution:
    """``IKSolution(q, valid, within, q_min, q_max)`` without the frozen dataclass's
    ``__init__`` (one ``object.__setattr__`` per field: a tenth of a one-pose IK call)."""
    sol = object.__new__(IKSolution)
    sol.__dict__.update(q=q, valid=valid, within_limits=within, q_min=q_min, q_max=q_max)
    return sol


@dataclass(frozen=True)
class Arm(SerialArm):
    """A 6R arm with the geometry of the paper's eq. (3): a :class:`SerialArm` (modified DH,
    the tool :math:`{}^6T_7` as ``tool``) with the paper's closed-form IK and named lengths.

    Parameters
    ----------
    d1, d2, d3, d4, d5 : float
        The paper's lengths in metres (see the module docstring for their meaning).
    q_min, q_max : array_like, shape (6,)
        Joint limits, radians.
    v_max, a_max : array_like, shape (6,)
        Joint speed (rad/s) and acceleration (rad/s^2) limits, used by the trajectories.
    name : str
        Used in URDF and messages.
    """

    d1: float
    d2: float
    d3: float
    d4: float
    d5: float
    q_min: np.ndarray
    q_max: np.ndarray
    v_max: np.ndarray
    a_max: np.ndarray
    name: str = "arm"

    def __post_init__(self):
        for k in ("d1", "d2", "d3", "d4", "d5"):
            try:
                v = as_scalar(getattr(self, k), k, minimum=0.0, maximum=MAX_LENGTH)
            except ConfigurationError:
                raise ConfigurationError(
                    f"{k} must be a length from 0 to {MAX_LENGTH:g} m, got {getattr(self, k)!r}"
                ) from None
            object.__setattr__(self, k, v)
        if self.d2 <= 0 or np.hypot(self.d3, self.d4) <= 0:
            raise ConfigurationError(
                "d2 and hypot(d3, d4) must be > 0 for the arm to have an elbow"
            )
        for k in ("q_min", "q_max", "v_max", "a_max"):
            try:
                v = np.array(getattr(self, k), dtype=np.float64)
            except (TypeError, ValueError):
                v = None
            if v is None or v.shape != (6,) or not np.isfinite(v).all():
                raise ConfigurationError(f"{k} must be 6 finite numbers, got {getattr(self, k)!r}")
            if k in ("q_min", "q_max") and np.any(np.abs(v) > MAX_JOINT_ANGLE):
                raise ConfigurationError(
                    f"{k} must lie within +-{MAX_JOINT_ANGLE:g} rad (a few turns), got {v!r}"
                )
            v.setflags(write=False)
            object.__setattr__(self, k, v)
        if np.any(self.q_min >= self.q_max):
            j = int(np.argmax(self.q_min >= self.q_max))
            raise ConfigurationError(
                f"joint {j + 1}: q_min {self.q_min[j]} must be below q_max {self.q_max[j]}"
            )
        if np.any(self.v_max <= 0) or np.any(self.a_max <= 0):
            raise ConfigurationError("v_max and a_max must be positive for every joint")
        t = self.dh
        rows = [
            {"a": a, "alpha": al, "d": d, "offset": o}
            for a, al, d, o in zip(t.a.tolist(), t.alpha.tolist(), t.d.tolist(), t.offset.tolist())
        ]
        self._init(rows, "modified", None, self.T_67, self.q_min, self.q_max, self.name)

    # -- the DH table -----------------------------------------------------------------------
    @cached_property
    def dh(self) -> DHTable:
        """The modified DH table of eq. (3), tool row included (see the module docstring)."""
        h = np.pi / 2
        return DHTable(
            a=[0.0, self.d1, self.d2, self.d3, 0.0, 0.0],
            alpha=[0.0, h, 0.0, h, h, h],
            d=[0.0, 0.0, 0.0, self.d4, 0.0, 0.0],
            offset=[0.0, 0.0, 0.0, np.pi, np.pi, 0.0],
            tool=[0.0, 0.0, self.d5, h],
        )

    @cached_property
    def T_67(self) -> np.ndarray:
        """The fixed tool transform :math:`{}^6T_7` of eq. (3): :math:`R_z(\\pi/2)`, then
        :math:`d_5` along z."""
        return link_transform_modified(*self.dh.tool)

    @cached_property
    def T_76(self) -> np.ndarray:
        """:math:`({}^6T_7)^{-1}`, the right-hand factor of eq. (8)."""
        return inverse_transform(self.T_67)

    @property
    def reach(self) -> tuple[float, float]:
        """Minimum and maximum distance (m) from the shoulder (frame 2 origin) to the wrist
        centre."""
        L = float(np.hypot(self.d3, self.d4))
        return abs(self.d2 - L), self.d2 + L

    # -- forward kinematics -------------------------------------------------------------------
    def fk(self, q) -> Poses:
        r"""Flange pose :math:`T_{06} = {}^0T_1 \cdots {}^5T_6`, paper eqs. (5)-(6).

        Parameters
        ----------
        q : array_like, shape (..., 6)
            Joint values, radians.

        Returns
        -------
        T_06 : ndarray, shape (..., 4, 4)

        Examples
        --------
        At zero the upper arm points along x and the forearm hangs down (eq. 6 with
        :math:`\theta = 0`: :math:`p = (d_1 + d_2 + d_3, 0, -d_4)`):

        >>> from labkit.kinematics import SEED_ARM as arm
        >>> import numpy as np
        >>> p = arm.fk(np.zeros(6))[:3, 3]
        >>> np.allclose(p, [arm.d1 + arm.d2 + arm.d3, 0.0, -arm.d4])
        True
        >>> arm.fk(np.zeros((2, 3, 6))).shape
        (2, 3, 4, 4)
        """
        return SerialArm.fk(self, q)

    def fk_tool(self, q) -> Poses:
        r"""Tool pose :math:`T_{07} = T_{06}\,{}^6T_7`, paper eq. (7); shape (..., 4, 4).

        >>> from labkit.kinematics import SEED_ARM as arm
        >>> import numpy as np
        >>> q = np.array([0.1, 0.5, 1.2, -0.3, 0.8, 0.2])
        >>> np.allclose(arm.fk_tool(q), arm.fk(q) @ arm.T_67)
        True
        """
        return SerialArm.fk_tool(self, q)

    # -- inverse kinematics -------------------------------------------------------------------
    def ik(self, T_06) -> IKSolution:
        r"""All closed-form solutions for flange pose(s) :math:`T_{06}`, eqs. (9)-(26).

        Parameters
        ----------
        T_06 : array_like, shape (..., 4, 4)

        Returns
        -------
        IKSolution
            ``q`` (..., 8, 6), ``valid`` (..., 8) and ``within_limits`` (..., 8).

        Raises
        ------
        labkit.errors.ShapeError, labkit.errors.NonFiniteError, labkit.errors.NotARotationError
            For input that is not a batch of rigid transforms.

        Examples
        --------
        >>> from labkit.kinematics import SEED_ARM as arm
        >>> import numpy as np
        >>> q = np.array([0.3, 0.6, 1.9, 0.4, -0.7, 1.1])
        >>> sol = arm.ik(arm.fk(q))
        >>> int(sol.n_valid), bool(np.allclose(arm.fk(sol.q[sol.valid]), arm.fk(q)))
        (4, True)
        >>> bool(np.any(np.all(np.isclose(sol.q, q), axis=-1)))
        True
        """
        T = _as_pose_fast(T_06)
        return self._ik(T, T, "T_06")

    def _ik(self, T, T_given, name: str) -> IKSolution:
        """Closed-form IK of flange poses ``T``; a bad pose is reported as ``T_given`` under
        ``name`` (the caller's own input)."""
        if T.ndim == 2:  # one pose: its own kernel, no reshapes, no numpy reduction
            q = np.empty((8, 6))
            flags = np.empty((2, 8), np.bool_)
            bad = closed_form._ik_single(
                T, self.d1, self.d2, self.d3, self.d4, self.q_min, self.q_max, q, flags
            )
            valid, within = flags[0], flags[1]
        else:
            flat = np.ascontiguousarray(T.reshape(-1, 4, 4))
            q, valid, within, err = closed_form.ik_batch(
                flat, self.d1, self.d2, self.d3, self.d4, self.q_min, self.q_max
            )
            bad = err.any()
            lead = T.shape[:-2]
            q, valid, within = (
                q.reshape(lead + (8, 6)),
                valid.reshape(lead + (8,)),
                within.reshape(lead + (8,)),
            )
        if bad:
            as_poses(T_given, name, max_abs=None)  # raises with a precise message
        return _solution(q, valid, within, self.q_min, self.q_max)

    def ik_tool(self, T_07) -> IKSolution:
        r"""All closed-form solutions for tool pose(s) :math:`T_{07}`: eq. (8),
        :math:`T_{06} = T_{07}\,({}^6T_7)^{-1}`, then :meth:`ik`.

        >>> from labkit.kinematics import SEED_ARM as arm
        >>> import numpy as np
        >>> q = np.array([-0.4, 0.9, 1.5, 0.2, 0.9, -0.5])
        >>> sol = arm.ik_tool(arm.fk_tool(q))
        >>> bool(np.allclose(arm.fk_tool(sol.q[sol.valid]), arm.fk_tool(q)))
        True
        """
        T = _as_pose_fast(T_07, "T_07")
        with np.errstate(over="ignore", invalid="ignore"):
            T_06 = T @ self.T_76  # eq. (8); finite for every finite rigid T_07
        return self._ik(T_06, T, "T_07")

    def ik_nearest(self, T_06, q_ref, *, tool: bool = False) -> Joints:
        """The valid, within-limits IK branch closest to ``q_ref``; shape (..., 6).

        Parameters
        ----------
        T_06 : array_like, shape (..., 4, 4)
            Flange pose(s), or tool pose(s) :math:`T_{07}` with ``tool=True``.
        q_ref : array_like, shape (..., 6)
            Reference joints (usually the current ones); broadcast against the poses.

        Raises
        ------
        labkit.errors.UnreachableError
            If some pose has no branch within limits; the message says which pose, why, and by
            how much (beyond reach, inside the minimum reach, or which joint limit).

        Examples
        --------
        >>> from labkit.kinematics import SEED_ARM as arm
        >>> import numpy as np
        >>> q = np.array([0.2, 0.7, 1.6, 0.1, 0.6, 0.3])
        >>> np.allclose(arm.ik_nearest(arm.fk(q), q + 0.01), q)
        True
        >>> far = arm.fk(q); far[:3, 3] = [2.0, 0.0, 0.0]
        >>> arm.ik_nearest(far, q)
        Traceback (most recent call last):
        ...
        labkit.errors.UnreachableError: pose is out of reach: the wrist centre is 1.95 m ...
        """
        sol = self.ik_tool(T_06) if as_flag(tool, "tool") else self.ik(T_06)
        q, found = sol.nearest(q_ref)
        if not np.all(found):
            T = _as_pose_fast(T_06)
            T6 = T @ self.T_76 if tool else T
            flat_found = np.ravel(found)
            i = int(np.argmin(flat_found))
            idx = np.unravel_index(i, found.shape) if found.ndim else ()
            lead = found.shape
            Ti = np.broadcast_to(T6, lead + (4, 4)).reshape(-1, 4, 4)[i]
            sol_i = IKSolution(
                np.broadcast_to(sol.q, lead + (8, 6)).reshape(-1, 8, 6)[i],
                np.broadcast_to(sol.valid, lead + (8,)).reshape(-1, 8)[i],
                np.broadcast_to(sol.within_limits, lead + (8,)).reshape(-1, 8)[i],
                self.q_min,
                self.q_max,
            )
            where = f"pose {tuple(int(j) for j in idx)} " if idx else "pose "
            n_bad = int(flat_found.size - flat_found.sum())
            more = (
                f" ({n_bad} of {flat_found.size} poses unreachable)" if flat_found.size > 1 else ""
            )
            raise UnreachableError(where + self.why_unreachable(Ti, sol_i) + more)
        return q

    def why_unreachable(self, T_06, sol: IKSolution | None = None) -> str:
        """A student-readable reason why a single flange pose has no usable IK branch."""
        T = as_poses(T_06, "T_06", max_abs=None)
        if T.shape != (4, 4):
            raise ShapeError(f"why_unreachable takes one pose (4, 4), got shape {T.shape}")
        sol = self.ik(T) if sol is None else sol
        lo, hi = self.reach
        px, py, pz = T[:3, 3]
        dist = float(np.hypot(np.hypot(px, py) - self.d1, pz))
        if not sol.valid.any():
            if dist > hi:
                return (
                    f"is out of reach: the wrist centre is {dist:.3g} m from the shoulder, "
                    f"{dist - hi:.3g} m beyond the arm's reach of {hi:.3g} m"
                )
            return (
                f"is too close: the wrist centre is {dist:.3g} m from the shoulder, "
                f"{lo - dist:.3g} m inside the arm's minimum reach of {lo:.3g} m"
            )
        # reachable, but every branch breaks a limit: report the smallest violation
        q = sol.q[sol.valid]
        over = np.maximum(self.q_min - q, 0) + np.maximum(q - self.q_max, 0)
        b = int(np.argmin(over.sum(axis=-1)))
        j = int(np.argmax(over[b]))
        label = closed_form.BRANCH_LABELS[int(np.flatnonzero(sol.valid)[b])]
        return (
            f"is within reach but no IK branch respects the joint limits: the closest ({label}) "
            f"puts joint {j + 1} at {np.degrees(q[b, j]):.1f} deg, "
            f"{np.degrees(over[b, j]):.2f} deg "
            f"outside [{np.degrees(self.q_min[j]):.0f}, {np.degrees(self.q_max[j]):.0f}] deg"
        )

    # -- differential kinematics ----------------------------------------------------------------
    def jacobian(self, q, *, tool: bool = False, frame: str = "base") -> np.ndarray:
        r"""Geometric Jacobian in the base frame (``frame="end"``: the flange/tool frame),
        shape (..., 6, 6).

        Rows are :math:`(v_x, v_y, v_z, \omega_x, \omega_y, \omega_z)` of the flange origin (or
        the tool point with ``tool=True``); column :math:`j` is
        :math:`[z_j \times (p - o_j);\ z_j]` for joint :math:`j` turning about :math:`z_j` of DH
        frame :math:`j` (modified convention).

        References
        ----------
        B. Siciliano et al., *Robotics: Modelling, Planning and Control*, eq. (3.30).

        Examples
        --------
        >>> from labkit.kinematics import SEED_ARM as arm
        >>> import numpy as np
        >>> J = arm.jacobian(np.zeros(6))
        >>> J.shape, np.allclose(J[3:, 0], [0, 0, 1])
        ((6, 6), True)
        """
        return SerialArm.jacobian(self, q, tool=tool, frame=frame)

    # -- limits ----------------------------------------------------------------------------------
    def random_joints(
        self, n: int, seed: int | np.random.Generator = 0, margin: float = 0.0
    ) -> Joints:
        """``n`` joint vectors uniform within the limits (shrunk by ``margin`` rad), seeded.

        ``n`` is a count from 0 to :data:`labkit._validate.MAX_BATCH`; ``seed`` a non-negative
        int or a :class:`numpy.random.Generator`; ``margin`` a finite angle >= 0.

        >>> from labkit.kinematics import SEED_ARM as arm
        >>> arm.random_joints(3, seed=1).shape
        (3, 6)
        >>> arm.random_joints(-1)
        Traceback (most recent call last):
        ...
        labkit.errors.ConfigurationError: n must be a whole number from 0 to 10000000, got -1
        """
        # the seed arm's signature (n required, seed positional); the sampling is SerialArm's
        return super().random_joints(as_count(n, "n"), seed=seed, margin=margin)


def _as_pose_fast(T, name: str = "T_06") -> np.ndarray:
    """Shape and dtype check only (the IK kernel checks finiteness and rigidity); a float64
    array of shape (..., 4, 4) passes as it is."""
    if type(T) is np.ndarray and T.dtype == np.float64 and T.shape[-2:] == (4, 4):
        return T
    return as_float_array(T, name, (4, 4), finite=False)
