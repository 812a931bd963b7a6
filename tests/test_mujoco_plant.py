"""The MuJoCo plant (mmpc.sim.mujoco_plant) against Pinocchio: the generated model's forward dynamics equal ABA, the
closed loops of the arm specs agree, the base rolls on its wheels by friction and slips without it, and the
``[plant]`` keys fail with one line."""

from __future__ import annotations

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from mmpc import load_robot  # noqa: E402
from mmpc.app.spec import load_spec  # noqa: E402
from mmpc.base import DiffDriveModel  # noqa: E402
from mmpc.control import ComputedTorque, PDLaw  # noqa: E402
from mmpc.errors import ParameterError, SpecError  # noqa: E402
from mmpc.plan import JointSetpoint  # noqa: E402
from mmpc.sim import (  # noqa: E402
    ArmPlant,
    ContactSettings,
    MujocoArmPlant,
    MujocoBasePlant,
    SimSettings,
    balance_inertias,
    plant_engine,
    simulate,
)

ARMS = ["ur5", "panda", "urdf/arm_3dof.urdf", "urdf/arm_6dof.urdf"]


def _robot(name: str, visuals: bool = False):  # type: ignore[no-untyped-def]
    """The robot; with its shapes (slower: meshes) where MuJoCo collides them with the ground."""
    return load_robot(name if not name.startswith("urdf/") else f"{pytest.ROOT}/{name}", load_visuals=visuals)


@pytest.fixture(autouse=True, scope="module")
def _root(request: pytest.FixtureRequest) -> None:
    pytest.ROOT = str(request.config.rootpath)  # type: ignore[attr-defined]


def test_balance_keeps_the_largest_moment_and_restores_the_triangle_inequality() -> None:
    robot = _robot("urdf/arm_6dof.urdf")
    balanced, changes = balance_inertias(robot)
    assert changes and balanced is not robot
    by_joint = {c.joint: c for c in changes}
    for j in range(1, robot.model.njoints):
        before, after = robot.model.inertias[j], balanced.model.inertias[j]
        m = np.sort(np.linalg.eigvalsh(after.inertia))
        assert m[0] + m[1] >= m[2] * (1 - 1e-12)  # a rigid body's moments
        assert m[0] > 0 and after.mass > 0  # MuJoCo's minimum
        np.testing.assert_array_equal(after.lever, before.lever)
        change = by_joint.get(robot.model.names[j])
        if change is not None and change.reason.startswith("balanced"):
            assert max(change.after) == max(change.before)  # the moment about the joint's axis is kept
    column = by_joint["joint1"]
    assert column.before == (0.0, 0.0, 0.5) and column.after == (0.25, 0.25, 0.5) and column.reason == "balanced"
    ur5 = _robot("ur5")
    assert balance_inertias(ur5) == (ur5, ())  # a physical robot is left alone


@pytest.mark.parametrize("name", ARMS)
def test_mujoco_forward_dynamics_equal_aba(name: str) -> None:
    """The generated MjModel is the Pinocchio model: qacc = ABA(q, v, tau) at random states (no ground)."""
    plant = MujocoArmPlant(_robot(name), ground=False)
    oracle = ArmPlant(plant.robot)  # the same (balanced) inertias
    rng = np.random.default_rng(3)
    for _ in range(3):
        q = plant.robot.random_configuration(rng)
        v, tau = rng.normal(size=plant.nw), rng.normal(size=plant.nu)
        a_mj, a_pin = plant.rates(q, v, tau)[1], oracle.rates(q, v, tau)[1]
        assert np.abs(a_mj - a_pin).max() <= 1e-9 * max(1.0, np.abs(a_pin).max())


GOALS = {
    "ur5": ([0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0], [1.0, -1.0, 1.2, -1.8, -1.2, 0.5]),
    "panda": (
        [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785, 0.02, 0.02],
        [0.5, -0.3, 0.3, -2.0, 0.2, 1.8, 0.5, 0.02, 0.02],
    ),
    "urdf/arm_3dof.urdf": ([0.785, 1.047, 0.0], [-1.571, 0.785, 0.524]),
}


