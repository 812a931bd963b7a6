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
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from mmpc.errors import RobotLoadError
from mmpc.robot_build import (
    bound_planar_root,
    check_bodies,
    default_ee_frame,
    erd_urdf,
    planar_root,
    visual_geometry,
)
from mmpc.urdf_check import check_urdf
from mmpc.validate import require

if TYPE_CHECKING:
    from mmpc.compose import Composition

#: Root joints ``load_robot`` can add. ``"planar"`` is x, y, yaw as three scalar joints (prismatic x,
#: prismatic y, revolute z, named root_x, root_y, root_yaw), so that q = [x, y, theta, ...] and
#: v = [xdot, ydot, thetadot, ...] in the world frame: the generalized coordinates of the thesis (eq. 3.1, 3.9).
#: ``"planar_se2"`` is Pinocchio's native JointModelPlanar (body-frame velocity, unit-complex angle: nq = nv + 1).
ROOT_JOINTS = ("planar", "planar_se2", "freeflyer")


@dataclass(frozen=True)
class RobotSource:
    """Where a robot came from: enough to rebuild it (in a worker process, for instance)."""

    source: str  # URDF path or example-robot-data name
    root_joint: str | None
    urdf_path: str
    package_dirs: tuple[str, ...]  # the folders given to load_robot (absolute), searched first for package://
    ee_frame: str
    gravity: float | None = None  # [m/s²] along −z; None: Pinocchio's default (9.81)
    #: What was done to the loaded robot, in order: ("payload", mass, frame), ("inertia_scale", scales) or
    #: ("lock", joint names, q_ref) — :meth:`Robot.with_payload`, :meth:`Robot.with_scaled_inertias`,
    #: :meth:`Robot.locked`; :func:`reload_robot` replays them.
    changes: tuple[tuple, ...] = ()
    #: A mobile manipulator composed from an arm and a base (:func:`mmpc.compose.compose_mobile_manipulator`):
    #: its recipe, which :func:`reload_robot` replays (``source`` is then a description, not a file).
    composition: Composition | None = None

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
        inertia_warnings: tuple[str, ...] = (),
    ) -> None:
        self.model = model
        self.data = model.createData()
        self.visual_model = visual_model
        self.source = source
        #: One line per link whose inertia breaks the triangle inequality (loaded, but not a physical body).
        self.inertia_warnings = tuple(inertia_warnings)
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
        or the base carrying a frozen arm, and for ``[robot] lock_joints`` (casters, suspensions, fingers). The
        visual model, when there is one, is reduced with it.
        """
        ids = []
        for name in joints:
            if not self.model.existJointName(name):
                raise RobotLoadError(f"{self.source.source}: joint '{name}' does not exist")
            ids.append(self.model.getJointId(name))
        q_ref = np.asarray(q_ref, dtype=float)
        visual = None
        if self.visual_model is None:
            reduced = pin.buildReducedModel(self.model, ids, q_ref)
        else:  # the visuals follow (a render of a robot with locked joints)
            reduced, visual = pin.buildReducedModel(self.model, self.visual_model, ids, q_ref)
        reduced.name = self.model.name
        src = self.source.changed("lock", tuple(joints), tuple(float(x) for x in q_ref))
        return Robot(reduced, visual, src, self.inertia_warnings)

    def copy(self) -> Robot:
        """An independent Robot (own model and data), for mismatch studies or threads."""
        vis = None if self.visual_model is None else self.visual_model.copy()
        return Robot(self.model.copy(), vis, self.source, self.inertia_warnings)

    @property
    def effort_limit(self) -> np.ndarray:
        """The URDF's effort limit per velocity coordinate [N m or N] (nv,); inf or 0 where it gives none."""
        return self.model.effortLimit.copy()


