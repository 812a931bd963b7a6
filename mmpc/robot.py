"""Robot: a URDF or an example-robot-data model turned into Pinocchio, with its dynamics terms.

The dynamics follow the standard rigid-body form (thesis eq. 2.13)::

    tau = M(q) a + C(q, v) v + g(q)

with M from CRBA, C from Pinocchio's Coriolis matrix (so that Mdot - 2C is skew-symmetric), g the
generalized gravity, RNEA for the inverse dynamics and ABA for the forward dynamics.
"""

from __future__ import annotations

import contextlib
import io
import os
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pinocchio as pin

from mmpc.errors import RobotLoadError
from mmpc.urdf_check import check_urdf
from mmpc.validate import require

#: Root joints ``load_robot`` can add. ``"planar"`` is x, y, yaw as three scalar joints (prismatic x,
#: prismatic y, revolute z, named root_x, root_y, root_yaw), so that q = [x, y, theta, ...] and
#: v = [xdot, ydot, thetadot, ...] in the world frame: the generalized coordinates of the thesis (eq. 3.1, 3.9).
#: ``"planar_se2"`` is Pinocchio's native JointModelPlanar (body-frame velocity, unit-complex angle: nq = nv + 1).
ROOT_JOINTS = ("planar", "planar_se2", "freeflyer")

#: End-effector frames of the example-robot-data models mmpc knows.
DEFAULT_EE_FRAMES = {
    "ur5": "tool0",
    "ur10": "tool0",
    "ur3": "tool0",
    "panda": "panda_hand_tcp",
    "tiago": "arm_tool_link",
    "tiago_no_hand": "arm_tool_link",
    "tiago_dual": "arm_left_tool_link",
}

#: Bound on the planar root's x, y [m] (Pinocchio needs finite limits for random configurations).
PLANAR_BOUND = 1.0e3


def _planar_root() -> tuple[pin.Model, int]:
    """x, y, yaw as three scalar joints on massless bodies, and the frame to attach the robot to.

    Three separate joints rather than one ``JointModelComposite``: Pinocchio 4.1's
    ``computeCoriolisMatrix`` is wrong for composite joints (C v differs from RNEA's; see docs/design.md).
    """
    root = pin.Model()
    eye = pin.SE3.Identity()
    effort = velocity = np.array([1.0e3])
    parent = 0
    bounds = {"root_x": PLANAR_BOUND, "root_y": PLANAR_BOUND, "root_yaw": np.pi}
    for name, joint in (
        ("root_x", pin.JointModelPX()),
        ("root_y", pin.JointModelPY()),
        ("root_yaw", pin.JointModelRZ()),
    ):
        b = np.array([bounds[name]])
        parent = root.addJoint(parent, joint, eye, name, effort, velocity, -b, b)
        root.addJointFrame(parent)
    frame = root.addFrame(pin.Frame("root_link", parent, eye, pin.FrameType.OP_FRAME))
    return root, frame


@dataclass(frozen=True)
class RobotSource:
    """Where a robot came from: enough to rebuild it (in a worker process, for instance)."""

    source: str  # URDF path or example-robot-data name
    root_joint: str | None
    urdf_path: str
    package_dirs: tuple[str, ...]
    ee_frame: str
    gravity: float | None = None  # [m/s²] along −z; None: Pinocchio's default (9.81)
    #: What was done to the loaded robot, in order: ("payload", mass, frame), ("inertia_scale", scales) or
    #: ("lock", joint names, q_ref) — :meth:`Robot.with_payload`, :meth:`Robot.with_scaled_inertias`,
    #: :meth:`Robot.locked`; :func:`reload_robot` replays them.
    changes: tuple[tuple, ...] = ()

    def changed(self, *change: object) -> RobotSource:
        return replace(self, changes=(*self.changes, tuple(change)))


