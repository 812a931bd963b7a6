"""Arms with continuous joints (nq != nv: Kinova Gen2 from example-robot-data) run in joint tasks: the spec gives
one coordinate per joint, configurations come from pin.integrate, errors from pin.difference.

Oracles: the unit-circle constraint of each continuous joint along the run, Pinocchio's difference between the
final configuration and the goal, and finite differences of the configuration reference against its velocity.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from mmpc.app.experiment import run_spec
from mmpc.app.spec import load_spec
from mmpc.errors import ParameterError
from mmpc.plan import CoordinateReference, RuckigProfile, joint_configuration, one_dof_joints, unwrapped_coordinates

SPEC = """
[robot]
name = "kinova"
ee_frame = "j2s6s200_end_effector"

[task]
q0 = [0.0, 3.14, 3.14, 0.0, 3.14, 0.0]
q_goal = [4.0, 2.8, 3.6, 0.5, 3.4, -3.5]
duration = 1.5

[controller]
kind = "fl-mpc"
cost = "velocity"
omega0 = 8.0
zeta = 0.9

[sim]
dt = 1e-3
"""


@pytest.fixture()
def spec_path(tmp_path):
    path = tmp_path / "kinova.toml"
    path.write_text(SPEC)
    return path


def _continuous(model):
    return [j for j in range(1, model.njoints) if model.joints[j].nq == 2]


def test_step_reaches_the_goal_configuration_the_short_way(spec_path):
    res = run_spec(load_spec(spec_path))
    model, rec = res.robot.model, res.recording
    assert res.robot.nq == 9 and res.robot.nv == 6
    assert res.completion is not None and res.completion.done
    q_goal = joint_configuration(model, [4.0, 2.8, 3.6, 0.5, 3.4, -3.5])
    assert np.abs(pin.difference(model, rec.q[-1], q_goal)).max() < 1e-4
    for j in _continuous(model):  # (cos, sin) stays on the unit circle
        iq = model.idx_qs[j]
        assert np.abs(np.hypot(rec.q[:, iq], rec.q[:, iq + 1]) - 1.0).max() < 1e-12
    # joint 1 went the short way from 0 to 4 rad: to 4 - 2 pi
    assert res.metrics.final_error[0] == pytest.approx(0.0, abs=1e-4)
    coords = unwrapped_coordinates(model, rec.q, [0.0, 3.14, 3.14, 0.0, 3.14, 0.0])
    assert coords[-1, 0] == pytest.approx(4.0 - 2 * np.pi, abs=1e-4)


def test_ruckig_profile_is_followed_across_pi(spec_path):
    overrides = ['task.reference="ruckig"', "task.v_max=4.0", "task.a_max=8.0", "task.j_max=40.0", "task.duration=3.0"]
    res = run_spec(load_spec(spec_path, overrides))
    model, rec = res.robot.model, res.recording
    assert res.completion is not None and res.completion.done
    coords = unwrapped_coordinates(model, rec.q, [0.0, 3.14, 3.14, 0.0, 3.14, 0.0])
    np.testing.assert_allclose(coords[-1], [4.0, 2.8, 3.6, 0.5, 3.4, -3.5], atol=2e-3)  # the long way, as planned
    assert res.head["robot"]["nq"] == 9 and res.tail["task"]["q_goal"] == [4.0, 2.8, 3.6, 0.5, 3.4, -3.5]


def test_coordinate_reference_velocity_is_the_derivative_of_its_configuration():
    import example_robot_data

    model = example_robot_data.load("kinova").model
    theta0, theta1 = np.zeros(6), np.array([4.0, 0.5, -0.3, 3.5, 0.2, -3.5])
    ref = CoordinateReference(model, RuckigProfile(theta0, theta1, 3.0, 6.0, 30.0))
    h = 1e-6
    for t in (0.3, 0.9, 1.4):
        s, a, b = ref.sample(t), ref.sample(t - h), ref.sample(t + h)
        np.testing.assert_allclose(pin.difference(model, a.pos, b.pos) / (2 * h), s.vel, atol=1e-6)
        many = ref.sample_many([t])
        np.testing.assert_allclose(many.pos[0], s.pos, atol=0)
    assert ref.dim == 6 and ref.sample(0.0).pos.size == 9


def test_only_one_dof_joints_have_coordinates():
    model = pin.Model()
    model.addJoint(0, pin.JointModelSpherical(), pin.SE3.Identity(), "ball")
    with pytest.raises(ParameterError, match=r"joint 'ball'.*nv = 3"):
        one_dof_joints(model)
    with pytest.raises(ParameterError, match="2 joint coordinates given"):
        joint_configuration(pin.buildSampleModelManipulator(), [0.0, 1.0])
