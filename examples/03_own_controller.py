"""Your own controller: any object with reset(t0, q, w) and __call__(t, q, w) -> tau runs in simulate.

Run: python examples/03_own_controller.py
"""

from pathlib import Path

import numpy as np

from mmpc import load_robot
from mmpc.plan import JointSetpoint
from mmpc.sim import ArmPlant, SimSettings, loop_kind, simulate

URDF = Path(__file__).resolve().parents[1] / "urdf"


class GravityCompensatedPD:
    """tau = G(q) + Kp (q_goal - q) - Kd v: a PD on the joints with gravity compensation."""

    def __init__(self, robot, reference, kp=200.0, kd=40.0):
        self.robot, self.reference, self.kp, self.kd = robot, reference, kp, kd

    def reset(self, t0, q, w):
        self.calls = 0

    def __call__(self, t, q, v):
        self.calls += 1
        goal = self.reference.sample(t).pos
        return self.robot.gravity(q) + self.kp * (goal - q) - self.kd * v


robot = load_robot(URDF / "planar_2dof.urdf")
goal = np.array([-np.pi / 2, np.pi / 2])
controller = GravityCompensatedPD(robot, JointSetpoint(goal))
plant = ArmPlant(robot)
settings = SimSettings(dt=1e-3, duration=4.0)

print("loop:", loop_kind(plant, controller, settings))  # your controller runs in the general loop
rec = simulate(plant, controller, np.array([np.pi / 2, -np.pi / 2]), np.zeros(2), settings)
error = np.abs(rec.q[-1] - goal).max()
print(f"controller calls: {controller.calls}, final error {error:.2e} rad")
assert error < 1e-2
