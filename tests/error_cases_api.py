"""The API half of the bad-input catalogue of tests/test_errors_doc.py: one :class:`ApiCase` per mistake made
through the Python API."""

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from error_cases import ROOT

from mmpc import errors
from mmpc.errors import MmpcError


def _arm():
    from mmpc import load_robot

    return load_robot(ROOT / "urdf/planar_2dof.urdf", load_visuals=False)


def _simulate_nan(ws: Path) -> object:
    from mmpc.control.computed_torque import ComputedTorque
    from mmpc.control.laws import PDLaw
    from mmpc.plan.trajectory import JointSetpoint
    from mmpc.sim import ArmPlant, SimSettings, simulate

    arm = _arm()
    ctrl = ComputedTorque(arm, PDLaw.create(16.0, 8.0, 2), JointSetpoint(np.zeros(2)))
    return simulate(ArmPlant(arm), ctrl, np.array([np.nan, 0.0]), np.zeros(2), SimSettings(duration=0.1))


def _io_singular(ws: Path) -> object:
    from mmpc import load_robot
    from mmpc.base import DiffDriveModel
    from mmpc.control.io_linearization import IOLinearization

    return IOLinearization(DiffDriveModel(load_robot(ROOT / "urdf/ddmr.urdf", "planar")), 0.0, 0.0)


def _lazy(module: str, name: str) -> Callable[..., object]:
    def call(*args: object, **kwargs: object) -> object:
        import importlib

        return getattr(importlib.import_module(module), name)(*args, **kwargs)

    return call


@dataclass(frozen=True)
class ApiCase:
    """A mistake made through the Python API: ``call`` is what the table shows."""

    id: str
    title: str
    call: str
    fn: Callable[[Path], object]
    error: type[MmpcError]
    expect: str


