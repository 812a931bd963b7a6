"""The bad-input catalogue: every user mistake is one line, exit code 2, a typed error, no output file.

Each case runs through the real CLI entry point (``mmpc.cli.main`` in-process; three through ``python -m
mmpc.cli`` in a subprocess), and through the equivalent API call, which must raise the expected
:mod:`mmpc.errors` type with the same message. Every ``run`` is given ``--record`` (an existing file),
``--html`` and ``--plots``; every ``render`` an existing ``--html`` file: nothing may be created or changed.

This file also generates docs/errors.md: ``MMPC_WRITE_DOCS=1 pytest tests/test_errors_doc.py`` writes it,
a plain run asserts that it is up to date. Temporary paths print as ``<tmp>``, the repository as ``<repo>``.
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import os
import re
import subprocess
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from mmpc import errors
from mmpc.cli import build_parser, main
from mmpc.errors import MmpcError

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "errors.md"
SENTINEL = b"an existing output file: must survive a failed command\n"

T2 = "controllers/thesis_2dof_mpc.toml"
T3 = "controllers/thesis_3dof_mpc.toml"
PID = "controllers/thesis_2dof_pid.toml"
DDMR = "controllers/thesis_ddmr_mpc.toml"
DDMR_RUCKIG = "controllers/ddmr_ruckig.toml"
MMR = "controllers/thesis_mmr_6dof.toml"

ARM = "[robot]\nurdf = '{urdf}'\n[task]\nduration = 1.0\nq0 = [0.0, 0.0]\nq_goal = [1.0, 1.0]\n"
PD = "[controller]\nkind = 'fl-pd'\nkp = 1.0\nkd = 1.0\n"
SPECS = {
    "robot_malformed.toml": ARM.format(urdf="malformed.urdf") + PD,
    "robot_missing_link.toml": ARM.format(urdf="missing_link.urdf") + PD,
    "robot_missing_mesh.toml": ARM.format(urdf="missing_mesh.urdf") + PD,
    "robot_sdf.toml": ARM.format(urdf="model.sdf.urdf") + PD,
    "robot_no_file.toml": ARM.format(urdf="nowhere.urdf") + PD,
    "robot_erd.toml": "[robot]\nname = 'r2d2'\n[task]\nduration = 1.0\n" + PD,
    "not_toml.toml": "[robot\nurdf = 'urdf/planar_2dof.urdf'\n",
    "unknown_section.toml": ARM.format(urdf="urdf/planar_2dof.urdf") + PD + "[simulation]\ndt = 1e-3\n",
    "unknown_key.toml": ARM.format(urdf="urdf/planar_2dof.urdf") + PD + "colour = 'red'\n",
    "missing_section.toml": ARM.format(urdf="urdf/planar_2dof.urdf"),
    "missing_key.toml": "[robot]\nurdf = 'urdf/planar_2dof.urdf'\n[task]\nq0 = [0.0, 0.0]\n" + PD,
    "h_zero.toml": ARM.format(urdf="urdf/planar_2dof.urdf") + "[controller]\nkind = 'fl-mpc'\nh = 0.0\nrho = 0.1\n",
    "rho_negative.toml": ARM.format(urdf="urdf/planar_2dof.urdf")
    + "[controller]\nkind = 'fl-mpc'\nh = 0.2\nrho = -0.1\n",
    "huge_int.toml": ARM.format(urdf="urdf/planar_2dof.urdf") + PD + "[sim]\ndt = 1" + "0" * 400 + "\n",
    "not_predictive.toml": ARM.format(urdf="urdf/planar_2dof.urdf")
    + "[controller]\nkind = 'fl-mpc'\ncost = 'velocity'\nkp = 16.0\nkd = 2.0\n",
}
_URDF_EDITS = {
    "malformed.urdf": ("</robot>", ""),
    "missing_link.urdf": ('<child link="link2"/>', '<child link="link9"/>'),
    "missing_mesh.urdf": ('<sphere radius="0.08"/>', '<mesh filename="meshes/forearm.stl"/>'),
}


def build_workspace(ws: Path) -> None:
    """Bad URDFs, specs and recordings in ``ws``; ``ws/urdf`` links to the repository's URDFs."""
    (ws / "urdf").symlink_to(ROOT / "urdf")
    good = (ROOT / "urdf" / "planar_2dof.urdf").read_text()
    for name, (old, new) in _URDF_EDITS.items():
        (ws / name).write_text(good.replace(old, new, 1))
    (ws / "model.sdf.urdf").write_text('<?xml version="1.0"?>\n<sdf version="1.6"><model name="arm"/></sdf>\n')
    for name, text in SPECS.items():
        (ws / name).write_text(text)
    from mmpc.sim import load

    run = ws / "run.npz"
    with contextlib.redirect_stdout(io.StringIO()):
        assert main(["run", str(ROOT / T2), "--set", "task.duration=0.1", "--record", str(run)]) == 0
    (ws / "truncated.npz").write_bytes(run.read_bytes()[:200])
    (ws / "notes.npz").write_text("not a recording\n")
    np.savez(ws / "arrays.npz", q=np.zeros((3, 2)))
    rec = load(run)
    for name, change in {
        "arm_3dof.npz": {"source": str(ROOT / "urdf/arm_3dof.urdf")},
        "ur5.npz": {"name": "ur5"},
    }.items():
        meta = {**rec.metadata, "robot": {**rec.metadata["robot"], **change}}
        dataclasses.replace(rec, metadata=meta).save(ws / name)


