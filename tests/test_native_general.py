"""The general loop with the plant's step in the kernel (mmpc.sim.native_general) against the Python general loop.

Oracle: the same run with the kernel's step refused (``NativePlantStep.create`` returning ``None``), i.e. the Python
general loop of mmpc.sim.closed_loop: pin.aba, numpy's arithmetic and pin.integrate for an arm (the kernel must give
the same numbers bit for bit), the base's own ``native_step`` for a base (the same kernel code: bit for bit too).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from mmpc import Robot, load_robot, native
from mmpc.errors import ControllerError, DivergenceError
from mmpc.robot import RobotSource
from mmpc.sim import ArmPlant, SimSettings, simulate
from mmpc.sim.native_general import NativePlantStep

URDF = Path(__file__).resolve().parents[1] / "urdf"
FIELDS = ("t", "q", "w", "a", "tau", "y", "y_ref", "v_ref", "a_cmd", "phase")

pytestmark = pytest.mark.skipif(native.library() is None, reason=f"native kernel {native.status()}")


class Own:
    """A researcher's controller: computed torque by hand toward a goal, with a recorded output and a phase."""

    def __init__(self, robot: Robot, goal: np.ndarray, kp: float = 25.0, kd: float = 8.0) -> None:
        self.robot, self.goal, self.kp, self.kd = robot, goal, kp, kd
        self.y = np.zeros(robot.nv)
        self.phase = 0
        self.seen: list[np.ndarray] = []

    def reset(self, t0, q, w):
        self.phase = 0

    def __call__(self, t, q, v):
        self.seen.append(q)  # kept: must stay as it was handed over
        self.y[:] = v
        self.phase = int(t > 0.3)
        e = pin.difference(self.robot.model, q, self.goal)
        return self.robot.inverse_dynamics(q, v, self.kp * e - self.kd * v)


def both(plant, make, q0, w0, settings, monkeypatch):
    """(kernel step, Python general loop) recordings and controllers of the same run."""
    out = []
    for native_step in (True, False):
        if not native_step:
            monkeypatch.setattr(NativePlantStep, "create", classmethod(lambda cls, plant, stages: None))
        ctrl = make()
        out.append((simulate(plant, ctrl, q0, w0, settings), ctrl))
    monkeypatch.undo()
    return out


def assert_equal(a, b):
    for name in FIELDS:
        assert np.array_equal(getattr(a, name), getattr(b, name)), name


def branched() -> Robot:
    """Every joint kind the kernel copies, a continuous joint (nq = 10 != nv = 9) and a branch."""
    from test_native import prismatic_model

    return Robot(prismatic_model(), None, RobotSource("branched", None, "", (), "universe"))


CASES = {
    "euler": {"integrator": "semi_implicit_euler"},
    "rk4": {"integrator": "rk4"},
    "3 ms control, record 1 in 7, saturated": {"control_period": 3e-3, "record_every": 7, "tau_limit": 15.0},
    "noise, delay 2, RK4": {"noise_std": 1e-3, "noise_seed": 4, "delay_steps": 2},
}


@pytest.mark.parametrize("case", list(CASES))
@pytest.mark.parametrize("robot_name", ["ur5", "arm_6dof", "branched"])
def test_arm_step_in_the_kernel_equals_the_python_general_loop_bit_for_bit(robot_name, case, monkeypatch):
    robots = {
        "ur5": lambda: load_robot("ur5", load_visuals=False),
        "arm_6dof": lambda: load_robot(URDF / "arm_6dof.urdf"),
    }
    robot = robots.get(robot_name, branched)()
    plant = ArmPlant(robot)
    assert NativePlantStep.create(plant, 4) is not None
    q0 = pin.integrate(robot.model, pin.neutral(robot.model), np.full(robot.nv, 0.2))
    goal = pin.integrate(robot.model, q0, np.full(robot.nv, 0.3))
    s = SimSettings(dt=1e-3, duration=0.6, **CASES[case])
    (fast, c_fast), (slow, c_slow) = both(plant, lambda: Own(robot, goal), q0, np.zeros(robot.nv), s, monkeypatch)
    assert_equal(fast, slow)
    assert np.abs(fast.q[-1] - q0).max() > 1e-3 and fast.phase.max() == 1  # it moved, and the outputs were recorded
    # the arrays handed to the controller are as they were when it got them
    assert len(c_fast.seen) == len(c_slow.seen)
    assert all(np.array_equal(a, b) for a, b in zip(c_fast.seen, c_slow.seen, strict=True))


