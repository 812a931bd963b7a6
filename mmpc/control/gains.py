"""Gain maps of the one-step predictive law on a double integrator (thesis sect. 2.3.2, 2.4.1, 2.6.2, 3.4.2, 4.5).

After feedback linearization every coordinate is a double integrator :math:`\\ddot q = a_{cmd}`. The thesis's
predictive law holds :math:`a_{cmd}` constant over a horizon :math:`h`, predicts
:math:`q(t+h) = q + \\dot q h + a_{cmd} h^2/2`, and minimizes one of two costs in closed form:

* ``"velocity"`` (eq. 2.34): :math:`J = e^2(t+h) + \\rho\\,\\dot e^2(t+h)`, so :math:`\\rho` is in [s²];
* ``"effort"`` (eq. 2.81 / 3.41): :math:`J = e^2(t+h) + \\rho\\int_t^{t+h} a_{cmd}^2\\,dt`, so :math:`\\rho` is in [s³].

Both give a PD law :math:`a_{cmd} = k_p (q_{ref} - q) - k_d \\dot q` and the closed loop
:math:`\\ddot q + k_d \\dot q + k_p q = k_p q_{ref}`, i.e. :math:`\\omega_0 = \\sqrt{k_p}`,
:math:`\\zeta = k_d / (2\\sqrt{k_p})`. Every map here is derived afresh; where the thesis prints something else the
difference is recorded in docs/errata.md with the test that shows it. All functions are pure, accept Python or
numpy scalars, return Python floats, and raise :class:`mmpc.errors.ParameterError` outside their domain.
"""

from __future__ import annotations

import math
import numbers
from typing import NamedTuple

import numpy as np
import scipy.linalg

from mmpc.errors import ParameterError

__all__ = [
    "COSTS",
    "Gains",
    "Horizon",
    "SecondOrder",
    "gains_from_horizon",
    "gains_from_natural",
    "horizon_from_gains",
    "horizon_from_natural",
    "lq_gains",
    "lq_gains_care",
    "natural_from_gains",
    "settling_time_estimate",
]

COSTS = ("velocity", "effort")

# Damping at which rho = 0 for both costs: the boundary between their domains.
_ZETA_BOUNDARY = 1.0 / math.sqrt(2.0)
# Relative slack at that boundary, so that both sqrt(2)/2 and 1/sqrt(2) (which differ by one ulp) are accepted.
_BOUNDARY_RTOL = 1e-12


class Gains(NamedTuple):
    """PD gains of :math:`a_{cmd} = k_p (q_{ref} - q) - k_d \\dot q`.

    Attributes:
        kp: Position gain [1/s²] (the thesis's :math:`k_1` / :math:`\\alpha_1`).
        kd: Velocity gain [1/s] (the thesis's :math:`k_2` / :math:`\\alpha_2`).
    """

    kp: float
    kd: float


class Horizon(NamedTuple):
    """Parameters of the one-step predictive law.

    Attributes:
        h: Prediction horizon [s], > 0.
        rho: Weight factor, >= 0: [s²] for the ``"velocity"`` cost (it weighs a squared velocity against a squared
            position), [s³] for the ``"effort"`` cost (it weighs the integral of a squared acceleration).
    """

    h: float
    rho: float


class SecondOrder(NamedTuple):
    """Closed-loop second-order model :math:`\\omega_0^2 / (p^2 + 2\\zeta\\omega_0 p + \\omega_0^2)` (eq. 2.39).

    Attributes:
        omega0: Natural frequency [rad/s].
        zeta: Damping ratio [-].
    """

    omega0: float
    zeta: float


def _real(name: str, value: object) -> float:
    """Convert a Python/numpy real scalar to a finite float, or raise a one-line ParameterError."""
    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Real):
        raise ParameterError(f"{name}={value!r} is invalid: must be a finite real number")
    x = float(value)
    if not math.isfinite(x):
        raise ParameterError(f"{name}={x!r} is invalid: must be finite")
    return x


def _positive(name: str, value: object, unit: str) -> float:
    x = _real(name, value)
    if x <= 0.0:
        raise ParameterError(f"{name}={x!r} is invalid: must be > 0 {unit}")
    return x


def _nonnegative(name: str, value: object, unit: str) -> float:
    x = _real(name, value)
    if x < 0.0:
        raise ParameterError(f"{name}={x!r} is invalid: must be >= 0 {unit}")
    return x


