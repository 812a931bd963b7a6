"""Near the physical limit: the free-path minimum time of the thesis 2-DOF move, a retimed waypoint path, and
fl-cmpc fed the minimum-time reference under its own measured computing time (docs/near_limit.md)."""

from pathlib import Path

import numpy as np

from mmpc import load_robot
from mmpc.app.experiment import run_spec
from mmpc.app.spec import load_spec
from mmpc.plan import min_time_reference, retime_waypoints
from mmpc.plan.time_optimal import minimum_time

ROOT = Path(__file__).resolve().parents[1]
robot = load_robot(str(ROOT / "urdf/planar_2dof.urdf"), load_visuals=False)
q0, q_goal = np.array([np.pi / 2, -np.pi / 2]), np.array([-np.pi / 2, np.pi / 2])

# 1. along the straight joint path (TOPP-RA) and with the path left free (casadi + ipopt), |tau| <= 100, |v| <= 20
straight = minimum_time(robot, q0, q_goal, 100.0, v_max=20.0)
free = min_time_reference(robot, q0, q_goal, 100.0, intervals=30)  # 60 (the default): 0.476 s
print(f"straight path {straight:.3f} s, free path {free.duration:.3f} s ({free.duration / straight:.2f} x)")
print(f"plant check (RK4 at 1 ms, saturated): max deviation {free.check.tracking_error:.1e} rad")

# 2. any joint path, e.g. from a planner: retimed by TOPP-RA under torque, speed and acceleration limits
path = retime_waypoints(robot, [q0, [0.3, 0.5], q_goal], tau_max=100.0, v_max=20.0, a_max=300.0, margin=0.95)
print(f"retimed waypoints: {path.duration:.3f} s")

# 3. the spec: fl-cmpc tracks the minimum-time reference, each torque applied after its measured computing time
spec = load_spec(ROOT / "controllers/thesis_2dof_cmpc_fast.toml", ["task.intervals=30"])
m = run_spec(spec).summary["metrics"]
print(
    f"fl-cmpc settles in {max(m['settling_time']):.3f} s, max |tau| {m['max_abs_tau']:.1f} N m, "
    f"max |v| {max(m['max_abs_v']):.1f} rad/s"
)
