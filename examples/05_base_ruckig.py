"""A differential-drive base tracks a jerk-limited ruckig reference with I/O linearization (chapter 3).

The point C ahead of the wheel axle follows a straight line timed by ruckig (v, a, j limits); the base's
nonholonomic dynamics (S(q), M̄, V̄: eq. 3.21-3.25) are linearized at C and a PD law with feed-forward acts there.
Run: python examples/05_base_ruckig.py
"""

from pathlib import Path

import numpy as np

from mmpc import load_robot
from mmpc.base import DiffDriveModel
from mmpc.control import IOLinearization, IOTracking, PDLaw, gains_from_natural
from mmpc.plan import RuckigLine
from mmpc.sim import SimSettings, simulate

URDF = Path(__file__).resolve().parents[1] / "urdf"

robot = load_robot(URDF / "ddmr.urdf", root_joint="planar")  # q = [x, y, yaw, wheels]
base = DiffDriveModel(robot)  # finds wheel_right_joint / wheel_left_joint and the wheel radius
io = IOLinearization(base, 0.1)  # C is 0.1 m ahead of the axle midpoint A

start, goal = np.array([0.0, 0.0]), np.array([3.0, 2.0])  # [m]
reference = RuckigLine(start, goal, v_max=0.8, a_max=0.5, j_max=1.0)
gains = gains_from_natural(omega0=3.0, zeta=1.0)
controller = IOTracking(io, PDLaw.create(gains.kp, gains.kd, 2), reference)

heading = float(np.arctan2(*(goal - start)[::-1]))
q0 = robot.neutral()
q0[:2], q0[2] = io.base_origin(start, heading), heading  # C on the start point, facing the goal
settings = SimSettings(dt=1e-3, duration=reference.duration + 2.0)
rec = simulate(base, controller, q0, np.zeros(base.n_eta), settings)

lag = np.linalg.norm(rec.y - rec.y_ref, axis=1)
print(f"ruckig reference: {reference.duration:.2f} s for {np.linalg.norm(goal - start):.3f} m")
print(f"max tracking error {lag.max() * 1e3:.2f} mm, final error {lag[-1] * 1e3:.3f} mm")
print("final base pose [x, y, yaw]:", np.round(rec.q[-1, :3], 3).tolist())
assert lag[-1] < 1e-3
