"""The closed loop: a controller at its own period (zero-order hold) driving a plant, recorded.

Options a robustness study needs are part of the simulator: torque saturation, encoder noise (seeded),
an actuation delay of whole control periods, and a controller whose model differs from the plant's (give
the controller its own :class:`~mmpc.robot.Robot`). A state that becomes NaN/inf or exceeds
``max_speed`` stops the run with :class:`~mmpc.errors.DivergenceError`, which carries the recording up to
that point.

The controller boundary is guarded (:class:`_Guard`): the first output is checked for its shape (nu,), a real
numeric dtype and finiteness, every later one for its shape and finiteness (a dot product per control period);
a bad output, or an exception raised inside the controller (other than an :class:`~mmpc.errors.MmpcError`),
stops the run with one :class:`~mmpc.errors.ControllerError` line naming the controller's class, t and the
problem (the exception is chained as ``__cause__``). The fused loops run built-in controllers and skip it.

The common case, a plant offering :class:`~mmpc.sim.capabilities.FusedPlant` dynamics (an
:class:`~mmpc.sim.plant.ArmPlant`) driven by a controller offering
:class:`~mmpc.sim.capabilities.FusedController` terms (a :class:`~mmpc.control.computed_torque.ComputedTorque`
PD law on a set point, or a subclass that keeps the capability), runs in a fused loop
(:mod:`mmpc.sim.fused_loop`): in C++ when the native kernel is built (:mod:`mmpc.native`,
:mod:`mmpc.sim.native_loop`), equal to the general loop bit for bit, with encoder noise and delay too; otherwise
in Python without noise or delay, the same arithmetic up to round-off (docs/performance.md).
:func:`mmpc.sim.loop_kind` says which loop a run takes. In the general loop, a plant that offers its dynamics to the
kernel (an ArmPlant, a DiffDriveModel) has its step, the recording row and the divergence test run there in one
call per step (:mod:`mmpc.sim.native_general`), bit for bit the Python loop's numbers.
"""

from __future__ import annotations

import functools
import math
import time
from collections import deque
from typing import Any, Protocol, runtime_checkable

import numpy as np
import pinocchio as pin

from mmpc.control.protocol import Controller
from mmpc.errors import ControllerError, DivergenceError, MmpcError, ParameterError
from mmpc.robot import Robot
from mmpc.sim.buffers import Progress, RecordBuffers, divergence_message
from mmpc.sim.capabilities import FusedPlant
from mmpc.sim.fused_loop import FusedArm
from mmpc.sim.integrators import Integrate, Tangent, integrator
from mmpc.sim.native_base import KernelRoute, kernel_loop, kernel_route
from mmpc.sim.plant import Plant
from mmpc.sim.recording import Recording
from mmpc.sim.settings import SimSettings

__all__ = ["NativeSteppingPlant", "general_loop_route", "simulate"]


@runtime_checkable
class NativeSteppingPlant(Protocol):
    """A plant that integrates one step itself: in the native kernel (:class:`mmpc.base.DiffDriveModel`), or on
    another engine (:class:`mmpc.sim.MujocoArmPlant`, :class:`mmpc.sim.MujocoBasePlant`)."""

    @property
    def has_native_step(self) -> bool: ...

    def native_step(
        self, q: np.ndarray, w: np.ndarray, tau: np.ndarray, dt: float, rk4: bool
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]: ...


def _check_state(name: str, x: np.ndarray, size: int) -> np.ndarray:
    x = np.array(x, dtype=float)
    if x.shape != (size,):
        raise ParameterError(f"{name} has {x.size} values, expected {size}")
    if not np.all(np.isfinite(x)):
        raise ParameterError(f"{name} = {x.tolist()} contains NaN or inf")
    return x


def _at(t: float) -> str:
    return f"at t = {t:.6g} s"