@pytest.mark.parametrize("integrator", ["rk4", "semi_implicit_euler"])
@pytest.mark.parametrize("name", list(GOALS))
def test_arm_closed_loops_agree(name: str, integrator: str) -> None:
    """Issue #21's target: the same controller on MuJoCo and on Pinocchio, same integrator class and dt, q within
    1e-3 rad at every instant (measured: ~1e-15, docs/sim_to_sim.md)."""
    robot = _robot(name, visuals=True)
    q0, goal = (np.array(x) for x in GOALS[name])
    settings = SimSettings(duration=0.5, integrator=integrator)
    mj = MujocoArmPlant(robot, ground=name != "urdf/arm_3dof.urdf")  # the planar arm swings below its base
    recs = []
    for plant in (ArmPlant(mj.robot), mj):
        ctrl = ComputedTorque(robot, PDLaw.create(25.0, 10.0, robot.nv), JointSetpoint(goal))
        recs.append(simulate(plant, ctrl, q0, np.zeros(robot.nv), settings))
    assert np.abs(recs[0].q[-1] - q0).max() > 0.05  # it moved
    assert np.abs(recs[0].q - recs[1].q).max() <= 1e-3


def test_the_ground_stops_an_arm_that_reaches_it() -> None:
    """With the ground, the thesis 3-DOF arm swinging below its base is stopped by the floor (it is not without)."""
    robot = _robot("urdf/arm_3dof.urdf", visuals=True)
    q0, goal = (np.array(x) for x in GOALS["urdf/arm_3dof.urdf"])
    out = {}
    for ground in (True, False):
        ctrl = ComputedTorque(robot, PDLaw.create(25.0, 10.0, 3), JointSetpoint(goal))
        rec = simulate(MujocoArmPlant(robot, ground=ground), ctrl, q0, np.zeros(3), SimSettings(duration=2.0))
        out[ground] = np.abs(rec.q[-1] - goal).max()
    assert out[False] < 0.02 < out[True]


def _ddmr_run(friction: float, torque: float, duration: float = 1.0) -> MujocoBasePlant:
    robot = load_robot(f"{pytest.ROOT}/urdf/ddmr.urdf", "planar", load_visuals=True)
    plant = MujocoBasePlant(DiffDriveModel(robot), ContactSettings(friction=friction), log_every=5)
    q, w = robot.neutral(), np.zeros(2)
    for _ in range(round(duration / 1e-3)):
        q, w, _ = plant.native_step(q, w, np.full(2, torque), 1e-3, True)
    return plant


def test_wheels_roll_by_friction_and_slip_without_it() -> None:
    """A wheel torque of 0.5 N m rolls the base (slip ratio ~0, the base moves R φ); on ice (μ = 0.05) the same torque
    asks the ground for more than μ N and the wheels spin.

    Rolling, each wheel needs the ground force F = τ/R · m R²/2 / (I_w + m R²/2) (the base's mass m = 1.2 kg shared by
    two wheels of inertia I_w = 0.1 kg m², R = 0.15 m): F ≈ 0.40 N; each carries N ≈ 4.7 N (the caster the rest), so
    μ N = 4.7 N with grip, 0.24 N on ice."""
    grip, ice = _ddmr_run(1.0, 0.5, 0.6), _ddmr_run(0.05, 0.5, 0.6)
    g, i = grip.contact_log(), ice.contact_log()
    moved = grip.mj_data.qpos[0]
    phi = grip.mj_data.qpos[grip._dof[0]]
    assert moved > 0.05 and moved == pytest.approx(0.15 * phi, rel=0.05)
    # MuJoCo's friction is soft: rolling creeps by ~2 % (measured), spinning on ice is ~30 %
    assert np.abs(g.slip_ratio[-1]).max() < 0.05 and np.abs(i.slip_ratio[-1]).min() > 0.2
    weight = sum(grip.mj_model.body_mass) * 9.81
    assert g.normal_force[-1].sum() == pytest.approx(weight, rel=0.6)  # the wheels carry part, the caster the rest
    assert g.metrics().max_tilt < 0.05


def test_base_plant_reads_the_pose_from_the_free_joint() -> None:
    robot = load_robot(f"{pytest.ROOT}/urdf/ddmr.urdf", "planar", load_visuals=True)
    base = DiffDriveModel(robot)
    plant = MujocoBasePlant(base)
    q0 = robot.neutral()
    q0[:3] = (1.0, -2.0, 3.0)  # yaw near pi: unwrapped across ±pi
    q, w = q0, np.zeros(2)
    for _ in range(200):
        q, w, _ = plant.native_step(q, w, np.array([0.05, -0.05]), 1e-3, False)  # turn in place, yaw grows
    assert np.hypot(*(q[:2] - q0[:2])) < 1e-2
    assert q[2] > 3.0 and abs(np.hypot(q[3], q[4]) - 1) < 1e-12
    assert plant.casters == ("chassis_1",)
    with pytest.raises(ParameterError, match="own current state"):
        plant.rates(q0, np.zeros(2), np.zeros(2))


