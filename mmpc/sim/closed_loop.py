"""The closed loop: a controller at its own period (zero-order hold) driving a plant, recorded.

Options a robustness study needs are part of the simulator: torque saturation, encoder noise (seeded),
an actuation delay of whole control periods, and a controller whose model differs from the plant's (give
the controller its own :class:`~mmpc.robot.Robot`). A state that becomes NaN/inf or exceeds
``max_speed`` stops the run with :class:`~mmpc.errors.DivergenceError`, which carries the recording up to
that point.

The common case, an :class:`~mmpc.sim.plant.ArmPlant` driven by a
:class:`~mmpc.control.computed_torque.ComputedTorque` PD law on a set point, runs in a fused loop
(:mod:`mmpc.sim.fused_loop`): in C++ when the native kernel is built (:mod:`mmpc.native`, :mod:`mmpc.sim.native_loop`),
equal to the general loop bit for bit, with encoder noise and delay too; otherwise in Python without noise or
delay, the same arithmetic up to round-off (docs/performance.md).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from mmpc.control.protocol import Controller
from mmpc.errors import DivergenceError, ParameterError
from mmpc.sim.fused_loop import _diverged, _FusedArm
from mmpc.sim.integrators import INTEGRATORS, rk4_step_rate, semi_implicit_euler_step_rate
from mmpc.sim.plant import Plant
from mmpc.sim.recording import Recording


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
        integrator: ``"rk4"`` or ``"semi_implicit_euler"``.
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
        if self.integrator not in INTEGRATORS:
            raise ParameterError(f"sim.integrator = {self.integrator!r} is not one of {', '.join(INTEGRATORS)}")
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
        return round(self.duration / self.dt)

    @property
    def control_every(self) -> int:
        return 1 if self.control_period is None else round(self.control_period / self.dt)


def _check_state(name: str, x: np.ndarray, size: int) -> np.ndarray:
    x = np.array(x, dtype=float)
    if x.shape != (size,):
        raise ParameterError(f"{name} has {x.size} values, expected {size}")
    if not np.all(np.isfinite(x)):
        raise ParameterError(f"{name} = {x.tolist()} contains NaN or inf")
    return x


class _Buffers:
    """Preallocated recording arrays, filled row by row.

    The float arrays are views of one allocation: one allocation and, above 4 MiB, transparent huge pages
    (numpy asks for them) instead of ten allocations first touched 4 KiB at a time (allocating and touching
    ten 480 kB arrays took 1.7 ms here, one 4.8 MB array 0.3 ms).
    """

    def __init__(self, n: int, nq: int, nw: int, nu: int, controller: Controller) -> None:
        self.ny = np.size(getattr(controller, "y", np.zeros(0)))
        self.nyr = np.size(getattr(controller, "y_ref", np.zeros(0)))
        self.nvr = np.size(getattr(controller, "v_ref", np.zeros(0)))
        self.na = np.size(getattr(controller, "a_cmd", np.zeros(0)))
        widths = {"t": 1, "q": nq, "w": nw, "a": nw, "tau": nu, "y": self.ny, "y_ref": self.nyr}
        widths |= {"v_ref": self.nvr, "a_cmd": self.na}
        arena = np.empty(n * sum(widths.values()))
        start = 0
        for name, width in widths.items():
            view = arena[start : start + n * width]
            setattr(self, name, view if name == "t" else view.reshape(n, width))
            start += n * width
        self.v_ref[:] = 0.0  # the fused loop leaves it untouched (a set point)
        self.phase = np.zeros(n, dtype=np.int16)

    def controller_row(self, k: int, controller: Controller) -> None:
        if self.ny:
            self.y[k] = controller.y
        if self.nyr:
            self.y_ref[k] = controller.y_ref
        if self.nvr:
            self.v_ref[k] = controller.v_ref
        if self.na:
            self.a_cmd[k] = controller.a_cmd
        self.phase[k] = getattr(controller, "phase", 0)

    def recording(self, n: int, phase_names: tuple[str, ...], metadata: dict) -> Recording:
        def rows(x: np.ndarray) -> np.ndarray:  # a full buffer is handed over, not copied (~2 us per page)
            return x if n == x.shape[0] else x[:n].copy()

        return Recording(
            t=rows(self.t),
            q=rows(self.q),
            w=rows(self.w),
            a=rows(self.a),
            tau=rows(self.tau),
            y=rows(self.y),
            y_ref=rows(self.y_ref),
            v_ref=rows(self.v_ref),
            a_cmd=rows(self.a_cmd),
            phase=rows(self.phase),
            phase_names=phase_names,
            metadata=metadata,
        )


def simulate(
    plant: Plant,
    controller: Controller,
    q0: np.ndarray,
    w0: np.ndarray,
    settings: SimSettings,
    *,
    metadata: dict | None = None,
    progress: bool = False,
) -> Recording:
    """Run the closed loop from (q0, w0) for ``settings.duration`` and return the recording.

    The controller is called at t = 0, T, 2T, ... (T = control period) with the measured state and its
    torque is held (zero-order hold) until the next call. Samples are recorded at the start of every
    ``record_every``-th step and at the end.

    Raises:
        ParameterError: bad initial state.
        DivergenceError: the state became NaN/inf or |w| > max_speed; ``.recording`` has the samples so far.
    """
    robot = plant.robot
    q = _check_state("initial q", q0, robot.nq)
    w = _check_state("initial w", w0, plant.nw)
    n_steps = settings.n_steps
    every = settings.control_every
    rec_every = settings.record_every
    n_rec = -(-n_steps // rec_every) + 1
    buf = _Buffers(n_rec, robot.nq, plant.nw, plant.nu, controller)
    phase_names = tuple(getattr(controller, "phase_names", ("run",)))
    meta = dict(metadata or {})
    meta.setdefault("settings", {k: getattr(settings, k) for k in settings.__dataclass_fields__})

    lim = None if settings.tau_limit is None else np.broadcast_to(np.asarray(settings.tau_limit, float), (plant.nu,))
    neg_lim = None if lim is None else -lim
    rng = np.random.default_rng(settings.noise_seed) if settings.noise_std > 0 else None
    queue: deque[np.ndarray] = deque()
    tau = np.zeros(plant.nu)
    holder = [tau]
    rates = plant.rates

    def f(q_: np.ndarray, w_: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return rates(q_, w_, holder[0])

    rk4 = settings.integrator == "rk4"
    # a plant that integrates itself in the native kernel (a base: mmpc.base.DiffDriveModel.native_step)
    native_step = plant.native_step if getattr(plant, "has_native_step", False) else None  # type: ignore[attr-defined]
    integrate = robot.integrate
    tangent = plant.tangent
    dt = settings.dt
    max_speed = settings.max_speed
    # |w|_max <= |w|_2: a cheap sufficient test, margin for the rounding of the dot product
    safe_w2 = max_speed * max_speed * (1.0 - 1e-12)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=n_steps, unit="step", unit_scale=True, desc="simulate", leave=False)

    def measure(q_: np.ndarray) -> np.ndarray:
        # noise in the tangent space, so that unit-complex angles (continuous joints) stay normalised
        return q_ if rng is None else integrate(q_, rng.normal(0.0, settings.noise_std, robot.nv))

    def command(t_: float, q_: np.ndarray, w_: np.ndarray) -> np.ndarray:
        cmd = np.asarray(controller(t_, measure(q_), w_), dtype=float)
        if lim is not None:
            cmd = np.minimum(np.maximum(cmd, neg_lim), lim)
        if settings.delay_steps:
            queue.append(cmd)
            return queue.popleft() if len(queue) > settings.delay_steps else np.zeros(plant.nu)
        return cmd

    controller.reset(0.0, measure(q), w)
    fused = _FusedArm.create(plant, controller, settings)
    try:
        if fused is not None:
            k = fused.run(q, w, buf, bar, lambda n: buf.recording(n, phase_names, meta), rng, queue)
            q, w, tau_end = fused.q, fused.w, fused.tau
            if n_steps % every == 0:
                tau_end = command(n_steps * dt, q, w)
            return _final_sample(buf, k, n_steps * dt, q, w, tau_end, rates, controller, phase_names, meta)
        k = 0
        for i in range(n_steps):
            t = i * dt
            if i % every == 0:
                holder[0] = command(t, q, w)
            if native_step is not None:
                q_next, w_next, dw = native_step(q, w, holder[0], dt, rk4)
            elif rk4:
                q_next, w_next, dw = rk4_step_rate(q, w, dt, f, integrate)
            else:
                q_next, w_next, dw = semi_implicit_euler_step_rate(q, w, dt, f, integrate, tangent)
            if i % rec_every == 0:
                buf.t[k] = t
                buf.q[k] = q
                buf.w[k] = w
                buf.a[k] = dw
                buf.tau[k] = holder[0]
                buf.controller_row(k, controller)
                k += 1
            if not (w_next.dot(w_next) <= safe_w2 and q_next.dot(q_next) < math.inf) and (
                not np.abs(w_next).max() <= max_speed or not np.isfinite(q_next).all()
            ):
                raise DivergenceError(_diverged(t + dt, w_next, max_speed, k), buf.recording(k, phase_names, meta))
            q, w = q_next, w_next
            if bar is not None and i % 1000 == 999:
                bar.update(1000)
        tau_end = command(n_steps * dt, q, w) if n_steps % every == 0 else holder[0]
        return _final_sample(buf, k, n_steps * dt, q, w, tau_end, rates, controller, phase_names, meta)
    finally:
        if bar is not None:
            bar.close()


def _final_sample(
    buf: _Buffers,
    k: int,
    t_end: float,
    q: np.ndarray,
    w: np.ndarray,
    tau_end: np.ndarray,
    rates: Callable[[np.ndarray, np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]],
    controller: Controller,
    phase_names: tuple[str, ...],
    meta: dict,
) -> Recording:
    """The state at t_end with the torque commanded there, then the recording."""
    buf.t[k] = t_end
    buf.q[k] = q
    buf.w[k] = w
    buf.a[k] = rates(q, w, tau_end)[1]
    buf.tau[k] = tau_end
    buf.controller_row(k, controller)
    return buf.recording(k + 1, phase_names, meta)
