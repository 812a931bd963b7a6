"""Property tests: gain maps through the laws and the spec builder, FL's analytic response, spec parsing.

tests/test_gains.py covers the scalar gain maps; here the same maps are checked where users meet them: the
vectorised :func:`mmpc.control.predictive.predictive_law`, and :func:`mmpc.app.registry.law_of` of a spec's
``[controller]``.
"""

from __future__ import annotations

import json
import math
import re
import tempfile
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mmpc.app.build import build_settings
from mmpc.app.registry import law_of
from mmpc.app.spec import SCHEMA, load_spec, validate
from mmpc.control.gains import gains_from_horizon, horizon_from_gains, horizon_from_natural, lq_gains
from mmpc.control.predictive import predictive_law
from mmpc.errors import MmpcError, ParameterError, SpecError

ROOT = Path(__file__).resolve().parents[1]
ZETA_B = 1.0 / math.sqrt(2.0)
quick = settings(max_examples=40, deadline=None, derandomize=True, database=None)
SPEC_PATH = Path("property.toml")

h_st = st.floats(1e-3, 5.0)
ratio_st = st.floats(0.0, 50.0)  # rho / h² (velocity) or rho / h³ (effort)
cost_st = st.sampled_from(["velocity", "effort"])


def _rho(h: float, ratio: float, cost: str) -> float:
    return ratio * h**2 if cost == "velocity" else ratio * h**3


def _spec(controller: dict) -> object:
    data = {"robot": {"urdf": "x.urdf"}, "task": {"duration": 1.0}, "controller": controller}
    return validate(SPEC_PATH, data)


def _law(spec, n: int):
    """The outer law of the spec's ``[controller]`` for ``n`` outputs, from the controller registry."""
    c = spec.controller
    return law_of(c.kind, c.config, n, spec.where("controller"))


# ------------------------------------------------------------------------------------------ gain maps


@quick
@given(st.lists(st.tuples(h_st, ratio_st), min_size=1, max_size=4), cost_st)
def test_predictive_law_is_the_per_output_gain_map_and_round_trips(pairs, cost):
    h = np.array([p[0] for p in pairs])
    rho = np.array([_rho(a, r, cost) for a, r in pairs])
    law = predictive_law(h, rho, cost, len(pairs))
    for i, (a, b) in enumerate(zip(h, rho, strict=True)):
        g = gains_from_horizon(float(a), float(b), cost)
        assert (law.kp[i], law.kd[i]) == (g.kp, g.kd)
        back = horizon_from_gains(law.kp[i], law.kd[i], cost)
        assert back.h == pytest.approx(a, rel=1e-7)
        assert back.rho == pytest.approx(b, rel=1e-6, abs=1e-9 * a ** (2 if cost == "velocity" else 3))
    np.testing.assert_array_equal(law.ff, 1.0)  # effort_on = "tracking": exact feed-forward


bad_st = st.one_of(st.floats(max_value=-1e-300), st.just(0.0), st.just(math.nan), st.just(math.inf))


@quick
@given(bad_st, st.floats(0.0, 1.0), cost_st)
def test_predictive_law_rejects_a_bad_horizon(h, rho, cost):
    with pytest.raises(ParameterError, match="h"):
        predictive_law([0.2, h], rho, cost, 2)


@quick
@given(h_st, bad_st.filter(lambda x: not x == 0.0), cost_st)
def test_predictive_law_rejects_a_bad_weight(h, rho, cost):
    with pytest.raises(ParameterError, match="rho"):
        predictive_law(h, [0.0, rho], cost, 2)


@quick
@given(st.integers(1, 4), st.integers(1, 4))
def test_predictive_law_rejects_wrong_lengths(n, m):
    if n == m:
        assert predictive_law(np.full(n, 0.2), np.zeros(n), "velocity", m).n == n
    else:
        with pytest.raises(ParameterError, match="values, expected"):
            predictive_law(np.full(n, 0.2), np.zeros(n), "velocity", m)


omega_st = st.floats(0.1, 50.0)
zeta_vel_st = st.one_of(st.just(ZETA_B), st.floats(ZETA_B, 10.0))
zeta_eff_st = st.one_of(st.just(ZETA_B), st.floats(0.01, ZETA_B))


