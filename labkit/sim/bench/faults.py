"""The conditions a class can vary on the bench, and their registry (no PyBullet).

:class:`Faults` is one frozen set of conditions (all zero: the nominal bench) that
:class:`labkit.sim.bench.BenchRig` applies to its world and its controller. Its world's share
for one trial (colours, image noise, lost frames, with the seeds of their draws) is one frozen
:class:`WorldFaults` (:meth:`Faults.for_world`), handed to
:meth:`labkit.sim.bench.world.BenchWorld.reset`; its controller's share (a calibration error, a
focal length error) is applied where the rig sets up its vision system. :data:`FAULTS`
describes each field once, for the command line (``labkit experiment --pixel-noise 5``),
the sweep (``labkit sweep --fault pixel-noise``) and the plots and reports.

>>> [s.flag for s in FAULTS][:2]
['--pixel-noise', '--calib-mm']
>>> spec = FAULT_BY_FLAG["--clutter"]
>>> spec.name, spec.kind, Faults(**{spec.name: spec.kind("2")}).n_distractors
('n_distractors', <class 'int'>, 2)
"""

from __future__ import annotations

from dataclasses import dataclass

from labkit.errors import ConfigurationError

__all__ = ["Faults", "WorldFaults", "FaultSpec", "FAULTS", "FAULT_BY_FLAG", "N_DISTRACTORS"]

#: Distractors (non-target produce) per scene on the nominal bench.
N_DISTRACTORS = 1


def _check_world_side(pixel_noise: float, colour_shift_deg: float, dropped_frames: float) -> None:
    if pixel_noise < 0:
        raise ConfigurationError(f"fault pixel_noise must be >= 0, got {pixel_noise}")
    if not 0.0 <= dropped_frames < 1.0:
        raise ConfigurationError(f"dropped_frames is a probability in [0, 1), got {dropped_frames}")
    if not -180.0 <= colour_shift_deg <= 180.0:
        raise ConfigurationError(f"colour_shift_deg must be within +-180, got {colour_shift_deg}")


@dataclass(frozen=True)
class WorldFaults:
    """The conditions one trial's world is built with: the world's share of :class:`Faults`.

    Passed whole to :meth:`labkit.sim.bench.world.BenchWorld.reset` (all zero: the nominal
    bench); the world draws its noise and its lost frames from its own seeded generators.

    Attributes
    ----------
    colour_shift_deg : float
        Hue shift (degrees) of every produce colour.
    pixel_noise : float
        Standard deviation (grey levels) of Gaussian noise added to every camera image, drawn
        from ``numpy.random.default_rng(noise_seed)``.
    dropped_frames : float
        Probability that a camera frame does not arrive, drawn from
        ``numpy.random.default_rng(drop_seed)``.
    noise_seed, drop_seed : tuple of int
        Seeds of those draws (:meth:`Faults.for_world`: the trial's seed and a stream number).

    >>> w = Faults(pixel_noise=5.0).for_world(seed=11)
    >>> w.pixel_noise, w.noise_seed, w.drop_seed
    (5.0, (11, 2), (11, 3))
    """

    colour_shift_deg: float = 0.0
    pixel_noise: float = 0.0
    dropped_frames: float = 0.0
    noise_seed: tuple[int, ...] = (0, 2)
    drop_seed: tuple[int, ...] = (0, 3)

    def __post_init__(self):
        _check_world_side(self.pixel_noise, self.colour_shift_deg, self.dropped_frames)
        for k in ("noise_seed", "drop_seed"):
            object.__setattr__(self, k, tuple(int(v) for v in getattr(self, k)))


