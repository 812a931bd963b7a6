"""What the figures and the renderer read of a run: a :class:`RunResult`.

The application's ``Result`` (``mmpc.app.experiment``) satisfies it; the library never imports the
application, so any object with these four fields (a frozen dataclass, a NamedTuple, ...) can be plotted.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Protocol

from mmpc.robot import Robot
from mmpc.sim.recording import Recording

__all__ = ["RunResult"]


class RunResult(Protocol):
    """A closed-loop run: its recording, the robot it ran on, its summary and the plot inputs (``extras``)."""

    @property
    def recording(self) -> Recording: ...

    @property
    def robot(self) -> Robot: ...

    @property
    def summary(self) -> Mapping[str, Any]:
        """The metrics ``mmpc run --json`` prints (``task.kind`` picks the figure set)."""
        ...

    @property
    def extras(self) -> Mapping[str, Any]:
        """Plot and render inputs (plans, markers, goals, ...)."""
        ...
