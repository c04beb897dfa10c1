"""Statistics of a pick experiment: success rates with honest intervals, and the summary.

The summary counts each trial of the run once. A trial whose code raised (a kit bug, recorded
with ``failure == "error"``) is not a pick: it is left out of the success rate's denominator
and counted on its own (``errors``), so ``trials + errors`` is the number of trials recorded.
"""

from __future__ import annotations

import math

import numpy as np

from labkit.errors import ConfigurationError
from labkit.experiment.store import is_error

__all__ = ["wilson_interval", "Z_95", "summarise", "PAPER"]

#: The paper's numbers (Tables 1 and 2), for comparison only: nothing is computed from them.
PAPER = {
    "table2": {"trials": 200, "completed": 189, "success_rate": 0.945},
    "table1": [
        {"training_min": 5, "move_to_target_s": 5.250, "target_to_station_s": 3.333},
        {"training_min": 13, "move_to_target_s": 5.412, "target_to_station_s": 3.273},
        {"training_min": 30, "move_to_target_s": 5.715, "target_to_station_s": 3.162},
        {"training_min": 54, "move_to_target_s": 5.615, "target_to_station_s": 3.214},
    ],
}

#: The 97.5 % quantile of the standard normal: a two-sided 95 % interval.
Z_95 = 1.959963984540054


def wilson_interval(k: int, n: int, z: float = Z_95) -> tuple[float, float]:
    r"""Wilson score interval for a success probability from ``k`` successes in ``n`` trials.

    .. math::

        \frac{\hat p + \frac{z^2}{2n}
              \pm z \sqrt{\frac{\hat p (1 - \hat p)}{n} + \frac{z^2}{4n^2}}}{1 + \frac{z^2}{n}},
        \qquad \hat p = k / n

    Unlike the normal ("Wald") interval it stays inside [0, 1] and does not collapse to a point
    at 0 or n successes, which is where a good robot lives.

    References
    ----------
    E. B. Wilson, "Probable inference, the law of succession, and statistical inference",
    J. Am. Stat. Assoc. 22 (1927) 209-212.

    Examples
    --------
    The paper's Table 2, 189 of 200:

    >>> lo, hi = wilson_interval(189, 200)
    >>> round(lo, 4), round(hi, 4)
    (0.9042, 0.969)
    >>> wilson_interval(0, 10)[0], round(wilson_interval(10, 10)[0], 4)
    (0.0, 0.7225)
    """
    if n <= 0 or not 0 <= k <= n:
        raise ConfigurationError(f"need 0 <= k <= n and n > 0, got k={k}, n={n}")
    p = k / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    lo = 0.0 if k == 0 else max(0.0, centre - half)
    hi = 1.0 if k == n else min(1.0, centre + half)
    return lo, hi


def _stats(recs: list[dict]) -> dict:
    """Table 2's numbers over ``recs`` (each trial once); error records are not picks."""
    picks = [r for r in recs if not is_error(r)]
    ok = [r for r in picks if r["success"]]
    n, k = len(picks), len(ok)
    fails: dict[str, int] = {}
    for r in picks:
        if not r["success"]:
            fails[r["failure"]] = fails.get(r["failure"], 0) + 1

    def mean(key):
        v = [r[key] for r in ok if r[key] is not None]
        return float(np.mean(v)) if v else None

    return dict(
        trials=n,
        completed=k,
        success_rate=k / n if n else None,
        wilson_95=list(wilson_interval(k, n)) if n else None,
        mean_move_to_target_s=mean("move_to_target_s"),
        mean_target_to_station_s=mean("target_to_station_s"),
        failures=dict(sorted(fails.items())),
        errors=len(recs) - n,
    )


def summarise(config, records: dict, setups: dict, wall_s: float) -> dict:
    """Summary of the main run, Table 1's rows, the failed trials and the trials that raised.

    Parameters
    ----------
    config : ExperimentConfig
    records : dict
        Record group (``"main"``, ``"poses_NN"``) -> its records, each trial once, sorted.
    setups : dict
        Group -> what its rig's set-up gave (``setups.json``'s entries).
    wall_s : float
        Wall time of this run.
    """
    main = records["main"]
    s = _stats(main)
    s["recorded"] = len(main)
    s["wall_s"] = round(wall_s, 3)
    s["sim_s"] = float(sum(r["sim_time_s"] for r in main))
    s["config"] = config.to_json()
    s["setup"] = {k: v for k, v in setups.get("main", {}).items() if k not in ("T_BC", "inputs")}
    s["failed_trials"] = [
        dict(trial=r["trial"], seed=r["seed"], failure=r["failure"], detail=r["detail"])
        for r in main
        if not r["success"] and not is_error(r)
    ]
    s["error_trials"] = [
        dict(trial=r["trial"], seed=r["seed"], detail=r["detail"]) for r in main if is_error(r)
    ]
    rows = []
    if config.table1_trials:
        for b in config.table1_budgets:
            g = "main" if b == config.calibration_poses else f"poses_{b:02d}"
            recs = [r for r in records.get(g, []) if r["trial"] < config.table1_trials]
            su = setups.get(g, {})
            rows.append(
                dict(
                    calibration_poses=b,
                    calibration_sim_s=su.get("calibration_sim_s"),
                    T_BC_error_mm=su.get("T_BC_error_mm"),
                    T_BC_error_deg=su.get("T_BC_error_deg"),
                    **_stats(recs),
                )
            )
    s["table1"] = rows
    s["paper"] = PAPER
    return s
