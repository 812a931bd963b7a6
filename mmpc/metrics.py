"""Performance metrics of a recorded run: pure functions of arrays.

Definitions (the thesis uses these names without defining all of them; docs/reproduction.md compares):

* settling time: the first time after which |y − y_goal| stays within the band for the rest of the run.
  ``band_mode="relative"``: band × |y_goal − y(0)| (the ±5 % of Tables 2.2/2.3 is band = 0.05);
  ``"absolute"``: band in the output's unit (rad or m). ``None`` when it never settles.
* overshoot: the largest excursion beyond y_goal in the direction of the step, in % of the step
  (relative) and in the output's unit (absolute). 0 when the response never crosses the goal.
* torque extrema per actuator, max |τ|, energy ∫ τᵀτ dt [N² m² s], final error, tracking RMS.

Defined or absent: a relative metric divides by the step, so :func:`step_metrics` reports the overshoot (and,
with ``band_mode="relative"``, the settling time) of an output whose step is non-zero but negligible — smaller
than :data:`STEP_FLOOR_RELATIVE` (1e-3) × the run's largest step, or than :data:`STEP_FLOOR_ABSOLUTE`
(1e-12) — as ``None``, with the reason in ``overshoot_note`` / ``settling_note`` (``None`` when every value is
defined), never a number like 1.2e16 %. (A joint the IK leaves 1.7e-5 rad from its start, next to a 59 m base
move, is such an output.) A step of exactly 0 keeps its convention: overshoot 0, the band of
:func:`relative_tolerance`. :func:`overshoot` and :func:`settling_time` themselves compute as before.
"""

from __future__ import annotations

from typing import Literal, Protocol

import numpy as np

from mmpc.errors import ParameterError

BandMode = Literal["relative", "absolute"]

#: A non-zero step below this fraction of the run's largest step has no relative overshoot or settling band.
STEP_FLOOR_RELATIVE = 1e-3
#: ... nor one below this absolute size (rad or m).
STEP_FLOOR_ABSOLUTE = 1e-12


def _trapz(y: np.ndarray, t: np.ndarray) -> float:
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t))) if len(t) > 1 else 0.0


def relative_tolerance(step: np.ndarray, band: float) -> np.ndarray:
    """band × |step| per output; an output that does not move (step 0) gets band × the largest step of the
    run (or ``band`` itself when nothing moves), so that holding still counts as settled."""
    mag = np.abs(np.asarray(step, dtype=float))
    largest = band * (mag.max(axis=-1, keepdims=True) if mag.size else 1.0)
    floor = np.where(largest > 0, largest, band)
    return np.where(mag > 0, band * mag, floor)


def settling_time(
    t: np.ndarray,
    y: np.ndarray,
    y_goal: np.ndarray,
    band: float = 0.05,
    band_mode: BandMode = "relative",
) -> list[float | None]:
    """Settling time [s] of each column of ``y`` (N, n) towards ``y_goal`` (n,), measured from t[0]."""
    if not band > 0:
        raise ParameterError(f"metrics.band = {band} must be > 0")
    if band_mode not in ("relative", "absolute"):
        raise ParameterError(f"metrics.band_mode = {band_mode!r} is not 'relative' or 'absolute'")
    y = np.atleast_2d(np.asarray(y, float).T).T
    goal = np.broadcast_to(np.asarray(y_goal, float), (y.shape[1],))
    err = np.abs(y - goal)
    tol = relative_tolerance(goal - y[0], band) if band_mode == "relative" else np.full(y.shape[1], band)
    out: list[float | None] = []
    for j in range(y.shape[1]):
        outside = np.flatnonzero(err[:, j] > tol[j])
        if outside.size == 0:
            out.append(0.0)
        elif outside[-1] == len(t) - 1:
            out.append(None)
        else:
            out.append(float(t[outside[-1] + 1] - t[0]))
    return out


