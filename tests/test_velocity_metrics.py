"""``max_abs_v`` / ``exceeds_velocity_limits`` of base and mobile-manipulator runs: Pinocchio's v = S(q) η of every
sample against the plant's own state (the wheel and arm rates are entries of η) and the URDF's velocity limits."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from mmpc.app.experiment import run_spec
from mmpc.app.spec import load_spec

ROOT = Path(__file__).resolve().parents[1]


def _v_index(robot, names: list[str]) -> list[int]:
    return [robot.model.joints[robot.model.getJointId(n)].idx_v for n in names]


def test_base_run_reports_wheel_rates_and_their_excess(tmp_path: Path) -> None:
    """The DDMR of thesis_ddmr_mpc with its wheels limited to 5 rad/s in the URDF (the run reaches ~9.5): the wheel
    entries of max_abs_v are max |η| of the recording, and both wheels are reported over their limit."""
    urdf = (ROOT / "urdf" / "ddmr.urdf").read_text().replace('velocity="50"', 'velocity="5"')
    (tmp_path / "ddmr.urdf").write_text(urdf)
    spec_text = (ROOT / "controllers" / "thesis_ddmr_mpc.toml").read_text().replace("../urdf/ddmr.urdf", "ddmr.urdf")
    (tmp_path / "spec.toml").write_text(spec_text)
    res = run_spec(load_spec(tmp_path / "spec.toml", ["task.duration=3.0"]))
    m, rec, robot = res.summary["metrics"], res.recording, res.robot
    wheels = _v_index(robot, ["wheel_right_joint", "wheel_left_joint"])
    peak = np.abs(rec.w[:, :2]).max(axis=0)  # η = (φ̇_R, φ̇_L)
    assert np.array(m["max_abs_v"])[wheels] == pytest.approx(peak, rel=1e-12)
    assert len(m["max_abs_v"]) == robot.nv and peak.min() > 5.0
    assert sorted(e["joint"] for e in m["exceeds_velocity_limits"]) == ["wheel_left_joint", "wheel_right_joint"]
    assert all(e["limit"] == 5.0 and e["max_abs_v"] > 5.0 for e in m["exceeds_velocity_limits"])


def test_mobile_manipulator_run_reports_arm_rates() -> None:
    """thesis_mmr_6dof: the arm joints' entries of max_abs_v are max |η| of their rates, within the URDF limits."""
    res = run_spec(load_spec(ROOT / "controllers" / "thesis_mmr_6dof.toml", ["task.duration=1.0"]))
    m, rec, robot = res.summary["metrics"], res.recording, res.robot
    arm = [f"joint{i}" for i in range(1, 7)]
    idx = _v_index(robot, arm)
    peak = np.asarray(m["max_abs_v"])[idx]
    assert peak == pytest.approx(np.abs(rec.w[:, 2:8]).max(axis=0), rel=1e-12)  # η = (wheels, arm joints)
    assert peak.max() > 0.0 and m["exceeds_velocity_limits"] is None
