"""Constrained PSO (COPSO, chapter 4) tunes kp, kd of the 6-DOF arm under |tau| <= 100 N m and a settling bound.

Every particle is one closed loop; a swarm is one batch (simulate_batch). A few particles and iterations here:
the thesis's run is `mmpc tune thesis_6dof_copso --method pso`.
Run: python examples/07_copso.py
"""

from pathlib import Path

import numpy as np

from mmpc import load_robot
from mmpc.sim import SimSettings
from mmpc.tune import ArmConstraints, GainBounds, PSOSettings, SerialEvaluator, TuningProblem, tune_gains

URDF = Path(__file__).resolve().parents[1] / "urdf"

q0 = np.array([0.0, -np.pi / 3, np.pi / 7, 3 * np.pi / 4, np.pi / 8, np.pi / 5])  # section 4.5's move [rad]
goal = np.array([0.5321, 0.0, 1.5669, np.pi, np.pi / 4, np.pi / 6])
problem = TuningProblem(
    source=load_robot(URDF / "arm_6dof.urdf", load_visuals=False).source,  # workers rebuild it from this
    q0=q0,
    target=goal,
    settings=SimSettings(dt=1e-3, duration=3.0, integrator="semi_implicit_euler"),
)
result = tune_gains(
    problem,
    SerialEvaluator(problem),
    bounds=GainBounds(kp_min=1.0, kp_max=100.0, kd_min=1.0, kd_max=30.0),
    constraints=ArmConstraints(tau_max=100.0, settling_max=1.7),
    settings=PSOSettings(particles=12, iterations=8),
    seed=0,
)

m = result.metrics
print("kp [1/s²] =", np.round(result.kp, 2).tolist())
print("kd [1/s]  =", np.round(result.kd, 2).tolist())
print(f"max |tau| = {float(m.max_abs_tau[0]):.1f} N m, slowest settling = {float(np.nanmax(m.settling_time[0])):.3f} s")
feasible = float(m.max_abs_tau[0]) <= 100.0 and float(np.nanmax(m.settling_time[0])) <= 1.7
print("feasible:", feasible)
assert feasible
