"""The checks of notebook 09d beyond the typical mistakes: other right answers pass, the cases
are what the exercises say they are, and the watchdog helper counts alarms right."""

import numpy as np
import pytest

from labkit import checks
from labkit.checks import robots_software as rs


def test_any_valid_power_up_order_passes():
    def depth_first(needs):  # another right answer: a post-order walk, not Kahn's rounds
        order, seen = [], set()

        def visit(p):
            if p not in seen:
                seen.add(p)
                for q in needs[p]:
                    visit(q)
                order.append(p)

        for p in reversed(list(needs)):
            visit(p)
        return order

    cases = rs._needs_cases(rs.SEED + 1)
    assert any(depth_first(c.args[0]) != list(rs.power_up_order_reference(*c.args)) for c in cases)
    assert checks.check_power_up_order(depth_first, raise_on_fail=False).passed


def test_a_cycle_has_no_power_up_order():
    with pytest.raises(ValueError, match="cycle"):
        rs.power_up_order_reference({"arm": ["sim"], "sim": ["arm"]})


def test_every_order_case_has_the_arm_after_the_simulator_to_get_wrong():
    for c in rs._needs_cases(rs.SEED + 1):
        order = list(rs.power_up_order_reference(*c.args))
        assert order.index("sim") < order.index("arm")
        assert list(c.args[0]) != order or c.label.endswith("(the bench)")


def test_the_stop_traces_cover_every_process_and_every_kind_of_stop():
    found = set()
    for i in range(rs.N_CASES):
        rows = rs.stop_trace(i)
        who = rs.process_that_stopped_reference(rows)
        gone_early = [r["sender"] for r in rows if r["type"] == "gone"][:1]
        kind = ("restarted", "hangs", "dies")[i % 3]
        # a death leaves a 'gone' row of the culprit first; a hang does not
        assert (gone_early == [who]) == (kind != "hangs") or who == "arm"
        found.add((who, kind))
    assert {w for w, _ in found} == set(rs.PARTICIPANTS)
    assert {k for _, k in found} == {"restarted", "hangs", "dies"}


def test_the_heartbeat_cases_have_a_timeout_that_works():
    for c in rs._timeout_cases(rs.SEED):
        f, n, j = c.args
        T = rs.heartbeat_timeout_reference(f, n, j)
        assert 1 / f + j < T and T + j <= n / f + 1e-15  # no false alarm, seen in time


def test_watchdog_alarms_sees_gaps_and_silence():
    beats = np.array([0.0, 0.1, 0.2, 0.5, 0.6])
    assert rs.watchdog_alarms(beats, 0.15).tolist() == pytest.approx([0.35])
    assert rs.watchdog_alarms(beats, 0.15, until_s=2.0).tolist() == pytest.approx([0.35, 0.75])
    assert rs.watchdog_alarms(beats, 0.5, until_s=0.9).size == 0