def overshoot(y: np.ndarray, y_goal: np.ndarray) -> tuple[list[float], list[float]]:
    """(relative [%], absolute) overshoot of each column of ``y`` beyond ``y_goal``."""
    y = np.atleast_2d(np.asarray(y, float).T).T
    goal = np.broadcast_to(np.asarray(y_goal, float), (y.shape[1],))
    step = goal - y[0]
    direction = np.sign(step)
    beyond = np.max((y - goal) * direction, axis=0)
    absolute = np.maximum(beyond, 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        relative = np.where(np.abs(step) > 0, 100.0 * absolute / np.abs(step), 0.0)
    return relative.tolist(), absolute.tolist()


def negligible_steps(step: np.ndarray) -> np.ndarray:
    """Which outputs have a non-zero step too small for a relative metric (module docstring)."""
    mag = np.abs(np.asarray(step, dtype=float))
    if mag.size == 0:
        return np.zeros(0, dtype=bool)
    floor = max(STEP_FLOOR_RELATIVE * float(mag.max()), STEP_FLOOR_ABSOLUTE)
    return (mag > 0) & (mag < floor)


def _note(metric: str, step: np.ndarray, small: np.ndarray) -> str | None:
    if not small.any():
        return None
    which = ", ".join(f"{metric}[{j}] (step {step[j]:.3g})" for j in np.flatnonzero(small))
    largest = float(np.abs(step).max())
    return (
        f"{which}: null, the step is below {STEP_FLOOR_RELATIVE:g} x the largest step ({largest:.3g}) "
        f"or {STEP_FLOOR_ABSOLUTE:g}; a value relative to it would mean nothing"
    )


def torque_extrema(tau: np.ndarray) -> tuple[list[float], list[float], float]:
    """(τ_min per actuator, τ_max per actuator, max |τ|) [N m]."""
    tau = np.asarray(tau, float)
    return tau.min(axis=0).tolist(), tau.max(axis=0).tolist(), float(np.abs(tau).max())


def energy(t: np.ndarray, tau: np.ndarray) -> float:
    """∫ τᵀτ dt [N² m² s], the effort measure of the thesis's comparison (section 2.4.2), by the trapezoid rule.

    For a torque held over each step (zero-order hold) the exact integral is Σ τ_k² dt; the trapezoid differs
    from it by the telescoping term dt/2 (|τ_N|² − |τ_0|²) only (0.15 % on the thesis's 2-DOF move at 1 ms).
    """
    return _trapz(np.sum(np.asarray(tau, float) ** 2, axis=1), np.asarray(t, float))


def tracking_rms(y: np.ndarray, y_ref: np.ndarray) -> list[float]:
    """RMS of y − y_ref per output (same unit as the output)."""
    d = np.asarray(y, float) - np.asarray(y_ref, float)
    return np.sqrt(np.mean(d**2, axis=0)).tolist()


def within_band_at_end(y: np.ndarray, y_goal: np.ndarray, band: float, band_mode: BandMode) -> list[bool]:
    """Whether each output ends within the settling band of its goal (a negligible step's band: that of a step
    of 0, :func:`relative_tolerance`)."""
    y = np.atleast_2d(np.asarray(y, float).T).T
    goal = np.broadcast_to(np.asarray(y_goal, float), (y.shape[1],))
    if band_mode == "relative":
        step = goal - y[0]
        tol = relative_tolerance(np.where(negligible_steps(step), 0.0, step), band)
    else:
        tol = np.full(y.shape[1], band)
    return (np.abs(y[-1] - goal) <= tol).tolist()


def final_error(y: np.ndarray, y_goal: np.ndarray) -> list[float]:
    """y_goal − y at the last sample, per output."""
    return (np.asarray(y_goal, float) - np.asarray(y, float)[-1]).tolist()


def step_metrics(
    t: np.ndarray,
    y: np.ndarray,
    y_goal: np.ndarray,
    tau: np.ndarray,
    band: float = 0.05,
    band_mode: BandMode = "relative",
    y_ref: np.ndarray | None = None,
) -> dict[str, object]:
    """The metrics of a run as a JSON-ready dict (keys are public: ``mmpc run --json`` prints them).

    ``overshoot`` (and ``settling_time`` in relative mode) is None for a negligible step, explained in
    ``overshoot_note`` (``settling_note``); the notes are None when every value is defined.
    """
    rel, absolute = overshoot(y, y_goal)
    tmin, tmax, tabs = torque_extrema(tau)
    y2 = np.atleast_2d(np.asarray(y, float).T).T
    step = np.broadcast_to(np.asarray(y_goal, float), (y2.shape[1],)) - y2[0]
    small = negligible_steps(step)
    rel_defined: list[float | None] = [None if s else r for r, s in zip(rel, small, strict=True)]
    settling = settling_time(t, y, y_goal, band, band_mode)
    settling_small = small if band_mode == "relative" else np.zeros_like(small)
    settling = [None if s else x for x, s in zip(settling, settling_small, strict=True)]
    out: dict[str, object] = {
        "settling_time": settling,
        "overshoot": rel_defined,
        "overshoot_abs": absolute,
        "tau_min": tmin,
        "tau_max": tmax,
        "max_abs_tau": tabs,
        "energy": energy(t, tau),
        "final_error": final_error(y, y_goal),
        "band": band,
        "band_mode": band_mode,
        "overshoot_note": _note("overshoot", step, small),
        "settling_note": _note("settling_time", step, settling_small),
    }
    if y_ref is not None:
        out["tracking_rms"] = tracking_rms(y, y_ref)
    return out


class _EndEffector(Protocol):
    """Anything with an end-effector position (:class:`mmpc.Robot`)."""

    def ee_position(self, q: np.ndarray) -> np.ndarray: ...


def ee_path(robot: _EndEffector, q: np.ndarray) -> np.ndarray:
    """End-effector positions (N, 3) [m] along the configurations ``q`` (N, nq)."""
    return np.array([robot.ee_position(qi) for qi in q])
