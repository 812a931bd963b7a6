"""``mmpc tune`` of the kinds with state (mmpc.app.stateful_tune): a fresh controller per candidate, metrics equal to
the batched simulator's on a PD law (a second algorithm) and to the candidate's single run, the gains mapping of
each kind, the CLI."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from mmpc import metrics
from mmpc.app.cli import main
from mmpc.app.resources import shipped_spec
from mmpc.app.spec import load_spec
from mmpc.app.stateful_tune import (
    StatefulTuningProblem,
    candidate_change,
    evaluate_stateful,
    task_for,
)
from mmpc.app.tasks.joint import build_controller, simulate_joint
from mmpc.app.tune_cli import problem_from_spec
from mmpc.control.gains import horizon_from_gains
from mmpc.tune.parallel import evaluate_chunk

SHORT = ("task.duration=1.0",)
KP = np.array([[12.25, 12.25], [20.0, 9.0], [12.25, 12.25]])
KD = np.array([[6.3, 6.3], [8.0, 5.0], [6.3, 6.3]])


def test_pd_law_equals_the_batched_simulator() -> None:
    # fl-mpc has kp/kd keys: run here one candidate at a time through the registry, it must give the batched
    # simulator's metrics (another implementation of the same loop)
    sets = (*SHORT, "sim.integrator='rk4'")
    problem = StatefulTuningProblem(str(shipped_spec("thesis_2dof_mpc")), sets)
    got = evaluate_stateful(problem, KP, KD)
    ref = evaluate_chunk(problem_from_spec(load_spec(shipped_spec("thesis_2dof_mpc"), list(sets))), KP, KD)
    for name in ("q", "v", "tau_min", "tau_max", "max_abs_tau", "sum_e2", "sum_edot2", "energy", "final_error"):
        assert np.allclose(getattr(got, name), getattr(ref, name), rtol=1e-9, atol=1e-9), name
    assert np.allclose(got.settling_time, ref.settling_time, equal_nan=True, atol=1.5e-3)
    assert np.allclose(got.overshoot, ref.overshoot, atol=1e-9)


def test_a_fresh_observer_per_candidate_equals_its_single_run() -> None:
    problem = StatefulTuningProblem(str(shipped_spec("thesis_2dof_robust")), SHORT)
    got = evaluate_stateful(problem, KP, KD)
    # candidate 2 repeats candidate 0 after another candidate's run: no state carried over
    for name in ("q", "tau_max", "sum_e2", "settling_time"):
        a, b = getattr(got, name)[0], getattr(got, name)[2]
        assert np.array_equal(a, b, equal_nan=True), name
    # the single run of the spec with candidate 1's gains (kp/kd replacing its h/rho), scored by mmpc.metrics
    task = task_for(problem)
    section = task.spec.controller
    change = candidate_change(section.config, KP[1], KD[1], "here")
    assert change is not None
    ctrl = build_controller(task, dataclasses.replace(section, config=dataclasses.replace(section.config, **change)))
    assert np.allclose(ctrl.report.kp, KP[1]) and ctrl.controller.observer.gain.tolist() == [5.0, 5.0]
    rec = simulate_joint(task, ctrl.controller)
    m = metrics.step_metrics(rec.t, rec.q, task.q_goal, rec.tau, task.band, task.band_mode)
    assert np.allclose(got.q[1], rec.q[-1], rtol=0, atol=0)
    assert np.allclose(got.tau_max[1], m["tau_max"]) and np.allclose(got.tau_min[1], m["tau_min"])
    ts = np.array([np.nan if x is None else x for x in m["settling_time"]])
    assert np.allclose(got.settling_time[1], ts, equal_nan=True, atol=1.5e-3)
    assert np.allclose(got.final_error[1], m["final_error"])


def test_gains_map_to_each_kind() -> None:
    kp, kd = np.array([12.25, 16.0]), np.array([7.0, 9.0])
    mpci = load_spec(shipped_spec("thesis_2dof_robust"), ["controller.kind='fl-mpci'"]).controller.config
    c = candidate_change(mpci, kp, kd, "x")
    assert c is not None and c["omega0"] is None
    for i in range(2):
        hz = horizon_from_gains(float(kp[i]), float(kd[i]), "velocity")
        assert (c["h"][i], c["rho"][i]) == (hz.h, hz.rho)
    adaptive = load_spec(shipped_spec("thesis_2dof_adaptive")).controller.config
    c = candidate_change(adaptive, kp, kd, "x")
    assert c is not None
    lam, ks = np.array(c["lam"]), np.array(c["k_s"])
    assert np.allclose(lam * ks, kp) and np.allclose(lam + ks, kd) and np.all(lam <= ks)
    assert candidate_change(adaptive, np.array([16.0, 16.0]), np.array([6.0, 6.0]), "x") is None  # zeta < 1
    # zeta = 1 a few ulps below the double root (as the sweep's gains from omega0 = 3, zeta = 1 - 1e-16 land)
    c = candidate_change(adaptive, np.array([9.0, 9.0]), np.array([6.0, 6.0]) * (1.0 - 1e-15), "x")
    assert c is not None and np.allclose(c["lam"], 3.0) and np.allclose(c["k_s"], 3.0)


def test_cli_tunes_the_stateful_kinds(capsys: pytest.CaptureFixture[str]) -> None:
    args = ["--method", "pso", "--particles", "3", "--iterations", "2", "--jobs", "1", "--set", "task.duration=1.0"]
    assert main(["tune", str(shipped_spec("thesis_2dof_adaptive")), *args]) == 0
    out = capsys.readouterr().out
    assert "fitness" in out and "kp" in out
    code = main(["tune", str(shipped_spec("thesis_2dof_robust")), *args, "--scheduler", "tcp://127.0.0.1:1"])
    assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "local worker processes only" in err[0]


def test_gains_off_the_cost_domain_are_not_run() -> None:
    # kd² < 2 kp has no (h, ρ) of the "velocity" law: fl-dob's outer law cannot be built, the candidate is not run
    problem = StatefulTuningProblem(str(shipped_spec("thesis_2dof_robust")), ("task.duration=0.2",))
    got = evaluate_stateful(problem, np.array([[12.25, 12.25], [64.0, 12.25]]), np.array([[6.3, 6.3], [1.5, 6.3]]))
    assert got.diverged.tolist() == [False, True] and np.isinf(got.fitness[1]) and np.isfinite(got.fitness[0])
