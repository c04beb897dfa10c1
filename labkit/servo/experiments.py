"""Random-start experiments: run a law from N seeded starts and summarise the outcomes.

>>> from labkit.servo.experiments import run_experiment
>>> stats = run_experiment("ibvs", starts=5, seed=0)
>>> stats["law"], stats["converged_fraction"]
('ibvs', 1.0)
"""

from __future__ import annotations

from collections import Counter

import numpy as np

from labkit.errors import ConfigurationError
from labkit.servo.sim import LAWS, Errors, Scenario, make_law, random_starts, simulate

__all__ = ["run_experiment", "summarise", "scenario_for"]


def scenario_for(configuration: str) -> Scenario:
    """The kit's default scenario for ``'eye_in_hand'`` or ``'eye_to_hand'``."""
    if configuration == "eye_in_hand":
        return Scenario.eye_in_hand()
    if configuration == "eye_to_hand":
        return Scenario.eye_to_hand()
    raise ConfigurationError(
        f"configuration must be 'eye_in_hand' or 'eye_to_hand', got {configuration!r}"
    )


def summarise(law: str, result, errors: Errors, configuration: str) -> dict:
    """Statistics of a batch :class:`~labkit.servo.sim.ServoResult` as a JSON-friendly dict.

    ``final_error_px_max`` is the largest final image error over the runs that converged
    (over all runs if none did); ``final_error_px_max_all`` over all runs; ``reasons``
    counts every stop reason, so failures are reported, not hidden.
    """
    conv = result.converged
    fin = result.final("error_px")
    it = result.iterations[conv]
    return {
        "law": law,
        "configuration": configuration,
        "starts": int(len(conv)),
        "converged_fraction": float(conv.mean()),
        "median_iterations": float(np.median(it)) if it.size else None,
        "max_iterations": int(it.max()) if it.size else None,
        "final_error_px_max": float(fin[conv].max() if conv.any() else fin.max()),
        "final_error_px_max_all": float(fin.max()),
        "final_error_mm_max": float(1e3 * result.final("error_m")[conv].max())
        if conv.any()
        else None,
        "final_error_deg_max": float(result.final("error_deg")[conv].max()) if conv.any() else None,
        "initial_error_px_median": float(np.median(result.error_px[0])),
        "reasons": dict(sorted(Counter(result.reason.tolist()).items())),
        "errors": {
            k: getattr(errors, k)
            for k in (
                "focal",
                "principal_point",
                "depth",
                "pixel_noise",
                "extrinsic_m",
                "extrinsic_deg",
                "drop_rate",
                "seed",
            )
        },
    }


def run_experiment(
    law: str,
    starts: int = 100,
    seed: int = 0,
    errors: Errors | None = None,
    configuration: str = "eye_in_hand",
    depth: str = "true",
    gain=None,
    return_result: bool = False,
):
    """Run ``law`` (one of :data:`~labkit.servo.sim.LAWS`) from ``starts`` seeded random starts.

    Returns :func:`summarise`'s dict, and the :class:`~labkit.servo.sim.ServoResult` too with
    ``return_result=True``. The same seed gives the same numbers, bit for bit.
    """
    if law not in LAWS:
        raise ConfigurationError(f"law must be one of {LAWS}, got {law!r}")
    if int(starts) < 1:
        raise ConfigurationError(f"need at least one start, got {starts}")
    errors = Errors(seed=seed) if errors is None else errors
    sc = scenario_for(configuration)
    q0 = random_starts(sc, int(starts), seed=seed)
    res = simulate(sc, make_law(law, sc, errors, gain=gain, depth=depth), q0, errors)
    stats = summarise(law, res, errors, configuration)
    return (stats, res) if return_result else stats
