"""Payload estimation two ways (issue #18): Slotine-Li adaptive computed torque, which adapts the last body's
inertial parameters online, and batch least squares on the recorded run (what `mmpc identify REC` does).

The thesis 2-DOF arm carries an unknown 0.5 kg payload at its tip; the reference is a windowed Fourier-series
excitation. The full-size runs: `mmpc run thesis_6dof_adaptive`, and `mmpc run thesis_6dof_excitation --record
exc.npz` then `mmpc identify exc.npz` (docs/beyond.md).
Run: python examples/12_adaptive_identify.py
"""

from pathlib import Path

import numpy as np

from mmpc import load_robot
from mmpc.control import AdaptiveComputedTorque
from mmpc.identify import identify_bodies
from mmpc.plan import FourierExcitation
from mmpc.sim import ArmPlant, SimSettings, simulate

URDF = Path(__file__).resolve().parents[1] / "urdf"

robot = load_robot(URDF / "planar_2dof.urdf", load_visuals=False)  # the controller's model: no payload
plant = robot.with_payload(0.5)
q0, goal = np.array([0.3, -0.5]), np.array([-0.4, 0.8])
ref = FourierExcitation(q0, goal, 4.0, 0.6, 2.0)  # 4 s, 0.6 rad, 3 harmonics of a 2 s period
ctrl = AdaptiveComputedTorque(robot, ref, lam=4.0, k_s=4.0, gamma=20.0, length=1.0)  # adapts body 2 (the last)
settings = SimSettings(dt=1e-3, duration=5.0, integrator="rk4")
rec = simulate(ArmPlant(plant), ctrl, q0, np.zeros(2), settings)

m0 = robot.model.inertias[2].mass
adaptive = ctrl.mass_estimate[0] - m0
print(f"adaptive: payload estimate {adaptive:.4f} kg after {rec.t[-1]:g} s (true 0.5 kg)")
print(f"final tracking error {np.abs(rec.q[-1] - goal).max():.1e} rad")

noisy_q = rec.q + np.random.default_rng(0).normal(0.0, 1e-3, rec.q.shape)  # a 1e-3 rad encoder
ls = identify_bodies(robot, rec.t, noisy_q, rec.tau)  # Savitzky-Golay derivatives, least squares
print(f"least squares: payload estimate {ls.added_mass[0]:.4f} kg (condition {ls.condition:.3g})")
assert abs(adaptive - 0.5) < 0.025 and abs(ls.added_mass[0] - 0.5) < 0.01
