"""Bringing your own robot (issue 17, items 1-3, 7): package:// search, physics checks, explicit end effector,
URDF effort limits, and [plant] on every task kind."""

from __future__ import annotations

import io
import os
import struct
from pathlib import Path

import numpy as np
import pytest

from mmpc import load_robot
from mmpc.errors import RobotLoadError

ROOT = Path(__file__).resolve().parents[1]

ARM = """<?xml version="1.0"?>
<robot name="mybot">
  <link name="base">
    <visual><geometry><mesh filename="{mesh}"/></geometry></visual>
  </link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="arm"/><origin xyz="0 0 0.1"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="5" velocity="2"/></joint>
  <link name="arm">
    <inertial><origin xyz="0.2 0 0"/><mass value="1"/>
      <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><geometry><mesh filename="{mesh}"/></geometry></visual>
  </link>
  <joint name="j2" type="revolute"><parent link="arm"/><child link="tip"/><origin xyz="0.4 0 0"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="0.2" velocity="2"/></joint>
  <link name="tip">
    <inertial><mass value="0.5"/><inertia ixx="0.001" iyy="0.001" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  {extra}
</robot>
"""
MESH = "package://mypkg/meshes/x.stl"


def write_stl(path: Path) -> None:
    """A binary STL tetrahedron (0.1 m)."""
    v = np.array([[0, 0, 0], [0.1, 0, 0], [0, 0.1, 0], [0, 0, 0.1]], dtype="<f4")
    faces = [(0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3)]
    body = b"".join(struct.pack("<3f", 0, 0, 0) + v[list(f)].tobytes() + b"\0\0" for f in faces)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(b"\0" * 80 + struct.pack("<I", len(faces)) + body)


def ros_package(top: Path, folder: str = "mypkg", urdf_elsewhere: bool = True) -> Path:
    """``top/<folder>/{package.xml, meshes/x.stl}`` (package ``mypkg``); the URDF outside it (or inside)."""
    pkg = top / folder
    write_stl(pkg / "meshes" / "x.stl")
    (pkg / "package.xml").write_text("<package format='2'><name>mypkg</name><version>0.0.1</version></package>")
    urdf = (top / "elsewhere" if urdf_elsewhere else pkg / "urdf") / "mybot.urdf"
    urdf.parent.mkdir(parents=True, exist_ok=True)
    urdf.write_text(ARM.format(mesh=MESH, extra=""))
    return urdf


@pytest.fixture(autouse=True)
def no_ros_env(monkeypatch):
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)


def test_the_stl_is_a_mesh_coal_loads(tmp_path):
    import coal

    write_stl(tmp_path / "x.stl")
    mesh = coal.MeshLoader().load(str(tmp_path / "x.stl"))
    assert mesh.num_tris == 4


def _mesh_paths(robot) -> set[str]:
    return {Path(g.meshPath).resolve().as_posix() for g in robot.visual_model.geometryObjects}


def test_package_dirs_argument(tmp_path):
    urdf = ros_package(tmp_path / "ws")
    with pytest.raises(RobotLoadError, match=r"mesh 'package://mypkg/meshes/x\.stl' not found"):
        load_robot(urdf)
    robot = load_robot(urdf, package_dirs=[tmp_path / "ws"])
    assert _mesh_paths(robot) == {(tmp_path / "ws/mypkg/meshes/x.stl").resolve().as_posix()}
    assert robot.visual_model.ngeoms == 2
    assert load_robot(urdf, package_dirs=[tmp_path / "ws" / "mypkg"]).visual_model.ngeoms == 2  # the package itself


def test_package_dirs_of_a_package_named_only_by_its_manifest(tmp_path):
    urdf = ros_package(tmp_path / "ws", folder="mypkg-main")
    robot = load_robot(urdf, package_dirs=[tmp_path / "ws" / "mypkg-main"])
    assert _mesh_paths(robot) == {(tmp_path / "ws/mypkg-main/meshes/x.stl").resolve().as_posix()}