API_CASES = [
    ApiCase(
        "api-load-robot",
        "malformed URDF XML",
        "load_robot('<tmp>/malformed.urdf')",
        lambda ws: _lazy("mmpc.robot", "load_robot")(ws / "malformed.urdf"),
        errors.RobotLoadError,
        "malformed XML",
    ),
    ApiCase(
        "api-load-robot-missing-mesh",
        "a missing mesh, with visuals (a dynamics-only load, and so `mmpc run`, needs no meshes)",
        "load_robot('<tmp>/missing_mesh.urdf')",
        lambda ws: _lazy("mmpc.robot", "load_robot")(ws / "missing_mesh.urdf"),
        errors.RobotLoadError,
        "mesh 'meshes/forearm.stl' not found",
    ),
    ApiCase(
        "api-h-zero",
        "h <= 0",
        "gains_from_horizon(h=0.0, rho=0.1, cost='velocity')",
        lambda ws: _lazy("mmpc.control.gains", "gains_from_horizon")(0.0, 0.1, "velocity"),
        errors.ParameterError,
        "h=0.0",
    ),
    ApiCase(
        "api-rho-negative",
        "rho < 0",
        "predictive_law(h=0.2, rho=-0.1, cost='effort', n=2)",
        lambda ws: _lazy("mmpc.control.predictive", "predictive_law")(0.2, -0.1, "effort", 2),
        errors.ParameterError,
        "rho=-0.1",
    ),
    ApiCase(
        "api-zeta",
        "unattainable (omega0, zeta)",
        "horizon_from_natural(omega0=4.0, zeta=0.5, cost='velocity')",
        lambda ws: _lazy("mmpc.control.gains", "horizon_from_natural")(4.0, 0.5, "velocity"),
        errors.ParameterError,
        "zeta=0.5",
    ),
    ApiCase(
        "api-period",
        "a control period that is not a multiple of dt",
        "SimSettings(dt=1e-3, control_period=1.5e-3)",
        lambda ws: _lazy("mmpc.sim", "SimSettings")(dt=1e-3, control_period=1.5e-3),
        errors.ParameterError,
        "not a multiple",
    ),
    ApiCase(
        "api-tau-limit",
        "torque limit <= 0",
        "SimSettings(tau_limit=0.0)",
        lambda ws: _lazy("mmpc.sim", "SimSettings")(tau_limit=0.0),
        errors.ParameterError,
        "tau_limit",
    ),
    ApiCase(
        "api-nan-state",
        "NaN in the initial state",
        "simulate(ArmPlant(arm), controller, q0=[nan, 0], v0=[0, 0], settings)",
        _simulate_nan,
        errors.ParameterError,
        "initial q",
    ),
    ApiCase(
        "api-ruckig",
        "infeasible ruckig limits (v_max <= 0)",
        "RuckigProfile([0, 0], [1, 1], v_max=0.0, a_max=1.0, j_max=1.0)",
        lambda ws: _lazy("mmpc.plan.trajectory", "RuckigProfile")([0, 0], [1, 1], 0.0, 1.0, 1.0),
        errors.ParameterError,
        "v_max[0]",
    ),
    ApiCase(
        "api-standoff",
        "a standoff point that coincides with the start",
        "standoff_point(base_start=[30, 50], target=[30, 50, 1.75], radius=1.0)",
        lambda ws: _lazy("mmpc.plan.standoff", "standoff_point")([30.0, 50.0], [30.0, 50.0, 1.75], 1.0),
        errors.PlanningError,
        "within the standoff radius",
    ),
    ApiCase(
        "api-reach",
        "an end-effector target out of reach",
        "thesis_arm_ik([3.0, 0.0, 1.0], l1=0.5, l2=1.0, l3=1.0)",
        lambda ws: _lazy("mmpc.plan.ik", "thesis_arm_ik")([3.0, 0.0, 1.0], 0.5, 1.0, 1.0),
        errors.PlanningError,
        "outside the reach",
    ),
    ApiCase(
        "api-gamma",
        "a singular decoupling matrix",
        "IOLinearization(DiffDriveModel(load_robot('urdf/ddmr.urdf', 'planar')), 0.0, 0.0)",
        _io_singular,
        errors.SingularityError,
        "singular",
    ),
    ApiCase(
        "api-recording",
        "a truncated recording",
        "mmpc.sim.load('<tmp>/truncated.npz')",
        lambda ws: _lazy("mmpc.sim", "load")(ws / "truncated.npz"),
        errors.RecordingError,
        "truncated or corrupt",
    ),
    # output paths (the same through the CLI, before any simulation: tests/test_outputs.py)
    ApiCase(
        "api-save-directory",
        "a recording path that is a directory",
        "mmpc.sim.load('<tmp>/run.npz').save('<tmp>')",
        lambda ws: _lazy("mmpc.sim", "load")(ws / "run.npz").save(ws),
        errors.OutputError,
        "cannot write the recording: is a directory",
    ),
    ApiCase(
        "api-save-proc",
        "a recording path in a directory that refuses new files",
        "mmpc.sim.load('<tmp>/run.npz').save('/proc/x.npz')",
        lambda ws: _lazy("mmpc.sim", "load")(ws / "run.npz").save("/proc/x.npz"),
        errors.OutputError,
        "/proc refuses new files",
    ),
    ApiCase(
        "api-save-under-file",
        "a recording path under a file",
        "mmpc.sim.load('<tmp>/run.npz').save('<tmp>/notes.npz/run.npz')",
        lambda ws: _lazy("mmpc.sim", "load")(ws / "run.npz").save(ws / "notes.npz" / "run.npz"),
        errors.OutputError,
        "notes.npz is not a directory",
    ),
    ApiCase(
        "api-plots-file",
        "a plots directory that is a file",
        "check_writable('<tmp>/notes.npz', kind='dir', what='the plots')",
        lambda ws: _lazy("mmpc.atomic", "check_writable")(ws / "notes.npz", "dir", "the plots"),
        errors.OutputError,
        "cannot write the plots: not a directory",
    ),
    ApiCase(
        "api-html-directory",
        "an HTML path that is a directory",
        "render_recording('<tmp>/run.npz', '<tmp>')",
        lambda ws: _lazy("mmpc.viz.render", "render_recording")(ws / "run.npz", ws),
        errors.OutputError,
        "cannot write the HTML animation: is a directory",
    ),
]
