"""The bench rig's speed: simulated seconds per wall second, and where the wall time goes.

    python benchmarks/rig.py            # 40 trials after one set-up
    python benchmarks/rig.py --trials 10

Prints the real-time factor over whole trials (scene build, settling, the pick, scoring) and the
shares of wall time spent in PyBullet's physics steps, in rendering the camera (ER_TINY_RENDERER,
640 x 480; the static table is rendered once per rig and composited, see ``BenchWorld.render``) and
in the kit's own code (scene building, vision, planning, control, scoring). No assertions.
"""

from __future__ import annotations

import argparse
import os
import time


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=40)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    if args.trials < 1:
        ap.error("--trials must be >= 1")

    from labkit.experiment.runner import trial_seed
    from labkit.sim import client
    from labkit.sim.bench import world
    from labkit.sim.bench.rig import BenchRig

    spent = {"physics": 0.0, "render": 0.0}
    step0, render0 = client.Simulation.step, world.BenchWorld.render

    def step(self, n=1):
        t = time.perf_counter()
        step0(self, n)
        spent["physics"] += time.perf_counter() - t

    def render(self):
        t = time.perf_counter()
        out = render0(self)
        spent["render"] += time.perf_counter() - t
        return out

    t_setup = time.perf_counter()
    rig = BenchRig()
    t_setup = time.perf_counter() - t_setup
    client.Simulation.step, world.BenchWorld.render = step, render
    try:
        wall = sim = 0.0
        ok = 0
        for i in range(args.trials):
            t = time.perf_counter()
            r = rig.run_trial(trial_seed(args.seed, i))
            wall += time.perf_counter() - t
            sim += r.sim_time_s
            ok += r.success
    finally:
        client.Simulation.step, world.BenchWorld.render = step0, render0
        rig.close()
    own = wall - spent["physics"] - spent["render"]
    print(f"# labkit bench rig ({os.cpu_count()} cores, one rig in one process)")
    print()
    print("| figure | value |")
    print("|---|---:|")
    print(f"| simulated s per wall s (goal >= 30) | {sim / wall:.1f} |")
    print(f"| wall s per trial | {wall / args.trials:.3f} |")
    print(f"| simulated s per trial | {sim / args.trials:.2f} |")
    print(f"| share: physics (stepSimulation) | {100 * spent['physics'] / wall:.0f}% |")
    print(
        "| share: rendering (ER_TINY_RENDERER 640x480, table cached) | "
        f"{100 * spent['render'] / wall:.0f}% |"
    )
    print(f"| share: the kit's own code | {100 * own / wall:.0f}% |")
    print()
    print(
        f"{ok}/{args.trials} trials succeeded; "
        f"set-up (calibration + templates) took {t_setup:.1f} s wall. "
        "`labkit experiment` runs one rig per core, so the whole experiment "
        f"goes about {os.cpu_count()}x faster."
    )


if __name__ == "__main__":
    main()
