"""``pid``: independent-joint PID, no dynamics compensation (a joint task)."""

# ruff: noqa: RUF009  (schema.key() returns a dataclasses.field carrying the spec key)
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from mmpc.app.controllers import keys as k
from mmpc.app.registry import CONTROLLERS, BuiltController, ControllerKind, LawReport
from mmpc.app.schema import key
from mmpc.control.pid import PID
from mmpc.errors import SpecError

__all__ = ["PIDConfig", "build_pid"]


@dataclass(frozen=True)
class PIDConfig:
    kp: Any = key(k.KP)
    kd: Any = key(k.KD)
    ki: Any = key(k.KI, 0.0)


def build_pid(task: Any, c: PIDConfig) -> BuiltController[Any]:
    where, n = task.where("controller"), task.robot.nv
    for name in ("kp", "kd"):
        if getattr(c, name) is None:
            raise SpecError(f"{where} {name}: missing")
    with k.as_spec_error(where):
        ctrl = PID(
            np.asarray(k.vector(where, "kp", c.kp, n)),
            np.asarray(k.vector(where, "ki", c.ki, n)),
            np.asarray(k.vector(where, "kd", c.kd, n)),
            task.reference,
            n,
        )
    return BuiltController(ctrl, LawReport("pid", ctrl.kp.tolist(), ctrl.kd.tolist(), None, None))


CONTROLLERS.register(ControllerKind("pid", PIDConfig, "independent-joint PID", joint=build_pid))
