"""sim.compute_delay: a command applied after the controller's computing time (fixed or measured)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from mmpc.control import ComputedTorque, PDLaw
from mmpc.errors import ParameterError
from mmpc.plan import JointSetpoint, StraightLine
from mmpc.robot import load_robot
from mmpc.sim import ArmPlant, SimSettings, loop_kind, simulate

ROOT = Path(__file__).resolve().parents[1]


def _run(**settings):
    robot = load_robot(str(ROOT / "urdf/planar_2dof.urdf"), load_visuals=False)
    ref = StraightLine([0.0, 0.0], [0.5, -0.3], 0.2, profile="quintic")
    ctrl = ComputedTorque(robot, PDLaw.create(100.0, 20.0, 2), ref)
    st = SimSettings(dt=1e-3, duration=0.3, **settings)
    return simulate(ArmPlant(robot), ctrl, np.zeros(2), np.zeros(2), st)


@pytest.mark.parametrize(("latency", "steps"), [(2e-3, 2), (0.5e-3, 1), (3e-3, 3)])
def test_fixed_latency_is_the_actuation_delay(latency: float, steps: int) -> None:
    """A fixed latency rounded up to whole steps is the existing actuation delay of as many control periods
    (a second implementation: the command queue of sim.delay_steps), bit for bit."""
    a = _run(compute_delay=latency)
    b = _run(delay_steps=steps)
    assert np.array_equal(a.q, b.q) and np.array_equal(a.tau, b.tau)
    log = a.metadata["compute_delay"]
    assert log["mode"] == "fixed" and np.allclose(np.subtract(log["apply_time"], log["command_time"]), steps * 1e-3)


def test_zero_latency_is_no_delay() -> None:
    assert np.array_equal(_run(compute_delay=0.0).q, _run().q)


def test_measured_delay_rounds_each_call_up() -> None:
    rec = _run(compute_delay="measured")
    log = rec.metadata["compute_delay"]
    cmd, app, comp = (np.asarray(log[k]) for k in ("command_time", "apply_time", "compute_time"))
    assert log["mode"] == "measured" and 100 < cmd.size <= 301 and np.all(comp >= 0)
    assert np.allclose(app - cmd, 1e-3 * np.ceil(comp / 1e-3 - 1e-9))
    assert np.all(cmd[1:] >= app[:-1] - 1e-12)  # one command at a time: an overrun skips control periods
    assert not rec.tau[0].any()  # nothing has arrived at t = 0


def test_compute_delay_takes_the_general_loop() -> None:
    robot = load_robot(str(ROOT / "urdf/planar_2dof.urdf"), load_visuals=False)
    ctrl = ComputedTorque(robot, PDLaw.create(100.0, 20.0, 2), JointSetpoint([0.5, 0.1]))
    assert loop_kind(ArmPlant(robot), ctrl, SimSettings(duration=0.1)) != "general"
    assert loop_kind(ArmPlant(robot), ctrl, SimSettings(duration=0.1, compute_delay="measured")) == "general"


@pytest.mark.parametrize(
    ("kw", "message"),
    [
        ({"compute_delay": "slow"}, "must be 'measured', 'measured_wall' or a latency"),
        ({"compute_delay": -1e-3}, "must be 'measured', 'measured_wall' or a latency"),
        ({"compute_delay": math.inf}, "must be 'measured', 'measured_wall' or a latency"),
        ({"compute_delay": 1.0}, "not shorter than the duration"),
        ({"compute_delay": 1e-3, "delay_steps": 1}, "give one"),
    ],
)
def test_bad_compute_delay(kw: dict, message: str) -> None:
    with pytest.raises(ParameterError, match=message):
        SimSettings(duration=0.5, **kw)


def test_cmpc_predicts_the_state_its_torque_will_meet() -> None:
    """fl-cmpc with delay = one step, on a plant whose commands arrive one step late: its prediction of the state
    at t + dt (RK4 of ABA under the torque already sent) is the plant's state there (the simulator's RK4)."""
    from mmpc.control.constrained import ConstrainedMPC

    robot = load_robot(str(ROOT / "urdf/planar_2dof.urdf"), load_visuals=False)
    ref = StraightLine([0.0, 0.0], [0.5, -0.3], 0.2, profile="quintic")
    ctrl = ConstrainedMPC(robot, ref, 12.0, 7.0, 10, 1e-3, 100.0, delay=1e-3)
    st = SimSettings(dt=1e-3, duration=0.1, compute_delay=1e-3)
    rec = simulate(ArmPlant(robot), ctrl, np.zeros(2), np.zeros(2), st)
    probe = ConstrainedMPC(robot, ref, 12.0, 7.0, 10, 1e-3, 100.0, delay=1e-3)
    for k in (10, 50, 90):
        probe.sent = rec.tau[k]  # the torque on the plant during [t_k, t_k+1)
        q, v = probe.predict(rec.q[k], rec.w[k])
        assert np.allclose(q, rec.q[k + 1], atol=1e-12) and np.allclose(v, rec.w[k + 1], atol=1e-10)
    with pytest.raises(ParameterError, match="delay"):
        ConstrainedMPC(robot, ref, 12.0, 7.0, 10, 1e-3, 100.0, delay=-1.0)


def test_a_late_command_arrives_between_control_instants_in_every_loop(monkeypatch: pytest.MonkeyPatch) -> None:
    """A 5 ms control period and a 2.5 ms latency: each command arrives 3 steps after its instant, between two
    control instants; the kernel's general step (mmpc.sim.native_general) applies it there as the Python loop
    does, bit for bit, and the applied torque changes 3 steps after each control instant."""
    from mmpc.sim.native_general import NativePlantStep

    settings = {"compute_delay": 2.5e-3, "control_period": 5e-3}
    kernel = _run(**settings)
    monkeypatch.setattr(NativePlantStep, "create", classmethod(lambda cls, *a: None))
    python = _run(**settings)
    assert np.array_equal(kernel.q, python.q) and np.array_equal(kernel.tau, python.tau)
    changes = np.flatnonzero(np.any(np.diff(python.tau, axis=0) != 0, axis=1)) + 1
    assert changes.size > 10 and np.all(changes % 5 == 3)
