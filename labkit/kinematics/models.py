r"""Real arms as :class:`~labkit.kinematics.SerialArm` tables, each with its source.

=============  ===========  ======  =====================================================
name           convention   joints  source
=============  ===========  ======  =====================================================
``seed``       modified     6R      the paper's eq. (3) with the kit's lengths (SEED_ARM)
``puma560``    modified     6R      Craig, *Introduction to Robotics*, 3rd ed., fig. 3.21
``ur5``        standard     6R      Universal Robots' published DH parameters (UR5)
``panda``      modified     7R      Franka Emika, *Robot and interface specifications*
``irb120``     standard     6R      ABB IRB 120 product specification (3HAC035960-001)
``irb140``     standard     6R      Robotics Toolbox for Python, ``models.DH.IRB140``
=============  ===========  ======  =====================================================

Each is held by ``tests/kinematics/test_models.py`` to an independent reference: the Robotics
Toolbox for Python's own models (Puma 560, UR5, Panda, IRB 140) and ABB's published
dimensions (IRB 120).

>>> from labkit.kinematics import models
>>> models.names()
('seed', 'puma560', 'ur5', 'panda', 'irb120', 'irb140')
>>> models.get("panda").n
7
>>> models.get("kuka")
Traceback (most recent call last):
...
labkit.errors.ConfigurationError: unknown arm 'kuka'; the kit knows seed, puma560, ur5, ...
"""

from __future__ import annotations

import math

import numpy as np

from labkit.errors import ConfigurationError
from labkit.kinematics.dh import rot_x, rot_z, trans
from labkit.kinematics.serial import SerialArm

__all__ = [
    "names",
    "get",
    "from_spec",
    "ARM_FILE_SUFFIXES",
    "puma560",
    "ur5",
    "panda",
    "irb120",
    "irb140",
]

_H = math.pi / 2


def _r(a, alpha, d, offset=0.0):
    return {"a": a, "alpha": alpha, "d": d, "offset": offset, "joint": "R"}


def puma560() -> SerialArm:
    r"""The Unimation Puma 560 in Craig's modified DH table.

    ====  ==================  ===============  ==========
    i     :math:`\alpha_{i-1}`  :math:`a_{i-1}` (m)  :math:`d_i` (m)
    ====  ==================  ===============  ==========
    1     0                   0                0
    2     -90 deg             0                0
    3     0                   0.4318           0.15005
    4     -90 deg             0.0203           0.4318
    5     90 deg              0                0
    6     -90 deg             0                0
    ====  ==================  ===============  ==========

    Craig's frame 0 is at the shoulder with z pointing down (his :math:`z_1` is the waist axis
    turned by :math:`\alpha_1 = -90` deg onto the shoulder): ``base`` =
    :math:`D_z(0.67183)\,R_x(\pi)` stands it on the floor 0.67183 m below the shoulder, as the
    Robotics Toolbox's (standard-DH) Puma 560 does, whose flange pose this equals with q1 of
    the opposite sign. The lateral offset :math:`d_3` takes it out of the paper's family (no
    closed form in the kit: use ``ik_numeric``). Limits (deg) are the Robotics Toolbox's:
    q1 +-160, q2 [-45, 225], q3 [-225, 45], q4 [-110, 170], q5 +-100, q6 +-266.

    References
    ----------
    J. J. Craig, *Introduction to Robotics: Mechanics and Control*, 3rd ed., 2005, fig. 3.21
    and eq. (3.14); B. Armstrong, O. Khatib, J. Burdick, "The explicit dynamic model and
    inertial parameters of the PUMA 560 arm", ICRA 1986.
    """
    rows = [
        _r(0.0, 0.0, 0.0),
        _r(0.0, -_H, 0.0),
        _r(0.4318, 0.0, 0.15005),
        _r(0.0203, -_H, 0.4318),
        _r(0.0, _H, 0.0),
        _r(0.0, -_H, 0.0),
    ]
    lim = np.radians([[-160, 160], [-45, 225], [-225, 45], [-110, 170], [-100, 100], [-266, 266]])
    base = trans(z=0.67183) @ rot_x(math.pi)
    return SerialArm.from_dh(
        rows, convention="modified", base=base, q_min=lim[:, 0], q_max=lim[:, 1], name="puma560"
    )


