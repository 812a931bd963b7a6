r"""Batched closed loop: B candidates of one arm (different gains, or perturbed plants) simulated together.

Each candidate b is the loop of :func:`mmpc.sim.simulate` with :class:`~mmpc.control.computed_torque.ComputedTorque`
and a :class:`~mmpc.control.laws.PDLaw` (thesis eq. 2.28–2.29 / 2.75–2.76 with eq. 2.37 / 2.84):

    a_cmd = ff ÿ_ref + kp (q_ref − q) + kd (q̇_ref − q̇),   τ = RNEA(q, q̇, a_cmd),   q̈ = ABA(q, q̇, sat(τ)),

with per-candidate gains ``kp, kd`` of shape (B, n), the torque held (zero-order hold) over the control period,
and RK4 or semi-implicit Euler steps. Every stage is ONE batched Pinocchio call for the whole batch
(``pin.rneaInParallel`` / ``pin.abaInParallel`` on a ``pin.ModelPool``; the states are kept as C-ordered (B, n)
arrays whose transposes are the column-major (n, B) matrices Pinocchio reads and writes in place).

Exact-identity shortcut: when the plant is the controller's model, ABA(q, q̇, RNEA(q, q̇, a_cmd)) = a_cmd in exact
arithmetic, so at a control instant the first stage's acceleration of every candidate whose torque was not
saturated is a_cmd itself (Pinocchio's ABA returns it to ~1e-14). Semi-implicit Euler with the control period
equal to dt then needs no ABA at all; RK4's stages 2–4 (at other states, under the held torque) always call
ABA. ``exact_identity=False`` calls ABA everywhere. With another plant (model mismatch) ABA is always called.

Metrics cover every sample t_k = k dt, k = 0..N (as a recording with ``record_every = 1``); they are reduced
once per block of :data:`BLOCK` samples, so memory is O(BLOCK·B·n) whatever the run length, unless ``record=True``:

* Σe², Σė² per joint, e = q_ref − q, ė = q̇_ref − q̇: the fitness of eq. 4.9 (plain sums over the samples);
* running min / max of the applied torque per joint, max |τ|, energy ∫ τᵀτ dt (trapezoidal);
* settling time per joint as the last exit from the band around the goal (band × |q_goal − q0| when
  ``band_mode="relative"``, the definition of :func:`mmpc.metrics.settling_time`), overshoot, final error;
* a divergence flag: a candidate whose |q̇| exceeds ``max_speed`` (or becomes NaN/inf) is frozen at rest at its
  last finite state and reported with ``diverged = True`` (its metrics are NaN, its fitness inf); the others go on.

Each candidate's arithmetic depends only on its own data, so its results are bit-identical whatever batch
it runs in (serial, chunked over processes, or on a cluster).

The common case — a set point, the exact identity, a command every step, no torque limit, no recording (COPSO,
the ω0 sweeps) — runs in the native kernel when it is built (mmpc/native/batch.hpp), with
the same results bit for bit; ``MMPC_NATIVE=0`` keeps it in Python.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from mmpc.errors import ParameterError
from mmpc.metrics import BandMode, relative_tolerance
from mmpc.plan.trajectory import Reference
from mmpc.robot import Robot
from mmpc.sim.batch_dynamics import PerCandidateDynamics, PooledDynamics, plant_dynamics
from mmpc.sim.batch_metrics import BatchMetrics, BatchTrajectory, TrajectoryRecorder
from mmpc.sim.batch_native import native_run
from mmpc.sim.integrators import integrator
from mmpc.sim.settings import SimSettings

__all__ = ["BLOCK", "BatchLoop", "simulate_batch"]


def _rows(name: str, value: float | np.ndarray, batch: int, n: int) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    try:
        out = np.array(np.broadcast_to(arr, (batch, n)), dtype=float, order="C")
    except ValueError:
        raise ParameterError(f"{name} has shape {arr.shape}, expected ({batch}, {n}), ({n},) or a scalar") from None
    if not np.all(np.isfinite(out)):
        raise ParameterError(f"{name} contains NaN or inf")
    return out


def _batch_size(kp: float | np.ndarray, kd: float | np.ndarray) -> int:
    shapes = [np.shape(kp), np.shape(kd)]
    sizes = {s[0] for s in shapes if len(s) == 2}
    if len(sizes) > 1:
        raise ParameterError(f"kp and kd have different batch sizes {sorted(sizes)}")
    if not sizes:
        raise ParameterError("kp or kd must be a (B, n) array: one row of gains per candidate")
    (batch,) = sizes
    if batch < 1:
        raise ParameterError("the batch is empty (B = 0 candidates)")
    return int(batch)


def simulate_batch(
    robot: Robot,
    kp: float | np.ndarray,
    kd: float | np.ndarray,
    q0: np.ndarray,
    target: np.ndarray | Reference,
    settings: SimSettings,
    *,
    v0: np.ndarray | None = None,
    ff: float | np.ndarray = 1.0,
    plant: Robot | Sequence[Robot] | None = None,
    band: float = 0.05,
    band_mode: BandMode = "relative",
    record: bool = False,
    num_threads: int = 1,
    exact_identity: bool = True,
) -> BatchMetrics:
    """Simulate B computed-torque + PD closed loops of ``robot`` together; return per-candidate metrics.

    Args:
        robot: the arm (nq == nv); the controller's model, and the plant's unless ``plant`` is given.
        kp: position gains (B, n) [1/s²] (a (n,) row or a scalar is broadcast only if kd fixes B).
        kd: velocity gains (B, n) [1/s].
        q0: initial configuration (n,) or (B, n) [rad].
        target: a set point q_goal (n,) [rad] or a :class:`~mmpc.plan.Reference` (sampled at
            every step; its goal is its position at the end of the run).
        settings: dt, duration, integrator, control_period, tau_limit, max_speed of :class:`SimSettings`
            (``record_every`` is ignored: metrics use every step; delay and noise are not supported).
        v0: initial velocity (n,) or (B, n) [rad/s]; default zero.
        ff: feed-forward gain on ÿ_ref, scalar, (n,) or (B, n) [-].
        plant: the plant's model when it differs from the controller's: one Robot for all candidates, or a
            sequence of B (perturbed models, one ABA call per candidate and stage).
        band, band_mode: settling band, as in :func:`mmpc.metrics.settling_time`.
        record: also keep the full trajectories (O(N·B·n) memory).
        num_threads: threads of Pinocchio's batched calls (OpenMP).
        exact_identity: use a_cmd for ABA∘RNEA at control instants (see the module docstring).

    Returns:
        :class:`BatchMetrics`.

    Raises:
        ParameterError: shapes, non-finite values, nq != nv, delay or noise requested, bad plant list.

    Examples:
        Two candidate gain sets on the UR5, one batch:

        >>> import numpy as np
        >>> from mmpc import load_robot
        >>> from mmpc.sim import SimSettings, simulate_batch
        >>> robot = load_robot("ur5", load_visuals=False)
        >>> kp, kd = np.array([[25.0] * 6, [100.0] * 6]), np.array([[10.0] * 6, [20.0] * 6])
        >>> m = simulate_batch(robot, kp, kd, np.zeros(6), np.full(6, 0.5), SimSettings(duration=2.0))
        >>> m.settling_time.shape, m.diverged.tolist()
        ((2, 6), [False, False])
        >>> m.settling_time[:, 0].round(3).tolist()  # ω0 = 5 and 10 rad/s, critically damped [s]
        [0.949, 0.475]
    """
    integrator(settings.integrator)  # ParameterError: not a name of mmpc.sim.INTEGRATORS
    if settings.delay_steps or settings.noise_std > 0 or settings.compute_delay is not None:
        raise ParameterError(
            "the batch simulator has no actuation delay nor encoder noise (sim.delay_steps, compute_delay, noise_std)"
        )
    if robot.nq != robot.nv:
        raise ParameterError(f"the batch simulator needs nq == nv (this robot has nq={robot.nq}, nv={robot.nv})")
    if not (isinstance(num_threads, int) and num_threads >= 1):
        raise ParameterError(f"num_threads = {num_threads!r} must be an integer >= 1")
    if not band > 0 or band_mode not in ("relative", "absolute"):
        raise ParameterError(f"band = {band!r}, band_mode = {band_mode!r}: need band > 0, 'relative' or 'absolute'")
    n = robot.nv
    batch = _batch_size(kp, kd)
    KP = _rows("kp", kp, batch, n)
    KD = _rows("kd", kd, batch, n)
    FF = _rows("ff", ff, batch, n)
    Q = _rows("q0", q0, batch, n)
    V = _rows("v0", np.zeros(n) if v0 is None else v0, batch, n)
    ref: Reference | None
    if not isinstance(target, Reference):
        goal = _rows("target", target, 1, n)[0]
        ref = None
    else:
        ref = target
        if ref.dim != n:
            raise ParameterError(f"the reference has dim {ref.dim}, the robot has nv = {n}")
        goal = np.asarray(ref.sample(max(settings.duration, ref.duration)).pos, dtype=float)

    pool = PooledDynamics(robot.model, num_threads)
    dyn = plant_dynamics(robot, plant, batch, pool, num_threads)
    lim = None if settings.tau_limit is None else np.broadcast_to(np.asarray(settings.tau_limit, float), (n,)).copy()
    loop = BatchLoop(pool, dyn, KP, KD, FF, Q, V, goal, ref, lim, band, band_mode, dyn is pool and exact_identity)
    if not record and native_run(loop, robot, settings, BLOCK):
        return loop.result(settings.n_steps, settings.dt, None)
    return loop.run(settings, record)


#: Samples per accumulator block: per-step work is a few array operations into (BLOCK, B, n) buffers, the
#: reductions (Σe², extrema, band exits) run once per block, vectorised over it. Memory O(BLOCK·B·n).
BLOCK = 128


class BatchLoop:
    """The batched loop's state, work arrays and O(B·n) accumulators."""

    def __init__(
        self,
        pool: PooledDynamics,
        dyn: PooledDynamics | PerCandidateDynamics,
        kp: np.ndarray,
        kd: np.ndarray,
        ff: np.ndarray,
        q: np.ndarray,
        v: np.ndarray,
        goal: np.ndarray,
        ref: Reference | None,
        lim: np.ndarray | None,
        band: float,
        band_mode: BandMode,
        matched: bool,
    ) -> None:
        batch, n = q.shape
        self.pool, self.dyn, self.matched = pool, dyn, matched
        self.kp, self.kd, self.ff = kp, kd, ff
        self.q, self.v = q, v
        self.goal, self.ref = goal, ref
        self.acc = np.zeros(n)  # ÿ_ref of the last sample (a reference only)
        self.lim = lim
        self.neg_lim = -lim if lim is not None else np.zeros(0)
        step = goal - q
        self.tol = relative_tolerance(step, band) if band_mode == "relative" else np.full((batch, n), float(band))
        self.ndir = -np.sign(step)  # (q − goal)·sign(step) = e·ndir
        # accumulators
        self.sum_e2 = np.zeros((batch, n))
        self.sum_ed2 = np.zeros((batch, n))
        self.last_out = np.full((batch, n), -1, dtype=np.int64)
        self.beyond = np.full((batch, n), -np.inf)
        self.tau_min = np.full((batch, n), np.inf)
        self.tau_max = np.full((batch, n), -np.inf)
        self.power_sum = np.zeros(batch)
        self.p_first = np.zeros(batch)
        self.p_last = np.zeros(batch)
        self.diverged = np.zeros(batch, dtype=bool)
        self.t_div = np.full(batch, np.nan)
        # per-sample block buffers: e, ė and the applied torque of samples k0 .. k0 + BLOCK − 1
        self.E = np.empty((BLOCK, batch, n))
        self.ED = np.empty((BLOCK, batch, n))
        self.TB = np.empty((BLOCK, batch, n))
        self.EG = self.E if ref is None else np.empty((BLOCK, batch, n))  # q_goal − q: settling, overshoot
        self.k0 = 0
        # work arrays
        self.a_cmd = np.zeros((batch, n))
        self.tau_raw = np.zeros((batch, n))
        self.tmp = np.empty((batch, n))
        self.exact_rows = np.ones(batch, dtype=bool)  # torque not saturated at this control instant

    def errors(self, k: int, t: float) -> tuple[np.ndarray, np.ndarray]:
        """e = q_ref − q, ė = q̇_ref − q̇ of sample k at time t [s], written into the block (and ÿ_ref)."""
        j = k - self.k0
        e, ed = self.E[j], self.ED[j]
        if self.ref is None:
            np.subtract(self.goal, self.q, out=e)
            np.negative(self.v, out=ed)
        else:
            s = self.ref.sample(t)
            np.subtract(self.goal, self.q, out=self.EG[j])
            np.subtract(s.pos, self.q, out=e)
            np.subtract(s.vel, self.v, out=ed)
            self.acc = s.acc
        return e, ed

    def control(self, e: np.ndarray, ed: np.ndarray, tau: np.ndarray) -> None:
        """a_cmd = kp e + kd ė (+ ff ÿ_ref), τ = sat(RNEA(q, q̇, a_cmd)): ComputedTorque + SimSettings.tau_limit."""
        a, tmp = self.a_cmd, self.tmp
        np.multiply(self.kp, e, out=a)
        np.multiply(self.kd, ed, out=tmp)
        np.add(a, tmp, out=a)
        if self.ref is not None:
            np.add(a, self.ff * self.acc, out=a)
        if self.lim is None:
            self.pool.rnea(self.q, self.v, a, tau)
            return
        self.pool.rnea(self.q, self.v, a, self.tau_raw)
        np.minimum(np.maximum(self.tau_raw, self.neg_lim), self.lim, out=tau)
        np.logical_and.reduce(tau == self.tau_raw, axis=1, out=self.exact_rows)

    def flush(self, count: int) -> None:
        """Reduce the block's ``count`` samples into the accumulators."""
        if count == 0:
            return
        E, ED, EG, TB = self.E[:count], self.ED[:count], self.EG[:count], self.TB[:count]
        # cumulative sums: in sample order whatever the shape (numpy's sum goes pairwise along a contiguous axis, so
        # B = 1 summed differently from the same candidate in a larger batch); the native kernel sums the same way
        self.sum_e2 += np.cumsum(np.multiply(E, E), axis=0)[-1]
        self.sum_ed2 += np.cumsum(np.multiply(ED, ED), axis=0)[-1]
        outside = np.abs(EG) > self.tol
        last = count - 1 - np.argmax(outside[::-1], axis=0)
        np.copyto(self.last_out, self.k0 + last, where=outside.any(axis=0))
        np.maximum(self.beyond, np.multiply(EG, self.ndir).max(axis=0), out=self.beyond)
        np.minimum(self.tau_min, TB.min(axis=0), out=self.tau_min)
        np.maximum(self.tau_max, TB.max(axis=0), out=self.tau_max)
        power = np.cumsum(np.multiply(TB, TB), axis=2)[..., -1]  # (count, B): τᵀτ, joints left to right
        if self.k0 == 0:
            self.p_first = power[0].copy()
        self.power_sum += np.cumsum(power, axis=0)[-1]
        self.p_last = power[-1].copy()
        self.k0 += count

    def first_stage(self, at_control: bool, tau: np.ndarray, out: np.ndarray) -> np.ndarray:
        """q̈ at the start of the step under the held torque (a_cmd itself where the identity holds)."""
        if self.matched and at_control:
            if self.lim is None or self.exact_rows.all():
                return self.a_cmd
            self.dyn.aba(self.q, self.v, tau, out)
            np.copyto(out, self.a_cmd, where=self.exact_rows[:, None])
            return out
        self.dyn.aba(self.q, self.v, tau, out)
        return out

    def run(self, settings: SimSettings, record: bool) -> BatchMetrics:
        dt, n_steps, every = settings.dt, settings.n_steps, settings.control_every
        stages, max_speed = integrator(settings.integrator).kernel_stages, settings.max_speed
        if stages not in (1, 4):  # the batched forms written below
            raise ParameterError(f"the batch simulator has no batched form of sim.integrator = {settings.integrator!r}")
        rk4 = stages == 4
        batch, n = self.q.shape
        h2, s6 = 0.5 * dt, dt / 6.0
        aba, tmp = self.dyn.aba, self.tmp
        A1, A2, A3, A4, Q2, V2, Q3, V3, Q4, V4 = (np.empty((batch, n)) for _ in range(10))
        traj = TrajectoryRecorder(n_steps + 1, batch, n) if record else None
        tau = self.TB[0]
        for i in range(n_steps):
            if i - self.k0 == BLOCK:
                self.flush(BLOCK)
            at_control = i % every == 0
            e, ed = self.errors(i, i * dt)
            held, tau = tau, self.TB[i - self.k0]
            if at_control:
                self.control(e, ed, tau)
            else:
                np.copyto(tau, held)
            Q, V = self.q, self.v
            if traj is not None:
                traj.row(i, i * dt, Q, V, tau)
            a1 = self.first_stage(at_control, tau, A1)
            if rk4:  # mmpc.sim.integrators.rk4, batched, same operation order
                np.multiply(h2, V, out=tmp)
                np.add(Q, tmp, out=Q2)
                np.multiply(h2, a1, out=tmp)
                np.add(V, tmp, out=V2)
                aba(Q2, V2, tau, A2)
                np.multiply(h2, V2, out=tmp)
                np.add(Q, tmp, out=Q3)
                np.multiply(h2, A2, out=tmp)
                np.add(V, tmp, out=V3)
                aba(Q3, V3, tau, A3)
                np.multiply(dt, V3, out=tmp)
                np.add(Q, tmp, out=Q4)
                np.multiply(dt, A3, out=tmp)
                np.add(V, tmp, out=V4)
                aba(Q4, V4, tau, A4)
                q_next = V + 2.0 * V2 + 2.0 * V3 + V4
                q_next *= s6
                q_next += Q
                v_next = a1 + 2.0 * A2 + 2.0 * A3 + A4
                v_next *= s6
                v_next += V
            else:  # semi-implicit Euler: v⁺ = v + dt q̈, q⁺ = q + dt v⁺
                v_next = dt * a1
                v_next += V
                q_next = dt * v_next
                q_next += Q
            np.abs(v_next, out=tmp)
            if not np.maximum.reduce(tmp, axis=None) <= max_speed:
                self.freeze(q_next, v_next, max_speed, (i + 1) * dt)
            self.q, self.v = q_next, v_next
        # the final sample: the state at t_end and the torque commanded there (as mmpc.sim.simulate records it)
        if n_steps - self.k0 == BLOCK:
            self.flush(BLOCK)
        e, ed = self.errors(n_steps, n_steps * dt)
        held, tau = tau, self.TB[n_steps - self.k0]
        if n_steps % every == 0:
            self.control(e, ed, tau)
        else:
            np.copyto(tau, held)
        if traj is not None:
            traj.row(n_steps, n_steps * dt, self.q, self.v, tau)
        self.flush(n_steps + 1 - self.k0)
        return self.result(n_steps, dt, None if traj is None else traj.result())

    def freeze(self, q_next: np.ndarray, v_next: np.ndarray, max_speed: float, t: float) -> None:
        """Flag the candidates whose step left the speed bound (or is NaN/inf); park them at rest, gains zero."""
        with np.errstate(invalid="ignore"):
            bad = ~(np.abs(v_next).max(axis=1) <= max_speed) | ~np.isfinite(q_next).all(axis=1)
        self.t_div[bad & ~self.diverged] = t
        self.diverged |= bad
        q_next[bad] = self.q[bad]
        v_next[bad] = 0.0
        for gain in (self.kp, self.kd, self.ff):
            gain[bad] = 0.0

    def result(self, n_steps: int, dt: float, traj: BatchTrajectory | None) -> BatchMetrics:
        energy = dt * (self.power_sum - 0.5 * self.p_first - 0.5 * self.p_last)
        settling = np.where(self.last_out < 0, 0.0, (self.last_out + 1) * dt)
        settling = np.where(self.last_out >= n_steps, np.nan, settling)
        div, rows = self.diverged, self.diverged[:, None]
        max_abs = np.maximum(np.abs(self.tau_min), np.abs(self.tau_max)).max(axis=1)
        return BatchMetrics(
            q=self.q.copy(),
            v=self.v.copy(),
            tau_min=np.where(rows, np.nan, self.tau_min),
            tau_max=np.where(rows, np.nan, self.tau_max),
            max_abs_tau=np.where(div, np.nan, max_abs),
            settling_time=np.where(rows, np.nan, settling),
            sum_e2=np.where(rows, np.nan, self.sum_e2),
            sum_edot2=np.where(rows, np.nan, self.sum_ed2),
            energy=np.where(div, np.nan, energy),
            overshoot=np.where(rows, np.nan, np.maximum(self.beyond, 0.0)),
            final_error=np.where(rows, np.nan, self.goal - self.q),
            diverged=div.copy(),
            t_diverged=self.t_div.copy(),
            duration=n_steps * dt,
            dt=dt,
            trajectory=traj,
        )
