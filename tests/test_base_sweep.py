"""Graphical tuning of the base (section 3.4.3): the sweep's torque and settling curves and the feasible band."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mmpc.app.base_sweep import sweep_base
from mmpc.app.cli import main
from mmpc.app.spec import load_spec
from mmpc.control.gains import settling_time_estimate

ROOT = Path(__file__).resolve().parents[1]
SPEC = ROOT / "controllers/thesis_ddmr_mpc.toml"


def test_base_sweep_band_and_thesis_lower_bound():
    res = sweep_base(
        load_spec(SPEC),
        np.array([3.0, 4.5, 5.0, 9.0]),
        0.999 / np.sqrt(2),
        tau_limit=150.0,
        settling_limit=1.0,
        duration=3.0,
    )
    assert not res.diverged.any()
    # faster law: larger peak torque, shorter settling
    assert np.all(np.diff(res.tau_max.max(axis=1)) > 0)
    assert np.all(np.diff(res.settling_time.max(axis=1)) < 0)
    assert res.feasible.tolist() == [False, True, True, True]
    # the thesis's lower bound 4.8 rad/s is eq. 3.48's estimate (4.73/omega0 <= 1 s), not a measured settling
    assert res.thesis_feasible.tolist() == [False, False, True, True]
    assert settling_time_estimate(4.8, 0.999 / np.sqrt(2)) < 1.0 < settling_time_estimate(4.7, 0.999 / np.sqrt(2))


def test_tune_cli_on_a_base_spec(capsys):
    assert (
        main(
            [
                "tune",
                str(SPEC),
                "--method",
                "sweep",
                "--omega0",
                "4:5:1",
                "--settling-max",
                "1.0",
                "--set",
                "task.duration=2.0",
            ]
        )
        == 0
    )
    assert "feasible" in capsys.readouterr().out
    # COPSO of the base runs too (tests/test_base_tune.py); a Dask scheduler is refused with one line
    assert main(["tune", str(SPEC), "--method", "pso", "--scheduler", "tcp://127.0.0.1:1"]) == 2
