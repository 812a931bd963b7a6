"""The thesis's Table 2.2 in one batch: the predictive law ("velocity" cost) on the two-link arm for four ω0.

Each row: the horizon (h, ρ) that gives the closed loop (ω0, ζ = √2/2) (eq. 2.41-2.44, corrected), the gains
of the law, and the step's metrics from simulate_batch (all four candidates in one batched loop).
Run: python examples/04_thesis_2dof_table.py
"""

from pathlib import Path

import numpy as np

from mmpc import load_robot
from mmpc.control import horizon_from_natural, predictive_law
from mmpc.sim import SimSettings, simulate_batch

URDF = Path(__file__).resolve().parents[1] / "urdf"

robot = load_robot(URDF / "planar_2dof.urdf", load_visuals=False)
q0, goal = np.array([np.pi / 2, -np.pi / 2]), np.array([-np.pi / 2, np.pi / 2])  # section 2.3.3's move
omega0 = np.array([1.0, 4.0, 8.0, 9.0])  # rad/s
zeta = np.sqrt(2.0) / 2.0

horizons = [horizon_from_natural(w, zeta, "velocity") for w in omega0]
laws = [predictive_law(hz.h, hz.rho, "velocity", robot.nv) for hz in horizons]
kp = np.array([law.kp for law in laws])  # (4, 2) [1/s²]
kd = np.array([law.kd for law in laws])  # (4, 2) [1/s]

m = simulate_batch(robot, kp, kd, q0, goal, SimSettings(dt=1e-3, duration=10.0, integrator="rk4"))

print(f"{'omega0':>6} {'h [s]':>7} {'rho':>8} {'kp':>7} {'kd':>7} {'t_s1 [s]':>8} {'tau1 min':>9}")
for i, (w, hz) in enumerate(zip(omega0, horizons, strict=True)):
    t_s = m.settling_time[i, 0]
    print(f"{w:6.1f} {hz.h:7.4f} {hz.rho:8.1e} {kp[i, 0]:7.2f} {kd[i, 0]:7.3f} {t_s:8.3f} {m.tau_min[i, 0]:9.2f}")

assert np.allclose(kp[:, 0], omega0**2) and not m.diverged.any()
assert np.all(np.diff(m.settling_time[:, 0]) < 0)  # a faster loop settles sooner
print("rows: 4, all settled")