def _cost(cost: object) -> str:
    if not isinstance(cost, str) or cost not in COSTS:
        raise ParameterError(f"cost={cost!r} is invalid: must be one of {COSTS}")
    return cost


def gains_from_horizon(h: float, rho: float, cost: str) -> Gains:
    """PD gains of the one-step predictive law (eq. 2.38 for ``"velocity"``, eq. 2.85 / 3.43 for ``"effort"``).

    Setting :math:`\\partial J/\\partial a_{cmd} = 0` gives

    * ``"velocity"``: :math:`k_p = 2/(h^2 + 4\\rho)`, :math:`k_d = (2h^2 + 4\\rho)/(h^3 + 4\\rho h)` (eq. 2.38);
    * ``"effort"``: :math:`k_p = 2h/(h^3 + 4\\rho)`, :math:`k_d = 2h^2/(h^3 + 4\\rho) = h\\,k_p` (eq. 2.85).

    Args:
        h: Prediction horizon [s], > 0.
        rho: Weight factor, >= 0 ([s²] for ``"velocity"``, [s³] for ``"effort"``).
        cost: ``"velocity"`` (eq. 2.34) or ``"effort"`` (eq. 2.81).

    Returns:
        ``Gains(kp [1/s²], kd [1/s])``, both > 0.

    Raises:
        ParameterError: h <= 0, rho < 0, a non-finite value, or an unknown cost.
    """
    cost = _cost(cost)
    h = _positive("h", h, "[s]")
    rho = _nonnegative("rho", rho, "[s²]" if cost == "velocity" else "[s³]")
    if cost == "velocity":
        s = h * h + 4.0 * rho
        return Gains(kp=2.0 / s, kd=(2.0 * h * h + 4.0 * rho) / (h * s))
    kp = 2.0 * h / (h**3 + 4.0 * rho)
    return Gains(kp=kp, kd=h * kp)


def natural_from_gains(kp: float, kd: float) -> SecondOrder:
    """Natural frequency and damping of :math:`\\ddot q + k_d \\dot q + k_p q = k_p q_{ref}` (eq. 2.40 vs 2.39).

    Args:
        kp: Position gain [1/s²], > 0.
        kd: Velocity gain [1/s], >= 0.

    Returns:
        ``SecondOrder(omega0 = sqrt(kp) [rad/s], zeta = kd / (2 sqrt(kp)) [-])``.

    Raises:
        ParameterError: kp <= 0, kd < 0, or a non-finite value.
    """
    kp = _positive("kp", kp, "[1/s²]")
    kd = _nonnegative("kd", kd, "[1/s]")
    omega0 = math.sqrt(kp)
    return SecondOrder(omega0=omega0, zeta=kd / (2.0 * omega0))


def gains_from_natural(omega0: float, zeta: float) -> Gains:
    """PD gains placing the closed loop at :math:`(\\omega_0, \\zeta)`.

    :math:`k_p = \\omega_0^2`, :math:`k_d = 2\\zeta\\omega_0` (eq. 2.39 vs 2.40).

    Args:
        omega0: Natural frequency [rad/s], > 0.
        zeta: Damping ratio [-], >= 0.

    Returns:
        ``Gains(kp [1/s²], kd [1/s])``.

    Raises:
        ParameterError: omega0 <= 0, zeta < 0, or a non-finite value.
    """
    omega0 = _positive("omega0", omega0, "[rad/s]")
    zeta = _nonnegative("zeta", zeta, "[-]")
    return Gains(kp=omega0 * omega0, kd=2.0 * zeta * omega0)


def _zeta_in_domain(zeta: float, cost: str) -> float:
    """Return 1 - 2 zeta², clamped to 0 near the boundary; raise if zeta has no real h > 0, rho >= 0 for ``cost``."""
    near = abs(zeta - _ZETA_BOUNDARY) <= _BOUNDARY_RTOL * _ZETA_BOUNDARY
    if cost == "velocity":
        if zeta < _ZETA_BOUNDARY and not near:
            raise ParameterError(
                f"zeta={zeta!r} is invalid for cost 'velocity': must be >= 1/sqrt(2) = {_ZETA_BOUNDARY!r} "
                "(below it (omega0*h)^2 - 4*zeta*(omega0*h) + 2 = 0 has no real root)"
            )
    elif zeta <= 0.0 or (zeta > _ZETA_BOUNDARY and not near):
        raise ParameterError(
            f"zeta={zeta!r} is invalid for cost 'effort': must be in (0, 1/sqrt(2) = {_ZETA_BOUNDARY!r}] "
            "(rho = zeta*(1 - 2*zeta^2)/omega0^3 must be >= 0 and h = 2*zeta/omega0 > 0)"
        )
    return 0.0 if near else (1.0 - math.sqrt(2.0) * zeta) * (1.0 + math.sqrt(2.0) * zeta)


