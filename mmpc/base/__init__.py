"""Mobile bases: the :class:`MobileBase` protocol, the differential drive, and the registry of base kinds.

* :mod:`mmpc.base.protocol`: :class:`MobileBase` (S(q), Ṡ eta, reduced dynamics M̄, V̄, the torque map B̄,
  the planar pose, the plant interface and the native-step capability), :class:`ReducedDynamics`,
  :class:`BaseRates`;
* :mod:`mmpc.base.diff_drive`: :class:`DiffDriveModel` (thesis ch. 3), with the geometry read from the
  model by :mod:`mmpc.base.diff_drive_geometry` (:class:`DiffDriveGeometry`);
* :mod:`mmpc.base.omni`: :class:`OmniBase`, four mecanum wheels (x, y and yaw independent), its geometry
  :class:`OmniGeometry`;
* :mod:`mmpc.base.registry`: :data:`BASE_KINDS`, :func:`register_base_kind`, :func:`make_base`.
"""

from mmpc.base.diff_drive import DiffDriveModel, RollingResiduals, UnicycleVelocity
from mmpc.base.diff_drive_closed_form import ClosedFormDynamics
from mmpc.base.diff_drive_geometry import DiffDriveGeometry
from mmpc.base.omni import OMNI_WHEEL_JOINTS, OmniBase, OmniGeometry
from mmpc.base.protocol import BaseRates, MobileBase, PointOutput, ReducedDynamics
from mmpc.base.registry import BASE_KINDS, make_base, register_base_kind

__all__ = [
    "BASE_KINDS",
    "OMNI_WHEEL_JOINTS",
    "BaseRates",
    "ClosedFormDynamics",
    "DiffDriveGeometry",
    "DiffDriveModel",
    "MobileBase",
    "OmniBase",
    "OmniGeometry",
    "PointOutput",
    "ReducedDynamics",
    "RollingResiduals",
    "UnicycleVelocity",
    "make_base",
    "register_base_kind",
]
