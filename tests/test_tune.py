"""Gain tuning: ω0 sweep (sect. 2.6.3), COPSO with Deb's rules (sect. 4.5), serial == joblib == Dask, CLI."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from mmpc.app.cli import main
from mmpc.control.gains import gains_from_horizon
from mmpc.errors import ParameterError
from mmpc.robot import load_robot
from mmpc.sim import SimSettings
from mmpc.tune import (
    ArmConstraints,
    Evaluation,
    GainBounds,
    JoblibEvaluator,
    PSOSettings,
    SerialEvaluator,
    TuningProblem,
    copso,
    deb_better,
    feasible_intervals,
    omega0_grid,
    parallel,
    sweep_omega0,
    tune_gains,
)
from mmpc.tune.pso import plot_convergence
from mmpc.tune.sweep import plot_sweep

ROOT = Path(__file__).resolve().parents[1]
URDF = ROOT / "urdf"
SPEC_3DOF = ROOT / "controllers" / "thesis_3dof_mpc.toml"
Q0 = np.array([np.pi / 4, np.pi / 3, 0.0])
QG = np.array([-np.pi / 2, np.pi / 4, np.pi / 6])
ZETA = 0.999 / np.sqrt(2.0)


@pytest.fixture(scope="module")
def arm3_problem():
    robot = load_robot(URDF / "arm_3dof.urdf", load_visuals=False)
    settings = SimSettings(dt=1e-3, duration=2.5, integrator="semi_implicit_euler")
    return TuningProblem(robot.source, Q0, QG, settings, cost="effort", label="arm3")


@pytest.fixture(scope="module")
def tiny_problem():
    robot = load_robot(URDF / "arm_3dof.urdf", load_visuals=False)
    settings = SimSettings(dt=2e-3, duration=0.4, integrator="rk4")
    return TuningProblem(robot.source, Q0, QG, settings, cost="velocity", label="tiny")


# --- sweep -------------------------------------------------------------------------------------------


def test_omega0_grid():
    np.testing.assert_allclose(omega0_grid("1:10:0.05")[[0, -1]], [1.0, 10.0])
    assert omega0_grid("1:10:0.05").size == 181
    assert omega0_grid("2:2:1").tolist() == [2.0]
    for bad in ("1:10", "a:b:c", "0:1:0.1", "2:1:0.1", "1:2:0"):
        with pytest.raises(ParameterError):
            omega0_grid(bad)


def test_feasible_intervals():
    w = np.arange(1.0, 9.0)
    assert feasible_intervals(w, np.array([0, 1, 1, 0, 1, 0, 1, 1], bool)) == [(2.0, 3.0), (5.0, 5.0), (7.0, 8.0)]
    assert feasible_intervals(w, np.zeros(8, bool)) == []


def test_sweep_finds_the_feasible_interval_of_the_3dof_arm(arm3_problem, tmp_path):
    """|τ| ≤ 100 N m, T ≤ 1.7 s (eq. 2.92): measured interval ≈ [1.75, 5.75]; with eq. 2.93's settling
    estimate its lower end moves to the thesis's 2.78 (docs/reproduction.md, "Gain tuning")."""
    grid = omega0_grid("1.5:6.5:0.05")
    res = sweep_omega0(arm3_problem, SerialEvaluator(arm3_problem), grid, ZETA, tau_limit=100.0, settling_limit=1.7)
    assert len(res.intervals) == 1
    lo, hi = res.intervals[0]
    assert 1.7 <= lo <= 1.8 and 5.6 <= hi <= 5.9
    assert res.choice == hi  # the rule: the largest feasible ω0
    assert lo <= 2.79 <= hi  # the thesis's choice is feasible here too
    ((t_lo, t_hi),) = res.thesis_intervals
    assert t_lo == pytest.approx(2.8) and t_hi == hi  # eq. 2.93 needs ω0 ≥ 2.7825
    i = res.index(hi)
    assert max(res.tau_max[i].max(), -res.tau_min[i].min()) <= 100.0
    assert max(res.tau_max[i + 1].max(), -res.tau_min[i + 1].min()) > 100.0
    # the envelope estimate bounds the measured settling time from above
    assert np.all(res.settling_estimate[:, None] >= res.settling_time)
    paths = plot_sweep(res, tmp_path, "arm3")
    assert {p.name for p in paths} >= {"arm3_sweep_tau_max.png", "arm3_sweep_tau_min.svg", "arm3_sweep_settling.png"}
    assert all(p.stat().st_size > 1000 for p in paths)
    assert not list(tmp_path.glob(".*.tmp"))


