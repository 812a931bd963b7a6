"""Closed-loop simulation: integrators, plants, the closed loop, recordings, the batched loop."""

from mmpc.sim.batch import simulate_batch
from mmpc.sim.batch_metrics import BatchMetrics, BatchTrajectory
from mmpc.sim.capabilities import FusedController, FusedPlant
from mmpc.sim.closed_loop import NativeSteppingPlant, general_loop_route, simulate
from mmpc.sim.engines import PLANT_ENGINES, EngineOptions, PlantEngine, plant_engine, register_plant_engine
from mmpc.sim.fused_loop import LoopKind, loop_kind
from mmpc.sim.integrators import INTEGRATORS, Integrator, integrator
from mmpc.sim.mujoco import (
    ContactSettings,
    InertiaChange,
    MujocoArmPlant,
    MujocoBasePlant,
    WheelContactLog,
    WheelContactMetrics,
    balance_inertias,
    mujoco_model,
)
from mmpc.sim.plant import ArmDynamics, ArmPlant, Plant
from mmpc.sim.recording import Recording, load
from mmpc.sim.settings import SimSettings

__all__ = [
    "INTEGRATORS",
    "PLANT_ENGINES",
    "ArmDynamics",
    "ArmPlant",
    "BatchMetrics",
    "BatchTrajectory",
    "ContactSettings",
    "EngineOptions",
    "FusedController",
    "FusedPlant",
    "InertiaChange",
    "Integrator",
    "LoopKind",
    "MujocoArmPlant",
    "MujocoBasePlant",
    "NativeSteppingPlant",
    "Plant",
    "PlantEngine",
    "Recording",
    "SimSettings",
    "WheelContactLog",
    "WheelContactMetrics",
    "balance_inertias",
    "general_loop_route",
    "integrator",
    "load",
    "loop_kind",
    "mujoco_model",
    "plant_engine",
    "register_plant_engine",
    "simulate",
    "simulate_batch",
]