@dataclass(frozen=True)
class Case:
    """One mistake through the CLI (``{tmp}`` is the workspace); ``error`` is the API's exception type."""

    id: str
    title: str
    argv: tuple[str, ...]
    error: type[MmpcError]
    expect: str  # a part of the message that names the culprit
    xfail: str | None = None


def c(id: str, title: str, argv: str, error: type[MmpcError], expect: str, xfail: str | None = None) -> Case:
    return Case(id, title, tuple(argv.split(" ")), error, expect, xfail)


XFAIL_RUCKIG = None  # fixed
XFAIL_HUGE_INT = None  # fixed
XFAIL_SEED = None  # fixed
XFAIL_STEPS = None  # fixed
XFAIL_TAU_LEN = None  # fixed

CASES = [
    # robot descriptions
    c("urdf-malformed", "malformed URDF XML", "run {tmp}/robot_malformed.toml", errors.RobotLoadError, "malformed XML"),
    c(
        "urdf-missing-link",
        "a joint naming a missing link",
        "run {tmp}/robot_missing_link.toml",
        errors.RobotLoadError,
        "joint 'joint2' names child link 'link9', which does not exist",
    ),
    c(
        "urdf-missing-mesh",
        "a missing mesh",
        "run {tmp}/robot_missing_mesh.toml",
        errors.RobotLoadError,
        "mesh 'meshes/forearm.stl' not found",
    ),
    c("urdf-not-urdf", "a file that is not URDF (SDF)", "run {tmp}/robot_sdf.toml", errors.RobotLoadError, "<sdf>"),
    c(
        "urdf-no-file",
        "a URDF path that does not exist",
        "run {tmp}/robot_no_file.toml",
        errors.RobotLoadError,
        "no such",
    ),
    c(
        "robot-unknown-name",
        "an unknown example-robot-data name",
        "run {tmp}/robot_erd.toml",
        errors.RobotLoadError,
        "'r2d2'",
    ),
    c(
        "robot-ee-frame",
        "an unknown end-effector frame",
        f"run {T2} --set robot.ee_frame='tip'",
        errors.RobotLoadError,
        "'tip'",
    ),
    c(
        "robot-root-joint",
        "an unknown root joint",
        f"run {T2} --set robot.root_joint='wheels'",
        errors.RobotLoadError,
        "'wheels'",
    ),
    # spec structure
    c(
        "spec-no-file",
        "a spec file that does not exist",
        "run {tmp}/nowhere.toml",
        errors.SpecError,
        "no such spec file",
    ),
    c("spec-not-toml", "a spec that is not TOML", "run {tmp}/not_toml.toml", errors.SpecError, "not valid TOML"),
    c("spec-unknown-section", "an unknown section", "run {tmp}/unknown_section.toml", errors.SpecError, "[simulation]"),
    c("spec-unknown-key", "an unknown key", "run {tmp}/unknown_key.toml", errors.SpecError, "unknown key 'colour'"),
    c(
        "spec-task-key-of-another-kind",
        "a [task] key the task's kind does not read",
        f"run {T2} --set task.p_start=[0.0,0.0]",
        errors.SpecError,
        "key 'p_start' applies to base, not to kind 'joint'",
    ),
    c(
        "spec-set-unknown-key",
        "an unknown key in --set",
        f"run {T2} --set controller.omega=4",
        errors.SpecError,
        "'omega'",
    ),
    c(
        "spec-set-not-toml",
        "a --set value that is no TOML literal",
        f"run {T2} --set sim.integrator=rk4",
        errors.SpecError,
        "quote",
    ),
    c("spec-wrong-type", "a wrong type", f"run {T2} --set sim.dt='fast'", errors.SpecError, "[sim] dt: expected"),
    c("spec-missing-section", "a missing section", "run {tmp}/missing_section.toml", errors.SpecError, "[controller]"),
    c("spec-missing-key", "a missing required key", "run {tmp}/missing_key.toml", errors.SpecError, "'duration'"),
    c(
        "spec-vector-length",
        "a vector of the wrong length",
        f"run {T2} --set task.q0=[0.0]",
        errors.SpecError,
        "q0: has 1",
    ),
    c(
        "spec-gain-length",
        "a gain vector of the wrong length",
        f"run {T2} --set controller.omega0=[1.0,2.0,3.0]",
        errors.SpecError,
        "omega0: has 3",
    ),
    c(
        "spec-tau-limit-length",
        "a torque-limit vector of the wrong length",
        f"run {T2} --set sim.tau_limit=[100.0,100.0,100.0]",
        errors.SpecError,
        "tau_limit",
        XFAIL_TAU_LEN,
    ),
    c(
        "spec-huge-int",
        "an integer too large for a float",
        "run {tmp}/huge_int.toml",
        errors.SpecError,
        "dt",
        XFAIL_HUGE_INT,
    ),
    c(
        "spec-unknown-kind",
        "an unknown controller kind",
        f"run {T2} --set controller.kind='mpc'",
        errors.SpecError,
        "'mpc'",
    ),
    # simulation settings
    c("sim-dt-zero", "dt <= 0", f"run {T2} --set sim.dt=0.0", errors.SpecError, "[sim] dt: must be > 0"),
    c(
        "sim-duration-negative",
        "duration <= 0",
        f"run {T2} --set task.duration=-1.0",
        errors.SpecError,
        "duration: must be > 0",
    ),
    c(
        "sim-period-zero",
        "control period <= 0",
        f"run {T2} --set sim.control_period=0.0",
        errors.SpecError,
        "control_period: must be > 0",
    ),
    c(
        "sim-period-multiple",
        "a control period that is not a multiple of dt",
        f"run {T2} --set sim.control_period=0.0015",
        errors.SpecError,
        "not a multiple",
    ),
    c(
        "sim-tau-limit-zero",
        "torque limit <= 0",
        f"run {T2} --set sim.tau_limit=0.0",
        errors.SpecError,
        "tau_limit: must be > 0",
    ),
    c(
        "sim-tau-limit-negative",
        "one torque limit < 0",
        f"run {T2} --set sim.tau_limit=[100.0,-1.0]",
        errors.SpecError,
        "got -1.0",
    ),
    c(
        "sim-noise-seed",
        "a negative noise seed",
        f"run {T2} --set sim.noise_std=0.001 --set sim.noise_seed=-1",
        errors.SpecError,
        "noise_seed",
        XFAIL_SEED,
    ),
    c(
        "sim-too-long",
        "more steps than memory holds",
        f"run {T2} --set task.duration=1e12",
        errors.SpecError,
        "steps",
        XFAIL_STEPS,
    ),
    c(
        "sim-diverges",
        "a closed loop that diverges (dt too large)",
        f"run {PID} --set sim.dt=0.05",
        errors.DivergenceError,
        "diverged",
    ),
    # gains
    c("gains-h-zero", "h <= 0", "run {tmp}/h_zero.toml", errors.SpecError, "h=0.0 is invalid"),
    c("gains-rho-negative", "rho < 0", "run {tmp}/rho_negative.toml", errors.SpecError, "rho=-0.1 is invalid"),
    c(
        "gains-zeta-velocity",
        "unattainable (omega0, zeta): zeta < 1/sqrt(2), velocity cost",
        f"run {T2} --set controller.zeta=0.5",
        errors.SpecError,
        "zeta=0.5",
    ),
    c(
        "gains-zeta-effort",
        "unattainable (omega0, zeta): zeta > 1/sqrt(2), effort cost",
        f"run {T3} --set controller.zeta=0.9",
        errors.SpecError,
        "zeta=0.9",
    ),
    c(
        "gains-not-predictive",
        "kp, kd that no predictive law has",
        "run {tmp}/not_predictive.toml",
        errors.SpecError,
        "eq. 4.11",
    ),
    # states and targets
    c(
        "state-nan-q0",
        "NaN in the initial state",
        f"run {T2} --set task.q0=[nan,0.0]",
        errors.SpecError,
        "q0: contains nan",
    ),
    c(
        "state-nan-v0",
        "NaN in the initial velocity",
        f"run {T2} --set task.v0=[0.0,nan]",
        errors.SpecError,
        "v0: contains nan",
    ),
    c(
        "state-inf-goal",
        "inf in the joint target",
        f"run {T2} --set task.q_goal=[inf,0.0]",
        errors.SpecError,
        "q_goal: contains inf",
    ),
    c(
        "state-inf-base",
        "inf in a base path",
        f"run {DDMR} --set task.p_start=[inf,1.0]",
        errors.SpecError,
        "p_start: contains inf",
    ),
    c(
        "state-nan-target",
        "NaN in an end-effector target",
        f"run {MMR} --set task.target=[nan,50.0,1.75]",
        errors.SpecError,
        "target: contains nan",
    ),
    c(
        "state-goal-limits",
        "a joint target outside the joint limits",
        f"run {T2} --set task.q_goal=[7.0,0.0]",
        errors.SpecError,
        "outside its limits",
    ),
    # planning
    c(
        "plan-out-of-reach",
        "an end-effector target out of reach",
        f"run {MMR} --set task.target=[30.0,50.0,10.0]",
        errors.PlanningError,
        "not reachable",
    ),
    c(
        "plan-standoff-start",
        "a standoff point that coincides with the start",
        f"run {MMR} --set task.base_start=[30.0,50.0]",
        errors.PlanningError,
        "within the standoff radius",
    ),
    c(
        "plan-ruckig-vmax",
        "infeasible ruckig limits (v_max <= 0), arm",
        f"run {T2} --set task.reference='ruckig' --set task.v_max=0.0 --set task.a_max=1.0 --set task.j_max=1.0",
        errors.SpecError,
        "v_max: must be > 0",
    ),
    c(
        "plan-ruckig-vmax-base",
        "infeasible ruckig limits (v_max <= 0), base",
        f"run {DDMR_RUCKIG} --set task.v_max=-1.0",
        errors.SpecError,
        "v_max: must be > 0",
    ),
    c(
        "plan-ruckig-missing",
        "ruckig limits missing",
        f"run {T2} --set task.reference='ruckig'",
        errors.SpecError,
        "v_max",
        XFAIL_RUCKIG,
    ),
    # singular decoupling
    c(
        "gamma-base",
        "a singular decoupling matrix (base offset [0, 0])",
        f"run {DDMR} --set controller.offset=[0.0,0.0]",
        errors.SingularityError,
        "singular",
    ),
    c(
        "gamma-mm",
        "a singular decoupling matrix (mobile manipulator)",
        f"run {MMR} --set base_controller.offset=[0.0,0.0]",
        errors.SingularityError,
        "singular",
    ),
    # recordings
    c(
        "rec-truncated",
        "a truncated recording",
        "render {tmp}/truncated.npz",
        errors.RecordingError,
        "truncated or corrupt",
    ),
    c("rec-text", "a text file given as a recording", "render {tmp}/notes.npz", errors.RecordingError, "notes.npz"),
    c(
        "rec-not-mmpc",
        "an .npz that is no mmpc recording",
        "render {tmp}/arrays.npz",
        errors.RecordingError,
        "not an mmpc recording",
    ),
    c(
        "rec-other-robot",
        "a recording from another robot (nq)",
        "render {tmp}/arm_3dof.npz",
        errors.RecordingError,
        "nq = 3",
    ),
    c(
        "rec-other-name",
        "a recording from another robot (name)",
        "render {tmp}/ur5.npz",
        errors.RecordingError,
        "'ur5'",
    ),
    c(
        "rec-no-file",
        "a recording that does not exist",
        "render {tmp}/nowhere.npz",
        errors.RecordingError,
        "no such recording",
    ),
    c("render-fps", "a frame rate <= 0", "render {tmp}/run.npz --fps 0", errors.ParameterError, "fps"),
    # robustness study
    c(
        "robust-samples",
        "mmpc robustness with no samples",
        f"robustness {T2} --samples 0",
        errors.ParameterError,
        "--samples = 0",
    ),
    c(
        "robust-seed",
        "mmpc robustness with a negative seed",
        f"robustness {T2} --seed -1",
        errors.ParameterError,
        "--seed = -1",
    ),
    c(
        "robust-task",
        "mmpc robustness of a base task",
        f"robustness {DDMR} --samples 1",
        errors.SpecError,
        "joint (arm) tasks only",
    ),
]
BY_ID = {case.id: case for case in CASES}
assert len(BY_ID) == len(CASES)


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


