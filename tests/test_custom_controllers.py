"""Custom controllers (kind = "package.module:Class") in the joint, base and mobile-manipulator tasks: the
constructor's arguments, the spec's folder on the import path, --plots with what the controller provides."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from mmpc.app.cli import main
from mmpc.app.registry import TASKS, load_builtin_kinds
from mmpc.app.spec import load_spec

ROOT = Path(__file__).resolve().parents[1]

MODULE = '''
import numpy as np

SEEN = {}


class HoldJoints:
    """A joint task: PD to the reference's end, no y recorded."""

    def __init__(self, robot, reference, kp=100.0):
        SEEN["joint"] = sorted(["robot", "reference"])
        self.robot, self.goal, self.kp = robot, reference.sample(1e9).pos, kp

    def reset(self, t0, q, v):
        pass

    def __call__(self, t, q, v):
        return self.kp * (self.goal - q) - 20.0 * v + self.robot.gravity(q)


class TaskSpace(HoldJoints):
    """The same, recording a task-space y (the end-effector position) and no y_ref."""

    y = np.zeros(3)  # the simulator reads the widths of y, y_ref, ... before the run

    def __call__(self, t, q, v):
        self.y = self.robot.ee_position(q)
        return super().__call__(t, q, v)


class BaseIdle:
    def __init__(self, robot, base, reference, offset):
        SEEN["base"] = (type(base).__name__, offset)
        self.nu = base.nu

    def reset(self, t0, q, eta):
        pass

    def __call__(self, t, q, eta):
        return -5.0 * np.asarray(eta)


class WholeRobot:
    def __init__(self, robot, plant, plan, q0, arm_joints):
        SEEN["mm"] = (plant.n_eta, len(arm_joints), plan.target.tolist())
        self.robot, self.plant, self.q0 = robot, plant, q0

    def reset(self, t0, q, eta):
        pass

    def __call__(self, t, q, eta):
        return -2.0 * np.asarray(eta)
'''


def _write(tmp: Path, text: str, name: str = "spec.toml") -> Path:
    (tmp / "my_laws.py").write_text(MODULE)
    p = tmp / name
    p.write_text(text)
    return p


def _run(spec: Path, *args: str):
    load_builtin_kinds()
    s = load_spec(spec, list(args))
    task = TASKS.get(s.task_kind)
    assert task is not None
    return task.run(s, False)


JOINT = f"""
[robot]
urdf = "{ROOT / "urdf" / "planar_2dof.urdf"}"
[task]
kind = "joint"
q0 = [0.0, 0.0]
q_goal = [0.3, -0.2]
duration = 0.3
[controller]
kind = "my_laws:{{cls}}"
[sim]
dt = 1e-3
"""


@pytest.fixture(autouse=True)
def _forget_module():
    yield
    sys.modules.pop("my_laws", None)


def test_spec_folder_is_on_the_import_path_only_while_building(tmp_path: Path) -> None:
    spec = _write(tmp_path, JOINT.format(cls="HoldJoints"))
    assert str(tmp_path) not in sys.path
    result = _run(spec)
    assert str(tmp_path.resolve()) not in sys.path
    assert sys.modules["my_laws"].SEEN["joint"] == ["reference", "robot"]
    goal = np.array([0.3, -0.2])
    assert np.linalg.norm(result.recording.q[-1] - goal) < 0.5 * np.linalg.norm(goal)  # it ran, towards the goal


@pytest.mark.parametrize("cls", ["HoldJoints", "TaskSpace"])
def test_plots_draw_what_a_custom_controller_provides(tmp_path: Path, cls: str, capsys) -> None:
    spec = _write(tmp_path, JOINT.format(cls=cls))
    out = tmp_path / "plots"
    assert main(["run", str(spec), "--plots", str(out)]) == 0
    stems = {p.stem for p in out.iterdir()}
    assert {"ee_path", "joint_angles", "torques"} <= stems
    assert "errors" not in stems
    assert ("outputs" in stems) == (cls == "TaskSpace")
    err = capsys.readouterr().err
    assert "mmpc: note: --plots: the controller records" in err and "Traceback" not in err
    assert "synthetic controls not drawn" in err


def test_base_task_takes_a_custom_controller(tmp_path: Path) -> None:
    text = (ROOT / "controllers" / "thesis_ddmr_pd.toml").read_text()
    text = text.replace('urdf = "../urdf/ddmr.urdf"', f'urdf = "{ROOT / "urdf" / "ddmr.urdf"}"')
    lines = []
    section = None
    for line in text.splitlines():
        if line.startswith("["):
            section = line.strip()
        if section == "[controller]" and line and not line.startswith(("[", "#", "offset")):
            continue
        lines.append(line)
        if line.strip() == "[controller]":
            lines.append('kind = "my_laws:BaseIdle"')
    spec = _write(tmp_path, "\n".join(lines))
    result = _run(spec, "task.duration=0.2")
    seen = sys.modules["my_laws"].SEEN["base"]
    assert seen[0] == "DiffDriveModel" and seen[1] is not None
    assert result.recording.y.shape == (len(result.recording), 2)  # C from the state: the task's metrics
    assert result.metrics.step.final_error is not None


def test_base_task_custom_controller_needs_an_offset_without_io(tmp_path: Path) -> None:
    from mmpc.errors import SpecError

    spec = _write(
        tmp_path,
        f"""
[robot]
urdf = "{ROOT / "urdf" / "ddmr.urdf"}"
root_joint = "planar"
[task]
kind = "base"
p_start = [0.0, 0.0]
p_goal = [1.0, 0.0]
travel_time = 1.0
duration = 0.1
[controller]
kind = "my_laws:BaseIdle"
""",
    )
    with pytest.raises(SpecError, match=r"\[controller\] offset: missing"):
        _run(spec)


def test_mobile_manipulator_takes_a_custom_controller(tmp_path: Path) -> None:
    text = (ROOT / "controllers" / "ur5_diff_drive.toml").read_text()
    head, _, _ = text.partition("[controller]")
    spec = _write(tmp_path, head + '[controller]\nkind = "my_laws:WholeRobot"\n[sim]\ndt = 1e-3\n')
    result = _run(spec, "task.duration=0.2")
    n_eta, n_arm, target = sys.modules["my_laws"].SEEN["mm"]
    assert (n_eta, n_arm, target) == (8, 6, [4.0, 2.0, 0.7])
    assert result.recording.y.shape[1] == 8
    assert result.metrics.ee_final_error > 1.0 and not result.completion.done
    np.testing.assert_allclose(
        result.recording.q[-1, :2], result.recording.q[0, :2], atol=0.05
    )  # damping only: the arm sags