class _Guard:
    """The controller boundary: every call's exceptions and output, checked (module docstring)."""

    def __init__(self, controller: Controller, nu: int) -> None:
        self.name = type(controller).__name__
        self.shape = (nu,)
        self.checked = False  # the first output was checked in full

    def raised(self, t: float, exc: Exception, where: str = "") -> ControllerError:
        text = " ".join(str(exc).split())
        error = ControllerError(
            f"{self.name}{where} raised {type(exc).__name__} {_at(t)}" + (f": {text}" if text else "")
        )
        error.__cause__ = exc
        return error

    def problem(self, t: float, raw: object) -> ControllerError:
        """What is wrong with the output ``raw`` returned at ``t``."""
        name = self.name
        if raw is None:
            return ControllerError(f"{name} returned None {_at(t)}, expected a torque of shape {self.shape}")
        try:
            tau = np.asarray(raw)
        except Exception:  # an object numpy cannot read as an array
            return ControllerError(f"{name} returned a {type(raw).__name__} {_at(t)}, expected an array")
        if tau.dtype.kind not in "iuf":
            return ControllerError(
                f"{name} returned {tau.dtype} values {_at(t)}, expected real numbers (floats of shape {self.shape})"
            )
        if tau.shape != self.shape:
            return ControllerError(f"{name} returned shape {tau.shape} {_at(t)}, expected {self.shape}")
        j = int(np.flatnonzero(~np.isfinite(tau))[0])
        what = "NaN" if np.isnan(tau[j]) else "inf"
        return ControllerError(f"{name} returned {what} {_at(t)} (tau[{j}])")

    def __call__(self, t: float, controller: Controller, q: np.ndarray, w: np.ndarray) -> np.ndarray:
        """The controller's torque at ``t``, checked."""
        try:
            raw = controller(t, q, w)
        except MmpcError:
            raise
        except Exception as exc:
            raise self.raised(t, exc) from exc
        if not self.checked:
            tau = np.asarray(raw) if raw is not None else None
            if tau is None or tau.dtype.kind not in "iuf" or tau.shape != self.shape or not np.isfinite(tau).all():
                raise self.problem(t, raw)
            self.checked = True
            return np.asarray(tau, dtype=float)
        try:
            tau = np.asarray(raw, dtype=float)
        except (TypeError, ValueError):
            raise self.problem(t, raw) from None
        # tau·tau < inf: every entry finite (NaN compares False); an overflow of finite values is re-checked
        if tau.shape != self.shape or not (tau.dot(tau) < math.inf or np.isfinite(tau).all()):
            raise self.problem(t, raw)
        return tau


class _Command:
    """The torque a controller call puts on the plant: measured q (encoder noise), saturation, delay."""

    def __init__(self, controller: Controller, plant: Plant, settings: SimSettings) -> None:
        self.controller, self.nu, self.nv = controller, plant.nu, plant.robot.nv
        self.guard = _Guard(controller, plant.nu)
        self.integrate = plant.robot.integrate
        lim = settings.tau_limit
        self.lim = None if lim is None else np.broadcast_to(np.asarray(lim, float), (plant.nu,))
        self.neg_lim = None if self.lim is None else -self.lim
        self.noise_std = settings.noise_std
        self.rng = np.random.default_rng(settings.noise_seed) if settings.noise_std > 0 else None
        self.delay = settings.delay_steps
        self.queue: deque[np.ndarray] = deque()
        #: no noise, saturation or delay: the torque is the controller's output itself
        self.plain = self.rng is None and self.lim is None and not self.delay
        self.compute = None if settings.compute_delay is None else _ComputeDelay(settings, plant.nu)
        self.plain = self.plain and self.compute is None

    def measure(self, q: np.ndarray) -> np.ndarray:
        # noise in the tangent space, so that unit-complex angles (continuous joints) stay normalised
        return q if self.rng is None else self.integrate(q, self.rng.normal(0.0, self.noise_std, self.nv))

    def __call__(self, t: float, q: np.ndarray, w: np.ndarray) -> np.ndarray:
        if self.compute is not None:
            if self.compute.busy(t):  # still computing the previous command: this period is skipped
                return self.compute.at(t)
            clock = self.compute.clock
            start = clock()
            cmd = self.guard(t, self.controller, self.measure(q), w)
            elapsed = clock() - start
            if self.lim is not None and self.neg_lim is not None:
                cmd = np.minimum(np.maximum(cmd, self.neg_lim), self.lim)
            self.compute.issue(t, elapsed, cmd)
            return self.compute.applied
        cmd = self.guard(t, self.controller, self.measure(q), w)
        if self.lim is not None and self.neg_lim is not None:
            cmd = np.minimum(np.maximum(cmd, self.neg_lim), self.lim)
        if self.delay:
            self.queue.append(cmd)
            return self.queue.popleft() if len(self.queue) > self.delay else np.zeros(self.nu)
        return cmd


