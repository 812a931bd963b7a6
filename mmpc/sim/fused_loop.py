"""The fused arm loop in Python: a plant offering :class:`~mmpc.sim.capabilities.FusedPlant` dynamics (ArmPlant)
and a controller offering :class:`~mmpc.sim.capabilities.FusedController` terms (ComputedTorque, PD law, set
point), nq == nv: one RNEA, one ABA per stage and one matrix-vector product per step (docs/performance.md).
:func:`mmpc.sim.simulate` hands it the common case; with the native kernel built it hands the run on to
:mod:`mmpc.sim.native_loop`. :func:`loop_kind` says which loop a run takes.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from typing import Literal

import numpy as np
import pinocchio as pin

from mmpc.control.computed_torque import SetpointPD
from mmpc.errors import DivergenceError
from mmpc.sim.buffers import OutputWidths, Progress, RecordBuffers, divergence_message
from mmpc.sim.capabilities import FusedController, FusedPlant
from mmpc.sim.integrators import integrator
from mmpc.sim.native_loop import NativeArm
from mmpc.sim.plant import ArmDynamics
from mmpc.sim.recording import Recording
from mmpc.sim.settings import SimSettings

__all__ = ["FusedArm", "LoopKind", "loop_kind"]

LoopKind = Literal["native", "fused", "general"]


#: Steps per block of the fused loop: its work rows, divergence checks and recording flushes.
_BLOCK = 256


def _blocks(n: int, *rows: tuple[float, ...]) -> np.ndarray:
    """The block matrix whose (i, j) block is ``rows[i][j]`` times the n x n identity."""
    c = np.array(rows)
    return (c[:, None, :, None] * np.eye(n)[None, :, None, :]).reshape(c.shape[0] * n, c.shape[1] * n)


class FusedArm:
    r"""A :class:`FusedPlant` (ArmPlant) and a :class:`FusedController` (ComputedTorque, PD law, set point), nq == nv,
    fused (noise or delay: native kernel only). Build it with :meth:`create`.

    Every block row holds ``[a_cmd, q, v, a_1..a_s, 1]`` of one step (s = 1 stage for semi-implicit Euler,
    4 for RK4). A step is one RNEA (at control instants), one ABA per stage, and one matrix-vector product
    per stage: the integrator's stage states and the next row's ``[a_cmd, q, v]`` are linear in the row
    (with a_cmd = kp (q_goal − q) − kd v, and q ⊕ dq = q + dq since nq == nv), so they are evaluated as
    ``x_next = L @ row`` instead of a dozen small numpy calls. The recording is filled, and divergence
    checked, once per block. The results equal :func:`simulate`'s general loop up to round-off.
    """

    def __init__(self, dynamics: ArmDynamics, terms: SetpointPD, stages: int, settings: SimSettings) -> None:
        self.dynamics, self.terms, self.settings = dynamics, terms, settings
        n = terms.kp.shape[0]
        self.n = n
        self.stages = stages
        self.every = settings.control_every
        self.block = min(_BLOCK, settings.n_steps)
        self.block = -(-self.block // self.every) * self.every  # blocks start at control instants
        self.lim = None if settings.tau_limit is None else np.broadcast_to(np.asarray(settings.tau_limit, float), (n,))
        self.q = self.w = self.tau = np.zeros(n)
        self.native = NativeArm.create(self)  # None: the kernel is not built, or a model is not copyable

    @classmethod
    def create(cls, plant: object, controller: object, settings: SimSettings) -> FusedArm | None:
        """The fused run of ``plant`` and ``controller``, or ``None`` when one of them does not offer its capability
        (:class:`FusedPlant`, :class:`FusedController`), the integrator has no fused form, or noise or delay are
        asked without the native kernel.

        Raises:
            ParameterError: ``settings.integrator`` is not a name of :data:`mmpc.sim.INTEGRATORS`.
        """
        stages = integrator(settings.integrator).kernel_stages
        if settings.compute_delay is not None:
            return None  # the controller's computing time is measured per call: the general loop
        if stages not in (1, 4) or settings.n_steps < 1:  # the two schemes maps() and the kernel know
            return None
        if not isinstance(plant, FusedPlant) or not isinstance(controller, FusedController):
            return None
        dynamics, terms = plant.fused_dynamics(), controller.fused_terms()
        if dynamics is None or terms is None:
            return None
        n = terms.kp.shape[0]
        shapes = (terms.kp, terms.kd, terms.q_goal, terms.a_cmd, terms.y)
        if dynamics.model.nq != n or dynamics.model.nv != n or any(x.shape != (n,) for x in shapes):
            return None
        widths = OutputWidths.of(controller)
        if (widths.y, widths.y_ref, widths.a_cmd) != (n, n, n):
            return None  # the recording's y, y_ref, a_cmd columns are the fused loop's
        fused = cls(dynamics, terms, int(stages), settings)
        if (settings.noise_std > 0 or settings.delay_steps) and fused.native is None:
            return None  # encoder noise and delay: the native kernel only
        return fused

    def maps(self) -> tuple[np.ndarray, list[np.ndarray]]:
        """The next-row map (3n x (2+s)n+1) and the stage maps (2n x (2+j)n), j = 1..s-1."""
        n, dt, kp, kd = self.n, self.settings.dt, self.terms.kp, self.terms.kd
        if self.stages == 1:  # v+ = v + dt a, q+ = q + dt v+
            qv = _blocks(n, (1.0, dt, dt * dt), (0.0, 1.0, dt))
            stages: list[np.ndarray] = []
        else:  # rk4_step_rate: stage j at (q + c dt v_{j-1}, v + c dt a_{j-1})
            h, s = 0.5 * dt, dt / 6.0
            qv = _blocks(n, (1.0, dt, s * dt, s * dt, s * dt, 0.0), (0.0, 1.0, s, 2.0 * s, 2.0 * s, s))
            stages = [
                _blocks(n, (1.0, h, 0.0), (0.0, 1.0, h)),
                _blocks(n, (1.0, h, h * h, 0.0), (0.0, 1.0, 0.0, h)),
                _blocks(n, (1.0, dt, 0.0, dt * h, 0.0), (0.0, 1.0, 0.0, 0.0, dt)),
            ]
        gain = np.hstack([np.diag(kp), np.diag(kd)])
        a_cmd = -gain @ qv  # kp (q_goal − q+) − kd v+
        const = np.concatenate([kp * self.terms.q_goal, np.zeros(2 * n)])
        return np.column_stack([np.vstack([a_cmd, qv]), const]), stages

    def run(
        self,
        q: np.ndarray,
        w: np.ndarray,
        buf: RecordBuffers,
        bar: Progress | None,
        recording: Callable[[int], Recording],
        rng: np.random.Generator | None = None,
        queue: deque[np.ndarray] | None = None,
    ) -> int:
        """Simulate all steps into ``buf``; return the number of samples; leave the final state in q, w.

        ``rng`` (encoder noise) and ``queue`` (delayed commands) are :func:`simulate`'s: the native kernel
        draws the noise from the one and leaves the commands still to apply in the other.
        """
        n, s, every, st = self.n, self.stages, self.every, self.settings
        if self.native is not None:
            return self.native.run(self, q, w, buf, bar, recording, rng, queue)
        step_map, stage_maps = self.maps()
        width = (3 + s) * n + 1
        rows = self.block
        Z = np.zeros((rows + 1, width))
        Z[:, width - 1] = 1.0
        Z[0, :n] = self.terms.a_cmd
        Z[0, n : 2 * n] = q
        Z[0, 2 * n : 3 * n] = w
        views = [[r[j * n : (j + 1) * n] for r in Z] for j in range(3 + s)]  # a_cmd, q, v, a_1..a_s
        x_full = [r[n:] for r in Z]
        x_stage = [[r[n : (3 + j) * n] for r in Z] for j in range(1, s)]
        y_next = [r[: 3 * n] for r in Z[1:]]
        scratch = np.zeros(2 * n)
        sq, sv = scratch[:n], scratch[n:]
        m_c, d_c = self.terms.model, self.terms.data
        m_p, d_p = self.dynamics.model, self.dynamics.data
        rnea, aba = pin.rnea, pin.aba
        step = step_map.dot  # the bound method skips np.dot's __array_function__ dispatch (~0.4 us)
        lim = self.lim
        neg = -lim if lim is not None else np.zeros(0)
        T = np.zeros((rows, n))  # the applied torques (stored: keeping Pinocchio's arrays alive costs more)
        taus = list(T)
        control = [j % every == 0 for j in range(rows)]  # blocks start at control instants
        tau = self.tau
        n_steps, k, i0 = st.n_steps, 0, 0
        with np.errstate(over="ignore", invalid="ignore"):
            while i0 < n_steps:
                nb = min(rows, n_steps - i0)
                cols = [v[:nb] for v in views]
                if s == 1:
                    for at_control, a_c, qj, vj, a1, x, y, tau_j in zip(
                        control, *cols, x_full, y_next, taus, strict=False
                    ):
                        if at_control:
                            tau = rnea(m_c, d_c, qj, vj, a_c)
                            if lim is not None:
                                np.minimum(np.maximum(tau, neg, out=tau), lim, out=tau)
                        a1[...] = aba(m_p, d_p, qj, vj, tau)
                        step(x, out=y)
                        tau_j[...] = tau
                else:
                    l2, l3, l4 = (stage.dot for stage in stage_maps)
                    for at_control, a_c, qj, vj, a1, a2, a3, a4, x2, x3, x4, x, y, tau_j in zip(
                        control, *cols, *x_stage, x_full, y_next, taus, strict=False
                    ):
                        if at_control:
                            tau = rnea(m_c, d_c, qj, vj, a_c)
                            if lim is not None:
                                np.minimum(np.maximum(tau, neg, out=tau), lim, out=tau)
                        a1[...] = aba(m_p, d_p, qj, vj, tau)
                        l2(x2, out=scratch)
                        a2[...] = aba(m_p, d_p, sq, sv, tau)
                        l3(x3, out=scratch)
                        a3[...] = aba(m_p, d_p, sq, sv, tau)
                        l4(x4, out=scratch)
                        a4[...] = aba(m_p, d_p, sq, sv, tau)
                        step(x, out=y)
                        tau_j[...] = tau
                bad = self._first_bad(Z, nb)
                k = self._flush(Z, T, i0, nb if bad is None else bad + 1, buf, k)
                if bad is not None:
                    self._sync(Z, bad)
                    w_bad = Z[bad + 1, 2 * n : 3 * n]
                    raise DivergenceError(
                        divergence_message((i0 + bad) * st.dt + st.dt, w_bad, st.max_speed, k), recording(k)
                    )
                i0 += nb
                if bar is not None:
                    bar.update(nb)
                if i0 < n_steps:
                    Z[0] = Z[nb]
            self._sync(Z, nb - 1)
        self.q, self.w, self.tau = Z[nb, n : 2 * n].copy(), Z[nb, 2 * n : 3 * n].copy(), tau
        return k

    def _first_bad(self, Z: np.ndarray, nb: int) -> int | None:
        """The first step of the block whose next state is NaN/inf or faster than max_speed."""
        n, max_speed = self.n, self.settings.max_speed
        q_next, w_next = Z[1 : nb + 1, n : 2 * n], Z[1 : nb + 1, 2 * n : 3 * n]
        q_sum = q_next.sum()  # finite when every q is (or inf on overflow: then the exact test below)
        if w_next.max() <= max_speed and -w_next.min() <= max_speed and q_sum - q_sum == 0.0:
            return None
        bad = ~(np.abs(w_next).max(axis=1) <= max_speed) | ~np.isfinite(q_next).all(axis=1)
        return int(np.argmax(bad)) if bad.any() else None

    def _flush(self, Z: np.ndarray, taus: np.ndarray, i0: int, nb: int, buf: RecordBuffers, k: int) -> int:
        """Copy the recorded rows among the block's first ``nb`` into ``buf`` from sample ``k`` on (``v_ref`` and
        ``phase`` are allocated as zeros, which they stay)."""
        n, re, every = self.n, self.settings.record_every, self.every
        rows = slice((-i0) % re, nb, re)  # steps i0 + j with (i0 + j) % record_every == 0
        js = np.arange(nb)[rows]
        out = slice(k, k + js.size)
        held = rows if every == 1 else js - js % every  # the row of the last control instant
        buf.t[out] = (i0 + js) * self.settings.dt
        buf.q[out] = Z[rows, n : 2 * n]
        buf.w[out] = Z[rows, 2 * n : 3 * n]
        buf.a[out] = Z[rows, 3 * n : 4 * n]
        buf.tau[out] = taus[rows]
        buf.y[out] = Z[held, n : 2 * n]
        buf.y_ref[out] = self.terms.q_goal
        buf.a_cmd[out] = Z[held, :n]
        return k + js.size

    def _sync(self, Z: np.ndarray, j: int) -> None:
        """Leave the controller's outputs as its last call (at block row ``j``'s control instant) left them."""
        n, held = self.n, j - j % self.every
        self.terms.a_cmd[:] = Z[held, :n]
        self.terms.y[:] = Z[held, n : 2 * n]


def loop_kind(plant: object, controller: object, settings: SimSettings) -> LoopKind:
    """Which loop :func:`mmpc.sim.simulate` runs for ``plant``, ``controller`` and ``settings``: ``"native"`` (the
    fused loop in the C++ kernel), ``"fused"`` (the fused loop in Python) or ``"general"``.

    Raises:
        ParameterError: ``settings.integrator`` is not a name of :data:`mmpc.sim.INTEGRATORS`.
    """
    fused = FusedArm.create(plant, controller, settings)
    return "general" if fused is None else "fused" if fused.native is None else "native"
