"""The Monte-Carlo robustness study: replayable samples, comparables, an analytic oracle, the CLI report."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mmpc.app.cli import main
from mmpc.app.comparables import bandwidth, comparables
from mmpc.app.controllers.laws import LQConfig, PredictiveConfig
from mmpc.app.experiment import run_spec
from mmpc.app.robustness import run_study, wilson_interval
from mmpc.app.robustness_cli import run_robustness
from mmpc.app.robustness_samples import StudyConfig, draw_perturbation, limits_of, robustness_sample
from mmpc.app.spec import load_spec
from mmpc.errors import ParameterError, SpecError

ROOT = Path(__file__).resolve().parents[1]
T2 = ROOT / "controllers/thesis_2dof_mpc.toml"
G = 9.81


def spec2(duration: float = 0.3, *extra: str):
    return load_spec(T2, [f"task.duration={duration}", *extra])


def test_perturbations_are_a_function_of_seed_and_index_only():
    a = draw_perturbation(7, 3, 2)
    assert a == draw_perturbation(7, 3, 2)
    assert a != draw_perturbation(7, 4, 2) and a != draw_perturbation(8, 3, 2)
    draws = [draw_perturbation(0, i, 3) for i in range(200)]
    scales = np.array([d.inertia_scale for d in draws])
    payloads = np.array([d.payload for d in draws])
    assert scales.min() >= 0.8 and scales.max() <= 1.2 and 0.0 <= payloads.min() and payloads.max() <= 1.0
    assert abs(scales.mean() - 1.0) < 0.02 and abs(payloads.mean() - 0.5) < 0.06  # uniform, centred
    assert len({d.noise_seed for d in draws}) == 200
    with pytest.raises(ParameterError, match="seed"):
        draw_perturbation(-1, 0, 2)


def test_samples_replay_alone_and_do_not_depend_on_the_number_of_samples():
    spec = spec2()
    three = run_study(spec, 3, seed=5, jobs=1)
    two = run_study(spec, 2, seed=5, jobs=1)
    assert three.results[:2] == two.results
    assert robustness_sample(spec, 5, 2) == three.results[2]
    assert [r.perturbation.index for r in three.results] == [0, 1, 2]


def test_parallel_samples_equal_serial_ones():
    spec = spec2(0.2)
    assert run_study(spec, 2, seed=1, jobs=2).results == run_study(spec, 2, seed=1, jobs=1).results


def test_no_perturbation_reproduces_mmpc_run():
    spec = spec2(1.0)
    calm = StudyConfig(mass_error=0.0, payload_max=0.0, noise_std=0.0, delay_steps=0)
    out = robustness_sample(spec, 0, 0, calm).outcomes[0]
    m = run_spec(spec).summary["metrics"]
    assert out.max_abs_tau == m["max_abs_tau"]
    assert out.final_error == max(abs(e) for e in m["final_error"])


def test_fl_steady_state_error_is_the_gravity_mismatch_over_the_stiffness():
    """At the goal (-pi/2, pi/2) of the thesis move both tip masses hang 1 m from joint 1 and link 2 is
    vertical, so the unmodelled gravity is g (dm1 + dm2 + payload) on joint 1 only, M̂ = [[3, 1], [1, 1]], and
    the FL loop settles at e = M̂⁻¹ Δg / kp: |e1| = g (dm1 + dm2 + m) / (2 kp) to first order. PID's integral
    removes it (slowly)."""
    spec = spec2(4.0)
    index = next(i for i in range(50) if draw_perturbation(0, i, 2).payload > 0.6)
    r = robustness_sample(spec, 0, index)
    p = r.perturbation
    excess = sum(s - 1.0 for s in p.inertia_scale) + p.payload  # [kg], the link masses are 1 kg
    fl, lq, pid = r.outcomes
    assert fl.final_error == pytest.approx(G * excess / (2 * 16.0), rel=0.05)
    assert not fl.settled  # beyond the 5 % band, 0.157 rad
    assert lq.final_error == pytest.approx(fl.final_error, rel=1e-6)  # the same loop (zeta = 1/sqrt(2))
    assert pid.settled and pid.final_error < fl.final_error / 3


def test_comparables_of_the_thesis_specs():
    robot_spec = spec2()
    from mmpc.app.build import build_robot

    robot = build_robot(robot_spec)
    cands = comparables(robot_spec, robot)
    assert [c.label for c in cands] == ["fl-mpc (spec)", "fl-lq", "pid"]
    assert cands[2].controller == load_spec(ROOT / "controllers/thesis_2dof_pid.toml").controller
    lq = cands[1].controller.config
    assert isinstance(lq, LQConfig) and cands[1].controller.registration.name == "fl-lq"
    assert lq.r == pytest.approx([1 / 256, 1 / 256])  # omega0 = 4, zeta = 1/sqrt(2): the same loop
    assert (lq.q_pos, lq.q_vel) == (1.0, 0.0)
    spec3 = load_spec(ROOT / "controllers/thesis_3dof_mpc.toml")
    cands3 = comparables(spec3, build_robot(spec3))
    assert [c.label for c in cands3] == ["fl-mpc (spec)", "fl-lq"]  # no PID gains for this arm
    lq_spec = load_spec(ROOT / "controllers/thesis_2dof_lq.toml")
    cands_lq = comparables(lq_spec, robot)
    mpc = cands_lq[1].controller.config
    assert isinstance(mpc, PredictiveConfig) and cands_lq[1].label == "fl-mpc"
    assert mpc.cost == "velocity" and mpc.kp == pytest.approx([12.247] * 2, 1e-4)
    assert mpc.omega0 is None and mpc.h is None  # one gain pair: kp + kd


@settings(max_examples=50, deadline=None, derandomize=True, database=None)
@given(st.floats(0.1, 1e3), st.floats(0.05, 3.0))
def test_bandwidth_is_the_minus_3_db_frequency(omega0, zeta):
    kp, kd = omega0**2, 2 * zeta * omega0
    w = bandwidth(kp, kd)
    gain = abs(kp / complex(kp - w * w, kd * w))
    assert gain == pytest.approx(1 / math.sqrt(2), rel=1e-9)


def test_limits_name_their_source():
    from mmpc.app.build import build_robot

    spec = spec2()
    lim = limits_of(spec, build_robot(spec))
    assert lim.values == (100.0, 100.0) and not lim.enforced and "URDF" in lim.source
    spec = spec2(0.3, "sim.tau_limit=[50.0, 20.0]")
    lim = limits_of(spec, build_robot(spec))
    assert lim.values == (50.0, 20.0) and lim.enforced and "sim.tau_limit" in lim.source


def test_wilson_interval():
    lo, hi = wilson_interval(0, 50)
    assert lo == pytest.approx(0.0, abs=1e-12) and hi == pytest.approx(0.0713, abs=1e-4)
    for k in range(11):
        a, b = wilson_interval(k, 10)
        c, d = wilson_interval(10 - k, 10)
        assert a - 1e-12 <= k / 10 <= b + 1e-12 and a == pytest.approx(1 - d) and b == pytest.approx(1 - c)


def test_spec_delay_and_noise_replace_the_defaults():
    spec = spec2(0.3, "sim.delay_steps=0", "sim.noise_std=0.0")
    study = run_study(spec, 1, jobs=1)
    assert study.config.delay_steps == 0 and study.config.noise_std == 0.0


def test_bad_studies():
    with pytest.raises(ParameterError, match="samples"):
        run_study(spec2(), 0)
    with pytest.raises(ParameterError, match="mass_error"):
        StudyConfig(mass_error=1.0)
    with pytest.raises(SpecError, match=r"\[plant\]"):
        run_study(spec2(0.3, "plant.payload=0.5"), 1)


def test_cli_table_and_json(capsys):
    argv = ["robustness", str(T2), "--samples", "2", "--seed", "3", "--set", "task.duration=0.3"]
    assert main(argv) == 0
    table = capsys.readouterr().out
    assert "| fl-mpc (spec) |" in table and "| pid |" in table and "URDF effort limits" in table
    assert main([*argv, "--json"]) == 0
    out = capsys.readouterr().out
    assert out.count("\n") == 1
    data = json.loads(out)
    assert data["samples"] == 2 and data["seed"] == 3 and len(data["results"]) == 2
    assert [c["label"] for c in data["controllers"]] == ["fl-mpc (spec)", "fl-lq", "pid"]
    assert {"success_rate", "settling_time_median", "max_abs_tau_worst", "success_ci95"} <= set(data["controllers"][0])


def test_replay_one_sample_through_run_robustness(capsys):
    args = argparse.Namespace(spec=str(T2), set=["task.duration=0.3"], seed=3, samples=50, json=True, sample=1)
    assert run_robustness(args) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["perturbation"]["index"] == 1
    p = draw_perturbation(3, 1, 2)
    assert data["perturbation"]["payload"] == p.payload and data["perturbation"]["inertia_scale"] == list(
        p.inertia_scale
    )
    assert [o["label"] for o in data["outcomes"]] == ["fl-mpc (spec)", "fl-lq", "pid"]