def horizon_from_natural(omega0: float, zeta: float, cost: str) -> Horizon:
    """Horizon and weight giving the closed loop :math:`(\\omega_0, \\zeta)` (eq. 2.41–2.44 / 2.90–2.91, corrected).

    ``"velocity"``: matching :math:`k_p = \\omega_0^2` gives :math:`\\rho = (2 - (\\omega_0 h)^2)/(4\\omega_0^2)`
    (eq. 2.43, right), and matching :math:`k_d = 2\\zeta\\omega_0` then gives, with :math:`x = \\omega_0 h`,
    :math:`x^2 - 4\\zeta x + 2 = 0` (the thesis's eq. 2.44 drops the :math:`h^2`). It has real roots iff
    :math:`\\zeta \\ge 1/\\sqrt 2`; their product is 2, so exactly one lies in :math:`(0, \\sqrt 2]`, and
    :math:`\\rho \\ge 0 \\iff x \\le \\sqrt 2`. The returned root is therefore the unique one with :math:`\\rho \\ge 0`
    (the other gives :math:`\\rho < 0`, except at :math:`\\zeta = 1/\\sqrt 2`, a double root
    :math:`h = \\sqrt 2/\\omega_0` with :math:`\\rho = 0` exactly). Computed without cancellation as
    :math:`h = 2/(\\omega_0(2\\zeta + s))`, :math:`\\rho = s h/(2\\omega_0)`, :math:`s = \\sqrt{4\\zeta^2 - 2}`.

    ``"effort"``: :math:`k_d/k_p = h` gives :math:`h = 2\\zeta/\\omega_0` (eq. 2.90) and
    :math:`\\rho = \\zeta(1 - 2\\zeta^2)/\\omega_0^3` (eq. 2.91), so :math:`0 < \\zeta \\le 1/\\sqrt 2`.

    Args:
        omega0: Natural frequency [rad/s], > 0.
        zeta: Damping ratio [-]: >= 1/sqrt(2) for ``"velocity"``, in (0, 1/sqrt(2)] for ``"effort"``
            (values within 1e-12 relative of 1/sqrt(2) count as the boundary, where rho = 0).
        cost: ``"velocity"`` or ``"effort"``.

    Returns:
        ``Horizon(h [s], rho [s²] or [s³])`` with h > 0, rho >= 0.

    Raises:
        ParameterError: omega0 <= 0, zeta outside the cost's domain, a non-finite value, or an unknown cost.
    """
    cost = _cost(cost)
    omega0 = _positive("omega0", omega0, "[rad/s]")
    zeta = _real("zeta", zeta)
    one_minus_2z2 = _zeta_in_domain(zeta, cost)
    if cost == "velocity":
        # s = sqrt(4 zeta^2 - 2), factored so that it neither cancels near the boundary nor overflows for huge zeta
        s = (
            0.0
            if one_minus_2z2 == 0.0
            else math.sqrt(2.0 * (math.sqrt(2.0) * zeta - 1.0)) * math.sqrt(math.sqrt(2.0) * zeta + 1.0)
        )
        h = 2.0 / (omega0 * (2.0 * zeta + s))
        return Horizon(h=h, rho=s * h / (2.0 * omega0))
    return Horizon(h=2.0 * zeta / omega0, rho=zeta * one_minus_2z2 / omega0**3)


