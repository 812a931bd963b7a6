"""Control laws, one per module; their public names, one import path each (``from mmpc.control import ...``).

The arm's laws are imported with the package; the base and constrained controllers (which load the QP solvers
and the base model) on first use of their name.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from mmpc.control.adaptive import (
    AdaptiveComputedTorque,
    ConsistencyProjection,
    body_parameters,
    end_effector_body,
    parameters_from_pseudo_inertia,
    pseudo_inertia,
    slotine_li_regressor,
)
from mmpc.control.computed_torque import ComputedTorque, SetpointPD
from mmpc.control.gains import (
    Gains,
    Horizon,
    SecondOrder,
    gains_from_horizon,
    gains_from_natural,
    horizon_from_gains,
    horizon_from_natural,
    lq_gains,
    natural_from_gains,
)
from mmpc.control.integral import (
    IntegralComputedTorque,
    IntegralGains,
    PIDLaw,
    integral_gains_from_horizon,
    integral_predictive_law,
    is_hurwitz_pid,
)
from mmpc.control.laws import PDGains, PDLaw, per_output
from mmpc.control.lq import lq_law
from mmpc.control.observer import DisturbanceObserverComputedTorque, MomentumObserver
from mmpc.control.pid import PID
from mmpc.control.predictive import horizons_from_natural, predictive_law
from mmpc.control.protocol import Controller

if TYPE_CHECKING:
    from mmpc.control.base_constrained import BaseConstrainedMPC
    from mmpc.control.base_tracking import IOTracking
    from mmpc.control.constrained import ConstrainedMPC
    from mmpc.control.io_linearization import IOLinearization
    from mmpc.control.mobile_manipulator import MobileManipulatorController
    from mmpc.control.mobile_manipulator_robust import IntegralIOTracking, RobustMobileManipulatorController
    from mmpc.control.pose_constrained import PoseConstrainedMPC
    from mmpc.control.pose_tracking import PoseTracking

#: Names imported on first use, and their modules.
_LAZY = {
    "BaseConstrainedMPC": "mmpc.control.base_constrained",
    "ConstrainedMPC": "mmpc.control.constrained",
    "IOLinearization": "mmpc.control.io_linearization",
    "IOTracking": "mmpc.control.base_tracking",
    "MobileManipulatorController": "mmpc.control.mobile_manipulator",
    "IntegralIOTracking": "mmpc.control.mobile_manipulator_robust",
    "RobustMobileManipulatorController": "mmpc.control.mobile_manipulator_robust",
    "PoseConstrainedMPC": "mmpc.control.pose_constrained",
    "PoseTracking": "mmpc.control.pose_tracking",
}

__all__ = [
    "PID",
    "AdaptiveComputedTorque",
    "BaseConstrainedMPC",
    "ComputedTorque",
    "ConsistencyProjection",
    "ConstrainedMPC",
    "Controller",
    "DisturbanceObserverComputedTorque",
    "Gains",
    "Horizon",
    "IOLinearization",
    "IOTracking",
    "IntegralComputedTorque",
    "IntegralGains",
    "IntegralIOTracking",
    "MobileManipulatorController",
    "MomentumObserver",
    "PDGains",
    "PDLaw",
    "PIDLaw",
    "PoseConstrainedMPC",
    "PoseTracking",
    "RobustMobileManipulatorController",
    "SecondOrder",
    "SetpointPD",
    "body_parameters",
    "end_effector_body",
    "gains_from_horizon",
    "gains_from_natural",
    "horizon_from_gains",
    "horizon_from_natural",
    "horizons_from_natural",
    "integral_gains_from_horizon",
    "integral_predictive_law",
    "is_hurwitz_pid",
    "lq_gains",
    "lq_law",
    "natural_from_gains",
    "parameters_from_pseudo_inertia",
    "per_output",
    "predictive_law",
    "pseudo_inertia",
    "slotine_li_regressor",
]


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'mmpc.control' has no attribute {name!r}")
    return getattr(importlib.import_module(module), name)
