"""``mmpc doctor``: what this installation runs on, and the logging set-up of the ``mmpc`` command.

The report names the versions of mmpc, Pinocchio, numpy and Python, whether the native kernel is used and
why not (:func:`mmpc.native.status`), whether fl-cmpc's QP stage runs in it on DAQP's C API
(:func:`mmpc.native.daqp_c.status`), and which optional extras are importable.
"""

from __future__ import annotations

import importlib.util
import logging
import platform
import shutil
import sys
from importlib import metadata
from typing import NamedTuple

#: Optional extras: (import name, distribution, what it is for).
EXTRAS = (
    ("dask", "dask", "the Dask evaluator of the tuners (pip install 'mmpc[dask]')"),
    ("mujoco", "mujoco", "the MuJoCo plant and benchmarks (pip install 'mmpc[bench]')"),
    ("pydrake", "drake", "the Drake benchmarks (pip install 'mmpc[bench]')"),
    ("osqp", "osqp", "the second QP backend of the constrained MPC"),
)


class Line(NamedTuple):
    """One line of the report: a name and what was found."""

    name: str
    value: str


def _version(dist: str) -> str:
    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return "not installed"


def report() -> list[Line]:
    """The report's lines; imports only what it reports on."""
    import numpy as np
    import pinocchio as pin

    import mmpc
    from mmpc import native
    from mmpc.native import daqp_c

    lines = [
        Line("mmpc", mmpc.__version__),
        Line("pinocchio", pin.__version__),
        Line("numpy", np.__version__),
        Line("python", f"{platform.python_version()} ({sys.executable})"),
        Line("kernel", native.status()),
        Line("kernel qp", daqp_c.status()),
    ]
    for module, dist, purpose in EXTRAS:
        found = importlib.util.find_spec(module) is not None
        lines.append(Line(dist, f"{_version(dist)}: {purpose}" if found else f"not installed: {purpose}"))
    chromium = shutil.which("chromium")
    lines.append(Line("chromium", chromium or "not on PATH: the browser test is skipped (tools/ensure_chromium.sh)"))
    return lines


def run_doctor() -> int:
    """Print the report, one ``name  value`` line each; exit code 0."""
    lines = report()
    width = max(len(line.name) for line in lines)
    for line in lines:
        print(f"{line.name:<{width}}  {line.value}")
    return 0


def configure_logging(quiet: bool) -> None:
    """The ``mmpc`` command's logging: the library's lines (why the kernel is not used) on stderr, once each,
    as ``mmpc: ...``; ``quiet`` silences them."""
    logger = logging.getLogger("mmpc")
    for old in list(logger.handlers):
        if getattr(old, "_mmpc_cli", False):
            logger.removeHandler(old)
    handler: logging.Handler = logging.NullHandler() if quiet else logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("mmpc: %(message)s"))
    handler._mmpc_cli = True  # type: ignore[attr-defined]
    logger.addHandler(handler)
    logger.setLevel(logging.ERROR if quiet else logging.INFO)
    logger.propagate = False
