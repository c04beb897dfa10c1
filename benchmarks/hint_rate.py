"""How many typical student mistakes the checks catch, and how many get a hint naming them.

Runs every wrong implementation of ``tests/checks/typical_mistakes.py`` through its check and
prints, per exercise and in total: caught (the check fails), named (the box -- its hint, message
or problems -- contains words naming the mistake) and wrongly named (a hint that names a
different mistake). ``--list`` prints every mistake that is not named, with the box.

Run: ``python benchmarks/hint_rate.py [--list]``.
"""

from __future__ import annotations

import argparse
import sys
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def outcome(typical, result) -> str:
    """'named', 'wrong' (a hint naming another mistake), 'unnamed' (caught, no name) or
    'missed' (the check passed)."""
    if result.passed:
        return "missed"
    text = " ".join([result.message, *result.problems, result.hint or ""])
    if result.hint and not any(n in result.hint for n in typical.names):
        return "wrong"
    return "named" if any(n in text for n in typical.names) else "unnamed"


def run() -> list[tuple]:
    from labkit import checks
    from tests.checks.typical_mistakes import MISTAKES

    out = []
    for t in MISTAKES:
        res = getattr(checks, t.check)(t.fn, raise_on_fail=False)
        out.append((t, res, outcome(t, res)))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--list", action="store_true", help="print every mistake not named")
    args = ap.parse_args(argv)
    rows = run()
    by = defaultdict(lambda: defaultdict(int))
    for t, _, o in rows:
        by[t.check][o] += 1
        by[t.check]["n"] += 1
    print(f"{'check':<28} {'n':>3} {'caught':>7} {'named':>6} {'wrong':>6}")
    for check, c in by.items():
        caught = c["n"] - c["missed"]
        print(f"{check:<28} {c['n']:>3} {caught:>7} {c['named']:>6} {c['wrong']:>6}")
    n = len(rows)
    tot = defaultdict(int)
    for *_, o in rows:
        tot[o] += 1
    caught = n - tot["missed"]
    print(
        f"\n{n} typical mistakes: caught {caught} ({100 * caught / n:.0f}%), "
        f"named {tot['named']} ({100 * tot['named'] / n:.0f}%), "
        f"wrongly named {tot['wrong']}, caught but not named {tot['unnamed']}"
    )
    from tests.checks.typical_mistakes import BATCH_2_START

    late = [o for *_, o in rows[BATCH_2_START:]]
    print(
        f"of which {len(late)} written after the kit's tables were extended for the others: "
        f"named {late.count('named')}, wrongly named {late.count('wrong')}"
    )
    if args.list:
        for t, res, o in rows:
            if o != "named":
                print(f"\n--- {o}: {t.id} ({t.kind}; wants {t.names})\n{res}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
