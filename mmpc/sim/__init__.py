"""Closed-loop simulation: integrators, plants, the closed loop, recordings, the batched loop."""

from mmpc.sim.batch import simulate_batch
from mmpc.sim.batch_metrics import BatchMetrics, BatchTrajectory
from mmpc.sim.capabilities import FusedController, FusedPlant
from mmpc.sim.closed_loop import NativeSteppingPlant, simulate
from mmpc.sim.fused_loop import LoopKind, loop_kind
from mmpc.sim.integrators import INTEGRATORS, Integrator, integrator
from mmpc.sim.plant import ArmDynamics, ArmPlant, Plant
from mmpc.sim.recording import Recording, load
from mmpc.sim.settings import SimSettings

__all__ = [
    "INTEGRATORS",
    "ArmDynamics",
    "ArmPlant",
    "BatchMetrics",
    "BatchTrajectory",
    "FusedController",
    "FusedPlant",
    "Integrator",
    "LoopKind",
    "NativeSteppingPlant",
    "Plant",
    "Recording",
    "SimSettings",
    "integrator",
    "load",
    "loop_kind",
    "simulate",
    "simulate_batch",
]
