"""A batch of base tracking runs on the closed-form dynamics, in one kernel call (mmpc/native/base_batch.hpp).

For a tuner: B candidate gain pairs of the built-in base controller (:class:`mmpc.control.base_tracking.IOTracking`
on a straight line), each a whole closed loop from the same initial state, the plant's and the controller's reduced
dynamics both in closed form (:meth:`mmpc.base.DiffDriveModel.closed_form_dynamics`: constant M̄, V̄ = Jᵀ b(J η),
equal to Pinocchio's CRBA/RNEA terms to round-off). A candidate costs a few dozen flops a stage instead of a CRBA and
an RNEA, so 100 × 50 candidates of a 20 s run at 1 ms take seconds, not minutes.

Numbers: a candidate equals the same candidate run alone (a batch of one) bit for bit — the candidates are
independent loops — and a whole :func:`mmpc.sim.simulate` run with Pinocchio's dynamics to round-off (the two models
agree to ~1e-15 relative; tests/test_base_batch.py compares torques, settling times and the fitness). The
controller's arithmetic is :mod:`mmpc.native`'s base_track.hpp's, operation for operation, with the torque
M̄ u + V̄(η) in place of Sᵀ RNEA(q, S η, S u + Ṡ η).

:meth:`ClosedFormBatch.create` returns ``None`` (the caller runs whole simulations instead) when the kernel is not
built, the controller does not offer :meth:`~mmpc.control.base_tracking.IOTracking.tracking_terms`, the plant or the
controller's model has no closed form (other joints, a subclass overriding its dynamics), or the settings have
noise, saturation, delay or a measured computing time.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from mmpc.base.diff_drive_closed_form import ClosedFormDynamics
from mmpc.native import BaseBatchArgs, library, ptr
from mmpc.sim.integrators import integrator
from mmpc.sim.settings import SimSettings

__all__ = ["BaseBatchMetrics", "ClosedFormBase", "ClosedFormBatch"]


@runtime_checkable
class ClosedFormBase(Protocol):
    """A base whose reduced dynamics have a closed form (:meth:`mmpc.base.DiffDriveModel.closed_form_dynamics`)."""

    def closed_form_dynamics(self) -> ClosedFormDynamics | None:
        """The closed form's constants, or ``None`` when this base (or a subclass's override) has none."""
        ...


@dataclass(frozen=True)
class BaseBatchMetrics:
    """Per candidate (rows) of a batch: the tuner's metrics of :func:`mmpc.app.base_tune.candidate_metrics`.

    Diverged rows (|η| > max_speed or a non-finite state) hold NaN (fitness inf)."""

    fitness: np.ndarray  # (B,) Σ‖e‖² + Σ‖ė‖² over the samples [m², m²/s²]
    tau_max: np.ndarray  # (B, 2) [N m], wheels [R, L]
    tau_min: np.ndarray  # (B, 2) [N m]
    settling_time: np.ndarray  # (B, 2) [s], tracking settling per output of C over the moving window (NaN: none)
    final_error: np.ndarray  # (B, 2) [m], |e| at the window's last sample
    window_end: np.ndarray  # (B,) [s], the window's last sample
    diverged: np.ndarray  # (B,) bool


class ClosedFormBatch:
    """Batches of one base task's runs with varying gains. Build it with :meth:`create`."""

    def __init__(self, args: BaseBatchArgs, keep: list[object], yaw_q: int) -> None:
        self.args, self.keep, self.yaw_q = args, keep, yaw_q

    @classmethod
    def create(cls, plant: object, controller: object, settings: SimSettings) -> ClosedFormBatch | None:
        """The batch runner of ``controller`` on ``plant``, or ``None`` (module docstring).

        Examples:
            >>> import numpy as np
            >>> from mmpc.base import DiffDriveModel
            >>> from mmpc.compose import base_robot
            >>> from mmpc.control.base_tracking import IOTracking
            >>> from mmpc.control.io_linearization import IOLinearization
            >>> from mmpc.control.laws import PDLaw
            >>> from mmpc.plan import StraightLine
            >>> from mmpc.sim import SimSettings
            >>> robot = base_robot("diff_drive")
            >>> base = DiffDriveModel(robot)
            >>> io = IOLinearization(base, 0.1, 0.0)
            >>> start = io.output(robot.neutral())
            >>> ctrl = IOTracking(io, PDLaw.create(81.0, 12.7, 2), StraightLine(start, start + [3.0, 2.0], 2.0))
            >>> batch = ClosedFormBatch.create(base, ctrl, SimSettings(duration=3.0))
            >>> kp = np.array([[81.0, 81.0], [49.0, 49.0]])
            >>> kd = np.array([[12.7, 12.7], [9.9, 9.9]])
            >>> m = batch.run(robot.neutral(), np.zeros(2), kp, kd, window=2.0, band=0.05, relative=True)
            >>> m.fitness.shape, bool(m.diverged.any())
            ((2,), False)
        """
        lib = library()
        terms_of = getattr(controller, "tracking_terms", None)
        terms = terms_of() if callable(terms_of) else None
        stages = integrator(settings.integrator).kernel_stages
        plain = settings.tau_limit is None and settings.delay_steps == 0 and settings.noise_std == 0.0
        if lib is None or terms is None or stages not in (1, 4) or not plain or settings.compute_delay is not None:
            return None
        plant_cf = plant.closed_form_dynamics() if isinstance(plant, ClosedFormBase) else None
        ctrl_cf = terms.base.closed_form_dynamics() if isinstance(terms.base, ClosedFormBase) else None
        geometry = getattr(terms.base, "tracking_geometry", None)
        found = geometry() if callable(geometry) else None
        if plant_cf is None or ctrl_cf is None or found is None:
            return None
        _, (v0, v1, w0, w1, sr, sl, R, L) = found
        x_ca, y_ca, px, py = terms.point
        start, goal, duration, quintic = terms.line
        arrays = {
            "geo": np.array([v0, v1, w0, w1, x_ca, y_ca, px, py, sr, sl, R, L], dtype=float),
            "ff": np.ascontiguousarray(terms.ff, dtype=float).reshape(2),
            "ref": np.array([*start, *goal, duration], dtype=float),
            "plant": plant_cf.constants(),
            "ctrl": ctrl_cf.constants(),
        }
        args = BaseBatchArgs(
            n_steps=settings.n_steps,
            stages=stages,
            every=settings.control_every,
            rec_every=settings.record_every,
            feedforward=int(bool(terms.feedforward)),
            quintic=int(bool(quintic)),
            dt=settings.dt,
            max_speed=settings.max_speed,
            **{name: ptr(x) for name, x in arrays.items()},
        )
        return cls(args, [arrays, lib], int(terms.base.geometry.yaw_q_index))

    def run(
        self,
        q0: np.ndarray,
        eta0: np.ndarray,
        kp: np.ndarray,
        kd: np.ndarray,
        window: float,
        band: float,
        relative: bool,
    ) -> BaseBatchMetrics:
        """B runs from (q0, η0), candidate b with the law's gains ``kp[b]``, ``kd[b]`` (B, 2).

        Args:
            window: the moving window's end [s] (the reference's duration): settling is read on t < window.
            band: the settling band: ``band`` × the window's peak |e| (``relative``) or ``band`` metres.
        """
        kp, kd = (np.ascontiguousarray(x, dtype=float).reshape(-1, 2) for x in (kp, kd))
        B = kp.shape[0]
        x0 = np.array([q0[0], q0[1], q0[self.yaw_q], eta0[0], eta0[1]], dtype=float)
        out = {n: np.full(B, np.nan) for n in ("sum_e2", "sum_ed2", "window_end")}
        out |= {n: np.full((B, 2), np.nan) for n in ("tau_max", "tau_min", "settling", "final_error")}
        diverged = np.zeros(B, dtype=np.int32)
        a = self.args
        a.batch, a.t_move, a.band, a.relative = B, float(window), float(band), int(bool(relative))
        a.x0, a.kp, a.kd = ptr(x0), ptr(kp), ptr(kd)
        for name, x in out.items():
            setattr(a, name, ptr(x))
        a.diverged = diverged.ctypes.data
        lib = self.keep[1]
        lib.mmpc_base_batch_run(a)  # type: ignore[attr-defined]
        bad = diverged != 0
        nan2 = np.where(bad[:, None], np.nan, 1.0)
        return BaseBatchMetrics(
            fitness=np.where(bad, np.inf, out["sum_e2"] + out["sum_ed2"]),
            tau_max=out["tau_max"] * nan2,
            tau_min=out["tau_min"] * nan2,
            settling_time=out["settling"] * nan2,
            final_error=out["final_error"] * nan2,
            window_end=np.where(bad, np.nan, out["window_end"]),
            diverged=bad,
        )