def normalise(text: str, ws: Path) -> str:
    """Deterministic text: temporary and repository paths replaced, the installed robot list elided."""
    text = text.replace(str(ws), "<tmp>").replace(str(ROOT), "<repo>")
    return re.sub(r"example-robot-data name \([^)]*\)", "example-robot-data name (<the installed names>)", text)


@dataclass(frozen=True)
class Observation:
    code: int | None
    stdout: str
    stderr: str
    uncaught: str | None  # "TypeError: ..." when an exception escaped main()
    outputs_ok: bool  # no output created, the existing one unchanged, no temporary file left


_OBSERVED: dict[str, Observation] = {}


def _outputs(case: Case, out: Path) -> tuple[list[str], dict[str, bytes]]:
    out.mkdir(parents=True, exist_ok=True)
    if case.argv[0] == "run":
        (out / "existing.npz").write_bytes(SENTINEL)
        args = ["--record", str(out / "existing.npz"), "--html", str(out / "new.html"), "--plots", str(out / "plots")]
        return args, {"existing.npz": SENTINEL}
    if case.argv[0] == "render":
        (out / "existing.html").write_bytes(SENTINEL)
        return ["--html", str(out / "existing.html")], {"existing.html": SENTINEL}
    return [], {}


def _outputs_ok(out: Path, before: dict[str, bytes]) -> bool:
    now = {p.name: p.read_bytes() for p in out.iterdir()}
    return now == before