def ur5() -> SerialArm:
    """The Universal Robots UR5 in its published standard DH table (d1 = 0.089159 m,
    a2 = -0.425 m, a3 = -0.39225 m, d4 = 0.10915 m, d5 = 0.09465 m, d6 = 0.0823 m); every joint
    +-360 deg. Frame 0 is the base flange, frame 6 the tool flange. Not of the paper's family
    (no spherical wrist): use ``ik_numeric``.

    References
    ----------
    Universal Robots, "DH parameters for calculations of kinematics and dynamics",
    https://www.universal-robots.com/articles/ur/application-installation/dh-parameters-for-calculations-of-kinematics-and-dynamics/
    (the same numbers as the Robotics Toolbox's ``models.DH.UR5``, whose d1 is 0.089459 m).
    """
    rows = [
        _r(0.0, _H, 0.089159),
        _r(-0.425, 0.0, 0.0),
        _r(-0.39225, 0.0, 0.0),
        _r(0.0, _H, 0.10915),
        _r(0.0, -_H, 0.09465),
        _r(0.0, 0.0, 0.0823),
    ]
    lim = np.full(6, 2.0 * math.pi)
    return SerialArm.from_dh(rows, convention="standard", q_min=-lim, q_max=lim, name="ur5")


def panda() -> SerialArm:
    """The Franka Emika Panda (7R) in Franka's modified DH table, the flange's 0.107 m in row
    7's ``d`` (as the Robotics Toolbox does); ``tool`` is the Franka Hand's TCP (turned -45 deg
    about z, 0.1034 m out). Limits are Franka's (rad): q1, q3, q5, q7 +-2.8973, q2 +-1.7628,
    q4 [-3.0718, -0.0698], q6 [-0.0175, 3.7525]. Redundant: ``ik_numeric`` returns the solution
    nearest ``q0`` (or the limits' centre).

    References
    ----------
    Franka Emika, "Robot and interface specifications", Denavit-Hartenberg parameters,
    https://frankaemika.github.io/docs/control_parameters.html
    """
    rows = [
        _r(0.0, 0.0, 0.333),
        _r(0.0, -_H, 0.0),
        _r(0.0, _H, 0.316),
        _r(0.0825, _H, 0.0),
        _r(-0.0825, -_H, 0.384),
        _r(0.0, _H, 0.0),
        _r(0.088, _H, 0.107),
    ]
    q_max = np.array([2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973])
    q_min = np.array([-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973])
    tool = rot_z(-math.pi / 4) @ trans(z=0.1034)
    return SerialArm.from_dh(
        rows, convention="modified", tool=tool, q_min=q_min, q_max=q_max, name="panda"
    )


def irb120() -> SerialArm:
    """The ABB IRB 120 in standard DH, from ABB's published dimensions: base to shoulder
    0.290 m, upper arm 0.270 m, elbow offset 0.070 m, forearm 0.302 m, wrist to flange
    0.072 m; q2's offset -90 deg puts the upper arm vertical at zero, where ABB's drawing has
    the flange at (0.374, 0, 0.630) m, facing +x, and the wrist reaches 0.580 m from the
    shoulder. Limits (deg) are ABB's: +-165, +-110, [-110, 70], +-160, +-120, +-400. Of the
    paper's family (closed form, all 8 branches).

    References
    ----------
    ABB Robotics, *Product specification IRB 120*, 3HAC035960-001, sections 1.1 (dimensions,
    working range) and 1.3 (axis ranges).
    """
    rows = [
        _r(0.0, -_H, 0.290),
        _r(0.270, 0.0, 0.0, -_H),
        _r(0.070, -_H, 0.0),
        _r(0.0, _H, 0.302),
        _r(0.0, -_H, 0.0),
        _r(0.0, 0.0, 0.072),
    ]
    lim = np.radians([[-165, 165], [-110, 110], [-110, 70], [-160, 160], [-120, 120], [-400, 400]])
    return SerialArm.from_dh(
        rows, convention="standard", q_min=lim[:, 0], q_max=lim[:, 1], name="irb120"
    )


