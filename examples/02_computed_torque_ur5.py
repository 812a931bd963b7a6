"""Computed torque with a PD law on a UR5 set point (tau = RNEA(q, v, a_cmd)), in the fast loop.

Run: python examples/02_computed_torque_ur5.py
"""

import numpy as np

from mmpc import load_robot
from mmpc.control import ComputedTorque, PDLaw, gains_from_natural
from mmpc.plan import JointSetpoint
from mmpc.sim import ArmPlant, SimSettings, loop_kind, simulate

robot = load_robot("ur5", load_visuals=False)  # from example-robot-data
q0 = np.array([0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0])
goal = np.array([1.0, -1.0, 1.2, -1.8, -1.2, 0.5])

gains = gains_from_natural(omega0=5.0, zeta=1.0)  # critically damped: kp = ω0², kd = 2 ζ ω0
law = PDLaw.create(gains.kp, gains.kd, robot.nv)
controller = ComputedTorque(robot, law, JointSetpoint(goal))
plant = ArmPlant(robot)
settings = SimSettings(dt=1e-3, duration=3.0, integrator="rk4")

print("loop:", loop_kind(plant, controller, settings))  # the fused (C++ when built) loop
rec = simulate(plant, controller, q0, np.zeros(robot.nv), settings)

error = np.abs(rec.q[-1] - goal).max()
print(f"kp = {gains.kp:g} 1/s², kd = {gains.kd:g} 1/s")
print(f"steps: {len(rec.t) - 1}, final error {error:.2e} rad, peak |tau| {np.abs(rec.tau).max():.1f} N m")
assert error < 1e-3
