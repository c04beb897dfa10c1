"""The seed arm's URDF: generated from the DH table, committed up to date, and PyBullet agrees
with FK.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pybullet
import pytest
from pybullet_utils.bullet_client import BulletClient

from labkit._assets import asset_path
from labkit.cli import main as labkit_main
from labkit.errors import ConfigurationError
from labkit.kinematics import SEED_ARM, Arm, link_transform_modified, rot_x, rot_y, rot_z
from labkit.kinematics.rotations import matrix_from_quat_xyzw
from labkit.kinematics.urdf import (
    JOINT_NAMES,
    LINK_MASSES,
    LINK_NAMES,
    PEDESTAL_HEIGHT,
    SEED_ARM_URDF,
    joint_origin,
    matrix_from_rpy,
    rpy_from_matrix,
    urdf_from_arm,
    write_seed_arm_urdf,
)

N_RANDOM = 50
#: PyBullet reports link poses through single-precision paths: positions (< 0.7 m from the base)
#: come back rounded to about float32's half-ulp (3e-8 m, worst seen 5e-8 m in 1000 poses) and
#: rotation-matrix entries to about 1e-6 (worst seen 1.03e-6 in 1000 poses, 0.74e-6 for link1
#: alone, a single Rz(q1)), i.e. single-precision rounding, not a modelling error (a wrong
#: offset or twist errs by 1e-2 and more).
POS_TOL = 1e-7
ROT_TOL = 2e-6


@pytest.fixture
def bullet():
    client = BulletClient(connection_mode=pybullet.DIRECT)
    yield client
    client.disconnect()  # explicitly: BulletClient.__del__ errors at interpreter exit otherwise


def link_frames(client, body, q) -> np.ndarray:
    """PyBullet's world poses (7, 4, 4) of link1 .. link6 and tool for joints ``q``."""
    for j in range(6):
        client.resetJointState(body, j, float(q[j]))
    states = client.getLinkStates(body, list(range(7)), computeForwardKinematics=True)
    T = np.tile(np.eye(4), (7, 1, 1))
    for k, st in enumerate(states):
        T[k, :3, 3] = st[4]  # worldLinkFramePosition: the URDF link frame, not the centre of mass
        T[k, :3, :3] = matrix_from_quat_xyzw(st[5])  # double precision, unlike PyBullet's own
    return T


def dh_frames(arm, q) -> np.ndarray:
    """^0T_1, ^0T_2, ... ^0T_6, ^0T_7 as products of the DH link transforms (eq. 3)."""
    return _cumulative(arm.dh.link_transforms(q))


def _cumulative(Ts) -> np.ndarray:
    out = np.empty_like(Ts)
    T = np.eye(4)
    for k, A in enumerate(Ts):
        T = T @ A
        out[k] = T
    return out


def assert_frames_match(client, path, arm, n=N_RANDOM, seed=0):
    body = client.loadURDF(str(path), useFixedBase=True)
    assert client.getNumJoints(body) == 7
    for q in arm.random_joints(n, seed=seed):
        pb = link_frames(client, body, q)
        ref = dh_frames(arm, q)
        assert np.allclose(ref[5], arm.fk(q), atol=1e-12) and np.allclose(
            ref[6], arm.fk_tool(q), atol=1e-12
        )
        pos_err = np.abs(pb[:, :3, 3] - ref[:, :3, 3]).max()
        rot_err = np.abs(pb[:, :3, :3] - ref[:, :3, :3]).max()
        assert pos_err < POS_TOL and rot_err < ROT_TOL, (q, pos_err, rot_err)
    return body


# -- the committed file ----------------------------------------------------------------------------
def test_committed_urdf_is_up_to_date():
    committed = asset_path(*SEED_ARM_URDF).read_text(encoding="utf-8")
    assert committed == urdf_from_arm(SEED_ARM), (
        "assets/arm/seed_arm.urdf is stale: run `labkit urdf`"
    )


def test_labkit_urdf_command_writes_the_same_text(tmp_path, capsys):
    out = tmp_path / "sub" / "arm.urdf"
    assert labkit_main(["urdf", "--out", str(out)]) == 0
    assert f"wrote {out}" in capsys.readouterr().out
    assert out.read_text(encoding="utf-8") == urdf_from_arm(SEED_ARM)
    assert write_seed_arm_urdf(tmp_path / "again.urdf") == tmp_path / "again.urdf"


# -- PyBullet's link frames are the DH frames -----------------------------------------------------
def test_pybullet_link_frames_equal_fk(bullet):
    assert_frames_match(bullet, asset_path(*SEED_ARM_URDF), SEED_ARM)


