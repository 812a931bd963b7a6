"""The mobile manipulator's batched tuners (mmpc.app.mm_tune): a candidate is a single ``mmpc run`` of the spec with
the part's gains written into it, bit for bit; its metrics against oracles computed from that run's recording."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from mmpc import native
from mmpc.app.base_tune import gain_changes
from mmpc.app.cli import main
from mmpc.app.experiment import run_spec
from mmpc.app.mm_tune import (
    MMEvaluator,
    MMTuningProblem,
    evaluate_mm,
    part_zeta,
    run_candidate,
    spec_for,
    sweep_mm,
    tune_mm,
)
from mmpc.app.spec import load_spec
from mmpc.app.tasks.base import tracking_settling
from mmpc.control.gains import gains_from_horizon, horizon_from_natural
from mmpc.errors import MmpcError
from mmpc.sim.native_base import NativeBaseTracking
from mmpc.tune import ArmConstraints, GainBounds, PSOSettings

ROOT = Path(__file__).resolve().parents[1]
SPEC = ROOT / "controllers/thesis_mmr_6dof.toml"
# the two-phase task shortened: a 3 s line from near M, the switch soon after (loose tolerances), the arm phase
SHORT = (
    "task.travel_time=3.0",
    "task.duration=4.5",
    "task.position_tolerance=0.05",
    "task.speed_tolerance=0.05",
    "task.base_start=[28.0, 47.0]",
)
FIELDS = ("t", "q", "w", "a", "tau", "y", "y_ref", "v_ref", "a_cmd", "phase")


def _spec_with(tmp_path: Path, section: str, kp: list[float], kd: list[float]) -> Path:
    """thesis_mmr_6dof.toml with kp, kd written into [section] (what a user would write)."""
    text = SPEC.read_text().replace('"../urdf/', json.dumps(str(ROOT / "urdf")).rstrip('"') + "/")
    head, rest = text.split(f"[{section}]\n", 1)
    body, sep, tail = rest.partition("\n[")
    body = re.sub(r"^(kp|kd|h|rho) = .*\n?", "", body, flags=re.M)
    body = f"kp = {kp}\nkd = {kd}\n" + body
    path = tmp_path / f"mm_{section}.toml"
    path.write_text(f"{head}[{section}]\n{body}{sep}{tail}")
    return path


@pytest.fixture
def kernel_spy(monkeypatch):
    taken: list[bool] = []
    create = NativeBaseTracking.create

    def spy(*args):
        out = create(*args)
        taken.append(out is not None)
        return out

    monkeypatch.setattr(NativeBaseTracking, "create", spy)
    return taken


def _same_recordings(a, b) -> None:
    for name in FIELDS:
        assert np.array_equal(getattr(a, name), getattr(b, name)), name


def test_an_arm_candidate_is_a_single_run_bit_for_bit(tmp_path, kernel_spy):
    kp, kd = [20.0, 22.0, 25.0, 18.0, 25.0, 24.0], [9.0, 9.5, 10.0, 7.5, 10.0, 10.0]  # velocity cost: kd² ≥ 2 kp
    problem = MMTuningProblem(str(SPEC), SHORT, "arm")
    config = spec_for(problem).controller.config
    change = gain_changes(config, np.array(kp), np.array(kd))
    m = evaluate_mm(problem, [change])
    mine = run_candidate(problem, change)
    assert kernel_spy[-1] == (native.library() is not None)  # the kernel's mobile-manipulator loop when it is built
    run = run_spec(load_spec(_spec_with(tmp_path, "controller", kp, kd), list(SHORT)))
    rec, metrics = run.recording, run.metrics
    _same_recordings(mine.recording, rec)
    assert set(rec.phase.tolist()) == {0, 1}  # it switched: both phases are in the fitness
    assert m.ran.all() and not m.diverged.any()
    assert m.kp[0].tolist() == run.head["controller"]["kp"] and m.kd[0].tolist() == run.head["controller"]["kd"]
    assert m.tau_max[0].tolist() == metrics.step.tau_max[2:] and m.tau_min[0].tolist() == metrics.step.tau_min[2:]
    assert m.ee_final_error[0] == metrics.ee_final_error and m.switch_time[0] == metrics.switch_time
    # eq. 4.9 from the plant's state: e = the arm's set point (the start posture, then the goal solved at the
    # switch) minus q of the arm joints, edot = -qdot (set points)
    model = run.robot.model
    arm_q = [model.idx_qs[model.getJointId(f"joint{i}")] for i in range(1, 7)]
    arm_v = [model.idx_vs[model.getJointId(f"joint{i}")] for i in range(1, 7)]
    goal = np.where((rec.phase == 1)[:, None], np.asarray(run.head["plan"]["q_arm_goal"]), load_spec(SPEC).task.q0_arm)
    err = goal - rec.q[:, arm_q]
    from mmpc.app.tasks.mm_bases import mobile_base

    plant = mobile_base(load_spec(SPEC), run.robot)
    qdot = np.array([plant.velocity(q, w)[arm_v] for q, w in zip(rec.q, rec.w, strict=True)])
    assert m.fitness[0] == pytest.approx(float(np.sum(err**2) + np.sum(qdot**2)), rel=1e-12)
    # settling from the switch: the last sample outside the band of each joint's step, by brute force
    arm = rec.phase == 1
    t, gap = rec.t[arm] - rec.t[arm][0], np.abs(goal[arm] - rec.q[arm][:, arm_q])
    step = np.abs(gap[0])
    band = np.where(step < 1e-3 * step.max(), 0.05 * step.max(), 0.05 * step)
    for j in range(6):
        out = np.flatnonzero(gap[:, j] > band[j])
        expect = 0.0 if out.size == 0 else (np.nan if out[-1] == len(t) - 1 else t[out[-1] + 1])
        assert np.isclose(m.settling_time[0, j], expect, equal_nan=True, rtol=0, atol=1e-12), j


def test_a_base_candidate_is_a_single_run_bit_for_bit(tmp_path):
    kp, kd = [64.0, 60.0], [11.0, 10.5]  # the base's effort cost: kd² ≤ 2 kp
    problem = MMTuningProblem(str(SPEC), SHORT, "base")
    config = spec_for(problem).base_controller.config
    m = evaluate_mm(problem, [gain_changes(config, np.array(kp), np.array(kd))])
    run = run_spec(load_spec(_spec_with(tmp_path, "base_controller", kp, kd), list(SHORT)))
    rec, metrics = run.recording, run.metrics
    assert m.kp[0].tolist() == run.head["base_controller"]["kp"]
    assert m.tau_max[0].tolist() == metrics.step.tau_max[:2] and m.tau_min[0].tolist() == metrics.step.tau_min[:2]
    assert m.ee_final_error[0] == metrics.ee_final_error
    # eq. 4.10's counterpart: C's velocity by central differences of its position along the plant's velocity
    from mmpc.app.tasks.mm_bases import mobile_base

    plant = mobile_base(load_spec(SPEC), run.robot)
    offset = np.array([0.3, 0.0])  # [base_controller] offset

    def c_of(q: np.ndarray) -> np.ndarray:
        th = q[2]
        return q[:2] + np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]]) @ offset

    eps = 1e-6
    ydot = []
    for q, w in zip(rec.q, rec.w, strict=True):
        v = plant.velocity(q, w)
        ahead, back = pin.integrate(plant.model, q, v * eps), pin.integrate(plant.model, q, -v * eps)
        ydot.append((c_of(ahead) - c_of(back)) / (2 * eps))
    err, derr = rec.y_ref[:, :2] - rec.y[:, :2], rec.v_ref[:, :2] - np.array(ydot)
    assert np.array_equal(rec.y[:, :2], np.array([c_of(q) for q in rec.q]))  # y is C of the plant's q
    assert m.fitness[0] == pytest.approx(float(np.sum(err**2) + np.sum(derr**2)), rel=1e-7)
    moving = rec.t < 3.0
    expect = tracking_settling(rec.t[moving], err[moving], 0.05, "relative")
    assert m.settling_time[0].tolist() == expect


def test_the_sweep_runs_the_law_at_each_omega0():
    evaluator = MMEvaluator(MMTuningProblem(str(SPEC), SHORT, "base"), jobs=1)
    zeta = part_zeta(evaluator.problem)
    res = sweep_mm(evaluator, np.array([4.0, 6.0]), zeta, tau_limit=20.0, settling_limit=2.0)
    for i, w in enumerate((4.0, 6.0)):
        hz = horizon_from_natural(w, zeta, "effort")
        np.testing.assert_allclose(res.sweep.kp[i], gains_from_horizon(hz.h, hz.rho, "effort").kp, rtol=1e-12)
    assert np.isfinite(res.candidates.ee_final_error).all() and res.sweep.feasible.any()


def test_copso_of_the_arm_is_the_same_on_one_and_two_workers():
    problem = MMTuningProblem(str(SPEC), ("task.duration=0.5",), "arm")  # the base phase: the arm holds its posture
    settings, constraints = PSOSettings(particles=3, iterations=2), ArmConstraints(100.0, 2.0)
    box = GainBounds(10.0, 30.0, 8.0, 12.0)  # all of it gains of the 'velocity' law (kd² ≥ 2 kp): every one runs
    results = []
    for jobs in (1, 2):
        evaluator = MMEvaluator(problem, jobs)
        try:
            results.append(tune_mm(problem, evaluator, box, constraints, settings, seed=2, per_output=False))
        finally:
            evaluator.close()
    a, b = results
    assert np.array_equal(a.kp, b.kp) and np.array_equal(a.pso.best_fitness, b.pso.best_fitness)
    assert a.metrics.fitness[0] == a.pso.fitness and len(a.kp) == 6 and np.isfinite(a.pso.best_fitness).all()


def test_tune_cli_on_the_mobile_manipulator(capsys):
    sets = [x for s in SHORT for x in ("--set", s)]
    args = ["tune", str(SPEC), "--method", "pso", "--particles", "2", "--iterations", "1", "--jobs", "1", *sets]
    assert main([*args, "--part", "base", "--kp-bounds", "40:90", "--kd-bounds", "5:9", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["part"] == "base" and out["equation"] == "4.10" and len(out["kp"]) == 2
    assert out["ee_final_error"] >= 0.0 and len(out["tau_max"]) == 2
    assert main(["tune", str(SPEC), "--method", "sweep", "--omega0", "5:6:1", "--jobs", "1", *sets]) == 0
    text = capsys.readouterr().out
    assert "part arm" in text and "omega0 5 .. 6" in text
    for bad, word in (
        (["--part", "wheels"], "--part"),
        (["--tau-max", "1,2"], "--tau-max"),
        (["--scheduler", "tcp://127.0.0.1:1"], "--scheduler"),
        (["--set", "controller.kind='fl-pd'"], "omega0"),
    ):
        assert main(["tune", str(SPEC), "--method", "sweep", *bad]) == 2, bad
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and word in err, err
    assert main(["tune", str(ROOT / "controllers/thesis_ddmr_mpc.toml"), "--method", "sweep", "--part", "arm"]) == 2
    assert "mobile-manipulator" in capsys.readouterr().err


def test_copso_of_the_mobile_manipulator_resumes_from_its_checkpoint(tmp_path):
    problem = MMTuningProblem(str(SPEC), ("task.duration=0.3",), "base")
    evaluator = MMEvaluator(problem, jobs=1)
    box, constraints = GainBounds(40.0, 100.0, 2.0, 8.0), ArmConstraints(20.0)
    path = tmp_path / "swarm.npz"
    first = tune_mm(problem, evaluator, box, constraints, PSOSettings(particles=2, iterations=2), 1, checkpoint=path)
    runs = evaluator.runs
    again = tune_mm(problem, evaluator, box, constraints, PSOSettings(particles=2, iterations=2), 1, checkpoint=path)
    assert np.array_equal(first.kp, again.kp) and first.pso.fitness == again.pso.fitness
    assert evaluator.runs == runs + 1  # a finished checkpoint: only the best is run again
    other = MMTuningProblem(str(SPEC), ("task.duration=0.3",), "arm")
    with pytest.raises(MmpcError, match="another run"):
        tune_mm(other, MMEvaluator(other, 1), box, constraints, PSOSettings(2, 2), 1, checkpoint=path)
