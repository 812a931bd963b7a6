"""The mobile manipulator's and the base's model-error compensation (mmpc.control.mobile_manipulator_robust,
mmpc.app.tasks.mm_robust) and their robustness study (mmpc.app.robustness_tasks)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from mmpc.app.experiment import run_spec
from mmpc.app.robustness_tasks import (
    TaskStudyConfig,
    draw_task_perturbation,
    run_task_study,
    task_candidates,
)
from mmpc.app.spec import load_spec
from mmpc.base import DiffDriveModel
from mmpc.control.integral import integral_predictive_law
from mmpc.control.io_linearization import IOLinearization
from mmpc.control.mobile_manipulator_robust import IntegralIOTracking
from mmpc.errors import MmpcError, SpecError
from mmpc.plan.trajectory import StraightLine
from mmpc.robot import load_robot
from mmpc.sim import SimSettings, simulate

ROOT = Path(__file__).resolve().parents[1]
ROBUST = ROOT / "controllers" / "thesis_mmr_robust.toml"
DDMR = ROOT / "controllers" / "thesis_ddmr_mpc.toml"
SHORT = ["task.base_start=[23.0, 39.0]", "task.travel_time=6.0", "task.duration=11.0"]


@pytest.fixture(scope="module")
def heavy():
    """The short two-phase task with a 1.5 kg payload and a 1.15 base: the spec's controllers and the thesis's."""
    sets = [*SHORT, "plant.payload=1.5", f"plant.inertia_scale={[1.15] * 3 + [1.0] * 6 + [1.15] * 2}"]  # base x 1.15
    robust = run_spec(load_spec(ROBUST, sets))
    thesis = run_spec(
        load_spec(
            ROBUST,
            [*sets, "controller.kind='fl-mpc'", "base_controller.kind='fl-mpc'", "base_controller.cost='velocity'"],
        )
    )
    return robust, thesis


def test_observer_and_integral_bring_the_end_effector_to_the_target(heavy):
    robust, thesis = heavy
    assert robust.metrics.ee_final_error < 0.005
    assert thesis.metrics.ee_final_error > 10 * robust.metrics.ee_final_error


def test_the_base_integral_is_the_integral_of_the_recorded_error():
    """z of IntegralIOTracking equals ∑ T e over the calls (backward Euler, e inside the band), and a_cmd is the
    PD law plus ki z; the heavier base (× 1.2) still tracks the line."""
    robot = load_robot(ROOT / "urdf" / "ddmr.urdf", "planar")
    io = IOLinearization(DiffDriveModel(robot), 0.1, 0.0)
    q0 = robot.neutral()
    start = io.output(q0)
    ref = StraightLine(start, start + np.array([1.0, 0.5]), 2.0, profile="quintic")
    law = integral_predictive_law(0.2, 0.01, 3.0, 2)
    ctrl = IntegralIOTracking(io, law, ref, integral_band=0.05)
    plant = DiffDriveModel(robot.with_scaled_inertias(1.2))
    rec = simulate(plant, ctrl, q0, np.zeros(plant.n_eta), SimSettings(dt=1e-3, duration=3.0, integrator="rk4"))
    e = rec.y_ref - rec.y
    inside = np.abs(e) <= 0.05
    z = np.sum(np.where(inside[1:], np.diff(rec.t)[:, None] * e[1:], 0.0), axis=0)  # calls at every sample
    np.testing.assert_allclose(ctrl.z, z, rtol=1e-9, atol=1e-12)
    assert np.abs(ctrl.z).max() > 0
    assert np.linalg.norm(e[-1]) < 1e-3


def test_robust_kinds_only_where_offered():
    with pytest.raises(SpecError, match="'fl-mpci' is offered in a mobile manipulator's \\[base_controller\\] only"):
        run_spec(load_spec(ROBUST, [*SHORT, "controller.kind='fl-mpci'", "controller.h=0.2", "controller.rho=0.01"]))
    with pytest.raises(SpecError, match="decoupled models"):
        run_spec(load_spec(ROBUST, [*SHORT, "controller.model='coupled'"]))


def test_task_perturbations_and_candidates():
    c = TaskStudyConfig()
    a, b = draw_task_perturbation(3, 7, c, True), draw_task_perturbation(3, 7, c, True)
    assert a == b and 0.8 <= a.base_scale <= 1.2 and 0.0 <= a.payload <= 2.0
    assert draw_task_perturbation(3, 7, c, False).payload == 0.0
    labels = [x.label for x in task_candidates(load_spec(ROBUST))]
    assert labels == ["fl-dob (spec)", "thesis laws"]
    thesis = task_candidates(load_spec(ROBUST))[1].sections
    assert thesis["controller"]["kind"] == "fl-mpc" and "observer_gain" not in thesis["controller"]
    assert thesis["base_controller"]["kind"] == "fl-mpc" and "sigma" not in thesis["base_controller"]


def test_base_study_runs_and_is_paired():
    spec = load_spec(DDMR, ["task.p_goal=[3.0, 4.0]", "task.travel_time=3.0", "task.duration=5.0"])
    study = run_task_study(spec, 2, seed=1, jobs=1)
    (row,) = study.controllers
    assert row.samples == 2 and row.label == "fl-mpc (spec)"
    assert [r.perturbation.payload for r in study.results] == [0.0, 0.0]
    assert study.results[0].perturbation == draw_task_perturbation(1, 0, TaskStudyConfig(), False)


def test_task_study_checkpoint_resumes_the_same_samples(tmp_path):
    spec = load_spec(DDMR, ["task.p_goal=[3.0, 4.0]", "task.travel_time=3.0", "task.duration=5.0"])
    path = tmp_path / "study.pkl"
    first = run_task_study(spec, 2, seed=1, jobs=1, checkpoint=path)
    resumed = run_task_study(spec, 3, seed=1, jobs=1, checkpoint=path)
    assert resumed.results[:2] == first.results
    assert resumed.results[2] == run_task_study(spec, 3, seed=1, jobs=1).results[2]
    with pytest.raises(MmpcError, match="another study"):
        run_task_study(spec, 2, seed=2, jobs=1, checkpoint=path)


def test_fl_mpci_on_a_base_task(tmp_path):
    """[task] kind = "base" with the integral law: the heavier base (× 1.2) ends on its goal."""
    text = DDMR.read_text()
    head = text[: text.index("[controller]")].replace('"../urdf/', f'"{ROOT / "urdf"}/')
    spec = tmp_path / "base_mpci.toml"
    spec.write_text(
        head + '[controller]\nkind = "fl-mpci"\nomega0 = 9.0\nzeta = 0.75\nintegral_band = 0.05\noffset = [0.1, 0.0]\n'
        "[plant]\ninertia_scale = 1.2\n[sim]\ndt = 1e-3\n"
    )
    res = run_spec(load_spec(spec, ["task.p_goal=[3.0, 4.0]", "task.travel_time=3.0", "task.duration=5.0"]))
    assert res.head["controller"]["kind"] == "fl-mpci"
    assert np.linalg.norm(res.recording.y[-1, :2] - res.recording.y_ref[-1, :2]) < 1e-3


def test_the_arm_observer_runs_on_the_omni_base():
    # fl-dob on the arm of an omnidirectional base (4 wheel torques, 3 base inputs): during the base phase the arm
    # holds its posture under a 2 kg payload; the observer removes the sag the thesis's law keeps (e = M⁻¹ Δg / kp)
    sets = ["task.duration=1.0", "plant.payload=2.0"]
    thesis = run_spec(load_spec("ur5_omni", sets))
    robust = run_spec(load_spec("ur5_omni", [*sets, "controller.kind='fl-dob'", "controller.observer_gain=50.0"]))
    sag = [np.abs(r.recording.y[-1, 3:] - r.recording.y_ref[-1, 3:]).max() for r in (thesis, robust)]
    assert sag[0] > 0.05 and sag[1] < 0.05 * sag[0]
    assert robust.recording.tau.shape[1] == thesis.recording.tau.shape[1] == 4 + 6
    with pytest.raises(SpecError, match="'fl-mpci' runs on a differential drive"):
        run_spec(load_spec("ur5_omni", [*sets, "base_controller.kind='fl-mpci'", "base_controller.sigma=3.0"]))
