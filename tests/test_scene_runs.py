"""The scene through ``mmpc run`` (issue 20), on shortened versions of the shipped specs (the full runs' numbers
are in docs/scene.md, printed by bench/scene.py): the literal thesis task reports its ground penetration, the
safe one keeps clear, the obstacle course is driven around with 5 cm to spare."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from mmpc.app.cli import main

ROOT = Path(__file__).resolve().parents[1]
SPECS = ROOT / "controllers"


def _run(capsys: pytest.CaptureFixture[str], spec: str, *sets: str) -> tuple[dict, str]:
    capsys.readouterr()
    args = ["run", str(SPECS / spec), "--json"]
    for s in sets:
        args += ["--set", s]
    assert main(args) == 0
    out = capsys.readouterr()
    return json.loads(out.out), out.err


def test_literal_thesis_task_reports_its_ground_penetration(capsys: pytest.CaptureFixture[str]) -> None:
    d, err = _run(capsys, "thesis_mmr_6dof.toml", "task.duration=1.0", "task.travel_time=0.8")
    m = d["metrics"]
    assert m["min_clearance"] < -0.5 and m["min_clearance_at"]["kind"] == "ground"
    assert m["collisions"] >= 1 and m["collision_intervals"][0]["t_start"] == 0.0
    assert "mmpc: warning: mmr_6dof: collision:" in err
    assert d["scene"]["geometry"] == "visual" and d["scene"]["plan"] is None


def test_safe_thesis_task_keeps_clear_and_reaches_n(capsys: pytest.CaptureFixture[str]) -> None:
    d, err = _run(
        capsys,
        "thesis_mmr_6dof_safe.toml",
        "task.base_start=[27.0, 45.0]",
        "task.travel_time=8.0",
        "task.duration=16.0",
    )
    m = d["metrics"]
    assert m["min_clearance"] >= 0.0 and m["collisions"] == 0
    assert m["ee_final_error"] <= 0.005 and m["done"]
    assert "collision" not in err
    assert d["scene"]["plan"]["base_path"]["planner"] == "straight line (free)"


def test_obstacle_course_is_driven_around(capsys: pytest.CaptureFixture[str]) -> None:
    d, _ = _run(
        capsys, "mmr_obstacles.toml", "task.base_start=[20.0, 34.0]", "task.travel_time=18.0", "task.duration=26.0"
    )
    m = d["metrics"]
    plan = d["scene"]["plan"]
    assert plan["base_path"]["planner"].startswith("OMPL")  # the crate at (22, 38) blocks the line
    assert plan["base_path"]["length"] > 17.8  # longer than the straight line
    assert plan["seconds"] <= 10.0  # a loose bound on a shared machine (2 s is measured in docs/scene.md)
    assert m["min_clearance"] >= 0.05 and m["collisions"] == 0
    assert m["min_clearance_by_kind"]["obstacle"] >= 0.2  # planned at 0.3 m; C tracks it to a few cm
    assert m["ee_final_error"] <= 0.005 and m["done"]
