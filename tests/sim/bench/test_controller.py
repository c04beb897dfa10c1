"""The arm controller's planning, without PyBullet: a line too fast for the joints is slowed down
by the factor the planner's typed error names."""

import re

import numpy as np
import pytest

from labkit.errors import TrajectoryError, TrajectoryTooFastError
from labkit.kinematics import SEED_ARM as ARM
from labkit.kinematics.trajectory import cartesian_line
from labkit.sim.bench import controller as ctl


class _Clock:
    """All the planner asks of the I/O: the control period."""

    dt = 1.0 / 240.0


def _line_past_the_base_axis(y):
    """A tool line 20 cm long whose wrist passes ``y`` m beside the base axis (joint 1 spins)."""
    T = ARM.fk_tool(np.array([0.0, 1.2, 1.0, 0.0, 0.8, 0.0]))
    Ta, Tb = T.copy(), T.copy()
    Ta[:3, 3], Tb[:3, 3] = [0.1, y, 0.3], [-0.1, y, 0.3]
    qa, found = ARM.ik_tool(Ta).nearest(np.array([0.0, 1.2, 1.0, 0.0, 0.8, 0.0]))
    assert found
    return Ta, Tb, qa


@pytest.mark.parametrize("y", [0.03, 0.04, 0.06])
def test_a_line_too_fast_is_slowed_by_the_factor_the_error_names(y):
    Ta, Tb, qa = _line_past_the_base_axis(y)
    with pytest.raises(TrajectoryTooFastError) as info:
        cartesian_line(ARM, Ta, Tb, qa, ctl.LINE_V, ctl.LINE_A, ctl.LINE_W, ctl.LINE_DW, rate=240)
    c = info.value.slowdown
    T_nominal = float(re.search(r"instead of ([0-9.]+) s", str(info.value)).group(1))
    assert 1.5 < c < 3.0  # a real slow-down, within what the controller allows
    plan = ctl.ArmController(_Clock()).plan_line(Tb, qa)
    worst = max((np.abs(plan.qd) / ARM.v_max).max(), (np.abs(plan.qdd) / ARM.a_max).max())
    assert worst <= 1.0 + 1e-6  # within the joints' limits ...
    # ... and as slow as the error said, not a fixed ladder's next rung (2x, then 4x)
    assert plan.duration == pytest.approx(c * T_nominal, rel=0.02)
    np.testing.assert_allclose(ARM.fk_tool(plan.q[-1]), Tb, atol=1e-9)


def test_other_trajectory_errors_are_raised_at_once(monkeypatch):
    # through the singularity itself: no speed makes it feasible, and it is not retried
    Ta, Tb, qa = _line_past_the_base_axis(0.005)
    calls = []
    real = ctl.cartesian_line

    def counting(*args, **kwargs):
        calls.append(args[4])
        return real(*args, **kwargs)

    monkeypatch.setattr(ctl, "cartesian_line", counting)
    with pytest.raises(TrajectoryError, match="passes a singularity") as info:
        ctl.ArmController(_Clock()).plan_line(Tb, qa)
    assert not isinstance(info.value, TrajectoryTooFastError) and calls == [ctl.LINE_V]
