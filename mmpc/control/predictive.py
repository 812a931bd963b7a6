r"""The thesis's one-step analytic predictive law on each feedback-linearized double integrator.

For one output with error e = y_ref − y and the input a_cmd held constant over the horizon h, the
prediction (eq. 2.33, 2.80, 3.40) with the reference also predicted to second order is

    e(t+h) = e + h ė + h²/2 (ÿ_ref − a_cmd),   ė(t+h) = ė + h (ÿ_ref − a_cmd).

* cost ``"velocity"`` (eq. 2.34): J = e²(t+h) + ρ ė²(t+h). Its minimiser is
  a_cmd = ÿ_ref + kp e + kd ė with kp = 2/(h²+4ρ), kd = (2h²+4ρ)/(h³+4ρh) (eq. 2.38).
* cost ``"effort"`` (eq. 2.81, 3.41): J = e²(t+h) + ρ ∫ₜ^{t+h} w² dt. With the thesis's w = a_cmd the
  minimiser is a_cmd = kp e + kd ė + h³/(h³+4ρ) ÿ_ref, kp = 2h/(h³+4ρ), kd = 2h²/(h³+4ρ) (eq. 2.85):
  a reference acceleration is only partly fed forward, so a ramp or a curve is tracked with a lag. With
  w = a_cmd − ÿ_ref (penalise the effort the *error* needs) the feed-forward is exact, ff = 1, and the
  gains are the same. ``effort_on="tracking"`` (default) is the latter, which is what makes the thesis's
  claim "valid for any desired angle" true; ``effort_on="absolute"`` is the thesis's literal cost.

For a set point both reduce to the thesis's law (eq. 2.37, 2.84, 3.43).
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from mmpc.control.gains import Horizon, gains_from_horizon, horizon_from_natural
from mmpc.control.laws import PDLaw, per_output
from mmpc.errors import ParameterError

__all__ = ["EffortOn", "horizons_from_natural", "predictive_law"]

EffortOn = Literal["tracking", "absolute"]


def predictive_law(
    h: float | np.ndarray,
    rho: float | np.ndarray,
    cost: str,
    n: int,
    effort_on: EffortOn = "tracking",
) -> PDLaw:
    """The PD form of the predictive law for ``n`` outputs with horizon(s) ``h`` [s] and weight(s) ``rho``.

    Examples:
        Table 2.2's ω0 = 4 rad/s row (cost "velocity", h = √2/ω0, ρ = 0: kp = 2/h², kd = 2/h):

        >>> from mmpc.control import predictive_law
        >>> law = predictive_law(2**0.5 / 4.0, 0.0, "velocity", 2)
        >>> law.kp.round(6).tolist(), law.kd.round(4).tolist()
        ([16.0, 16.0], [5.6569, 5.6569])
    """
    h_, rho_ = per_output("h", h, n), per_output("rho", rho, n)
    gains = [gains_from_horizon(float(hi), float(ri), cost) for hi, ri in zip(h_, rho_, strict=True)]
    kp = np.array([g.kp for g in gains])
    kd = np.array([g.kd for g in gains])
    if effort_on not in ("tracking", "absolute"):
        raise ParameterError(f"effort_on = {effort_on!r} is not 'tracking' or 'absolute'")
    ff = h_**3 / (h_**3 + 4.0 * rho_) if (cost == "effort" and effort_on == "absolute") else np.ones(n)
    return PDLaw.create(kp, kd, n, ff)


def horizons_from_natural(omega0: float | np.ndarray, zeta: float | np.ndarray, cost: str, n: int) -> list[Horizon]:
    """(ω0, ζ) → (h, ρ) per output (eq. 2.41–2.44 / 2.90–2.91, corrected: docs/errata.md)."""
    w_, z_ = per_output("omega0", omega0, n), per_output("zeta", zeta, n)
    return [horizon_from_natural(float(w), float(z), cost) for w, z in zip(w_, z_, strict=True)]
