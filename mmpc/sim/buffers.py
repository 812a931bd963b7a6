"""What every closed loop fills: the preallocated recording, row by row or block by block, and the message it
stops with when the state diverges."""

from __future__ import annotations

from typing import Any, NamedTuple, Protocol

import numpy as np

from mmpc.sim.integrators import PlantRates
from mmpc.sim.recording import Recording

__all__ = ["OUTPUTS", "OutputWidths", "Progress", "RecordBuffers", "divergence_message"]

#: The controller's optional output arrays the recording keeps (mmpc.control.protocol).
OUTPUTS = ("y", "y_ref", "v_ref", "a_cmd")


class Progress(Protocol):
    """A progress bar (tqdm's): ``update(n)`` after n more integration steps, ``close()`` at the end."""

    def update(self, n: int) -> object: ...

    def close(self) -> object: ...


class OutputWidths(NamedTuple):
    """Sizes of the controller's output arrays (0: the controller has none)."""

    y: int
    y_ref: int
    v_ref: int
    a_cmd: int

    @classmethod
    def of(cls, controller: object) -> OutputWidths:
        """The sizes of ``controller``'s ``y``, ``y_ref``, ``v_ref``, ``a_cmd``."""
        return cls(*(int(np.size(getattr(controller, name, np.zeros(0)))) for name in OUTPUTS))


def divergence_message(t: float, w: np.ndarray, max_speed: float, k: int) -> str:
    """The :class:`~mmpc.errors.DivergenceError` message of a run that left the bound at ``t`` [s] with ``k``
    samples recorded."""
    return (
        f"simulation diverged at t = {t:.4g} s (|w| = {np.abs(w).max():.3g} > "
        f"{max_speed:g} or NaN/inf); the recording keeps the {k} samples before it"
    )


class RecordBuffers:
    """Preallocated recording arrays, filled row by row (general loop) or block by block (fused loops).

    The float arrays are views of one allocation: one allocation and, above 4 MiB, transparent huge pages
    (numpy asks for them) instead of ten allocations first touched 4 KiB at a time (allocating and touching
    ten 480 kB arrays took 1.7 ms here, one 4.8 MB array 0.3 ms).

    Args:
        n: samples.
        nq, nw, nu: sizes of q, w and tau.
        controller: the run's controller (its output arrays give the widths of ``y`` .. ``a_cmd``).
    """

    t: np.ndarray
    q: np.ndarray
    w: np.ndarray
    a: np.ndarray
    tau: np.ndarray
    y: np.ndarray
    y_ref: np.ndarray
    v_ref: np.ndarray
    a_cmd: np.ndarray
    phase: np.ndarray

    def __init__(self, n: int, nq: int, nw: int, nu: int, controller: object) -> None:
        self.widths = OutputWidths.of(controller)
        self.ny, self.nyr, self.nvr, self.na = self.widths
        widths = {"t": 1, "q": nq, "w": nw, "a": nw, "tau": nu, "y": self.ny, "y_ref": self.nyr}
        widths |= {"v_ref": self.nvr, "a_cmd": self.na}
        arena = np.empty(n * sum(widths.values()))
        start = 0
        for name, width in widths.items():
            view = arena[start : start + n * width]
            setattr(self, name, view if name == "t" else view.reshape(n, width))
            start += n * width
        self.v_ref[:] = 0.0  # the fused loop leaves it untouched (a set point)
        self.phase = np.zeros(n, dtype=np.int16)
        # (buffer, attribute) of the controller's outputs to copy at every recorded sample
        self._rows = [(getattr(self, name), name) for name, width in zip(OUTPUTS, self.widths, strict=True) if width]
        self._has_phase = hasattr(controller, "phase")

    def controller_row(self, k: int, controller: object) -> None:
        """Copy the controller's outputs (and ``phase``) into sample ``k``."""
        for buf, name in self._rows:
            buf[k] = getattr(controller, name)
        if self._has_phase:
            self.phase[k] = getattr(controller, "phase", 0)

    def final_sample(
        self,
        k: int,
        t_end: float,
        q: np.ndarray,
        w: np.ndarray,
        tau_end: np.ndarray,
        rates: PlantRates,
        controller: object,
        phase_names: tuple[str, ...],
        meta: dict[str, Any],
    ) -> Recording:
        """The state at t_end [s] with the torque commanded there as sample ``k``, then the recording."""
        self.t[k] = t_end
        self.q[k] = q
        self.w[k] = w
        self.a[k] = rates(q, w, tau_end)[1]
        self.tau[k] = tau_end
        self.controller_row(k, controller)
        return self.recording(k + 1, phase_names, meta)

    def recording(self, n: int, phase_names: tuple[str, ...], metadata: dict[str, Any]) -> Recording:
        """The first ``n`` samples as a :class:`~mmpc.sim.Recording`."""

        def rows(x: np.ndarray) -> np.ndarray:  # a full buffer is handed over, not copied (~2 us per page)
            return x if n == x.shape[0] else x[:n].copy()

        return Recording(
            t=rows(self.t),
            q=rows(self.q),
            w=rows(self.w),
            a=rows(self.a),
            tau=rows(self.tau),
            y=rows(self.y),
            y_ref=rows(self.y_ref),
            v_ref=rows(self.v_ref),
            a_cmd=rows(self.a_cmd),
            phase=rows(self.phase),
            phase_names=phase_names,
            metadata=metadata,
        )
