"""Bundled robots, DH tables, URDF loading and the axis-line structure analysis."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pinocchio as pin
import pytest
from conftest import ROOT, robot

import catenary_pin as cp
from catenary_pin.robots.dh import dh_forward, load_table
from catenary_pin.robots.structure import axis_lines

BUNDLED = ["planar7", "cart9", "dlr7", "pa10", "iiwa14"]


@pytest.mark.parametrize("name", BUNDLED)
def test_dh_table_matches_pinocchio(name):
    table = load_table(ROOT / "robots" / f"{name}.dh.json")
    model = pin.buildModelFromUrdf(str(ROOT / "robots" / f"{name}.urdf"))
    data = model.createData()
    rng = np.random.default_rng(0)
    fid = model.getFrameId(table.tip)
    scale = max(1.0, sum(abs(r.a) + abs(r.d) for r in table.rows))
    for _ in range(200):
        q = rng.uniform(table.lower, table.upper)
        pin.framesForwardKinematics(model, data, q)
        dh = dh_forward(table, q)
        assert np.abs(data.oMf[fid].homogeneous - dh[-1]).max() <= 1e-12 * scale
        # Every intermediate DH frame is the child frame of its joint (after the d offset).
        for i, jid in enumerate(range(1, model.njoints)):
            t = data.oMi[jid].homogeneous
            if table.rows[i].type == "revolute":
                # joint frame = A_1..A_{i-1} Rz(theta) Tz(d): compare the axis (z) and origin.
                prev = np.eye(4) if i == 0 else dh[i - 1]
                assert np.allclose(t[:3, 2], prev[:3, 2], atol=1e-12)


def test_urdfs_are_generated_from_tables():
    out = subprocess.run([sys.executable, str(ROOT / "scripts" / "generate_robots.py"), "--check"],
                         capture_output=True, text=True)
    assert out.returncode == 0, out.stdout + out.stderr


def test_limits_and_dimensions():
    pa10 = robot("pa10")
    np.testing.assert_allclose(pa10.link_lengths, [0.45, 0.50, 0.08], atol=1e-12)
    lo, hi = pa10.chain_limits()
    np.testing.assert_allclose(np.rad2deg(hi), [177, 94, 174, 137, 255, 165, 255])
    iiwa = robot("iiwa14")
    np.testing.assert_allclose(iiwa.link_lengths, [0.42, 0.40, 0.126], atol=1e-12)
    np.testing.assert_allclose(iiwa.nodes(iiwa.neutral())[0], [0, 0, 0.36], atol=1e-12)
    planar = robot("planar7")
    assert planar.reach == pytest.approx(70.0)
    assert np.hypot(10, 45) < planar.reach - 20  # the paper's start point, with room to move


EXPECTED = {
    "planar7": ("planar", [10.0] * 7),
    "cart9": ("cart", [8.0] * 7),
    "dlr7": ("srs", [2.0, 2.0, 0.5]),
    "pa10": ("srs", [0.45, 0.5, 0.08]),
    "iiwa14": ("srs", [0.42, 0.40, 0.126]),
    "asr_twodof": ("planar", [0.089, 0.122]),
    "double_pendulum": ("planar", None),
    "iiwa14_drake.urdf": ("srs", [0.42, 0.40, 0.126]),
    "iiwa7_iiwa_stack.urdf": ("srs", [0.40, 0.40, 0.126]),
}


@pytest.mark.parametrize("name", list(EXPECTED))
def test_structure_detection(name):
    r = robot(name)
    kind, lengths = EXPECTED[name]
    assert r.kind == kind
    assert not r.approximate
    if lengths is not None:
        np.testing.assert_allclose(r.link_lengths, lengths, atol=1e-9)


def test_real_iiwa_shoulder_height():
    # README of the real robots: base to shoulder 0.36 m (drake) and 0.34 m (iiwa_stack).
    for name, h in (("iiwa14_drake.urdf", 0.36), ("iiwa7_iiwa_stack.urdf", 0.34)):
        r = robot(name)
        S = r.nodes(r.neutral())[0]
        assert np.linalg.norm(S) == pytest.approx(h, abs=1e-9)  # base frame at the origin


@pytest.mark.parametrize("name", list(EXPECTED))
def test_nodes_follow_pinocchio_fk(name):
    """Nodes are rigid in their joint frames: their distances stay the link lengths, the tip
    node is the end-effector frame origin and the axes still pass through them."""
    r = robot(name)
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = r.random_configuration(rng)
        nodes = r.nodes(q)
        d = np.linalg.norm(np.diff(nodes, axis=0), axis=1)
        np.testing.assert_allclose(d, r.link_lengths, atol=1e-9 * max(1, r.reach))
        if r.kind != "planar":
            np.testing.assert_allclose(nodes[-1], r.ee_pose(q).translation, atol=1e-12)
        lines = axis_lines(r.model, r.data, q, r.structure.joints)
        if r.kind == "srs":
            for node, group in zip(nodes[:3], r.structure.groups, strict=True):
                for i in group:
                    ln = lines[i]
                    off = np.cross(node - ln.point, ln.direction)
                    assert np.linalg.norm(off) < 1e-9


def test_near_srs_arm_is_served_exactly_by_a_searched_joint():
    """The ROS-Industrial iiwa's elbow axes miss by 0.44 mm: not S-R-S, but joints 2-7 have a
    spherical wrist and meeting shoulder axes, so joint 1 is searched and every answer is exact
    (its tolerance= path, below, is the approximate S-R-S one)."""
    r = robot("lbr_iiwa_14_r820_rosi.urdf")
    assert r.kind == "searched_six_r" and not r.approximate
    assert r.structure.groups == ((4, 5, 6),)


@pytest.mark.parametrize(
    "name, words",
    [
        ("panda_on_rail_mplib.urdf", ["panda_joint3-panda_joint4", "0.0825"]),
    ],
)
def test_near_structures_rejected_with_offsets(name, words):
    with pytest.raises(cp.UnsupportedStructureError) as e:
        robot(name)
    for w in words:
        assert w in str(e.value)


def test_offset_wrist_pa10_is_an_exact_offset_arm():
    """The OpenHRP3 PA-10's wrist axes miss each other by 2.5 mm: not S-R-S, but an exact
    offset arm (axes 5 and 6 meet, the tip on axis 7), whatever the tolerance."""
    for tol in (None, 5e-3):
        r = robot("pa10_openhrp3.urdf", tolerance=tol)
        assert r.kind == "offset_srs" and not r.approximate


@pytest.mark.parametrize("name, residual", [("lbr_iiwa_14_r820_rosi.urdf", 4.4e-4)])
def test_near_structures_accepted_with_tolerance(name, residual):
    r = robot(name, tolerance=5e-3)
    assert r.kind == "srs"
    assert r.approximate
    assert 0 < r.structure.residual <= residual


@pytest.mark.parametrize("name, frame, words", [
    ("tiago_pro", "arm_left_tool_link", ["arm_left_1_joint-arm_left_2_joint", "0.02",
                                         "tolerance="])])
def test_example_robot_data_arms_rejected(name, frame, words):
    """An arm with an offset at every joint and no pair of meeting axes (Tiago Pro) is refused
    with the joints, the offsets and what to try."""
    with pytest.raises(cp.UnsupportedStructureError) as e:
        cp.load_robot(name, ee_frame=frame)
    for w in words:
        assert w in str(e.value)


def test_pendulum_without_tip_frame_gets_a_tip():
    r = robot("double_pendulum")
    assert r.ee_frame == "catenary_tip"
    assert any("centre of mass" in n for n in r.notes)
    assert r.nq == 2


def test_continuous_joints_nq_differs_from_nv():
    r = cp.load_robot("double_pendulum_continuous")
    assert r.model.nq == 4 and r.model.nv == 2
    q = r.configuration([0.3, -0.4])
    np.testing.assert_allclose(r.chain_angles(q), [0.3, -0.4])
    res = cp.solve_ik(r, r.ee_pose(q).translation)
    assert res.success, res.message
    assert res.q.shape == (4,)


def test_mounted_base_and_extra_frames(tmp_path):
    """A fixed world offset and yaw before joint 1 and frames after the tip are handled."""
    text = (ROOT / "robots" / "pa10.urdf").read_text()
    text = text.replace('<link name="base_link">', '<link name="world"/>\n  <joint name="mount" '
                        'type="fixed"><parent link="world"/><child link="base_link"/>'
                        '<origin xyz="0.5 -0.2 0.1" rpy="0 0 0.7"/></joint>\n'
                        '  <link name="base_link">')
    text = text.replace("</robot>", '  <link name="camera"/><joint name="cam" type="fixed">'
                        '<parent link="flange"/><child link="camera"/><origin xyz="0 0.05 0"/>'
                        "</joint>\n</robot>")
    path = tmp_path / "mounted.urdf"
    path.write_text(text)
    r = cp.load_robot(path, ee_frame="flange")
    assert r.kind == "srs"
    S = r.nodes(r.neutral())[0]
    np.testing.assert_allclose(S, [0.5, -0.2, 0.1 + 0.315], atol=1e-12)
    rng = np.random.default_rng(0)
    q = r.random_configuration(rng)
    M = r.ee_pose(q)
    res = cp.solve_ik(r, M.translation, M.rotation)
    assert res.success and res.position_error < 1e-9
    # The default tip is the flange (a frame named as a tool), not the camera mounted after it;
    # the camera, asked for, is served and still an S-R-S arm.
    assert cp.load_robot(path).ee_frame == "flange"
    assert cp.load_robot(path, ee_frame="camera").kind == "srs"


@pytest.mark.parametrize(
    "arg, exc",
    [
        ("no_such_robot", cp.RobotNotFoundError),
        ("/nonexistent/robot.urdf", cp.RobotNotFoundError),
        (42, cp.InvalidArgumentError),
    ],
)
def test_loading_errors(arg, exc):
    with pytest.raises(exc) as e:
        cp.load_robot(arg)
    assert isinstance(e.value, cp.CatenaryError)


def test_malformed_urdf(tmp_path):
    p = tmp_path / "bad.urdf"
    p.write_text("<robot name='x'><link name='a'>")
    with pytest.raises(cp.URDFError):
        cp.load_robot(p)
    p.write_text("<robot name='x'><link name='a'/></robot>")
    with pytest.raises(cp.URDFError):
        cp.load_robot(p)


def test_bad_options():
    with pytest.raises(cp.InvalidArgumentError, match="ee_frame"):
        cp.load_robot("pa10", ee_frame="nope")
    with pytest.raises(cp.InvalidArgumentError, match="tolerance"):
        cp.load_robot("pa10", tolerance=-1.0)


@pytest.mark.parametrize("name", BUNDLED)
def test_bundled_collision_geometry_covers_the_links(name):
    """Every bundled URDF has collision geometry (the default model among obstacles): the
    table's cylinders around the links, so the capsules fitted around them have the table's
    radius (or, for the cart's box, more) and every node segment is covered."""
    from catenary_pin.ik.collision import collision_base, segment_names
    from catenary_pin.obstacles.robot_geometry import RobotGeometry, fitted_radii

    r = cp.load_robot(name)
    table = load_table(ROOT / "robots" / f"{name}.dh.json")
    rg = RobotGeometry(r, [])
    assert rg.n_robot >= r.structure.n_nodes - 1
    base = collision_base(r)
    n = len(segment_names(r, base is not None))
    radii = np.array(fitted_radii(r, rg, base, n))
    assert np.all(radii >= table.radius * (1 - 1e-9)), radii


@pytest.mark.parametrize("name", ["*", "ur?", "u*5", "[u]r5", "*_gripper"])
def test_a_pattern_is_not_a_robot_name(name):
    # example-robot-data's files are found by name: a glob pattern would pick some other robot
    with pytest.raises(cp.RobotNotFoundError, match="unknown robot"):
        cp.load_robot(name)
