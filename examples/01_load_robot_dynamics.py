"""Load a robot from its URDF and evaluate its dynamics: M(q), C(q, v), G(q), RNEA and ABA.

Run: python examples/01_load_robot_dynamics.py
"""

from pathlib import Path

import numpy as np

from mmpc import load_robot

URDF = Path(__file__).resolve().parents[1] / "urdf"

robot = load_robot(URDF / "planar_2dof.urdf")  # the thesis's two-link arm (chapter 2)
print(f"robot {robot.name}: nq = {robot.nq}, nv = {robot.nv}, joints {robot.joint_names}")

q = np.array([np.pi / 2, -np.pi / 2])  # rad
v = np.array([0.5, -0.2])  # rad/s
a = np.array([1.0, 0.0])  # rad/s²

M = robot.mass_matrix(q)  # CRBA [kg m²]
C = robot.coriolis_matrix(q, v)
G = robot.gravity(q)  # N m
tau = robot.inverse_dynamics(q, v, a)  # RNEA: M a + C v + G

print("M =", np.round(M, 4).tolist())
print("G =", np.round(G, 4).tolist())
print("tau = RNEA(q, v, a) =", np.round(tau, 4).tolist())

# RNEA is M a + C v + G, and ABA inverts it
residual = np.abs(tau - (M @ a + C @ v + G)).max()
back = np.abs(robot.forward_dynamics(q, v, tau) - a).max()
print(f"|RNEA - (M a + C v + G)| = {residual:.1e}, |ABA(RNEA(a)) - a| = {back:.1e}")
assert residual < 1e-10 and back < 1e-10
print("end effector at", np.round(robot.ee_position(q), 4).tolist(), "m")
