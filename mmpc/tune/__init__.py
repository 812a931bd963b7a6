"""Gain tuning: many closed loops in a batch, over local cores or on a Dask cluster.

* :mod:`mmpc.tune.sweep`: graphical tuning over ω0 (thesis sect. 2.6.3 / 3.4.3, Figs. 2.25–2.27);
* :mod:`mmpc.tune.pso`: COPSO over (kp, kd) with Deb's feasibility rules (sect. 4.5, eq. 4.7–4.11);
* :mod:`mmpc.tune.parallel`: the tuning problem and its evaluators (serial, joblib, Dask);
* :mod:`mmpc.app.tune_cli`: ``mmpc tune``.

The batched closed loop itself is :func:`mmpc.sim.batch.simulate_batch`.
"""

from mmpc.tune.parallel import (
    DaskEvaluator,
    JoblibEvaluator,
    PlantChange,
    SerialEvaluator,
    TuningProblem,
    make_evaluator,
)
from mmpc.tune.pso import (
    ArmConstraints,
    Evaluation,
    GainBounds,
    GainTuning,
    PSOResult,
    PSOSettings,
    copso,
    deb_better,
    tune_gains,
)
from mmpc.tune.sweep import SweepResult, feasible_intervals, feasible_mask, omega0_grid, sweep_omega0

__all__ = [
    "ArmConstraints",
    "DaskEvaluator",
    "Evaluation",
    "GainBounds",
    "GainTuning",
    "JoblibEvaluator",
    "PSOResult",
    "PSOSettings",
    "PlantChange",
    "SerialEvaluator",
    "SweepResult",
    "TuningProblem",
    "copso",
    "deb_better",
    "feasible_intervals",
    "feasible_mask",
    "make_evaluator",
    "omega0_grid",
    "sweep_omega0",
    "tune_gains",
]