@dataclass(frozen=True)
class Faults:
    """Conditions a class can vary. All zero is the nominal bench.

    Attributes
    ----------
    pixel_noise : float
        Standard deviation (grey levels) of Gaussian noise added to every camera image.
    calib_mm, calib_deg : float
        Size of an error added to the calibrated camera pose ``T_BC`` (a translation of this many mm
        and a tilt of this many degrees about a seeded random axis in the image plane, through the
        camera's centre), as if the camera had been bumped after calibration. At the bench's
        0.93 m, 1 degree of tilt moves the estimated table position by about 16 mm.
    focal_error : float
        Relative error of the focal length the controller believes (0.02 = 2 % too long).
    n_distractors : int or None
        Clutter: distractors per scene (default :data:`N_DISTRACTORS`).
    colour_shift_deg : float
        Hue shift (degrees) of every produce colour: produce that is not the colour the thresholds
        were set for (a riper or paler crop, other lighting).
    dropped_frames : float
        Probability that a camera frame does not arrive (seeded per trial).
    """

    pixel_noise: float = 0.0
    calib_mm: float = 0.0
    calib_deg: float = 0.0
    focal_error: float = 0.0
    n_distractors: int | None = None
    colour_shift_deg: float = 0.0
    dropped_frames: float = 0.0

    def __post_init__(self):
        for k in ("calib_mm", "calib_deg"):
            if getattr(self, k) < 0:
                raise ConfigurationError(f"fault {k} must be >= 0, got {getattr(self, k)}")
        if not -0.5 < self.focal_error < 0.5:
            raise ConfigurationError(f"focal_error must be within +-0.5, got {self.focal_error}")
        if self.n_distractors is not None and not 0 <= self.n_distractors <= 4:
            raise ConfigurationError(f"n_distractors must be 0..4, got {self.n_distractors}")
        _check_world_side(self.pixel_noise, self.colour_shift_deg, self.dropped_frames)

    def for_world(self, seed: int) -> WorldFaults:
        """The world's share for the trial of scene ``seed``: its draws are seeded by it
        (stream 2 the image noise, stream 3 the lost frames)."""
        return WorldFaults(
            colour_shift_deg=self.colour_shift_deg,
            pixel_noise=self.pixel_noise,
            dropped_frames=self.dropped_frames,
            noise_seed=(int(seed), 2),
            drop_seed=(int(seed), 3),
        )


@dataclass(frozen=True)
class FaultSpec:
    """One field of :class:`Faults`, as the command line, the sweep and the reports name it.

    Attributes
    ----------
    name : str
        The :class:`Faults` field.
    flag : str
        Its command-line option (``--pixel-noise``); without the dashes, the sweep's fault name.
    unit : str
        Unit of its level ("grey levels", "mm", "deg", "fraction", "count", "probability").
    label : str
        Axis label for plots and reports.
    levels : tuple
        Default levels of a sweep, nominal first.
    kind : type
        ``float`` or ``int``: the type of a level.
    help : str
        The option's help text.
    """

    name: str
    flag: str
    unit: str
    label: str
    levels: tuple
    kind: type
    help: str


#: Every fault of :class:`Faults`, in the order of its fields.
FAULTS = (
    FaultSpec(
        "pixel_noise",
        "--pixel-noise",
        "grey levels",
        "image noise (grey levels, std)",
        (0.0, 5.0, 10.0, 20.0, 40.0),
        float,
        "std of image noise, grey levels",
    ),
    FaultSpec(
        "calib_mm",
        "--calib-mm",
        "mm",
        "camera pose error (mm)",
        (0.0, 5.0, 10.0, 20.0),
        float,
        "camera pose error after calibration, mm",
    ),
    FaultSpec(
        "calib_deg",
        "--calib-deg",
        "deg",
        "camera pose error (deg)",
        (0.0, 2.0, 4.0, 6.0, 8.0),
        float,
        "camera pose error after calibration, deg",
    ),
    FaultSpec(
        "focal_error",
        "--focal-error",
        "fraction",
        "focal length error (fraction)",
        (0.0, 0.02, 0.05, 0.1),
        float,
        "relative error of the believed focal length",
    ),
    FaultSpec(
        "n_distractors",
        "--clutter",
        "count",
        "distractors per scene",
        (0, 1, 2, 3, 4),
        int,
        f"distractors per scene (default {N_DISTRACTORS})",
    ),
    FaultSpec(
        "colour_shift_deg",
        "--colour-shift",
        "deg",
        "produce hue shift (deg)",
        (0.0, 5.0, 10.0, 20.0),
        float,
        "hue shift of every produce colour, deg",
    ),
    FaultSpec(
        "dropped_frames",
        "--dropped-frames",
        "probability",
        "probability a frame is dropped",
        (0.0, 0.1, 0.3, 0.5),
        float,
        "probability a camera frame is lost",
    ),
)
#: The same specs by their command-line option.
FAULT_BY_FLAG = {s.flag: s for s in FAULTS}
