"""The kit finds its assets from the source checkout (editable install) and from an installed
wheel.
"""

from __future__ import annotations

import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

import labkit
from labkit._assets import asset_path, assets_dir
from labkit.kinematics.urdf import SEED_ARM_URDF

REPO = Path(labkit.__file__).resolve().parents[1]
URDF_IN_WHEEL = "labkit/assets/" + "/".join(SEED_ARM_URDF)


def test_assets_found_in_the_checkout():
    assert assets_dir() == REPO / "assets"
    assert asset_path(*SEED_ARM_URDF).is_file()
    assert (assets_dir() / "README.md").is_file()


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("wheel")
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            str(REPO),
            "--no-deps",
            "--no-build-isolation",
            "-q",
            "-w",
            str(out),
        ],
        check=True,
        capture_output=True,
        timeout=120,
    )
    (whl,) = out.glob("labkit-*.whl")
    return whl


@pytest.mark.slow
def test_wheel_carries_the_assets(wheel):
    with zipfile.ZipFile(wheel) as z:
        names = set(z.namelist())
        assert URDF_IN_WHEEL in names
        assert "labkit/assets/README.md" in names
        assert "labkit/kinematics/urdf.py" in names
        assert z.read(URDF_IN_WHEEL) == asset_path(*SEED_ARM_URDF).read_bytes()
        assert not any(n.endswith((".nbi", ".nbc")) or "__pycache__" in n for n in names)


@pytest.mark.slow
def test_installed_wheel_resolves_its_own_assets(wheel, tmp_path):
    site = tmp_path / "site"
    with zipfile.ZipFile(wheel) as z:
        z.extractall(site)
    env = dict(os.environ, PYTHONPATH=str(site))
    code = (
        "import labkit, labkit._assets as a; "
        "print(labkit.__file__); print(a.assets_dir()); print(a.asset_path(*%r).is_file())"
        % (SEED_ARM_URDF,)
    )
    run = subprocess.run(
        [sys.executable, "-c", code],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        check=True,
        timeout=60,
    )
    package_file, found, exists = run.stdout.split()
    assert Path(package_file).resolve().is_relative_to(site.resolve())  # not the checkout
    assert Path(found).resolve() == (site / "labkit" / "assets").resolve()
    assert exists == "True"
