"""A recorded closed-loop run, saved and loaded losslessly as ``.npz``.

Arrays have one row per recorded sample (time ``t`` [s]); ``q`` is the configuration (nq), ``w`` the
plant's velocity-like state (joint velocities, or wheel rates for a nonholonomic base), ``a`` its time
derivative, ``tau`` the applied actuation, ``y``/``y_ref``/``v_ref`` the controlled outputs with their
reference, ``a_cmd`` the synthetic control (thesis eq. 2.28; zero columns when the controller has none), and
``phase`` the index into ``phase_names``. ``metadata`` is JSON-serialisable (robot, spec, versions, plan).
"""

from __future__ import annotations

import json
import os
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from mmpc.atomic import write_atomically
from mmpc.errors import RecordingError

ARRAYS = ("t", "q", "w", "a", "tau", "y", "y_ref", "v_ref", "a_cmd", "phase")
FORMAT_VERSION = 1


@dataclass(frozen=True)
class Recording:
    """One run. Build it with :func:`mmpc.sim.simulate`; save with :meth:`save`, read with :func:`load`."""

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
    phase_names: tuple[str, ...] = ("run",)
    metadata: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        n = self.t.shape[0]
        for name in ARRAYS[1:]:
            arr = getattr(self, name)
            if arr.shape[0] != n:
                raise RecordingError(f"recording array '{name}' has {arr.shape[0]} rows, 't' has {n}")

    def __len__(self) -> int:
        return int(self.t.shape[0])

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0]) if len(self) else 0.0

    def truncated(self, n: int) -> Recording:
        """The first ``n`` samples (used to keep what was simulated before a failure)."""
        kw = {name: getattr(self, name)[:n] for name in ARRAYS}
        return Recording(**kw, phase_names=self.phase_names, metadata=self.metadata)

    def phase_intervals(self) -> list[dict[str, float | str]]:
        """[{name, t_start, t_end}] for each contiguous run of one phase."""
        out: list[dict[str, float | str]] = []
        if not len(self):
            return out
        change = np.flatnonzero(np.diff(self.phase)) + 1
        starts = np.concatenate([[0], change])
        ends = np.concatenate([change, [len(self)]])
        for s, e in zip(starts, ends, strict=True):
            out.append(
                {
                    "name": self.phase_names[int(self.phase[s])],
                    "t_start": float(self.t[s]),
                    "t_end": float(self.t[e - 1]),
                }
            )
        return out

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the recording to ``path`` (``.npz``) atomically (:func:`mmpc.atomic.write_atomically`).

        Raises:
            MmpcError: ``path`` cannot be written (a directory, permission denied, ...); nothing is left behind.
        """
        path = Path(path)
        arrays = {name: getattr(self, name) for name in ARRAYS}
        header = {"format": FORMAT_VERSION, "phase_names": list(self.phase_names), "metadata": self.metadata}
        arrays["header"] = np.frombuffer(json.dumps(header).encode(), dtype=np.uint8)
        write_atomically(path, lambda fh: np.savez_compressed(fh, **arrays), "the recording")
        return path


def load(path: str | os.PathLike[str]) -> Recording:
    """Read a recording written by :meth:`Recording.save`.

    Raises:
        RecordingError: the file is missing, truncated, corrupt, or not an mmpc recording.
    """
    path = Path(path)
    if not path.is_file():
        raise RecordingError(f"{path}: no such recording file")
    if not zipfile.is_zipfile(path):
        raise RecordingError(f"{path}: truncated or corrupt recording (not an .npz archive)")
    try:
        with np.load(path, allow_pickle=False) as npz:
            missing = [name for name in (*ARRAYS, "header") if name not in npz.files]
            if missing:
                raise RecordingError(f"{path}: not an mmpc recording (missing {', '.join(missing)})")
            arrays = {name: npz[name] for name in ARRAYS}
            header = json.loads(bytes(npz["header"]).decode())
    except RecordingError:
        raise
    except (zipfile.BadZipFile, OSError, ValueError, EOFError, KeyError) as exc:
        raise RecordingError(f"{path}: truncated or corrupt recording ({exc})") from None
    if header.get("format") != FORMAT_VERSION:
        raise RecordingError(f"{path}: recording format {header.get('format')} is not {FORMAT_VERSION}")
    try:
        return Recording(**arrays, phase_names=tuple(header["phase_names"]), metadata=header["metadata"])
    except (KeyError, TypeError) as exc:
        raise RecordingError(f"{path}: corrupt recording header ({exc})") from None