def test_longer_than_a_chunk_with_sparse_recording_and_a_progress_bar(monkeypatch):
    robot = load_robot(URDF / "arm_6dof.urdf")
    goal = np.full(6, 0.4)
    s = SimSettings(dt=1e-3, duration=9.0, integrator="semi_implicit_euler", record_every=3, control_period=5e-3)
    out = []
    for native_step in (True, False):
        if not native_step:
            monkeypatch.setattr(NativePlantStep, "create", classmethod(lambda cls, plant, stages: None))
        out.append(simulate(ArmPlant(robot), Own(robot, goal), np.zeros(6), np.zeros(6), s, progress=True))
    assert_equal(*out)


def test_divergence_and_bad_torques_stop_as_in_the_python_loop(monkeypatch):
    robot = load_robot(URDF / "arm_6dof.urdf")
    plant = ArmPlant(robot)
    s = SimSettings(dt=5e-2, duration=5.0, integrator="semi_implicit_euler", max_speed=50.0)
    errors = []
    for native_step in (True, False):
        if not native_step:
            monkeypatch.setattr(NativePlantStep, "create", classmethod(lambda cls, plant, stages: None))
        with pytest.raises(DivergenceError) as info:
            simulate(plant, Own(robot, np.full(6, 1.0), kp=900.0, kd=60.0), np.zeros(6), np.zeros(6), s)
        errors.append(info.value)
    monkeypatch.undo()
    assert str(errors[0]) == str(errors[1])
    assert_equal(errors[0].recording, errors[1].recording)

    class Bad:
        def __init__(self, value):
            self.value, self.calls = value, 0

        def reset(self, t, q, w):
            pass

        def __call__(self, t, q, w):
            self.calls += 1
            return np.zeros(6) if self.calls < 5 else self.value

    s = SimSettings(dt=1e-3, duration=0.1)
    results = []
    for value in (np.full(6, np.nan), np.r_[np.zeros(5), np.inf], np.zeros(5), [0.0] * 6, "oops", None):
        messages = []
        for native_step in (True, False):
            if not native_step:
                monkeypatch.setattr(NativePlantStep, "create", classmethod(lambda cls, plant, stages: None))
            try:
                rec = simulate(plant, Bad(value), np.zeros(6), np.zeros(6), s)
                messages.append(rec.q.tobytes())  # a list of floats is a torque
            except ControllerError as exc:
                messages.append(str(exc))
            monkeypatch.undo()
        assert messages[0] == messages[1], value
        results.append(messages[0])
    assert results[0] == "Bad returned NaN at t = 0.004 s (tau[0])"
    assert results[2].startswith("Bad returned shape (5,)")


def test_base_step_in_the_kernel_equals_the_python_general_loop_bit_for_bit(monkeypatch):
    from mmpc.base import DiffDriveModel
    from mmpc.control.base_tracking import IOTracking
    from mmpc.control.io_linearization import IOLinearization
    from mmpc.control.laws import PDLaw
    from mmpc.plan.trajectory import StraightLine

    robot = load_robot(URDF / "mmr_6dof.urdf", "planar")
    base = DiffDriveModel(robot)
    assert NativePlantStep.create(base, 4) is not None
    q0 = robot.neutral()

    def make():
        ref = StraightLine([0.3, 0.0], [2.0, 1.0], 1.0)
        return IOTracking(IOLinearization(base, 0.3), PDLaw.create(81.0, 12.7, 2), ref)

    for extra in ({}, {"record_every": 5, "control_period": 2e-3, "integrator": "semi_implicit_euler"}):
        s = SimSettings(dt=1e-3, duration=0.5, **extra)
        (fast, _), (slow, _) = both(base, make, q0, np.zeros(base.n_eta), s, monkeypatch)
        assert_equal(fast, slow)
        assert np.abs(fast.q[-1] - q0).max() > 1e-3


def test_plants_that_override_what_the_kernel_would_skip_run_in_python():
    robot = load_robot(URDF / "arm_6dof.urdf")

    class Damped(ArmPlant):
        def rates(self, q, w, tau):
            return super().rates(q, w, tau - 0.1 * w)

    class MyRobot(Robot):
        def integrate(self, q, dq):
            return super().integrate(q, dq)

    assert NativePlantStep.create(ArmPlant(robot), 1) is not None
    assert NativePlantStep.create(Damped(robot), 1) is None
    assert NativePlantStep.create(ArmPlant(MyRobot(robot.model, None, robot.source)), 1) is None
    assert NativePlantStep.create(ArmPlant(robot), None) is None  # an integrator without kernel code
    assert NativePlantStep.create(ArmPlant(branched()), 1) is not None  # nq != nv: the general loop's step too