# --- COPSO -------------------------------------------------------------------------------------------


def test_deb_rules():
    f_a, g_a = np.array([5.0, 1.0, 9.0, 1.0, np.nan]), np.array([0.0, 0.1, 0.2, 0.0, 0.0])
    f_b, g_b = np.array([1.0, 100.0, 0.0, 2.0, 1.0]), np.array([0.3, 0.0, 0.5, 0.0, 0.0])
    # feasible beats infeasible; infeasible loses to feasible whatever the fitness; smaller violation wins;
    # both feasible: smaller fitness wins; NaN fitness counts as +inf
    assert deb_better(f_a, g_a, f_b, g_b).tolist() == [True, False, True, True, False]


def sphere_with_constraint(x: np.ndarray) -> Evaluation:
    """min x0² + x1² subject to x0 ≥ 1: the unconstrained optimum (0, 0) is infeasible."""
    return Evaluation((x**2).sum(axis=1), np.maximum(1.0 - x[:, 0], 0.0))


def test_copso_respects_a_constraint_that_excludes_the_unconstrained_optimum():
    res = copso(sphere_with_constraint, [-5.0, -5.0], [5.0, 5.0], PSOSettings(particles=30, iterations=60), seed=4)
    assert res.feasible
    assert res.x[0] == pytest.approx(1.0, abs=2e-3) and res.x[1] == pytest.approx(0.0, abs=2e-2)
    assert res.fitness == pytest.approx(1.0, abs=5e-3)
    assert np.all(np.diff(res.best_fitness[res.best_violation == 0]) <= 0)  # the best never gets worse
    assert res.evaluations == 30 * 60


def test_copso_is_seeded():
    s = PSOSettings(particles=10, iterations=8)
    a = copso(sphere_with_constraint, [-5.0, -5.0], [5.0, 5.0], s, seed=7)
    b = copso(sphere_with_constraint, [-5.0, -5.0], [5.0, 5.0], s, seed=7)
    c = copso(sphere_with_constraint, [-5.0, -5.0], [5.0, 5.0], s, seed=8)
    assert np.array_equal(a.x, b.x) and np.array_equal(a.best_fitness, b.best_fitness)
    assert not np.array_equal(a.x, c.x)


def test_pso_settings_validate():
    assert PSOSettings().inertia(0) == 0.9 and PSOSettings().inertia(48) == pytest.approx(0.4)
    for bad in ({"particles": 0}, {"iterations": 0}, {"w_min": 1.0, "w_max": 0.5}, {"c1": -1.0}):
        with pytest.raises(ParameterError):
            PSOSettings(**bad)
    with pytest.raises(ParameterError):
        GainBounds(kp_min=10.0, kp_max=5.0)


def tiny_tuning(problem, evaluator, seed=3):
    return tune_gains(
        problem,
        evaluator,
        GainBounds(4.0, 30.0, 8.0, 20.0),  # kd² ≥ 64 ≥ 2 kp: every particle identifiable (velocity cost)
        ArmConstraints(tau_max=80.0),
        PSOSettings(particles=8, iterations=3),
        seed,
    )