@quick
@given(st.data(), omega_st, cost_st)
def test_spec_omega0_zeta_build_the_loop_asked_for(data, omega0, cost):
    zeta = data.draw(zeta_vel_st if cost == "velocity" else zeta_eff_st)
    spec = _spec({"kind": "fl-mpc", "cost": cost, "omega0": omega0, "zeta": zeta})
    law, report = _law(spec, 2)
    np.testing.assert_allclose(law.kp, omega0**2, rtol=1e-9)
    np.testing.assert_allclose(law.kd, 2 * zeta * omega0, rtol=1e-9)
    hz = horizon_from_natural(omega0, zeta, cost)
    assert report.h == [hz.h, hz.h] and report.rho == [hz.rho, hz.rho]


@quick
@given(omega_st, st.floats(0.01, 10.0))
def test_spec_kp_kd_identify_the_horizon_of_either_cost(omega0, zeta):
    kp, kd = omega0**2, 2 * zeta * omega0
    cost = "velocity" if kd * kd >= 2 * kp else "effort"
    spec = _spec({"kind": "fl-mpc", "cost": cost, "kp": [kp, kp], "kd": [kd, kd]})
    law, report = _law(spec, 2)
    np.testing.assert_allclose(law.kp, kp, rtol=1e-9)
    np.testing.assert_allclose(law.kd, kd, rtol=1e-9)
    g = gains_from_horizon(report.h[0], report.rho[0], cost)
    assert g.kp == pytest.approx(kp, rel=1e-6) and g.kd == pytest.approx(kd, rel=1e-6)
    other = "effort" if cost == "velocity" else "velocity"
    if abs(kd * kd - 2 * kp) > 1e-6 * kp:  # off the boundary, the other cost has no (h, rho) for these gains
        with pytest.raises(SpecError, match=r"eq\. 4\.11"):
            _law(_spec({"kind": "fl-mpc", "cost": other, "kp": kp, "kd": kd}), 2)


@quick
@given(st.data(), omega_st, cost_st)
def test_spec_rejects_unattainable_damping(data, omega0, cost):
    low, high = st.floats(1e-3, ZETA_B * (1 - 1e-6)), st.floats(ZETA_B * (1 + 1e-6), 5.0)
    zeta = data.draw(low if cost == "velocity" else high)
    with pytest.raises(SpecError, match=re.escape(f"zeta={zeta!r} is invalid for cost '{cost}'")):
        _law(_spec({"kind": "fl-mpc", "cost": cost, "omega0": omega0, "zeta": zeta}), 2)


@quick
@given(st.floats(0.01, 100.0), st.floats(0.0, 100.0), st.floats(1e-4, 10.0))
def test_spec_lq_weights_give_the_closed_form_gains(q_pos, q_vel, r):
    law, _ = _law(_spec({"kind": "fl-lq", "q_pos": q_pos, "q_vel": q_vel, "r": r}), 3)
    g = lq_gains(q_pos, q_vel, r)
    np.testing.assert_allclose(law.kp, g.kp, rtol=1e-6)
    np.testing.assert_allclose(law.kd, g.kd, rtol=1e-6)


# --------------------------------------------------------------------- FL on a perfect model, analytically


@pytest.fixture(scope="module")
def arm2():
    from mmpc import load_robot

    return load_robot(ROOT / "urdf/planar_2dof.urdf", load_visuals=False)


Q0 = np.array([np.pi / 2, -np.pi / 2])
QG = -Q0
DT = 2e-4
T = 0.5


