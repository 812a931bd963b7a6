"""The checks a computed reference passes before it is returned: its torques, speeds and positions on a fine grid
against the limits, and the nonlinear plant (RK4 of Pinocchio's ABA) flying it under a stiff tracking law.

Used by the free-path minimum-time reference (:mod:`mmpc.plan.min_time`) and the retiming of waypoints
(:mod:`mmpc.plan.retime`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from mmpc.robot import Robot
from mmpc.validate import positive_vector

if TYPE_CHECKING:
    from mmpc.plan.min_time import MinTimeReference

__all__ = ["PlantCheck", "check_grid", "check_on_plant", "reference_excess"]


@dataclass(frozen=True)
class PlantCheck:
    """What the checks of a reference found (all maxima over the run).

    Attributes:
        dt: step of the grid and of the RK4 plant [s].
        tau_excess: max over the grid of |rnea(q_ref, v_ref, a_ref)| − τ_max [N m] (≤ 0: within).
        v_excess: max |v_ref| − v_max [rad/s]; ``q_excess``: max excess over the position limits [rad].
        tracking_error: max |q − q_ref| of the plant [rad]; ``final_error``: max |q(T) − q_goal| [rad].
        plant_max_abs_v: max |v| of the plant per joint [rad/s].
        saturated: fraction of the plant's steps with a torque at its limit [-].
    """

    dt: float
    tau_excess: float
    v_excess: float
    q_excess: float
    tracking_error: float
    final_error: float
    plant_max_abs_v: tuple[float, ...]
    saturated: float


def check_grid(ref: MinTimeReference, dt: float) -> np.ndarray:
    """Every knot, a grid of at most ``dt``, and 32 points per interval."""
    T, N = ref.duration, ref.knots[2].shape[0]
    fine = np.linspace(0.0, T, max(int(np.ceil(T / dt)), 32 * N) + 1)
    return np.unique(np.concatenate([fine, np.linspace(0.0, T, N + 1)]))


def reference_excess(
    robot: Robot,
    ref: MinTimeReference,
    tau_max: np.ndarray,
    v_max: np.ndarray,
    q_lo: np.ndarray,
    q_hi: np.ndarray,
    dt: float,
) -> tuple[np.ndarray, float, float]:
    """Per joint torque excess [N m] over a grid of <= dt and the knots (ends of each interval taken with a_k), and
    the speed and position excesses."""
    model, data = robot.model, robot.model.createData()
    ts = check_grid(ref, dt)
    s = ref.sample_many(ts)
    tau = np.array([pin.rnea(model, data, s.pos[i], s.vel[i], s.acc[i]) for i in range(ts.size)])
    qk, vk, ak = ref.knots  # the end of interval k with a_k (the sample at t_{k+1} has a_{k+1})
    tau_end = np.array([pin.rnea(model, data, qk[k + 1], vk[k + 1], ak[k]) for k in range(ak.shape[0])])
    excess = np.max(np.abs(np.vstack([tau, tau_end])) - tau_max, axis=0)
    v_ex = float(np.max(np.abs(s.vel) - v_max))
    q_ex = float(max(np.max(q_lo - s.pos), np.max(s.pos - q_hi)))
    return excess, v_ex, q_ex


def check_on_plant(
    robot: Robot,
    reference: Any,
    tau_max: npt.ArrayLike,
    *,
    dt: float = 1e-3,
    kp: float = 400.0,
    kd: float = 40.0,
) -> tuple[float, float, tuple[float, ...], float]:
    """Fly ``reference`` on the nonlinear plant: RK4 of Pinocchio's ABA at ``dt``, torque held over each step,
    τ_k = clip(rnea(q, v, ā_k + kp (q_ref − q) + kd (v_ref − v)), ±τ_max), where
    ā_k = (v_ref(t_k + dt) − v_ref(t_k)) / dt is the reference's mean acceleration over the step.

    Returns (max |q − q_ref| [rad], max |q(T) − goal| [rad], max |v| per joint [rad/s], fraction of steps saturated).
    """
    model, data = robot.model, robot.model.createData()
    n = robot.nv
    hi = positive_vector("tau_max", tau_max, n)
    steps = max(1, int(np.ceil(reference.duration / dt - 1e-12)))
    ts = dt * np.arange(steps + 1)
    s = reference.sample_many(ts)
    q, v = s.pos[0].copy(), s.vel[0].copy()

    def f(q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return v, pin.aba(model, data, q, v, tau)

    err, vmax, sat = 0.0, np.abs(v), 0
    # the acceleration held over each step is the reference's mean over it: a switch of the reference's
    # acceleration between two samples is then followed in velocity exactly (the sample at t_k would apply the
    # acceleration before the switch over the whole step)
    a_ff = np.diff(s.vel, axis=0) / dt
    for i in range(steps):
        a_cmd = a_ff[i] + kp * (s.pos[i] - q) + kd * (s.vel[i] - v)
        raw = pin.rnea(model, data, q, v, a_cmd)
        tau = np.clip(raw, -hi, hi)
        sat += int(np.any(np.abs(raw) >= hi))
        k1 = f(q, v, tau)
        k2 = f(q + 0.5 * dt * k1[0], v + 0.5 * dt * k1[1], tau)
        k3 = f(q + 0.5 * dt * k2[0], v + 0.5 * dt * k2[1], tau)
        k4 = f(q + dt * k3[0], v + dt * k3[1], tau)
        q = q + dt / 6.0 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        v = v + dt / 6.0 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
        err = max(err, float(np.max(np.abs(q - s.pos[i + 1]))))
        vmax = np.maximum(vmax, np.abs(v))
    final = float(np.max(np.abs(q - reference.goal)))
    return err, final, tuple(float(x) for x in vmax), sat / steps
