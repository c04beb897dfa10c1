"""The greenhouse scenario's success rate over fresh seeds, with a per-trial time limit.

    python benchmarks/greenhouse.py                 # 300 fresh seeds, one rig per core
    python benchmarks/greenhouse.py --trials 50 --seed 7

Issue 6 asks for >= 85 % of greenhouse picks; this prints what the rig achieves now, with its 95 %
Wilson interval and every failure (the scenes hang a pepper out of the gantry's reach now and then,
on purpose: "unreachable" is the commonest). The trials run in child processes
(:func:`labkit.sim.greenhouse.rig.guarded_trials`), each within a time limit: an overrun is
reported as "timeout" with "no result in" in its detail (a failure named "timeout" without it is
the visual feedback's own).
"""

from __future__ import annotations

import argparse
import collections
import os
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=300)
    ap.add_argument("--seed", type=int, default=None, help="default: fresh seeds from the OS")
    ap.add_argument("--timeout", type=float, default=60.0, help="seconds per trial")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    args = ap.parse_args(argv)
    if args.trials < 1 or args.workers < 1:
        ap.error("--trials and --workers must be >= 1")

    from labkit.experiment.stats import wilson_interval
    from labkit.sim.greenhouse.rig import guarded_trials

    base = args.seed if args.seed is not None else int.from_bytes(os.urandom(4), "little")
    seeds = [int(s) for s in np.random.default_rng(base).integers(0, 2**31, args.trials)]
    chunks = [seeds[i :: args.workers] for i in range(args.workers)]
    t0 = time.perf_counter()
    with ThreadPoolExecutor(args.workers) as ex:
        results = [
            r for part in ex.map(lambda c: guarded_trials(c, args.timeout), chunks) for r in part
        ]
    wall = time.perf_counter() - t0
    ok = sum(r["success"] for r in results)
    lo, hi = wilson_interval(ok, len(results))
    print(
        f"greenhouse: {ok}/{len(results)} picks succeeded "
        f"({100 * ok / len(results):.1f} %, 95 % interval "
        f"{100 * lo:.1f}-{100 * hi:.1f} %; goal >= 85 %), "
        f"seeds from --seed {base}, {wall:.0f} s wall"
    )
    print("failures:", dict(collections.Counter(r["failure"] for r in results if not r["success"])))
    for r in results:
        if not r["success"]:
            print("  ", r["seed"], r["failure"], r["detail"])


if __name__ == "__main__":
    main()
