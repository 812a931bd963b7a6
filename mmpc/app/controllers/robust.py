"""``fl-mpci`` and ``fl-dob``: computed torque that survives model error (issue #18, docs/beyond.md).

* ``fl-mpci``: the one-step predictive law with integral action (:mod:`mmpc.control.integral`; on a base task
  the I/O linearization of C with it, :class:`~mmpc.control.IntegralIOTracking`): (h, ρ) from
  ``h``+``rho`` or ``omega0``+``zeta`` (eq. 2.41–2.44, cost ``velocity``), plus ``sigma`` (the weight of
  (∫e)² in the cost) and ``integral_band`` (conditional integration); the integral is also frozen while the
  torque saturates at ``sim.tau_limit`` when the spec sets it.
* ``fl-dob``: computed torque + the thesis's predictive law (the ``fl-mpc`` keys) + the generalized-momentum
  disturbance observer (:mod:`mmpc.control.observer`) with bandwidth ``observer_gain``.

Neither registers a ``law`` (a plain double-integrator law): their state would be lost where a task uses one.
"""

# ruff: noqa: RUF009  (schema.key() returns a dataclasses.field carrying the spec key)
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from mmpc.app.controllers import keys as k
from mmpc.app.controllers.laws import PredictiveConfig, predictive_gains
from mmpc.app.registry import CONTROLLERS, BuiltController, ControllerKind, LawReport
from mmpc.app.schema import NUM_OR_VEC, Field, key, nonneg, positive
from mmpc.control.gains import Horizon
from mmpc.control.integral import IntegralComputedTorque, PIDLaw, integral_predictive_law
from mmpc.control.observer import DisturbanceObserverComputedTorque
from mmpc.control.predictive import horizons_from_natural, predictive_law
from mmpc.errors import SpecError

__all__ = [
    "DOB_KIND",
    "MPCI_KIND",
    "DobConfig",
    "IntegralConfig",
    "build_dob",
    "build_mpci",
    "build_mpci_base",
    "integral_law",
    "thesis_gains",
]

MPCI_KIND, DOB_KIND = "fl-mpci", "fl-dob"

SIGMA = Field(NUM_OR_VEC, "fl-mpci: weight of (∫e)² in the cost [1/s²] (0: the thesis's law)", check=nonneg)
INTEGRAL_BAND = Field(NUM_OR_VEC, "fl-mpci: error magnitude [rad] beyond which the integral is frozen", check=positive)
OBSERVER_GAIN = Field(NUM_OR_VEC, "fl-dob: momentum-observer bandwidth K [1/s] per joint", check=positive)


@dataclass(frozen=True)
class IntegralConfig:
    """``fl-mpci``: exactly one of omega0+zeta or h+rho (cost ``velocity``), and sigma, integral_band."""

    omega0: Any = key(k.OMEGA0)
    zeta: Any = key(k.ZETA)
    h: Any = key(k.H)
    rho: Any = key(k.RHO)
    sigma: Any = key(SIGMA, 3.0)
    integral_band: Any = key(INTEGRAL_BAND, 0.6)

    def check(self, where: str) -> None:
        """At load time: one pair, complete."""
        pairs = [("omega0", "zeta"), ("h", "rho")]
        given = [p for p in pairs if getattr(self, p[0]) is not None or getattr(self, p[1]) is not None]
        if len(given) != 1:
            raise SpecError(f"{where} give exactly one of omega0+zeta, h+rho (got {given or 'none'})")
        a, b = given[0]
        if getattr(self, a) is None or getattr(self, b) is None:
            raise SpecError(f"{where} '{a}' and '{b}' go together")


@dataclass(frozen=True)
class DobConfig(PredictiveConfig):
    """``fl-dob``: the ``fl-mpc`` keys (one of omega0+zeta, h+rho, kp+kd) and ``observer_gain``."""

    observer_gain: Any = key(OBSERVER_GAIN, 5.0)


def _horizons(c: IntegralConfig, n: int, where: str) -> list[Horizon]:
    if c.omega0 is not None:
        w, z = k.vector(where, "omega0", c.omega0, n), k.vector(where, "zeta", c.zeta, n)
        return horizons_from_natural(np.asarray(w), np.asarray(z), "velocity", n)
    h, rho = k.vector(where, "h", c.h, n), k.vector(where, "rho", c.rho, n)
    return [Horizon(a, b) for a, b in zip(h, rho, strict=True)]


