"""The controllers a robustness study compares on one joint task: the spec's own, then each other kind chosen to
be comparable (:func:`comparables`), built from typed configs through the controller registry."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

from mmpc.app.registry import controller_kind, law_of
from mmpc.app.resources import specs_dir
from mmpc.app.spec import ControllerSection, Spec, load_spec
from mmpc.control.gains import horizon_from_gains
from mmpc.robot import Robot

__all__ = ["PID_SPEC", "THESIS_OMEGA0", "THESIS_ZETA", "Candidate", "bandwidth", "comparables"]

#: Gains of the PID comparable on the thesis's 2-DOF arm (ours: the thesis gives none).
PID_SPEC = specs_dir() / "thesis_2dof_pid.toml"
#: The loop of the FL comparables when the spec's own law is no PD (pid, custom): thesis section 2.3.3.
THESIS_OMEGA0, THESIS_ZETA = 4.0, 1.0 / math.sqrt(2.0)
_PD_KINDS = ("fl-mpc", "fl-lq", "fl-pd")


@dataclass(frozen=True)
class Candidate:
    """One controller of the comparison: its ``[controller]`` (kind, registration, typed config), and how it was
    chosen."""

    label: str
    kind: str
    controller: ControllerSection
    how: str


def _section(spec: Spec, kind: str, **values: Any) -> ControllerSection:
    """``[controller]`` of the registered ``kind``: its config's defaults with ``values`` replaced, checked."""
    registration = controller_kind(kind, spec.where("controller"))  # loads the built-in kinds (a fresh worker)
    config = dataclasses.replace(registration.config(), **values)
    check = getattr(config, "check", None)
    if callable(check):
        check(spec.where("controller"))
    return dataclasses.replace(spec.controller, kind=kind, registration=registration, config=config)


def bandwidth(kp: float, kd: float) -> float:
    """-3 dB bandwidth [rad/s] of ω0²/(s² + 2ζω0 s + ω0²), ω0 = √kp, ζ = kd/(2ω0); it is ω0 at ζ = 1/√2."""
    w0 = math.sqrt(kp)
    c = 1.0 - 2.0 * (kd / (2.0 * w0)) ** 2
    return w0 * math.sqrt(c + math.sqrt(c * c + 1.0))