def test_pybullet_link_frames_of_another_arm(bullet, tmp_path):
    # the generator is not tuned to the seed arm: no shoulder offset, a longer elbow offset
    arm = Arm(
        d1=0.0,
        d2=0.4,
        d3=0.12,
        d4=0.35,
        d5=0.2,
        q_min=SEED_ARM.q_min,
        q_max=SEED_ARM.q_max,
        v_max=SEED_ARM.v_max,
        a_max=SEED_ARM.a_max,
        name="other",
    )
    path = tmp_path / "other.urdf"
    path.write_text(urdf_from_arm(arm))
    assert_frames_match(bullet, path, arm, n=10, seed=1)


def test_pybullet_reads_limits_names_and_masses(bullet):
    body = bullet.loadURDF(
        str(asset_path(*SEED_ARM_URDF)),
        useFixedBase=True,
        flags=pybullet.URDF_USE_INERTIA_FROM_FILE,
    )
    for j in range(7):
        info = bullet.getJointInfo(body, j)
        assert info[1].decode() == JOINT_NAMES[j] and info[12].decode() == LINK_NAMES[j + 1]
        if j < 6:
            assert info[2] == pybullet.JOINT_REVOLUTE
            assert info[8] == pytest.approx(SEED_ARM.q_min[j], abs=1e-11)
            assert info[9] == pytest.approx(SEED_ARM.q_max[j], abs=1e-11)
            assert info[11] == pytest.approx(SEED_ARM.v_max[j], abs=1e-11)
            assert 1.0 <= info[10] <= 200.0  # effort, N m
        else:
            assert info[2] == pybullet.JOINT_FIXED
    # (a fixed base reports mass 0; the moving links keep the URDF's masses)
    masses = [bullet.getDynamicsInfo(body, k)[0] for k in range(7)]
    assert masses == pytest.approx(LINK_MASSES[1:]) and min(masses) > 0


# -- the generator's pieces ------------------------------------------------------------------------
def test_rpy_is_fixed_axis_roll_pitch_yaw():
    rng = np.random.default_rng(3)
    for r, p, y in rng.uniform(
        [-np.pi, -np.pi / 2, -np.pi], [np.pi, np.pi / 2, np.pi], size=(200, 3)
    ):
        R = (rot_z(y) @ rot_y(p) @ rot_x(r))[:3, :3]  # URDF: R = Rz(yaw) Ry(pitch) Rx(roll)
        assert np.allclose(matrix_from_rpy([r, p, y]), R, atol=1e-14)
        assert np.allclose(rpy_from_matrix(R), [r, p, y], atol=1e-9)
    # gimbal lock: pitch +-90 deg, only roll -+ yaw is determined; the matrix must still round-trip
    for p in (np.pi / 2, -np.pi / 2):
        R = (rot_z(0.7) @ rot_y(p) @ rot_x(-0.4))[:3, :3]
        rpy = rpy_from_matrix(R)
        assert rpy[2] == 0.0 and np.allclose(matrix_from_rpy(rpy), R, atol=1e-12)
    # the seed arm's own twists and offsets
    for R in (
        (rot_x(np.pi / 2) @ rot_z(np.pi))[:3, :3],
        rot_z(np.pi / 2)[:3, :3],
        rot_x(-np.pi / 2)[:3, :3],
    ):
        assert np.allclose(matrix_from_rpy(rpy_from_matrix(R)), R, atol=1e-14)


def test_joint_origin_then_joint_rotation_is_the_dh_link_transform():
    rng = np.random.default_rng(4)
    rows = np.vstack([SEED_ARM.dh.rows()[:6], rng.uniform(-1, 1, size=(20, 4))])
    for a, alpha, d, offset in rows:
        q = rng.uniform(-np.pi, np.pi)
        assert np.allclose(
            joint_origin(a, alpha, d, offset) @ rot_z(q),
            link_transform_modified(a, alpha, d, offset + q),
            atol=1e-14,
        )


def _urdf_tree():
    return ET.fromstring(urdf_from_arm(SEED_ARM))


def test_joint_origins_in_the_text_are_the_dh_rows():
    root = _urdf_tree()
    rows = SEED_ARM.dh.rows()
    for i, joint in enumerate(root.findall("joint")):
        o = joint.find("origin")
        xyz = np.array(o.get("xyz").split(), float)
        rpy = np.array(o.get("rpy").split(), float)
        expect = joint_origin(*rows[i]) if i < 6 else link_transform_modified(*rows[6])
        assert np.allclose(xyz, expect[:3, 3], atol=1e-11)
        assert np.allclose(matrix_from_rpy(rpy), expect[:3, :3], atol=1e-11)
        assert (joint.find("axis") is not None) == (i < 6)