def argv_of(case: Case, ws: Path) -> list[str]:
    return [a.format(tmp=ws) for a in case.argv]


def observe(case: Case, ws: Path, capsys: pytest.CaptureFixture[str] | None = None) -> Observation:
    """Run the case through ``mmpc.cli.main`` once (cached: the per-case test and the doc share it)."""
    if case.id in _OBSERVED:
        return _OBSERVED[case.id]
    out = ws / "out" / case.id
    extra, before = _outputs(case, out)
    stdout, stderr = io.StringIO(), io.StringIO()
    code: int | None = None
    uncaught = None
    if capsys is not None:
        capsys.readouterr()
    with contextlib.ExitStack() as stack:
        if capsys is None:
            stack.enter_context(contextlib.redirect_stdout(stdout))
            stack.enter_context(contextlib.redirect_stderr(stderr))
        try:
            code = main([*argv_of(case, ws), *extra])
        except SystemExit as exc:
            code = exc.code if isinstance(exc.code, int) else 1
        except Exception as exc:
            uncaught = f"{type(exc).__name__}: {exc}".replace("\n", " ")
    if capsys is not None:
        captured = capsys.readouterr()
        stdout.write(captured.out)
        stderr.write(captured.err)
    obs = Observation(code, stdout.getvalue(), stderr.getvalue(), uncaught, _outputs_ok(out, before))
    _OBSERVED[case.id] = obs
    return obs


