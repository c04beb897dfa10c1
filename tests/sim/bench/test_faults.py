"""The bench's fault registry describes every field of Faults, and the CLI offers each one."""

import argparse
import dataclasses

import pytest

from labkit.errors import ConfigurationError
from labkit.sim.bench.faults import FAULT_BY_FLAG, FAULTS, Faults, WorldFaults


def test_registry_describes_every_field_of_faults_in_order():
    assert [s.name for s in FAULTS] == [f.name for f in dataclasses.fields(Faults)]
    assert len(FAULT_BY_FLAG) == len(FAULTS)


@pytest.mark.parametrize("spec", FAULTS, ids=lambda s: s.name)
def test_every_default_level_is_a_valid_fault(spec):
    assert spec.flag.startswith("--") and spec.label and spec.unit and spec.help
    assert spec.kind in (float, int)
    assert spec.levels[0] == 0 and list(spec.levels) == sorted(spec.levels)
    for level in spec.levels:
        f = Faults(**{spec.name: spec.kind(level)})
        assert getattr(f, spec.name) == level


def test_a_fault_out_of_range_is_refused():
    with pytest.raises(ConfigurationError, match="dropped_frames"):
        Faults(dropped_frames=1.0)


def test_experiment_cli_offers_every_registered_flag_with_its_type():
    from labkit.experiment import cli

    p = argparse.ArgumentParser()
    sub = p.add_subparsers()
    cli.register(sub)
    exp = sub.choices["experiment"]
    actions = {a.option_strings[0]: a for a in exp._actions if a.option_strings}
    for spec in FAULTS:
        assert spec.flag in actions, spec.flag
        # the option parses a level into the registry's kind (through labkit._cli's checked types)
        assert type(actions[spec.flag].type("2")) is spec.kind
    assert cli._faults(exp.parse_args(["--clutter", "2"])) == {"n_distractors": 2}


def test_the_worlds_share_is_one_frozen_object_seeded_by_the_trial():
    f = Faults(pixel_noise=5.0, dropped_frames=0.25, colour_shift_deg=10.0, calib_mm=3.0)
    w = f.for_world(seed=42)
    assert w == WorldFaults(10.0, 5.0, 0.25, noise_seed=(42, 2), drop_seed=(42, 3))
    assert f.for_world(43) != w  # another trial, other draws
    with pytest.raises(dataclasses.FrozenInstanceError):
        w.pixel_noise = 0.0
    with pytest.raises(ConfigurationError, match="dropped_frames"):
        WorldFaults(dropped_frames=1.0)
    with pytest.raises(ConfigurationError, match="pixel_noise"):
        Faults(pixel_noise=-1.0)
