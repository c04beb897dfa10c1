"""Harvesting a row: seeded runs with people walking, against issue 15's goals.

Each run maps its greenhouse (``run_mapping``), then harvests its row with people crossing the
far headland (:func:`labkit.sim.row.harvest.run_row`), scored from the truth. Prints, over the
runs: the harvest rate of the reachable ripe peppers (goal >= 90 %), the collisions of the
base (goal 0), the localisation error along the runs (goal RMSE <= 2 cm, never over 5 cm), the
safety stops, the failed picks by cause, and the speed as simulated seconds per wall second and
per CPU-second of the run's own process (goal >= 10x real time; on a shared machine the wall
figure depends on the load, so both are printed with the load average).

    python benchmarks/row.py                       # 20 runs, 6 m rows, 2 people, 2 workers
    python benchmarks/row.py --runs 4 --length 3   # quicker
    python benchmarks/row.py --scheduler tcp://10.0.0.5:8786   # on a lab's Dask workers

Where the runs go is :mod:`labkit.executor`'s choice, as for ``labkit experiment``: the kit's
pool (``--workers N``), a Dask ``LocalCluster`` (``--cluster local:N``) or a running scheduler
(``--scheduler ADDRESS``); a run that kills two Dask workers is reported, the others go on.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from collections import Counter

import numpy as np

from labkit._cli import add_where_arguments
from labkit.executor import Executor, WorkerDied, where_from_args


def one_run(args) -> dict:
    """One seeded harvest (a module-level function: the executor ships it to its workers)."""
    seed, length, people = args
    from labkit.sim.row.harvest import run_row

    r = run_row(seed, people=people, length=length)
    out = r.to_json()
    out["sq_errors_sum"] = float(np.sum(r.errors_m**2))
    out["n_errors"] = int(len(r.errors_m))
    out["length_m"] = float(length)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=20)
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--length", type=float, default=6.0, help="row length (m)")
    ap.add_argument("--people", type=int, default=2)
    add_where_arguments(ap, workers_help="worker processes of the kit's pool (default 2)")
    ap.add_argument("--out", default=None, help="write every run's JSON here (one per line)")
    ap.add_argument(
        "--summarise", metavar="JSONL", default=None,
        help="print the summary of runs already written with --out (no new runs)",
    )  # fmt: skip
    a = ap.parse_args()
    if a.workers is None and a.cluster is None and a.scheduler is None:
        a.workers = 2
    load0 = os.getloadavg()[0]
    t0 = time.perf_counter()
    if a.summarise:
        with open(a.summarise) as f:
            runs = [json.loads(line) for line in f if line.strip()]
        seeds = sorted(r["seed"] for r in runs)
        a.length, a.people = runs[0]["length_m"], runs[0]["people"]
        summarise(runs, seeds, a, load0, None)
        return
    seeds = list(range(a.first_seed, a.first_seed + a.runs))
    runs = []
    out = open(a.out, "w") if a.out else None  # noqa: SIM115 - one line per run as it ends
    died = []
    with Executor(where_from_args(a), tasks=len(seeds)) as ex:
        items = [(s, a.length, a.people) for s in seeds]
        for i, r in ex.as_completed(one_run, items, name="row"):
            if isinstance(r, WorkerDied):  # reported, not counted as a harvest
                died.append((seeds[i], r.reason))
                continue
            runs.append(r)
            if out is not None:
                out.write(json.dumps(r) + "\n")
                out.flush()
    for seed, reason in died:
        print(f"seed {seed}: no result ({reason})")
    if out is not None:
        out.close()
    summarise(runs, seeds, a, load0, time.perf_counter() - t0)


def _where(a) -> str:
    if getattr(a, "scheduler", None):
        return f"Dask scheduler {a.scheduler}"
    if getattr(a, "cluster", None):
        return f"Dask LocalCluster of {a.cluster}"
    return f"{a.workers} workers"


def summarise(runs, seeds, a, load0, wall) -> None:
    if not runs:
        print("row harvest: no run gave a result")
        return
    reach = sum(r["reachable"] for r in runs)
    # harvested among the reachable (harvest_rate = |harvested & reachable| / |reachable|); the
    # pipeline also takes a few just outside the window (its reach has a margin)
    got = sum(round(r["harvest_rate"] * r["reachable"]) for r in runs)
    beyond = sum(r["harvested"] for r in runs) - got
    fails = Counter()
    for r in runs:
        fails.update(r["failures"])
    sq = sum(r["sq_errors_sum"] for r in runs)
    n = sum(r["n_errors"] for r in runs)
    sim = sum(r["sim_time_s"] for r in runs)
    rwall = sum(r["wall_time_s"] for r in runs)
    cpu = sum(r["cpu_time_s"] for r in runs)
    print(
        f"row harvest: {len(runs)} runs (seeds {min(seeds)}-{max(seeds)}), 1 row of "
        f"{a.length:g} m, {a.people} people walking, {_where(a)}, load average "
        f"{load0:.1f} -> {os.getloadavg()[0]:.1f}"
    )
    print(
        f"  harvested {got} of {reach} reachable ripe peppers: {100 * got / max(reach, 1):.1f} % "
        f"(goal >= 90 %), and {beyond} more just outside the window; "
        f"{sum(r['ripe'] for r in runs)} ripe in all; runs completed "
        f"{sum(r['completed'] for r in runs)}/{len(runs)}"
    )
    print(f"  failed picks by cause: {dict(sorted(fails.items()))}")
    print(
        f"  collisions {sum(r['collisions'] for r in runs)} (goal 0); safety stops "
        f"{sum(r['safety_stops'] for r in runs)}; recoveries "
        f"{sum(r.get('recoveries', 0) for r in runs)}"
    )
    short = sorted((r["seed"], r["failure"], r["detail"]) for r in runs if not r["completed"])
    for seed, failure, detail in short:
        print(f"  seed {seed} not completed: {failure}: {detail}")
    print(
        f"  localisation RMSE {100 * np.sqrt(sq / max(n, 1)):.2f} cm over {n} scans "
        f"(goal <= 2 cm; worst run {100 * max(r['localisation_rmse_m'] for r in runs):.2f} cm), "
        f"max {100 * max(r['max_localisation_error_m'] for r in runs):.2f} cm (goal <= 5 cm)"
    )
    print(
        f"  speed: {sim:.0f} s simulated in {rwall:.0f} s of the runs' wall time "
        f"({sim / rwall:.1f}x real time) and {cpu:.0f} CPU-s ({sim / cpu:.1f}x per CPU-second; "
        f"goal >= 10x); mapping drives {sum(r['mapping_wall_time_s'] for r in runs):.0f} s wall "
        f"more" + ("" if wall is None else f"; benchmark {wall:.0f} s wall")
    )


if __name__ == "__main__":
    main()
