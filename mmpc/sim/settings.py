"""The settings of a closed-loop run (:func:`mmpc.sim.simulate`, :func:`mmpc.sim.simulate_batch`)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mmpc.errors import ParameterError
from mmpc.sim.integrators import integrator

__all__ = ["MAX_STEPS", "MIN_STEPS", "SimSettings"]


def _positive(name: str, value: float) -> None:
    if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
        raise ParameterError(f"sim.{name} = {value!r} must be a finite number > 0")


#: Most integration steps one run may take (the recording is preallocated).
MAX_STEPS = 1e9
#: Fewest integration steps one run may take: fewer is a setting mistake (a step as long as the task), whose
#: metrics would describe the integrator, not the closed loop.
MIN_STEPS = 10


@dataclass(frozen=True)
class SimSettings:
    """Simulation settings.

    Attributes:
        dt: integration step [s].
        duration: simulated time [s]; the run takes round(duration / dt) steps, so it ends within dt/2 of it
            (the recording's last time says where).

    Timing is checked as a whole: dt <= control_period <= duration, at least :data:`MIN_STEPS` (10) steps,
    and an actuation delay (delay_steps x control_period) shorter than the duration; else ParameterError
    (a SpecError naming the spec file from a spec) saying which settings and why.
        integrator: a name of :data:`mmpc.sim.INTEGRATORS` (``"rk4"``, ``"semi_implicit_euler"``).
        control_period: controller period [s], a multiple of ``dt`` (default: ``dt``).
        tau_limit: symmetric actuation limit [N m], scalar or per actuator; ``None``: no saturation.
        delay_steps: actuation delay in control periods (0: none; 1: the torque computed at step k is
            applied during step k+1).
        noise_std: standard deviation of the encoder noise added to q before the controller sees it [rad].
        noise_seed: seed of that noise.
        max_speed: divergence bound on |w| [rad/s or m/s].
        record_every: keep one sample in ``record_every`` integration steps.
        compute_delay: the controller's computing time: ``"measured"`` (each call's CPU time on its thread,
            ``time.thread_time``: its computing time on a core of its own), ``"measured_wall"`` (each call's wall
            time, ``perf_counter``, which also counts preemption by other processes) or a fixed latency [s] >= 0;
            ``None``: none (the torque acts at the instant it is computed). The command computed at t_k is
            applied from the first integration step at or after t_k + delay (the delay rounded up to dt; the
            previous command is held until then). A measured delay is computing time: the controller is not
            called again before its last command is out (an overrun skips control periods); a fixed latency is
            a transport delay (commands in flight overlap, as ``delay_steps``). It runs in the general loop
            (:func:`mmpc.sim.loop_kind` says ``"general"``), and the recording's ``metadata["compute_delay"]``
            keeps each command's ``command_time``, ``apply_time`` and measured ``compute_time`` [s].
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
    compute_delay: float | str | None = None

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
        if self.compute_delay is not None:
            cd = self.compute_delay
            if isinstance(cd, str):
                if cd not in ("measured", "measured_wall"):
                    raise ParameterError(
                        f"sim.compute_delay = {cd!r} must be 'measured', 'measured_wall' or a latency in seconds"
                    )
            elif isinstance(cd, bool) or not isinstance(cd, int | float) or not math.isfinite(cd) or cd < 0:
                raise ParameterError(
                    f"sim.compute_delay = {cd!r} must be 'measured', 'measured_wall' or a latency in seconds >= 0"
                )
            elif cd >= self.duration:
                raise ParameterError(
                    f"sim.compute_delay = {cd:g} s is not shorter than the duration ({self.duration:g} s)"
                )
            if self.delay_steps:
                raise ParameterError("sim.compute_delay and sim.delay_steps are two models of one delay: give one")
        self._check_timing()

    def _check_timing(self) -> None:
        """dt <= control period <= duration, at least MIN_STEPS steps, a delay shorter than the run."""
        d = f"the duration ({self.duration:g} s)"
        if self.dt > self.duration:
            raise ParameterError(f"sim.dt = {self.dt:g} s is longer than {d}: the run would take no step")
        if self.n_steps < MIN_STEPS:
            raise ParameterError(
                f"sim.dt = {self.dt:g} s gives {self.n_steps} step(s) in {d}; a run needs at least {MIN_STEPS} "
                "(lower sim.dt or lengthen the duration)"
            )
        period = self.dt * self.control_every
        if self.control_period is not None and self.control_period > self.duration:
            raise ParameterError(
                f"sim.control_period = {self.control_period:g} s is longer than {d}: the controller would act "
                "once, at t = 0"
            )
        if self.delay_steps and self.delay_steps * period >= self.duration:
            raise ParameterError(
                f"sim.delay_steps = {self.delay_steps} control period(s) of {period:g} s "
                f"({self.delay_steps * period:g} s) is not shorter than {d}: no torque would reach the plant"
            )

    @property
    def n_steps(self) -> int:
        """Integration steps of the run."""
        return round(self.duration / self.dt)

    @property
    def control_every(self) -> int:
        """Integration steps per control period."""
        return 1 if self.control_period is None else round(self.control_period / self.dt)
