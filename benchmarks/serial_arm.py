"""SerialArm speed and success on real arms, beside the Robotics Toolbox for Python, one run.

    python benchmarks/serial_arm.py            # full run (a few minutes on a busy machine)
    python benchmarks/serial_arm.py --quick    # smaller samples

Prints, for labkit and (if installed) the Robotics Toolbox 1.5 on the same arms and joints:
FK and Jacobian of the 7R Panda (batched poses/s), numeric IK on the Puma 560, UR5 and Panda
(success within 1e-9 m and 1e-9 rad on 10^4 random reachable poses, batched solves/s, one pose
per call), and closed-form IK (the seed arm on its own kernel and through the family path, the
IRB 120 and the IRB 140: batched poses/s, one pose per call; ``--closed-form``: only these). The
toolbox's ``ik_LM`` gets ``tool=np.eye(4)`` (1.5 applies the tool twice otherwise) and
``tol=1e-18`` (its residual 0.5 |e|^2, i.e. about 1e-9 per component). No assertions: figures
only; the machine is shared, so compare the ratios. The "per CPU-second" column divides the
work by the process's CPU time (times 2 for the batched, two-core figures; per call for the
single-pose ones): what the code does on an idle 2-core machine, whatever the load.
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np

from labkit.kinematics import SEED_ARM, SerialArm, models
from labkit.kinematics.rotations import angle_between

TOL = 1e-9


#: CPU seconds of the process (all threads) over the last best_of's best call: on a shared
#: machine wall time measures the load, CPU time the code.
LAST_CPU = [float("nan")]


def best_of(fn, repeat: int) -> float:
    """Smallest wall time of ``repeat`` calls; its CPU time goes to LAST_CPU."""
    best = (float("inf"), float("nan"))
    for _ in range(repeat):
        t, c = time.perf_counter(), time.process_time()
        fn()
        best = min(best, (time.perf_counter() - t, time.process_time() - c))
    LAST_CPU[0] = best[1]
    return best[0]


def per_call(fn, args, repeat: int = 3) -> float:
    return best_of(lambda: [fn(a) for a in args], repeat) / len(args)


def ok(T_a, T_b):
    pos = np.linalg.norm(T_a[..., :3, 3] - T_b[..., :3, 3], axis=-1)
    return (pos <= TOL) & (angle_between(T_a[..., :3, :3], T_b[..., :3, :3]) <= TOL)


def toolbox():
    try:
        import roboticstoolbox as rtb
    except ImportError:
        return None
    return rtb


def rtb_model(rtb, name):
    return {
        "puma560": rtb.models.DH.Puma560,
        "ur5": rtb.models.DH.UR5,
        "panda": rtb.models.DH.Panda,
        "irb140": rtb.models.DH.IRB140,
    }[name]()


def rtb_joints(name, q):
    """labkit joints -> the toolbox model's joints (the Puma's q1 turns the other way)."""
    return q * np.array([-1.0, 1, 1, 1, 1, 1]) if name == "puma560" else q


def row(label, ours, peer, unit, goal="", cpu=None):
    ratio = f"{ours / peer:.1f}x" if isinstance(peer, float) and peer > 0 else ""
    if unit == "us":  # smaller is better
        ratio = f"{peer / ours:.1f}x" if isinstance(peer, float) and ours > 0 else ""
    fmt = (lambda v: f"{v:,.0f}") if unit != "us" and unit != "%" else (lambda v: f"{v:.2f}")
    p = fmt(peer) if isinstance(peer, float) else peer
    c = fmt(cpu) if cpu is not None else ""
    print(f"| {label} | {fmt(ours)} | {c} | {p} | {ratio} | {goal} |")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="smaller samples")
    ap.add_argument("--closed-form", action="store_true", help="only the closed-form IK rows")
    args = ap.parse_args(argv)
    n_fk = 100_000 if args.quick else 1_000_000
    n_ik = 2_000 if args.quick else 10_000
    n_peer = 100 if args.quick else 300
    rtb = toolbox()
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(
        f"# {platform.machine()}, {os.cpu_count()} cores, load average {load:.1f}; "
        f"Robotics Toolbox {rtb.__version__ if rtb else 'not installed'}"
    )
    print("| figure | labkit | labkit per CPU-second | Robotics Toolbox | ratio | goal |")
    print("|---|---:|---:|---:|---:|---:|")

    if not args.closed_form:
        numeric_rows(rtb, n_fk, n_ik, n_peer)
    closed_form_rows(n_ik)


def numeric_rows(rtb, n_fk, n_ik, n_peer) -> None:
    """FK and Jacobian of the Panda, numeric IK on the Puma 560, UR5 and Panda."""
    panda = models.get("panda")
    q = panda.random_joints(n_fk, seed=1)
    panda.fk(q[:1000]), panda.jacobian(q[:1000])  # compile / load the kernels
    t = best_of(lambda: panda.fk(q), 3)
    rp = rtb_model(rtb, "panda") if rtb else None
    peer = "n/a"
    if rp is not None:
        qs = q[:2000]
        peer = len(qs) / best_of(lambda: rp.fkine(qs), 2)
    row(
        "FK, Panda 7R, batched (poses/s)",
        n_fk / t,
        peer,
        "/s",
        ">= 5,000,000",
        2 * n_fk / LAST_CPU[0],
    )
    t = best_of(lambda: panda.jacobian(q), 3)
    cpu = LAST_CPU[0]
    peer = 1.0 / per_call(rp.jacob0, q[:2000], 1) if rp is not None else "n/a"
    row("Jacobian, Panda 7R, batched (/s)", n_fk / t, peer, "/s", ">= 2,000,000", 2 * n_fk / cpu)

    for name in ("puma560", "ur5", "panda"):
        arm = models.get(name)
        qj = arm.random_joints(n_ik, seed=7)
        T = arm.fk(qj)
        arm.ik_numeric(T[:600], seed=1), arm.ik_numeric(T[0], seed=1)
        res = None

        def solve():
            nonlocal res
            res = arm.ik_numeric(T, seed=1)

        t_batch = best_of(solve, 1)
        cpu_batch = LAST_CPU[0]
        good = ok(arm.fk(res.q), T) & arm.within_limits(res.q)
        one = per_call(lambda x: arm.ik_numeric(x, seed=1), T[:200], 2) * 1e6
        one_cpu = LAST_CPU[0] / 200 * 1e6
        peer_rate, peer_one, peer_succ = "n/a", "n/a", "n/a"
        if rtb is not None:
            r = rtb_model(rtb, name)
            qr = rtb_joints(name, qj[:n_peer])
            Tr = [r.fkine(x) for x in qr]
            t0 = time.perf_counter()
            sols = [r.ik_LM(x, tool=np.eye(4), tol=1e-18, joint_limits=True) for x in Tr]
            dt = time.perf_counter() - t0
            Tq = np.array([r.fkine(s.q).A for s in sols])
            peer_succ = 100.0 * float(ok(Tq, np.array([x.A for x in Tr])).mean())
            peer_rate = n_peer / dt
            peer_one = dt / n_peer * 1e6
        row(
            f"numeric IK {name}: success within 1e-9 m, 1e-9 rad (%)",
            100.0 * good.mean(),
            peer_succ,
            "%",
            ">= 99.9",
        )
        row(
            f"numeric IK {name}: batched (solves/s)",
            n_ik / t_batch,
            peer_rate,
            "/s",
            ">= 20,000",
            2 * n_ik / cpu_batch,
        )
        row(f"numeric IK {name}: one pose per call (us)", one, peer_one, "us", "<= 100", one_cpu)


def closed_form_rows(n_ik) -> None:
    """Closed-form IK, all 8 branches, of the arms of the paper's family."""
    # the seed arm twice: its own kernel (Arm) and the family path (the same table as a SerialArm)
    seed_family = SerialArm.from_dict({**SEED_ARM.to_dict(), "name": "seed_family"})
    for arm in (SEED_ARM, seed_family, models.get("irb120"), models.get("irb140")):
        qj = arm.random_joints(n_ik * 10, seed=3)
        T = arm.fk(qj)
        arm.ik(T[:1000]), arm.ik(T[0])
        t = best_of(lambda: arm.ik(T), 3)
        cpu = LAST_CPU[0]
        one = per_call(arm.ik, T[:500], 3) * 1e6
        one_cpu = LAST_CPU[0] / 500 * 1e6
        peer = "n/a (numeric only)"
        row(
            f"closed-form IK {arm.name}, 8 branches, batched (poses/s)",
            len(T) / t,
            peer,
            "/s",
            ">= 2,000,000",
            2 * len(T) / cpu,
        )
        row(f"closed-form IK {arm.name}, one pose (us)", one, peer, "us", "<= 20", one_cpu)


if __name__ == "__main__":
    main()