def thesis_gains(kind: str, config: Any, n: int, where: str) -> tuple[list[float], list[float]]:
    """(kp, kd) of the thesis's predictive law these kinds build on: fl-dob's outer law itself, fl-mpci's
    (h, ρ) with σ = 0 (eq. 2.38); the comparable ``fl-mpc`` row of a robustness study runs them."""
    with k.as_spec_error(where):
        if kind == DOB_KIND:
            law, _ = predictive_gains(config, n, where)
        else:
            hz = _horizons(config, n, where)
            law = predictive_law(np.array([x.h for x in hz]), np.array([x.rho for x in hz]), "velocity", n)
    return law.kp.tolist(), law.kd.tolist()


def _tau_limit(task: Any) -> Any:
    lim = task.settings.tau_limit
    return None if lim is None else np.asarray(lim, dtype=float)


def integral_law(c: IntegralConfig, n: int, where: str) -> tuple[PIDLaw, np.ndarray, LawReport]:
    """The integral predictive law of ``c`` for ``n`` outputs, its integral band per output, and its report."""
    with k.as_spec_error(where):
        hz = _horizons(c, n, where)
        h, rho = np.array([x.h for x in hz]), np.array([x.rho for x in hz])
        law = integral_predictive_law(h, rho, np.asarray(k.vector(where, "sigma", c.sigma, n)), n)
        band = np.asarray(k.vector(where, "integral_band", c.integral_band, n))
    return law, band, LawReport(MPCI_KIND, law.kp.tolist(), law.kd.tolist(), h.tolist(), rho.tolist())


def build_mpci(task: Any, c: IntegralConfig) -> BuiltController[Any]:
    """Computed torque + the integral predictive law (a joint task)."""
    where, n = task.where("controller"), task.robot.nv
    with k.as_spec_error(where):
        hz = _horizons(c, n, where)
        h, rho = np.array([x.h for x in hz]), np.array([x.rho for x in hz])
        law = integral_predictive_law(h, rho, np.asarray(k.vector(where, "sigma", c.sigma, n)), n)
        band = np.asarray(k.vector(where, "integral_band", c.integral_band, n))
        ctrl = IntegralComputedTorque(task.robot, law, task.reference, _tau_limit(task), band)
    report = LawReport(MPCI_KIND, law.kp.tolist(), law.kd.tolist(), h.tolist(), rho.tolist())
    return BuiltController(ctrl, report)


def build_dob(task: Any, c: DobConfig) -> BuiltController[Any]:
    """Computed torque + the predictive law + the momentum observer (a joint task)."""
    where, n = task.where("controller"), task.robot.nv
    with k.as_spec_error(where):
        law, hz = predictive_gains(c, n, where)
        gain = np.asarray(k.vector(where, "observer_gain", c.observer_gain, n))
        ctrl = DisturbanceObserverComputedTorque(task.robot, law, task.reference, gain, _tau_limit(task))
    report = LawReport(DOB_KIND, law.kp.tolist(), law.kd.tolist(), [x.h for x in hz], [x.rho for x in hz])
    return BuiltController(ctrl, report)


def build_mpci_base(task: Any, c: IntegralConfig) -> BuiltController[Any]:
    """The base's I/O linearization of C with the integral predictive law on (x_c, y_c) (a base task)."""
    from mmpc.control.mobile_manipulator_robust import IntegralIOTracking

    law, band, report = integral_law(c, 2, task.where("controller"))
    with k.as_spec_error(task.where("controller")):
        return BuiltController(IntegralIOTracking(task.io_linearization(), law, task.reference, band), report)


CONTROLLERS.register(
    ControllerKind(
        MPCI_KIND,
        IntegralConfig,
        "computed torque + the predictive law with integral action",
        build_mpci,
        base=build_mpci_base,
    )
)
CONTROLLERS.register(
    ControllerKind(DOB_KIND, DobConfig, "computed torque + predictive law + momentum disturbance observer", build_dob)
)
