"""``labkit arm``, ``labkit fk``, ``labkit ik`` and ``labkit urdf``.

Nothing heavy is imported here (``labkit --help`` and usage errors answer without numpy or
numba): each command function imports what it runs.
"""

from __future__ import annotations

import json
import re

from labkit import _cli

#: Where ``labkit urdf`` writes without ``--out``: the current directory, never the installed
#: package. ``labkit urdf --out assets/arm/seed_arm.urdf`` regenerates the committed file.
DEFAULT_URDF_OUT = "seed_arm.urdf"


def register(sub) -> None:
    p = sub.add_parser("arm", help="print the seed arm's DH table (eq. 3) and its limits")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.set_defaults(func=_cmd_arm)

    p = sub.add_parser("fk", help="forward kinematics of one joint vector (eqs. 5-7)")
    p.add_argument("q", nargs=6, type=_cli.finite_float, metavar="Q", help="six joint values")
    p.add_argument("--deg", action="store_true", help="joint values are in degrees")
    p.add_argument("--tool", action="store_true", help="print T_07 (eq. 7) instead of T_06")
    p.set_defaults(func=_cmd_fk)

    p = sub.add_parser("ik", help="all 8 closed-form IK branches (eqs. 8-26) of the pose of Q")
    p.add_argument(
        "q",
        nargs=6,
        type=_cli.finite_float,
        metavar="Q",
        help="six joint values whose pose is solved",
    )
    p.add_argument("--deg", action="store_true", help="joint values are in degrees")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.set_defaults(func=_cmd_ik)

    p = sub.add_parser("urdf", help="write an arm's URDF from its DH table (default: the seed arm)")
    p.add_argument(
        "--arm",
        metavar="NAME|FILE",
        default=None,
        help="another arm: a model name (puma560, ur5, panda, ...) or a YAML/JSON file with "
        "SerialArm.from_dh's fields (default: the seed arm)",
    )
    p.add_argument(
        "--out",
        type=_cli.output_file(),
        metavar="PATH",
        default=None,
        help=f"output path (default: ./{DEFAULT_URDF_OUT}, or ./<arm name>.urdf with --arm; "
        "--out assets/arm/seed_arm.urdf regenerates the committed file)",
    )
    p.set_defaults(func=_cmd_urdf)


def _joints(args):
    import numpy as np

    q = np.asarray(args.q, dtype=float)
    return np.radians(q) if args.deg else q


def _cmd_arm(args) -> int:
    import numpy as np

    from labkit.kinematics import SEED_ARM as arm

    rows = arm.dh.rows()
    names = ["1", "2", "3", "4", "5", "6", "tool"]
    if args.json:
        print(
            json.dumps(
                {
                    "d": [arm.d1, arm.d2, arm.d3, arm.d4, arm.d5],
                    "dh": [
                        dict(joint=n, a=r[0], alpha=r[1], d=r[2], offset=r[3])
                        for n, r in zip(names, rows)
                    ],
                    "q_min": arm.q_min.tolist(),
                    "q_max": arm.q_max.tolist(),
                    "v_max": arm.v_max.tolist(),
                    "a_max": arm.a_max.tolist(),
                },
                indent=2,
            )
        )
        return 0
    print(
        f"{arm.name}: d1..d5 = {arm.d1}, {arm.d2}, {arm.d3}, {arm.d4}, {arm.d5} m "
        "(modified DH, eq. 3)"
    )
    print(
        f"{'joint':>5} {'a_{i-1}/m':>10} {'alpha/deg':>10} {'d_i/m':>8} {'offset/deg':>11} "
        f"{'q_min/deg':>10} {'q_max/deg':>10} {'v_max/deg/s':>12} {'a_max/rad/s2':>13}"
    )
    for j, (n, r) in enumerate(zip(names, rows)):
        lim = (
            (
                f"{np.degrees(arm.q_min[j]):10.0f} {np.degrees(arm.q_max[j]):10.0f} "
                f"{np.degrees(arm.v_max[j]):12.0f} {arm.a_max[j]:13.1f}"
            )
            if j < 6
            else ""
        )
        print(
            f"{n:>5} {r[0]:10.3f} {np.degrees(r[1]):10.1f} {r[2]:8.3f} "
            f"{np.degrees(r[3]):11.1f} {lim}"
        )
    lo, hi = arm.reach
    print(f"wrist-centre reach from the shoulder: {lo:.3f} .. {hi:.3f} m")
    return 0


def _cmd_fk(args) -> int:
    import numpy as np

    from labkit.kinematics import SEED_ARM as arm

    q = _joints(args)
    T = arm.fk_tool(q) if args.tool else arm.fk(q)
    with np.printoptions(precision=6, suppress=True):
        print(("T_07" if args.tool else "T_06") + " =")
        print(T)
    return 0


def _cmd_ik(args) -> int:
    import numpy as np

    from labkit.kinematics import BRANCH_LABELS
    from labkit.kinematics import SEED_ARM as arm

    q = _joints(args)
    sol = arm.ik(arm.fk(q))
    if args.json:
        print(
            json.dumps(
                [
                    dict(
                        branch=b,
                        label=BRANCH_LABELS[b],
                        valid=bool(sol.valid[b]),
                        within_limits=bool(sol.within_limits[b]),
                        q=sol.q[b].tolist(),
                    )
                    for b in range(8)
                ],
                indent=2,
            )
        )
        return 0
    print(f"{'b':>2} {'branch':<22} {'valid':>5} {'limits':>6}   q (deg)")
    for b in range(8):
        qs = " ".join(f"{v:8.2f}" for v in np.degrees(sol.q[b])) if sol.valid[b] else "-"
        print(
            f"{b:>2} {BRANCH_LABELS[b]:<22} {str(bool(sol.valid[b])):>5} "
            f"{str(bool(sol.within_limits[b])):>6}   {qs}"
        )
    return 0


def _cmd_urdf(args) -> int:
    if args.arm is None:
        from labkit.kinematics.urdf import write_seed_arm_urdf

        path = write_seed_arm_urdf(args.out or DEFAULT_URDF_OUT)
        print(f"wrote {path}")
        return 0
    from pathlib import Path

    from labkit.kinematics.models import from_spec
    from labkit.kinematics.urdf import urdf_from_arm

    arm = from_spec(args.arm, "--arm")
    path = Path(args.out or re.sub(r"[^A-Za-z0-9_.-]+", "_", arm.name).strip(".") + ".urdf")
    path.write_text(urdf_from_arm(arm), encoding="utf-8")
    print(f"wrote {path} ({arm.name}, {arm.n} joints)")
    return 0
