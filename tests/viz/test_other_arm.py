"""The 3D view of another arm: drawn from its own table (fk_all's frames, the first row's d, no
pedestal or gripper), and ``labkit view --arm NAME|FILE`` in a subprocess."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from labkit.cli import main
from labkit.errors import ConfigurationError, ShapeError
from labkit.kinematics import SEED_ARM, SerialArm, models, rot_x, trans
from labkit.viz import frame_poses, scene_paths, show_arm, static_visualizer
from labkit.viz.geometry import arm_parts, has_rig_parts, n_frames
from tests.viz.test_static import commands_in, transform_of

RIG_PARTS = ("palm", "marker", "finger", "pedestal")


def _arms():
    prismatic = SerialArm.from_dh(
        [
            dict(a=0.0, alpha=0.0, d=0.3),
            dict(a=0.1, alpha=-np.pi / 2, d=0.05, joint="P"),
            dict(a=0.2, alpha=np.pi / 2, d=0.1, offset=0.4),
        ],
        convention="standard",
        base=trans(0.1, 0.0, 0.2) @ rot_x(0.3),
        tool=trans(z=0.08),
        q_min=[-2.0, 0.0, -2.0],
        q_max=[2.0, 0.25, 2.0],
        name="rpr",
    )
    return [models.get(n) for n in ("puma560", "ur5", "panda", "irb120")] + [prismatic]


def _ends_and_centres(arm, q) -> np.ndarray:
    """World points of every solid: both ends of each tube and each solid's centre."""
    T = frame_poses(q, arm)
    pts = []
    for p in arm_parts(arm):
        T_w = T[p.frame] @ p.T_LP
        half = p.size[0] / 2
        for z in (-half, 0.0, half):
            pts.append((T_w @ [0.0, 0.0, z, 1.0])[:3])
    return np.array(pts)


@pytest.mark.parametrize("arm", _arms(), ids=lambda a: a.name)
def test_solids_join_every_frame_of_fk_all(arm):
    # each DH frame's origin is the end or the centre of a solid: the tubes run along the table
    for q in arm.random_joints(3, seed=2):
        pts = _ends_and_centres(arm, q)
        for k, T in enumerate(arm.fk_all(q)[1:], start=1):
            gap = np.linalg.norm(pts - T[:3, 3], axis=1).min()
            assert gap < 1e-9, (arm.name, k, gap)
        assert np.allclose(frame_poses(q, arm)[:-1], arm.fk_all(q))
        assert np.allclose(frame_poses(q, arm)[-1], arm.fk_tool(q))


def test_first_rows_d_is_drawn_and_no_rig_parts():
    arm = SerialArm.from_dh([dict(a=0.0, alpha=0.0, d=0.3), dict(a=0.4, alpha=0.0, d=0.0)])
    parts = arm_parts(arm)
    assert not has_rig_parts(arm) and n_frames(arm) == 4
    assert any(p.frame == 0 and np.isclose(p.size[0], 0.3) for p in parts)
    assert not any(p.name.startswith(RIG_PARTS) for p in parts)
    # nothing below frame 0: no pedestal
    assert min(_ends_and_centres(arm, np.zeros(2))[:, 2]) > -0.05
    with pytest.raises(ConfigurationError, match="no pedestal"):
        arm_parts(arm, pedestal=True)
    with pytest.raises(ConfigurationError, match="no hand"):
        arm_parts(arm, hand=True)


def test_show_arm_of_a_7r_arm_poses_its_frames():
    panda = models.get("panda")
    q = panda.random_joints(1, seed=5)[0]
    vis = static_visualizer()
    show_arm(vis, q, panda)
    paths = scene_paths(vis)
    assert "/meshcat/arm/frame8/triad" in paths and "/meshcat/arm/frame9" not in paths
    assert not any(p.split("/")[-1].startswith(RIG_PARTS) for p in paths)
    with pytest.raises(ShapeError, match="panda has 7 joints"):
        show_arm(static_visualizer(), q[:6], panda)
    # the seed arm keeps its pedestal and hand
    seed_paths = scene_paths(_seed_vis())
    assert any("pedestal" in p for p in seed_paths) and any("palm" in p for p in seed_paths)


def _seed_vis():
    vis = static_visualizer()
    show_arm(vis, np.zeros(6), SEED_ARM)
    return vis


# -- labkit view --arm, in a subprocess ----------------------------------------------------------
def _view(*args, cwd):
    return subprocess.run(
        [sys.executable, "-m", "labkit.cli", "view", *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=300,
    )


def test_view_a_model_exports_its_own_arm(tmp_path):
    out = tmp_path / "puma.html"
    run = _view(
        "--arm",
        "puma560",
        "--q",
        "0",
        "-30",
        "60",
        "0",
        "45",
        "0",
        "--deg",
        "--export",
        str(out),
        cwd=tmp_path,
    )
    assert run.returncode == 0, run.stderr
    assert "puma560 (6 joints)" in run.stdout
    cmds = commands_in(out.read_text())
    paths = {c["path"] for c in cmds}
    assert not any(p.split("/")[-1].startswith(RIG_PARTS) for p in paths)
    q = np.radians([0.0, -30.0, 60.0, 0.0, 45.0, 0.0])
    puma = models.get("puma560")
    assert np.allclose(transform_of(cmds, "/meshcat/arm/frame6"), puma.fk(q), atol=1e-9)


@pytest.mark.parametrize("suffix", [".json", ".yaml"])
def test_view_an_arm_file(tmp_path, suffix, capsys):
    spec = models.get("ur5").to_dict()
    spec["name"] = "my_arm"
    path = tmp_path / f"my_arm{suffix}"
    if suffix == ".json":
        path.write_text(json.dumps(spec))
    else:
        import yaml

        path.write_text(yaml.safe_dump(spec))
    out = tmp_path / "mine.html"
    assert main(["view", "--arm", str(path), "--export", str(out)]) == 0
    assert "my_arm (6 joints)" in capsys.readouterr().out and out.exists()


def test_view_an_unknown_arm_is_one_error_line_in_a_subprocess(tmp_path):
    run = _view("--arm", "pumaa", "--export", str(tmp_path / "x.html"), cwd=tmp_path)
    assert run.returncode == 2
    assert run.stderr.startswith("labkit view: error: unknown arm 'pumaa': not a model (seed, ")
    assert len(run.stderr.strip().splitlines()) == 1 and not (tmp_path / "x.html").exists()


@pytest.mark.parametrize(
    "args, message",
    [
        (("--arm", "missing.yaml"), "argument --arm: no such file: missing.yaml"),
        (("--arm", "bad.json"), "argument --arm: bad.json:"),
        (("--arm", "ur5", "--q", "0", "0"), "argument --q: ur5 has 6 joints, got 2 values"),
        (("--arm", "ur5", "--bench"), "--arm shows another arm alone"),
    ],
)
def test_view_bad_arm_is_one_error_line(tmp_path, monkeypatch, capsys, args, message):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "bad.json").write_text(json.dumps({"rows": [{"a": 0.1, "alpha": "x", "d": 0}]}))
    assert main(["view", *args, "--export", str(tmp_path / "x.html")]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("labkit view: error: ") and message in lines[0]
    assert not (tmp_path / "x.html").exists()
