"""labkit.executor: one way to run tasks, in this process, the kit's pool or on Dask."""

import contextlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from labkit.errors import ConfigurationError
from labkit.executor import PARENT_POLL_S, Executor, Where, WorkerDied
from tests.executor.tasks import add_offset, note_release, square


def items(n, hooks=None):
    return [dict(x=x, **(hooks or {}).get(x, {})) for x in range(n)]


@pytest.mark.parametrize(
    "kw",
    [
        dict(workers=2, cluster=2),
        dict(cluster=2, scheduler="tcp://10.0.0.5:8786"),
        dict(workers=0),
        dict(cluster=True),
        dict(scheduler="http://10.0.0.5:8787"),
        dict(scheduler="tcp://10.0.0.5:70000"),
    ],
)
def test_a_place_that_cannot_be_is_refused(kw):
    with pytest.raises(ConfigurationError):
        Where(**kw)


def test_in_process_share_map_and_release(tmp_path, monkeypatch):
    monkeypatch.setenv("LABKIT_TEST_RELEASED", str(tmp_path))
    with Executor(Where(workers=1)) as ex:
        ref = ex.share({"offset": 100}, release=note_release)
        out = ex.map(add_offset, items(4), ref)
        assert [v for v, _ in out] == [100, 101, 102, 103]
        assert {pid for _, pid in out} == {os.getpid()}
        assert not (tmp_path / ref.token).exists()
    assert (tmp_path / ref.token).exists()  # released when the block ended
    assert Executor(Where(workers=1)).map(square, [3, 4]) == [9, 16]


def _check(out, n):
    """Results in order, from more than one process, each process with one copy of the value."""
    assert [v for v, _, _ in out] == [100 + x for x in range(n)]
    copies = {}
    for _, pid, obj in out:
        copies.setdefault(pid, set()).add(obj)
    assert all(len(ids) == 1 for ids in copies.values()), copies


def add_offset_where(value, item):
    return (*add_offset(value, item), id(value))


@pytest.mark.slow
def test_the_pool_ships_the_value_once_to_each_worker(tmp_path, monkeypatch):
    monkeypatch.setenv("LABKIT_TEST_RELEASED", str(tmp_path))
    with Executor(Where(workers=2), tasks=8) as ex:
        assert ex.workers == 2
        ref = ex.share({"offset": 100}, release=note_release)
        _check(ex.map(add_offset_where, items(8), ref), 8)
    assert (tmp_path / ref.token).exists()  # the workers released it as they exited


@pytest.mark.slow
def test_dask_reruns_a_killed_workers_task_and_gives_up_after_two_deaths(tmp_path):
    """A LocalCluster's own settings; a running scheduler's: tests/experiment/test_distributed."""
    hooks = {2: dict(kill="once", marks=str(tmp_path)), 5: dict(kill="always")}
    lines = []
    with Executor(Where(cluster=2), say=lines.append) as ex:
        assert lines[0].startswith("dask: 2 workers at tcp://127.0.0.1:"), lines
        assert not [ln for ln in lines if ln.startswith("note:")], lines  # labkit's settings
        ref = ex.share({"offset": 100})
        out = dict(ex.as_completed(add_offset_where, items(8, hooks), ref))
    died = out.pop(5)
    assert isinstance(died, WorkerDied) and "killed the 2 Dask workers" in died.reason
    assert (tmp_path / "killed-2").exists()  # trial 2 killed one worker, then ran elsewhere
    assert sorted(out) == [0, 1, 2, 3, 4, 6, 7]
    assert all(out[x][0] == 100 + x for x in out)
    assert all(pid != os.getpid() for _, pid, _ in out.values())


@pytest.mark.slow
@pytest.mark.parametrize("how", [signal.SIGTERM, signal.SIGKILL])
def test_the_pools_workers_end_when_their_parent_is_killed(tmp_path, how):
    """A run killed from outside (SIGTERM from a batch system, SIGKILL) leaves no worker
    computing on: each notices its parent is gone within a poll or two and exits."""
    code = (
        "from labkit.executor import Executor, Where\n"
        "from tests.executor.tasks import write_pid_and_sleep\n"
        f"items = [dict(pids={str(tmp_path)!r}, x=i) for i in range(2)]\n"
        "with Executor(Where(workers=2), tasks=2) as ex:\n"
        "    ex.map(write_pid_and_sleep, items)\n"
    )
    root = Path(__file__).resolve().parents[2]
    env = dict(
        os.environ, PYTHONPATH=os.pathsep.join([str(root), os.environ.get("PYTHONPATH", "")])
    )
    parent = subprocess.Popen([sys.executable, "-c", code], env=env, start_new_session=True)
    try:
        deadline = time.monotonic() + 60.0
        while len(list(tmp_path.iterdir())) < 2 and time.monotonic() < deadline:
            time.sleep(0.1)
        pids = [int(p.name) for p in tmp_path.iterdir()]
        assert len(pids) == 2, "the workers did not start"
        parent.send_signal(how)
        parent.wait(timeout=30)
        deadline = time.monotonic() + 10 * PARENT_POLL_S + 5.0
        alive = pids
        while alive and time.monotonic() < deadline:
            time.sleep(0.1)
            alive = [p for p in pids if _running(p)]
        assert alive == [], f"workers {alive} outlived their parent"
    finally:
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(parent.pid, signal.SIGKILL)


def _running(pid: int) -> bool:
    """Whether ``pid`` is a live process (not a zombie)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False
