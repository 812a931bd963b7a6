"""Shared set-up of the benchmarks: the robots and tasks, the controller, URDF copies for other engines, timing.

Every benchmark measures all its contenders in one process, interleaved repetition by repetition, and prints
ratios: on a shared, noisy machine only ratios measured together mean something.
"""

from __future__ import annotations

import os
import platform
import statistics
import tempfile
import time
import xml.etree.ElementTree as ET
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path

import numpy as np

from mmpc import Robot, load_robot
from mmpc.control.gains import horizon_from_natural
from mmpc.control.laws import PDLaw
from mmpc.control.predictive import predictive_law
from mmpc.robot_build import erd_urdf

ROOT = Path(__file__).resolve().parents[1]
DT = 1e-3  # [s]
DURATION = 10.0  # [s]
OMEGA0, ZETA, COST = 5.0, 0.8, "velocity"  # fl-mpc, as controllers/ur5_mpc.toml


@dataclass(frozen=True)
class Case:
    """One robot and its joint task (fixed base unless ``root_joint``)."""

    name: str
    source: str  # example-robot-data name or URDF path
    root_joint: str | None
    q0: np.ndarray | None  # [rad]; None: neutral ⊕ 0.2 (rad or m) on every joint
    q_goal: np.ndarray | None  # [rad]; None: q0 ⊕ 0.3
    locked: tuple[str, ...] = ()  # joints locked at neutral


CASES = {
    "planar_2dof": Case("planar_2dof", str(ROOT / "urdf/planar_2dof.urdf"), None, None, None),
    "arm_3dof": Case("arm_3dof", str(ROOT / "urdf/arm_3dof.urdf"), None, None, None),
    "arm_6dof": Case(
        "arm_6dof",
        str(ROOT / "urdf/arm_6dof.urdf"),
        None,
        np.array([0.0, 0.5, -1.0, 0.0, 0.5, 0.0]),
        np.array([1.0, 1.0, -0.5, 0.5, -0.5, 1.0]),
    ),
    "ur5": Case(  # controllers/ur5_mpc.toml
        "ur5",
        "ur5",
        None,
        np.array([0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0]),
        np.array([1.0, -1.0, 1.2, -1.8, -1.2, 0.5]),
    ),
    "panda": Case("panda", "panda", None, None, None),
    # the drive wheels (unbounded revolute joints, nq = 2 each) are locked: the planar root moves the base
    "tiago_planar": Case(
        "tiago_planar", "tiago_no_hand", "planar", None, None, ("wheel_left_joint", "wheel_right_joint")
    ),
    "talos": Case("talos", "talos", None, None, None),
}


@dataclass(frozen=True)
class Task:
    robot: Robot
    law: PDLaw
    q0: np.ndarray
    q_goal: np.ndarray
    urdf: Path  # what the other engines load (the robot was built from the same file)


def law_for(n: int) -> PDLaw:
    """The predictive law (cost "velocity", ω0 = 5 rad/s, ζ = 0.8) on n joints: kp = 25, kd = 8."""
    hz = horizon_from_natural(OMEGA0, ZETA, COST)
    return predictive_law(hz.h, hz.rho, COST, n)


def urdf_path(source: str) -> Path:
    return Path(source) if source.endswith(".urdf") else erd_urdf(source)[0]


def task(name: str, urdf: Path | None = None) -> Task:
    """The robot of ``CASES[name]`` (from ``urdf`` when given: an engine copy), its law, q0 and goal."""
    case = CASES[name]
    path = urdf or urdf_path(case.source)
    robot = load_robot(str(path) if urdf else case.source, case.root_joint, load_visuals=False)
    if case.locked:
        robot = robot.locked(list(case.locked), robot.neutral())
    q0 = case.q0 if case.q0 is not None else robot.integrate(robot.neutral(), np.full(robot.nv, 0.2))
    goal = case.q_goal if case.q_goal is not None else robot.integrate(q0, np.full(robot.nv, 0.3))
    return Task(robot, law_for(robot.nv), q0, goal, Path(path))


# --- URDF copies for MuJoCo and Drake ---------------------------------------------------------------