def test_tune_gains_identifies_h_rho_and_is_deterministic(tiny_problem):
    ev = SerialEvaluator(tiny_problem)
    a, b = tiny_tuning(tiny_problem, ev), tiny_tuning(tiny_problem, ev)
    assert np.array_equal(a.kp, b.kp) and np.array_equal(a.pso.best_fitness, b.pso.best_fitness)
    assert a.pso.feasible and np.all(a.kd**2 >= 2 * a.kp)
    for kp, kd, hz in zip(a.kp, a.kd, a.horizons, strict=True):
        g = gains_from_horizon(hz.h, hz.rho, "velocity")
        assert g.kp == pytest.approx(kp, rel=1e-9) and g.kd == pytest.approx(kd, rel=1e-9)
    assert a.metrics.size == 1
    margins = a.margins()
    assert len(margins["tau"]) == 3 and min(margins["tau"]) >= 0 and margins["settling"] is None


def test_serial_equals_joblib_bit_for_bit(tiny_problem):
    serial = tiny_tuning(tiny_problem, SerialEvaluator(tiny_problem))
    ev = JoblibEvaluator(tiny_problem, jobs=2, chunks=3)
    try:
        par = tiny_tuning(tiny_problem, ev)
    finally:
        ev.close()
    assert np.array_equal(serial.kp, par.kp) and np.array_equal(serial.kd, par.kd)
    assert np.array_equal(serial.pso.best_fitness, par.pso.best_fitness)
    assert serial.pso.fitness == par.pso.fitness


