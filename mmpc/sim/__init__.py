"""Closed-loop simulation: integrators, plants, the closed loop, recordings."""

from mmpc.sim.batch import BatchMetrics, simulate_batch
from mmpc.sim.closed_loop import SimSettings, simulate
from mmpc.sim.plant import ArmPlant, Plant
from mmpc.sim.recording import Recording, load

__all__ = ["ArmPlant", "BatchMetrics", "Plant", "Recording", "SimSettings", "load", "simulate", "simulate_batch"]
