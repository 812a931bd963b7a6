"""The built-in kinds: importing a module registers its kind (one line per module; order = docs order)."""

from mmpc.app.controllers import cmpc, custom, laws, pid, robust  # noqa: F401  (laws: fl-mpc, fl-lq, fl-pd)
from mmpc.app.tasks import base, joint, mobile_manipulator, references  # noqa: F401

__all__: list[str] = []
