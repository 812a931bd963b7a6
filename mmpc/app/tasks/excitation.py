"""``[task] reference = "fourier"`` of a joint task: the windowed Fourier-series excitation
(:class:`mmpc.plan.excitation.FourierExcitation`) from q0 to q_goal, for identification (``mmpc identify``) and
adaptive control. Keys: ``excitation_time`` T [s], ``excitation_amplitude`` A_j [rad], ``excitation_period`` [s]
(default T / 2) and ``excitation_harmonics`` H (default 3)."""

from __future__ import annotations

from typing import Any

import numpy as np

from mmpc.app.controllers.keys import as_spec_error, vector
from mmpc.app.registry import REFERENCES, ReferenceKind
from mmpc.app.tasks.references import JointContext
from mmpc.errors import SpecError
from mmpc.plan.excitation import FourierExcitation

__all__: list[str] = []


def _joint_fourier(c: Any, q0: np.ndarray, q_goal: np.ndarray, where: str, ctx: JointContext) -> Any:
    for name in ("excitation_time", "excitation_amplitude"):
        if getattr(c, name) is None:
            raise SpecError(
                f"{where} {name}: missing (a fourier reference needs excitation_time, excitation_amplitude)"
            )
    t = float(c.excitation_time)
    amp = vector(where, "excitation_amplitude", c.excitation_amplitude, q0.size)
    period = t / 2.0 if c.excitation_period is None else float(c.excitation_period)
    with as_spec_error(where):
        return FourierExcitation(
            q0, q_goal, t, amp, period, 3 if c.excitation_harmonics is None else c.excitation_harmonics
        )


REFERENCES.register(
    ReferenceKind("fourier", "windowed Fourier-series excitation from q0 to q_goal", {"joint": _joint_fourier})
)
