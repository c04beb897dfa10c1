r"""Any serial arm from its Denavit-Hartenberg table: FK, every link frame, Jacobian, IK.

:class:`SerialArm` generalises the paper's arm (eq. 3) to any chain of ``n`` revolute or
prismatic joints, ``n >= 1``, in either DH convention:

``"modified"`` (Craig, the paper's eq. 2)
    Row ``i`` holds :math:`a_{i-1}, \alpha_{i-1}, d_i` and
    :math:`{}^{i-1}T_i = R_x(\alpha_{i-1}) D_x(a_{i-1}) R_z(\theta_i) D_z(d_i)`.
``"standard"`` (distal, Denavit-Hartenberg; the UR5's published table)
    Row ``i`` holds :math:`a_i, \alpha_i, d_i` and
    :math:`{}^{i-1}T_i = R_z(\theta_i) D_z(d_i) D_x(a_i) R_x(\alpha_i)`.

Joint variables. For a revolute row (``joint="R"``) :math:`\theta_i = q_i + \text{offset}_i`
and :math:`d_i` is the row's ``d``; the row's ``theta`` must be 0 (a revolute joint's constant
angle is its ``offset``). For a prismatic row (``joint="P"``) :math:`d_i = d + q_i +
\text{offset}_i` and :math:`\theta_i` is the row's fixed ``theta`` (default 0). So ``offset`` is
always what is added to the joint value, as in the Robotics Toolbox.

Frames. ``T_W0 = base`` places frame 0 in the world (identity by default); ``fk(q)`` is the
flange :math:`T_{Wn} = T_{W0}\,{}^0T_1 \cdots {}^{n-1}T_n`, ``fk_tool(q)`` appends the fixed
``tool`` :math:`T_{n,\text{tool}}`. ``fk_all(q)[..., i, :, :]`` is DH frame ``i`` in the world
for ``i = 0 .. n``: frame 0 is ``base``, frame ``n`` the flange. In the modified convention
frame ``i`` is attached to link ``i`` and joint ``i`` turns about (slides along) its z axis,
so a URDF link ``i`` whose joint origin is row ``i``'s transform has exactly this frame. In the
standard convention frame ``i`` sits at the far end of link ``i`` and joint ``i`` moves about
z of frame ``i - 1``.

Limits default to :math:`\pm\pi` for revolute joints and ``[0, 1]`` m for prismatic ones
(:data:`DEFAULT_PRISMATIC_LIMITS`).

Examples
--------
A planar 2R arm with 1 m links (standard DH):

>>> import numpy as np
>>> from labkit.kinematics import SerialArm
>>> arm = SerialArm.from_dh(
...     [dict(a=1.0, alpha=0.0, d=0.0), dict(a=1.0, alpha=0.0, d=0.0)], convention="standard")
>>> arm.n, arm.joint_types
(2, ('R', 'R'))
>>> np.round(arm.fk([0.0, np.pi / 2])[:3, 3], 12) + 0.0
array([1., 1., 0.])
>>> arm.fk_all(np.zeros(2)).shape
(3, 4, 4)

References
----------
J. J. Craig, *Introduction to Robotics*, 3rd ed., section 3.4 (modified DH).
P. Corke, *Robotics, Vision and Control*, 2nd ed., section 7.1 (both conventions).
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from labkit._validate import (
    MAX_LENGTH,
    as_count,
    as_flag,
    as_float_array,
    as_poses,
    as_scalar,
    as_seed,
)
from labkit.errors import ConfigurationError, JointLimitError, LabkitError, NoClosedFormError
from labkit.kinematics import _kernels
from labkit.kinematics.dh import link_transform_modified, link_transform_standard

__all__ = ["DHRow", "SerialArm", "CONVENTIONS", "JOINT_TYPES", "DEFAULT_PRISMATIC_LIMITS"]

#: The two DH conventions :meth:`SerialArm.from_dh` accepts.
CONVENTIONS = ("modified", "standard")
#: Joint types: revolute and prismatic.
JOINT_TYPES = ("R", "P")
#: Default limits of a prismatic joint (m) when ``q_min``/``q_max`` are omitted.
DEFAULT_PRISMATIC_LIMITS = (0.0, 1.0)
#: Default limits of a revolute joint (rad).
DEFAULT_REVOLUTE_LIMITS = (-math.pi, math.pi)
#: Largest joint-limit magnitude accepted (rad or m), about 16 turns.
MAX_JOINT_VALUE = 100.0
#: Keys of one row of the table; ``a``, ``alpha`` and ``d`` are required.
ROW_KEYS = ("a", "alpha", "d", "offset", "joint", "theta")
REQUIRED_ROW_KEYS = ("a", "alpha", "d")
#: Keys of :meth:`SerialArm.to_dict` (and of an arm file).
ARM_KEYS = ("name", "convention", "rows", "base", "tool", "q_min", "q_max")
#: Joint-limit tolerance (rad or m) of :meth:`SerialArm.within_limits`.
LIMIT_TOL = 1e-9

Joints = np.ndarray  # (..., n) float64, radians or metres
Poses = np.ndarray  # (..., 4, 4) float64, homogeneous transforms


@dataclass(frozen=True)
class DHRow:
    """One row of a DH table (see the module docstring for the meaning in each convention).

    Attributes
    ----------
    a, alpha, d : float
        Link length (m), twist (rad), link offset (m).
    offset : float
        Added to the joint value: to :math:`\\theta` (revolute) or to :math:`d` (prismatic).
    joint : str
        ``"R"`` or ``"P"``.
    theta : float
        Fixed joint angle of a prismatic row (0 for revolute rows).
    """

    a: float
    alpha: float
    d: float
    offset: float = 0.0
    joint: str = "R"
    theta: float = 0.0

    def as_dict(self) -> dict:
        """The row as a JSON-able mapping (``theta`` only for prismatic rows)."""
        out = {"a": self.a, "alpha": self.alpha, "d": self.d, "offset": self.offset}
        out["joint"] = self.joint
        if self.joint == "P":
            out["theta"] = self.theta
        return out


def _row_from(i: int, row) -> DHRow:
    """Row ``i`` (0-based) of a table as a :class:`DHRow`, or a ConfigurationError naming it."""
    where = f"DH row {i + 1}"
    if isinstance(row, DHRow):
        row = row.as_dict()
    if not isinstance(row, Mapping):
        raise ConfigurationError(
            f"{where} must be a mapping with keys {', '.join(ROW_KEYS)}, got {type(row).__name__}"
        )
    unknown = [k for k in row if k not in ROW_KEYS]
    if unknown:
        raise ConfigurationError(
            f"{where} has unknown key {unknown[0]!r}; the keys are {', '.join(ROW_KEYS)}"
        )
    for k in REQUIRED_ROW_KEYS:
        if k not in row:
            raise ConfigurationError(f"{where} is missing {k!r} (it needs {', '.join(ROW_KEYS)})")
    joint = row.get("joint", "R")
    if not isinstance(joint, str) or joint.upper() not in JOINT_TYPES:
        raise ConfigurationError(
            f"{where}: joint must be 'R' (revolute) or 'P' (prismatic), got {joint!r}"
        )
    joint = joint.upper()
    vals = {}
    for k in ("a", "alpha", "d", "offset", "theta"):
        v = row.get(k, 0.0)
        if isinstance(v, (bool, np.bool_)) or not isinstance(
            v, (int, float, np.integer, np.floating)
        ):
            raise ConfigurationError(f"{where}: {k} must be a number, got {v!r}")
        v = float(v)
        if not math.isfinite(v) or abs(v) > MAX_LENGTH:
            unit = (
                f" (lengths are in metres: {v:g} mm is {v / 1000:g} m, divide by 1000)"
                if k in ("a", "d") and math.isfinite(v)
                else ""
            )
            raise ConfigurationError(
                f"{where}: {k} must be a finite number within +-{MAX_LENGTH:g} (m or rad), "
                f"got {v!r}{unit}"
            )
        vals[k] = v
    if joint == "R" and vals["theta"] != 0.0:
        raise ConfigurationError(
            f"{where}: theta is fixed only for a prismatic joint; a revolute joint's constant "
            f"angle is its offset (put {vals['theta']!r} in offset)"
        )
    return DHRow(joint=joint, **vals)


def _rigid(T, what: str) -> np.ndarray:
    if T is None:
        return np.eye(4)
    try:
        arr = np.array(as_poses(T, what), dtype=np.float64)
    except LabkitError as exc:
        raise ConfigurationError(f"{what} must be a rigid 4 x 4 pose: {exc}") from None
    if arr.shape != (4, 4):
        raise ConfigurationError(f"{what} must be one 4 x 4 pose, got shape {arr.shape}")
    if np.abs(arr[:3, 3]).max() > MAX_LENGTH:
        raise ConfigurationError(f"{what}'s translation must lie within +-{MAX_LENGTH:g} m")
    arr[3] = (0.0, 0.0, 0.0, 1.0)
    return arr


def _limits(v, name: str, n: int, default: np.ndarray) -> np.ndarray:
    if v is None:
        return default.copy()
    try:
        arr = np.array(v, dtype=np.float64)
    except (TypeError, ValueError):
        raise ConfigurationError(f"{name} must be {n} numbers, got {v!r}") from None
    if arr.shape != (n,):
        raise ConfigurationError(
            f"{name} must have one entry per joint ({n}), got shape {arr.shape}"
        )
    bad = ~np.isfinite(arr) | (np.abs(arr) > MAX_JOINT_VALUE)
    if bad.any():
        j = int(np.argmax(bad))
        raise ConfigurationError(
            f"{name}[{j}] (joint {j + 1}) must be finite and within +-{MAX_JOINT_VALUE:g}, got "
            f"{arr[j]!r}"
        )
    return arr


def _numeric():
    """:mod:`labkit.kinematics.numeric`, imported on first use (it imports this module)."""
    global _NUMERIC
    if _NUMERIC is None:
        from labkit.kinematics import numeric

        _NUMERIC = numeric
    return _NUMERIC


_NUMERIC = None


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a)
    a.setflags(write=False)
    return a


class SerialArm:
    """A serial arm given by its DH table; build it with :meth:`from_dh` or :meth:`from_file`.

    Attributes
    ----------
    name : str
    n : int
        Number of joints.
    convention : {"modified", "standard"}
    rows : tuple of DHRow
    base, tool : ndarray, shape (4, 4), read-only
        World to frame 0, and flange to tool.
    q_min, q_max : ndarray, shape (n,), read-only
        Joint limits (rad for revolute, m for prismatic joints).
    joint_types : tuple of str
        ``"R"`` or ``"P"`` per joint.
    """

    def __setattr__(self, key, value):
        raise ConfigurationError(
            f"a SerialArm is immutable; build a new one instead of setting {key!r}"
        )

    def _init(self, rows, convention, base, tool, q_min, q_max, name) -> None:
        """Validate and store the table (shared by :meth:`from_dh` and :class:`Arm`)."""
        if not isinstance(name, str) or not name.strip():
            raise ConfigurationError(f"name must be a non-empty string, got {name!r}")
        if convention not in CONVENTIONS:
            raise ConfigurationError(
                f"convention must be 'modified' (Craig) or 'standard', got {convention!r}"
            )
        if isinstance(rows, (str, bytes, Mapping)) or not isinstance(rows, Sequence):
            raise ConfigurationError(
                "rows must be a list of mappings (one per joint) with keys "
                f"{', '.join(ROW_KEYS)}, got {type(rows).__name__}"
            )
        if len(rows) == 0:
            raise ConfigurationError("rows is empty: an arm needs at least one joint")
        parsed = tuple(_row_from(i, r) for i, r in enumerate(rows))
        n = len(parsed)
        types = tuple(r.joint for r in parsed)
        lo_def = np.array(
            [DEFAULT_REVOLUTE_LIMITS[0] if t == "R" else DEFAULT_PRISMATIC_LIMITS[0] for t in types]
        )
        hi_def = np.array(
            [DEFAULT_REVOLUTE_LIMITS[1] if t == "R" else DEFAULT_PRISMATIC_LIMITS[1] for t in types]
        )
        lo = _limits(q_min, "q_min", n, lo_def)
        hi = _limits(q_max, "q_max", n, hi_def)
        if np.any(lo > hi):
            j = int(np.argmax(lo > hi))
            raise ConfigurationError(
                f"joint {j + 1}: q_min {lo[j]!r} must not exceed q_max {hi[j]!r}"
            )
        st = object.__setattr__
        st(self, "name", name)
        st(self, "convention", convention)
        st(self, "rows", parsed)
        st(self, "joint_types", types)
        st(self, "base", _frozen(_rigid(base, "base")))
        st(self, "tool", _frozen(_rigid(tool, "tool")))
        st(self, "q_min", _frozen(lo))
        st(self, "q_max", _frozen(hi))

    # -- construction ---------------------------------------------------------------------------
    @classmethod
    def from_dh(
        cls,
        rows,
        *,
        convention: str = "modified",
        base=None,
        tool=None,
        q_min=None,
        q_max=None,
        name: str = "arm",
    ) -> "SerialArm":
        """An arm from its DH table.

        Parameters
        ----------
        rows : sequence of mapping or DHRow
            One row per joint with keys ``a``, ``alpha``, ``d`` (required), ``offset``
            (default 0), ``joint`` (``"R"``, default, or ``"P"``) and ``theta`` (prismatic rows
            only, default 0). Lengths in metres, angles in radians.
        convention : {"modified", "standard"}
        base, tool : array_like, shape (4, 4), optional
            World to frame 0, flange to tool (identity when omitted).
        q_min, q_max : array_like, shape (n,), optional
            Joint limits (defaults: module docstring).
        name : str

        Raises
        ------
        labkit.errors.ConfigurationError
            Naming the row and the field for a bad table, or the bad argument.

        Examples
        --------
        >>> from labkit.kinematics import SerialArm
        >>> SerialArm.from_dh([dict(a=0.0, alpha=0.0, d=0.1, joint="X")])
        Traceback (most recent call last):
        ...
        labkit.errors.ConfigurationError: DH row 1: joint must be 'R' (revolute) or 'P' ...
        """
        self = object.__new__(cls)
        self._init(rows, convention, base, tool, q_min, q_max, name)
        return self

    @classmethod
    def from_dict(cls, data) -> "SerialArm":
        """The inverse of :meth:`to_dict`: a mapping with the keys of :meth:`from_dh`."""
        if not isinstance(data, Mapping):
            raise ConfigurationError(
                f"an arm description must be a mapping with keys {', '.join(ARM_KEYS)}, got "
                f"{type(data).__name__}"
            )
        unknown = [k for k in data if k not in ARM_KEYS]
        if unknown:
            raise ConfigurationError(
                f"unknown arm key {unknown[0]!r}; the keys are {', '.join(ARM_KEYS)}"
            )
        if "rows" not in data:
            raise ConfigurationError("the arm description has no 'rows' (the DH table)")
        kw = {k: data[k] for k in ARM_KEYS if k in data and k != "rows"}
        return cls.from_dh(data["rows"], **kw)

    @classmethod
    def from_file(cls, path) -> "SerialArm":
        """An arm from a YAML (``.yaml``/``.yml``, needs PyYAML) or JSON file holding the fields
        of :meth:`to_dict`.

        Raises
        ------
        labkit.errors.ConfigurationError
            If the file is missing, unreadable, not YAML/JSON, or its table is bad.
        """
        path = os.fspath(path)
        try:
            with open(path, encoding="utf-8") as fh:
                text = fh.read()
        except OSError as exc:
            raise ConfigurationError(f"cannot read arm file {path!r}: {exc.strerror}") from None
        if path.lower().endswith((".yaml", ".yml")):
            try:
                import yaml
            except ImportError:
                raise ConfigurationError(
                    f"{path!r} is YAML but PyYAML is not installed: pip install pyyaml, or save "
                    "the arm as JSON"
                ) from None
            try:
                data = yaml.safe_load(text)
            except yaml.YAMLError as exc:
                raise ConfigurationError(f"{path!r} is not valid YAML: {exc}") from None
        else:
            try:
                data = json.loads(text)
            except json.JSONDecodeError as exc:
                raise ConfigurationError(f"{path!r} is not valid JSON: {exc}") from None
        try:
            return cls.from_dict(data)
        except ConfigurationError as exc:
            raise ConfigurationError(f"{path}: {exc}") from None

    def to_dict(self) -> dict:
        """The fields of :meth:`from_dh` as plain lists and numbers (JSON-able); round-trips:
        ``SerialArm.from_dict(arm.to_dict())`` is the same arm."""
        return {
            "name": self.name,
            "convention": self.convention,
            "rows": [r.as_dict() for r in self.rows],
            "base": self.base.tolist(),
            "tool": self.tool.tolist(),
            "q_min": self.q_min.tolist(),
            "q_max": self.q_max.tolist(),
        }

    def __repr__(self) -> str:
        return (
            f"SerialArm(name={self.name!r}, n={self.n}, convention={self.convention!r}, "
            f"joints={''.join(self.joint_types)!r})"
        )

    # -- the table as arrays ---------------------------------------------------------------------
    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.rows)

    @cached_property
    def _kin(self) -> tuple:
        """The table as the kernels take it (see :mod:`labkit.kinematics._kernels`)."""
        r = self.rows
        a = np.array([x.a for x in r])
        al = np.array([x.alpha for x in r])
        prism = np.array([x.joint == "P" for x in r])
        dc = np.array([x.d + (x.offset if x.joint == "P" else 0.0) for x in r])
        thc = np.array([x.theta if x.joint == "P" else x.offset for x in r])
        jt = prism.astype(np.int8)
        return (
            a,
            np.cos(al),
            np.sin(al),
            dc,
            thc,
            jt,
            self.convention == "standard",
            np.ascontiguousarray(self.base),
            np.ascontiguousarray(self.tool),
        )

    @cached_property
    def max_reach(self) -> float:
        """An upper bound (m) on the distance from frame 0's origin to the flange: the sum of
        each link's :math:`\\sqrt{a^2 + d^2}` (largest ``d`` over a prismatic joint's range)."""
        total = 0.0
        for r, lo, hi in zip(self.rows, self.q_min, self.q_max):
            if r.joint == "P":
                d = max(abs(r.d + r.offset + lo), abs(r.d + r.offset + hi))
            else:
                d = abs(r.d)
            total += math.hypot(r.a, d)
        return total

    @cached_property
    def _ik_mid(self) -> np.ndarray:
        """The limits' centre as one row (1, n): numeric IK's reference without ``q0``."""
        return _frozen(((self.q_min + self.q_max) / 2).reshape(1, self.n))

    def _q(self, q, name: str = "q") -> np.ndarray:
        return as_float_array(q, name, (self.n,))

    # -- forward kinematics ----------------------------------------------------------------------
    def _fk(self, q, use_tool: bool) -> Poses:
        q = self._q(q)
        flat = np.ascontiguousarray(q.reshape(-1, self.n))
        out = np.empty((flat.shape[0], 4, 4))
        _kernels.fk_batch(flat, self._kin, use_tool, out)
        return out.reshape(q.shape[:-1] + (4, 4))

    def fk(self, q) -> Poses:
        r"""Flange pose :math:`T_{Wn} = T_{W0}\,{}^0T_1 \cdots {}^{n-1}T_n` (eq. 5's product),
        base included; ``(..., n) -> (..., 4, 4)``.

        Raises
        ------
        labkit.errors.ShapeError
            If the last axis of ``q`` is not ``n``.
        """
        return self._fk(q, False)

    def fk_tool(self, q) -> Poses:
        r"""Tool pose :math:`T_{Wn}\,T_{n,\mathrm{tool}}` (eq. 7's product); shape (..., 4, 4)."""
        return self._fk(q, True)

    def fk_all(self, q) -> np.ndarray:
        """Every DH frame in the world, ``(..., n) -> (..., n + 1, 4, 4)``: index 0 is frame 0
        (``base``), index ``n`` the flange (``fk(q)``); see the module docstring for where each
        frame sits in either convention."""
        q = self._q(q)
        flat = np.ascontiguousarray(q.reshape(-1, self.n))
        out = np.empty((flat.shape[0], self.n + 1, 4, 4))
        _kernels.fk_all_batch(flat, self._kin, False, out)
        return out.reshape(q.shape[:-1] + (self.n + 1, 4, 4))

    def fk_reference(self, q, tool: bool = False) -> Poses:
        """FK as the plain numpy product of the link matrices (slow and obvious); the reference
        the compiled kernels are tested against."""
        q = self._q(q)
        tool = as_flag(tool, "tool")
        link = link_transform_standard if self.convention == "standard" else link_transform_modified
        T = np.broadcast_to(self.base, q.shape[:-1] + (4, 4))
        for j, r in enumerate(self.rows):
            if r.joint == "R":
                A = link(r.a, r.alpha, r.d, q[..., j] + r.offset)
            else:
                A = link(r.a, r.alpha, r.d + r.offset + q[..., j], r.theta)
            T = T @ A
        return T @ self.tool if tool else T

    # -- differential kinematics -----------------------------------------------------------------
    def jacobian(self, q, *, tool: bool = False, frame: str = "base") -> np.ndarray:
        r"""Geometric Jacobian, shape (..., 6, n): rows :math:`(v; \omega)` of the flange origin
        (the tool point with ``tool=True``), in the world (``frame="base"``) or the flange/tool
        frame (``frame="end"``).

        Column :math:`j` is :math:`[z_j \times (p - o_j);\ z_j]` for a revolute joint and
        :math:`[z_j;\ 0]` for a prismatic one, :math:`z_j, o_j` the joint's axis and a point on
        it (module docstring).

        References
        ----------
        B. Siciliano et al., *Robotics: Modelling, Planning and Control*, eq. (3.30).
        """
        q = self._q(q)
        tool = as_flag(tool, "tool")
        if frame not in ("base", "end"):
            raise ConfigurationError(f"frame must be 'base' or 'end', got {frame!r}")
        flat = np.ascontiguousarray(q.reshape(-1, self.n))
        out = np.empty((flat.shape[0], 6, self.n))
        _kernels.jacobian_batch(flat, self._kin, tool, frame == "end", out)
        return out.reshape(q.shape[:-1] + (6, self.n))

    def manipulability(self, q, *, tool: bool = False, axes: str = "all") -> np.ndarray:
        r"""Yoshikawa's manipulability :math:`\sqrt{\det(J J^T)}`, shape (...).

        ``axes="all"`` uses the full 6 x n Jacobian (0 for an arm of fewer than 6 joints);
        ``"trans"`` or ``"rot"`` only its linear or angular rows, as the Robotics Toolbox's
        ``manipulability(axes=...)``. Zero (to rounding) at a singular configuration.

        References
        ----------
        T. Yoshikawa, "Manipulability of robotic mechanisms", IJRR 4(2), 1985.
        """
        rows = {"all": slice(0, 6), "trans": slice(0, 3), "rot": slice(3, 6)}
        if axes not in rows:
            raise ConfigurationError(f"axes must be 'all', 'trans' or 'rot', got {axes!r}")
        J = self.jacobian(q, tool=tool)[..., rows[axes], :]
        det = np.linalg.det(J @ np.swapaxes(J, -1, -2))
        return np.sqrt(np.maximum(det, 0.0))

    # -- inverse kinematics ----------------------------------------------------------------------
    def ik_numeric(self, T, q0=None, *, tool: bool = False, seed: int = 0, **kwargs):
        """Numeric IK (Levenberg-Marquardt with restarts; for a redundant arm the solution
        nearest ``q0`` or the limits' centre); see :func:`labkit.kinematics.numeric.ik_numeric`.
        """
        return _numeric().ik_numeric(self, T, q0, tool=tool, seed=seed, **kwargs)

    @cached_property
    def closed_form(self):
        """The closed-form solver of the paper's family for this table, or None (see
        :mod:`labkit.kinematics.family`)."""
        from labkit.kinematics.family import detect

        return detect(self)

    def _solver(self):
        s = self.closed_form
        if s is None:
            from labkit.kinematics.family import why_not

            raise NoClosedFormError(
                f"arm {self.name!r} has no closed-form IK in the kit ({why_not(self)}); use "
                "arm.ik_numeric(T) instead"
            )
        return s

    def ik(self, T):
        """All 8 closed-form branches of flange pose(s) ``T`` (..., 4, 4) for an arm of the
        paper's family (eqs. 8-26); :class:`labkit.kinematics.IKSolution`.

        Raises
        ------
        labkit.errors.NoClosedFormError
            If the table does not have the paper's structure: use :meth:`ik_numeric`.
        """
        return self._solver().ik(T, tool=False)

    def ik_tool(self, T):
        """As :meth:`ik` for tool pose(s)."""
        return self._solver().ik(T, tool=True)

    def ik_nearest(self, T, q_ref, *, tool: bool = False) -> Joints:
        """The valid, within-limits closed-form branch nearest ``q_ref``; shape (..., n).

        Raises
        ------
        labkit.errors.NoClosedFormError, labkit.errors.UnreachableError
        """
        return self._solver().ik_nearest(T, q_ref, tool=as_flag(tool, "tool"))

    # -- limits ----------------------------------------------------------------------------------
    def within_limits(self, q, tol: float = LIMIT_TOL) -> np.ndarray:
        """True where every joint of ``q`` (..., n) lies within ``[q_min, q_max]``; shape (...)."""
        q = self._q(q)
        tol = as_scalar(tol, "tol")
        return np.all((q >= self.q_min - tol) & (q <= self.q_max + tol), axis=-1)

    def random_joints(self, n=None, *, seed=0, margin: float = 0.0) -> Joints:
        """Joint vectors uniform within the limits (shrunk by ``margin``), seeded: shape
        ``(n_joints,)`` for ``n=None``, else ``(n, n_joints)``.

        ``seed`` is a non-negative int or a :class:`numpy.random.Generator`.
        """
        count = 1 if n is None else as_count(n, "n")
        rng = (
            seed if isinstance(seed, np.random.Generator) else np.random.default_rng(as_seed(seed))
        )
        margin = as_scalar(margin, "margin", minimum=0.0)
        half = (self.q_max - self.q_min) / 2.0
        if np.any(margin > half):
            j = int(np.argmax(margin > half))
            raise JointLimitError(
                f"margin {float(margin):.4g} is more than half of joint {j + 1}'s range "
                f"[{self.q_min[j]:.4g}, {self.q_max[j]:.4g}]; use a margin of at most "
                f"{float(np.min(half)):.4g}"
            )
        q = rng.uniform(self.q_min + margin, self.q_max - margin, size=(count, self.n))
        return q[0] if n is None else q
