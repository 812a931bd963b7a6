"""fl-cmpc's step in the native kernel (mmpc/native/cmpc_step.hpp) against its Python path (``native=False``), the
independent oracle: the prediction, M, the rows' values and bounds and the torque bit for bit, the gradient and the
unconstrained minimiser to round-off, the same stage on every step; the QP stage's solution KKT-optimal; the closed
loop the same to round-off."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from mmpc import native
from mmpc.control.condensing import gradient
from mmpc.control.constrained import ConstrainedMPC
from mmpc.plan import min_time_reference
from mmpc.plan.trajectory import JointSetpoint, Sample
from mmpc.robot import load_robot
from mmpc.sim import ArmPlant, SimSettings, simulate

ROOT = Path(__file__).resolve().parents[1]
Q0 = np.array([np.pi / 2, -np.pi / 2])
QG = -Q0
kernel = pytest.mark.skipif(native.library() is None, reason=f"native kernel {native.status()}")


@pytest.fixture(scope="module")
def planar():
    return load_robot(str(ROOT / "urdf/planar_2dof.urdf"), load_visuals=False)


@pytest.fixture(scope="module")
def min_time(planar):
    return min_time_reference(planar, Q0, QG, 100.0, intervals=20)


def pair(robot, reference, **kw):
    """The same controller twice: the kernel's step and the Python path."""
    args = (robot, reference, 1 / 0.1961**2 * 1.0, 2.0 / 0.1961, 20, 1e-3, 100.0)
    fast, slow = ConstrainedMPC(*args, **kw), ConstrainedMPC(*args, native=False, **kw)
    assert fast.native and not slow.native
    return fast, slow


def python_terms(c: ConstrainedMPC, t: float, q: np.ndarray, v: np.ndarray):
    """What the Python path computes before its solve: the state planned from, the samples, M, n, g."""
    if c.delay > 0:
        q, v = c.predict(q, v)
        t = t + c.delay
    ref = c.reference.sample_many(t + c._times)
    if c.feedforward == "mean":
        mean = np.diff(ref.vel, axis=0) / c.dt
        ref = Sample(ref.pos, ref.vel, np.vstack([mean, mean[-1:]]))
    raw = c.reference.sample_many(t + c._times)
    g = gradient(c._c, q, v, ref, np.empty((2 * c.N, c.n)))
    return q, v, g, raw


