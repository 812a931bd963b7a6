"""The CLI half of the bad-input catalogue of tests/test_errors_doc.py: the workspace of broken files and
one :class:`Case` per user mistake made on the command line."""

import contextlib
import dataclasses
import io
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mmpc import errors
from mmpc.app.cli import main
from mmpc.errors import MmpcError

ROOT = Path(__file__).resolve().parents[1]
SENTINEL = b"an existing output file: must survive a failed command\n"

T2 = "controllers/thesis_2dof_mpc.toml"
T3 = "controllers/thesis_3dof_mpc.toml"
PID = "controllers/thesis_2dof_pid.toml"
DDMR = "controllers/thesis_ddmr_mpc.toml"
DDMR_RUCKIG = "controllers/ddmr_ruckig.toml"
MMR = "controllers/thesis_mmr_6dof.toml"
TIAGO = "controllers/tiago_mmr.toml"
SAFE = "controllers/thesis_mmr_6dof_safe.toml"

ARM = "[robot]\nurdf = '{urdf}'\n[task]\nduration = 1.0\nq0 = [0.0, 0.0]\nq_goal = [1.0, 1.0]\n"
PD = "[controller]\nkind = 'fl-pd'\nkp = 1.0\nkd = 1.0\n"
SPECS = {
    "robot_malformed.toml": ARM.format(urdf="malformed.urdf") + PD,
    "robot_missing_link.toml": ARM.format(urdf="missing_link.urdf") + PD,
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
    **{
        f"faulty_{mode}.toml": ARM.format(urdf="urdf/planar_2dof.urdf")
        + f"[controller]\nkind = 'mmpc_faulty_ctrl:Faulty'\n[controller.params]\nmode = '{mode}'\n"
        for mode in ("shape", "none", "nan", "raise")
    },
}
#: A researcher's controller that goes wrong as its ``mode`` says (tests/test_reliability.py has more modes).
FAULTY = """import numpy as np


class Faulty:
    def __init__(self, robot, reference, mode):
        self.mode, self.calls = mode, 0

    def reset(self, t0, q, w):
        pass

    def __call__(self, t, q, v):
        self.calls += 1
        if self.mode == "shape":
            return np.zeros(3)
        if self.mode == "none":
            return None
        if self.mode == "nan" and t >= 0.25:
            return np.array([0.0, np.nan])
        if self.mode == "raise" and self.calls == 11:
            raise ValueError("gain schedule has no entry for t = 0.01")
        return -v
"""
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
    (ws / "mmpc_faulty_ctrl.py").write_text(FAULTY)
    (ws / "other_robot.srdf").write_text('<robot name="x"><disable_collisions link1="nope" link2="base"/></robot>')
    (ws / "broken.srdf").write_text('<robot name="x"><disable_coll')
    np.savez(ws / "samples_short_q.npz", t=np.array([0.0, 1.0, 2.0]), q=np.zeros(4))
    np.save(ws / "one_array.npy", np.zeros((3, 2)))
    (ws / "one_array.npy").rename(ws / "one_array.npz")  # a .npy under an .npz name
    if str(ws) not in sys.path:
        sys.path.insert(0, str(ws))  # `kind = "mmpc_faulty_ctrl:Faulty"` imports it
    from mmpc.sim import load

    run = ws / "run.npz"
    with contextlib.redirect_stdout(io.StringIO()):
        assert main(["run", str(ROOT / T2), "--set", "task.duration=0.1", "--record", str(run)]) == 0
    (ws / "truncated.npz").write_bytes(run.read_bytes()[:200])
    (ws / "notes.npz").write_text("not a recording\n")
    np.savez(ws / "arrays.npz", q=np.zeros((3, 2)))
    rec = load(run)
    q = rec.q.copy()
    q[3, 0] = np.nan  # a diverged run's recording
    dataclasses.replace(rec, q=q).save(ws / "nan_q.npz")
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
        "plant-engine-unknown",
        "an unknown plant engine",
        f"run {T2} --set plant.engine='bullet'",
        errors.SpecError,
        "[plant] engine: must be one of 'pinocchio', 'mujoco'",
    ),
    c(
        "plant-friction-pinocchio",
        "a MuJoCo contact key on the Pinocchio plant",
        f"run {T2} --set plant.friction=0.5",
        errors.SpecError,
        "[plant] friction: applies to engine = 'mujoco', not to engine = 'pinocchio'",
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
    # the scene
    c(
        "scene-unknown-key",
        "an unknown [scene] key",
        f"run {SAFE} --set scene.floor=true",
        errors.SpecError,
        "unknown key 'floor'",
    ),
    c(
        "scene-bad-obstacle",
        "an obstacle of an unknown shape",
        f'run {SAFE} --set scene.obstacles=[{{{{shape="cone",size=[1.0],xyz=[5.0,5.0,0.0]}}}}]',
        errors.SpecError,
        "obstacle 0: shape must be one of",
    ),
    c(
        "scene-start-collision",
        "a start posture in collision (the thesis's, wrist under the floor) with [scene] plan = true",
        f"run {SAFE} --set task.q0_arm=[0.0,-1.0471975511965976,0.4487989505128276,2.356194490192345,0.39,0.63]",
        errors.SpecError,
        "the start configuration is in collision",
    ),
    c(
        "support-line-reference",
        "a support margin on the thesis's line from rest (an unbounded acceleration tips the base)",
        f"run {SAFE} --set task.reference='line'",
        errors.SpecError,
        "[task] reference: 'line' with support_margin",
    ),
    c(
        "support-a-max-tips",
        "an acceleration limit beyond the start posture's tip-over limit",
        f"run {SAFE} --set task.a_max=2.0",
        errors.SpecError,
        "a_max: 2 m/s² tips the base",
    ),
    c(
        "support-planned-arm-path",
        "a support margin the arm's planned path (around an obstacle) cannot keep even at rest",
        f'run {SAFE} --set scene.obstacles=[{{{{shape="sphere",size=[0.15],xyz=[30.165,50.278,1.357]}}}}]'
        " --set task.base_start=[27.0,45.0] --set task.travel_time=8.0",
        errors.SpecError,
        "the path itself tips the base, not its speed",
    ),
    c(
        "scene-turning-radius-holonomic",
        "a Dubins turning radius for the omni base (its path is planned in SE(2))",
        "run controllers/ur5_omni_obstacles.toml --set scene.turning_radius=0.5",
        errors.SpecError,
        "turning_radius: applies to a base with two drive inputs",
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
    c(
        "identify-window-nan",
        "mmpc identify with a non-finite window",
        "identify {tmp}/run.npz --window nan",
        errors.ParameterError,
        "window = nan s must be a finite number > 0",
    ),
    c(
        "identify-other-name",
        "mmpc identify on a recording from another robot (name)",
        "identify {tmp}/ur5.npz",
        errors.RecordingError,
        "'ur5'",
    ),
    c(
        "identify-nan",
        "mmpc identify on a recording with NaN in q",
        "identify {tmp}/nan_q.npz",
        errors.ParameterError,
        "nan_q.npz: q contains NaN or inf (first at sample 3)",
    ),
    c(
        "identify-bodies-twice",
        "mmpc identify --bodies naming a joint twice",
        "identify {tmp}/run.npz --bodies joint1,joint1",
        errors.ParameterError,
        "--bodies joint1,joint1: each joint once",
    ),
    c(
        "adaptive-bodies-twice",
        "fl-adaptive bodies naming a joint twice",
        "run controllers/thesis_2dof_adaptive.toml --set controller.bodies=['joint2','joint2']",
        errors.SpecError,
        "[controller] bodies: ['joint2', 'joint2'] must be distinct joint names",
    ),
    c(
        "identify-seed",
        "mmpc identify with a negative noise seed",
        "identify {tmp}/run.npz --noise-seed -1",
        errors.ParameterError,
        "--noise-seed = -1",
    ),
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
        "mmpc robustness --sample on a base task",
        f"robustness {DDMR} --samples 1 --sample 0",
        errors.SpecError,
        "this study is the joint (arm) tasks'",
    ),
    c(
        "robust-sample-range",
        "mmpc robustness --sample outside the study's samples",
        f"robustness {T2} --samples 2 --sample 5",
        errors.ParameterError,
        "--sample 5: not a sample of the 2-sample study",
    ),
    c(
        "robust-sample-jobs",
        "mmpc robustness --sample with a study's option (it would be ignored)",
        f"robustness {T2} --sample 1 --jobs 2",
        errors.ParameterError,
        "--jobs: not read with --sample",
    ),
    # tuning: the other method's options would be ignored
    c(
        "tune-pso-omega0",
        "mmpc tune --method pso with the sweep's grid",
        f"tune {T2} --method pso --omega0 1:2:0.5 --tau-max 100",
        errors.ParameterError,
        "--omega0: read by --method sweep only, not by --method pso",
    ),
    c(
        "tune-sweep-particles",
        "mmpc tune --method sweep with COPSO's options",
        f"tune {T2} --method sweep --particles 3 --seed 1",
        errors.ParameterError,
        "--seed, --particles: read by --method pso only, not by --method sweep",
    ),
    # tuning a mobile manipulator: one part at a time (issue 23)
    c(
        "tune-mm-part",
        "mmpc tune on a mobile manipulator with an unknown --part",
        f"tune {MMR} --method sweep --part wheels",
        errors.ParameterError,
        "--part 'wheels': expected one of arm, base",
    ),
    c(
        "tune-part-not-mm",
        "mmpc tune --part on a task without parts",
        f"tune {DDMR} --method sweep --part arm",
        errors.ParameterError,
        "--part arm: only a mobile-manipulator task has parts to tune (arm, base)",
    ),
    c(
        "tune-mm-tau-max",
        "mmpc tune --tau-max with another count than the part's actuators",
        f"tune {MMR} --method pso --part base --tau-max 1,2,3",
        errors.ParameterError,
        "--tau-max '1,2,3': 3 values for 2 wheels (give one, or one per wheel)",
    ),
    # timing checked as a whole (issue 22)
    c(
        "timing-dt-duration",
        "a step longer than the task",
        f"run {T2} --set sim.dt=2.0 --set task.duration=1.0",
        errors.SpecError,
        "sim.dt = 2 s is longer than the duration (1 s)",
    ),
    c(
        "timing-min-steps",
        "fewer than 10 steps",
        f"run {T2} --set sim.dt=5.0",
        errors.SpecError,
        "a run needs at least 10",
    ),
    c(
        "timing-control-period",
        "a control period longer than the task",
        f"run {T2} --set sim.control_period=2.0 --set task.duration=1.0",
        errors.SpecError,
        "sim.control_period = 2 s is longer than the duration (1 s)",
    ),
    c(
        "timing-delay",
        "an actuation delay as long as the task",
        f"run {T2} --set sim.control_period=0.5 --set sim.delay_steps=2 --set task.duration=1.0",
        errors.SpecError,
        "is not shorter than the duration (1 s): no torque would reach the plant",
    ),
    # keys with no effect
    c(
        "key-ik-dls-only",
        "arm_joints with the analytic IK",
        f"run {MMR} --set task.arm_joints=['joint1']",
        errors.SpecError,
        "[task] arm_joints: applies to ik = 'dls', not to ik = 'analytic'",
    ),
    c(
        "key-ik-analytic-only",
        "elbow with the DLS IK",
        f"run {TIAGO} --set task.elbow='up'",
        errors.SpecError,
        "[task] elbow: applies to ik = 'analytic', not to ik = 'dls'",
    ),
    c(
        "key-arm-joints-twice",
        "a joint twice in arm_joints",
        f"run {TIAGO} --set task.arm_joints=['arm_1_joint','arm_1_joint']",
        errors.SpecError,
        "['arm_1_joint'] given more than once",
    ),
    c(
        "lock-joints-no-match",
        "a lock_joints pattern that matches no joint",
        "run controllers/tiago_dual_mmr.toml --set robot.lock_joints=['gripper_*']",
        errors.SpecError,
        "[robot] lock_joints: 'gripper_*' matches no joint of tiago_dual",
    ),
    c(
        "omni-wheel-count",
        "an omni base with two wheel joints",
        "run controllers/ur5_omni.toml --set robot.wheel_joints=['a','b']",
        errors.SpecError,
        "[robot] wheel_joints: base 'omni' has 4 wheels, got 2",
    ),
    c(
        "key-params-builtin",
        "params on a built-in controller without parameters",
        f"run {T2} --set controller.params={{{{gain=1.0}}}}",
        errors.SpecError,
        "[controller] params: read by 'fl-cmpc' and 'custom' only",
    ),
    c(
        "srdf-other-robot",
        "an SRDF of another robot (a link the robot does not have)",
        f"run {T2} --set scene.srdf='{{tmp}}/other_robot.srdf'",
        errors.SpecError,
        "link1 'nope' is not a link of robot 'planar_2dof'",
    ),
    c(
        "srdf-not-xml",
        "an SRDF that is not XML",
        f"run {T2} --set scene.srdf='{{tmp}}/broken.srdf'",
        errors.SpecError,
        "broken.srdf: not valid XML",
    ),
    c(
        "samples-q-size",
        "a samples file whose q does not fit its t",
        f"run {T2} --set task.reference='samples' --set task.samples_file='{{tmp}}/samples_short_q.npz'",
        errors.SpecError,
        "q has 4 values (shape [4]), expected 3 times x 2 joints",
    ),
    c(
        "waypoints-npy",
        "a waypoints file that is one .npy array, not an .npz archive",
        f"run {T2} --set task.reference='waypoints' --set task.waypoints_file='{{tmp}}/one_array.npz'",
        errors.SpecError,
        "need an .npz archive of named arrays",
    ),
    c(
        "key-of-another-controller",
        "a [controller] key its kind does not read (fl-cmpc's horizon on fl-mpc)",
        f"run {T2} --set controller.horizon_steps=10",
        errors.SpecError,
        "[controller] horizon_steps: read by 'fl-cmpc' only, not by kind 'fl-mpc'",
    ),
    c(
        "key-of-another-base-controller",
        "a [base_controller] key its kind does not read (fl-adaptive's gamma)",
        f"run {MMR} --set base_controller.gamma=1.0",
        errors.SpecError,
        "[base_controller] gamma: read by 'fl-adaptive' only, not by kind 'fl-mpc'",
    ),
    # the controller boundary
    c(
        "ctrl-shape",
        "a custom controller returning the wrong size",
        "run {tmp}/faulty_shape.toml",
        errors.ControllerError,
        "Faulty returned shape (3,) at t = 0 s, expected (2,)",
    ),
    c(
        "ctrl-none",
        "a custom controller returning None",
        "run {tmp}/faulty_none.toml",
        errors.ControllerError,
        "Faulty returned None at t = 0 s",
    ),
    c(
        "ctrl-nan",
        "a custom controller returning NaN",
        "run {tmp}/faulty_nan.toml",
        errors.ControllerError,
        "Faulty returned NaN at t = 0.25 s (tau[1])",
    ),
    c(
        "ctrl-raises",
        "a custom controller that raises",
        "run {tmp}/faulty_raise.toml",
        errors.ControllerError,
        "Faulty raised ValueError at t = 0.01 s: gain schedule has no entry",
    ),
]
BY_ID = {case.id: case for case in CASES}
assert len(BY_ID) == len(CASES)