def test_ros_package_path(tmp_path, monkeypatch):
    urdf = ros_package(tmp_path / "ws" / "src" / "group", folder="mypkg-main")  # crawled: 2 levels down
    monkeypatch.setenv("ROS_PACKAGE_PATH", os.pathsep.join([str(tmp_path / "nothing"), str(tmp_path / "ws")]))
    robot = load_robot(urdf)
    assert _mesh_paths(robot) == {(tmp_path / "ws/src/group/mypkg-main/meshes/x.stl").resolve().as_posix()}


def test_ament_prefix_path(tmp_path, monkeypatch):
    ros_package(tmp_path / "install" / "share")
    (tmp_path / "install/share/elsewhere/mybot.urdf").rename(tmp_path / "mybot.urdf")
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(tmp_path / "install"))
    robot = load_robot(tmp_path / "mybot.urdf")
    assert _mesh_paths(robot) == {(tmp_path / "install/share/mypkg/meshes/x.stl").resolve().as_posix()}


def test_urdf_ancestors(tmp_path):
    inside = ros_package(tmp_path / "a", folder="renamed", urdf_elsewhere=False)  # by package.xml
    assert load_robot(inside).visual_model.ngeoms == 2
    named = ros_package(tmp_path / "b", folder="mypkg", urdf_elsewhere=False)  # by name, manifest removed
    (tmp_path / "b/mypkg/package.xml").unlink()
    assert load_robot(named).visual_model.ngeoms == 2


def test_package_dirs_come_first(tmp_path, monkeypatch):
    urdf = ros_package(tmp_path / "one", urdf_elsewhere=False)
    write_stl(tmp_path / "two" / "mypkg" / "meshes" / "x.stl")
    monkeypatch.setenv("ROS_PACKAGE_PATH", str(tmp_path / "one"))
    robot = load_robot(urdf, package_dirs=[tmp_path / "two"])
    assert _mesh_paths(robot) == {(tmp_path / "two/mypkg/meshes/x.stl").resolve().as_posix()}


def test_missing_meshes_load_without_visuals_and_fail_with_them(tmp_path):
    urdf = tmp_path / "mybot.urdf"
    urdf.write_text(ARM.format(mesh=MESH, extra=""))
    robot = load_robot(urdf, load_visuals=False)
    assert robot.visual_model is None and robot.nv == 2
    with pytest.raises(RobotLoadError) as info:
        load_robot(urdf, package_dirs=[tmp_path / "pkgs"])
    message = str(info.value)
    assert "\n" not in message
    assert str(urdf) in message and f"mesh '{MESH}' not found" in message
    assert str(tmp_path / "pkgs" / "mypkg" / "meshes" / "x.stl") in message  # the places searched
    assert f"the ancestors of {tmp_path}" in message and "ROS_PACKAGE_PATH = (unset)" in message


def test_dynamics_do_not_depend_on_where_meshes_are(tmp_path):
    urdf = ros_package(tmp_path / "ws")
    a = load_robot(urdf, load_visuals=False)
    b = load_robot(urdf, package_dirs=[tmp_path / "ws"])
    q = np.array([0.3, -0.7])
    np.testing.assert_array_equal(a.mass_matrix(q), b.mass_matrix(q))


def test_example_robot_data_ur5_by_path_with_visuals():
    from example_robot_data import robots_loader

    loader = robots_loader.ROBOTS["ur5"]
    path = Path(robots_loader.getModelPath(loader.path)) / loader.path / loader.urdf_subpath / loader.urdf_filename
    robot = load_robot(path)
    assert robot.visual_model.ngeoms == 7
    assert all(Path(g.meshPath).is_file() for g in robot.visual_model.geometryObjects)
    assert robot.source.ee_frame == "tool0"
    by_name = load_robot("ur5", load_visuals=False)
    q = np.linspace(-1.0, 1.0, 6)
    np.testing.assert_array_equal(robot.mass_matrix(q), by_name.mass_matrix(q))


EXTENSIONS = """
  <gazebo reference="arm"><material>Gazebo/Grey</material>
    <sensor type="camera" name="cam"><update_rate>30</update_rate></sensor></gazebo>
  <sensor:camera name="head_camera"><parent link="tip"/><sensor:image width="640"/></sensor:camera>
  <transmission name="t1"><type>transmission_interface/SimpleTransmission</type></transmission>
"""