class Robot:
    """One robot: Pinocchio model and data, visual geometry, and the end-effector frame.

    Every method returns fresh arrays (Pinocchio's results live in ``data`` and are overwritten by the
    next call).
    """

    def __init__(
        self,
        model: pin.Model,
        visual_model: pin.GeometryModel | None,
        source: RobotSource,
    ) -> None:
        self.model = model
        self.data = model.createData()
        self.visual_model = visual_model
        self.source = source
        if not model.existFrame(source.ee_frame):
            raise RobotLoadError(f"{source.source}: end-effector frame '{source.ee_frame}' does not exist")
        self.ee_frame_id = model.getFrameId(source.ee_frame)

    # --- sizes and configuration space --------------------------------------------------------------
    @property
    def name(self) -> str:
        return self.model.name

    @property
    def nq(self) -> int:
        return self.model.nq

    @property
    def nv(self) -> int:
        return self.model.nv

    @property
    def joint_names(self) -> list[str]:
        return [self.model.names[i] for i in range(1, self.model.njoints)]

    def neutral(self) -> np.ndarray:
        return pin.neutral(self.model)

    def integrate(self, q: np.ndarray, dv: np.ndarray) -> np.ndarray:
        """q ⊕ dv on the configuration manifold (needed wherever nq != nv)."""
        return pin.integrate(self.model, q, dv)

    def difference(self, q0: np.ndarray, q1: np.ndarray) -> np.ndarray:
        """The velocity dv such that q0 ⊕ dv = q1."""
        return pin.difference(self.model, q0, q1)

    def random_configuration(self, rng: np.random.Generator) -> np.ndarray:
        """A random configuration within the (bounded) joint limits, drawn from ``rng``.

        Pinocchio's own ``randomConfiguration`` uses a global generator (not reproducible from a seed) and
        returns inf on unbounded joints, so the sampling is done here: q uniform within the limits (±π where a
        limit is infinite), then normalised (unit-complex angles of continuous joints).
        """
        lo = self.model.lowerPositionLimit
        hi = self.model.upperPositionLimit
        lo = np.where(np.isfinite(lo), lo, -np.pi)
        hi = np.where(np.isfinite(hi), hi, np.pi)
        q = rng.uniform(lo, hi)
        return pin.normalize(self.model, q)

    # --- dynamics terms ---------------------------------------------------------------------------
    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """M(q) [kg m²] from CRBA, symmetric (eq. 2.27 for the 2-DOF arm)."""
        M = pin.crba(self.model, self.data, q)
        return np.triu(M) + np.triu(M, 1).T

    def coriolis_matrix(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """C(q, v) such that C(q, v) v is the Coriolis/centrifugal vector and Mdot - 2C is skew."""
        return pin.computeCoriolisMatrix(self.model, self.data, q, v).copy()

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """g(q) [N m], the generalized gravity."""
        return pin.computeGeneralizedGravity(self.model, self.data, q).copy()

    def nonlinear_effects(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """C(q, v) v + g(q) [N m]."""
        return pin.nonLinearEffects(self.model, self.data, q, v).copy()

    def inverse_dynamics(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """tau = M a + C v + g by RNEA [N m]."""
        return pin.rnea(self.model, self.data, q, v, a).copy()

    def forward_dynamics(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """a = M⁻¹ (tau - C v - g) by ABA [rad/s² or m/s²]."""
        return pin.aba(self.model, self.data, q, v, tau).copy()

    def kinetic_energy(self, q: np.ndarray, v: np.ndarray) -> float:
        """½ vᵀ M(q) v [J]."""
        return float(pin.computeKineticEnergy(self.model, self.data, q, v))

    def potential_energy(self, q: np.ndarray) -> float:
        """Gravitational potential energy [J] (zero at the world origin's height)."""
        return float(pin.computePotentialEnergy(self.model, self.data, q))

    # --- frames ---------------------------------------------------------------------------------
    def frame_id(self, frame: str | None) -> int:
        if frame is None:
            return self.ee_frame_id
        if not self.model.existFrame(frame):
            raise RobotLoadError(f"{self.source.source}: frame '{frame}' does not exist")
        return self.model.getFrameId(frame)

    def frame_placement(self, q: np.ndarray, frame: str | None = None) -> pin.SE3:
        """World placement of ``frame`` (default: the end effector)."""
        fid = self.frame_id(frame)
        pin.framesForwardKinematics(self.model, self.data, q)
        return pin.SE3(self.data.oMf[fid])

    def ee_placement(self, q: np.ndarray) -> pin.SE3:
        return self.frame_placement(q)

    def ee_position(self, q: np.ndarray) -> np.ndarray:
        """End-effector position in the world frame [m]."""
        return self.frame_placement(q).translation.copy()

    def frame_jacobian(
        self,
        q: np.ndarray,
        frame: str | None = None,
        reference: pin.ReferenceFrame = pin.LOCAL_WORLD_ALIGNED,
    ) -> np.ndarray:
        """6 x nv Jacobian of ``frame`` (linear rows first), expressed in ``reference``."""
        fid = self.frame_id(frame)
        return pin.computeFrameJacobian(self.model, self.data, q, fid, reference).copy()

    def ee_jacobian(self, q: np.ndarray) -> np.ndarray:
        """3 x nv Jacobian of the end-effector position in the world frame."""
        return self.frame_jacobian(q)[:3]

    def with_payload(self, mass: float, frame: str | None = None) -> Robot:
        """A copy carrying a point mass ``mass`` [kg] at ``frame`` (default: the end effector)."""
        require(
            bool(np.isfinite(mass) and mass >= 0), RobotLoadError, f"payload mass {mass!r} must be a finite number >= 0"
        )
        out = self.copy()
        f = out.model.frames[out.frame_id(frame)]
        point = pin.Inertia(float(mass), f.placement.translation.copy(), np.zeros((3, 3)))
        out.model.inertias[f.parentJoint] = out.model.inertias[f.parentJoint] + point
        out.data = out.model.createData()
        out.source = self.source.changed("payload", float(mass), frame)
        return out

    def with_scaled_inertias(self, scale: float | np.ndarray) -> Robot:
        """A copy whose body masses and rotational inertias are multiplied by ``scale`` (one per joint body,
        or one for all): the link mass/inertia errors of a robustness study."""
        scales = np.broadcast_to(np.asarray(scale, dtype=float), (self.model.njoints - 1,))
        ok = bool(np.all(np.isfinite(scales)) and np.all(scales >= 0))
        require(ok, RobotLoadError, f"inertia scale {scale!r} must be finite and >= 0")
        out = self.copy()
        for j, k in enumerate(scales, start=1):
            body = out.model.inertias[j]
            out.model.inertias[j] = pin.Inertia(body.mass * k, body.lever.copy(), body.inertia * k)
        out.data = out.model.createData()
        out.source = self.source.changed("inertia_scale", tuple(float(k) for k in scales))
        return out

    def locked(self, joints: list[str], q_ref: np.ndarray) -> Robot:
        """A copy with ``joints`` locked at their value in ``q_ref`` (Pinocchio's reduced model).

        Used for the decoupled models of a mobile manipulator (thesis chapter 4): the arm on a locked base,
        or the base carrying a frozen arm.
        """
        ids = []
        for name in joints:
            if not self.model.existJointName(name):
                raise RobotLoadError(f"{self.source.source}: joint '{name}' does not exist")
            ids.append(self.model.getJointId(name))
        q_ref = np.asarray(q_ref, dtype=float)
        reduced = pin.buildReducedModel(self.model, ids, q_ref)
        reduced.name = self.model.name
        return Robot(reduced, None, self.source.changed("lock", tuple(joints), tuple(float(x) for x in q_ref)))

    def copy(self) -> Robot:
        """An independent Robot (own model and data), for mismatch studies or threads."""
        vis = None if self.visual_model is None else self.visual_model.copy()
        return Robot(self.model.copy(), vis, self.source)


def _erd_urdf(name: str) -> tuple[Path, list[Path]]:
    from example_robot_data import robots_loader

    loader = robots_loader.ROBOTS.get(name)
    if loader is None:
        known = ", ".join(sorted(robots_loader.ROBOTS))
        raise RobotLoadError(f"unknown robot '{name}': not a URDF path nor an example-robot-data name ({known})")
    model_path = Path(robots_loader.getModelPath(loader.path))
    urdf = model_path / loader.path / loader.urdf_subpath / loader.urdf_filename
    return urdf, [model_path, model_path.parent, model_path.parent.parent]


def _default_ee_frame(model: pin.Model, name: str) -> str:
    if name in DEFAULT_EE_FRAMES:
        return DEFAULT_EE_FRAMES[name]
    for candidate in ("ee", "end_effector", "tool0", "ee_link", "base_link"):
        if model.existFrame(candidate):
            return candidate
    return model.frames[len(model.frames) - 1].name


def load_robot(
    source: str | os.PathLike[str],
    root_joint: str | None = None,
    ee_frame: str | None = None,
    *,
    load_visuals: bool = True,
    gravity: float | None = None,
) -> Robot:
    """Load a robot from a URDF path or an example-robot-data name.

    Args:
        source: path to a ``.urdf`` file, or a name such as ``"ur5"``, ``"panda"``, ``"tiago_no_hand"``.
        root_joint: ``None`` (fixed base), ``"planar"`` (x, y, yaw for a mobile base), ``"planar_se2"``
            or ``"freeflyer"``.
        ee_frame: the end-effector frame; default ``ee`` for the thesis robots and the tool frame of the
            known example-robot-data models.
        load_visuals: also build the visual geometry (needed for rendering).
        gravity: gravity magnitude [m/s²] along −z (default: Pinocchio's 9.81).

    Raises:
        RobotLoadError: the file is not a valid URDF (with the reason), a mesh is missing, or the name is
            unknown.

    Examples:
        >>> import numpy as np
        >>> from mmpc import load_robot
        >>> robot = load_robot("ur5", load_visuals=False)
        >>> robot.name, robot.nq, robot.nv
        ('ur5', 6, 6)
        >>> np.round(robot.gravity(robot.neutral()), 3).tolist()  # G(q) [N m]
        [0.0, -59.171, -15.684, -0.0, 0.0, 0.0]
    """
    text = os.fspath(source)
    path = Path(text)
    if path.suffix.lower() in (".urdf", ".xml") or path.exists():
        urdf, package_dirs = path.resolve() if path.exists() else path, [path.parent.resolve()]
        name = path.stem
    else:
        urdf, package_dirs = _erd_urdf(text)
        name = text
    check_urdf(urdf, package_dirs)
    ok = root_joint is None or root_joint in ROOT_JOINTS
    require(ok, RobotLoadError, f"root_joint '{root_joint}' is not one of {', '.join(ROOT_JOINTS)}")
    stderr = io.StringIO()
    try:
        with contextlib.redirect_stderr(stderr):
            if root_joint == "planar_se2":
                model = pin.buildModelFromUrdf(str(urdf), pin.JointModelPlanar())
            elif root_joint == "freeflyer":
                model = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())
            else:
                model = pin.buildModelFromUrdf(str(urdf))
            visual_model = None
            if load_visuals:
                visual_model = pin.buildGeomFromUrdf(
                    model, str(urdf), pin.GeometryType.VISUAL, package_dirs=[str(d) for d in package_dirs]
                )
    except (ValueError, RuntimeError) as exc:
        detail = stderr.getvalue().strip().replace("\n", " ")
        raise RobotLoadError(f"{urdf}: Pinocchio cannot build it: {exc} {detail}".strip()) from None
    if root_joint == "planar":
        root, frame = _planar_root()
        if visual_model is None:
            model = pin.appendModel(root, model, frame, pin.SE3.Identity())
        else:
            model, visual_model = pin.appendModel(
                root, model, pin.GeometryModel(), visual_model, frame, pin.SE3.Identity()
            )
        model.name = Path(urdf).stem
    elif root_joint == "planar_se2":
        _bound_planar_root(model)
    if gravity is not None:
        ok = bool(np.isfinite(gravity) and gravity >= 0)
        require(ok, RobotLoadError, f"gravity = {gravity!r} must be a finite number >= 0 [m/s²]")
        model.gravity = pin.Motion(np.array([0.0, 0.0, -float(gravity), 0.0, 0.0, 0.0]))
    src = RobotSource(
        source=text,
        root_joint=root_joint,
        urdf_path=str(urdf),
        package_dirs=tuple(str(d) for d in package_dirs),
        ee_frame=ee_frame or _default_ee_frame(model, name),
        gravity=None if gravity is None else float(gravity),
    )
    return Robot(model, visual_model, src)


def _bound_planar_root(model: pin.Model) -> None:
    """Give the planar root finite position limits so that sampling and checks stay finite."""
    lo = model.lowerPositionLimit.copy()
    hi = model.upperPositionLimit.copy()
    lo[:2], hi[:2] = -PLANAR_BOUND, PLANAR_BOUND
    model.lowerPositionLimit = lo
    model.upperPositionLimit = hi


def reload_robot(source: RobotSource, *, load_visuals: bool = False) -> Robot:
    """Rebuild a robot from its :class:`RobotSource` (e.g. in a worker process), its changes replayed."""
    robot = load_robot(
        source.source, source.root_joint, source.ee_frame, load_visuals=load_visuals, gravity=source.gravity
    )
    for kind, *args in source.changes:
        if kind == "payload":
            robot = robot.with_payload(*args)
        elif kind == "inertia_scale":
            robot = robot.with_scaled_inertias(np.asarray(args[0]))
        elif kind == "lock":
            robot = robot.locked(list(args[0]), np.asarray(args[1]))
        else:
            raise RobotLoadError(f"{source.source}: unknown robot change {kind!r}")
    return robot
