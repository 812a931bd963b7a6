"""Planning: geometry and references only (standoff point, references, inverse geometry, two-phase plan).

Nothing here imports a controller or a simulator; a :class:`Plan` is data the simulator runs.
"""

from mmpc.plan.excitation import FourierExcitation
from mmpc.plan.ik import IKResult, dls_ik, thesis_arm_fk, thesis_arm_ik
from mmpc.plan.standoff import Standoff, standoff_point, standoff_point_as_printed
from mmpc.plan.trajectory import (
    ClampedReference,
    JointSetpoint,
    Reference,
    RuckigLine,
    RuckigProfile,
    Sample,
    StraightLine,
)
from mmpc.plan.two_phase import (
    THESIS_ARM_LENGTHS,
    THESIS_MOUNT_HEIGHT,
    THESIS_WRIST_GOAL,
    ArmIK,
    DlsArmIK,
    PathLimits,
    Phase,
    Plan,
    SwitchCondition,
    ThesisArmIK,
    plan_two_phase,
    target_in_arm_frame,
)

__all__ = [
    "THESIS_ARM_LENGTHS",
    "THESIS_MOUNT_HEIGHT",
    "THESIS_WRIST_GOAL",
    "ArmIK",
    "ClampedReference",
    "DlsArmIK",
    "FourierExcitation",
    "IKResult",
    "JointSetpoint",
    "PathLimits",
    "Phase",
    "Plan",
    "Reference",
    "RuckigLine",
    "RuckigProfile",
    "Sample",
    "Standoff",
    "StraightLine",
    "SwitchCondition",
    "ThesisArmIK",
    "dls_ik",
    "plan_two_phase",
    "standoff_point",
    "standoff_point_as_printed",
    "target_in_arm_frame",
    "thesis_arm_fk",
    "thesis_arm_ik",
]
