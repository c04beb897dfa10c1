"""PyBullet's C banners never reach stdout (file descriptor 1): a --json document stays alone."""

import os
import subprocess
import sys

import pytest

from labkit.sim import client


def _run(code: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)


def test_importing_and_connecting_print_nothing_on_stdout():
    r = _run(
        "import labkit.sim.client as c\n"
        "for _ in range(2):\n"
        "    c.Simulation().close()\n"
        "print('only this')\n"
    )
    assert r.returncode == 0, r.stderr
    assert r.stdout == "only this\n"
    # nor on stderr: a terminal and a notebook show neither banner
    assert "pybullet build time" not in r.stderr and "argv[0]=" not in r.stderr


def test_the_probe_sees_pybullets_banner_on_stdout_without_the_redirection():
    r = _run("from pybullet_utils import bullet_client\nbullet_client.BulletClient().disconnect()")
    assert r.returncode == 0, r.stderr
    assert "argv[0]=" in r.stdout


def test_the_banners_are_thrown_away_and_the_streams_restored(capfd):
    with client.quiet_c_output():
        os.write(1, b"argv[0]=\n")
        os.write(2, b"pybullet build time\n")
    os.write(1, b"after\n")
    os.write(2, b"and on stderr\n")
    out, err = capfd.readouterr()
    assert out == "after\n" and err == "and on stderr\n"


@pytest.mark.slow
def test_a_notebook_shows_no_banner(monkeypatch):
    """In a real Jupyter kernel, which forwards what reaches fds 1 and 2 to the cells' outputs
    (a thread does it, a moment later: the cells give it time). ipykernel does not watch the fds
    of a kernel started under pytest (it looks for PYTEST_CURRENT_TEST): this one is started as a
    student's would be."""
    import nbformat
    from nbclient import NotebookClient

    monkeypatch.delenv("PYTEST_CURRENT_TEST", raising=False)
    nb = nbformat.v4.new_notebook()
    nb.cells = [
        nbformat.v4.new_code_cell(
            "import os, time\nos.write(2, b'fd 2 is shown\\n')\n"
            "from labkit.sim.client import Simulation\nSimulation().close()\ntime.sleep(0.5)"
        ),
        nbformat.v4.new_code_cell("time.sleep(0.5)\nprint('done')"),
    ]
    NotebookClient(nb, timeout=120, kernel_name="python3").execute()
    texts = "".join(o.get("text", "") for c in nb.cells for o in c.outputs)
    assert texts == "fd 2 is shown\ndone\n", [c.outputs for c in nb.cells]
