"""The native kernel: the fused computed-torque closed loop in C++ on Pinocchio's rnea/aba.

:func:`mmpc.sim.simulate` uses it, when it is built, for the loop :class:`mmpc.sim.fused_loop.FusedArm`
otherwise runs in Python (an arm, computed torque with a PD law on a set point; encoder noise and actuation
delay only here); the results are those of the general Python loop, bit for bit (tests/test_native.py). Its
step runs RNEA and ABA with one shared forward sweep when the controller's model is the plant's (shared_pass.hpp).
:class:`mmpc.base.DiffDriveModel` uses it for its reduced dynamics (M̄, V̄: one CRBA, one RNEA and the
products with S in one call) and for its whole integration step (:class:`BaseStep`);
:mod:`mmpc.sim.base_batch` for a batch of base runs on the closed-form dynamics (:class:`BaseBatchArgs`);
:class:`mmpc.control.ConstrainedMPC` for its step around the QP (:class:`CmpcStepArgs`, cmpc_step.hpp).
``pip install`` builds it (CMakeLists.txt, installed as ``mmpc/native/libmmpc_kernel.so``); a work tree without an
install builds it at run time with ``python -m mmpc.native.build``. The package's build is used first, the run-time
build otherwise; either is used only when its ABI, argument-struct sizes, Pinocchio version and (for the
package's build) sources match this module's (``mmpc_layout``). ``MMPC_NATIVE=0`` switches it off.

:class:`NativeRobot` copies a ``pin.Model`` into the kernel (revolute and prismatic joints about one axis,
nv = 1 each; continuous ones with nq = 2) and checks the copy against ``pin.rnea``, ``pin.aba`` and
``pin.crba`` at a random state; a model it cannot copy exactly gives ``None`` and Python runs.

Whenever the kernel is not used, one line on the ``mmpc.native`` logger says why, once per reason and process:
a warning when it is enabled but unavailable (not built, built for another ``pin``, a stale ABI), an info line
when ``MMPC_NATIVE=0`` switched it off or a model has a joint it does not copy. The ``mmpc`` command prints
them on stderr (``--quiet`` silences them); ``mmpc doctor`` prints :func:`status`.
"""

from mmpc.native.abi import (
    ABI_VERSION,
    BaseBatchArgs,
    BaseStepArgs,
    BaseTrackArgs,
    BatchArgs,
    CmpcStepArgs,
    FusedArgs,
    PlantStepArgs,
    ptr,
)
from mmpc.native.copy import BaseStep, NativeRobot, ReducedTerms
from mmpc.native.loader import LIBRARY, SKIPPED, enabled, installed, kernel_path, library, status

__all__ = [
    "ABI_VERSION",
    "LIBRARY",
    "SKIPPED",
    "BaseBatchArgs",
    "BaseStep",
    "BaseStepArgs",
    "BaseTrackArgs",
    "BatchArgs",
    "CmpcStepArgs",
    "FusedArgs",
    "NativeRobot",
    "PlantStepArgs",
    "ReducedTerms",
    "enabled",
    "installed",
    "kernel_path",
    "library",
    "ptr",
    "status",
]
