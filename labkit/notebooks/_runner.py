"""The child process of ``labkit grade``: run one notebook in a fresh kernel, cell by cell.

Invoked as ``python -m labkit.notebooks._runner NOTEBOOK LOG DEADLINE_S KERNEL_PID_FILE``. The
checks the notebook calls append their results to ``$LABKIT_CHECK_RESULTS`` (set by the parent);
this process writes a JSON log of what happened to the cells (errors, time-out, a dead kernel).
Every cell runs even after an error (a failing check raises), and the whole run must end within
``DEADLINE_S`` seconds: each cell gets the time that is left, and a cell that overruns is
interrupted and the kernel shut down by nbclient.
"""

from __future__ import annotations

import json
import sys
import time


def run(notebook: str, log: str, deadline_s: float, pid_file: str) -> int:
    import nbformat
    from nbclient import NotebookClient
    from nbclient.exceptions import CellTimeoutError, DeadKernelError

    t0 = time.monotonic()
    nb = nbformat.read(notebook, as_version=4)
    client = NotebookClient(
        nb,
        timeout=max(1, int(deadline_s)),
        kernel_name="python3",
        allow_errors=True,
        resources={"metadata": {"path": str(__import__("pathlib").Path(notebook).parent)}},
    )
    record = {"errors": [], "timed_out": False, "dead_kernel": False, "cells_run": 0}
    try:
        with client.setup_kernel():
            pid = getattr(client.km.provisioner, "pid", None) if client.km.provisioner else None
            if pid:
                with open(pid_file, "w") as fh:
                    fh.write(str(pid))
            for index, cell in enumerate(nb.cells):
                if cell.cell_type != "code":
                    continue
                left = deadline_s - (time.monotonic() - t0)
                if left <= 0:
                    record["timed_out"] = True
                    break
                client.timeout = max(1, int(left))
                try:
                    client.execute_cell(cell, index)
                except CellTimeoutError:
                    record["timed_out"] = True
                    break
                except DeadKernelError:
                    record["dead_kernel"] = True
                    break
                record["cells_run"] += 1
                for out in cell.get("outputs", []):
                    if out.get("output_type") == "error":
                        record["errors"].append(
                            {
                                "cell": index,
                                "ename": out.get("ename", ""),
                                "evalue": str(out.get("evalue", ""))[:300],
                            }
                        )
    except DeadKernelError:
        record["dead_kernel"] = True
    except RuntimeError as exc:  # kernel did not start
        record["errors"].append({"cell": None, "ename": "KernelError", "evalue": str(exc)[:300]})
    record["elapsed_s"] = time.monotonic() - t0
    with open(log, "w", encoding="utf-8") as fh:
        json.dump(record, fh)
    return 0


if __name__ == "__main__":
    sys.exit(run(sys.argv[1], sys.argv[2], float(sys.argv[3]), sys.argv[4]))
