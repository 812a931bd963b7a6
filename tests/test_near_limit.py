"""Issue #19 in specs: the min_time reference kind, the fast fl-cmpc spec, the velocity metrics."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from mmpc.app.build import velocity_excess
from mmpc.app.experiment import run_spec
from mmpc.app.spec import load_spec
from mmpc.errors import ParameterError, SpecError
from mmpc.robot import load_robot

ROOT = Path(__file__).resolve().parents[1]
SPEC_2DOF = ROOT / "controllers" / "thesis_2dof_mpc.toml"


def test_velocity_excess_against_the_urdf() -> None:
    robot = load_robot(str(ROOT / "urdf/planar_2dof.urdf"), load_visuals=False)  # 20 rad/s on both joints
    v = np.array([[1.0, -3.0], [-21.5, 2.0], [4.0, 19.0]])
    peak, excess = velocity_excess(robot, v)
    assert peak == [21.5, 19.0]
    assert excess is not None and [e.as_dict() for e in excess] == [
        {"joint": "joint1", "max_abs_v": 21.5, "limit": 20.0}
    ]
    assert velocity_excess(robot, v[[0, 2]])[1] is None


def test_run_reports_max_abs_v() -> None:
    res = run_spec(load_spec(SPEC_2DOF, ["task.duration=0.5"]))
    m = res.summary["metrics"]
    assert m["max_abs_v"] == pytest.approx(np.abs(res.recording.w).max(axis=0).tolist(), rel=0, abs=0)
    assert m["exceeds_velocity_limits"] is None or all(e["max_abs_v"] > 20.0 for e in m["exceeds_velocity_limits"])


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("task.margin=1.5", "margin: must be in (0, 1]"),
        ("task.intervals=0", "intervals: must be > 0"),
        ("task.reference='nope'", "reference: must be one of"),
    ],
)
def test_min_time_keys_errors(override: str, message: str) -> None:
    with pytest.raises(SpecError, match=message.replace("(", r"\(").replace("]", r"\]")):
        load_spec(ROOT / "controllers" / "thesis_2dof_cmpc_fast.toml", [override])


#: the measured computing delay of the fast specs on an unloaded machine (every solve < 1 ms, rounded up to the step)
FIXED_DELAY = "sim.compute_delay=1e-3"


def test_fast_cmpc_settles_near_the_free_path_bound() -> None:
    """controllers/thesis_2dof_cmpc_fast.toml: within 1.05 x the minimum time of the same transcription, every limit
    honoured on the RK4 plant (torque by construction, speed and position through the QP). A coarse transcription
    (20 intervals) keeps the test short; bench/near_limit.py runs the spec as shipped (60 intervals). The spec's
    measured computing delay is replaced by its value on an unloaded machine, one 1 ms step (every solve is well under
    1 ms and is rounded up to the step): measured on a loaded machine it is 2 ms at times and the test would depend
    on the load."""
    from mmpc.plan import min_time_reference

    spec = load_spec(
        ROOT / "controllers" / "thesis_2dof_cmpc_fast.toml", ["task.intervals=20", "task.duration=1.0", FIXED_DELAY]
    )
    res = run_spec(spec)
    m = res.summary["metrics"]
    robot = res.robot
    q0 = np.array(spec.task.q0)
    bound = min_time_reference(robot, q0, np.array(spec.task.q_goal), 100.0, intervals=20).duration
    assert max(m["settling_time"]) <= 1.05 * bound
    assert m["max_abs_tau"] <= 100.0 and m["exceeds_effort_limits"] is None
    assert max(m["max_abs_v"]) <= 20.0 and m["exceeds_velocity_limits"] is None


def test_waypoints_reference_in_a_spec(tmp_path: Path) -> None:
    """reference = "waypoints": q0 → waypoints → q_goal retimed (URDF's 100 N m and 20 rad/s), the same as the
    library call; a .csv of the same waypoints gives the same reference."""
    from mmpc.plan import retime_waypoints

    over = ["task.reference='waypoints'", "task.waypoints=[[0.3, 0.5]]", "task.margin=0.95", "task.duration=1.5"]
    res = run_spec(load_spec(SPEC_2DOF, over))
    robot = res.robot
    q0, qg = np.array([np.pi / 2, -np.pi / 2]), np.array([-np.pi / 2, np.pi / 2])
    ref = retime_waypoints(robot, [q0, [0.3, 0.5], qg], tau_max=100.0, v_max=20.0, margin=0.95)
    y_ref = res.recording.y_ref
    assert np.allclose(y_ref, ref.sample_many(res.recording.t).pos, atol=1e-12)
    (tmp_path / "path.csv").write_text("q1,q2\n0.3,0.5\n")
    spec = tmp_path / "w.toml"
    spec.write_text(SPEC_2DOF.read_text().replace('urdf = "../urdf/', f'urdf = "{ROOT}/urdf/'))
    res2 = run_spec(load_spec(spec, [*over[:1], "task.waypoints_file='path.csv'", *over[2:]]))
    assert np.array_equal(res2.recording.y_ref, y_ref)
    with pytest.raises(SpecError, match="give one of waypoints or waypoints_file"):
        run_spec(load_spec(SPEC_2DOF, over[:1]))


def test_samples_reference_in_a_spec(tmp_path: Path) -> None:
    from mmpc.plan import retime_waypoints

    robot = load_robot(str(ROOT / "urdf/planar_2dof.urdf"), load_visuals=False)
    q0, qg = np.array([np.pi / 2, -np.pi / 2]), np.array([-np.pi / 2, np.pi / 2])
    ref = retime_waypoints(robot, [q0, qg], v_max=2.0, a_max=5.0)
    t = np.linspace(0.0, ref.duration, 200)
    s = ref.sample_many(t)
    np.savez(tmp_path / "traj.npz", t=t, q=s.pos, v=s.vel, a=s.acc)
    over = ["task.reference='samples'", f"task.samples_file='{tmp_path / 'traj.npz'}'", "task.duration=2.5"]
    res = run_spec(load_spec(SPEC_2DOF, over))
    mid = res.recording.t < ref.duration
    assert np.abs(res.recording.y_ref[mid] - ref.sample_many(res.recording.t[mid]).pos).max() < 1e-4
    np.savez(tmp_path / "traj.npz", t=t, q=s.pos[::-1])
    with pytest.raises(SpecError, match="its first q"):
        run_spec(load_spec(SPEC_2DOF, over))


def test_json_reports_the_planned_duration() -> None:
    from mmpc.plan import retime_waypoints

    over = ["task.reference='waypoints'", "task.waypoints=[[0.3, 0.5]]", "task.margin=0.95", "task.duration=0.3"]
    res = run_spec(load_spec(SPEC_2DOF, over))
    q0, qg = np.array([np.pi / 2, -np.pi / 2]), np.array([-np.pi / 2, np.pi / 2])
    ref = retime_waypoints(res.robot, [q0, [0.3, 0.5], qg], tau_max=100.0, v_max=20.0, margin=0.95)
    assert res.summary["task"]["reference"] == {"kind": "waypoints", "duration": ref.duration}
    assert "reference" not in run_spec(load_spec(SPEC_2DOF, ["task.duration=0.3"])).summary["task"]


def test_mean_feedforward_follows_a_switch_between_samples(tmp_path: Path) -> None:
    """A turntable (I q̈ = τ, no gravity) tracking a bang-bang motion whose switch falls between two 1 ms samples:
    fl-cmpc with feedforward = "mean" holds the reference's mean acceleration over each step, so the plant's
    velocity matches at every sample and the position misses by at most ½ jump Δ² once; the sample's acceleration
    held over the switching step leaves a speed error that the feedback takes its time to remove."""
    from mmpc.control.constrained import ConstrainedMPC
    from mmpc.plan import MinTimeReference
    from mmpc.sim import ArmPlant, SimSettings, simulate

    path = tmp_path / "turntable.urdf"
    path.write_text(
        '<robot name="t"><link name="base"/><joint name="j" type="revolute"><parent link="base"/><child link="arm"/>'
        '<axis xyz="0 0 1"/><limit lower="-10" upper="10" effort="50" velocity="100"/></joint><link name="arm">'
        '<inertial><origin xyz="0.5 0 0"/><mass value="2"/><inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/>'
        "</inertial></link></robot>"
    )
    robot = load_robot(str(path), load_visuals=False)
    h, acc = 0.1234, 20.0  # switch at 0.1234 s: between the samples 0.123 and 0.124
    ref = MinTimeReference(
        2 * h,
        np.array([[0.0], [0.5 * acc * h * h], [acc * h * h]]),
        np.array([[0.0], [acc * h], [0.0]]),
        np.array([[acc], [-acc]]),
    )
    errors = {}
    for ff in ("sample", "mean"):
        ctrl = ConstrainedMPC(robot, ref, 25.0, 10.0, 20, 1e-3, 50.0, feedforward=ff)
        rec = simulate(ArmPlant(robot), ctrl, [0.0], [0.0], SimSettings(dt=1e-3, duration=0.4, integrator="rk4"))
        errors[ff] = float(np.abs(rec.q[:, 0] - ref.sample_many(rec.t).pos[:, 0]).max())
    assert errors["mean"] <= 0.5 * 2 * acc * 1e-6 + 1e-9  # ½ |jump| Δ², the jump being 2 acc
    assert errors["sample"] > 10 * errors["mean"]


def test_fast_cmpc_on_the_6dof_arm_settles_near_its_free_path_bound() -> None:
    """controllers/thesis_6dof_cmpc_fast.toml (URDF limits 100 N m, 10 rad/s) on a coarse transcription (16
    intervals): within 1.10 x the minimum time of the same transcription at 100 % of the limits, under the
    computing delay (fixed at the 1 ms step, as in the 2-DOF test), every limit honoured on the RK4 plant.
    bench/near_limit.py arms: the shipped spec with the measured delay."""
    from mmpc.plan import min_time_reference

    spec = load_spec(
        ROOT / "controllers" / "thesis_6dof_cmpc_fast.toml", ["task.intervals=16", "task.duration=0.5", FIXED_DELAY]
    )
    res = run_spec(spec)
    m = res.summary["metrics"]
    q0, qg = np.array(spec.task.q0), np.array(spec.task.q_goal)
    bound = min_time_reference(res.robot, q0, qg, 100.0, intervals=16).duration
    assert max(m["settling_time"]) <= 1.10 * bound
    assert m["max_abs_tau"] <= 100.0 and m["exceeds_effort_limits"] is None
    assert max(m["max_abs_v"]) <= 10.0 and m["exceeds_velocity_limits"] is None


def test_viability_rows_hold_the_position_limit_over_the_braking_horizon(turntable) -> None:
    """A turntable (|τ| ≤ 5 N m on I = 0.5 kg m²: 10 rad/s² of deceleration, |v| ≤ 4 rad/s) sent to 0.999 rad with
    q_max = 1 rad: braking from 4 rad/s takes 0.8 rad, far beyond a 20 ms horizon, so the position rows alone overrun
    the limit (by 0.40 rad, bench/near_limit.py brake); the viability rows at 80 % of the deceleration hold it."""
    from mmpc.control.constrained import ConstrainedMPC
    from mmpc.plan.trajectory import JointSetpoint
    from mmpc.sim import ArmPlant, SimSettings, simulate

    robot = turntable
    peak = {}
    for brake in (None, 8.0):
        ctrl = ConstrainedMPC(robot, JointSetpoint([0.999]), 400.0, 40.0, 20, 1e-3, 5.0, brake_acceleration=brake)
        rec = simulate(ArmPlant(robot), ctrl, [-3.0], [0.0], SimSettings(dt=1e-3, duration=1.5, integrator="rk4"))
        peak[brake] = float(rec.q[:, 0].max())
        assert np.abs(rec.tau).max() <= 5.0 + 1e-9
    assert peak[None] > 1.1
    assert peak[8.0] <= 1.0 + 1e-6
    with pytest.raises(ParameterError, match="brake_acceleration"):
        ConstrainedMPC(robot, JointSetpoint([0.0]), 400.0, 40.0, 20, 1e-3, 5.0, brake_acceleration=0.0)


@pytest.mark.parametrize(
    ("params", "message"),
    [
        ("{brake_acceleration=[1.0]}", "params.brake_acceleration: has 1 values, expected 2"),
        ("{brake_acceleration=-1.0}", "brake_acceleration = [-1.0, -1.0] [rad/s²] must be finite and > 0"),
        ("{brake_acceleration='x'}", "params.brake_acceleration: has the wrong type"),
        ("{feedforward='middle'}", "feedforward = 'middle' must be 'sample' or 'mean'"),
    ],
)
def test_cmpc_params_errors(params: str, message: str, capsys: pytest.CaptureFixture[str]) -> None:
    from mmpc.app.cli import main

    spec = str(ROOT / "controllers" / "thesis_2dof_cmpc_fast.toml")
    assert main(["run", spec, "--set", "task.intervals=8", "--set", f"controller.params={params}"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("mmpc: error: ") and message in err[0]
