"""The kernel launcher of ``labkit grade``: a Python kernel with a memory limit.

Run as ``python -m labkit.notebooks._kernel MEMORY_MB -f CONNECTION_FILE`` (the ``argv`` of the
kernelspec the grader writes for each run). It caps the address space of the process with
``resource.setrlimit(RLIMIT_AS)`` -- an allocation past the cap raises :class:`MemoryError` in
the student's cell instead of taking the grading machine down -- sets what a headless kernel
needs (matplotlib's Agg backend, static 3D views, no terminal output: what a cell prints
reaches the grader through the kernel's messages), and replaces itself with ``ipykernel``: the
limit holds for the kernel and everything it starts.
"""

from __future__ import annotations

import os
import resource
import sys

#: Environment of every grading kernel: no display, no viewer server, no result file of the
#: checks (the grader does not read it).
KERNEL_ENV = {"MPLBACKEND": "Agg", "LABKIT_VIEWER": "static"}
DROPPED_ENV = ("LABKIT_CHECK_RESULTS",)


def main(argv: list[str]) -> None:
    memory_mb = int(argv[0])
    if memory_mb > 0:
        cap = memory_mb * 1024 * 1024
        resource.setrlimit(resource.RLIMIT_AS, (cap, cap))
    os.environ.update(KERNEL_ENV)
    for name in DROPPED_ENV:
        os.environ.pop(name, None)
    quiet = os.open(os.devnull, os.O_WRONLY)  # ipykernel's log lines, C-level banners
    os.dup2(quiet, 1)
    os.dup2(quiet, 2)
    os.execv(sys.executable, [sys.executable, "-m", "ipykernel_launcher", *argv[1:]])


if __name__ == "__main__":
    main(sys.argv[1:])
