"""A batch of base runs on the closed-form dynamics (mmpc.sim.base_batch, mmpc/native/base_batch.hpp).

Oracles: each candidate run alone (a batch of one: bit for bit), and the whole Pinocchio runs of the spec the
tuner makes without the closed form (``BaseTuningProblem(closed_form=False)``: ``mmpc run``'s numbers bit for bit,
tests/test_base_tune.py) — equal to round-off, the two models agreeing to ~1e-15 (tests/test_closed_form.py).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from mmpc import native
from mmpc.app.base_tune import BaseTuningProblem, closed_form_batch, evaluate_base, gain_changes, task_for
from mmpc.app.tasks.base import build_base_controller, controller_io, initial_state

ROOT = Path(__file__).resolve().parents[1]
SPEC = str(ROOT / "controllers/thesis_ddmr_mpc.toml")
FIELDS = ("kp", "kd", "tau_max", "tau_min", "settling_time", "final_error", "window_end", "fitness", "diverged", "ran")

pytestmark = pytest.mark.skipif(native.library() is None, reason=f"native kernel {native.status()}")


def changes(problem, n=5, seed=0):
    config = task_for(problem).spec.controller.config
    rng = np.random.default_rng(seed)
    kp = rng.uniform(10.0, 100.0, (n, 2))
    kd = np.sqrt(2.0 * kp) * rng.uniform(0.5, 1.0, (n, 2))  # the 'effort' law's domain
    return [gain_changes(config, a, b) for a, b in zip(kp, kd, strict=True)]


@pytest.mark.parametrize(
    "sets",
    [
        ("task.duration=1.5",),
        ("task.duration=1.0", "sim.integrator='semi_implicit_euler'"),
        ("task.duration=1.0", "sim.control_period=0.003", "sim.record_every=4"),
        ("task.duration=0.7", "task.travel_time=0.4", "task.p_goal=[1.5, 1.3]"),
    ],
    ids=["rk4", "euler", "period_record_every", "short_window"],
)
def test_closed_form_candidates_equal_whole_runs_to_round_off(sets):
    closed = BaseTuningProblem(SPEC, sets)
    whole = BaseTuningProblem(SPEC, sets, closed_form=False)
    batch = changes(closed)
    a, b = evaluate_base(closed, batch), evaluate_base(whole, batch)
    assert closed_form_batch(closed, build_base_controller(task_for(closed)).controller) is not None
    assert np.array_equal(a.kp, b.kp) and np.array_equal(a.kd, b.kd)
    assert not a.diverged.any() and not b.diverged.any()
    for name in ("tau_max", "tau_min"):
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(a.fitness, b.fitness, rtol=1e-11)
    np.testing.assert_allclose(a.final_error, b.final_error, rtol=0, atol=1e-12)
    assert np.array_equal(a.window_end, b.window_end)
    dt = task_for(closed).settings.dt * task_for(closed).settings.record_every
    np.testing.assert_allclose(a.settling_time, b.settling_time, rtol=0, atol=dt)


def test_a_candidate_in_a_batch_equals_it_alone_bit_for_bit():
    problem = BaseTuningProblem(SPEC, ("task.duration=1.0",))
    batch = changes(problem, 6, seed=1)
    together = evaluate_base(problem, batch)
    for i in (0, 3, 5):
        alone = evaluate_base(problem, [batch[i]])
        for name in FIELDS:
            assert np.array_equal(getattr(alone, name)[0], getattr(together, name)[i], equal_nan=True), name


def test_divergence_is_flagged_as_in_whole_runs():
    sets = ("task.duration=1.0",)
    closed, whole = BaseTuningProblem(SPEC, sets), BaseTuningProblem(SPEC, sets, closed_form=False)
    config = task_for(closed).spec.controller.config
    stiff = gain_changes(config, np.full(2, 1e8), np.full(2, 1e4))  # omega = 1e4 rad/s: RK4 at 1 ms blows up
    batch = [*changes(closed, 2, seed=2), stiff]
    a, b = evaluate_base(closed, batch), evaluate_base(whole, batch)
    assert a.diverged.tolist() == b.diverged.tolist() == [False, False, True]
    assert np.isinf(a.fitness[2]) and np.isnan(a.tau_max[2]).all() and np.isfinite(a.fitness[:2]).all()


def test_noise_declines_the_closed_form_and_runs_whole_runs():
    sets = ("task.duration=0.5", "sim.noise_std=1e-4")
    closed, whole = BaseTuningProblem(SPEC, sets), BaseTuningProblem(SPEC, sets, closed_form=False)
    assert closed_form_batch(closed, build_base_controller(task_for(closed)).controller) is None
    batch = changes(closed, 2, seed=3)
    a, b = evaluate_base(closed, batch), evaluate_base(whole, batch)
    for name in FIELDS:
        assert np.array_equal(getattr(a, name), getattr(b, name), equal_nan=True), name


def test_the_batch_starts_where_the_task_starts():
    problem = BaseTuningProblem(SPEC, ("task.duration=0.3",))
    task = task_for(problem)
    ctrl = build_base_controller(task).controller
    q0, eta0 = initial_state(controller_io(task, ctrl), task.p_start, task.theta0)
    runner = closed_form_batch(problem, ctrl)
    assert runner is not None
    terms = ctrl.tracking_terms()
    r = runner.run(q0, eta0, np.array([terms.kp]), np.array([terms.kd]), 0.3, 0.05, True)
    assert r.fitness.shape == (1,) and np.isfinite(r.fitness).all()
    assert r.window_end[0] == pytest.approx(0.299)  # the window is t < 0.3
