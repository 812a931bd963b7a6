"""The differential drive's reduced dynamics in closed form (mmpc.base.diff_drive_closed_form) against Pinocchio.

Oracles: :meth:`DiffDriveModel.reduced_dynamics` (Pinocchio's CRBA and RNEA, M̄ = Sᵀ M S, V̄ = Sᵀ RNEA(q, S η, Ṡ η))
at random states, and the kinetic energy ½ ηᵀ M̄ η against ``pin.computeKineticEnergy``; on the thesis base, on a
base with its axle and centre of mass off the base frame's origin and a flipped wheel, and with armature.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from mmpc import load_robot
from mmpc.base import DiffDriveModel
from mmpc.robot import Robot

URDF = Path(__file__).resolve().parents[1] / "urdf"


def ddmr() -> DiffDriveModel:
    return DiffDriveModel(load_robot(URDF / "ddmr.urdf", root_joint="planar", load_visuals=True))


def offset() -> DiffDriveModel:
    """ddmr.urdf with the axle at (0.05, 0.02), the left wheel turned by pi about z, the chassis's centre of mass
    moved sideways, and armature on the yaw joint and the wheels."""
    robot = load_robot(URDF / "ddmr.urdf", root_joint="planar", load_visuals=False)
    model = robot.model.copy()
    for name, flip in (("wheel_right_joint", False), ("wheel_left_joint", True)):
        jid = model.getJointId(name)
        placement = model.jointPlacements[jid].copy()
        placement.translation = placement.translation + np.array([0.05, 0.02, 0.0])
        if flip:
            placement.rotation = pin.utils.rotate("z", np.pi) @ placement.rotation
        model.jointPlacements[jid] = placement
    chassis = model.getJointId("root_yaw")
    Y = model.inertias[chassis]
    model.inertias[chassis] = pin.Inertia(Y.mass, Y.lever + np.array([0.0, 0.07, 0.0]), Y.inertia)
    model.armature = np.array([0.0, 0.0, 0.3, 0.02, 0.05])
    return DiffDriveModel(Robot(model, None, robot.source), wheel_radius=0.15)


@pytest.mark.parametrize("make", [ddmr, offset], ids=["ddmr", "offset_axle_com_armature"])
def test_closed_form_equals_pinocchios_reduced_dynamics(make):
    base = make()
    cf = base.closed_form_dynamics()
    assert cf is not None
    rng = np.random.default_rng(11)
    for _ in range(100):
        q = pin.integrate(base.model, pin.neutral(base.model), rng.uniform(-3.0, 3.0, base.model.nv))
        eta = rng.uniform(-20.0, 20.0, 2)
        ref, got = base.reduced_dynamics(q, eta), cf.reduced_dynamics(eta)
        np.testing.assert_allclose(got.M_bar, ref.M_bar, rtol=1e-12, atol=1e-12 * np.abs(ref.M_bar).max())
        np.testing.assert_allclose(got.V_bar, ref.V_bar, rtol=1e-12, atol=1e-12 * (1.0 + np.abs(ref.V_bar).max()))
        energy = pin.computeKineticEnergy(base.model, base.model.createData(), q, base.velocity(q, eta))
        assert 0.5 * eta @ got.M_bar @ eta == pytest.approx(energy, rel=1e-12)
    assert np.allclose(cf.M_bar, cf.M_bar.T) and np.all(np.linalg.eigvalsh(cf.M_bar) > 0)
    assert len(cf.constants()) == 14


def test_no_closed_form_for_a_manipulator_or_a_subclass_that_changes_the_dynamics():
    mmr = DiffDriveModel(load_robot(URDF / "mmr_6dof.urdf", root_joint="planar"))
    assert mmr.closed_form_dynamics() is None  # other joints than the wheels

    class Friction(DiffDriveModel):
        def rates(self, q, eta, tau):
            return super().rates(q, eta, tau - 0.1 * eta)

    class Same(DiffDriveModel):
        pass

    robot = load_robot(URDF / "ddmr.urdf", root_joint="planar", load_visuals=True)
    assert Friction(robot).closed_form_dynamics() is None
    assert Same(robot).closed_form_dynamics() is not None


def test_no_closed_form_for_a_wheel_whose_centre_of_mass_is_off_its_axis():
    robot = load_robot(URDF / "ddmr.urdf", root_joint="planar", load_visuals=False)
    model = robot.model.copy()
    jid = model.getJointId("wheel_left_joint")
    Y = model.inertias[jid]
    model.inertias[jid] = pin.Inertia(Y.mass, np.array([0.01, 0.0, 0.0]), Y.inertia)
    assert DiffDriveModel(Robot(model, None, robot.source), wheel_radius=0.075).closed_form_dynamics() is None
