"""The MuJoCo plant's import path of before the split: every name re-exported from :mod:`mmpc.sim.mujoco`.

A plant on an independent engine: MuJoCo, generated from the same Pinocchio model the controller uses; see
:mod:`mmpc.sim.mujoco` and its modules.

Examples:
    The same controller on MuJoCo and on Pinocchio (RK4, dt = 1 ms): the same trajectory to round-off.

    >>> import numpy as np
    >>> from mmpc import load_robot
    >>> from mmpc.control import ComputedTorque, PDLaw
    >>> from mmpc.plan import JointSetpoint
    >>> from mmpc.sim import ArmPlant, SimSettings, simulate
    >>> from mmpc.sim.mujoco_plant import MujocoArmPlant
    >>> robot = load_robot("ur5", load_visuals=False)
    >>> runs = []
    >>> for plant in (ArmPlant(robot), MujocoArmPlant(robot)):
    ...     ctrl = ComputedTorque(robot, PDLaw.create(25.0, 10.0, 6), JointSetpoint(np.full(6, 0.5)))
    ...     runs.append(simulate(plant, ctrl, np.zeros(6), np.zeros(6), SimSettings(duration=0.5)).q)
    >>> bool(np.abs(runs[0] - runs[1]).max() < 1e-12)
    True
"""

from mmpc.sim.mujoco import (
    ContactSettings,
    InertiaChange,
    MujocoArmPlant,
    MujocoBasePlant,
    WheelContactLog,
    WheelContactMetrics,
    balance_inertias,
    import_mujoco,
    mujoco_model,
    obstacle_geom_name,
    obstacle_geom_size,
)

__all__ = [
    "ContactSettings",
    "InertiaChange",
    "MujocoArmPlant",
    "MujocoBasePlant",
    "WheelContactLog",
    "WheelContactMetrics",
    "balance_inertias",
    "import_mujoco",
    "mujoco_model",
    "obstacle_geom_name",
    "obstacle_geom_size",
]
