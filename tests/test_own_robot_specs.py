"""The shipped "bring your own robot" specs (UR5, Panda, xArm7 on the differential-drive and on the omni base):
short versions of their two-phase and whole-body jobs complete with the end effector within 5 mm of N.

The full jobs (N 4.5 m away, 14 s) are the specs as shipped (docs/tutorials/own_robot.md lists their numbers);
here N is 1.8 m away and the run 8 s, so that the suite stays fast. The base kind comes from the spec alone.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from mmpc.app.experiment import run_spec
from mmpc.app.spec import load_spec
from mmpc.base import DiffDriveModel, OmniBase
from mmpc.control.pose_tracking import PoseTracking

ROOT = Path(__file__).resolve().parents[1] / "controllers"
SHORT = ["task.target=[1.6, 0.8, 0.7]", "task.duration=8.0"]
SPECS = ["ur5_omni", "panda_omni", "xarm7_omni", "xarm7_diff_drive", "ur5_diff_drive", "panda_diff_drive"]


@pytest.mark.parametrize("name", SPECS)
def test_short_two_phase_job_reaches_n(name):
    res = run_spec(load_spec(ROOT / f"{name}.toml", SHORT))
    m = res.metrics
    assert res.completion is not None and res.completion.done and m.switch_time is not None
    assert m.ee_final_error < 5e-3
    assert np.linalg.norm(res.extras["standoff"]) > 1.0  # the base drove
    wheels = 4 if name.endswith("omni") else 2
    assert res.recording.tau.shape[1] == wheels + len(res.robot.source.composition.arm_joints)


@pytest.mark.parametrize("name", ["ur5_omni", "xarm7_diff_drive"])
def test_short_whole_body_job_reaches_n(name):
    res = run_spec(load_spec(ROOT / f"{name}.toml", [*SHORT, 'task.mode="whole_body"']))
    assert res.completion is not None and res.completion.done and res.metrics.ee_final_error < 5e-3


def test_omni_base_holds_its_heading_while_it_translates():
    """The omni spec's base tracker controls the heading: with the coupled model (the arm's reaction accounted
    for) it stays at the standoff heading alpha while the base translates to M."""
    from mmpc.app.tasks.mm_bases import make_tracker, mobile_base

    spec = load_spec(ROOT / "ur5_omni.toml", [*SHORT, 'controller.model="coupled"'])
    res = run_spec(spec)
    alpha = res.extras["plan"].standoff.alpha
    theta = res.recording.q[:, 2]
    assert np.ptp(res.recording.q[:, 0]) > 1.0 and np.abs(theta - alpha).max() < 1e-4
    assert isinstance(mobile_base(spec, res.robot), OmniBase)
    from mmpc.app.build import build_robot

    dd = load_spec(ROOT / "ur5_diff_drive.toml", SHORT)
    assert isinstance(mobile_base(dd, build_robot(dd, load_visuals=True)), DiffDriveModel)
    assert PoseTracking.__mro__[1].__name__ == "IOTracking" and make_tracker is not None


def test_tiago_dual_with_locked_casters_suspensions_and_fingers():
    """[robot] lock_joints (patterns) reduce TIAGo dual to its wheels, torso, two arms and head; the right arm
    reaches N after the base phase (short version: N 2.2 m away)."""
    spec = load_spec(ROOT / "tiago_dual_mmr.toml", ["task.target=[2.0, 1.2, 0.8]", "task.duration=8.0"])
    res = run_spec(spec)
    names = res.robot.joint_names
    assert not any(n.startswith(("caster_", "suspension_", "hand_")) for n in names)
    assert {"arm_left_1_joint", "arm_right_7_joint", "torso_lift_joint", "head_2_joint"} <= set(names)
    assert res.robot.visual_model is not None  # the visuals follow the reduction (renders)
    assert res.completion is not None and res.completion.done and res.metrics.ee_final_error < 5e-3


def test_lock_joints_pattern_must_match(tmp_path):
    from mmpc.errors import SpecError

    with pytest.raises(SpecError, match=r"lock_joints.*'gripper_\*' matches no joint of tiago_dual"):
        run_spec(load_spec(ROOT / "tiago_dual_mmr.toml", ['robot.lock_joints=["caster_*", "gripper_*"]']))


def test_an_omni_run_records_and_renders(tmp_path):
    """mmpc run --record on a composed omni robot, then mmpc render: the recording rebuilds the composition
    (base kind and parameters) and the page shows the four wheels."""
    from mmpc.app.cli import main

    rec, html = tmp_path / "run.npz", tmp_path / "run.html"
    spec = str(ROOT / "ur5_omni.toml")
    assert (
        main(
            [
                "run",
                spec,
                "--set",
                "task.duration=0.5",
                "--set",
                "robot.base_params={wheel_radius = 0.09}",
                "--record",
                str(rec),
            ]
        )
        == 0
    )
    assert main(["render", str(rec), "--html", str(html), "--fps", "10"]) == 0
    from mmpc.compose import Composition
    from mmpc.sim.recording import load

    meta = load(rec).metadata["robot"]
    c = Composition.from_dict(meta["composition"])
    assert c.base == "omni" and dict(c.base_params) == {"wheel_radius": 0.09} and html.stat().st_size > 1e6


def test_a_run_with_locked_joints_renders(tmp_path):
    """The recording says which joints were locked, and the renderer locks them again (nq matches); the
    page itself is the same code as any other run's (test_html.py)."""
    from mmpc.app.cli import main
    from mmpc.sim.recording import load
    from mmpc.viz.render import robot_of

    rec = tmp_path / "run.npz"
    assert main(["run", str(ROOT / "tiago_dual_mmr.toml"), "--set", "task.duration=0.2", "--record", str(rec)]) == 0
    recording = load(rec)
    robot = robot_of(recording, str(rec))
    assert robot.nq == recording.q.shape[1] == 24 and robot.visual_model is not None
