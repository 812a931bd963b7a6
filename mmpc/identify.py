r"""Batch least-squares identification of bodies' inertial parameters (the payload) from a recorded run.

The dynamics are linear in the dynamic parameters (:mod:`mmpc.control.adaptive`): τ = Y(q, v, a) π with
Y = ``pin.computeJointTorqueRegressor``. Splitting π into the identified bodies' parameters π_B and the others'
(kept at the model's values π_R), every sample k gives nv equations

    Y_B(q_k, v_k, a_k) π_B = τ_k − Y_R(q_k, v_k, a_k) π_R,

stacked over the samples and solved by least squares (``numpy.linalg.lstsq``; the columns scaled to unit norm,
so the reported condition number is that of the scaled problem).

**Velocities and accelerations from noisy positions** (:func:`differentiate`): a Savitzky–Golay filter
(``scipy.signal.savgol_filter``, polynomial order 4 over a window of ``window`` seconds, default 0.2 s) gives
q, v and a as the derivatives of the local least-squares polynomial; it is zero-phase (a centred window), and the
torque is smoothed by the same filter so that both sides of the equation see the same frequency response. The
first and last half windows are dropped. The recorded torque τ_k is held over [t_k, t_k+1) (zero-order hold), so
the positions' curvature at t_k sees the mean (τ_k−1 + τ_k)/2 of the torques before and after t_k, which is the
torque used (with τ_k itself the 2-DOF test's payload comes out 4 % heavy, since the loop's reaction to the
encoder noise puts high-frequency content in τ). The condition number is that of the excited columns (a
parameter the motion never excites, e.g. a planar arm's out-of-plane inertia, is left at 0).

With encoder noise σ_q, the filter's noise gain on a is of order σ_q / (N Δt / 2)² · 10 for N samples of period Δt:
0.05 s windows leave rad/s² of noise on a at 1 ms and
σ_q = 1e-3 rad, and the errors in the regressor's variables bias the least squares towards zero (the payload
comes out at 20 % of its mass), 0.2 s windows (N = 201) bring it within 0.3 % on the shipped excitation,
whose highest harmonic (0.6 Hz) the window still follows.

**Excitation**: the windowed Fourier-series reference (``[task] reference = "fourier"``,
:class:`~mmpc.plan.excitation.FourierExcitation`); controllers/thesis_6dof_excitation.toml is a 10 s run of it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from scipy.signal import savgol_filter

from mmpc.control.adaptive import end_effector_body, pseudo_inertia
from mmpc.errors import ParameterError
from mmpc.robot import Robot

__all__ = ["Identification", "differentiate", "identify_bodies"]


def differentiate(
    t: np.ndarray, q: np.ndarray, window: float = 0.2, polyorder: int = 4
) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """(q, v, a) by a Savitzky–Golay filter of ``window`` seconds on uniformly sampled ``q`` (rows: ``t``), and
    the half window in samples (the rows to drop at each end)."""
    t = np.asarray(t, dtype=float)
    q = np.asarray(q, dtype=float)
    if t.ndim != 1 or t.size < 3 or q.shape[0] != t.size:
        raise ParameterError(f"need at least 3 samples with one time each (got {t.size} times, {q.shape[0]} rows)")
    for name, x in (("t", t), ("q", q)):
        bad = ~np.isfinite(x.reshape(x.shape[0], -1)).all(axis=1)
        if bad.any():
            raise ParameterError(f"{name} contains NaN or inf (first at sample {int(np.argmax(bad))}): a diverged run?")
    dt = float(np.median(np.diff(t)))
    if not (dt > 0 and np.allclose(np.diff(t), dt, rtol=1e-6, atol=1e-12)):
        raise ParameterError("the samples must be uniformly spaced in time (record_every constant, no gaps)")
    if isinstance(window, bool) or not isinstance(window, int | float) or not (math.isfinite(window) and window > 0):
        raise ParameterError(f"window = {window!r} s must be a finite number > 0")
    n = round(window / dt) // 2 * 2 + 1
    if n <= polyorder + 1 or n > t.size:
        raise ParameterError(
            f"window = {window!r} s is {n} samples at dt = {dt:g} s: needs more than {polyorder + 1} and at most "
            f"the {t.size} samples recorded"
        )
    qf = savgol_filter(q, n, polyorder, deriv=0, axis=0)
    v = savgol_filter(q, n, polyorder, deriv=1, delta=dt, axis=0)
    a = savgol_filter(q, n, polyorder, deriv=2, delta=dt, axis=0)
    return qf, v, a, n // 2


@dataclass(frozen=True)
class Identification:
    """The identified bodies' parameters (10 per body, Pinocchio's order), their masses [kg] against the model's,
    the torque residual's RMS [N m], the scaled problem's condition number and the equations used."""

    bodies: tuple[str, ...]
    parameters: tuple[tuple[float, ...], ...]
    mass: tuple[float, ...]
    model_mass: tuple[float, ...]
    residual_rms: float
    condition: float
    equations: int
    window: float
    #: Per body: whether its parameters are those of some mass distribution (pseudo-inertia positive
    #: semi-definite, Wensing et al. 2017); an estimate that is not mixes identified and unidentifiable directions.
    consistent: tuple[bool, ...] = ()

    @property
    def added_mass(self) -> tuple[float, ...]:
        """Identified minus the model's mass per body [kg]: the payload's estimate on the last body."""
        return tuple(a - b for a, b in zip(self.mass, self.model_mass, strict=True))


def identify_bodies(
    robot: Robot,
    t: np.ndarray,
    q: np.ndarray,
    tau: np.ndarray,
    bodies: Sequence[int] | None = None,
    window: float = 0.2,
    stride: int = 5,
) -> Identification:
    """Least-squares parameters of the bodies of joints ``bodies`` (default: the end effector's,
    :func:`~mmpc.control.adaptive.end_effector_body`) from (t, q, τ) (module
    docstring); every ``stride``-th filtered sample is used."""
    model = robot.model
    if robot.nq != robot.nv:
        raise ParameterError(f"identification needs an arm with nq == nv (got nq = {robot.nq}, nv = {robot.nv})")
    nb = model.njoints - 1
    chosen = [end_effector_body(robot)] if bodies is None else [int(b) for b in bodies]
    if not chosen or len(set(chosen)) != len(chosen) or any(not 1 <= b <= nb for b in chosen):
        raise ParameterError(f"bodies = {chosen} must be distinct joint indices in 1 .. {nb}")
    tau = np.asarray(tau, dtype=float)
    if tau.shape != np.shape(q) or tau.shape[1] != robot.nv:
        raise ParameterError(f"tau has shape {tau.shape}, q {np.shape(q)}: both must be (samples, nv = {robot.nv})")
    bad = ~np.isfinite(tau).all(axis=1)
    if bad.any():
        raise ParameterError(f"tau contains NaN or inf (first at sample {int(np.argmax(bad))}): a diverged run?")
    if isinstance(stride, bool) or not (isinstance(stride, int) and stride >= 1):
        raise ParameterError(f"stride = {stride!r} must be an integer >= 1")
    qf, v, a, half = differentiate(t, q, window)
    n = round(window / float(np.median(np.diff(t)))) // 2 * 2 + 1
    held = tau.copy()  # τ_k is held over [t_k, t_k+1): centred on t_k, the positions see (τ_k-1 + τ_k) / 2
    held[1:] = 0.5 * (tau[1:] + tau[:-1])
    tf = savgol_filter(held, n, 4, deriv=0, axis=0)
    pi = np.concatenate([np.asarray(model.inertias[j].toDynamicParameters()) for j in range(1, nb + 1)])
    cols = np.concatenate([np.arange(10 * (b - 1), 10 * b) for b in chosen])
    rest = np.setdiff1d(np.arange(pi.size), cols)
    rows = range(half, len(qf) - half, stride)
    if len(rows) < 1:
        raise ParameterError("no sample left once the filter's half windows are dropped at both ends")
    data = model.createData()
    ys, rhs = [], []
    for k in rows:
        y = pin.computeJointTorqueRegressor(model, data, qf[k], v[k], a[k])
        ys.append(y[:, cols].copy())
        rhs.append(tf[k] - y[:, rest] @ pi[rest])
    big, b = np.vstack(ys), np.concatenate(rhs)
    scale = np.linalg.norm(big, axis=0)
    seen = scale > 0  # a parameter the motion never excites (a planar arm's out-of-plane inertia) stays at 0
    scale[~seen] = 1.0
    sol, *_ = np.linalg.lstsq(big / scale, b, rcond=None)
    sol = sol / scale
    sv = np.linalg.svd(big[:, seen] / scale[seen], compute_uv=False)
    cond = float(sv[0] / sv[-1]) if sv[-1] > 0 else math.inf
    resid = float(np.sqrt(np.mean((big @ sol - b) ** 2)))
    params = tuple(tuple(sol[10 * i : 10 * i + 10].tolist()) for i in range(len(chosen)))
    return Identification(
        tuple(str(model.names[j]) for j in chosen),
        params,
        tuple(p[0] for p in params),
        tuple(float(model.inertias[j].mass) for j in chosen),
        resid,
        cond,
        int(b.size),
        float(window),
        tuple(bool(np.linalg.eigvalsh(pseudo_inertia(np.array(p))).min() >= 0.0) for p in params),
    )
