"""Visual servoing: iterations to converge and control-loop rate for each law.

Prints, for each law (eye-in-hand, nominal): iterations from a 250 px start to 0.5 px with
the adaptive gain and with a constant gain, iterations to full convergence (0.5 px, 1 mm,
0.5 deg), and the loop rate -- iterations per second for one start (what a real-time loop
would run) and start-iterations per second for a batch of 100 starts. The issue's goal:
IBVS with an adaptive gain reaches 0.5 px from a 250 px start in <= 60 iterations.

    python benchmarks/servo.py
"""

from __future__ import annotations

import time

import numpy as np

from labkit.servo.laws import AdaptiveGain
from labkit.servo.point import PointScenario, simulate_point_servo
from labkit.servo.sim import (
    DT,
    LAWS,
    Scenario,
    make_law,
    random_starts,
    simulate,
    start_with_pixel_error,
)

N_250 = 5  # starts at exactly 250 px
N_BATCH = 100  # random starts for the batch rate
CONSTANT_GAIN = 3.0  # 1/s, the adaptive gain's value far away


def _rate(fn, min_time=1.0):
    n, t0 = 0, time.perf_counter()
    iters = 0
    while time.perf_counter() - t0 < min_time:
        iters += fn()
        n += 1
    return iters / (time.perf_counter() - t0)


def main() -> None:
    sc = Scenario.eye_in_hand()
    q250 = np.array([start_with_pixel_error(sc, 250.0, seed=s) for s in range(N_250)])
    q_batch = random_starts(sc, N_BATCH, seed=0)
    print(
        f"visual servoing, eye-in-hand, dt = {DT} s; "
        f"{N_250} starts at 250 px, {N_BATCH} random starts"
    )
    print(
        f"{'law':>10} {'to 0.5px adapt':>15} {'to 0.5px const':>15} {'converged':>10} "
        f"{'it/s (1 start)':>15} {'start-it/s (x100)':>18}"
    )
    for name in LAWS:
        adapt = simulate(sc, make_law(name, sc), q250)
        const = simulate(sc, make_law(name, sc, gain=CONSTANT_GAIN), q250)
        a, c = adapt.first_below(0.5), const.first_below(0.5)
        conv = adapt.iterations[adapt.converged]

        def one():
            return int(simulate(sc, make_law(name, sc), q250[:1]).iterations[0])

        def batch():
            r = simulate(sc, make_law(name, sc), q_batch)
            return int(r.iterations.sum())

        print(
            f"{name:>10} {int(np.median(a)):>9} (max {a.max():>2}) "
            f"{int(np.median(c)):>9} (max {c.max():>2}) "
            f"{int(np.median(conv)) if conv.size else -1:>10} {_rate(one):>15.0f} "
            f"{_rate(batch):>18.0f}"
        )
    psc = PointScenario.default()
    q0 = psc.random_starts(N_BATCH, seed=0)
    r = simulate_point_servo(psc, q0)
    print(
        f"{'point':>10} eye-to-hand position-only servo: "
        f"median {int(np.median(r.iterations))} iterations, "
        f"{_rate(lambda: int(simulate_point_servo(psc, q0[:1]).iterations[0])):.0f} it/s (1 start)"
    )
    g = AdaptiveGain()
    print(
        f"adaptive gain: lambda(0) = {g.l0}/s, lambda(inf) = {g.linf}/s, slope {g.slope}/(s px); "
        f"constant gain {CONSTANT_GAIN}/s"
    )


if __name__ == "__main__":
    main()
