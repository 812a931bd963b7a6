"""The contact model of the generated MuJoCo scene, and the optional ``mujoco`` import.

``mujoco`` is an optional dependency (``pip install mmpc[mujoco]``); :func:`import_mujoco` imports it when a plant
is built and says how to install it when it is missing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from mmpc.errors import ParameterError

__all__ = ["ContactSettings", "import_mujoco"]


def import_mujoco() -> Any:
    """The ``mujoco`` module, or a :class:`~mmpc.errors.ParameterError` saying how to install it."""
    try:
        import mujoco
    except ImportError as exc:
        raise ParameterError(
            f"the MuJoCo plant needs the mujoco package ({exc}): pip install 'mmpc[mujoco]' (or pip install mujoco)"
        ) from None
    return mujoco


@dataclass(frozen=True)
class ContactSettings:
    """The contact model of the generated MuJoCo scene.

    Attributes:
        friction: sliding friction coefficient μ [-] between the wheels (any robot geometry but the casters) and
            the ground; the pair's coefficient is the larger of the two geoms', the ground's is set equal.
        timeconst: contact stiffness as a time constant [s] (MuJoCo ``solref[0]``; MuJoCo's default 0.02); it must
            be at least 2 dt to be resolved (MuJoCo clamps it otherwise).
        dampratio: contact damping ratio [-] (``solref[1]``, default 1: critical).
        cone: friction cone, ``"elliptic"`` (default) or ``"pyramidal"`` (MuJoCo's default).
        impratio: frictional-to-normal constraint impedance ratio [-] (MuJoCo's ``impratio``; > 1 reduces slip of
            the elliptic cone's soft friction, default 1).
    """

    friction: float = 1.0
    timeconst: float = 0.02
    dampratio: float = 1.0
    cone: str = "elliptic"
    impratio: float = 1.0

    def __post_init__(self) -> None:
        for name in ("friction", "timeconst", "dampratio", "impratio"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
                raise ParameterError(f"plant.{name} = {value!r} must be a finite number >= 0")
        if self.timeconst <= 0 or self.dampratio <= 0 or self.impratio <= 0:
            raise ParameterError("plant.contact timeconst, dampratio and impratio must be > 0")
        if self.cone not in ("elliptic", "pyramidal"):
            raise ParameterError(f"plant.contact.cone = {self.cone!r} is not 'elliptic' or 'pyramidal'")