def physically_valid(inertial: ET.Element) -> bool:
    """Make one <inertial> acceptable to MuJoCo and Drake; return whether it changed.

    The thesis arms use idealised bodies: point masses (zero inertia) and an inertia about the joint axis
    only, which violate the triangle inequality (Ixx + Iyy >= Izz, ...). Each principal moment is raised
    to at least half the largest (and to 1e-6 kg m²), a massless body gets 1e-3 kg. Benchmarks then load
    this copy in every engine, mmpc included, so all integrate the same dynamics.
    """
    mass, inertia = inertial.find("mass"), inertial.find("inertia")
    changed = False
    if mass is not None and float(mass.get("value", "0")) < 1e-3:
        mass.set("value", "0.001")
        changed = True
    if inertia is None:
        return changed
    if any(abs(float(inertia.get(k, "0"))) > 0 for k in ("ixy", "ixz", "iyz")):
        return changed  # not principal axes: leave it to the engine's own check
    d = {k: float(inertia.get(k, "0")) for k in ("ixx", "iyy", "izz")}
    low = max(0.5 * max(d.values()), 1e-6)
    for k, value in d.items():
        if value < low:
            inertia.set(k, repr(low))
            changed = True
    return changed


def engine_urdf(source: str, out_dir: Path, *, make_valid: bool) -> Path:
    """A copy of the robot's URDF without visuals, collisions, transmissions or gazebo tags, and with a
    MuJoCo ``<compiler>`` (no static-body fusion, no inertia balancing), written into ``out_dir``."""
    tree = ET.parse(urdf_path(source))
    root = tree.getroot()
    for parent in list(root.iter()):
        for child in list(parent):
            if child.tag in ("visual", "collision", "transmission", "gazebo"):
                parent.remove(child)
    if make_valid:
        for inertial in root.iter("inertial"):
            physically_valid(inertial)
    ext = ET.SubElement(root, "mujoco")
    ET.SubElement(ext, "compiler", {"discardvisual": "true", "fusestatic": "false", "balanceinertia": "false"})
    path = out_dir / f"{Path(urdf_path(source)).stem}.engines.urdf"
    tree.write(path)
    return path


def root_link(urdf: Path) -> str:
    """The URDF's root link (Drake floats it unless it is welded; Pinocchio fixes it at the origin)."""
    root = ET.parse(urdf).getroot()
    children = {j.find("child").get("link") for j in root.iter("joint")}
    return next(link.get("name") for link in root.iter("link") if link.get("name") not in children)


def engine_task(name: str) -> tuple[Task, tempfile.TemporaryDirectory]:
    """The task loaded from its engine URDF copy (thesis arms: physically valid inertias)."""
    tmp = tempfile.TemporaryDirectory(prefix="mmpc-bench-")
    thesis = CASES[name].source.startswith(str(ROOT))
    path = engine_urdf(CASES[name].source, Path(tmp.name), make_valid=thesis)
    return task(name, path), tmp


# --- timing ---------------------------------------------------------------------------------------------


@dataclass
class Timing:
    """Seconds per run, one entry per repetition, and what the last run returned."""

    runs: list[float]
    result: object = None

    @property
    def best(self) -> float:
        return min(self.runs)

    @property
    def median(self) -> float:
        return statistics.median(self.runs)


def interleaved(runners: Mapping[str, Callable[[], object]], reps: int, clock: str = "cpu") -> dict[str, Timing]:
    """Time every runner ``reps`` times, round-robin, so that load changes hit all of them alike.

    ``clock="cpu"``: this process's CPU time (``time.process_time``; every contender is single-threaded),
    which leaves out the time the shared machine gives to other processes; ``"wall"``: ``perf_counter``.
    """
    timer = time.process_time if clock == "cpu" else time.perf_counter
    out = {name: Timing([]) for name in runners}
    for _ in range(reps):
        for name, fn in runners.items():
            t0 = timer()
            result = fn()
            out[name].runs.append(timer() - t0)
            out[name].result = result
    return out


def paired_ratio(a: Timing, b: Timing) -> float:
    """The median over repetitions of a's time over b's in the same repetition: on a shared machine, where
    the speed drifts from one repetition to the next, a steadier ratio than best over best."""
    return statistics.median(x / y for x, y in zip(a.runs, b.runs, strict=True))


def version(dist: str) -> str | None:
    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return None


def machine() -> dict[str, object]:
    """nproc, CPU model, load and the versions the numbers depend on."""
    cpu = platform.processor() or "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    load = os.getloadavg() if hasattr(os, "getloadavg") else None
    return {
        "nproc": os.cpu_count(),
        "cpu": cpu,
        "loadavg": None if load is None else [round(x, 2) for x in load],
        "python": platform.python_version(),
        "versions": {d: version(d) for d in ("pin", "numpy", "mujoco", "drake")},
    }