def test_extension_tags_with_undeclared_prefixes_are_accepted(tmp_path):
    import pinocchio as pin

    urdf = tmp_path / "fetchlike.urdf"
    urdf.write_text(ARM.format(mesh="x.stl", extra=EXTENSIONS))
    write_stl(tmp_path / "x.stl")
    pin.buildModelFromUrdf(str(urdf))  # Pinocchio accepts it: so must mmpc
    robot = load_robot(urdf)
    assert robot.nv == 2 and robot.visual_model.ngeoms == 2


# --- physics -------------------------------------------------------------------------------------------
def _arm(tmp_path, old: str, new: str) -> Path:
    text = ARM.format(mesh="x.stl", extra="")
    assert old in text
    path = tmp_path / "bad.urdf"
    path.write_text(text.replace(old, new, 1))
    write_stl(tmp_path / "x.stl")
    return path


@pytest.mark.parametrize(
    ("old", "new", "reason"),
    [
        ('<mass value="1"/>', '<mass value="-1"/>', "link 'arm': mass -1 is negative"),
        ('<mass value="1"/>', '<mass value="nan"/>', "link 'arm': <mass value=\"nan\"> is not finite"),
        ('<mass value="0.5"/>', '<mass value="inf"/>', "link 'tip': <mass value=\"inf\"> is not finite"),
        ('ixx="0.01" iyy="0.01" izz="0.01" ixy="0"', 'ixx="0.01" iyy="0.01" izz="0.01" ixy="0.5"', "link 'arm'"),
        ('izz="0.01"', 'izz="-0.01"', "link 'arm'"),
        ('ixx="0.01"', 'ixx="inf"', "link 'arm': <inertia ixx=\"inf\"> is not finite"),
        ('<origin xyz="0.4 0 0"/>', '<origin xyz="0.4 nan 0"/>', "joint 'j2': <origin xyz=\"0.4 nan 0\">"),
        ('<origin xyz="0.2 0 0"/>', '<origin xyz="0.2 0 0" rpy="0 inf 0"/>', "link 'arm': <origin rpy=\"0 inf 0\">"),
        ('<axis xyz="0 0 1"/>', '<axis xyz="0 0 0"/>', "joint 'j1': axis [0 0 0] is zero"),
        ('<axis xyz="0 0 1"/>', '<axis xyz="0 nan 1"/>', "joint 'j1': <axis xyz=\"0 nan 1\"> is not finite"),
        ('lower="-3" upper="3" effort="5"', 'lower="nan" upper="3" effort="5"', "joint 'j1': limit lower is NaN"),
        ('effort="0.2"', 'effort="-2"', "joint 'j2': limit effort = -2 is negative"),
    ],
    ids=[
        "negative-mass",
        "nan-mass",
        "inf-mass",
        "indefinite-inertia",
        "negative-moment",
        "inf-inertia",
        "nan-origin",
        "inf-rpy",
        "zero-axis",
        "nan-axis",
        "nan-limit",
        "negative-effort",
    ],
)
def test_unphysical_models_are_refused_naming_the_link_or_joint(tmp_path, old, new, reason):
    path = _arm(tmp_path, old, new)
    for visuals in (False, True):
        with pytest.raises(RobotLoadError) as info:
            load_robot(path, load_visuals=visuals)
        message = str(info.value)
        assert reason in message and str(path) in message and "\n" not in message
    if reason == "link 'arm'":  # the two indefinite inertias
        assert "not positive semi-definite" in str(info.value)


def test_an_indefinite_link_fixed_to_a_heavier_one_is_a_warning(tmp_path):
    extra = """<joint name="fix" type="fixed"><parent link="arm"/><child link="antenna"/></joint>
  <link name="antenna"><inertial><mass value="0.001"/>
    <inertia ixx="1e-6" iyy="1e-6" izz="1e-6" ixy="2e-6" ixz="0" iyz="0"/></inertial></link>"""
    path = tmp_path / "antenna.urdf"
    path.write_text(ARM.format(mesh="x.stl", extra=extra))
    robot = load_robot(path, load_visuals=False)
    assert len(robot.inertia_warnings) == 1
    assert "link 'antenna': inertia is not positive semi-definite" in robot.inertia_warnings[0]