def load_robot(
    source: str | os.PathLike[str],
    root_joint: str | None = None,
    ee_frame: str | None = None,
    *,
    load_visuals: bool = True,
    gravity: float | None = None,
    package_dirs: Sequence[str | os.PathLike[str]] = (),
) -> Robot:
    """Load a robot from a URDF path or an example-robot-data name.

    Args:
        source: path to a ``.urdf`` file, or a name such as ``"ur5"``, ``"panda"``, ``"tiago_no_hand"``.
        root_joint: ``None`` (fixed base), ``"planar"`` (x, y, yaw for a mobile base), ``"planar_se2"``
            or ``"freeflyer"``.
        ee_frame: the end-effector frame; without it, the known frames of :mod:`mmpc.robot_build` (the tool
            frame of known example-robot-data models, ``ee``/``tool0``/..., a serial robot's tip, a bare
            base's root link), else an error listing the candidates.
        load_visuals: also build the visual geometry (needed for rendering); only then must the meshes exist.
        gravity: gravity magnitude [m/s²] along −z (default: Pinocchio's 9.81).
        package_dirs: folders searched first for ``package://`` meshes (then ``ROS_PACKAGE_PATH``,
            ``AMENT_PREFIX_PATH`` and the URDF's ancestors: :mod:`mmpc.packages`).

    Raises:
        RobotLoadError: the file is not a valid URDF (with the reason), a model is not physical (negative or
            non-finite mass, inertia not positive semi-definite, non-finite origin or limit, zero axis), a
            mesh is missing when visuals are loaded, the name is unknown or the end effector is not known.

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
    given = [Path(d).resolve() for d in package_dirs]
    if path.suffix.lower() in (".urdf", ".xml") or path.exists():
        urdf, dirs = path.resolve() if path.exists() else path, list(given)
        name = path.stem
    else:
        urdf, erd_dirs = erd_urdf(text)
        dirs = [*given, *erd_dirs]
        name = text
    report = check_urdf(urdf, dirs, meshes=load_visuals)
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
    except (ValueError, RuntimeError) as exc:
        detail = stderr.getvalue().strip().replace("\n", " ")
        raise RobotLoadError(f"{urdf}: Pinocchio cannot build it: {exc} {detail}".strip()) from None
    check_bodies(model, str(urdf))
    visual_model = visual_geometry(model, urdf, report) if load_visuals else None
    if root_joint == "planar":
        root, frame = planar_root()
        if visual_model is None:
            model = pin.appendModel(root, model, frame, pin.SE3.Identity())
        else:
            model, visual_model = pin.appendModel(
                root, model, pin.GeometryModel(), visual_model, frame, pin.SE3.Identity()
            )
        model.name = Path(urdf).stem
    elif root_joint == "planar_se2":
        bound_planar_root(model)
    if gravity is not None:
        ok = bool(np.isfinite(gravity) and gravity >= 0)
        require(ok, RobotLoadError, f"gravity = {gravity!r} must be a finite number >= 0 [m/s²]")
        model.gravity = pin.Motion(np.array([0.0, 0.0, -float(gravity), 0.0, 0.0, 0.0]))
    src = RobotSource(
        source=text,
        root_joint=root_joint,
        urdf_path=str(urdf),
        package_dirs=tuple(str(d) for d in given),
        ee_frame=ee_frame or default_ee_frame(model, name, text, report),
        gravity=None if gravity is None else float(gravity),
    )
    return Robot(model, visual_model, src, report.inertia_warnings)


def reload_robot(source: RobotSource, *, load_visuals: bool = False) -> Robot:
    """Rebuild a robot from its :class:`RobotSource` (e.g. in a worker process), its changes replayed."""
    if source.composition is not None:
        from mmpc.compose import reload_composition  # mmpc.compose builds on this module

        robot = reload_composition(
            source.composition, source.ee_frame, load_visuals=load_visuals, gravity=source.gravity
        )
    else:
        robot = load_robot(
            source.source,
            source.root_joint,
            source.ee_frame,
            load_visuals=load_visuals,
            gravity=source.gravity,
            package_dirs=source.package_dirs,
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
