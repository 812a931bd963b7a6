"""A differential-drive robot (with any arm) on MuJoCo, standing on its wheels (:class:`MujocoBasePlant`).

The planar root becomes a free joint: the base has height, roll and pitch, and is held up by its wheels and
casters. The wheels roll on the ground by friction (:class:`~mmpc.sim.mujoco.contact.ContactSettings`) and may
slip; a caster (a base geometry touching the ground at the start) is a frictionless support (a swivel caster
transmits no tangential force). The controller reads q and w projected from the MuJoCo state (x, y and the yaw
of the free joint, the wheel and arm angles and rates).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from mmpc.errors import ParameterError, RobotLoadError
from mmpc.sim.mujoco.contact import ContactSettings
from mmpc.sim.mujoco.contact_log import SLIP_RATIO_SPEED, WheelContactLog
from mmpc.sim.mujoco.inertia import balance_inertias
from mmpc.sim.mujoco.model import mujoco_model
from mmpc.sim.mujoco.stepper import MujocoStepper

if TYPE_CHECKING:
    from collections.abc import Sequence

    from mmpc.base import DiffDriveModel
    from mmpc.scene import Obstacle

__all__ = ["MujocoBasePlant"]


class MujocoBasePlant(MujocoStepper):
    """A differential-drive robot (with any arm) on MuJoCo, standing on its wheels: w = eta = [φ̇_R, φ̇_L, joints].

    The planar root becomes a free joint; the controller reads q = [x, y, θ, joints (Pinocchio's layout)] with (x, y)
    the base frame's origin and θ its yaw (unwrapped across ±π), and eta from the wheel and joint rates. The pose
    rows need not satisfy the rolling constraints: the wheels may slip.

    Args:
        base: the plant's differential-drive model (its robot, planar root); the robot's inertias are made
            acceptable to MuJoCo by :func:`balance_inertias` (``inertia_changes``); the base's kinematics (wheel
            radius, eta order) are used as they are.
        contact: the contact model.
        log_every: steps between two samples of :meth:`contact_log` (slip, wheel forces).
        obstacles: the scene's obstacles (static geoms the robot collides with).

    Raises:
        RobotLoadError: see :func:`mujoco_model`, or no geometry on a driving wheel (nothing to roll on).
    """

    def __init__(
        self,
        base: DiffDriveModel,
        contact: ContactSettings | None = None,
        log_every: int = 10,
        obstacles: Sequence[Obstacle] = (),
    ) -> None:
        contact = contact or ContactSettings()
        robot, self.inertia_changes = balance_inertias(base.robot, merged=(1, 2))
        g = base.geometry
        names = base.robot.model.names
        joint_of_v = {base.robot.model.idx_vs[j]: j for j in range(1, base.robot.model.njoints)}
        wheels = {names[joint_of_v[v]]: g.wheel_radius for v in base.drive_v_index}
        spec = mujoco_model(robot, contact, free_planar_root=True, wheels=wheels, obstacles=obstacles)
        super().__init__(robot, spec)
        if not (isinstance(log_every, int) and log_every >= 1):
            raise ParameterError(f"log_every = {log_every!r} must be an integer >= 1")
        self.base = base
        self.contact = contact
        self.nw = base.nw
        self.nu = base.nu
        self.log_every = log_every
        model, m = robot.model, self.mj_model
        eta_v = [*base.drive_v_index, *base.other_v_index]
        v_joint = {model.idx_vs[j]: j for j in range(4, model.njoints)}
        joints = [v_joint[v] for v in eta_v]
        self._dof = np.array([int(m.joint(model.names[j]).dofadr[0]) for j in joints], dtype=np.intp)
        # q: scalar joints copied, unbounded (cos, sin) from the angle
        sq: list[int] = []
        spos: list[int] = []
        uq: list[int] = []
        upos: list[int] = []
        for j in range(4, model.njoints):
            adr = int(m.joint(model.names[j]).qposadr[0])
            (uq if model.nqs[j] == 2 else sq).append(model.idx_qs[j])
            (upos if model.nqs[j] == 2 else spos).append(adr)
        self._sq, self._spos = np.array(sq, dtype=np.intp), np.array(spos, dtype=np.intp)
        self._uq, self._upos = np.array(uq, dtype=np.intp), np.array(upos, dtype=np.intp)
        # actuators were added in Pinocchio joint order: ctrl index of each eta entry
        order = list(range(4, model.njoints))
        self._act = np.array([order.index(j) for j in joints], dtype=np.intp)
        self._ctrl_buf = np.zeros(m.nu)
        g = base.geometry
        self._radius = g.wheel_radius
        self._signs = g.wheel_signs
        self._axle = g.axle_midpoint
        self._wheel_bodies = [int(m.body(f"body_{model.names[v_joint[v]]}").id) for v in base.drive_v_index]
        wheel_geoms = [np.flatnonzero(m.geom_bodyid == b) for b in self._wheel_bodies]
        if any(len(x) == 0 for x in wheel_geoms):
            raise RobotLoadError(f"{robot.source.source}: a driving wheel has no geometry for MuJoCo to roll on")
        self._base_body = int(m.body("base").id)
        self._casters = self._mark_casters()
        self._f6 = np.zeros(6)
        d = self.mj_data
        self._qpos, self._qvel, self._qacc, self._ctrl = d.qpos, d.qvel, d.qacc, d.ctrl
        self._nq = robot.nq
        self._uq1 = self._uq + 1
        self._has_unbounded = bool(self._uq.size)
        self._yaw = 0.0
        self._steps = 0
        self._log: list[tuple[float, ...]] = []

    def _mark_casters(self) -> tuple[str, ...]:
        """Shapes of the base that touch the ground with the base frame on it, level (the default state), are
        casters: frictionless supports (a swivel caster transmits no tangential force)."""
        mj, m = self._mj, self.mj_model
        d = self._mj.MjData(m)
        mj.mj_forward(m, d)  # collision detection at the default state
        ground = int(m.geom("ground").id)
        found = set()
        for i in range(d.ncon):
            g1, g2 = (int(x) for x in d.contact.geom[i])
            other = g2 if g1 == ground else g1 if g2 == ground else -1
            if other >= 0 and m.geom_bodyid[other] == self._base_body:
                found.add(other)
        for g in found:
            m.geom_condim[g] = 1  # frictionless
            m.geom_priority[g] = 1  # its condim wins over the ground's
        return tuple(sorted(m.geom(g).name for g in found))

    @property
    def casters(self) -> tuple[str, ...]:
        """Names of the base geometries treated as frictionless casters."""
        return self._casters

    def set_state(self, q: np.ndarray, w: np.ndarray) -> None:
        """Place the base at (x, y, θ) of ``q`` on the ground, the joints at q, moving with v = S(q) eta."""
        m, d = self.mj_model, self.mj_data
        self._mj.mj_resetData(m, d)
        th = float(q[2])
        d.qpos[:3] = (q[0], q[1], 0.0)
        d.qpos[3:7] = (math.cos(th / 2), 0.0, 0.0, math.sin(th / 2))
        d.qpos[self._spos] = q[self._sq]
        if self._uq.size:
            d.qpos[self._upos] = np.arctan2(q[self._uq + 1], q[self._uq])
        v = self.base.velocity(q, w)
        d.qvel[:6] = (v[0], v[1], 0.0, 0.0, 0.0, v[2])
        d.qvel[self._dof] = w
        self._mj.mj_forward(m, d)  # positions and contacts of the start, for the first log sample
        self._yaw = th
        self._steps = 0
        self._log = []

    def _read(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        qpos = self._qpos  # views of the data's arrays, taken once
        x, y, _, qw, qx, qy, qz = qpos[:7].tolist()
        yaw = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
        self._yaw += math.remainder(yaw - self._yaw, 2.0 * math.pi)
        q = np.empty(self._nq)
        q[0], q[1], q[2] = x, y, self._yaw
        q[self._sq] = qpos[self._spos]
        if self._has_unbounded:
            angle = qpos[self._upos]
            q[self._uq] = np.cos(angle)
            q[self._uq1] = np.sin(angle)
        return q, self._qvel[self._dof], self._qacc[self._dof]

    def native_step(
        self, q: np.ndarray, w: np.ndarray, tau: np.ndarray, dt: float, rk4: bool
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q⁺, eta⁺, etȧ) after one MuJoCo step of ``dt`` [s] with ``tau`` [N m] (eta order) held."""
        self._configure(dt, rk4)
        d = self.mj_data
        if not self._is_current(q, w):
            self.set_state(q, w)
        self._ctrl[self._act] = tau
        self._mj.mj_step(self.mj_model, d)
        self._steps += 1
        if self._steps % self.log_every == 0:
            self._sample()
        q_next, w_next, a = self._read()
        self._q_out, self._w_out = q_next, w_next
        return q_next, w_next, a

    def _sample(self) -> None:
        """One row of the contact log after a step: the velocities at its end, the positions and contact forces
        MuJoCo computed at its start (one step apart); in Python floats, cheaper than numpy on 3-vectors."""
        mj, m, d = self._mj, self.mj_model, self.mj_data
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = d.xmat[self._base_body].tolist()
        vx, vy, vz, ax, ay, az = d.qvel[:6].tolist()  # the free joint: world linear, local angular velocity
        wx, wy, wz = r00 * ax + r01 * ay + r02 * az, r10 * ax + r11 * ay + r12 * az, r20 * ax + r21 * ay + r22 * az
        xa, ya = self._axle
        rx, ry, rz = r00 * xa + r01 * ya, r10 * xa + r11 * ya, r20 * xa + r21 * ya  # A from the base origin
        lateral = (
            r01 * (vx + wy * rz - wz * ry) + r11 * (vy + wz * rx - wx * rz) + r21 * (vz + wx * ry - wy * rx)
        )  # the velocity of A along the base's y axis
        slip_v, ratio, force = [], [], []
        f6 = self._f6
        ncon = d.ncon
        if ncon:  # the bodies touched by each contact, as arrays (no per-contact Python object)
            touched = m.geom_bodyid[d.contact.geom[:ncon]]
        xpos = d.xpos
        ox, oy, oz = xpos[self._base_body].tolist()
        rates = d.qvel[self._dof[:2]].tolist()
        for k, body in enumerate(self._wheel_bodies):
            # wheel-centre forward speed (base x axis) vs the rim speed sign * R * phi_dot; the centre is fixed on
            # the base: v = v_O + omega x r
            px, py, pz = xpos[body].tolist()
            px, py, pz = px - ox, py - oy, pz - oz
            forward = r00 * (vx + wy * pz - wz * py) + r10 * (vy + wz * px - wx * pz) + r20 * (vz + wx * py - wy * px)
            rim = self._signs[k] * self._radius * rates[k]
            slip_v.append(forward - rim)
            scale = max(abs(rim), abs(forward))
            ratio.append((rim - forward) / scale if scale > SLIP_RATIO_SPEED else 0.0)
            total = 0.0
            if ncon:
                for i in np.flatnonzero((touched == body).any(axis=1)).tolist():
                    mj.mj_contactForce(m, d, i, f6)
                    total += f6[0]
            force.append(total)
        tilt = math.acos(max(-1.0, min(1.0, r22)))
        self._log.append((self._steps * self._dt, lateral, *slip_v, *ratio, *force, tilt, float(d.qpos[2])))

    def contact_log(self) -> WheelContactLog:
        """The samples so far (:class:`WheelContactLog`)."""
        a = np.array(self._log, dtype=float).reshape(-1, 10)
        return WheelContactLog(a[:, 0], a[:, 1], a[:, 2:4], a[:, 4:6], a[:, 6:8], a[:, 8], a[:, 9])

    def rates(self, q: np.ndarray, w: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(v, etȧ) at the plant's current state under ``tau`` (MuJoCo's forward dynamics on a copy of the data).

        Raises:
            ParameterError: (q, w) is not the plant's current state (the free base's height, tilt and slip are not
                in q and w: the state cannot be rebuilt from them).
        """
        if not self._is_current(q, w):
            raise ParameterError("the MuJoCo base plant evaluates its rates at its own current state only")
        mj, m, s = self._mj, self.mj_model, self._scratch
        mj.mj_copyData(s, m, self.mj_data)
        ctrl = self._ctrl_buf.copy()
        ctrl[self._act] = tau
        s.ctrl[:] = ctrl
        mj.mj_forward(m, s)
        return self.joint_velocity(q, w), s.qacc[self._dof].copy()

    def tangent(self, q: np.ndarray, w: np.ndarray) -> np.ndarray:
        """S(q) w (the rolling kinematics; MuJoCo's base may slip, see :meth:`joint_velocity`)."""
        return self.base.velocity(q, w)

    def joint_velocity(self, q: np.ndarray, w: np.ndarray) -> np.ndarray:
        """Pinocchio's v at the plant's state: the base's real planar velocity (slip included) and the joint rates;
        S(q) w at any other (q, w)."""
        v = self.base.velocity(q, w)
        if self._is_current(q, w):
            d = self.mj_data
            R = np.asarray(d.xmat[self._base_body]).reshape(3, 3)
            v[0], v[1], v[2] = d.qvel[0], d.qvel[1], float(R[2] @ d.qvel[3:6])
        return v