def irb140() -> SerialArm:
    """The ABB IRB 140 as the Robotics Toolbox for Python models it (standard DH: d1 = 0.352,
    a1 = 0.070, a2 = 0.360, d4 = 0.380, d6 = 0.065 m; no offsets; its limits). Of the paper's
    family (closed form, all 8 branches).

    References
    ----------
    P. Corke, J. Haviland, Robotics Toolbox for Python 1.5, ``roboticstoolbox.models.DH.IRB140``;
    ABB Robotics, *Product specification IRB 140*, 3HAC041346-001.
    """
    rows = [
        _r(0.070, -_H, 0.352),
        _r(0.360, 0.0, 0.0),
        _r(0.0, -_H, 0.0),
        _r(0.0, _H, 0.380),
        _r(0.0, -_H, 0.0),
        _r(0.0, 0.0, 0.065),
    ]
    lim = np.radians([[-180, 180], [-100, 100], [-220, 60], [-200, 200], [-120, 120], [-400, 400]])
    return SerialArm.from_dh(
        rows, convention="standard", q_min=lim[:, 0], q_max=lim[:, 1], name="irb140"
    )


def _seed() -> SerialArm:
    from labkit.kinematics.seed_arm import SEED_ARM

    return SEED_ARM


_REGISTRY = {
    "seed": _seed,
    "puma560": puma560,
    "ur5": ur5,
    "panda": panda,
    "irb120": irb120,
    "irb140": irb140,
}
_CACHE: dict[str, SerialArm] = {}


def names() -> tuple[str, ...]:
    """The names :func:`get` knows."""
    return tuple(_REGISTRY)


def get(name: str) -> SerialArm:
    """The arm called ``name`` (one of :func:`names`; case-insensitive), built once.

    Raises
    ------
    labkit.errors.ConfigurationError
        For an unknown name, listing the known ones.
    """
    key = name.lower().replace("-", "").replace("_", "") if isinstance(name, str) else None
    if key == "seedarm":
        key = "seed"
    if key not in _REGISTRY:
        raise ConfigurationError(
            f"unknown arm {name!r}; the kit knows {', '.join(_REGISTRY)} (or build your own with "
            "SerialArm.from_dh / SerialArm.from_file)"
        )
    if key not in _CACHE:
        _CACHE[key] = _REGISTRY[key]()
    return _CACHE[key]


#: File endings :func:`from_spec` reads as an arm description.
ARM_FILE_SUFFIXES = (".yaml", ".yml", ".json")


def from_spec(spec: str, option: str = "--arm") -> SerialArm:
    """The arm a command line's ``--arm NAME|FILE`` names (``labkit view``, ``labkit urdf``): a
    model of :func:`names` or a YAML or JSON file for :meth:`SerialArm.from_file`.

    Parameters
    ----------
    spec : str
        A model name or the path of a ``.yaml``/``.yml``/``.json`` file.
    option : str
        The option named in the error messages.

    Raises
    ------
    labkit.errors.ConfigurationError
        One line: an unknown name (listing the known ones), a missing file, or the file's own
        problem (a bad row, a bad field).

    Examples
    --------
    >>> from_spec("puma560").name
    'puma560'
    >>> from_spec("puma")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    labkit.errors.ConfigurationError: unknown arm 'puma': not a model (seed, puma560, ...) and
    no such file; ...
    """
    from pathlib import Path

    from labkit import _cli

    known = names()
    if spec in known:
        return get(spec)
    path = Path(spec).expanduser()
    if path.suffix.lower() in ARM_FILE_SUFFIXES or path.exists():
        why = _cli.input_file_problem(spec, "a YAML or JSON file with SerialArm.from_dh's fields")
        if why:
            raise ConfigurationError(f"argument {option}: {why}")
        if path.suffix.lower() not in ARM_FILE_SUFFIXES:
            raise ConfigurationError(
                f"argument {option}: {spec} is not a .yaml, .yml or .json file; known models: "
                f"{', '.join(known)}"
            )
        try:
            return SerialArm.from_file(path)
        except ConfigurationError as exc:
            raise ConfigurationError(f"argument {option}: {exc}") from None  # names the file
    raise ConfigurationError(
        f"unknown arm {spec!r}: not a model ({', '.join(known)}) and no such file; pass a model "
        "name or a .yaml/.json file with SerialArm.from_dh's fields"
    )
