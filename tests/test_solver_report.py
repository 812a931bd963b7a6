"""The constrained MPCs' QP counters reach the run's summary (``solver``) and a QP not solved is a warning line."""

from __future__ import annotations

import dataclasses
from pathlib import Path

from mmpc.app.experiment import run_spec
from mmpc.app.notices import run_warnings
from mmpc.app.spec import load_spec

SPECS = Path(__file__).resolve().parents[1] / "controllers"


def _counters_add_up(solver: dict) -> None:
    # every step is settled by exactly one stage: unconstrained, torque-only QP or full QP
    assert solver["steps"] > 0
    assert solver["unconstrained"] + solver["torque_qp"] + solver["full_qp"] == solver["steps"]


def test_arm_cmpc_reports_its_qps_and_a_fallback_warns():
    result = run_spec(load_spec(SPECS / "thesis_2dof_cmpc.toml", ["task.duration=0.6"]))
    solver = result.summary["solver"]
    _counters_add_up(solver)
    assert solver["torque_qp"] > 0  # the 100 N m limit binds at the start of this move
    assert solver["tau_excess"] <= 0  # the unclipped torque within its limits: by construction
    assert not any("QPs not solved" in w for w in run_warnings(result))
    failed = dataclasses.replace(result, head={**result.head, "solver": {**solver, "fallbacks": 3}})
    lines = [w for w in run_warnings(failed) if "QPs not solved" in w]
    assert lines == [
        f"fl-cmpc: 3 of {solver['steps']} steps' QPs not solved (the previous stage's plan applied, the torque "
        "limits held by the safety clip; summary key 'solver')"
    ]


def test_base_cmpc_reports_its_qps():
    result = run_spec(load_spec(SPECS / "ddmr_cmpc.toml", ["task.duration=2.0"]))
    _counters_add_up(result.summary["solver"])


def test_a_law_without_qps_reports_none():
    result = run_spec(load_spec(SPECS / "thesis_2dof_mpc.toml", ["task.duration=0.2"]))
    assert "solver" not in result.summary