def test_triangle_inequality_is_a_warning_not_an_error(tmp_path):
    path = _arm(tmp_path, 'ixx="0.01" iyy="0.01" izz="0.01"', 'ixx="0.01" iyy="0.01" izz="0.05"')
    robot = load_robot(path, load_visuals=False)
    assert robot.inertia_warnings == (
        "bad.urdf: link 'arm': principal moments (0.01, 0.01, 0.05) break the triangle inequality I1 + I2 >= I3",
    )
    assert robot.copy().inertia_warnings == robot.inertia_warnings
    assert robot.with_payload(1.0).inertia_warnings == robot.inertia_warnings
    assert load_robot(_arm(tmp_path, "x", "x"), load_visuals=False).inertia_warnings == ()


def test_the_thesis_models_load_and_report_their_idealized_inertias():
    arm = load_robot(ROOT / "urdf" / "arm_6dof.urdf", load_visuals=False)
    links = [w.split("'")[1] for w in arm.inertia_warnings]
    assert links == ["column", "wrist4", "wrist5", "wrist6"]  # a rod about its axis, thin discs
    assert load_robot(ROOT / "urdf" / "planar_2dof.urdf", load_visuals=False).inertia_warnings == ()  # point masses


# --- end-effector frames ------------------------------------------------------------------------------
BRANCHED = """<?xml version="1.0"?>
<robot name="gripper">
  <link name="base"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="palm"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <link name="palm"><inertial><mass value="1"/>
    <inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="f1" type="prismatic"><parent link="palm"/><child link="finger_left"/><axis xyz="0 1 0"/>
    <limit lower="0" upper="0.1" effort="1" velocity="1"/></joint>
  <link name="finger_left"><inertial><mass value="0.1"/>
    <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="f2" type="prismatic"><parent link="palm"/><child link="finger_right"/><axis xyz="0 -1 0"/>
    <limit lower="0" upper="0.1" effort="1" velocity="1"/></joint>
  <link name="finger_right"><inertial><mass value="0.1"/>
    <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
</robot>
"""


def test_no_silent_end_effector_fallback(tmp_path):
    path = tmp_path / "gripper.urdf"
    path.write_text(BRANCHED)
    with pytest.raises(RobotLoadError) as info:
        load_robot(path)
    message = str(info.value)
    assert message == (
        f"{path}: no known end-effector frame: give ee_frame (load_robot(..., ee_frame=...) or [robot] ee_frame); "
        "likely: finger_left, finger_right"
    )
    assert load_robot(path, ee_frame="palm").source.ee_frame == "palm"


@pytest.mark.parametrize("name", ["pr2", "baxter", "kinova"])
def test_branched_example_robot_data_models_need_ee_frame(name):
    with pytest.raises(RobotLoadError, match=f"^{name}: no known end-effector frame: .* likely: "):
        load_robot(name, load_visuals=False)


@pytest.mark.parametrize(
    ("source", "root", "frame"),
    [
        ("ur5", None, "tool0"),
        ("panda", None, "panda_hand_tcp"),
        ("tiago_no_hand", "planar", "arm_tool_link"),
        ("urdf/planar_2dof.urdf", None, "ee"),
        ("urdf/arm_6dof.urdf", None, "ee"),
        ("urdf/mmr_6dof.urdf", "planar", "ee"),
        ("urdf/ddmr.urdf", "planar", "base_link"),  # a bare base: its root link
    ],
)
def test_the_shipped_robots_keep_their_end_effector(source, root, frame):
    path = ROOT / source if source.startswith("urdf/") else source
    assert load_robot(path, root, load_visuals=False).source.ee_frame == frame


def test_a_serial_robot_uses_its_tip(tmp_path):
    path = tmp_path / "mybot.urdf"
    path.write_text(ARM.format(mesh="x.stl", extra=""))
    assert load_robot(path, load_visuals=False).source.ee_frame == "tip"


# --- effort limits ------------------------------------------------------------------------------------
def _spec(tmp_path, text: str) -> Path:
    path = tmp_path / "spec.toml"
    path.write_text(text)
    return path


ARM_SPEC = """
[robot]
urdf = "{urdf}"
[task]
kind = "joint"
duration = 0.5
q0 = [0.0, 0.0]
q_goal = [1.0, 0.5]
[controller]
kind = "fl-pd"
kp = 400.0
kd = 40.0
{sim}
"""