def test_links_have_plausible_geometry_and_inertia():
    root = _urdf_tree()
    links = {e.get("name"): e for e in root.findall("link")}
    assert list(links) == list(LINK_NAMES)
    for name in LINK_NAMES[1:7]:
        radii = [float(c.get("radius")) for c in links[name].iter("cylinder")]
        assert radii and all(0.02 <= r <= 0.06 for r in radii), name
        assert len(links[name].findall("collision")) == len(links[name].findall("visual"))
    for name, link in links.items():
        I = link.find("inertial/inertia")
        m = np.array(
            [
                [float(I.get(k)) for k in row]
                for row in (("ixx", "ixy", "ixz"), ("ixy", "iyy", "iyz"), ("ixz", "iyz", "izz"))
            ]
        )
        ev = np.linalg.eigvalsh(m)
        assert ev.min() > 0, name  # positive definite
        assert ev.sum() - 2 * ev.max() >= -1e-12, name  # triangle inequality of principal moments
    # the pedestal hangs below frame 0 down to PEDESTAL_HEIGHT
    ped = links["base_link"].find("visual")
    z = float(ped.find("origin").get("xyz").split()[2])
    length = float(ped.find("geometry/cylinder").get("length"))
    assert z - length / 2 == pytest.approx(-PEDESTAL_HEIGHT, abs=1e-9) and z + length / 2 < 0
    total = sum(float(link.find("inertial/mass").get("value")) for link in links.values())
    assert 10.0 <= total <= 20.0


# -- the hook for the rig's gripper ----------------------------------------------------------------
GRIPPER = """<link name="gripper">
  <inertial><mass value="0.4"/><inertia ixx="1e-4" ixy="0" ixz="0" \
iyy="1e-4" iyz="0" izz="1e-4"/></inertial>
  <visual><geometry><box size="0.04 0.08 0.1"/></geometry></visual>
</link>
<joint name="gripper_joint" type="fixed">
  <parent link="tool"/><child link="gripper"/><origin xyz="0 0 -0.05" rpy="0 0 0"/>
</joint>"""


def test_extra_fragment_adds_a_gripper(bullet, tmp_path):
    text = urdf_from_arm(SEED_ARM, extra=GRIPPER)
    assert text.startswith(urdf_from_arm(SEED_ARM).rsplit("</robot>", 1)[0])
    path = tmp_path / "with_gripper.urdf"
    path.write_text(text)
    body = bullet.loadURDF(str(path), useFixedBase=True)
    assert bullet.getNumJoints(body) == 8
    assert bullet.getJointInfo(body, 7)[12] == b"gripper"
    # and the arm's frames are untouched
    q = SEED_ARM.random_joints(1, seed=9)[0]
    assert (
        np.abs(link_frames(bullet, body, q)[6, :3, 3] - SEED_ARM.fk_tool(q)[:3, 3]).max() < POS_TOL
    )
    assert urdf_from_arm(SEED_ARM, extra=[GRIPPER]) == text


@pytest.mark.parametrize(
    "extra, match",
    [
        ("<link name='a'>", "not well-formed XML"),
        (
            GRIPPER.replace('link="tool"', 'link="hand"'),
            "parent link 'hand', which is not in the URDF",
        ),
        ('<link name="link3"/>', "two links named 'link3'"),
        ('<link name="floating"/>', "links without one: floating"),
        (
            GRIPPER + GRIPPER.split("</link>")[1].replace("gripper_joint", "again"),
            "two parent joints",
        ),
    ],
)
def test_bad_extra_fragments(extra, match):
    with pytest.raises(ConfigurationError, match=match):
        urdf_from_arm(SEED_ARM, extra=extra)


def test_bad_pedestal_height():
    with pytest.raises(ConfigurationError, match="pedestal_height"):
        urdf_from_arm(SEED_ARM, pedestal_height=0.01)


def _touching_pairs(client, body, q):
    """Pairs of links (0 = base_link, 1 = link1 ...) not joined by a joint whose geometry
    overlaps.
    """
    for j in range(6):
        client.resetJointState(body, j, float(q[j]))
    client.performCollisionDetection()
    return [
        (i + 1, k + 1)
        for i in range(-1, 7)
        for k in range(i + 2, 7)
        if client.getClosestPoints(body, body, 0.0, i, k)
    ]


def test_only_real_self_collisions(bullet):
    # the shapes overlap only where a joint joins them, so PyBullet's self-collision can be used
    body = bullet.loadURDF(str(asset_path(*SEED_ARM_URDF)), useFixedBase=True)
    for q in (
        np.zeros(6),
        np.array([0.3, 0.6, 1.9, 0.4, -0.7, 1.1]),
        np.radians([0.0, -40.0, 0.0, 0.0, 0.0, 0.0]),  # upper arm at its limits, past the pedestal
        np.radians([0.0, 200.0, 90.0, 0.0, 0.0, 0.0]),
        np.radians([30.0, 80.0, 60.0, 90.0, 120.0, 0.0]),
    ):  # wrist bent to its limit
        assert _touching_pairs(bullet, body, q) == [], np.degrees(q)
    # folded back on itself, the forearm does hit the pedestal and the turret
    folded = _touching_pairs(bullet, body, np.radians([0.0, 200.0, 223.0, 0.0, 0.0, 0.0]))
    assert (0, 3) in folded and (1, 3) in folded
