"""The mobile-manipulator task's controllers that survive model error (issue #18): ``[base_controller] kind =
"fl-mpci"`` (the base's I/O linearization with the integral predictive law) and ``[controller] kind = "fl-dob"``
(the arm's computed torque with the momentum observer), on the thesis's decoupled models
(:mod:`mmpc.control.mobile_manipulator_robust`). Either may be combined with the other section's plain law."""

from __future__ import annotations

from typing import Any

import numpy as np

from mmpc.app.controllers import keys as k
from mmpc.app.controllers.laws import predictive_gains
from mmpc.app.controllers.robust import DOB_KIND, MPCI_KIND, integral_law
from mmpc.app.registry import LawReport, law_of
from mmpc.app.spec import Spec
from mmpc.app.tasks.mm_bases import base_kind, make_tracker
from mmpc.control.base_tracking import IOTracking
from mmpc.control.io_linearization import IOLinearization
from mmpc.control.mobile_manipulator_robust import IntegralIOTracking, RobustMobileManipulatorController
from mmpc.errors import SpecError
from mmpc.plan.two_phase import Plan
from mmpc.robot import Robot

__all__ = ["build_robust_mm", "uses_robust_kinds"]

#: kind -> the sections of a mobile-manipulator spec it is offered in here
_OFFERED = {MPCI_KIND: ("base_controller",), DOB_KIND: ("controller",)}


def uses_robust_kinds(spec: Spec) -> bool:
    """Whether the spec's arm or base law is one of the model-error kinds (fl-dob, fl-mpci)."""
    kinds = [spec.controller.kind, spec.base_controller.kind if spec.base_controller else None]
    return any(x in _OFFERED for x in kinds)


def _check(spec: Spec, section: str, kind: str) -> None:
    if kind in _OFFERED and section not in _OFFERED[kind]:
        offered = ", ".join(f"[{s}]" for s in _OFFERED[kind])
        raise SpecError(f"{spec.where(section)} kind: '{kind}' is offered in a mobile manipulator's {offered} only")


def build_robust_mm(
    spec: Spec,
    plant: Any,
    io: IOLinearization,
    plan: Plan,
    q0: np.ndarray,
    arm_robot: Robot | None,
    n_arm: int,
    tau_limit: Any = None,
    heading: float = 0.0,
) -> tuple[RobustMobileManipulatorController, LawReport, LawReport]:
    """The controller of a spec whose base is ``fl-mpci`` and/or whose arm is ``fl-dob`` (saturating at
    ``tau_limit``, the simulator's ``sim.tau_limit``), and the two reports. The arm's observer runs on any base kind
    (the base's plain law through :func:`~mmpc.app.tasks.mm_bases.make_tracker`, ``heading`` [rad] the heading an
    omnidirectional base holds); the base's integral law is the differential drive's (C's two outputs)."""
    b, c = spec.base_controller, spec.controller
    assert b is not None  # checked by the caller
    _check(spec, "base_controller", b.kind)
    _check(spec, "controller", c.kind)
    if b.kind == MPCI_KIND and base_kind(spec) != "diff_drive":
        raise spec.error(
            "base_controller",
            "kind",
            f"'{MPCI_KIND}' runs on a differential drive's I/O linearization of C, not on a '{base_kind(spec)}' base "
            "(use fl-mpc / pd there; the arm's fl-dob runs on every base)",
        )
    if arm_robot is None:
        raise spec.error("controller", "model", "fl-dob / fl-mpci run on the decoupled models (model = 'decoupled')")
    ref = plan.phases[0].reference
    where_b = spec.where("base_controller")
    if b.kind == MPCI_KIND:
        law, band, base_report = integral_law(b.config, 2, where_b)
        with k.as_spec_error(where_b):
            base: IOTracking = IntegralIOTracking(io, law, ref, band)
    else:
        base_law, base_report = law_of(b.kind, b.config, 2, where_b)
        base = make_tracker(spec, io, base_law, ref, heading)
    where_a = spec.where("controller")
    gain = None
    if c.kind == DOB_KIND:
        with k.as_spec_error(where_a):
            arm_law, hz = predictive_gains(c.config, n_arm, where_a)
        gain = np.asarray(k.vector(where_a, "observer_gain", c.config.observer_gain, n_arm))
        arm_report = LawReport(
            DOB_KIND, arm_law.kp.tolist(), arm_law.kd.tolist(), [x.h for x in hz], [x.rho for x in hz]
        )
    else:
        arm_law, arm_report = law_of(c.kind, c.config, n_arm, where_a)
    with k.as_spec_error(where_a):
        ctrl = RobustMobileManipulatorController(
            plant, base, arm_law, plan, q0, arm_robot, spec.task.mode, gain, tau_limit
        )
    return ctrl, base_report, arm_report
