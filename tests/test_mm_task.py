"""The chapter 4 mobile-manipulator task on the coupled plant: plan checks, phases, end-effector error."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from mmpc.app.cli import main
from mmpc.app.experiment import run_spec
from mmpc.app.spec import load_spec
from mmpc.errors import PlanningError

ROOT = Path(__file__).resolve().parents[1]
THESIS = ROOT / "controllers/thesis_mmr_6dof.toml"
# a shorter version of the thesis task: the same geometry, the base drives 8 m in 6 s
SHORT = ["task.base_start=[23.0, 39.0]", "task.travel_time=6.0", "task.duration=11.0"]


@pytest.fixture(scope="module")
def results():
    out = {}
    for name, extra in {
        "decoupled": [],
        "coupled": ['controller.model="coupled"'],
        "whole_body": ['task.mode="whole_body"'],
    }.items():
        out[name] = run_spec(load_spec(THESIS, SHORT + extra))
    return out


@pytest.mark.parametrize("name", ["decoupled", "coupled", "whole_body"])
def test_the_end_effector_reaches_the_target(results, name):
    r = results[name]
    m = r.summary["metrics"]
    assert m["ee_final_error"] < 2e-3
    assert m["task_time"] is not None
    phases = r.summary["plan"]["phases"]
    assert [p["name"] for p in phases][-1] == "arm"
    assert phases[0]["t_start"] == 0.0 and phases[1]["t_start"] > 6.0  # after the base reference ends


def test_switch_uses_the_actual_base_pose(results):
    plan = results["decoupled"].summary["plan"]
    pose = np.array(plan["switch_pose"])
    m = np.array(plan["standoff"])
    assert 0 < np.linalg.norm(pose[:2] - m) <= 2e-3 + 1e-9  # within the switch tolerance, not exactly M
    assert plan["q_arm_goal"] != plan["q_arm_goal_nominal"]


def test_whole_body_is_faster_than_two_phase(results):
    assert results["whole_body"].summary["metrics"]["task_time"] < results["decoupled"].summary["metrics"]["task_time"]


def test_the_arm_holds_its_posture_during_the_base_phase(results):
    rec = results["decoupled"].recording
    base_phase = rec.phase == 0
    q_arm = rec.q[base_phase][:, 3:9]
    # the line's velocity step at t = 0 jolts the arm (the plant is coupled), its law brings it back
    assert 0.01 < np.abs(q_arm - q_arm[0]).max() < 0.3
    assert np.abs(q_arm[-1] - q_arm[0]).max() < 1e-2


def test_coupled_plant_keeps_the_nonholonomic_constraints(results):
    from mmpc.base import DiffDriveModel

    r = results["coupled"]
    base = DiffDriveModel(r.robot.copy(), 0.15)
    rec = r.recording
    worst = max(
        abs(base.lateral_slip_velocity(q, base.velocity(q, w))) for q, w in zip(rec.q[::50], rec.w[::50], strict=True)
    )
    assert worst < 1e-9


def test_unreachable_target_is_reported_before_simulating(capsys):
    code = main(["run", str(THESIS), "--set", "task.target=[30.0, 50.0, 4.0]"])
    assert code == 2
    assert "not reachable" in capsys.readouterr().err


def test_start_on_the_target_is_reported():
    with pytest.raises(PlanningError):
        run_spec(load_spec(THESIS, ["task.base_start=[30.0, 50.0]"]))


def test_json_has_plan_and_ee_error(capsys):
    import json

    assert main(["run", str(THESIS), "--json", *(f"--set={s}" for s in ["task.duration=1.0"])]) == 0
    data = json.loads(capsys.readouterr().out)
    assert len(data["plan"]["standoff"]) == 2
    assert {"name", "t_start", "t_end"} <= set(data["plan"]["phases"][0])
    assert data["metrics"]["ee_final_error"] > 0.5  # after 1 s the base is still on its way


def test_analytic_ik_on_an_arm_of_other_lengths_is_refused(tmp_path):
    """The closed form is the thesis arm's: on a URDF whose forearm is 1.2 m instead of 1 m it would plan a goal
    that misses N by centimetres, so the plan is checked on the robot's own kinematics before simulating."""
    from mmpc.errors import SpecError

    text = (ROOT / "urdf/mmr_6dof.urdf").read_text()
    joint4 = text.index('<joint name="joint4"')
    longer = text[:joint4] + text[joint4:].replace('<origin xyz="1 0 0"/>', '<origin xyz="1.2 0 0"/>', 1)
    (tmp_path / "longer.urdf").write_text(longer)
    with pytest.raises(SpecError, match=r"\[task\] ik.*'analytic' is the thesis arm's closed form.*ik = 'dls'"):
        run_spec(load_spec(THESIS, [f'robot.urdf="{tmp_path / "longer.urdf"}"']))
