"""The greenhouse scenario's success rate over fresh seeds, with a per-trial time limit.

    python benchmarks/greenhouse.py --trials 25

Issue 6 asks for >= 85 % of greenhouse picks; this prints what the rig achieves now, trial by trial
failures included (114/120 fresh seeds when written; the failures stems out of reach). Each trial
runs in a child process with a time limit, a guard kept although the known hang in PyBullet's tiny
renderer is fixed (:data:`labkit.sim.greenhouse.BAR_START`); an overrun is reported as
"timeout", with "no result within" in its detail (a failure named "timeout" without it is the
visual feedback's own).
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os

import numpy as np


def _trial(seed, q):
    from labkit.sim.greenhouse_trial import GreenhouseRig

    with GreenhouseRig() as rig:
        r = rig.run_trial(seed)
    q.put((r.success, r.failure, r.detail, r.wall_time_s))


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=25)
    ap.add_argument("--seed", type=int, default=None, help="default: fresh seeds from the OS")
    ap.add_argument("--timeout", type=float, default=60.0, help="seconds per trial")
    args = ap.parse_args(argv)
    base = args.seed if args.seed is not None else int.from_bytes(os.urandom(4), "little")
    seeds = [int(s) for s in np.random.default_rng(base).integers(0, 2**31, args.trials)]
    ctx = mp.get_context("spawn")
    ok, fails = 0, []
    for s in seeds:
        q = ctx.Queue()
        p = ctx.Process(target=_trial, args=(s, q))
        p.start()
        p.join(args.timeout)
        if p.is_alive():
            p.kill()
            p.join()
            fails.append((s, "timeout", f"no result within {args.timeout:.0f} s"))
            continue
        success, failure, detail, _ = q.get()
        ok += success
        if not success:
            fails.append((s, failure, detail))
    print(f"greenhouse: {ok}/{args.trials} picks succeeded ({100 * ok / args.trials:.0f} %; goal >= 85 %), seeds from {base}")
    for f in fails:
        print("  ", f)


if __name__ == "__main__":
    main()
