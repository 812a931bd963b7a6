"""Robustness: one controller, many plants. The controller keeps the nominal model; each plant of the batch
carries an unknown payload and scaled link inertias (a Monte-Carlo sample), all run in one simulate_batch.

The full study is `mmpc robustness thesis_2dof_mpc_97nm --samples 50` (docs/robustness.md).
Run: python examples/08_robustness.py
"""

from pathlib import Path

import numpy as np

from mmpc import load_robot
from mmpc.control import gains_from_natural
from mmpc.sim import SimSettings, simulate_batch

URDF = Path(__file__).resolve().parents[1] / "urdf"

robot = load_robot(URDF / "planar_2dof.urdf", load_visuals=False)  # the controller's model
q0, goal = np.array([np.pi / 2, -np.pi / 2]), np.array([-np.pi / 2, np.pi / 2])
rng = np.random.default_rng(0)
samples = 16
payloads = rng.uniform(0.0, 0.3, samples)  # [kg] at the end effector
scales = rng.uniform(0.9, 1.1, samples)  # link inertias x scale
plants = [robot.with_payload(float(m)).with_scaled_inertias(float(s)) for m, s in zip(payloads, scales, strict=True)]

g = gains_from_natural(omega0=4.0, zeta=1.0)
kp, kd = np.full((samples, 2), g.kp), np.full((samples, 2), g.kd)
settings = SimSettings(dt=1e-3, duration=5.0, integrator="rk4")
nominal = simulate_batch(robot, kp[:1], kd[:1], q0, goal, settings, band=0.05, band_mode="absolute")
m = simulate_batch(robot, kp, kd, q0, goal, settings, plant=plants, band=0.05, band_mode="absolute")

t_s = m.settling_time.max(axis=1)  # slowest joint, within 0.05 rad [s] (NaN: never settled)
print(f"nominal: settling {np.nanmax(nominal.settling_time):.3f} s, max |tau| {nominal.max_abs_tau[0]:.1f} N m")
settled = ~np.isnan(t_s)
print(
    f"{samples} perturbed plants: {int(settled.sum())} settle within 0.05 rad, max |tau| {m.max_abs_tau.max():.1f} N m"
)
error = np.abs(m.final_error).max(axis=1)  # the nominal model's gravity term misses the payload: a steady error
print(f"final error {error.min():.2e}-{error.max():.2e} rad, diverged: {int(m.diverged.sum())}")
slope = np.polyfit(payloads, error, 1)[0]
print(f"steady error grows with the payload: {slope:.3f} rad/kg")
assert not m.diverged.any() and slope > 0 and np.abs(nominal.final_error).max() < 1e-3
