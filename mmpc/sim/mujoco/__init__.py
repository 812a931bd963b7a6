"""A plant on an independent engine: MuJoCo, generated from the same Pinocchio model the controller uses.

One module per concept: :mod:`~mmpc.sim.mujoco.model` (the ``MjSpec`` generated from the Pinocchio model, the
scene's obstacles), :mod:`~mmpc.sim.mujoco.inertia` (idealized inertias balanced and reported),
:mod:`~mmpc.sim.mujoco.contact` (the contact settings), :mod:`~mmpc.sim.mujoco.stepper` (what the plants share),
:mod:`~mmpc.sim.mujoco.arm` (:class:`MujocoArmPlant`, a fixed-base robot, w = v), :mod:`~mmpc.sim.mujoco.base`
(:class:`MujocoBasePlant`, a differential drive with any arm standing on its wheels, w = eta) and
:mod:`~mmpc.sim.mujoco.contact_log` (its wheel-contact log: slip, normal forces, tilt).

Both plants offer the stepping capability :class:`~mmpc.sim.NativeSteppingPlant`: :func:`~mmpc.sim.simulate` hands
them the held torque and MuJoCo integrates one step with the same dt.

``mujoco`` is an optional dependency (``pip install mmpc[mujoco]``); it is imported when a plant is built.
"""

from mmpc.sim.mujoco.arm import MujocoArmPlant
from mmpc.sim.mujoco.base import MujocoBasePlant
from mmpc.sim.mujoco.contact import ContactSettings, import_mujoco
from mmpc.sim.mujoco.contact_log import WheelContactLog, WheelContactMetrics
from mmpc.sim.mujoco.inertia import InertiaChange, balance_inertias
from mmpc.sim.mujoco.model import mujoco_model, obstacle_geom_name, obstacle_geom_size

__all__ = [
    "ContactSettings",
    "InertiaChange",
    "MujocoArmPlant",
    "MujocoBasePlant",
    "WheelContactLog",
    "WheelContactMetrics",
    "balance_inertias",
    "import_mujoco",
    "mujoco_model",
    "obstacle_geom_name",
    "obstacle_geom_size",
]