def comparables(spec: Spec, robot: Robot) -> list[Candidate]:
    """The spec's controller, then each other kind on the same task, chosen to be comparable:

    * ``fl-mpc``: the spec's outer gains (kp, kd) as a predictive law (cost ``velocity`` when every
      kd² >= 2 kp, ``effort`` when every kd² <= 2 kp; eq. 4.11), i.e. the same closed loop;
    * ``fl-lq``: the thesis's LQ (q_pos = 1, q_vel = 0, hence ζ = 1/√2) with r per joint such that its
      -3 dB bandwidth equals that of the spec's loop (r = 1/ω_bw⁴);
    * ``pid``: the gains of controllers/thesis_2dof_pid.toml, on the thesis's 2-DOF arm only;
    * for an ``fl-dob`` or ``fl-mpci`` spec, the FL comparables use the thesis's law it builds on (fl-dob's
      outer law; fl-mpci's h, rho with sigma = 0), and the other of the two kinds is added on that same law
      with its default observer_gain / sigma, integral_band (fl-mpci only when that law is a 'velocity' one,
      kd² >= 2 kp, the only cost fl-mpci has), and ``fl-adaptive`` with ω0 = √kp (ζ = 1) and its default
      gamma and length; an ``fl-adaptive`` spec's FL comparables use its nominal loop kp = Λ k_s, kd = Λ + k_s;

    When the spec's law is no PD on the double integrators (pid, custom), the FL comparables' loop is
    ω0 = 4 rad/s, ζ = 1/√2 (thesis section 2.3.3).
    """
    # imported here: importing the module registers its kinds, which must come in mmpc.app.kinds's order
    from mmpc.app.controllers.adaptive import ADAPTIVE_KIND, adaptive_gains
    from mmpc.app.controllers.robust import DOB_KIND, MPCI_KIND, thesis_gains

    own = spec.controller
    kind = own.kind
    out = [Candidate(f"{kind} (spec)", kind, own, "the spec's controller")]
    n = robot.nv
    if kind in (*_PD_KINDS, "fl-cmpc"):  # the constrained MPC's gains are those of its unconstrained law
        law, _ = law_of(kind, own.config, n, spec.where("controller"))
        kp, kd, source = law.kp.tolist(), law.kd.tolist(), "the spec's loop"
    elif kind in (MPCI_KIND, DOB_KIND):  # the thesis's law they build on (fl-mpci: its h, rho with sigma = 0)
        kp, kd = thesis_gains(kind, own.config, n, spec.where("controller"))
        source = "the spec's thesis law"
    elif kind == ADAPTIVE_KIND:  # its nominal loop: kp = Λ k_s, kd = Λ + k_s
        kp, kd = adaptive_gains(own.config, n, spec.where("controller"))
        source = "the spec's nominal loop"
    else:
        kp, kd = [THESIS_OMEGA0**2] * n, [2.0 * THESIS_ZETA * THESIS_OMEGA0] * n
        source = "omega0 = 4, zeta = 1/sqrt(2) (thesis 2.3.3)"
    if kind != "fl-mpc":
        disc = [(b * b - 2.0 * a) / a for a, b in zip(kp, kd, strict=True)]
        cost = "velocity" if min(disc) >= -1e-9 else "effort" if max(disc) <= 1e-9 else None
        if cost is not None:
            mpc = _section(spec, "fl-mpc", cost=cost, kp=tuple(kp), kd=tuple(kd))
            how = f"kp, kd of {source} as a '{cost}' predictive law"
            out.append(Candidate("fl-mpc", "fl-mpc", mpc, how))
    if kind != "fl-lq":
        r = tuple(bandwidth(a, b) ** -4 for a, b in zip(kp, kd, strict=True))
        how = f"q_pos = 1, q_vel = 0, r = 1/w_bw^4: the -3 dB bandwidth w_bw of {source}"
        out.append(Candidate("fl-lq", "fl-lq", _section(spec, "fl-lq", r=r, q_pos=1.0, q_vel=0.0), how))
    if kind == DOB_KIND and all(b * b >= 2.0 * a * (1.0 - 1e-12) for a, b in zip(kp, kd, strict=True)):
        # fl-mpci's law is the 'velocity' one: offered when the spec's gains are one (kd^2 >= 2 kp)
        hz = [horizon_from_gains(a, b, "velocity") for a, b in zip(kp, kd, strict=True)]
        how = "h, rho of the spec's law, default sigma and integral_band"
        mpci = _section(spec, MPCI_KIND, h=tuple(x.h for x in hz), rho=tuple(x.rho for x in hz))
        out.append(Candidate(MPCI_KIND, MPCI_KIND, mpci, how))
    elif kind == MPCI_KIND:
        dob = _section(spec, DOB_KIND, cost="velocity", kp=tuple(kp), kd=tuple(kd))
        out.append(Candidate(DOB_KIND, DOB_KIND, dob, "the spec's thesis law, default observer_gain"))
    if kind in (DOB_KIND, MPCI_KIND):
        omega = tuple(math.sqrt(a) for a in kp)
        how = "omega0 = sqrt(kp) of the spec's thesis law (zeta = 1), default gamma and length"
        out.append(Candidate(ADAPTIVE_KIND, ADAPTIVE_KIND, _section(spec, ADAPTIVE_KIND, omega0=omega), how))
    if kind != "pid" and robot.name == "planar_2dof" and n == 2 and PID_SPEC.is_file():
        pid = load_spec(PID_SPEC).controller
        out.append(Candidate("pid", "pid", pid, "gains of controllers/thesis_2dof_pid.toml"))
    return out
