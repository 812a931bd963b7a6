"""Every script in examples/ runs (as a user runs it: a subprocess from the repository) and prints its result."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = sorted((ROOT / "examples").glob("[0-9][0-9]_*.py"))

#: A line each example prints when it did what it says (checked on its output, beside its own asserts).
EXPECTED = {
    "01_load_robot_dynamics.py": "|RNEA - (M a + C v + G)| = ",
    "02_computed_torque_ur5.py": "steps: 3000, final error",
    "03_own_controller.py": "loop: general",
    "04_thesis_2dof_table.py": "   9.0  0.1571  0.0e+00   81.00  12.728",
    "05_base_ruckig.py": "ruckig reference: ",
    "06_two_phase_mobile_manipulator.py": "phase arm: ",
    "07_copso.py": "feasible: True",
    "08_robustness.py": "steady error grows with the payload",
    "09_html_export.py": "41 frames)",
    "10_scene.py": "min clearance to the obstacle along the path: ",
    "11_near_limit.py": "fl-cmpc settles in ",
    "12_adaptive_identify.py": "least squares: payload estimate",
}


def test_every_example_has_its_check():
    assert [p.name for p in EXAMPLES] == sorted(EXPECTED)


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_example_runs(name, tmp_path):
    script = ROOT / "examples" / name
    assert len(script.read_text().splitlines()) <= 60, "an example stays short"
    args = [sys.executable, str(script)] + ([str(tmp_path / "out.html")] if name.startswith("09") else [])
    env = os.environ | {"PYTHONPATH": str(ROOT)}
    proc = subprocess.run(args, capture_output=True, text=True, env=env, cwd=tmp_path, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert EXPECTED[name] in proc.stdout, proc.stdout