def test_engine_registry_and_plant_keys(tmp_path) -> None:  # type: ignore[no-untyped-def]
    assert plant_engine("mujoco").reads_contact and not plant_engine("pinocchio").reads_contact
    with pytest.raises(ParameterError, match="'pinocchio', 'mujoco'"):
        plant_engine("bullet")
    root = pytest.ROOT  # type: ignore[attr-defined]
    base = f'[robot]\nurdf = "{root}/urdf/arm_3dof.urdf"\n[task]\nq0 = [0.0, 0.0, 0.0]\nq_goal = [0.1, 0.1, 0.1]\n'
    base += 'duration = 0.1\n[controller]\nkind = "fl-mpc"\ncost = "velocity"\nomega0 = 5.0\nzeta = 0.8\n'
    from mmpc.app.experiment import run_spec

    for plant, match in [
        ('engine = "bullet"', r"\[plant\] engine: must be one of 'pinocchio', 'mujoco'"),
        ("friction = 0.5", r"\[plant\] friction: applies to engine = 'mujoco', not to engine = 'pinocchio'"),
        ('engine = "mujoco"\ncontact = {stiffness = 1.0}', r"\[plant\] contact: unknown key\(s\) stiffness"),
        ('engine = "mujoco"\nfriction = -1.0', r"\[plant\] friction: must be >= 0"),
        ('engine = "mujoco"\ncontact = {cone = "round"}', "cone must be 'elliptic' or 'pyramidal'"),
    ]:
        path = tmp_path / "s.toml"
        path.write_text(base + "[plant]\n" + plant + "\n")
        with pytest.raises(SpecError, match=match):
            run_spec(load_spec(path))


def test_mobile_manipulator_runs_on_mujoco_standing_on_its_wheels() -> None:
    """The thesis task with a floor-free start (tests/data) on MuJoCo, the first second: the base stands (no tilt),
    rolls without lateral slip, the wheels carry it; the summary reports the engine and the inertia changes.
    The whole run (110 s) is in docs/sim_to_sim.md: the end effector ends 0.07 mm from N."""
    from mmpc.app.experiment import run_spec

    spec = load_spec(f"{pytest.ROOT}/tests/data/thesis_mmr_6dof_floor_free.toml", ["task.duration=1.0"])
    result = run_spec(spec)
    plant = result.summary["plant"]
    assert plant["engine"] == "mujoco" and plant["casters"] == ["chassis_1"]
    assert {c["link"] for c in plant["inertia_changes"]} >= {"base_link", "column", "wrist4"}
    contact = plant["wheel_contact"]
    assert contact["max_tilt"] < 0.01 and contact["max_lateral_slip"] < 1e-3 and contact["min_normal_force"] > 1.0
    assert np.isfinite(result.recording.q).all()


def test_compare_plants_command(capsys) -> None:  # type: ignore[no-untyped-def]
    from mmpc.app.cli import main

    assert main(["compare-plants", "ur5_mpc", "--set", "task.duration=0.3"]) == 0
    out = capsys.readouterr().out
    assert "max |q_mujoco - q_pinocchio|" in out and "max |tau|" in out
    assert main(["compare-plants", "ur5_mpc", "--set", 'plant.engine="bullet"']) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "[plant] engine: must be one of 'pinocchio', 'mujoco'" in err[0]


def test_sim_to_sim_page_commands_run(capsys) -> None:  # type: ignore[no-untyped-def]
    """The `mmpc ...` lines of docs/sim_to_sim.md run (shortened: the last --set of the duration wins)."""
    import shlex
    from pathlib import Path

    from mmpc.app.cli import main

    page = Path(pytest.ROOT, "docs", "sim_to_sim.md").read_text()  # type: ignore[attr-defined]
    commands = [line.strip() for line in page.splitlines() if line.startswith("    mmpc ")]
    assert len(commands) >= 3
    for command in commands:
        assert main([*shlex.split(command)[1:], "--set", "task.duration=0.1"]) == 0, command
    assert "max |q_mujoco - q_pinocchio|" in capsys.readouterr().out


