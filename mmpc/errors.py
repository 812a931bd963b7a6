"""Typed errors of mmpc, all rooted at :class:`MmpcError`.

Every message is one line that names the offending file, key or value and the cause, so the CLI can print
it as is (exit code 2) and API users can catch one base class.
"""

from __future__ import annotations


def one_line(message: object) -> str:
    """``message`` folded into one line (runs of whitespace, newlines included, become one space): what a
    library below mmpc says (Pinocchio's multi-line URDF errors, a TOML decoder, yourdfpy) fits the CLI's line."""
    return " ".join(str(message).split())


class MmpcError(Exception):
    """Base class of every error mmpc raises on purpose; its message is folded into one line (:func:`one_line`)."""

    def __init__(self, *args: object) -> None:
        if args and isinstance(args[0], str):
            args = (one_line(args[0]), *args[1:])
        super().__init__(*args)


class RobotLoadError(MmpcError):
    """A robot description could not be loaded (bad URDF, missing mesh, unknown model name)."""


class SpecError(MmpcError):
    """An experiment spec (TOML) or a ``--set`` override is invalid."""


class ParameterError(MmpcError, ValueError):
    """A numeric parameter is outside its domain (h <= 0, rho < 0, unattainable (omega0, zeta), ...)."""


class PlanningError(MmpcError):
    """A task cannot be planned (target out of reach, standoff point on the start, infeasible limits)."""


class SingularityError(MmpcError):
    """A matrix the control law must invert is singular (e.g. the decoupling matrix of the base)."""


class SimulationError(MmpcError):
    """A closed-loop run failed; ``recording`` keeps the samples simulated up to the failure."""

    def __init__(self, message: str, recording: object | None = None) -> None:
        super().__init__(message)
        self.recording = recording


class ControllerError(SimulationError):
    """A controller misbehaved inside a closed loop: it raised, or returned a torque of the wrong shape or type,
    ``None``, NaN or inf. The message names the controller's class, the time and the problem."""


class DivergenceError(SimulationError):
    """The state became NaN/inf or left the allowed bound during a run."""


class RecordingError(MmpcError):
    """A recording file is truncated, corrupt, or does not belong to the robot it is used with."""


class RenderError(MmpcError):
    """An offline rendering (HTML export) failed: the meshcat server, or the recording/robot pair."""


class OutputError(MmpcError, OSError):
    """An output file or folder cannot be written (a directory in the way, no permission, disk full, ...)."""