def check_steps(fast: ConstrainedMPC, slow: ConstrainedMPC, states, n_exact_rows: int) -> dict[str, int]:
    stages: dict[str, int] = {}
    for i, (q, v) in enumerate(states):
        t = 1e-3 * i
        # the same inputs for both: the torque sent last and the previous plan (its warm start) are the kernel's
        slow.sent = fast.sent.copy()
        slow._prev = {k: None if x is None else x.copy() for k, x in fast._prev.items()}
        q_pred, v_pred, g, ref = python_terms(slow, t, q, v)  # before the call: predict reads the torque sent last
        tau_fast, tau_slow = fast(t, q, v), slow(t, q, v)
        nat = fast._native
        assert nat is not None
        for got, want in ((nat.pos, ref.pos), (nat.vel, ref.vel), (nat.acc, ref.acc)):
            np.testing.assert_array_equal(got, want)  # the samples (the kernel's, from the knots), bit for bit
        np.testing.assert_array_equal(nat.q, q_pred)  # the RK4 prediction of ABA, bit for bit
        np.testing.assert_array_equal(nat.v, v_pred)
        np.testing.assert_array_equal(nat.nle, pin.nonLinearEffects(slow._model, slow._data, q_pred, v_pred))
        np.testing.assert_allclose(nat.g, g, rtol=1e-12, atol=1e-12 * np.abs(g).max())
        # the torque rows' values and every bound but the viability rows' (a norm: round-off) bit for bit
        np.testing.assert_array_equal(fast._C[:n_exact_rows], slow._C[:n_exact_rows])
        np.testing.assert_array_equal(fast._lo[:n_exact_rows], slow._lo[:n_exact_rows])
        np.testing.assert_array_equal(fast._hi[:n_exact_rows], slow._hi[:n_exact_rows])
        np.testing.assert_allclose(fast._C, slow._C, rtol=1e-13, atol=1e-15)
        np.testing.assert_allclose(fast._lo, slow._lo, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(fast._hi, slow._hi, rtol=1e-12, atol=1e-12)
        assert fast.last is not None and slow.last is not None
        assert fast.last.status == slow.last.status, i
        stages[fast.last.status] = stages.get(fast.last.status, 0) + 1
        np.testing.assert_allclose(fast.last.x, slow.last.x, rtol=1e-9, atol=1e-9)
        # the torque of the applied a₀, bit for bit: RNEA at the planned-from state, then the clip
        tau = pin.rnea(slow._model, slow._data, q_pred, v_pred, fast.a_cmd)
        np.testing.assert_array_equal(fast.tau_unclipped, tau)
        np.testing.assert_array_equal(tau_fast, np.clip(tau, fast.tau_min, fast.tau_max))
        np.testing.assert_allclose(tau_fast, tau_slow, rtol=1e-9, atol=1e-7)
    assert fast.stats.summary()["tau_excess"] == pytest.approx(slow.stats.summary()["tau_excess"], abs=1e-7)
    return stages


@kernel
@pytest.mark.parametrize("solver", ["daqp", "proxsuite"])
@pytest.mark.parametrize(("delay", "feedforward"), [(0.0, "sample"), (1e-3, "mean")])
def test_kernel_step_is_the_python_step(planar, min_time, solver, delay, feedforward) -> None:
    """Random states along the min-time move: both paths' terms and the torque, every stage visited."""
    fast, slow = pair(planar, min_time, solver=solver, delay=delay, feedforward=feedforward, v_max=20.0)
    rng = np.random.default_rng(3)
    states = []
    for i in range(600):  # past the reference's end (0.49 s): its rest at the goal
        s = min_time.sample(1e-3 * i)
        states.append((s.pos + 0.05 * rng.normal(size=2), s.vel + 2.0 * rng.normal(size=2)))
    assert fast._native is not None and fast._native.knots  # a MinTimeReference: sampled in the kernel
    fast.reset(0.0, Q0, np.zeros(2))
    slow.reset(0.0, Q0, np.zeros(2))
    stages = check_steps(fast, slow, states, fast._C.shape[0])
    assert stages.get("unconstrained", 0) > 0 and stages.get("solved", 0) > 0


@kernel
def test_kernel_step_with_viability_rows(tmp_path: Path) -> None:
    """The turntable of test_near_limit.py (q_max = 1 rad, 10 rad/s² at its torque limit) with its viability rows:
    the rows linearized at the previous plan, the same in both paths (their norm to round-off)."""
    path = tmp_path / "turntable.urdf"
    path.write_text(
        '<robot name="t"><link name="base"/><joint name="j" type="revolute"><parent link="base"/><child link="arm"/>'
        '<axis xyz="0 0 1"/><limit lower="-10" upper="1" effort="5" velocity="4"/></joint><link name="arm">'
        '<inertial><origin xyz="0.5 0 0"/><mass value="2"/><inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/>'
        "</inertial></link></robot>"
    )
    robot = load_robot(str(path), load_visuals=False)
    kw = {"brake_acceleration": 8.0, "solver": "daqp", "delay": 1e-3}
    fast = ConstrainedMPC(robot, JointSetpoint([0.999]), 400.0, 40.0, 20, 1e-3, 5.0, **kw)
    slow = ConstrainedMPC(robot, JointSetpoint([0.999]), 400.0, 40.0, 20, 1e-3, 5.0, native=False, **kw)
    rng = np.random.default_rng(5)
    far = [(np.array([rng.uniform(-3.0, 0.99)]), np.array([rng.uniform(-4.0, 4.0)])) for _ in range(100)]
    near = [(np.array([rng.uniform(0.998, 0.9995)]), np.array([rng.uniform(-1e-3, 1e-3)])) for _ in range(100)]
    states = [s for pair in zip(far, near, strict=True) for s in pair]
    fast.reset(0.0, states[0][0], states[0][1])
    slow.reset(0.0, states[0][0], states[0][1])
    nz = fast._nz
    stages = check_steps(fast, slow, states, nz * (1 + len(fast._kinds)))
    assert stages.get("unconstrained", 0) > 0 and stages.get("solved", 0) > 0
    assert fast.stats.full_qp > 0


@kernel
def test_kernel_qp_stage_is_kkt_optimal(planar, min_time) -> None:
    """On the kernel's QP steps the torque-only QP (DAQP) solves min ½ xᵀHx + gᵀx s.t. lo ≤ C x ≤ hi on the rows the
    kernel wrote: stationarity H x + g + Cᵀ z = 0, primal feasibility, and a multiplier only on an active row, of
    the side of its bound."""
    fast, _ = pair(planar, min_time, solver="daqp", v_max=20.0)
    fast.reset(0.0, Q0, np.zeros(2))
    rng = np.random.default_rng(7)
    checked = 0
    for i in range(300):
        s = min_time.sample(1e-3 * i)
        fast(1e-3 * i, s.pos + 0.05 * rng.normal(size=2), s.vel + 2.0 * rng.normal(size=2))
        sol, nat = fast.last, fast._native
        assert sol is not None and nat is not None
        if sol.status != "solved" or sol.z.size != fast._nz:
            continue
        nz = fast._nz
        C, lo, hi, H = fast._C[:nz], fast._lo[:nz], fast._hi[:nz], fast._qp_tau.H_inv
        H = np.linalg.inv(H)
        scale = 1.0 + np.abs(nat.g).max()
        assert np.abs(H @ sol.x + nat.g + C.T @ sol.z).max() <= 1e-8 * scale
        cx = C @ sol.x
        assert np.all(cx >= lo - 1e-6) and np.all(cx <= hi + 1e-6)
        assert np.all(np.abs(cx[sol.z > 1e-9] - hi[sol.z > 1e-9]) <= 1e-6)
        assert np.all(np.abs(cx[sol.z < -1e-9] - lo[sol.z < -1e-9]) <= 1e-6)
        assert np.all(cx - lo >= -1e-6) and np.all(hi - cx >= -1e-6)
        checked += 1
    assert checked > 10


@kernel
def test_kernel_closed_loop_is_the_python_loop(planar, min_time) -> None:
    """The near-limit move (DAQP, the 1 ms prediction) closed on the RK4 plant: the two paths' runs equal to
    round-off, step by step, with the same stages."""
    runs = []
    for nat in (True, False):
        ctrl = ConstrainedMPC(
            planar, min_time, 1 / 0.1961**2, 2.0 / 0.1961, 20, 1e-3, 100.0, solver="daqp", delay=1e-3, native=nat
        )
        rec = simulate(ArmPlant(planar), ctrl, Q0, np.zeros(2), SimSettings(dt=1e-3, duration=0.8, integrator="rk4"))
        runs.append((rec, ctrl.stats.summary()))
    (a, sa), (b, sb) = runs
    assert {k: sa[k] for k in ("unconstrained", "torque_qp", "full_qp", "fallbacks")} == {
        k: sb[k] for k in ("unconstrained", "torque_qp", "full_qp", "fallbacks")
    }
    assert sa["torque_qp"] > 0
    np.testing.assert_allclose(a.q, b.q, rtol=0, atol=1e-9)
    np.testing.assert_allclose(a.tau, b.tau, rtol=0, atol=1e-6)


def test_python_path_without_the_kernel(planar, monkeypatch) -> None:
    """``MMPC_NATIVE=0`` (or ``native=False``): the Python path, and ``native`` says so."""
    monkeypatch.setenv("MMPC_NATIVE", "0")
    ctrl = ConstrainedMPC(planar, JointSetpoint(QG), 26.0, 10.2, 20, 1e-3, 100.0)
    assert not ctrl.native
    tau = ctrl(0.0, Q0, np.zeros(2))
    assert np.all(np.abs(tau) <= 100.0)
    monkeypatch.delenv("MMPC_NATIVE")
    assert not ConstrainedMPC(planar, JointSetpoint(QG), 26.0, 10.2, 20, 1e-3, 100.0, native=False).native


def test_knots_capability(min_time) -> None:
    """A MinTimeReference offers its knots (what ``_inside`` evaluates); a subclass that samples otherwise does not."""
    from mmpc.plan import MinTimeReference

    knots = min_time.constant_acceleration_knots()
    assert knots is not None
    h, q, v, a = knots
    assert h == pytest.approx(min_time.duration / a.shape[0]) and q.shape == v.shape == (a.shape[0] + 1, 2)

    class Shifted(MinTimeReference):
        def _inside(self, ts):
            return super()._inside(ts + 1e-3)

    other = Shifted(min_time.duration, q, v, a)
    assert other.constant_acceleration_knots() is None
