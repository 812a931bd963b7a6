"""``fl-mpc``, ``fl-lq``, ``fl-pd``: computed torque (a joint task) or the I/O linearization of C (a base task)
with an outer double-integrator law: the thesis's predictive law (gains from omega0+zeta, h+rho, or kp+kd), LQ
(``r``, ``q_pos``, ``q_vel``), or given ``kp``, ``kd``."""

# ruff: noqa: RUF009  (schema.key() returns a dataclasses.field carrying the spec key)
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from mmpc.app.controllers import keys as k
from mmpc.app.registry import (
    CONTROLLERS,
    BaseBuilder,
    BaseController,
    Builder,
    BuiltController,
    ControllerKind,
    LawReport,
    law_of,
)
from mmpc.app.schema import NUM_OR_VEC, Field, key, nonneg, positive
from mmpc.control.computed_torque import ComputedTorque
from mmpc.control.gains import Horizon
from mmpc.control.laws import PDLaw
from mmpc.control.lq import lq_law
from mmpc.control.predictive import EffortOn, horizons_from_natural, predictive_law
from mmpc.errors import SpecError

__all__ = ["LQConfig", "PDConfig", "PredictiveConfig", "base_builder", "joint_builder", "predictive_gains"]


@dataclass(frozen=True)
class PredictiveConfig:
    """``fl-mpc``: exactly one of omega0+zeta (eq. 2.41–2.44 / 2.90–2.91), h+rho (eq. 2.38 / 2.85), kp+kd."""

    cost: str = key(k.COST, "velocity")
    effort_on: EffortOn = key(k.EFFORT_ON, "tracking")
    omega0: Any = key(k.OMEGA0)
    zeta: Any = key(k.ZETA)
    h: Any = key(k.H)
    rho: Any = key(k.RHO)
    kp: Any = key(k.KP)
    kd: Any = key(k.KD)

    def check(self, where: str) -> None:
        """At load time: one gain pair, complete."""
        pairs = [("omega0", "zeta"), ("h", "rho"), ("kp", "kd")]
        given = [p for p in pairs if getattr(self, p[0]) is not None or getattr(self, p[1]) is not None]
        if len(given) != 1:
            raise SpecError(f"{where} give exactly one of omega0+zeta, h+rho, kp+kd (got {given or 'none'})")
        a, b = given[0]
        if getattr(self, a) is None or getattr(self, b) is None:
            raise SpecError(f"{where} '{a}' and '{b}' go together")


def predictive_gains(c: PredictiveConfig, n: int, where: str) -> tuple[PDLaw, list[Horizon]]:
    """The predictive law of ``c`` for ``n`` outputs, and its (h, ρ) per output."""
    if c.omega0 is not None:
        hz = horizons_from_natural(
            np.asarray(k.vector(where, "omega0", c.omega0, n)),
            np.asarray(k.vector(where, "zeta", c.zeta, n)),
            c.cost,
            n,
        )
    elif c.h is not None:
        hz = [
            Horizon(a, b) for a, b in zip(k.vector(where, "h", c.h, n), k.vector(where, "rho", c.rho, n), strict=True)
        ]
    else:
        kp, kd = np.asarray(k.vector(where, "kp", c.kp, n)), np.asarray(k.vector(where, "kd", c.kd, n))
        found = k.horizons_of(kp, kd, c.cost)
        if any(x is None for x in found):
            raise SpecError(
                f"{where}: kp={kp.tolist()}, kd={kd.tolist()} are not gains of "
                f"the '{c.cost}' predictive law (eq. 4.11 has no h > 0, rho >= 0)"
            )
        hz = [x for x in found if x is not None]
    h, rho = np.array([x.h for x in hz]), np.array([x.rho for x in hz])
    return predictive_law(h, rho, c.cost, n, c.effort_on), hz


def _wrapped(where: str, make: Any) -> Any:
    with k.as_spec_error(where):
        return make()


