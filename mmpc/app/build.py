"""From a validated :class:`~mmpc.app.spec.Spec` to live objects: robot, outer law, controller, settings.

Controller kinds (``[controller] kind``):

* ``fl-mpc``: computed torque + the thesis's predictive law (gains from omega0+zeta, h+rho, or kp+kd);
* ``fl-lq``: computed torque + LQ (``r``, ``q_pos``, ``q_vel``);
* ``fl-pd``: computed torque + given ``kp``, ``kd``;
* ``pid``: independent-joint PID, no dynamics compensation;
* ``package.module:ClassName``: a researcher's own controller, constructed as
  ``ClassName(robot=robot, reference=reference, **params)`` with ``[controller.params]``.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import Any

import numpy as np

from mmpc.app.spec import Spec, vector
from mmpc.control.gains import Horizon, horizon_from_gains
from mmpc.control.laws import PDLaw
from mmpc.control.lq import lq_law
from mmpc.control.predictive import horizons_from_natural, predictive_law
from mmpc.errors import MmpcError, SingularityError, SpecError
from mmpc.robot import Robot, load_robot
from mmpc.sim import SimSettings


@dataclass(frozen=True)
class LawReport:
    """What ``mmpc run --json`` reports of a controller: one entry per controlled output."""

    kind: str
    kp: list[float] | None
    kd: list[float] | None
    h: list[float | None] | None
    rho: list[float | None] | None

    def as_dict(self) -> dict[str, Any]:
        return {"kind": self.kind, "kp": self.kp, "kd": self.kd, "h": self.h, "rho": self.rho}


def build_robot(spec: Spec, *, load_visuals: bool = False) -> Robot:
    """The robot of ``[robot]`` (a URDF path is relative to the spec file)."""
    r = spec.section("robot")
    # an absolute path: recordings name the robot they were made with, to be rendered from anywhere
    source = str(spec.resolve(r["urdf"]).resolve()) if "urdf" in r else r["name"]
    return load_robot(
        source, r.get("root_joint"), r.get("ee_frame"), load_visuals=load_visuals, gravity=r.get("gravity")
    )


def build_plant_robot(spec: Spec, robot: Robot) -> Robot:
    """The plant's robot: the controller's, or a perturbed copy when ``[plant]`` asks for mismatch."""
    p = spec.section("plant")
    out = robot
    if "inertia_scale" in p:
        out = out.with_scaled_inertias(
            np.asarray(vector(spec, "plant", "inertia_scale", robot.model.njoints - 1))
            if isinstance(p["inertia_scale"], list)
            else p["inertia_scale"]
        )
    if p.get("payload", 0.0) > 0:
        out = out.with_payload(p["payload"])
    return out


def build_settings(spec: Spec, nu: int | None = None) -> SimSettings:
    """``[sim]`` as :class:`SimSettings`; with ``nu`` (number of actuators) a tau_limit vector is length-checked."""
    s = dict(spec.section("sim"))
    if isinstance(s.get("tau_limit"), list):
        if nu is not None:
            vector(spec, "sim", "tau_limit", nu)
        s["tau_limit"] = tuple(s["tau_limit"])
    try:
        return SimSettings(duration=spec.section("task")["duration"], **s)
    except MmpcError as exc:
        raise SpecError(f"{spec.path}: {exc}") from None


def _horizons(kp: np.ndarray, kd: np.ndarray, cost: str) -> list[Horizon | None]:
    out: list[Horizon | None] = []
    for a, b in zip(kp, kd, strict=True):
        try:
            out.append(horizon_from_gains(float(a), float(b), cost))
        except MmpcError:
            out.append(None)  # these gains are no predictive law of this cost (eq. 4.11 has no solution)
    return out


def build_law(spec: Spec, section: str, n: int) -> tuple[PDLaw, LawReport]:
    """The outer double-integrator law of ``[controller]`` (or ``[base_controller]``) for ``n`` outputs."""
    c = spec.section(section)
    kind = c["kind"]
    try:
        if kind in ("fl-mpc", "fl-cmpc"):
            cost = c.get("cost", "velocity")
            effort_on = c.get("effort_on", "tracking")
            if "omega0" in c:
                hz = horizons_from_natural(
                    np.asarray(vector(spec, section, "omega0", n)),
                    np.asarray(vector(spec, section, "zeta", n)),
                    cost,
                    n,
                )
            elif "h" in c:
                hz = [
                    Horizon(a, b)
                    for a, b in zip(vector(spec, section, "h", n), vector(spec, section, "rho", n), strict=True)
                ]
            else:
                kp, kd = np.asarray(vector(spec, section, "kp", n)), np.asarray(vector(spec, section, "kd", n))
                hz = _horizons(kp, kd, cost)
                if any(x is None for x in hz):
                    raise SpecError(
                        f"{spec.where(section)}: kp={kp.tolist()}, kd={kd.tolist()} are not gains of "
                        f"the '{cost}' predictive law (eq. 4.11 has no h > 0, rho >= 0)"
                    )
            law = predictive_law([x.h for x in hz], [x.rho for x in hz], cost, n, effort_on)
            return law, LawReport(kind, law.kp.tolist(), law.kd.tolist(), [x.h for x in hz], [x.rho for x in hz])
        if kind == "fl-lq":
            if "r" not in c:
                raise spec.error(section, "r", "missing (the LQ input weight R of eq. 2.49)")
            law = lq_law(
                np.asarray(vector(spec, section, "q_pos", n, c.get("q_pos", 1.0))),
                np.asarray(vector(spec, section, "q_vel", n, c.get("q_vel", 0.0))),
                np.asarray(vector(spec, section, "r", n)),
                n,
            )
        elif kind == "fl-pd":
            for key in ("kp", "kd"):
                if key not in c:
                    raise spec.error(section, key, "missing")
            law = PDLaw.create(vector(spec, section, "kp", n), vector(spec, section, "kd", n), n)
        else:
            raise spec.error(section, "kind", f"'{kind}' has no double-integrator law")
    except SpecError:
        raise
    except MmpcError as exc:
        raise SpecError(f"{spec.where(section)}: {exc}") from None
    hz = _horizons(law.kp, law.kd, c.get("cost", "velocity"))
    return law, LawReport(
        kind, law.kp.tolist(), law.kd.tolist(), [x.h if x else None for x in hz], [x.rho if x else None for x in hz]
    )


def import_controller(spec: Spec, section: str, **kwargs: Any) -> Any:
    """A researcher's controller from ``kind = "package.module:ClassName"`` and ``[controller.params]``."""
    c = spec.section(section)
    target = c["kind"]
    module_name, _, class_name = target.partition(":")
    if not module_name or not class_name:
        raise spec.error(section, "kind", f"'{target}' is not a known kind nor 'package.module:ClassName'")
    try:
        module = importlib.import_module(module_name)
    except ImportError as exc:
        raise spec.error(section, "kind", f"cannot import '{module_name}': {exc}") from None
    cls = getattr(module, class_name, None)
    if cls is None:
        raise spec.error(section, "kind", f"module '{module_name}' has no '{class_name}'")
    params = c.get("params", {})
    try:
        ctrl = cls(**kwargs, **params)
    except TypeError as exc:
        raise spec.error(section, "params", f"{class_name}(...) rejected the parameters: {exc}") from None
    except MmpcError:
        raise
    except Exception as exc:  # a researcher's constructor may raise anything: one line, naming the class
        raise spec.error(section, "kind", f"{class_name}(...) failed: {type(exc).__name__}: {exc}") from None
    for method in ("reset", "__call__"):
        if not callable(getattr(ctrl, method, None)):
            raise spec.error(section, "kind", f"{target} has no {method}() (see mmpc.control.protocol.Controller)")
    return ctrl


def build_io_linearization(spec: Spec, base: Any) -> Any:
    """The I/O linearization (eq. 3.30–3.37) about the point C of ``[controller] offset`` for a DiffDriveModel.

    Raises:
        SpecError: the offset is missing or not two numbers.
        SingularityError: C on the wheel axis (x_c^a = 0), naming the key.
    """
    from mmpc.control.io_linearization import IOLinearization

    if "offset" not in spec.section("controller"):
        raise spec.error("controller", "offset", "missing (point C [x_c^a, y_c^a] in the base frame, m; eq. 3.30)")
    x_ca, y_ca = vector(spec, "controller", "offset", 2)
    try:
        return IOLinearization(base, x_ca, y_ca)
    except SingularityError as exc:
        raise SingularityError(f"{spec.where('controller', 'offset')}: {exc}") from None
