"""A test-only rig factory: the bench rig, except that chosen trials kill the worker process
that runs them (as a segfault in C code would), always or only the first time."""

from __future__ import annotations

from pathlib import Path

from labkit.experiment.runner import bench_rig
from tests.executor.tasks import kill_this_worker


class KillingRig:
    def __init__(self, rig, always, once, marks):
        self.rig, self.always, self.once, self.marks = rig, set(always), set(once), marks
        self.setup_result = rig.setup_result

    def run_trial(self, seed: int, trial: int):
        if trial in self.always:
            kill_this_worker()
        if trial in self.once:
            mark = Path(self.marks) / f"killed-{trial}"
            if not mark.exists():
                mark.touch()
                kill_this_worker()
        return self.rig.run_trial(seed, trial=trial)

    def close(self) -> None:
        self.rig.close()


def killing_bench_rig(*, always=(), once=(), marks=None, **kw) -> KillingRig:
    """:func:`labkit.experiment.runner.bench_rig` with the hook (bind the hook's keywords with
    :func:`functools.partial`: the runner passes the rig's)."""
    return KillingRig(bench_rig(**kw), always, once, marks)
