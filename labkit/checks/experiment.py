"""Checks of notebook 10: the Wilson interval of a success rate, and Table 2 from trial records."""

from __future__ import annotations

import math

import numpy as np

from labkit.checks._core import Case, Mistake, close, exercise, run_check
from labkit.experiment.stats import Z_95, wilson_interval

__all__ = ["check_wilson", "check_table2"]

N_CASES = 14
SEED = 10


def _wald(k, n, z=Z_95):
    p = k / n
    h = z * math.sqrt(p * (1 - p) / n)
    return (p - h, p + h)


@exercise("10.wilson", "wilson(k, n): the Wilson score 95% interval of k successes in n trials")
def check_wilson(wilson_student, raise_on_fail: bool | None = None):
    """Check ``wilson_student(k, n) -> (low, high)`` against
    :func:`labkit.experiment.wilson_interval`."""
    rng = np.random.default_rng(SEED)
    cases = [Case((189, 200), "k = 189 of n = 200 (the paper's Table 2)")]
    for _ in range(N_CASES):
        n = int(rng.integers(5, 400))
        k = int(rng.integers(1, n))
        cases.append(Case((k, n), f"k = {k} of n = {n}"))
    cases.append(Case((20, 20), "k = 20 of n = 20 (every pick succeeded)"))

    def ref(k, n):
        return np.array(wilson_interval(k, n))

    def wilson_with(k, n, z=Z_95, quarter=True, denom=True, zz=None, p=None, half_n=None):
        zz = z * z if zz is None else zz
        p = k / n if p is None else p
        d = 1 + zz / n if denom else 1.0
        c = (p + (zz / (2 * n) if half_n is None else half_n)) / d
        h = z * math.sqrt(p * (1 - p) / n + (zz / (4 * n * n) if quarter else 0.0)) / d
        return np.array([c - h, c + h])

    mistakes = [
        Mistake(
            "this is the normal (Wald) interval p +- z sqrt(p(1-p)/n): Wilson's centre moves "
            "towards 1/2 by z^2/(2n) and its half-width has the extra z^2/(4n^2); "
            "at k = n Wald collapses to a point",
            predict=lambda k, n: np.array(_wald(k, n)),
        ),
        Mistake(
            "inside the square root Wilson adds z^2/(4 n^2) to p(1-p)/n: you left it out",
            predict=lambda k, n: wilson_with(k, n, quarter=False),
        ),
        Mistake(
            "both the centre and the half-width are divided by 1 + z^2/n: you left that out",
            predict=lambda k, n: wilson_with(k, n, denom=False),
        ),
        Mistake(
            "Wilson's formula has z^2 where you wrote z: centre (p + z^2/(2n)) / (1 + z^2/n), "
            "and z^2/(4n^2) inside the square root",
            predict=lambda k, n: wilson_with(k, n, zz=Z_95),
        ),
        Mistake(
            "k // n is floor division (0 whenever k < n): use k / n",
            predict=lambda k, n: wilson_with(k, n, p=float(k // n)),
        ),
        Mistake(
            "operator precedence: `z**2 / 2 * n` multiplies by n; write z**2 / (2 * n)",
            predict=lambda k, n: wilson_with(k, n, half_n=Z_95**2 / 2 * n),
        ),
        Mistake(
            "a 95% interval uses z = 1.96 (two-sided); 1.645 gives a 90% interval",
            predict=lambda k, n: wilson_with(k, n, z=1.6448536269514722),
        ),
    ]
    # z = 1.96 as a student writes it differs from 1.95996... by 2e-5 in the bounds: allowed
    return run_check(
        "10.wilson",
        wilson_student,
        cases,
        ref,
        mistakes,
        compare=close(atol=1e-4, rtol=0),
        raise_on_fail=raise_on_fail,
        forbidden=[("wilson_interval", wilson_interval)],
    )


def _records(rng, n):
    recs = []
    for i in range(n):
        ok = bool(rng.random() < 0.9)
        recs.append(
            dict(
                trial=i,
                success=ok,
                failure=None if ok else str(rng.choice(["grasp_missed", "collision"])),
                # a failed trial still got to the target: its time must be left out of the mean
                move_to_target_s=float(rng.uniform(2.0, 3.0)),
                target_to_station_s=float(rng.uniform(1.8, 2.6)) if ok else None,
            )
        )
    return recs


@exercise("10.table2", "table2(records): completed, success rate and mean move-to-target time")
def check_table2(table2_student, raise_on_fail: bool | None = None):
    """Check ``table2_student(records) -> (completed, success_rate, mean_move_to_target_s)``:
    success rate as a fraction, mean over the *successful* trials only."""
    rng = np.random.default_rng(SEED + 1)
    cases = [
        Case((_records(rng, int(rng.integers(15, 60))),), f"{k}: a list of trial records")
        for k in range(8)
    ]

    def ref(recs):
        ok = [r for r in recs if r["success"]]
        return np.array(
            [len(ok), len(ok) / len(recs), float(np.mean([r["move_to_target_s"] for r in ok]))]
        )

    mistakes = [
        Mistake(
            "the mean time of Table 1 is over the completed picks only: "
            "you also averaged failed trials",
            predict=lambda recs: np.array(
                [
                    sum(r["success"] for r in recs),
                    sum(r["success"] for r in recs) / len(recs),
                    float(np.mean([r["move_to_target_s"] for r in recs])),
                ]
            ),
        ),
        Mistake(
            "the mean is of move_to_target_s (the move to the target), not target_to_station_s",
            predict=lambda recs: np.array(
                [
                    ref(recs)[0],
                    ref(recs)[1],
                    float(np.mean([r["target_to_station_s"] for r in recs if r["success"]])),
                ]
            ),
        ),
        Mistake(
            "give the success rate as a fraction (0.945), not a percentage (94.5)",
            predict=lambda recs: ref(recs) * np.array([1.0, 100.0, 1.0]),
        ),
        Mistake(
            "len(ok) // len(records) is floor division (0 unless every trial succeeded): use /",
            predict=lambda recs: np.array(
                [ref(recs)[0], int(ref(recs)[0]) // len(recs), ref(recs)[2]]
            ),
        ),
        Mistake(
            "'completed' counts the successful trials, not all of them",
            predict=lambda recs: np.array([len(recs), ref(recs)[1], ref(recs)[2]]),
        ),
    ]
    return run_check(
        "10.table2",
        table2_student,
        cases,
        ref,
        mistakes,
        compare=close(atol=1e-9, rtol=1e-9),
        raise_on_fail=raise_on_fail,
    )