def _arm_run(tmp_path, sim: str = ""):
    from mmpc.app.experiment import run_spec
    from mmpc.app.spec import load_spec

    urdf = tmp_path / "mybot.urdf"
    urdf.write_text(ARM.format(mesh=MESH, extra=""))
    return run_spec(load_spec(str(_spec(tmp_path, ARM_SPEC.format(urdf=urdf, sim=sim))), []))


def test_effort_limits_are_reported_when_exceeded(tmp_path):
    from mmpc.app.notices import print_warnings, run_warnings

    result = _arm_run(tmp_path)  # meshes missing: a run loads no visuals
    excess = result.summary["metrics"]["exceeds_effort_limits"]
    assert [e["joint"] for e in excess] == ["j1", "j2"]
    assert [e["limit"] for e in excess] == [5.0, 0.2]
    peak = np.abs(result.recording.tau).max(axis=0)
    assert [e["max_abs_tau"] for e in excess] == peak.tolist() and np.all(peak > [5.0, 0.2])
    stream = io.StringIO()
    print_warnings(result, stream)
    lines = stream.getvalue().splitlines()
    assert lines == [f"mmpc: warning: {line}" for line in run_warnings(result)] and len(lines) == 2
    # its meshes are missing: no collision geometry, so no clearance, and it says so
    assert lines[0].startswith("mmpc: warning: mybot: clearance not computed: its collision geometry did not load")
    assert result.summary["scene"] == {"clearance": None, "note": lines[0].split("mybot: ", 1)[1]}
    assert lines[1].startswith("mmpc: warning: mybot: torques exceed the URDF effort limits") and "j1" in lines[1]


def test_effort_limits_are_enforced_with_tau_limit_urdf(tmp_path):
    result = _arm_run(tmp_path, '[sim]\ntau_limit = "urdf"')
    assert result.summary["metrics"]["exceeds_effort_limits"] is None
    peak = np.abs(result.recording.tau).max(axis=0)
    np.testing.assert_allclose(peak, [5.0, 0.2])  # saturated at the limits
    from mmpc.app.notices import run_warnings

    assert [w.split(": ", 2)[1] for w in run_warnings(result)] == ["clearance not computed"]  # no effort line


def test_tau_limit_urdf_needs_an_effort_limit_for_every_actuator(tmp_path):
    from mmpc.app.experiment import run_spec
    from mmpc.app.spec import load_spec
    from mmpc.errors import SpecError

    urdf = tmp_path / "mybot.urdf"
    urdf.write_text(ARM.format(mesh=MESH, extra="").replace('effort="0.2"', 'effort="0"'))
    spec = load_spec(str(_spec(tmp_path, ARM_SPEC.format(urdf=urdf, sim='[sim]\ntau_limit = "urdf"'))), [])
    with pytest.raises(SpecError, match=r"\[sim\] tau_limit: 'urdf': the URDF gives no effort limit to j2$"):
        run_spec(spec)
    with pytest.raises(SpecError, match="tau_limit: must be numbers or 'urdf'"):
        load_spec(str(_spec(tmp_path, ARM_SPEC.format(urdf=urdf, sim='[sim]\ntau_limit = "yes"'))), [])


def test_panda_at_omega0_20_exceeds_its_87_nm_joints():
    from mmpc.app.experiment import run_spec
    from mmpc.app.spec import load_spec

    spec = load_spec("panda_mpc", ["task.duration=0.3", "controller.omega0=20.0"])
    excess = run_spec(spec).summary["metrics"]["exceeds_effort_limits"]
    assert excess and all(e["max_abs_tau"] > e["limit"] for e in excess)
    assert {e["limit"] for e in excess} <= {87.0, 12.0}


def test_package_dirs_in_a_spec_are_relative_to_it(tmp_path):
    from mmpc.app.build import build_robot
    from mmpc.app.spec import load_spec

    urdf = ros_package(tmp_path / "ws")
    text = ARM_SPEC.format(urdf=urdf, sim="").replace("[task]", 'package_dirs = ["ws"]\n[task]')
    robot = build_robot(load_spec(str(_spec(tmp_path, text)), []), load_visuals=True)
    assert robot.visual_model.ngeoms == 2
    assert robot.source.package_dirs == (str((tmp_path / "ws").resolve()),)