class _ComputeDelay:
    """``sim.compute_delay``: each command waits its computing time (measured or fixed), rounded up to dt."""

    def __init__(self, settings: SimSettings, nu: int) -> None:
        cd = settings.compute_delay
        self.mode = cd if isinstance(cd, str) else "fixed"
        self.fixed = None if isinstance(cd, str) else float(cd or 0.0)
        # "measured": this thread's CPU time (the computing time on a core of its own; wall time would also count
        # the preemption by other processes of a shared machine); "measured_wall": the wall time
        self.clock = time.perf_counter if cd == "measured_wall" else time.thread_time
        self.dt = settings.dt
        self.applied = np.zeros(nu)  # no command has arrived yet
        self.busy_until = -math.inf
        self.pending: deque[tuple[float, np.ndarray]] = deque()
        self.command_time: list[float] = []
        self.apply_time: list[float] = []
        self.compute_time: list[float] = []

    def issue(self, t: float, elapsed: float, cmd: np.ndarray) -> None:
        delay = elapsed if self.fixed is None else self.fixed
        steps = math.ceil(delay / self.dt - 1e-9)
        at = t + steps * self.dt
        self.command_time.append(t)
        self.apply_time.append(at)
        self.compute_time.append(elapsed)
        self.pending.append((at, np.array(cmd, dtype=float)))
        if self.fixed is None:
            self.busy_until = at
        self.at(t)

    def busy(self, t: float) -> bool:
        """A measured delay: the controller computes one command at a time, so it is not called again before its
        last command is out (an overrun skips control periods). A fixed latency is a transport delay: no skip."""
        return t < self.busy_until - 1e-9 * self.dt

    def at(self, t: float) -> np.ndarray:
        """The torque on the plant during the step from ``t``: the latest command whose time has come."""
        pending, eps = self.pending, 1e-9 * self.dt
        while pending and pending[0][0] <= t + eps:
            self.applied = pending.popleft()[1]
        return self.applied

    def log(self) -> dict[str, Any]:
        return {
            "mode": self.mode,
            "latency": self.fixed,
            "command_time": self.command_time,
            "apply_time": self.apply_time,
            "compute_time": self.compute_time,
        }


