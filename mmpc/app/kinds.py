"""The built-in kinds: importing a module registers its kind (one line per module; order = docs order)."""

# ruff: noqa: I001  (the imports' order is the registration order, hence the docs' order)
from mmpc.app.controllers import cmpc, custom, laws, pid, robust  # noqa: F401  (laws: fl-mpc, fl-lq, fl-pd)
from mmpc.app.controllers import adaptive  # noqa: F401  (fl-adaptive)
from mmpc.app.tasks import base, joint, mobile_manipulator, references  # noqa: F401
from mmpc.app.tasks import excitation  # noqa: F401  (reference 'fourier')

__all__: list[str] = []