# --- tune --tau-max ------------------------------------------------------------------------------------
def test_tau_max_one_value_or_one_per_joint():
    from mmpc.app.tune_cli import parse_tau_max, tau_max_for
    from mmpc.errors import ParameterError

    assert tau_max_for(None, 2) is None
    assert tau_max_for(50.0, 2) == 50.0
    assert tau_max_for("50", 2) == 50.0
    assert tau_max_for("87,12", 2) == (87.0, 12.0)
    assert parse_tau_max("1, 2,3") == (1.0, 2.0, 3.0)
    with pytest.raises(ParameterError, match=r"--tau-max '87,12,5': 3 values for 2 joints"):
        tau_max_for("87,12,5", 2)
    with pytest.raises(ParameterError, match="expected a number or comma-separated numbers"):
        parse_tau_max("87;12")
    with pytest.raises(ParameterError, match="must be > 0"):
        parse_tau_max("87,-1")


def test_per_joint_torque_constraints_in_the_sweep_and_pso():
    from mmpc.tune.pso import ArmConstraints
    from mmpc.tune.sweep import feasible_mask

    tmax = np.array([[10.0, 1.0], [10.0, 3.0], [30.0, 1.0]])
    tmin = -tmax
    settle = np.zeros((3, 2))
    div = np.zeros(3, dtype=bool)
    assert feasible_mask(tmax, tmin, settle, div, (20.0, 2.0), None).tolist() == [True, False, False]
    assert feasible_mask(tmax, tmin, settle, div, 20.0, None).tolist() == [True, True, False]
    assert ArmConstraints((20.0, 2.0)).tau_max == (20.0, 2.0)


# --- [plant] in every task kind -------------------------------------------------------------------------
def test_a_payload_changes_the_mobile_manipulator_metrics():
    from mmpc.app.experiment import run_spec
    from mmpc.app.spec import load_spec

    def metrics(payload: float) -> dict:
        spec = load_spec("tiago_mmr", ["task.duration=0.4", f"plant.payload={payload}"])
        return run_spec(spec).summary["metrics"]

    nominal, heavy = metrics(0.0), metrics(5.0)
    assert heavy["arm_max_abs_tau"] > nominal["arm_max_abs_tau"] + 1.0  # the arm holds 5 kg more
    assert heavy["energy"] != nominal["energy"]


def test_inertia_scale_changes_the_mobile_manipulator_plant_not_its_controller():
    from mmpc.app.experiment import run_spec
    from mmpc.app.spec import load_spec

    spec = load_spec("thesis_mmr_6dof", ["task.duration=0.3", "plant.inertia_scale=2.0"])
    result = run_spec(spec)
    nominal = run_spec(load_spec("thesis_mmr_6dof", ["task.duration=0.3"]))
    assert result.summary["controller"] == nominal.summary["controller"]
    assert result.summary["metrics"]["wheel_max_abs_tau"] != nominal.summary["metrics"]["wheel_max_abs_tau"]


def test_tune_sweep_with_one_torque_limit_per_joint(capsys):
    import argparse
    import json

    from mmpc.app.tune_cli import run_tune
    from mmpc.errors import ParameterError

    args = argparse.Namespace(
        spec="thesis_2dof_mpc",
        method="sweep",
        set=["task.duration=1.0"],
        omega0="2:6:1",
        tau_max="100,50",  # what `--tau-max 100,50` gives once the parser passes the text through
        settling_max=None,
        jobs=1,
        scheduler=None,
        plots=None,
        json=True,
    )
    assert run_tune(args) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["constraints"]["tau_max"] == [100.0, 50.0]
    peaks = np.maximum(np.abs(out["tau_max"]), np.abs(out["tau_min"]))
    feasible = np.all(peaks <= [100.0, 50.0], axis=1) & ~np.array(out["diverged"])
    assert [list(x) for x in out["intervals"]] == [[2.0, 3.0]]
    assert feasible.tolist() == [True, True, False, False, False]
    args.tau_max = "100,50,3"
    with pytest.raises(ParameterError, match="3 values for 2 joints"):
        run_tune(args)
