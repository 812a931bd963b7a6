"""Planning: geometry and references only (standoff point, references, inverse geometry, two-phase plan).

Nothing here imports a controller or a simulator; a :class:`Plan` is data the simulator runs.
"""

from mmpc.plan.configuration import CoordinateReference, joint_configuration, one_dof_joints, unwrapped_coordinates
from mmpc.plan.excitation import FourierExcitation
from mmpc.plan.ik import IKResult, dls_ik, thesis_arm_fk, thesis_arm_ik
from mmpc.plan.min_time import MinTimeReference, MinTimeSolution, min_time_reference
from mmpc.plan.plant_check import PlantCheck, check_on_plant
from mmpc.plan.retime import RetimedPath, SampledReference, load_samples, load_waypoints, retime_waypoints
from mmpc.plan.standoff import Standoff, standoff_point, standoff_point_as_printed
from mmpc.plan.time_scaled import TimeScaled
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
    "CoordinateReference",
    "DlsArmIK",
    "FourierExcitation",
    "IKResult",
    "JointSetpoint",
    "MinTimeReference",
    "MinTimeSolution",
    "PathLimits",
    "Phase",
    "Plan",
    "PlantCheck",
    "Reference",
    "RetimedPath",
    "RuckigLine",
    "RuckigProfile",
    "Sample",
    "SampledReference",
    "Standoff",
    "StraightLine",
    "SwitchCondition",
    "ThesisArmIK",
    "TimeScaled",
    "check_on_plant",
    "dls_ik",
    "joint_configuration",
    "load_samples",
    "load_waypoints",
    "min_time_reference",
    "one_dof_joints",
    "plan_two_phase",
    "retime_waypoints",
    "standoff_point",
    "standoff_point_as_printed",
    "target_in_arm_frame",
    "thesis_arm_fk",
    "thesis_arm_ik",
    "unwrapped_coordinates",
]
