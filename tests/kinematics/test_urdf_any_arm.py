"""The URDF of any SerialArm: PyBullet's link frames are ``fk_all``'s DH frames, for every model,
both conventions, prismatic joints, a base and a tool."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pybullet
import pytest
from pybullet_utils.bullet_client import BulletClient

from labkit.errors import ConfigurationError
from labkit.kinematics import SEED_ARM, SerialArm, models, rot_x, rot_z, trans
from labkit.kinematics.rotations import matrix_from_quat_xyzw
from labkit.kinematics.urdf import link_specs, urdf_from_arm

#: The models other than the seed arm (whose own URDF is tests/kinematics/test_urdf.py's).
MODEL_NAMES = ("puma560", "ur5", "panda", "irb120", "irb140")
N_RANDOM = 10
#: PyBullet reports link poses in single precision (see test_urdf.py): positions of arms up to
#: about 1.5 m from the base to about float32's half-ulp there, rotations to about 1e-6.
POS_TOL = 3e-7
ROT_TOL = 3e-6

BASE = trans(0.2, -0.1, 0.05) @ rot_z(0.7) @ rot_x(0.2)
TOOL = trans(0.0, 0.02, 0.11) @ rot_x(np.pi / 2)
H = np.pi / 2


def _rppr(convention):
    """A 4-joint arm with two prismatic joints, a theta on one of them, offsets everywhere."""
    return SerialArm.from_dh(
        [
            dict(a=0.0, alpha=0.0, d=0.25, offset=0.3),
            dict(a=0.05, alpha=-H, d=0.1, offset=0.05, joint="P", theta=0.4),
            dict(a=0.02, alpha=H, d=0.0, offset=-0.02, joint="P"),
            dict(a=0.1, alpha=0.3, d=0.07, offset=-0.5),
        ],
        convention=convention,
        base=BASE,
        tool=TOOL,
        q_min=[-2.0, 0.0, -0.1, -3.0],
        q_max=[2.0, 0.3, 0.2, 3.0],
        name=f"rppr_{convention}",
    )


def _puma_on_a_base():
    puma = models.get("puma560")
    return SerialArm.from_dh(
        [r.as_dict() for r in puma.rows],
        convention=puma.convention,
        base=BASE,
        tool=TOOL,
        name="puma_on_a_base",
    )


OTHER_ARMS = {
    "rppr_modified": lambda: _rppr("modified"),
    "rppr_standard": lambda: _rppr("standard"),
    "one_joint": lambda: SerialArm.from_dh([dict(a=0.3, alpha=0.2, d=0.1)], convention="standard"),
    "puma_on_a_base": _puma_on_a_base,
}


@pytest.fixture(scope="module")
def bullet():
    client = BulletClient(connection_mode=pybullet.DIRECT)
    yield client
    client.disconnect()  # explicitly: BulletClient.__del__ errors at interpreter exit otherwise


def _load(client, arm, tmp_path):
    path = tmp_path / f"{arm.name}.urdf"
    path.write_text(urdf_from_arm(arm), encoding="utf-8")
    body = client.loadURDF(str(path), useFixedBase=True)
    info = [client.getJointInfo(body, j) for j in range(client.getNumJoints(body))]
    link_index = {i[12].decode(): j for j, i in enumerate(info)}
    moving = [j for j, i in enumerate(info) if i[2] != pybullet.JOINT_FIXED]
    return body, link_index, moving, info


def _world_frames(client, body, links) -> np.ndarray:
    states = client.getLinkStates(body, links, computeForwardKinematics=True)
    T = np.tile(np.eye(4), (len(links), 1, 1))
    for k, st in enumerate(states):
        T[k, :3, 3] = st[4]  # worldLinkFramePosition: the URDF link frame
        T[k, :3, :3] = matrix_from_quat_xyzw(st[5])
    return T


def assert_frames_match(client, arm, tmp_path, n=N_RANDOM, seed=0):
    body, link_index, moving, info = _load(client, arm, tmp_path)
    assert [info[j][1].decode() for j in moving] == [f"joint{k + 1}" for k in range(arm.n)]
    kinds = [info[j][2] for j in moving]
    expect = [
        pybullet.JOINT_PRISMATIC if t == "P" else pybullet.JOINT_REVOLUTE for t in arm.joint_types
    ]
    assert kinds == expect
    links = [link_index[f"link{k}"] for k in range(arm.n + 1)] + [link_index["tool"]]
    for q in arm.random_joints(n, seed=seed):
        for j, v in zip(moving, q):
            client.resetJointState(body, j, float(v))
        pb = _world_frames(client, body, links)
        ref = np.concatenate([arm.fk_all(q), arm.fk_tool(q)[None]])
        pos_err = np.abs(pb[:, :3, 3] - ref[:, :3, 3]).max()
        rot_err = np.abs(pb[:, :3, :3] - ref[:, :3, :3]).max()
        assert pos_err < POS_TOL and rot_err < ROT_TOL, (arm.name, q, pos_err, rot_err)
    client.removeBody(body)


@pytest.mark.parametrize("name", MODEL_NAMES)
def test_pybullet_link_frames_equal_fk_all_for_the_models(bullet, tmp_path, name):
    assert_frames_match(bullet, models.get(name), tmp_path)


@pytest.mark.parametrize("name", sorted(OTHER_ARMS))
def test_pybullet_link_frames_prismatic_base_tool(bullet, tmp_path, name):
    assert_frames_match(bullet, OTHER_ARMS[name](), tmp_path, seed=3)


def test_limits_and_joint_types_are_the_arms(bullet, tmp_path):
    arm = _rppr("standard")
    body, _, moving, info = _load(bullet, arm, tmp_path)
    for k, j in enumerate(moving):
        assert info[j][8] == pytest.approx(arm.q_min[k], abs=1e-11)
        assert info[j][9] == pytest.approx(arm.q_max[k], abs=1e-11)
    bullet.removeBody(body)


def _tree(arm):
    return ET.fromstring(urdf_from_arm(arm))


def test_no_pedestal_or_gripper_and_the_first_rows_d_is_drawn():
    puma = models.get("puma560")
    root = _tree(puma)
    names = [e.get("name") for e in root.findall("link")]
    assert not any("gripper" in n or "finger" in n or "palm" in n for n in names)
    # nothing hangs below frame 0 (no pedestal): every solid of link0 is at z >= -radius
    specs = {s.name: s for s in link_specs(puma)}
    assert all(c.xyz[2] - c.length / 2 >= -0.1 for c in specs["link0"].shapes)
    # an arm whose first row has d = 0.3: link0 carries a tube 0.3 m long along z
    arm = SerialArm.from_dh([dict(a=0.0, alpha=0.0, d=0.3), dict(a=0.4, alpha=0.0, d=0.0)])
    tubes = [c for c in link_specs(arm)[1].shapes if np.isclose(c.length, 0.3)]
    assert tubes and np.allclose(tubes[0].xyz, [0.0, 0.0, 0.15])
    # in the standard convention the first row's d (UR5: 0.089 m) is on link1's body
    ur5 = models.get("ur5")
    d1 = ur5.rows[0].d
    body1 = {s.name: s for s in link_specs(ur5)}["link1_body"]
    assert any(np.isclose(c.length, d1) for c in body1.shapes)


def test_seed_arm_keeps_its_own_urdf():
    text = urdf_from_arm(SEED_ARM)
    assert "link0" not in text and "The pedestal's foot is 0.3 m below frame 0" in text


def test_no_pedestal_for_another_arm_and_bad_arms():
    with pytest.raises(ConfigurationError, match="no pedestal"):
        urdf_from_arm(models.get("ur5"), pedestal_height=0.3)
    with pytest.raises(ConfigurationError, match="SerialArm"):
        urdf_from_arm("puma560")
    with pytest.raises(ConfigurationError, match="SerialArm"):
        link_specs(np.eye(4))


def test_masses_positive_and_deterministic():
    arm = models.get("panda")
    text = urdf_from_arm(arm)
    assert text == urdf_from_arm(arm)
    masses = [float(m.get("value")) for m in ET.fromstring(text).iter("mass")]
    assert min(masses) > 0 and 2.0 < sum(masses) < 60.0


def test_cli_urdf_arm_writes_the_models_and_a_files_urdf(tmp_path, monkeypatch, capsys):
    """``labkit urdf --arm NAME|FILE`` writes urdf_from_arm of that arm; a bad --arm is a usage
    error (exit 2) naming the option."""
    import json

    from labkit.cli import main

    monkeypatch.chdir(tmp_path)
    assert main(["urdf", "--arm", "ur5"]) == 0
    assert (tmp_path / "ur5.urdf").read_text(encoding="utf-8") == urdf_from_arm(models.get("ur5"))
    arm = SerialArm.from_dh(
        [dict(a=0.0, alpha=0.0, d=0.2), dict(a=0.3, alpha=0.0, d=0.0, joint="P")],
        name="my arm",
    )
    spec = tmp_path / "my_arm.json"
    spec.write_text(json.dumps(arm.to_dict()), encoding="utf-8")
    out = tmp_path / "out.urdf"
    assert main(["urdf", "--arm", str(spec), "--out", str(out)]) == 0
    text = out.read_text(encoding="utf-8")
    assert text == urdf_from_arm(arm)
    assert 'type="prismatic"' in text
    capsys.readouterr()
    assert main(["urdf", "--arm", str(tmp_path / "missing.yaml")]) == 2
    assert "argument --arm" in capsys.readouterr().err
