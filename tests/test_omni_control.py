"""Control of the omni base: full planar-pose tracking (x, y, heading) and the wheel-torque-constrained MPC.

Oracles: the closed-form error of a critically damped double integrator, e(t) = e0 (1 + ω t) exp(−ω t), on each
of x, y and theta; the unconstrained law a = a_ref + kp e + kd ė that the MPC must reproduce when no limit
binds; the torque limits themselves in a base task with binding limits.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from mmpc.app.experiment import run_spec
from mmpc.app.spec import load_spec
from mmpc.base import OmniBase
from mmpc.compose import base_robot
from mmpc.control.io_linearization import IOLinearization
from mmpc.control.laws import PDLaw
from mmpc.control.pose_constrained import PoseConstrainedMPC
from mmpc.control.pose_tracking import PoseTracking
from mmpc.errors import ParameterError
from mmpc.plan.trajectory import JointSetpoint, StraightLine
from mmpc.sim import SimSettings, simulate

SPEC = """
[robot]
arm = "ur5"
base = "omni"

[task]
kind = "base"
p_start = [0.0, 0.0]
p_goal = [3.0, 2.0]
travel_time = 4.0
reference = "line"
theta0 = 0.5
duration = 1.5

[controller]
kind = "fl-cmpc"
cost = "effort"
omega0 = 9.0
zeta = 0.7063996744053609
horizon_steps = 20

[controller.params]
step_period = 0.02

[sim]
dt = 1e-3
integrator = "rk4"
tau_limit = [3.0, 3.0, 3.0, 3.0, 150.0, 150.0, 150.0, 28.0, 28.0, 28.0]
"""


@pytest.fixture(scope="module")
def base() -> OmniBase:
    return OmniBase(base_robot("omni", load_visuals=False), wheel_radius=0.1)


def test_pose_tracking_gives_three_critically_damped_errors(base):
    omega = 6.0
    law = PDLaw.create(omega**2, 2 * omega, 2)
    goal, heading = np.array([0.8, -0.5]), 1.0
    ctrl = PoseTracking(IOLinearization(base, 0.0, 0.0), law, JointSetpoint(goal), heading)
    q0 = pin.neutral(base.model)
    q0[2] = 0.2
    rec = simulate(base, ctrl, q0, np.zeros(3), SimSettings(dt=2e-4, duration=1.2))
    decay = ((1.0 + omega * rec.t) * np.exp(-omega * rec.t))[:, None]
    e0 = np.array([goal[0], goal[1], heading - 0.2])
    err = np.column_stack([goal - rec.q[:, :2], heading - rec.q[:, 2]])
    np.testing.assert_allclose(err, e0 * decay, atol=2e-3 * np.abs(e0).max())  # zero-order hold: O(dt)


def test_pose_tracking_needs_three_drive_inputs():
    from pathlib import Path

    from mmpc import load_robot
    from mmpc.base import DiffDriveModel

    dd = DiffDriveModel(load_robot(Path(__file__).resolve().parents[1] / "urdf" / "ddmr.urdf", root_joint="planar"))
    with pytest.raises(ParameterError, match="3 drive inputs"):
        PoseTracking(IOLinearization(dd, 0.3, 0.0), PDLaw.create(1.0, 1.0, 2), JointSetpoint([0.0, 0.0]))


def test_unconstrained_mpc_is_the_lq_law(base):
    """No binding limit: a_0 = a_ref + kp e + kd ė with the MPC's gains, on x_c, y_c and theta."""
    law = PDLaw.create(81.0, 12.7, 2)
    ref = StraightLine(np.zeros(2), np.array([2.0, 1.0]), 4.0)
    pose = PoseTracking(IOLinearization(base, 0.0, 0.0), law, ref, 0.3)
    mpc = PoseConstrainedMPC(pose, 81.0, 12.7, 20, 0.02, 1e4)
    kp, kd = mpc.gains
    rng = np.random.default_rng(0)
    q = pin.neutral(base.model)
    mpc.reset(0.0, q, np.zeros(3))
    for t in (0.5, 1.3, 2.2):
        q = pin.neutral(base.model)
        q[:3] = [rng.normal(), rng.normal(), 0.3 + 0.2 * rng.normal()]
        eta = rng.normal(0.0, 0.3, 3)
        tau = mpc(t, q, eta)
        s = ref.sample(t)
        y, yd = q[:2], base.planar_jacobian(q)[:2] @ eta
        np.testing.assert_allclose(mpc.a_cmd, s.acc + kp[:2] * (s.pos - y) + kd[:2] * (s.vel - yd), atol=1e-6)
        # the torques are the pose tracker's for that a (the map is exact): x, y then the heading's a
        a_th = kp[2] * (0.3 - q[2]) - kd[2] * eta[2]
        np.testing.assert_allclose(tau, pose.pose_torques(q, eta, np.array([*mpc.a_cmd, a_th])), atol=1e-6)
    assert mpc.stats.unconstrained == mpc.stats.steps
    with pytest.raises(ParameterError, match="tau_max"):
        PoseConstrainedMPC(pose, 81.0, 12.7, 20, 0.02, [1.0, 2.0])


def test_base_task_on_the_omni_base_keeps_its_wheel_limits(tmp_path):
    path = tmp_path / "omni_base.toml"
    path.write_text(SPEC)
    cmpc = run_spec(load_spec(path))
    clipped = run_spec(load_spec(path, ['controller.kind="fl-mpc"']))
    tau = cmpc.recording.tau[:, :4]
    assert np.abs(tau).max() <= 3.0 and np.abs(tau).max() > 2.99  # the limits bind, and hold
    assert cmpc.metrics.max_lateral_slip < 1e-12  # the roller constraints
    dev = {name: np.abs(r.recording.q[:, 2] - 0.5).max() for name, r in (("cmpc", cmpc), ("clipped", clipped))}
    assert dev["cmpc"] < 0.5 * dev["clipped"]  # clipping breaks the linearization: the heading wanders


def test_wheel_speed_limits_hold(tmp_path):
    """params.wheel_speed_max on the omni base: the four wheel rates stay within it (the map to the wheel rates
    held at the current heading over the horizon: to 1e-6 relative), where the free run exceeds it."""
    from mmpc.app.tasks.mm_bases import mobile_base

    path = tmp_path / "omni_base.toml"
    path.write_text(SPEC)
    common = ["task.duration=1.0", "sim.tau_limit=[30.0, 30.0, 30.0, 30.0, 150.0, 150.0, 150.0, 28.0, 28.0, 28.0]"]
    peaks = []
    for extra in ([], ["controller.params={step_period = 0.02, wheel_speed_max = 6.0}"]):
        spec = load_spec(path, [*common, *extra])
        res = run_spec(spec)
        base = mobile_base(spec, res.robot)
        wheels = list(base.wheel_v_index)
        rates = np.array([base.velocity(q, w)[wheels] for q, w in zip(res.recording.q, res.recording.w, strict=True)])
        peaks.append(float(np.abs(rates).max()))
    assert peaks[0] > 8.0 and peaks[1] <= 6.0 * (1.0 + 1e-6)
