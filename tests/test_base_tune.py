"""The base's batched tuners (mmpc.app.base_tune): a candidate's metrics are a single ``mmpc run``'s, bit for bit
(whole runs, ``closed_form=False``), or to round-off on the closed-form dynamics (tests/test_base_batch.py)."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from mmpc.app.base_sweep import sweep_base, sweep_base_batched
from mmpc.app.base_tune import (
    BaseEvaluator,
    BaseTuningProblem,
    evaluate_base,
    gain_changes,
    output_velocities,
    task_for,
    tune_base,
)
from mmpc.app.cli import main
from mmpc.app.experiment import run_spec
from mmpc.app.spec import load_spec
from mmpc.errors import MmpcError
from mmpc.tune import ArmConstraints, GainBounds, PSOSettings

ROOT = Path(__file__).resolve().parents[1]
SPEC = ROOT / "controllers/thesis_ddmr_mpc.toml"
SHORT = ("task.duration=1.5",)


def _spec_with_gains(tmp_path: Path, kp: list[float], kd: list[float]) -> Path:
    """thesis_ddmr_mpc.toml with kp, kd in [controller] instead of omega0, zeta (what a user would write)."""
    text = SPEC.read_text()
    text = text.replace('"../urdf/ddmr.urdf"', json.dumps(str(ROOT / "urdf/ddmr.urdf")))
    text = re.sub(r"^omega0 = .*$", f"kp = {kp}", text, flags=re.M)
    text = re.sub(r"^zeta = .*$", f"kd = {kd}", text, flags=re.M)
    path = tmp_path / "ddmr_gains.toml"
    path.write_text(text)
    return path


def test_a_candidate_is_a_single_run_bit_for_bit(tmp_path):
    kp, kd = [64.0, 49.0], [11.0, 9.5]  # "effort" cost: kd^2 <= 2 kp
    problem = BaseTuningProblem(str(SPEC), SHORT, closed_form=False)  # whole runs (the closed form: round-off)
    config = task_for(problem).spec.controller.config
    m = evaluate_base(problem, [gain_changes(config, np.array(kp), np.array(kd))])
    run = run_spec(load_spec(_spec_with_gains(tmp_path, kp, kd), list(SHORT)))
    rec, metrics = run.recording, run.metrics
    assert m.ran.all() and not m.diverged.any()
    assert m.kp[0].tolist() == run.head["controller"]["kp"] and m.kd[0].tolist() == run.head["controller"]["kd"]
    assert m.tau_max[0].tolist() == metrics.step.tau_max and m.tau_min[0].tolist() == metrics.step.tau_min
    assert m.settling_time[0].tolist() == metrics.tracking_settling_time
    # the fitness from the single run's recording: e = y_ref - y, edot = v_ref - ydot, ydot by central differences
    # of C's position along the plant's velocity (pin.integrate), not through the closed-form Gamma
    task = task_for(problem)
    io, model = task.io_linearization(), task.plant.model
    eps = 1e-6

    def ydot(q: np.ndarray, w: np.ndarray) -> np.ndarray:
        v = task.plant.velocity(q, w)
        ahead, back = pin.integrate(model, q, v * eps), pin.integrate(model, q, -v * eps)
        return (io.output(ahead) - io.output(back)) / (2 * eps)

    err = rec.y_ref - rec.y
    derr = rec.v_ref - np.array([ydot(q, w) for q, w in zip(rec.q, rec.w, strict=True)])
    assert m.fitness[0] == pytest.approx(float(np.sum(err**2) + np.sum(derr**2)), rel=1e-7)
    # the vectorized ydot is the closed form's, row by row, to round-off
    rows = np.array([io.output_velocity(q, w) for q, w in zip(rec.q, rec.w, strict=True)])
    np.testing.assert_allclose(output_velocities(io, rec.q, rec.w), rows, rtol=0, atol=1e-14)


def test_batched_sweep_equals_the_serial_sweep():
    grid, zeta = np.array([4.0, 9.0]), 0.999 / np.sqrt(2)
    evaluator = BaseEvaluator(BaseTuningProblem(str(SPEC), (), 1.5, closed_form=False), jobs=1)
    batched = sweep_base_batched(evaluator, grid, zeta, tau_limit=150.0, settling_limit=1.0)
    serial = sweep_base(load_spec(SPEC), grid, zeta, tau_limit=150.0, settling_limit=1.0, duration=1.5)
    for name in ("kp", "kd", "tau_max", "tau_min", "settling_time", "feasible", "diverged"):
        assert np.array_equal(getattr(batched, name), getattr(serial, name), equal_nan=True), name
    # on the closed-form dynamics (the tuner's default): the same to round-off
    closed = sweep_base_batched(
        BaseEvaluator(BaseTuningProblem(str(SPEC), (), 1.5), jobs=1), grid, zeta, tau_limit=150.0, settling_limit=1.0
    )
    for name in ("kp", "kd", "feasible", "diverged"):
        assert np.array_equal(getattr(closed, name), getattr(serial, name)), name
    for name in ("tau_max", "tau_min"):
        np.testing.assert_allclose(getattr(closed, name), getattr(serial, name), rtol=1e-12)
    np.testing.assert_allclose(closed.settling_time, serial.settling_time, rtol=0, atol=1e-3)


def test_copso_of_the_base_is_the_same_on_one_and_two_workers():
    problem = BaseTuningProblem(str(SPEC), ("task.duration=0.6",))
    settings, constraints = PSOSettings(particles=4, iterations=2), ArmConstraints(150.0, 1.0)
    box = GainBounds(40.0, 100.0, 2.0, 8.0)  # all of it gains of the 'effort' law (kd^2 <= 2 kp): every one runs
    results = []
    for jobs in (1, 2):
        evaluator = BaseEvaluator(problem, jobs)
        try:
            results.append(tune_base(problem, evaluator, box, constraints, settings, seed=3))
        finally:
            evaluator.close()
    a, b = results
    assert np.array_equal(a.kp, b.kp) and np.array_equal(a.kd, b.kd)
    assert np.array_equal(a.pso.best_fitness, b.pso.best_fitness)
    # the best candidate's run is the swarm's best: its fitness is the reported one
    assert a.metrics.fitness[0] == a.pso.fitness
    assert a.pso.evaluations == 8 and np.isfinite(a.pso.best_fitness).all()


def test_tune_cli_copso_on_a_base_spec(capsys):
    args = ["tune", str(SPEC), "--method", "pso", "--particles", "3", "--iterations", "2", "--jobs", "1"]
    assert main([*args, "--set", "task.duration=0.5", "--tau-max", "150", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["method"] == "pso" and out["equation"] == "4.10" and len(out["kp"]) == 2
    assert main(["tune", str(SPEC), "--method", "pso", "--scheduler", "tcp://127.0.0.1:1"]) == 2
    assert "--scheduler" in capsys.readouterr().err
    assert main(["tune", str(SPEC), "--method", "sweep", "--part", "base"]) == 2  # a base task has no parts
    assert "only a mobile-manipulator task has parts" in capsys.readouterr().err
    for bad, word in (("--particles=0", "particles"), ("--jobs=0", "--jobs"), ("--kd-bounds=3", "--kd-bounds")):
        assert main(["tune", str(SPEC), "--method", "pso", bad]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and word in err, err


def test_copso_of_the_base_resumes_from_its_checkpoint(tmp_path):
    problem = BaseTuningProblem(str(SPEC), ("task.duration=0.3",))
    evaluator = BaseEvaluator(problem, jobs=1)
    box, constraints = GainBounds(40.0, 100.0, 2.0, 8.0), ArmConstraints(150.0, 1.0)
    path = tmp_path / "swarm.npz"
    first = tune_base(problem, evaluator, box, constraints, PSOSettings(particles=3, iterations=2), 1, checkpoint=path)
    runs = evaluator.runs
    again = tune_base(problem, evaluator, box, constraints, PSOSettings(particles=3, iterations=2), 1, checkpoint=path)
    assert np.array_equal(first.kp, again.kp) and first.pso.fitness == again.pso.fitness
    assert evaluator.runs == runs + 1  # a finished checkpoint: only the best is run again
    with pytest.raises(MmpcError, match="another run"):
        tune_base(
            problem, evaluator, GainBounds(40.0, 90.0, 2.0, 8.0), constraints, PSOSettings(3, 2), 1, checkpoint=path
        )
