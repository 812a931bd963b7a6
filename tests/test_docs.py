"""Every Python example in the README runs (so the docs cannot go stale)."""

from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
BLOCKS = re.findall(r"```python\n(.*?)```", (ROOT / "README.md").read_text(), flags=re.S)


def test_readme_has_examples():
    assert len(BLOCKS) >= 2


def _dynamics_example(ns: dict) -> None:
    """tau = RNEA(q, v, 0) is what the comment says: C(q, v) v + G (the 2-link closed form is tests/test_robot.py)."""
    q, v, robot = ns["q"], ns["v"], ns["robot"]
    np.testing.assert_allclose(ns["tau"], robot.coriolis_matrix(q, v) @ v + robot.gravity(q), atol=1e-12)


def _control_example(ns: dict) -> None:
    """Critically damped error dynamics: e(t) = e0 (1 + ω0 t) exp(−ω0 t) = 1.5e-5 rad after 3 s at ω0 = 5."""
    e0, w0, t = np.pi, 5.0, float(ns["rec"].t[-1])
    expected = e0 * (1.0 + w0 * t) * np.exp(-w0 * t)
    error = np.abs(ns["rec"].q[-1] - np.array([-np.pi / 2, np.pi / 2]))
    np.testing.assert_allclose(error, expected, rtol=0.05)


#: What each README example claims, checked on its own variables (in the README's order).
CHECKS = (_dynamics_example, _control_example)


def test_every_example_has_its_check():
    assert len(CHECKS) == len(BLOCKS)


@pytest.mark.parametrize("index", range(len(BLOCKS)))
def test_readme_example_runs(index, capsys):
    cwd = os.getcwd()
    os.chdir(ROOT)
    ns: dict = {"__name__": "__readme__"}
    try:
        exec(compile(BLOCKS[index], f"README.md[{index}]", "exec"), ns)
    finally:
        os.chdir(cwd)
    assert capsys.readouterr().out.strip()
    CHECKS[index](ns)
