"""The settings of a closed-loop run (:func:`mmpc.sim.simulate`, :func:`mmpc.sim.simulate_batch`)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mmpc.errors import ParameterError
from mmpc.sim.integrators import integrator

__all__ = ["MAX_STEPS", "SimSettings"]


def _positive(name: str, value: float) -> None:
    if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
        raise ParameterError(f"sim.{name} = {value!r} must be a finite number > 0")


#: Most integration steps one run may take (the recording is preallocated).
MAX_STEPS = 1e9


@dataclass(frozen=True)
class SimSettings:
    """Simulation settings.

    Attributes:
        dt: integration step [s].
        duration: simulated time [s]; the run takes round(duration / dt) steps, so it ends within dt/2 of it
            (the recording's last time says where).
        integrator: a name of :data:`mmpc.sim.INTEGRATORS` (``"rk4"``, ``"semi_implicit_euler"``).
        control_period: controller period [s], a multiple of ``dt`` (default: ``dt``).
        tau_limit: symmetric actuation limit [N m], scalar or per actuator; ``None``: no saturation.
        delay_steps: actuation delay in control periods (0: none; 1: the torque computed at step k is
            applied during step k+1).
        noise_std: standard deviation of the encoder noise added to q before the controller sees it [rad].
        noise_seed: seed of that noise.
        max_speed: divergence bound on |w| [rad/s or m/s].
        record_every: keep one sample in ``record_every`` integration steps.
    """

    dt: float = 1e-3
    duration: float = 5.0
    integrator: str = "rk4"
    control_period: float | None = None
    tau_limit: float | tuple[float, ...] | None = None
    delay_steps: int = 0
    noise_std: float = 0.0
    noise_seed: int = 0
    max_speed: float = 1.0e4
    record_every: int = 1

    def __post_init__(self) -> None:
        _positive("dt", self.dt)
        _positive("duration", self.duration)
        integrator(self.integrator)  # ParameterError: not a name of mmpc.sim.integrators.INTEGRATORS
        if self.control_period is not None:
            _positive("control_period", self.control_period)
            ratio = self.control_period / self.dt
            if abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio) or round(ratio) < 1:
                raise ParameterError(
                    f"sim.control_period = {self.control_period} is not a multiple of sim.dt = {self.dt}"
                )
        if self.tau_limit is not None:
            lim = np.atleast_1d(np.asarray(self.tau_limit, dtype=float))
            if not np.all(np.isfinite(lim)) or np.any(lim <= 0):
                raise ParameterError(f"sim.tau_limit = {self.tau_limit!r} must be > 0")
        if not isinstance(self.delay_steps, int) or self.delay_steps < 0:
            raise ParameterError(f"sim.delay_steps = {self.delay_steps!r} must be an integer >= 0")
        if not (math.isfinite(self.noise_std) and self.noise_std >= 0):
            raise ParameterError(f"sim.noise_std = {self.noise_std!r} must be >= 0")
        _positive("max_speed", self.max_speed)
        if not isinstance(self.noise_seed, int) or self.noise_seed < 0:
            raise ParameterError(f"sim.noise_seed = {self.noise_seed!r} must be an integer >= 0")
        if self.duration / self.dt > MAX_STEPS:
            raise ParameterError(
                f"sim.duration / sim.dt = {self.duration / self.dt:.3g} steps exceeds {MAX_STEPS:.0e} steps"
            )
        if not isinstance(self.record_every, int) or self.record_every < 1:
            raise ParameterError(f"sim.record_every = {self.record_every!r} must be an integer >= 1")

    @property
    def n_steps(self) -> int:
        """Integration steps of the run."""
        return round(self.duration / self.dt)

    @property
    def control_every(self) -> int:
        """Integration steps per control period."""
        return 1 if self.control_period is None else round(self.control_period / self.dt)
