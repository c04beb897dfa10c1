"""Bad invocations of every ``labkit`` sub-command: each ends in one clean line, never a traceback.

Each row of :data:`CASES` is run as ``python -m labkit ARGS`` in an empty scratch directory and
must exit with its status (2: a usage error or bad input), print exactly one non-empty line on
stderr and no ``Traceback``, leave the scratch directory empty, and leave the inputs it was
given untouched. The rows stop at argument or input validation, so they are cheap; they run a
few at a time in threads (subprocesses), and a row that does not end within
:data:`HANG_S` counts as a hang.

``python tests/test_cli_fuzz.py`` prints the tally the README's reliability section quotes.
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import subprocess
import sys
import zipfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

pytestmark = [pytest.mark.slow]

ROOT = Path(__file__).resolve().parents[1]
#: Seconds after which a row counts as hung (each should end in about a second).
HANG_S = 120
#: Rows run at once (subprocesses; the machine has few cores).
PARALLEL = 3

# -- the table: (arguments with {PLACEHOLDERS}, expected exit status) ---------------------------
# Placeholders name fixture paths (see _make_inputs): FILE (a text file), DIR (a directory),
# EMPTY (an empty file), GARBAGE (random bytes), NPY, WRONGKEYS, NOMETA, BADMETA, LISTMETA,
# BADSHAPE, NANREC, ZIPTXT (recordings that are not), NB_* (notebooks that are not), BADSRC (a
# notebooks directory with a broken notebook), CWD (the row's scratch directory).
_BAD_NUMBERS = ["nan", "inf", "-inf", "1e999", "abc", "''"]
_SIX_ZEROS = "0 0 0 0 0 0"


def _six(bad: str) -> str:
    return f"0 0 {bad} 0 0 0"


CASES: list[tuple[str, int]] = [
    # top level
    ("nosuchcommand", 2),
    ("--nosuch", 2),
    ("--debug=1 arm", 2),
    ("--version=1", 2),
    # arm
    ("arm --json=yes", 2),
    ("arm --nosuch", 2),
    ("arm extra", 2),
    # fk
    ("fk", 2),
    ("fk 0 0 0 0 0", 2),
    ("fk 0 0 0 0 0 0 0", 2),
    *[(f"fk {_six(b)}", 2) for b in _BAD_NUMBERS],
    ("fk 0 0 0 0 0 -nan", 2),
    ("fk 0x10 0 0 0 0 0", 2),
    ("fk 1,2 0 0 0 0 0", 2),
    (f"fk --deg {_six('nan')}", 2),
    (f"fk --tool {_six('inf')}", 2),
    (f"fk --deg=1 {_SIX_ZEROS}", 2),
    (f"fk --tool=1 {_SIX_ZEROS}", 2),
    # ik
    ("ik", 2),
    ("ik 0 0 0", 2),
    *[(f"ik {_six(b)}", 2) for b in _BAD_NUMBERS],
    (f"ik --json {_six('nan')}", 2),
    (f"ik --deg {_six('-inf')}", 2),
    (f"ik --json=1 {_SIX_ZEROS}", 2),
    (f"ik --deg=x {_SIX_ZEROS}", 2),
    # urdf
    ("urdf --out", 2),
    ("urdf --out ''", 2),
    ("urdf --out {DIR}", 2),
    ("urdf --out {FILE}/x.urdf", 2),
    ("urdf --out {FILE}/deeper/x.urdf", 2),
    ("urdf --out /proc/version/x.urdf", 2),
    ("urdf --out /sys/x.urdf", 2),
    ("urdf --out /proc/x.urdf", 2),
    ("urdf extra", 2),
    ("urdf --arm", 2),
    ("urdf --arm nosucharm --out {CWD}/x.urdf", 2),
    ("urdf --arm '' --out {CWD}/x.urdf", 2),
    ("urdf --arm {DIR} --out {CWD}/x.urdf", 2),
    ("urdf --arm {GARBAGE} --out {CWD}/x.urdf", 2),
    ("urdf --arm {CWD}/missing.yaml --out {CWD}/x.urdf", 2),
    # paper-check
    ("paper-check --markdown", 2),
    ("paper-check --markdown ''", 2),
    ("paper-check --markdown {DIR}", 2),
    ("paper-check --markdown {FILE}/errata.md", 2),
    ("paper-check --markdown /sys/errata.md", 2),
    ("paper-check --json --markdown /proc/version/e.md", 2),
    ("paper-check --json=1", 2),
    # servo: counts and seed
    ("servo --starts 0", 2),
    ("servo --starts -1", 2),
    ("servo --starts 2.7", 2),
    ("servo --starts 3.0", 2),
    ("servo --starts 1e3", 2),
    ("servo --starts nan", 2),
    ("servo --starts ''", 2),
    ("servo --starts 1000000000", 2),
    ("servo --starts 99999999999999999999999999999", 2),
    ("servo --seed -1", 2),
    ("servo --seed 2.7", 2),
    ("servo --seed nan", 2),
    ("servo --seed abc", 2),
    ("servo --seed 1e3", 2),
    ("servo --seed 18446744073709551616", 2),
    ("servo --seed", 2),
    # servo: choices
    ("servo --law nosuch", 2),
    ("servo --configuration sideways", 2),
    ("servo --depth guessed", 2),
    # servo: numbers
    ("servo --gain 0", 2),
    ("servo --gain -1", 2),
    ("servo --gain nan", 2),
    ("servo --gain inf", 2),
    ("servo --focal-error -1", 2),
    ("servo --focal-error -2", 2),
    ("servo --focal-error nan", 2),
    ("servo --focal-error inf", 2),
    ("servo --principal-point-error nan", 2),
    ("servo --principal-point-error -inf", 2),
    ("servo --depth-error 0", 2),
    ("servo --depth-error -2", 2),
    ("servo --depth-error nan", 2),
    ("servo --depth-error inf", 2),
    ("servo --pixel-noise -1", 2),
    ("servo --pixel-noise nan", 2),
    ("servo --pixel-noise inf", 2),
    ("servo --extrinsic-error nan 0", 2),
    ("servo --extrinsic-error 0 inf", 2),
    ("servo --extrinsic-error -1 0", 2),
    ("servo --extrinsic-error 0", 2),
    ("servo --drop-rate 1", 2),
    ("servo --drop-rate 2", 2),
    ("servo --drop-rate -0.1", 2),
    ("servo --drop-rate nan", 2),
    ("servo --json=1", 2),
    # servo: the figure path (and a good path beside a bad value writes nothing)
    ("servo --plot {DIR}", 2),
    ("servo --plot {FILE}/x.png", 2),
    ("servo --plot /sys/x.png", 2),
    ("servo --plot /proc/version/x.png", 2),
    ("servo --plot {CWD}/figure.txt", 2),
    ("servo --plot {CWD}/figure", 2),
    ("servo --plot ''", 2),
    ("servo --starts 0 --plot {CWD}/servo.png", 2),
    # view: joints and timeout
    ("view --q nan 0 0 0 0 0", 2),
    ("view --q 0 0 0 0 inf 0", 2),
    ("view --q 0 0 0 0 0", 2),
    ("view --q abc 0 0 0 0 0", 2),
    ("view --to 0 0 0 0 0 nan", 2),
    ("view --to 0 0 0", 2),
    ("view --to 0 0 -inf 0 0 0 --deg", 2),
    ("view --timeout nan", 2),
    ("view --timeout inf", 2),
    ("view --timeout -1", 2),
    ("view --timeout 1e9", 2),
    ("view --timeout abc", 2),
    ("view --timeout ''", 2),
    # view: arms that are not
    ("view --arm nosucharm --export {CWD}/x.html", 2),
    ("view --arm '' --export {CWD}/x.html", 2),
    ("view --arm {DIR} --export {CWD}/x.html", 2),
    ("view --arm {GARBAGE} --export {CWD}/x.html", 2),
    ("view --arm {CWD}/missing.yaml --export {CWD}/x.html", 2),
    ("view --arm ur5 --q 0 0 --export {CWD}/x.html", 2),
    # view: recordings that are not
    ("view --replay {CWD}/missing.npz", 2),
    ("view --replay {EMPTY}", 2),
    ("view --replay {DIR}", 2),
    ("view --replay {GARBAGE}", 2),
    ("view --replay {FILE}", 2),
    ("view --replay {NPY} --export {CWD}/x.html", 2),
    ("view --replay {WRONGKEYS} --export {CWD}/x.html", 2),
    ("view --replay {NOMETA} --export {CWD}/x.html", 2),
    ("view --replay {BADMETA} --export {CWD}/x.html", 2),
    ("view --replay {LISTMETA} --export {CWD}/x.html", 2),
    ("view --replay {ZIPTXT} --export {CWD}/x.html", 2),
    ("view --replay {BADSHAPE} --export {CWD}/x.html", 2),
    ("view --replay {NANREC} --export {CWD}/x.html", 2),
    ("view --replay {WRONGKEYS} --ik-solutions --export {CWD}/x.html", 2),
    ("view --replay {WRONGKEYS} --to 0 0 0 0 0 0 --export {CWD}/x.html", 2),
    ("view --replay {WRONGKEYS}", 2),
    # view: the export path
    ("view --export {CWD}/arm.png", 2),
    ("view --export {CWD}/arm", 2),
    ("view --export {DIR}", 2),
    ("view --export {FILE}/x.html", 2),
    ("view --export /sys/x.html", 2),
    ("view --export /proc/version/x.html", 2),
    ("view --export ''", 2),
    ("view --q nan 0 0 0 0 0 --export {CWD}/x.html", 2),
    ("view --bench=1", 2),
    ("view --no-browser=1", 2),
    ("view --ik-solutions=1", 2),
    ("view --deg=1", 2),
    # exercises
    ("exercises --dest {FILE}", 2),
    ("exercises --dest {FILE}/x", 2),
    ("exercises --dest /sys/exercises", 2),
    ("exercises --dest /proc/version/x", 2),
    ("exercises --check --dest {FILE}", 2),
    ("exercises --source {CWD}/missing --dest {CWD}/ex", 2),
    ("exercises --source {FILE} --dest {CWD}/ex", 2),
    ("exercises --source {BADSRC} --dest {CWD}/ex", 2),
    ("exercises --source ''", 2),
    ("exercises --check=1", 2),
    # grade
    ("grade", 2),
    ("grade {CWD}/missing.ipynb", 2),
    ("grade {EMPTY}", 2),
    ("grade {DIR}", 2),
    ("grade {NB_GARBAGE}", 2),
    ("grade {NB_BINARY}", 2),
    ("grade {NB_LIST}", 2),
    ("grade {NB_NOFORMAT}", 2),
    ("grade {NB_V99}", 2),
    ("grade {NB_GARBAGE} --timeout inf", 2),
    ("grade {NB_GARBAGE} --timeout nan", 2),
    ("grade {NB_GARBAGE} --timeout 0", 2),
    ("grade {NB_GARBAGE} --timeout -1", 2),
    ("grade {NB_GARBAGE} --timeout abc", 2),
    ("grade {NB_GARBAGE} --timeout 1e12", 2),
    ("grade {NB_GARBAGE} --json=1", 2),
    ("grade {NB_GARBAGE} --out {FILE}", 2),
    ("grade {NB_GARBAGE} --out {FILE}/x", 2),
    ("grade {NB_GARBAGE} --out /sys/x", 2),
    ("grade {NB_GARBAGE} --out ''", 2),
    ("grade {NB_GARBAGE} --memory -1", 2),
    ("grade {NB_GARBAGE} --memory 1.5", 2),
    ("grade {NB_GARBAGE} --workers 0", 2),
    ("grade {NB_GARBAGE} --workers abc", 2),
    ("grade {NB_GARBAGE} --scheduler http://10.0.0.5:8787", 2),
    ("grade {NB_GARBAGE} --cluster slurm:4", 2),
    ("grade {NB_GARBAGE} --workers 2 --cluster local:2", 2),
    ("grade {NB_GARBAGE} --notebook 77", 2),
    ("grade {NB_GARBAGE} --notebook ''", 2),
    # pick (labkit.sim.cli)
    ("pick --scenario moon", 2),
    ("pick --seed 2.7", 2),
    ("pick --seed abc", 2),
    ("pick --calibration-poses 2.7", 2),
    ("pick --json=1", 2),
    ("pick --gui=1", 2),
    ("pick --seed -1", 2),
    ("pick --seed nan", 2),
    ("pick --calibration-poses 0", 2),
    ("pick --calibration-poses -1", 2),
    ("pick --calibration-poses 1000000000", 2),
    ("pick --record {DIR}", 2),
    ("pick --record {FILE}/x.npz", 2),
    ("pick --record /sys/x.npz", 2),
    ("pick --processes=1", 2),
    ("pick --processes --scenario greenhouse", 2),
    ("pick --processes --gui", 2),
    ("pick --processes --record {FILE}/x.npz", 2),
    ("pick --kill arm@2", 2),
    ("pick --processes --kill gantry@2", 2),
    ("pick --processes --kill arm", 2),
    ("pick --processes --kill arm@nan", 2),
    ("pick --processes --kill arm@-1", 2),
    ("pick --processes --kill arm@1e9", 2),
    ("pick --processes --kill arm@1 --kill arm@2", 2),
    ("pick --hang arm@2", 2),
    ("pick --hang-timeout 5", 2),
    ("pick --processes --hang sim@2", 2),
    ("pick --processes --hang arm@inf", 2),
    ("pick --processes --hang arm@1 --hang arm@2", 2),
    ("pick --processes --hang arm@1 --kill arm@2", 2),
    ("pick --processes --hang-timeout 0", 2),
    ("pick --processes --hang-timeout nan", 2),
    ("pick --processes --hang-timeout 31", 2),
    ("pick --processes --hang-timeout abc", 2),
    ("pick --trace {CWD}/t.jsonl", 2),
    ("pick --processes --trace {DIR}", 2),
    ("pick --processes --trace {CWD}/t.txt", 2),
    ("pick --bus-port 7000", 2),
    ("pick --processes --bus-port 80", 2),
    ("pick --processes --bus-port 65535", 2),
    # bus (labkit.bus.cli)
    ("bus echo", 2),
    ("bus echo labkit/**", 2),
    ("bus echo labkit//x --port 7000", 2),
    ("bus echo labkit/** --port 80", 2),
    ("bus echo labkit/** --port 7000 --count 0", 2),
    ("bus echo labkit/** --port 7000 --timeout nan", 2),
    ("bus timeline", 2),
    ("bus timeline {FILE} --out {CWD}/t.png", 2),
    ("bus timeline {GARBAGE} --out {CWD}/t.png", 2),
    ("bus timeline {EMPTY} --out {CWD}/t.png", 2),
    ("bus timeline {FILE} --out {DIR}", 2),
    ("bus timeline {FILE} --out {CWD}/t.txt", 2),
    ("bus timeline {FILE} --out {CWD}/t.png --from 2.5", 2),
    ("bus nosuch", 2),
    # map, localise (labkit.sim.row.cli)
    ("map", 2),
    ("map --out {FILE}", 2),
    ("map --out {FILE}/x", 2),
    ("map --out /sys/map", 2),
    ("map --out {CWD}/m --seed -1", 2),
    ("map --out {CWD}/m --seed 2.7", 2),
    ("map --out {CWD}/m --rows 0", 2),
    ("map --out {CWD}/m --rows 1000", 2),
    ("map --out {CWD}/m --length 0.5", 2),
    ("map --out {CWD}/m --length nan", 2),
    ("map --out {CWD}/m --json=1", 2),
    ("localise", 2),
    ("localise --map {CWD}/missing", 2),
    ("localise --map {FILE}", 2),
    ("localise --map {DIR}", 2),
    ("localise --map {DIR} --seed -1", 2),
    ("localise --map {DIR} --particles 0", 2),
    ("localise --map {DIR} --particles 1e9", 2),
    ("localise --map {DIR} --path -1", 2),
    ("localise --map {DIR} --global=1", 2),
    ("localise --map {DIR} --json=1", 2),
    # row (labkit.sim.row.cli)
    ("row --seed -1", 2),
    ("row --seed 2.7", 2),
    ("row --rows 0", 2),
    ("row --rows 1000", 2),
    ("row --length 0.5", 2),
    ("row --length nan", 2),
    ("row --people -1", 2),
    ("row --people 1e9", 2),
    ("row --map {CWD}/missing", 2),
    ("row --map {FILE}", 2),
    ("row --record /sys/row.npz", 2),
    ("row --record {FILE}/x.npz", 2),
    ("row --json=1", 2),
    ("row --processes=1", 2),
    ("row --kill mobile@2", 2),
    ("row --trace {CWD}/t.jsonl", 2),
    ("row --processes --kill gantry@2", 2),
    ("row --processes --kill mobile@nan", 2),
    ("row --processes --record /sys/r.npz", 2),
    ("row --processes --kill coordinator@nan", 2),
    ("row --processes --bus-port 1", 2),
    ("row --processes --trace /sys/t.jsonl", 2),
    # experiment (labkit.experiment.cli)
    ("experiment --scenario greenhouse", 2),
    ("experiment --trials 2.7", 2),
    ("experiment --workers abc", 2),
    ("experiment --clutter 1.5", 2),
    ("experiment --json=1", 2),
    ("experiment --closed-loop=1", 2),
    ("experiment --no-progress=1", 2),
    ("experiment --trials 0", 2),
    ("experiment --trials -1", 2),
    ("experiment --trials 1000000000", 2),
    ("experiment --workers 0", 2),
    ("experiment --workers 1000000", 2),
    ("experiment --scheduler tcp://10.0.0.5:99999", 2),
    ("experiment --scheduler ''", 2),
    ("experiment --cluster local:0", 2),
    ("experiment --cluster local", 2),
    ("experiment --scheduler 10.0.0.5 --cluster local:2", 2),
    ("experiment --seed -1", 2),
    ("experiment --calibration-poses 0", 2),
    ("experiment --table1-trials -1", 2),
    ("experiment --out {FILE}", 2),
    ("experiment --out {FILE}/x", 2),
    ("experiment --out /sys/x", 2),
    ("experiment --pixel-noise nan", 2),
    ("experiment --calib-mm inf", 2),
    ("experiment --calib-deg -inf", 2),
    ("experiment --focal-error nan", 2),
    ("experiment --clutter -1", 2),
    ("experiment --colour-shift nan", 2),
    ("experiment --dropped-frames 1", 2),
    ("experiment --dropped-frames nan", 2),
    # sweep (labkit.experiment.cli)
    ("sweep", 2),
    ("sweep --fault gravity --levels 1", 2),
    ("sweep --fault calib-deg --levels abc", 2),
    ("sweep --fault calib-deg --levels 1 --loop sideways", 2),
    ("sweep --fault calib-deg --levels 1 --trials 2.7", 2),
    ("sweep --fault calib-deg --levels 1 --no-progress=1", 2),
    ("sweep --fault calib-deg --levels nan", 2),
    ("sweep --fault calib-deg --levels 0 inf", 2),
    ("sweep --fault calib-deg --levels 1 --trials 0", 2),
    ("sweep --fault calib-deg --levels 1 --trials 1000000000", 2),
    ("sweep --fault calib-deg --levels 1 --workers 0", 2),
    ("sweep --fault calib-deg --levels 1 --scheduler ftp://host:21", 2),
    ("sweep --fault calib-deg --levels 1 --cluster local:two", 2),
    ("sweep --fault calib-deg --levels 1 --seed -1", 2),
    ("sweep --fault calib-deg --levels 1 --out {FILE}", 2),
    ("sweep --fault calib-deg --levels 1 --out /sys/x", 2),
]

ACTIVE = CASES


# -- the inputs ---------------------------------------------------------------------------------
def _npz(path: Path, **arrays) -> str:
    np.savez(path, **arrays)
    return str(path)


def _make_inputs(d: Path) -> dict[str, str]:
    rng = np.random.default_rng(0)
    d.mkdir(parents=True, exist_ok=True)
    (d / "adir").mkdir()
    (d / "afile.txt").write_text("a file, not a directory\n")
    (d / "empty.npz").write_bytes(b"")
    (d / "garbage.bin").write_bytes(rng.integers(0, 256, 4096, dtype=np.uint8).tobytes())
    np.save(d / "array.npy", np.zeros(3))
    n = 4
    good = dict(
        t=np.arange(n) / 30.0,
        q=np.zeros((n, 6)),
        fingers=np.zeros((n, 2)),
        items=np.zeros((n, 0, 4, 4)),
    )
    with zipfile.ZipFile(d / "text.zip", "w") as z:
        z.writestr("hello.txt", "not an array")
    nb_dir = d / "badsrc"
    nb_dir.mkdir()
    (nb_dir / "01_broken.ipynb").write_text("{ not json")
    paths = {
        "DIR": str(d / "adir"),
        "FILE": str(d / "afile.txt"),
        "EMPTY": str(d / "empty.npz"),
        "GARBAGE": str(d / "garbage.bin"),
        "NPY": str(d / "array.npy"),
        "ZIPTXT": str(d / "text.zip"),
        "WRONGKEYS": _npz(d / "wrongkeys.npz", a=np.zeros(3), b=np.ones(2)),
        "NOMETA": _npz(d / "nometa.npz", **good),
        "BADMETA": _npz(d / "badmeta.npz", **good, meta=json.dumps({})[:-1]),
        "LISTMETA": _npz(d / "listmeta.npz", **good, meta=json.dumps([1, 2])),
        "BADSHAPE": _npz(d / "badshape.npz", **dict(good, q=np.zeros((n, 5))), meta=json.dumps({})),
        "NANREC": _npz(
            d / "nanrec.npz", **dict(good, q=np.full((n, 6), np.nan)), meta=json.dumps({})
        ),
        "BADSRC": str(nb_dir),
    }
    notebooks = {
        "NB_GARBAGE": "{",
        "NB_LIST": "[1, 2]",
        "NB_NOFORMAT": json.dumps({"cells": [], "metadata": {}}),
        "NB_V99": json.dumps({"nbformat": 99, "nbformat_minor": 0, "cells": [], "metadata": {}}),
    }
    for key, text in notebooks.items():
        (d / f"{key.lower()}.ipynb").write_text(text)
        paths[key] = str(d / f"{key.lower()}.ipynb")
    (d / "nb_binary.ipynb").write_bytes(b"\x89PNG\r\n\x1a\n\x00\xff")
    paths["NB_BINARY"] = str(d / "nb_binary.ipynb")
    return paths


def _snapshot(d: Path) -> dict[str, tuple[int, int]]:
    return {
        str(p.relative_to(d)): (p.stat().st_size, p.stat().st_mtime_ns)
        for p in sorted(d.rglob("*"))
    }


def _run_case(args: str, inputs: dict[str, str], scratch: Path) -> dict:
    cwd = scratch / f"case{abs(hash(args))}"
    cwd.mkdir(parents=True, exist_ok=True)
    argv = [a.format(CWD=cwd, **inputs) for a in shlex.split(args)]
    env = dict(os.environ, MPLBACKEND="Agg")
    try:
        out = subprocess.run(
            [sys.executable, "-m", "labkit", *argv],
            cwd=cwd,
            env=env,
            capture_output=True,
            text=True,
            timeout=HANG_S,
        )
    except subprocess.TimeoutExpired:
        return dict(hung=True, argv=argv)
    left = sorted(p.name for p in cwd.iterdir())
    return dict(
        hung=False, argv=argv, status=out.returncode, stderr=out.stderr, stdout=out.stdout,
        left=left,
    )  # fmt: skip


def run_all(cases, root: Path) -> tuple[dict[str, dict], bool]:
    """Run ``cases`` (rows of :data:`CASES`) under ``root``; their outcomes, and whether the
    inputs and the committed assets were left untouched."""
    inputs = _make_inputs(root / "inputs")
    before = _snapshot(root / "inputs")
    urdf = ROOT / "assets" / "arm" / "seed_arm.urdf"
    urdf_before = urdf.stat().st_mtime_ns
    with ThreadPoolExecutor(PARALLEL) as pool:
        outs = pool.map(lambda c: _run_case(c[0], inputs, root / "scratch"), cases)
        results = {args: out for (args, _), out in zip(cases, outs)}
    untouched = _snapshot(root / "inputs") == before and urdf.stat().st_mtime_ns == urdf_before
    return results, untouched


def verdict(out: dict, status: int) -> str | None:
    """What is wrong with one row's outcome (None: a clean error)."""
    if out["hung"]:
        return f"hung (no answer in {HANG_S} s)"
    if "Traceback" in out["stderr"]:
        return "traceback on stderr:\n" + out["stderr"]
    lines = [line for line in out["stderr"].splitlines() if line.strip()]
    if len(lines) != 1 or out["stderr"].count("\n") > 1:
        return f"expected one line on stderr, got {len(lines)}:\n{out['stderr']}"
    if out["status"] != status:
        return f"exit status {out['status']}, expected {status}: {lines[0]}"
    if not lines[0].startswith("labkit"):
        return f"the error line does not name the command: {lines[0]}"
    if out["left"]:
        return f"wrote {out['left']} although it refused to run"
    return None


