"""``fl-adaptive``: Slotine–Li adaptive computed torque with the chosen bodies' inertial parameters adapted online
(:mod:`mmpc.control.adaptive`, docs/beyond.md).

Keys: ``omega0`` (Λ = k_s = ω0: the critically damped loop at ω0) or ``lam`` + ``k_s`` [1/s]; ``gamma`` (the
adaptation rate, Γ = γ W⁻¹); ``bodies`` (joint names whose bodies are adapted; default: the one carrying the end
effector, where the payload sits); ``length`` [m] (the projection metric's body size). The torque is saturated at
``sim.tau_limit`` when the spec sets it, and the adaptation paused while it saturates.
"""

# ruff: noqa: RUF009  (schema.key() returns a dataclasses.field carrying the spec key)
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from mmpc.app.controllers import keys as k
from mmpc.app.registry import CONTROLLERS, BuiltController, ControllerKind, LawReport
from mmpc.app.schema import NUM, NUM_OR_VEC, VEC, Field, key, nonneg, positive
from mmpc.control.adaptive import AdaptiveComputedTorque
from mmpc.errors import SpecError

__all__ = ["ADAPTIVE_KIND", "AdaptiveConfig", "adaptive_gains", "build_adaptive"]

ADAPTIVE_KIND = "fl-adaptive"

LAM = Field(NUM_OR_VEC, "fl-adaptive: Λ [1/s] of s = ė + Λ e (with `k_s`)", check=positive)
K_S = Field(NUM_OR_VEC, "fl-adaptive: K [1/s] of K_D = K^½ M(q) K^½ (with `lam`)", check=positive)
GAMMA = Field(NUM, "fl-adaptive: adaptation rate γ (Γ = γ W⁻¹, docs/beyond.md)", check=nonneg)
BODIES = Field(VEC, "fl-adaptive: joints whose bodies are adapted (default: the end effector's)", names=True)
LENGTH = Field(NUM, "fl-adaptive: body size ℓ [m] of the consistency projection's metric", check=positive)


@dataclass(frozen=True)
class AdaptiveConfig:
    """``fl-adaptive``: exactly one of omega0, lam+k_s; gamma, bodies, length."""

    omega0: Any = key(k.OMEGA0)
    lam: Any = key(LAM)
    k_s: Any = key(K_S)
    gamma: Any = key(GAMMA, 10.0)
    bodies: Any = key(BODIES)
    length: Any = key(LENGTH, 0.1)

    def check(self, where: str) -> None:
        """At load time: omega0 alone, or lam and k_s together."""
        pair = self.lam is not None or self.k_s is not None
        if (self.omega0 is None) == (not pair):
            raise SpecError(f"{where} give exactly one of omega0, lam+k_s")
        if pair and (self.lam is None or self.k_s is None):
            raise SpecError(f"{where} 'lam' and 'k_s' go together")


def _joint_ids(task: Any, names: Any, where: str) -> list[int] | None:
    if names is None:
        return None
    model = task.robot.model
    if not names or len(set(names)) != len(names):
        raise SpecError(f"{where} bodies: {list(names)} must be distinct joint names, at least one")
    ids = []
    for name in names:
        if not model.existJointName(name):
            known = [str(model.names[j]) for j in range(1, model.njoints)]
            raise SpecError(f"{where} bodies: joint '{name}' does not exist (joints: {', '.join(known)})")
        ids.append(int(model.getJointId(name)))
    return ids


def _slopes(c: AdaptiveConfig, n: int, where: str) -> tuple[np.ndarray, np.ndarray]:
    if c.omega0 is not None:
        w = np.asarray(k.vector(where, "omega0", c.omega0, n))
        return w, w.copy()
    return np.asarray(k.vector(where, "lam", c.lam, n)), np.asarray(k.vector(where, "k_s", c.k_s, n))


def adaptive_gains(c: AdaptiveConfig, n: int, where: str) -> tuple[list[float], list[float]]:
    """The nominal loop's (kp, kd) = (Λ k_s, Λ + k_s) per joint (the comparables' PD rows run them)."""
    lam, k_s = _slopes(c, n, where)
    return (lam * k_s).tolist(), (lam + k_s).tolist()


def build_adaptive(task: Any, c: AdaptiveConfig) -> BuiltController[Any]:
    """Slotine–Li adaptive computed torque (a joint task)."""
    where, n = task.where("controller"), task.robot.nv
    with k.as_spec_error(where):
        lam, k_s = _slopes(c, n, where)
        lim = task.settings.tau_limit
        ctrl = AdaptiveComputedTorque(
            task.robot,
            task.reference,
            lam,
            k_s,
            float(c.gamma),
            _joint_ids(task, c.bodies, where),
            float(c.length),
            None if lim is None else np.asarray(lim, dtype=float),
        )
    report = LawReport(ADAPTIVE_KIND, (lam * k_s).tolist(), (lam + k_s).tolist(), None, None)
    return BuiltController(ctrl, report)


CONTROLLERS.register(
    ControllerKind(
        ADAPTIVE_KIND, AdaptiveConfig, "Slotine-Li adaptive computed torque (payload adapted)", build_adaptive
    )
)
