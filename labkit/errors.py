"""The kit's typed errors, all in one place.

Every error the kit raises on bad input is a subclass of :class:`LabkitError`, which is a
:class:`ValueError`, so ``except ValueError`` in a student's notebook catches them all. Each
message says what was wrong and what to do about it.

Examples
--------
>>> from labkit import errors
>>> issubclass(errors.UnreachableError, ValueError)
True
>>> try:
...     raise errors.ShapeError("expected q of shape (..., 6), got (5,)")
... except ValueError as exc:
...     print(exc)
expected q of shape (..., 6), got (5,)
"""

from __future__ import annotations

__all__ = [
    "LabkitError",
    "ShapeError",
    "NonFiniteError",
    "NotARotationError",
    "UnreachableError",
    "JointLimitError",
    "TrajectoryError",
    "TrajectoryTooFastError",
    "NoPathError",
    "InvalidImageError",
    "CalibrationError",
    "ConfigurationError",
    "ProjectionError",
    "ExerciseFormatError",
    "OutOfRangeError",
    "DegenerateInputError",
    "NoClosedFormError",
    "MessageSchemaError",
    "BusError",
]


class LabkitError(ValueError):
    """Base class of every error the kit raises on bad input."""


class ShapeError(LabkitError):
    """An array has the wrong shape or dtype."""


class NonFiniteError(LabkitError):
    """An input contains NaN or infinity."""


class NotARotationError(LabkitError):
    """A matrix that should be a rotation (or a homogeneous pose) is not one."""


class UnreachableError(LabkitError):
    """A pose that the arm cannot reach, or cannot reach within its joint limits."""


class JointLimitError(LabkitError):
    """Joint values or limits that are out of range or inconsistent."""


class TrajectoryError(LabkitError):
    """A trajectory that cannot be planned (bad limits, a Cartesian path through a singularity)."""


class TrajectoryTooFastError(TrajectoryError):
    """A trajectory that would exceed a joint's speed or acceleration limit.

    Parameters
    ----------
    message : str
    slowdown : float
        The factor (> 1) by which the move's duration must be stretched to be feasible; a caller
        that can slow down (the rig's controller) retries with it instead of reading the message.

    Examples
    --------
    >>> e = TrajectoryTooFastError("joint 2 is 1.5 times over its speed limit", slowdown=1.5)
    >>> e.slowdown, isinstance(e, TrajectoryError)
    (1.5, True)
    """

    def __init__(self, message: str, slowdown: float):
        super().__init__(message)
        self.slowdown = float(slowdown)

    def __reduce__(self):  # picklable across worker processes
        return (type(self), (str(self), self.slowdown))


class NoPathError(TrajectoryError):
    """A mobile base's goal that no collision-free path on the costmap reaches."""


class InvalidImageError(LabkitError):
    """An image that is None, empty, of the wrong dtype or shape, or contains NaN."""


class CalibrationError(LabkitError):
    """Calibration input that cannot give a result (too few views, degenerate poses)."""


class ConfigurationError(LabkitError):
    """An option or parameter outside its allowed range."""


class ProjectionError(LabkitError):
    """A point that a camera cannot see (behind it), or a ray that misses a plane."""


class ExerciseFormatError(LabkitError):
    """A notebook whose solution markers cannot make an exercise (unbalanced, in markdown)."""


class OutOfRangeError(LabkitError):
    """A number far outside the kit's units (metres, pixels, radians): beyond
    :data:`labkit._validate.MAX_ABS` in magnitude, where float64 arithmetic overflows."""


class DegenerateInputError(LabkitError):
    """Geometry with no unique answer: collinear or coincident points, a zero-area target."""


class NoClosedFormError(ConfigurationError):
    """An arm whose DH table has no closed-form IK in the kit (not the paper's structure of a
    shoulder offset, two parallel elbow axes and a spherical wrist): use numeric IK
    (``arm.ik_numeric``) instead."""


class MessageSchemaError(LabkitError):
    """A bus message this labkit cannot read: another schema version, an unknown type, missing
    or extra fields (:mod:`labkit.bus.messages`). Run every process from the same labkit."""


class BusError(LabkitError):
    """A process on the message bus did not answer in time, or broke the protocol
    (:mod:`labkit.bus`)."""
