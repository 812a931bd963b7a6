"""Issue #19 in specs: the min_time reference kind, the fast fl-cmpc spec, the velocity metrics."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from mmpc.app.build import velocity_excess
from mmpc.app.experiment import run_spec
from mmpc.app.spec import load_spec
from mmpc.errors import SpecError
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


def test_fast_cmpc_settles_near_the_free_path_bound() -> None:
    """controllers/thesis_2dof_cmpc_fast.toml: within 1.05 x the minimum time of the same transcription, every limit
    honoured on the RK4 plant (torque by construction, speed and position through the QP). A coarse transcription
    (20 intervals) keeps the test short; bench/near_limit.py runs the spec as shipped (60 intervals)."""
    from mmpc.plan import min_time_reference

    spec = load_spec(ROOT / "controllers" / "thesis_2dof_cmpc_fast.toml", ["task.intervals=20", "task.duration=1.0"])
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
