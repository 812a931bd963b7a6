"""Every shipped arm spec with a feedback-linearizing law behaves as the thesis says it should (eq. 2.28-2.30).

Computed torque on the exact model turns the arm into decoupled double integrators q̈_i = a_cmd,i, and the PD
form of the law (eq. 2.37 / 2.84 / LQ) then gives each joint error the linear dynamics ë + kd ė + kp e = 0. The
oracle is that linear system, discretised exactly for a command held over each step (zero-order hold): nothing
of Pinocchio, the plant or the integrator is in it. The runs are the real ``mmpc run`` path (spec -> robot ->
controller -> simulate), 1 s long, on the URDFs and robots the specs name (thesis arms, UR5, Panda).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from mmpc.app.experiment import run_spec
from mmpc.app.spec import load_spec

ROOT = Path(__file__).resolve().parents[1]
SPECS = [
    p
    for p in sorted((ROOT / "controllers").glob("*.toml"))
    if load_spec(p).section("task").get("kind", "joint") == "joint"
    and load_spec(p).section("controller")["kind"] in ("fl-mpc", "fl-lq", "fl-pd")
    # the oracle is the law on the exact model towards a set point: no tracked trajectory, no model error,
    # no noise or delay (thesis_6dof_excitation has all four, on purpose)
    and load_spec(p).section("task").get("reference", "step") == "step"
    and not {"payload", "inertia_scale"} & set(load_spec(p).section("plant"))
    and not load_spec(p).section("sim").get("noise_std")
    and not load_spec(p).section("sim").get("delay_steps")
]


def held_command_response(
    kp: np.ndarray, kd: np.ndarray, e0: np.ndarray, ed0: np.ndarray, dt: float, n: int, symplectic: bool
) -> np.ndarray:
    """e_k of ë = −kp e − kd ė with the command computed at t_k and held over [t_k, t_k + dt): exact (zero-order
    hold), or as semi-implicit Euler advances a double integrator (ė⁺ = ė + dt a, e⁺ = e + dt ė⁺)."""
    e, ed = e0.astype(float).copy(), ed0.astype(float).copy()
    out = np.empty((n + 1, e.size))
    out[0] = e
    for k in range(n):
        a = -kp * e - kd * ed
        if symplectic:
            ed = ed + dt * a
            e = e + dt * ed
        else:
            e, ed = e + dt * ed + 0.5 * dt * dt * a, ed + dt * a
        out[k + 1] = e
    return out


def deviation(spec: Path, dt: float | None = None) -> tuple[float, str]:
    """max_k |e_k − e_k(oracle)| / |e_0| over the first second, and the spec's integrator."""
    sets = ["task.duration=1.0"] + ([] if dt is None else [f"sim.dt={dt!r}"])
    res = run_spec(load_spec(spec, sets))
    rec, ctrl, task = res.recording, res.summary["controller"], res.summary["task"]
    settings = rec.metadata["settings"]
    lim = settings.get("tau_limit")
    if lim is not None:  # the oracle holds while no torque saturates
        assert np.all(np.abs(rec.tau) < np.asarray(lim)), "a limit binds in the first second: pick another window"
    assert settings["control_period"] in (None, settings["dt"])
    kp, kd = np.asarray(ctrl["kp"], float), np.asarray(ctrl["kd"], float)
    error = rec.q - np.asarray(task["q_goal"], float)
    symplectic = settings["integrator"] == "semi_implicit_euler"
    expected = held_command_response(kp, kd, error[0], rec.w[0], settings["dt"], len(rec) - 1, symplectic)
    assert np.abs(error[-1]).max() < 0.5 * np.abs(error[0]).max()  # it converges
    return float(np.abs(error - expected).max() / np.abs(error[0]).max()), settings["integrator"]


def test_the_specs_are_found():
    assert {p.stem for p in SPECS} >= {"thesis_2dof_mpc", "thesis_3dof_mpc", "ur5_mpc", "panda_mpc"}


@pytest.mark.parametrize("spec", SPECS, ids=lambda p: p.stem)
def test_joint_errors_follow_the_linear_closed_loop(spec):
    """Semi-implicit Euler evaluates the plant once per step, at the state the command was computed at, where
    ABA(RNEA(a_cmd)) = a_cmd: the loop is the oracle to round-off. RK4's later stages see the held torque at
    other states, where M(q) has moved: a first-order hold error, so halving dt halves the deviation."""
    dev, integrator = deviation(spec)
    if integrator == "semi_implicit_euler":
        assert dev < 1e-9
    else:
        assert dev < 2e-3
        finer, _ = deviation(spec, 5e-4)
        assert 0.4 < finer / dev < 0.6, (dev, finer)
