"""The scene through ``mmpc run`` (issue 20), on shortened versions of the shipped specs (the full runs' numbers
are in docs/scene.md, printed by bench/scene.py): the literal thesis task reports its ground penetration, the
safe one keeps clear, the obstacle course is driven around with 5 cm to spare."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from mmpc.app.cli import main

ROOT = Path(__file__).resolve().parents[1]
SPECS = ROOT / "controllers"
#: The safe thesis task from near M (8 s of driving, then the arm's trajectory: 8.5 s under the support margin),
#: at 2 ms steps: seconds, not a minute.
SHORT = ("task.base_start=[27.0, 45.0]", "task.travel_time=8.0", "task.duration=20.0", "sim.dt=0.002")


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
    d, err = _run(capsys, "thesis_mmr_6dof_safe.toml", *SHORT)
    m = d["metrics"]
    assert m["min_clearance"] >= 0.0 and m["collisions"] == 0
    assert m["ee_final_error"] <= 0.005 and m["done"]
    assert "collision" not in err
    assert d["scene"]["plan"]["base_path"]["planner"] == "straight line (free)"


def test_obstacle_course_is_driven_around(capsys: pytest.CaptureFixture[str]) -> None:
    d, _ = _run(
        capsys,
        "mmr_obstacles.toml",
        "task.base_start=[20.0, 34.0]",
        "task.travel_time=18.0",
        "task.duration=26.0",
        "sim.dt=0.002",
    )
    m = d["metrics"]
    plan = d["scene"]["plan"]
    assert plan["base_path"]["planner"].startswith("OMPL")  # the crate at (22, 38) blocks the line
    assert plan["base_path"]["length"] > 17.8  # longer than the straight line
    assert "seconds" not in json.dumps(plan)  # wall-clock times stay out of the JSON (bench/scene.py prints them)
    assert m["min_clearance"] >= 0.05 and m["collisions"] == 0
    assert m["min_clearance_by_kind"]["obstacle"] >= 0.2  # planned at 0.3 m; C tracks it to a few cm
    assert m["ee_final_error"] <= 0.005 and m["done"]


def test_standoff_moves_off_an_obstacle(capsys: pytest.CaptureFixture[str]) -> None:
    # a pillar on the thesis's standoff point M = (29.49, 49.14): the nearest free pose within reach is used
    pillar = 'scene.obstacles=[{shape = "cylinder", size = [0.3, 2.0], xyz = [29.49, 49.14, 1.0]}]'
    d, _ = _run(capsys, "thesis_mmr_6dof_safe.toml", pillar, *SHORT)
    plan = d["scene"]["plan"]
    assert plan["standoff_moved"] and plan["base_path"]["planner"].startswith("OMPL")
    m = np.array(plan["standoff"][:2])
    assert np.linalg.norm(m - [29.49, 49.14]) > 0.3 + 0.3  # off the pillar (its radius + the base's half-length)
    assert d["metrics"]["min_clearance_by_kind"]["obstacle"] >= 0.05 and d["metrics"]["ee_final_error"] <= 0.005


def test_whole_body_mode_is_checked(capsys: pytest.CaptureFixture[str], safe_line: Path) -> None:
    # the arm reaches while the base drives; the run's clearance checks it (on the unshaped task: support_margin
    # refuses whole_body mode, whose reach during the drive it does not shape)
    d, _ = _run(capsys, str(safe_line), "task.mode='whole_body'", *SHORT)
    assert d["scene"]["plan"]["arm"]["motion"].startswith("whole body")
    assert d["metrics"]["min_clearance"] >= 0.0 and d["metrics"]["ee_final_error"] <= 0.005


def test_clearance_travels_with_the_recording_and_the_html(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    from mmpc.robot import load_robot
    from mmpc.sim import load
    from mmpc.viz.render import scene_overlays

    rec_path, html = tmp_path / "run.npz", tmp_path / "run.html"
    sets = ("task.duration=1.0", "task.travel_time=0.8")
    args = ["run", str(SPECS / "thesis_mmr_6dof.toml"), "--record", str(rec_path), "--html", str(html)]
    for s in sets:
        args += ["--set", s]
    assert main(args) == 0
    rec = load(rec_path)
    cl = rec.metadata["clearance"]
    assert cl["rate"] == 25.0 and len(cl["t"]) == len(cl["distance"]) == len(cl["by_kind"]["ground"])
    assert min(cl["by_kind"]["ground"]) < -0.5
    markers, _ = scene_overlays(rec, load_robot(ROOT / "urdf" / "mmr_6dof.urdf", "planar"))
    assert any(name.startswith("contact ") and "-ground t=0-" in name for name in markers), list(markers)
    assert html.stat().st_size > 10_000


def test_transport_posture_is_chosen_when_q0_arm_is_omitted(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, safe_line: Path
) -> None:
    # on the unshaped task (with support_margin the chosen posture, the arm held out sideways, limits the base's
    # acceleration to 0.04 m/s²: 22 s of driving from here)
    text = safe_line.read_text()
    spec = tmp_path / "auto.toml"
    spec.write_text("\n".join(line for line in text.splitlines() if not line.startswith("q0_arm")))
    capsys.readouterr()
    args = ["run", str(spec), "--json"]
    for s in SHORT:
        args += ["--set", s]
    assert main(args) == 0
    d = json.loads(capsys.readouterr().out)
    start = d["scene"]["plan"]["start_posture"]
    assert start["chosen"] and len(start["q0_arm"]) == 6
    m = d["metrics"]
    assert m["min_clearance"] >= 0.0 and m["ee_final_error"] <= 0.005
    assert d["metrics"]["min_clearance_by_kind"]["ground"] >= 0.1 - 0.01  # the margin, to the arm's sag