def test_dask_equals_serial_bit_for_bit(tiny_problem):
    distributed = pytest.importorskip("distributed")
    from mmpc.tune import DaskEvaluator

    serial = tiny_tuning(tiny_problem, SerialEvaluator(tiny_problem))
    with (
        distributed.LocalCluster(
            n_workers=2, processes=True, threads_per_worker=1, host="127.0.0.1", dashboard_address=None
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        ev = DaskEvaluator(tiny_problem, cluster.scheduler_address)
        try:
            on_dask = tiny_tuning(tiny_problem, ev)
            loaded = client.run(lambda: len(parallel._ROBOTS))  # one robot per worker, parsed once
        finally:
            ev.close()
    assert np.array_equal(serial.kp, on_dask.kp) and np.array_equal(serial.pso.best_fitness, on_dask.pso.best_fitness)
    assert set(loaded.values()) == {1}


def test_dask_worker_death_is_retried_and_equals_serial(tiny_problem, tmp_path):
    """A worker dies while it runs a chunk: the nanny restarts it, the scheduler runs the chunk again, and the
    tuning equals the serial one bit for bit (issue 22, item 7)."""
    distributed = pytest.importorskip("distributed")
    from distributed.diagnostics.plugin import WorkerPlugin

    from mmpc.tune import DaskEvaluator

    class DieOnce(WorkerPlugin):
        """The first worker to start a chunk kills its own process (os._exit), once for the whole cluster (an
        O_EXCL marker file), as a crashed or pre-empted machine would."""

        def __init__(self, marker: str) -> None:
            self.marker = marker

        def transition(self, key, start, finish, **kwargs) -> None:
            import os

            if finish == "executing" and "evaluate_chunk" in str(key):
                try:
                    os.close(os.open(self.marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY))
                except FileExistsError:
                    return
                os._exit(1)

    serial = tiny_tuning(tiny_problem, SerialEvaluator(tiny_problem))
    marker = tmp_path / "died"
    with (
        distributed.LocalCluster(
            n_workers=2, processes=True, threads_per_worker=1, host="127.0.0.1", dashboard_address=None
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        client.register_plugin(DieOnce(str(marker)))
        ev = DaskEvaluator(tiny_problem, cluster.scheduler_address)
        try:
            on_dask = tiny_tuning(tiny_problem, ev)
        finally:
            ev.close()
    assert marker.exists(), "no worker died: the test did not exercise the retry"
    assert np.array_equal(serial.kp, on_dask.kp) and np.array_equal(serial.pso.best_fitness, on_dask.pso.best_fitness)


def test_robot_is_cached_per_process(tiny_problem):
    assert parallel.robot_for(tiny_problem)[0] is parallel.robot_for(tiny_problem)[0]


def test_convergence_plot(tmp_path):
    res = copso(sphere_with_constraint, [-5.0, -5.0], [5.0, 5.0], PSOSettings(particles=6, iterations=5), seed=1)
    path = plot_convergence(res, tmp_path / "conv.png")
    assert path.stat().st_size > 1000


# --- CLI -------------------------------------------------------------------------------------------


def test_cli_sweep_json(capsys):
    argv = ["tune", str(SPEC_3DOF), "--method", "sweep", "--omega0", "1.5:6.5:0.25", "--tau-max", "100"]
    argv += ["--settling-max", "1.7", "--jobs", "1", "--json"]
    argv += ["--set", "task.duration=2.5", "--set", 'sim.integrator="semi_implicit_euler"']
    assert main(argv) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["method"] == "sweep" and out["choice"] == out["intervals"][-1][1]
    assert out["at_choice"]["margins"]["tau"] and min(out["at_choice"]["margins"]["tau"]) >= 0
    assert len(out["omega0"]) == 21 and len(out["tau_max"][0]) == 3 and "written" not in out


def test_cli_pso_text(capsys, tmp_path):
    spec = tmp_path / "arm3.toml"
    spec.write_text(SPEC_3DOF.read_text().replace('"../urdf/arm_3dof.urdf"', json.dumps(str(URDF / "arm_3dof.urdf"))))
    argv = ["tune", str(spec), "--method", "pso", "--particles", "4", "--iterations", "2", "--jobs", "1"]
    argv += ["--tau-max", "100", "--set", "task.duration=0.3", "--set", "sim.dt=0.002", "--plots", str(tmp_path)]
    assert main(argv) == 0
    text = capsys.readouterr().out
    for key in ("kp", "kd", "h ", "rho", "fitness", "margins"):
        assert key in text
    assert (tmp_path / "arm3_copso_convergence.png").exists()


def test_cli_errors_are_one_line_exit_2(capsys):
    assert main(["tune", str(SPEC_3DOF), "--method", "sweep", "--omega0", "1:x:2"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--omega0" in err
    assert main(["tune", str(SPEC_3DOF), "--method", "pso", "--particles", "0", "--jobs", "1"]) == 2
    assert "particles" in capsys.readouterr().err


def test_cli_sweep_plots_are_written_together_or_not_at_all(capsys, tmp_path, monkeypatch):
    """The sweep's six figures are staged and renamed into place together: a failure at the fourth leaves none
    (and an existing file of the same name untouched)."""
    from mmpc.errors import OutputError
    from mmpc.tune import sweep

    out_dir = tmp_path / "figs"
    out_dir.mkdir()
    (out_dir / "thesis_3dof_mpc_sweep_tau_max.png").write_bytes(b"old")
    argv = ["tune", str(SPEC_3DOF), "--method", "sweep", "--omega0", "1:3:3", "--jobs", "1", "--set"]
    argv += ["task.duration=0.3", "--plots", str(out_dir)]
    real, count = sweep.write_figure, []

    def failing(fig, path):
        count.append(path)
        if len(count) == 4:
            raise OutputError(f"{path}: cannot write the figure: No space left on device")
        return real(fig, path)

    monkeypatch.setattr(sweep, "write_figure", failing)
    assert main(argv) == 2
    assert sorted(p.name for p in out_dir.iterdir()) == ["thesis_3dof_mpc_sweep_tau_max.png"]
    assert (out_dir / "thesis_3dof_mpc_sweep_tau_max.png").read_bytes() == b"old"
    monkeypatch.setattr(sweep, "write_figure", real)
    assert main(argv) == 0
    names = sorted(p.name for p in out_dir.iterdir())
    assert len(names) == 6 and all(n.startswith("thesis_3dof_mpc_sweep_") for n in names), names
    capsys.readouterr()