def api_call(case: Case, ws: Path) -> object:
    """The API equivalent of the case's command."""
    html = ["--html", str(ws / "api.html")] if case.argv[0] == "render" else []
    args = build_parser().parse_args([*argv_of(case, ws), *html])
    if case.argv[0] == "run":
        from mmpc.experiment import run_spec
        from mmpc.spec import load_spec

        return run_spec(load_spec(args.spec, args.set))
    if case.argv[0] == "render":
        from mmpc.viz.render import render_recording

        return render_recording(Path(args.recording), Path(args.html), fps=args.fps)
    from mmpc.robustness import run_study
    from mmpc.spec import load_spec

    return run_study(load_spec(args.spec, args.set), args.samples, args.seed, jobs=1)


def api_error(fn: Callable[[], object]) -> BaseException:
    try:
        fn()
    except Exception as exc:
        return exc
    raise AssertionError("the call did not raise")


@pytest.fixture(scope="module")
def ws(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("errors")
    build_workspace(path)
    return path


@pytest.fixture
def in_repo(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(ROOT)  # the commands name the repository's specs relative to it


def _params(cases: list[Case]) -> list[object]:
    return [
        pytest.param(k, id=k.id, marks=[pytest.mark.xfail(strict=True, reason=k.xfail)] if k.xfail else [])
        for k in cases
    ]


@pytest.mark.parametrize("case", _params(CASES))
def test_cli_case(case: Case, ws: Path, capsys: pytest.CaptureFixture[str], in_repo: None) -> None:
    obs = observe(case, ws, capsys)
    assert obs.uncaught is None, f"uncaught {obs.uncaught}"
    assert obs.code == 2
    assert obs.stdout == ""
    assert obs.stderr.count("\n") == 1 and obs.stderr.endswith("\n"), obs.stderr
    assert obs.stderr.startswith("mmpc: error: ") and "Traceback" not in obs.stderr
    message = normalise(obs.stderr[len("mmpc: error: ") : -1], ws)
    assert case.expect in message
    assert obs.outputs_ok, "an output file was created or changed"
    exc = api_error(lambda: api_call(case, ws))
    assert type(exc) is case.error, f"{type(exc).__name__}: {exc}"
    assert normalise(str(exc), ws) == message


@pytest.mark.parametrize("case", API_CASES, ids=lambda k: k.id)
def test_api_case(case: ApiCase, ws: Path) -> None:
    exc = api_error(lambda: case.fn(ws))
    assert type(exc) is case.error, f"{type(exc).__name__}: {exc}"
    assert isinstance(exc, MmpcError)
    assert "\n" not in str(exc) and case.expect in str(exc)


@pytest.mark.parametrize("case_id", ["urdf-malformed", "spec-unknown-key", "rec-truncated"])
def test_subprocess_has_no_traceback(case_id: str, ws: Path) -> None:
    case = BY_ID[case_id]
    out = ws / "out-subprocess" / case_id
    extra, before = _outputs(case, out)
    proc = subprocess.run(
        [sys.executable, "-m", "mmpc.cli", *argv_of(case, ws), *extra], cwd=ROOT, capture_output=True, text=True
    )
    assert proc.returncode == 2
    assert proc.stdout == ""
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
    assert case.expect in proc.stderr
    assert _outputs_ok(out, before)


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


DOC_HEADER = """# Errors

Every mistake below gives one line on stderr, `mmpc: error: <message>`, and exit code 2, with no traceback;
the API raises the `mmpc.errors` type shown (all subclasses of `MmpcError`) with the same message. No output
is written when a command fails: in these runs every `mmpc run` was also given `--record` (an existing file,
left unchanged), `--html` and `--plots`, every `mmpc render` an existing `--html` file, and nothing was
created or changed. For a command, the exception column is what its API equivalent raises:
`run_spec(load_spec(SPEC, SETS))` for `run`, `render_recording(RECORDING, HTML, fps)` for `render`,
`run_study(load_spec(SPEC, SETS), N, S)` for `robustness`.

This page is generated by `tests/test_errors_doc.py` (`MMPC_WRITE_DOCS=1 pytest tests/test_errors_doc.py`
rewrites it; a plain test run fails when it is stale). `<tmp>` is a temporary folder holding the bad files;
`controllers/...` are the repository's specs. A row marked **not clean yet** is a known bug (an xfail test).

| case | command or API call | exception | message |
|---|---|---|---|
"""


def doc_rows(ws: Path) -> list[str]:
    rows = []
    for case in CASES:
        obs = observe(case, ws)
        command = "`mmpc " + " ".join(normalise(a, ws) for a in argv_of(case, ws)) + "`"
        exc = api_error(lambda case=case: api_call(case, ws))
        if obs.uncaught is None and isinstance(exc, MmpcError):
            message = normalise(obs.stderr.removeprefix("mmpc: error: ").strip(), ws)
            kind = f"`{type(exc).__name__}`"
        else:
            message = "uncaught " + normalise(obs.uncaught or f"{type(exc).__name__}: {exc}", ws)
            kind = f"**not clean yet**: `{type(exc).__name__}`"
        rows.append(f"| {case.title} | {_cell(command)} | {kind} | {_cell(message)} |")
    for api in API_CASES:
        exc = api_error(lambda api=api: api.fn(ws))
        rows.append(
            f"| {api.title} | `{_cell(api.call)}` | `{type(exc).__name__}` | {_cell(normalise(str(exc), ws))} |"
        )
    return rows


def test_docs_errors_md_is_generated(ws: Path, in_repo: None) -> None:
    text = DOC_HEADER + "\n".join(doc_rows(ws)) + "\n"
    if os.environ.get("MMPC_WRITE_DOCS") == "1":
        DOC.write_text(text)
    assert DOC.is_file() and DOC.read_text() == text, (
        "docs/errors.md is stale: MMPC_WRITE_DOCS=1 pytest tests/test_errors_doc.py"
    )