def horizon_from_gains(kp: float, kd: float, cost: str) -> Horizon:
    """Horizon and weight reproducing given PD gains (the identification of sect. 4.5, eq. 4.11 corrected).

    ``"velocity"``: eq. 2.38 is equivalent to :math:`k_p(h^2 + 4\\rho) - 2 = 0` and
    :math:`k_d(h^3 + 4\\rho h) - 2h^2 - 4\\rho = 0` (the thesis's eq. 4.11 prints :math:`+4\\rho`). Eliminating
    :math:`\\rho` gives :math:`k_p h^2 - 2k_d h + 2 = 0`, real iff :math:`k_d^2 \\ge 2k_p`; the product of the roots
    is :math:`2/k_p` and :math:`\\rho = (2/k_p - h^2)/4`, so only the smaller root
    :math:`h = 2/(k_d + \\sqrt{k_d^2 - 2k_p})` has :math:`\\rho \\ge 0`; then
    :math:`\\rho = h\\sqrt{k_d^2 - 2k_p}/(2k_p)`.

    ``"effort"``: :math:`h = k_d/k_p` and :math:`\\rho = h(2k_p - k_d^2)/(4k_p^2)`, real and >= 0 iff
    :math:`k_d^2 \\le 2k_p`.

    Args:
        kp: Position gain [1/s²], > 0.
        kd: Velocity gain [1/s], > 0, with kd² >= 2 kp (``"velocity"``) or kd² <= 2 kp (``"effort"``), i.e. the
            same damping domains as :func:`horizon_from_natural`.
        cost: ``"velocity"`` or ``"effort"``.

    Returns:
        ``Horizon(h [s], rho [s²] or [s³])`` with h > 0, rho >= 0.

    Raises:
        ParameterError: kp <= 0, kd <= 0, gains outside the cost's damping domain, a non-finite value, or an
            unknown cost.
    """
    cost = _cost(cost)
    kp = _positive("kp", kp, "[1/s²]")
    kd = _positive("kd", kd, "[1/s]")
    disc = kd * kd - 2.0 * kp
    near = abs(disc) <= 2.0 * _BOUNDARY_RTOL * 2.0 * kp
    if cost == "velocity":
        if disc < 0.0 and not near:
            raise ParameterError(
                f"kd={kd!r} is invalid for cost 'velocity' with kp={kp!r}: needs kd^2 >= 2*kp "
                f"(zeta >= 1/sqrt(2)), got kd^2={kd * kd!r} < 2*kp={2.0 * kp!r}"
            )
        s = 0.0 if near else math.sqrt(disc)
        h = 2.0 / (kd + s)
        return Horizon(h=h, rho=h * s / (2.0 * kp))
    if disc > 0.0 and not near:
        raise ParameterError(
            f"kd={kd!r} is invalid for cost 'effort' with kp={kp!r}: needs kd^2 <= 2*kp "
            f"(zeta <= 1/sqrt(2)), got kd^2={kd * kd!r} > 2*kp={2.0 * kp!r}"
        )
    h = kd / kp
    return Horizon(h=h, rho=0.0 if near else h * (-disc) / (4.0 * kp * kp))


def lq_gains(q_pos: float, q_vel: float, r: float) -> Gains:
    """Closed-form LQ gains of the double integrator (sect. 2.4.1, eq. 2.48–2.53 corrected).

    For :math:`\\dot z = Az + Ba`, :math:`A = [[0, 1], [0, 0]]`, :math:`B = [0, 1]^T`,
    :math:`J = \\int z^T \\mathrm{diag}(q_{pos}, q_{vel}) z + r a^2\\,dt`, the Riccati equation (2.51) gives
    :math:`P = [[\\sqrt{q_{pos}(2 p_{12} + q_{vel})},\\ p_{12}], [p_{12},\\ \\sqrt{r(2p_{12} + q_{vel})}]]` with
    :math:`p_{12} = \\sqrt{q_{pos} r}`, hence :math:`k_p = \\sqrt{q_{pos}/r}` and
    :math:`k_d = \\sqrt{q_{vel}/r + 2\\sqrt{q_{pos}/r}}`. The thesis's printed gains (eq. 2.53) are the
    :math:`q_{vel} = 0` case, although it states :math:`Q = I`.

    Args:
        q_pos: Position-error weight, > 0 (without it the solution does not stabilize the position).
        q_vel: Velocity-error weight, >= 0; only ratios matter: q_vel/q_pos is in [s²].
        r: Control (acceleration) weight, > 0; r/q_pos is in [s⁴].

    Returns:
        ``Gains(kp [1/s²], kd [1/s])`` of the stabilizing solution; the closed loop has
        :math:`\\zeta = \\sqrt{2 + q_{vel}/\\sqrt{q_{pos} r}}/2 \\ge 1/\\sqrt 2`.

    Raises:
        ParameterError: q_pos <= 0, q_vel < 0, r <= 0, or a non-finite value.
    """
    q_pos = _positive("q_pos", q_pos, "(position weight)")
    q_vel = _nonnegative("q_vel", q_vel, "(velocity weight)")
    r = _positive("r", r, "(control weight)")
    kp = math.sqrt(q_pos / r)
    return Gains(kp=kp, kd=math.sqrt(q_vel / r + 2.0 * kp))


