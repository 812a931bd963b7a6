"""The thesis's headline task (chapter 4), shortened: the base drives to the standoff point M, then the arm
brings its wrist centre to the target N, solved by inverse geometry from the base's actual pose.

Run: python examples/06_two_phase_mobile_manipulator.py
"""

from pathlib import Path

import numpy as np
import pinocchio as pin

from mmpc import load_robot
from mmpc.base import DiffDriveModel
from mmpc.control import IOLinearization, IOTracking, MobileManipulatorController, PDLaw, predictive_law
from mmpc.plan import plan_two_phase
from mmpc.sim import SimSettings, simulate

URDF = Path(__file__).resolve().parents[1] / "urdf"

robot = load_robot(URDF / "mmr_6dof.urdf", root_joint="planar")  # the plant: base and arm coupled
plant = DiffDriveModel(robot)
q0_arm = np.array([0.0, -np.pi / 3, np.pi / 7, 3 * np.pi / 4, np.pi / 8, np.pi / 5])  # rad
target = np.array([4.0, 5.0, 1.75])  # N [m]
plan = plan_two_phase([1.0, 1.0], target, q0_arm, duration=8.0, tracked_point=(0.3, 0.0))
print(f"standoff point M = {np.round(plan.standoff.point, 3).tolist()} m")

q0 = robot.neutral()
q0[:3] = (*plan.base_start, plan.standoff.alpha)
arm_q = [robot.model.idx_qs[robot.model.getJointId(f"joint{i}")] for i in range(1, 7)]
q0[arm_q] = q0_arm

# the thesis's decoupled controllers: the base's law on C (0.3 m ahead of A) with the bare base's model,
# the arm's computed torque on the arm with its base locked
base_model = DiffDriveModel(load_robot(URDF / "ddmr.urdf", root_joint="planar"))  # the thesis's bare base
base = IOTracking(IOLinearization(base_model, 0.3), predictive_law(0.1483, 1e-4, "effort", 2), plan.phases[0].reference)
arm_law = PDLaw.create(np.array([21.0, 21.0, 25.0, 17.0, 25.0, 25.0]), np.array([9.0, 9.0, 10.0, 7.0, 10.0, 10.0]), 6)
arm = robot.locked(["root_x", "root_y", "root_yaw", "wheel_left_joint", "wheel_right_joint"], q0)
controller = MobileManipulatorController(plant, base, arm_law, plan, q0, arm)

rec = simulate(plant, controller, q0, np.zeros(plant.n_eta), SimSettings(dt=1e-3, duration=14.0))
for k, name in enumerate(rec.phase_names):
    times = rec.t[rec.phase == k]
    print(f"phase {name}: {times[0]:.3f} s -> {times[-1]:.3f} s")
wrist = robot.model.getJointId("joint4")  # the wrist centre
pin.forwardKinematics(robot.model, robot.data, rec.q[-1])
miss = float(np.linalg.norm(robot.data.oMi[wrist].translation - target))
print(f"wrist centre {miss * 1e3:.2f} mm from N")
assert len(rec.phase_names) == 2 and miss < 0.01

# Tip-over (mmpc.support): the ZMP of the ground reaction this motion needs, against the wheels' and caster's triangle;
# the line starts at speed from rest: negative at once ([task] support_margin shapes the references against it)
from mmpc.support import support_polygon, support_trace  # noqa: E402

polygon = support_polygon(plant)
trace = support_trace(plant, rec.t, rec.q, rec.w, rec.a, polygon, every=10)
print(
    f"support margin: min {trace.min_margin:.3f} m at {trace.t_min_margin:.2f} s, < 0 from {trace.t_first_negative} s"
)
assert polygon.names == ("wheel_right_joint", "wheel_left_joint", "chassis_1") and trace.t_first_negative == 0.0
