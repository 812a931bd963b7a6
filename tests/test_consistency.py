"""The same spec gives the same physics through every path: `mmpc run`, `mmpc tune`, the batch simulator."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from mmpc.app.experiment import run_spec
from mmpc.app.spec import load_spec
from mmpc.app.tune_cli import problem_from_spec
from mmpc.metrics import settling_time
from mmpc.tune.parallel import SerialEvaluator
from mmpc.tune.sweep import sweep_omega0

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("gravity", [None, 0.0, 10.0])
def test_a_one_point_sweep_equals_mmpc_run(gravity):
    sets = ["task.duration=1.0", 'sim.integrator="semi_implicit_euler"']
    if gravity is not None:
        sets.append(f"robot.gravity={gravity}")
    spec = load_spec(ROOT / "controllers/thesis_2dof_mpc.toml", sets)
    run = run_spec(spec).summary["metrics"]
    problem = problem_from_spec(spec)
    res = sweep_omega0(problem, SerialEvaluator(problem), np.array([4.0]), 1 / np.sqrt(2))
    np.testing.assert_allclose(res.tau_min[0], run["tau_min"], rtol=1e-9)
    np.testing.assert_allclose(res.tau_max[0], run["tau_max"], rtol=1e-9)


def test_wheel_radius_key_reaches_the_base_task():
    spec = ROOT / "controllers/thesis_ddmr_mpc.toml"
    small = run_spec(load_spec(spec, ["task.duration=0.5", "robot.wheel_radius=0.15"])).summary["metrics"]
    big = run_spec(load_spec(spec, ["task.duration=0.5", "robot.wheel_radius=0.3"])).summary["metrics"]
    assert big["max_abs_tau"] != pytest.approx(small["max_abs_tau"], rel=1e-3)


def test_an_output_that_does_not_move_counts_as_settled():
    t = np.linspace(0.0, 1.0, 11)
    y = np.column_stack([np.minimum(t * 2, 1.0), np.full(11, 0.02) + 1e-12 * t])  # joint 2 holds at 0.02
    ts = settling_time(t, y, np.array([1.0, 0.02]), band=0.05)
    assert ts[0] == pytest.approx(0.5)
    assert ts[1] == 0.0