_A = np.array([[0.0, 1.0], [0.0, 0.0]])
_B = np.array([[0.0], [1.0]])


def lq_gains_care(Q: np.ndarray, R: float) -> Gains:
    """LQ gains of the double integrator from :func:`scipy.linalg.solve_continuous_are`.

    A numerical cross-check of :func:`lq_gains` that also accepts a full (non-diagonal) Q.

    Args:
        Q: State weight, a finite symmetric positive semi-definite 2x2 matrix on :math:`z = [e, \\dot e]` with
            ``Q[0, 0] > 0`` (so that the position mode is detectable and the solution stabilizing).
        R: Control weight, > 0 (a scalar or a 1-element array).

    Returns:
        ``Gains(kp, kd)`` with :math:`[k_p, k_d] = R^{-1} B^T P` (eq. 2.50 written with its missing :math:`B^T`).

    Raises:
        ParameterError: Q not 2x2, not finite, not symmetric, not PSD, Q[0, 0] <= 0; R <= 0 or not a scalar.
    """
    q = np.asarray(Q, dtype=float)
    if q.shape != (2, 2):
        raise ParameterError(f"Q has shape {q.shape}: must be (2, 2)")
    if not np.all(np.isfinite(q)):
        raise ParameterError(f"Q={q.tolist()!r} is invalid: must be finite")
    if not np.allclose(q, q.T, rtol=1e-12, atol=0.0):
        raise ParameterError(f"Q={q.tolist()!r} is invalid: must be symmetric")
    scale = max(float(np.max(np.abs(q))), 1e-300)
    if float(np.min(np.linalg.eigvalsh(q))) < -1e-12 * scale:
        raise ParameterError(f"Q={q.tolist()!r} is invalid: must be positive semi-definite")
    if q[0, 0] <= 0.0:
        raise ParameterError(f"Q[0, 0]={q[0, 0]!r} is invalid: must be > 0 (the position error must be weighted)")
    r_arr = np.asarray(R, dtype=float)
    if r_arr.size != 1:
        raise ParameterError(f"R has shape {r_arr.shape}: must be a scalar")
    r = _positive("R", r_arr.item(), "(control weight)")
    p = scipy.linalg.solve_continuous_are(_A, _B, q, np.array([[r]]))
    k = (_B.T @ p) / r
    return Gains(kp=float(k[0, 0]), kd=float(k[0, 1]))


def settling_time_estimate(omega0: float, zeta: float, band: float = 0.05) -> float:
    """Envelope estimate of the settling time (eq. 2.93 / 3.48).

    :math:`T = -\\ln(b\\sqrt{1-\\zeta^2})/(\\zeta\\omega_0)`.

    It is the time at which the envelope :math:`e^{-\\zeta\\omega_0 t}/\\sqrt{1-\\zeta^2}` of the underdamped unit-step
    error falls to the band, hence an upper bound on the true settling time into :math:`\\pm b` of the step
    (eq. 2.93 names the result ``h``; it is a time, not the horizon). Only defined for :math:`0 < \\zeta < 1`.

    Args:
        omega0: Natural frequency [rad/s], > 0.
        zeta: Damping ratio [-], in (0, 1).
        band: Relative band [-], in (0, 1) (0.05 for the thesis's :math:`T_{r\\pm5\\%}`).

    Returns:
        The estimate [s].

    Raises:
        ParameterError: omega0 <= 0, zeta not in (0, 1), band not in (0, 1), or a non-finite value.
    """
    omega0 = _positive("omega0", omega0, "[rad/s]")
    zeta = _real("zeta", zeta)
    if not 0.0 < zeta < 1.0:
        raise ParameterError(f"zeta={zeta!r} is invalid: must be in (0, 1) (the formula is for underdamped loops)")
    band = _real("band", band)
    if not 0.0 < band < 1.0:
        raise ParameterError(f"band={band!r} is invalid: must be in (0, 1)")
    return -math.log(band * math.sqrt(1.0 - zeta * zeta)) / (zeta * omega0)