@settings(max_examples=8, deadline=None, derandomize=True, database=None, suppress_health_check=[HealthCheck.too_slow])
@given(kp=st.floats(1.0, 100.0), kd=st.floats(1.0, 30.0))
def test_fl_on_a_perfect_model_is_the_analytic_second_order_response(arm2, kp, kd):
    """e(t) = expm(A t) e(0), A = [[0, 1], [-kp, -kd]], for every damping (under-, critically, over-damped).

    The torque is held over each step (ZOH), so FL is exact only at the sampling instants and the response
    is off by O(dt) (first order: tests/test_closed_loop.py halves dt). The bound |Δq| ω0 dt, ω0 = √kp, is
    twice the largest ratio seen on an 11 x 11 grid of (kp, kd) over this box (1.0 at kp = 25, kd = 1)."""
    from mmpc.control.computed_torque import ComputedTorque
    from mmpc.control.laws import PDLaw
    from mmpc.plan.trajectory import JointSetpoint
    from mmpc.sim import ArmPlant, SimSettings, simulate

    ctrl = ComputedTorque(arm2, PDLaw.create(kp, kd, 2), JointSetpoint(QG))
    rec = simulate(ArmPlant(arm2), ctrl, Q0, np.zeros(2), SimSettings(dt=DT, duration=T))
    phi = scipy.linalg.expm(np.array([[0.0, 1.0], [-kp, -kd]]) * T)
    exact = QG + phi[0, 0] * (Q0 - QG)
    bound = 2.0 * np.abs(Q0 - QG).max() * math.sqrt(kp) * DT
    assert rec.t[-1] == pytest.approx(T)
    assert np.abs(rec.q[-1] - exact).max() <= bound


# ---------------------------------------------------------------------------------- spec parsing


def _toml_float(x: float) -> str:
    return "nan" if math.isnan(x) else ("inf" if x > 0 else "-inf") if math.isinf(x) else repr(x)


scalar_literal = st.one_of(
    st.integers(-(2**63), 2**63 - 1).map(str),
    st.floats(allow_nan=True, allow_infinity=True).map(_toml_float),
    st.text(max_size=6).map(json.dumps),
    st.booleans().map(lambda b: "true" if b else "false"),
    st.sampled_from(["1979-05-27T07:32:00Z", "07:32:00", "'fl-mpc'", "'velocity'", "'rk4'", "'planar'"]),
)
literal = st.recursive(
    scalar_literal,
    lambda inner: st.one_of(
        st.lists(inner, max_size=4).map(lambda xs: "[" + ", ".join(xs) + "]"),
        st.dictionaries(st.sampled_from(["a", "gain", "kp"]), inner, max_size=2).map(
            lambda d: "{" + ", ".join(f"{k} = {v}" for k, v in d.items()) + "}"
        ),
    ),
    max_leaves=6,
)
ALL_KEYS = sorted({k for fields in SCHEMA.values() for k in fields} | {"zzz", "Kind"})
section_name = st.sampled_from([*SCHEMA, "bogus", "controller.params"])
line = st.tuples(st.sampled_from(ALL_KEYS), literal).map(lambda kv: f"{kv[0]} = {kv[1]}")
section = st.tuples(section_name, st.lists(line, max_size=5)).map(lambda s: f"[{s[0]}]\n" + "\n".join(s[1]))
toml_text = st.one_of(
    st.lists(section, max_size=7).map("\n".join),
    st.tuples(st.lists(section, max_size=5).map("\n".join), st.text(max_size=20)).map("\n".join),
)
override = st.one_of(
    st.tuples(section_name, st.sampled_from(ALL_KEYS), literal).map(lambda t: f"{t[0]}.{t[1]}={t[2]}"),
    st.text(max_size=12),
)


@settings(max_examples=200, deadline=None, derandomize=True, database=None)
@given(toml_text, st.lists(override, max_size=2))
def test_spec_parsing_raises_only_mmpc_errors(text, overrides):
    """load_spec on random TOML text and --set overrides, then the builders that need no robot."""
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "random.toml"
        path.write_text(text)
        try:
            spec = load_spec(path, overrides)
            build_settings(spec)
            if spec.section("controller")["kind"] in ("fl-mpc", "fl-lq", "fl-pd"):
                _law(spec, 2)
        except MmpcError:
            pass


@settings(max_examples=50, deadline=None, derandomize=True, database=None)
@given(st.binary(max_size=40))
def test_spec_parsing_of_random_bytes_raises_only_mmpc_errors(blob):
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "random.toml"
        path.write_bytes(blob)
        try:
            load_spec(path)
        except MmpcError:
            pass


def test_spec_parsing_of_a_huge_integer_raises_a_spec_error(tmp_path):
    path = tmp_path / "huge.toml"
    path.write_text("[robot]\nurdf = 'x.urdf'\n[task]\nduration = 1" + "0" * 400 + "\n[controller]\nkind = 'pid'\n")
    with pytest.raises(SpecError, match="duration"):
        load_spec(path)