@pytest.fixture(scope="module")
def outcomes(tmp_path_factory):
    results, untouched = run_all(ACTIVE, tmp_path_factory.mktemp("fuzz"))
    return results, untouched


@pytest.mark.parametrize("args,status", CASES, ids=[a for a, _ in CASES])
def test_bad_invocation_is_one_clean_line(args, status, outcomes):
    results, _ = outcomes
    problem = verdict(results[args], status)
    assert problem is None, f"labkit {args}: {problem}"


def test_inputs_and_assets_untouched(outcomes):
    assert outcomes[1], "a refused invocation changed its inputs or assets/arm/seed_arm.urdf"


def _sub_parsers() -> dict[str, argparse.ArgumentParser]:
    from labkit.cli import build_parser

    parser = build_parser()
    (action,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    return dict(action.choices)


def test_the_table_covers_every_sub_command_and_option():
    assert len(CASES) >= 150 and len(set(a for a, _ in CASES)) == len(CASES)
    for name, sub in _sub_parsers().items():
        rows = [shlex.split(a) for a, _ in CASES if shlex.split(a)[0] == name]
        assert rows, f"no row for `labkit {name}`"
        for action in sub._actions:
            if isinstance(action, argparse._HelpAction):
                continue
            if action.option_strings:
                opt = action.option_strings[0]
                hit = any(w == opt or w.startswith(opt + "=") for r in rows for w in r)
            else:  # a positional: some row passes a bad value for it, or none at all
                hit = any(len(r) > 1 for r in rows) or any(r == [name] for r in rows)
            assert hit, f"no row gives `labkit {name}` a bad {action.option_strings or action.dest}"


def tally(results: dict[str, dict]) -> dict[str, int]:
    """The counts the README quotes: rows tried, clean errors, tracebacks, hangs."""
    status = dict(CASES)
    return dict(
        tried=len(results),
        clean=sum(verdict(out, status[a]) is None for a, out in results.items()),
        tracebacks=sum(not o["hung"] and "Traceback" in o["stderr"] for o in results.values()),
        hangs=sum(o["hung"] for o in results.values()),
    )


if __name__ == "__main__":  # pragma: no cover - `python tests/test_cli_fuzz.py`
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        res, untouched = run_all(ACTIVE, Path(tmp))
    for args, out in res.items():
        problem = verdict(out, dict(CASES)[args])
        if problem:
            print(f"labkit {args}: {problem}")
    t = tally(res)
    print(
        f"{t['tried']} bad invocations: "
        f"{t['clean']} clean one-line errors, {t['tracebacks']} tracebacks, {t['hangs']} hangs; "
        f"inputs untouched: {untouched}"
    )