def predictive_law_of(c: PredictiveConfig, n: int, where: str) -> tuple[PDLaw, LawReport]:
    law, hz = _wrapped(where, lambda: predictive_gains(c, n, where))
    return law, LawReport("fl-mpc", law.kp.tolist(), law.kd.tolist(), [x.h for x in hz], [x.rho for x in hz])


def _report(kind: str, law: PDLaw, cost: str = "velocity") -> LawReport:
    hz = k.horizons_of(law.kp, law.kd, cost)
    return LawReport(
        kind, law.kp.tolist(), law.kd.tolist(), [x.h if x else None for x in hz], [x.rho if x else None for x in hz]
    )


@dataclass(frozen=True)
class LQConfig:
    """``fl-lq``: the LQ law of eq. 2.49–2.53."""

    r: Any = key(Field(NUM_OR_VEC, "LQ input weight R (eq. 2.49)", check=positive))
    q_pos: Any = key(Field(NUM_OR_VEC, "LQ state weight on the error (default 1)", check=positive), 1.0)
    q_vel: Any = key(
        Field(NUM_OR_VEC, "LQ state weight on the error rate (default 0, as the thesis's gains)", check=nonneg), 0.0
    )


def lq_law_of(c: LQConfig, n: int, where: str) -> tuple[PDLaw, LawReport]:
    if c.r is None:
        raise SpecError(f"{where} r: missing (the LQ input weight R of eq. 2.49)")
    law = _wrapped(
        where,
        lambda: lq_law(
            np.asarray(k.vector(where, "q_pos", c.q_pos, n)),
            np.asarray(k.vector(where, "q_vel", c.q_vel, n)),
            np.asarray(k.vector(where, "r", c.r, n)),
            n,
        ),
    )
    return law, _report("fl-lq", law)


@dataclass(frozen=True)
class PDConfig:
    """``fl-pd``: given gains."""

    kp: Any = key(k.KP)
    kd: Any = key(k.KD)


def pd_law_of(c: PDConfig, n: int, where: str) -> tuple[PDLaw, LawReport]:
    for name in ("kp", "kd"):
        if getattr(c, name) is None:
            raise SpecError(f"{where} {name}: missing")
    law = _wrapped(where, lambda: PDLaw.create(k.vector(where, "kp", c.kp, n), k.vector(where, "kd", c.kd, n), n))
    return law, _report("fl-pd", law)


def joint_builder(kind: str) -> Builder:
    """Computed torque (eq. 2.28) with the kind's outer law."""

    def build(task: Any, config: Any) -> BuiltController[Any]:
        law, report = law_of(kind, config, task.robot.nv, task.where("controller"))
        return BuiltController(ComputedTorque(task.robot, law, task.reference), report)

    return build


def base_builder(kind: str) -> BaseBuilder:
    """The I/O linearization of C (eq. 3.30–3.37) with the kind's outer law on (x_c, y_c)."""

    def build(task: Any, config: Any) -> BuiltController[BaseController]:
        from mmpc.control.base_tracking import IOTracking
        from mmpc.control.pose_tracking import PoseTracking

        io = task.io_linearization()
        law, report = law_of(kind, config, 2, task.where("controller"))
        if io.base.n_drive == 3:  # a holonomic base (omni): C and the heading (held at theta0)
            return BuiltController(PoseTracking(io, law, task.reference), report)
        return BuiltController(IOTracking(io, law, task.reference), report)

    return build


for _name, _config, _doc, _law in (
    ("fl-mpc", PredictiveConfig, "computed torque + the thesis's predictive law", predictive_law_of),
    ("fl-lq", LQConfig, "computed torque + LQ", lq_law_of),
    ("fl-pd", PDConfig, "computed torque + PD", pd_law_of),
):
    CONTROLLERS.register(
        ControllerKind(_name, _config, _doc, joint=joint_builder(_name), base=base_builder(_name), law=_law)
    )