@pytest.mark.parametrize(
    "command", [["tune", "thesis_2dof_mpc", "--method", "sweep"], ["robustness", "thesis_2dof_mpc"]]
)
def test_pinocchio_only_commands_refuse_another_engine(command: list[str], capsys) -> None:  # type: ignore[no-untyped-def]
    from mmpc.app.cli import main

    assert main([*command, "--set", 'plant.engine="mujoco"']) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"mmpc {command[0]} simulates on the Pinocchio plant" in err[0]


def test_compare_plants_separates_the_inertia_change_from_the_engine() -> None:
    """The thesis 6-DOF arm (no ground): MuJoCo differs from Pinocchio by the balanced inertias; from the Pinocchio
    plant given the same inertias (engine "pinocchio_balanced") by round-off."""
    from mmpc.app.compare_plants import compare_plants

    spec = load_spec(f"{pytest.ROOT}/controllers/thesis_6dof_copso.toml", ["task.duration=0.5", 'plant.ground="none"'])
    c = compare_plants(spec)
    assert c.max_q_difference is not None and c.max_q_difference > 1e-3  # the balanced wrists and column
    assert c.max_q_difference_same_inertias is not None and c.max_q_difference_same_inertias < 1e-12


def test_the_thesis_base_lifts_its_caster_beyond_the_static_limit() -> None:
    """The wheels' torque pitches the chassis back (its reaction); the chassis (m_c = 1 kg, centre of mass d = 0.1 m
    ahead of the axle) holds its caster down while τ_R + τ_L < m_c g d = 0.98 N m (statics): below, the base stays
    level; above, it rears up (why the thesis's base overturns on MuJoCo under its controllers' torques)."""
    below, above = _ddmr_run(1.0, 0.35, 0.6), _ddmr_run(1.0, 0.75, 0.6)
    assert below.contact_log().metrics().max_tilt < 0.01 < 0.1 < above.contact_log().metrics().max_tilt


def test_the_simulator_timing_is_the_same_on_both_engines() -> None:
    """Control period (ZOH), actuation delay, encoder noise and a payload mismatch on the UR5: the two engines give
    the same trajectory to round-off, so the timing lives in the simulator, not in the plant."""
    from mmpc.app.compare_plants import compare_plants

    overrides = [
        "task.duration=0.3",
        "sim.control_period=0.004",
        "sim.delay_steps=2",
        "sim.noise_std=1e-4",
        "plant.payload=2.0",
    ]
    c = compare_plants(load_spec(f"{pytest.ROOT}/controllers/ur5_mpc.toml", overrides))
    assert c.max_q_difference is not None and c.max_q_difference < 1e-12


@pytest.mark.parametrize("engine", ["mujoco", "pinocchio_balanced"])
def test_an_omni_base_on_another_engine_is_refused_by_name(engine: str, capsys) -> None:  # type: ignore[no-untyped-def]
    """The MuJoCo model has a differential drive's rolling wheels only: an omni base's mecanum rollers would be
    a different robot, so the run is refused with one line rather than simulated on something else."""
    from mmpc.app.cli import main

    assert main(["run", "ur5_omni", "--set", f'plant.engine="{engine}"', "--set", "task.duration=0.1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "mecanum rollers are not modelled" in err[0], err


def test_the_docs_table_reports_a_spec_mujoco_refuses() -> None:
    """The sim-to-sim page's generator keeps a shipped spec whose base MuJoCo does not model (an omnidirectional
    one): its Pinocchio run, and the refusal as the MuJoCo run's error."""
    from pathlib import Path

    from mmpc.app.compare_plants import compare_or_refused, markdown_table

    c = compare_or_refused(Path(f"{pytest.ROOT}/controllers/panda_omni.toml"), ("task.duration=0.1",))  # type: ignore[attr-defined]
    assert "error" not in c.summaries["pinocchio"] and "not a 'OmniBase' base" in c.summaries["mujoco"]["error"]
    rows = {label: (p, m) for label, _, p, m in c.rows()}
    assert rows["run"][0] == "ok" and rows["max |tau|"][1] is None
    assert "panda_omni" in markdown_table([c])
