"""Composition of a mobile manipulator (mmpc.compose): the composed model against a hand-merged URDF, its
differential drive, the reloadable source, the spec keys and the shipped composed specs."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from mmpc import load_robot
from mmpc.base import DiffDriveModel
from mmpc.compose import (
    DiffDriveBaseParams,
    arm_reach,
    compose_mobile_manipulator,
    diff_drive_base_urdf,
)
from mmpc.errors import RobotLoadError
from mmpc.robot import reload_robot

ROOT = Path(__file__).resolve().parents[1]
MOUNT_XYZ = (0.1, -0.05, 0.35)
MOUNT_RPY = (0.1, -0.2, 0.3)


def merged_urdf(base_text: str, arm_path: str, xyz: tuple, rpy: tuple) -> str:
    """The URDF a user would write by hand: the base, a fixed joint base_link -> the arm's root link at the
    mount, the arm (its link names the base uses prefixed with arm_), under a planar root added at load."""
    base = ET.fromstring(base_text)
    arm = ET.parse(arm_path).getroot()
    taken = {e.get("name") for e in base if e.tag == "link"}
    rename = {n: "arm_" + n for n in (e.get("name") for e in arm if e.tag == "link") if n in taken}
    children = {c.get("link") for j in arm.iter("joint") for c in j.iter("child")}
    roots = [e.get("name") for e in arm if e.tag == "link" and e.get("name") not in children]
    assert len(roots) == 1
    for e in arm.iter():
        if e.tag in ("link", "parent", "child"):
            key = "name" if e.tag == "link" else "link"
            e.set(key, rename.get(e.get(key), e.get(key)))
    for e in arm:
        if e.tag in ("link", "joint"):
            base.append(e)
    mount = ET.SubElement(base, "joint", name="arm_mount", type="fixed")
    ET.SubElement(mount, "parent", link="base_link")
    ET.SubElement(mount, "child", link=rename.get(roots[0], roots[0]))
    ET.SubElement(mount, "origin", xyz=" ".join(map(repr, xyz)), rpy=" ".join(map(repr, rpy)))
    return ET.tostring(base, encoding="unicode")


def _hand_merged(arm_name: str, params: DiffDriveBaseParams) -> pin.Model:
    from mmpc.robot_build import erd_urdf, planar_root

    urdf, _ = erd_urdf(arm_name)
    text = merged_urdf(diff_drive_base_urdf(params), str(urdf), MOUNT_XYZ, MOUNT_RPY)
    model = pin.buildModelFromXML(text)
    root, frame = planar_root()
    return pin.appendModel(root, model, frame, pin.SE3.Identity())


def _permutation(src: pin.Model, dst: pin.Model) -> tuple[np.ndarray, np.ndarray]:
    """(iq, iv): q_dst = q_src[iq], v_dst = v_src[iv], joints matched by name."""
    iq, iv = np.zeros(dst.nq, dtype=int), np.zeros(dst.nv, dtype=int)
    for j in range(1, dst.njoints):
        k = src.getJointId(dst.names[j])
        assert k < src.njoints, dst.names[j]
        assert src.nqs[k] == dst.nqs[j] and src.nvs[k] == dst.nvs[j]
        iq[dst.idx_qs[j] : dst.idx_qs[j] + dst.nqs[j]] = np.arange(src.idx_qs[k], src.idx_qs[k] + src.nqs[k])
        iv[dst.idx_vs[j] : dst.idx_vs[j] + dst.nvs[j]] = np.arange(src.idx_vs[k], src.idx_vs[k] + src.nvs[k])
    return iq, iv


@pytest.mark.parametrize("arm", ["ur5", "panda"])
def test_composed_dynamics_equal_a_hand_merged_urdf(arm: str) -> None:
    params = DiffDriveBaseParams(wheel_radius=0.12, half_track=0.25, chassis_mass=15.0)
    robot = compose_mobile_manipulator(
        arm,
        "diff_drive",
        MOUNT_XYZ,
        MOUNT_RPY,
        base_params={"wheel_radius": 0.12, "half_track": 0.25, "chassis_mass": 15.0},
        load_visuals=False,
    )
    ref = _hand_merged(arm, params)
    assert robot.nq == ref.nq and robot.nv == ref.nv
    iq, iv = _permutation(robot.model, ref)
    data = ref.createData()
    rng = np.random.default_rng(17)
    total = sum(robot.model.inertias[j].mass for j in range(robot.model.njoints))
    assert total == pytest.approx(sum(ref.inertias[j].mass for j in range(ref.njoints)), abs=1e-12)
    for _ in range(5):
        q = robot.random_configuration(rng)
        q[:2] = rng.uniform(-3, 3, 2)
        v = rng.normal(size=robot.nv)
        qr, vr = q[iq], v[iv]
        M = robot.mass_matrix(q)[np.ix_(iv, iv)]
        Mr = pin.crba(ref, data, qr)
        Mr = np.triu(Mr) + np.triu(Mr, 1).T
        np.testing.assert_allclose(M, Mr, atol=1e-10)
        C = robot.coriolis_matrix(q, v)[np.ix_(iv, iv)]
        np.testing.assert_allclose(C, pin.computeCoriolisMatrix(ref, data, qr, vr), atol=1e-10)
        np.testing.assert_allclose(robot.gravity(q)[iv], pin.computeGeneralizedGravity(ref, data, qr), atol=1e-10)
        a = rng.normal(size=robot.nv)
        tau = robot.inverse_dynamics(q, v, a)[iv]
        np.testing.assert_allclose(tau, pin.rnea(ref, data, qr, vr, a[iv]), atol=1e-10)
        ee = robot.ee_position(q)
        pin.framesForwardKinematics(ref, data, qr)
        np.testing.assert_allclose(ee, data.oMf[ref.getFrameId(robot.source.ee_frame)].translation, atol=1e-12)


def test_composed_robot_keeps_the_arm_names_and_prefixes_collisions() -> None:
    robot = compose_mobile_manipulator("ur5", load_visuals=False)
    arm = load_robot("ur5", load_visuals=False)
    assert robot.joint_names[:3] == ["root_x", "root_y", "root_yaw"]
    assert robot.source.composition is not None
    assert list(robot.source.composition.arm_joints) == arm.joint_names
    assert robot.source.ee_frame == "tool0"
    assert robot.model.existFrame("arm_base_link") and robot.model.existFrame("base_link")
    assert robot.source.root_joint == "planar"


def test_composed_diff_drive_works() -> None:
    robot = compose_mobile_manipulator("ur5", "diff_drive", base_params={"wheel_radius": 0.1, "half_track": 0.22})
    base = DiffDriveModel(robot)  # R from the wheels' cylinder visuals
    assert base.geometry.wheel_radius == pytest.approx(0.1)
    assert base.geometry.half_track == pytest.approx(0.22)
    assert base.n_drive == 2 and base.n_eta == 2 + 6
    q = robot.neutral()
    q[2] = 0.4
    eta = np.zeros(base.n_eta)
    eta[:2] = [2.0, 2.0]  # both wheels forward at 2 rad/s: straight at R * 2 m/s along the heading
    v = base.velocity(q, eta)
    np.testing.assert_allclose(v[:2], 0.2 * np.array([np.cos(0.4), np.sin(0.4)]), atol=1e-12)
    assert v[2] == pytest.approx(0.0, abs=1e-12)
    assert base.lateral_slip_velocity(q, v) == pytest.approx(0.0, abs=1e-12)


def test_composed_source_reloads() -> None:
    robot = compose_mobile_manipulator(
        "panda", "diff_drive", MOUNT_XYZ, MOUNT_RPY, base_params={"chassis_mass": 9.0}, load_visuals=False
    ).with_payload(2.0)
    again = reload_robot(robot.source)
    rng = np.random.default_rng(3)
    q = robot.random_configuration(rng)
    np.testing.assert_allclose(again.mass_matrix(q), robot.mass_matrix(q), atol=1e-12)
    np.testing.assert_allclose(again.gravity(q), robot.gravity(q), atol=1e-12)
    from mmpc.compose import Composition

    c = robot.source.composition
    assert c is not None and Composition.from_dict(c.as_dict()) == c


def test_base_urdf_path_and_base_robot() -> None:
    by_path = compose_mobile_manipulator("ur5", ROOT / "urdf" / "ddmr.urdf", load_visuals=False)
    planar = load_robot(ROOT / "urdf" / "ddmr.urdf", "planar", load_visuals=False)
    by_robot = compose_mobile_manipulator("ur5", planar, load_visuals=False)
    q = by_path.random_configuration(np.random.default_rng(1))
    np.testing.assert_allclose(by_path.mass_matrix(q), by_robot.mass_matrix(q), atol=1e-12)
    assert by_path.model.existFrame("arm_base_link")


def test_composition_errors_are_one_line() -> None:
    with pytest.raises(RobotLoadError, match="not a base kind"):
        compose_mobile_manipulator("ur5", "tank", load_visuals=False)
    with pytest.raises(RobotLoadError, match="unknown parameter"):
        compose_mobile_manipulator("ur5", base_params={"wheel_diameter": 0.2}, load_visuals=False)
    with pytest.raises(RobotLoadError, match="positive"):
        compose_mobile_manipulator("ur5", base_params={"wheel_radius": -0.2}, load_visuals=False)
    with pytest.raises(RobotLoadError, match="fixed base"):
        compose_mobile_manipulator(load_robot("ur5", "planar", load_visuals=False), load_visuals=False)
    with pytest.raises(RobotLoadError, match="mount"):
        compose_mobile_manipulator("ur5", mount_xyz=[0.0, 0.0], load_visuals=False)


def test_arm_reach_is_the_chain_length() -> None:
    arm = load_robot(ROOT / "urdf" / "arm_3dof.urdf", load_visuals=False)
    first = arm.joint_names[0]
    robot = compose_mobile_manipulator(arm, load_visuals=False)
    # a serial chain: the sum of the joint-origin offsets to the end effector, the same on the base
    m = arm.model
    lengths = [np.linalg.norm(m.jointPlacements[j].translation) for j in range(2, m.njoints)]
    tip = np.linalg.norm(m.frames[arm.ee_frame_id].placement.translation)
    assert arm_reach(robot, first) == pytest.approx(sum(lengths) + tip, abs=1e-12)
    assert arm_reach(arm, first) == pytest.approx(arm_reach(robot, first), abs=1e-12)


@pytest.mark.parametrize(
    ("kind", "params", "top"),
    [
        ("diff_drive", {}, 0.35),  # 0.25 + 0.2 / 2, the defaults
        ("diff_drive", {"chassis_height": 0.5}, 0.6),
        ("omni", {"chassis_size": [0.7, 0.5, 0.4], "chassis_height": 0.3}, 0.5),
    ],
)
def test_default_mount_is_the_chassis_top_of_the_base_params(kind, params, top):
    """Without mount_xyz the arm sits on the chassis as built, not at the default chassis's 0.35 m (a taller
    chassis put the arm inside it)."""
    default = compose_mobile_manipulator("ur5", kind, base_params=params, load_visuals=False)
    explicit = compose_mobile_manipulator("ur5", kind, [0.0, 0.0, top], base_params=params, load_visuals=False)
    assert default.source.composition.mount_xyz == (0.0, 0.0, top)
    for a, b in zip(default.model.jointPlacements, explicit.model.jointPlacements, strict=True):
        assert a.isApprox(b, 1e-14)