def simulate(
    plant: Plant,
    controller: Controller,
    q0: np.ndarray,
    w0: np.ndarray,
    settings: SimSettings,
    *,
    metadata: dict[str, Any] | None = None,
    progress: bool = False,
) -> Recording:
    """Run the closed loop from (q0, w0) for ``settings.duration`` and return the recording.

    The controller is called at t = 0, T, 2T, ... (T = control period) with the measured state and its
    torque is held (zero-order hold) until the next call. Samples are recorded at the start of every
    ``record_every``-th step and at the end.

    Args:
        plant: what is integrated (:class:`~mmpc.sim.Plant`).
        controller: state in, torque out (:class:`~mmpc.control.Controller`).
        q0: initial configuration (nq) [rad, m].
        w0: initial velocity-like state (nw) [rad/s, m/s].
        settings: step, duration, integrator and the robustness options.
        metadata: JSON-serialisable data kept in the recording (``settings`` is added).
        progress: show a progress bar (tqdm).

    Raises:
        ParameterError: bad initial state, or an integrator name not in :data:`mmpc.sim.INTEGRATORS`.
        DivergenceError: the state became NaN/inf or |w| > max_speed; ``.recording`` has the samples so far.
        ControllerError: the controller raised, or returned a torque of the wrong shape or type, None or NaN/inf.

    Examples:
        >>> import numpy as np
        >>> from mmpc import load_robot
        >>> from mmpc.control import ComputedTorque, PDLaw
        >>> from mmpc.plan import JointSetpoint
        >>> from mmpc.sim import ArmPlant, SimSettings, simulate
        >>> robot = load_robot("ur5", load_visuals=False)
        >>> goal = np.full(6, 0.5)
        >>> ctrl = ComputedTorque(robot, PDLaw.create(25.0, 10.0, 6), JointSetpoint(goal))
        >>> rec = simulate(ArmPlant(robot), ctrl, np.zeros(6), np.zeros(6), SimSettings(duration=2.0))
        >>> rec.q.shape  # 2000 steps of 1 ms, both ends recorded
        (2001, 6)
        >>> bool(np.abs(rec.q[-1] - goal).max() < 1e-3)
        True
    """
    integ = integrator(settings.integrator)
    robot = plant.robot
    q = _check_state("initial q", q0, robot.nq)
    w = _check_state("initial w", w0, plant.nw)
    n_steps = settings.n_steps
    rec_every = settings.record_every
    buf = RecordBuffers(-(-n_steps // rec_every) + 1, robot.nq, plant.nw, plant.nu, controller)
    phase_names = tuple(getattr(controller, "phase_names", ("run",)))
    meta = dict(metadata or {})
    meta.setdefault("settings", {k: getattr(settings, k) for k in settings.__dataclass_fields__})
    command = _Command(controller, plant, settings)
    bar: Progress | None = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=n_steps, unit="step", unit_scale=True, desc="simulate", leave=False)
    try:
        controller.reset(0.0, command.measure(q), w)
    except MmpcError:
        raise
    except Exception as exc:
        raise command.guard.raised(0.0, exc, ".reset") from exc
    fused = FusedArm.create(plant, controller, settings)
    t_end = n_steps * settings.dt
    try:
        if fused is not None:
            k = fused.run(q, w, buf, bar, lambda n: buf.recording(n, phase_names, meta), command.rng, command.queue)
            q, w, tau_end = fused.q, fused.w, fused.tau
        else:
            recording = (buf, phase_names, meta)
            k, q, w, tau_end = _general(plant, controller, command, q, w, settings, integ.kernel_stages, recording, bar)
        if n_steps % settings.control_every == 0:
            tau_end = command(t_end, q, w)
        if command.compute is not None:
            meta["compute_delay"] = command.compute.log()
        return buf.final_sample(k, t_end, q, w, tau_end, plant.rates, controller, phase_names, meta)
    finally:
        if bar is not None:
            bar.close()


def _integrate(robot: Robot) -> Integrate:
    """``robot.integrate``, as Pinocchio's function bound to the model when the method is Robot's own (one Python
    call less per stage, the same numbers)."""
    if type(robot).integrate is Robot.integrate:
        return functools.partial(pin.integrate, robot.model)
    return robot.integrate


def _tangent(plant: Plant) -> Tangent | None:
    """The plant's ``tangent``, or ``None`` (the identity, skipped) when the plant offers arm dynamics
    (:class:`~mmpc.sim.capabilities.FusedPlant`: w = v)."""
    if isinstance(plant, FusedPlant) and plant.fused_dynamics() is not None:
        return None
    return plant.tangent


def general_loop_route(plant: Plant, controller: Controller, settings: SimSettings) -> KernelRoute:
    """Where the steps of the general loop run when :func:`mmpc.sim.loop_kind` is ``"general"``:
    ``"kernel_tracking"`` (the built-in base or mobile-manipulator controller and the plant in the C++ kernel, the
    phase switch in Python), ``"kernel_step"`` (the controller's Python call, then the plant's step, the recording
    row and the divergence test in one kernel call) or ``"python"``. Each gives the Python loop's numbers bit for
    bit (tests/test_native_general.py, tests/test_native_base.py).

    Raises:
        ParameterError: ``settings.integrator`` is not a name of :data:`mmpc.sim.INTEGRATORS`.
    """
    stages = integrator(settings.integrator).kernel_stages
    return kernel_route(plant, controller, _Command(controller, plant, settings), stages)


def _general(
    plant: Plant,
    controller: Controller,
    command: _Command,
    q: np.ndarray,
    w: np.ndarray,
    settings: SimSettings,
    kernel_stages: int | None,
    recording: tuple[RecordBuffers, tuple[str, ...], dict[str, Any]],
    bar: Progress | None,
) -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
    """The general loop: every step through the plant's rates and the integrator's step function.

    Returns (samples recorded, q, w at the end, the torque held over the last step). The recorded times are
    written once at the end (``i * dt``, the same numbers).
    """
    in_kernel = kernel_loop(plant, controller, command, kernel_stages)  # the same numbers, in the native kernel
    if in_kernel is not None:
        return in_kernel(q, w, settings, recording, bar)
    buf, phase_names, meta = recording
    n_steps, dt, every, rec_every = settings.n_steps, settings.dt, settings.control_every, settings.record_every
    step = integrator(settings.integrator).step_rate
    rates, integrate, tangent = plant.rates, _integrate(plant.robot), _tangent(plant)
    # a plant that integrates itself in the native kernel (a base: mmpc.base.DiffDriveModel.native_step)
    native_step = None
    if isinstance(plant, NativeSteppingPlant) and plant.has_native_step and kernel_stages in (1, 4):
        native_step = plant.native_step
    rk4 = kernel_stages == 4
    call = controller if command.plain else None
    guard = command.guard
    rec_q, rec_w, rec_a, rec_tau = buf.q, buf.w, buf.a, buf.tau
    outputs = buf.controller_row if buf.widths != (0, 0, 0, 0) or hasattr(controller, "phase") else None
    max_speed = settings.max_speed
    # |w|_max <= |w|_2: a cheap sufficient test, margin for the rounding of the dot product
    safe_w2 = max_speed * max_speed * (1.0 - 1e-12)
    inf = math.inf
    tau = np.zeros(plant.nu)
    delayed = None if command.compute is None else command.compute.at  # sim.compute_delay: a command arrives late
    k = 0
    for i in range(n_steps):
        if i % every == 0:
            tau = command(i * dt, q, w) if call is None else guard(i * dt, call, q, w)
        elif delayed is not None:
            tau = delayed(i * dt)
        if native_step is None:
            q_next, w_next, dw = step(q, w, tau, dt, rates, integrate, tangent)
        else:
            q_next, w_next, dw = native_step(q, w, tau, dt, rk4)
        if i % rec_every == 0:
            rec_q[k] = q
            rec_w[k] = w
            rec_a[k] = dw
            rec_tau[k] = tau
            if outputs is not None:
                outputs(k, controller)
            k += 1
        if not (w_next.dot(w_next) <= safe_w2 and q_next.dot(q_next) < inf) and (
            not np.abs(w_next).max() <= max_speed or not np.isfinite(q_next).all()
        ):
            buf.t[:k] = np.arange(0, k * rec_every, rec_every) * dt
            message = divergence_message(i * dt + dt, w_next, max_speed, k)
            raise DivergenceError(message, buf.recording(k, phase_names, meta))
        q, w = q_next, w_next
        if bar is not None and i % 1000 == 999:
            bar.update(1000)
    buf.t[:k] = np.arange(0, k * rec_every, rec_every) * dt
    return k, q, w, tau
