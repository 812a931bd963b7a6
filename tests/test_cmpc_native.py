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


def check_steps(
    fast: ConstrainedMPC, slow: ConstrainedMPC, states, n_exact_rows: int, tol: float = 1e-9
) -> dict[str, int]:
    """Both paths on the same states and warm starts; ``tol``: of the applied solution (DAQP's, an active-set
    solution, moves with the rows' round-off only)."""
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
        np.testing.assert_allclose(fast.last.x, slow.last.x, rtol=tol, atol=tol)
        # the torque of the applied a₀, bit for bit: RNEA at the planned-from state, then the clip
        tau = pin.rnea(slow._model, slow._data, q_pred, v_pred, fast.a_cmd)
        np.testing.assert_array_equal(fast.tau_unclipped, tau)
        np.testing.assert_array_equal(tau_fast, np.clip(tau, fast.tau_min, fast.tau_max))
        np.testing.assert_allclose(tau_fast, tau_slow, rtol=tol, atol=max(1e-7, 10.0 * tol))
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
    # ProxQP's solution is determined to its tolerance (eps_abs = 1e-6): it moves with the rows' round-off, and
    # with its arrays' memory alignment (measured: other allocations in this loop move it by 1e-14 to 1e-6)
    stages = check_steps(fast, slow, states, fast._C.shape[0], 1e-9 if solver == "daqp" else 1e-5)
    assert stages.get("unconstrained", 0) > 0 and stages.get("solved", 0) > 0


@kernel
def test_kernel_step_with_viability_rows(turntable) -> None:
    """The turntable of test_near_limit.py (q_max = 1 rad, 10 rad/s² at its torque limit) with its viability rows:
    the rows linearized at the previous plan, the same in both paths (their norm to round-off)."""
    robot = turntable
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
    counters = ("steps", "unconstrained", "torque_qp", "full_qp", "fallbacks", "cold_retries", "iterations")
    assert {k: sa[k] for k in counters} == {k: sb[k] for k in counters}  # the run summary's, QP stage compiled
    assert sa["tau_excess"] == pytest.approx(sb["tau_excess"], abs=1e-9)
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


def python_qp_stage(ctrl: ConstrainedMPC) -> ConstrainedMPC:
    """The kernel's step with its QPs solved by the Python staged solve through daqp's binding (the path of a spec
    whose solver the kernel does not compile): the oracle of the compiled QP stage on the same rows."""
    nat = ctrl._native
    assert nat is not None and nat.qp is not None
    nat.qp, nat.args.qp_tau, nat.args.qp_full = None, None, None
    return ctrl


def same_steps(fast: ConstrainedMPC, slow: ConstrainedMPC, states) -> None:
    """Both controllers called on the same states: the torque, the applied solution (x, z, iterations, status) and
    every counter equal, bit for bit, step by step."""
    for i, (q, v) in enumerate(states):
        t = 1e-3 * i
        np.testing.assert_array_equal(fast(t, q, v), slow(t, q, v))
        a, b = fast.last, slow.last
        assert a is not None and b is not None
        assert (a.status, a.iterations) == (b.status, b.iterations), i
        np.testing.assert_array_equal(a.x, b.x)
        np.testing.assert_array_equal(a.z, b.z)
        assert fast.stats.summary() == slow.stats.summary(), i


@kernel
@pytest.mark.parametrize("delay", [0.0, 1e-3])
def test_compiled_qp_stage_is_the_python_staged_solve(planar, min_time, delay) -> None:
    """The QP stage in the kernel (DAQP's C API) against the staged solve in Python (daqp's binding) on the kernel's
    rows: the closed loop of the near-limit move with a speed limit (torque-only and full QPs) bit for bit, the
    counters of the run's summary equal."""
    runs = []
    for compiled in (True, False):
        ctrl = ConstrainedMPC(
            planar, min_time, 1 / 0.1961**2, 2.0 / 0.1961, 20, 1e-3, 100.0, solver="daqp", v_max=19.0, delay=delay
        )
        assert ctrl._native is not None and ctrl._native.qp is not None  # DAQP's C API passed its check
        if not compiled:
            python_qp_stage(ctrl)
        rec = simulate(ArmPlant(planar), ctrl, Q0, np.zeros(2), SimSettings(dt=1e-3, duration=0.8, integrator="rk4"))
        runs.append((rec, ctrl.stats.summary()))
    (a, sa), (b, sb) = runs
    assert sa == sb
    assert sa["torque_qp"] > 0 and sa["full_qp"] > 0 and sa["iterations"] > 0
    for name in ("q", "w", "tau"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))


@kernel
def test_compiled_qp_stage_fallbacks_and_cold_retries(turntable) -> None:
    """The turntable with its viability rows, at states beyond its speed limit (4 rad/s; 10 rad/s² at the torque
    limit cannot bring 6 rad/s back within a step): infeasible full QPs, their cold retries and the fallback to the
    torque-only solution, in the kernel as in Python, step by step."""
    robot = turntable
    kw = {"brake_acceleration": 8.0, "solver": "daqp"}
    fast = ConstrainedMPC(robot, JointSetpoint([0.999]), 400.0, 40.0, 20, 1e-3, 5.0, **kw)
    slow = python_qp_stage(ConstrainedMPC(robot, JointSetpoint([0.999]), 400.0, 40.0, 20, 1e-3, 5.0, **kw))
    rng = np.random.default_rng(9)
    states = []
    for k in range(300):
        if k % 3 == 0:  # beyond the speed limit: the full QP is infeasible
            speed = rng.choice([-1.0, 1.0]) * rng.uniform(4.5, 7.0)
            states.append((np.array([rng.uniform(-2.0, 0.5)]), np.array([speed])))
        elif k % 3 == 1:  # near the position limit: viability and position rows active
            states.append((np.array([rng.uniform(0.99, 0.9995)]), np.array([rng.uniform(-0.5, 0.5)])))
        else:
            states.append((np.array([rng.uniform(-3.0, 0.99)]), np.array([rng.uniform(-4.0, 4.0)])))
    fast.reset(0.0, states[0][0], states[0][1])
    slow.reset(0.0, states[0][0], states[0][1])
    same_steps(fast, slow, states)
    s = fast.stats.summary()
    assert s["fallbacks"] > 0 and s["cold_retries"] > 0 and s["full_qp"] > 0 and s["torque_qp"] > 0, s


@kernel
def test_compiled_qp_stage_cold_without_warm_start(planar, min_time) -> None:
    """``warm_start=False``: every QP cold in both, the same steps."""
    kw = {"solver": "daqp", "v_max": 19.0, "warm_start": False}
    fast, _ = pair(planar, min_time, **kw)
    slow, _ = pair(planar, min_time, **kw)
    python_qp_stage(slow)
    rng = np.random.default_rng(4)
    states = []
    for i in range(300):
        s = min_time.sample(1e-3 * i)
        states.append((s.pos + 0.05 * rng.normal(size=2), s.vel + 2.0 * rng.normal(size=2)))
    same_steps(fast, slow, states)
    assert fast.stats.torque_qp + fast.stats.full_qp > 0


@kernel
def test_daqp_route_declines_on_a_mismatch(planar, min_time, monkeypatch, caplog) -> None:
    """The check of DAQP's C API against the binding: a solve that differs (the binding's result perturbed here)
    or another daqp version declines the route with one warning; fl-cmpc's kernel step then solves its QPs in
    Python, as a spec with another solver does."""
    from mmpc.control.qp import Daqp
    from mmpc.native import daqp_c

    real = Daqp._backend

    def perturbed(self, *args):  # type: ignore[no-untyped-def]
        x, z, it, status = real(self, *args)
        return x + 1e-15 * (1.0 + np.abs(x)), z, it, status

    try:
        daqp_c.api.cache_clear()
        daqp_c._LOGGED.clear()
        monkeypatch.setattr(Daqp, "_backend", perturbed)
        with caplog.at_level("WARNING", logger="mmpc.native"):
            assert daqp_c.api() is None
            ctrl = ConstrainedMPC(planar, min_time, 26.0, 10.2, 20, 1e-3, 100.0, solver="daqp")
        assert ctrl.native and ctrl._native is not None and ctrl._native.qp is None
        assert any("DAQP's C API not used" in r.getMessage() and "differs" in r.getMessage() for r in caplog.records)
        assert daqp_c.status().startswith("not used") and "differs" in daqp_c.status()  # mmpc doctor's line
        monkeypatch.setattr(Daqp, "_backend", real)
        daqp_c.api.cache_clear()
        monkeypatch.setattr(daqp_c.metadata, "version", lambda name: "0.12.0")
        caplog.clear()
        with caplog.at_level("WARNING", logger="mmpc.native"):
            assert daqp_c.api() is None
        assert any("daqp 0.12.0 installed" in r.getMessage() for r in caplog.records)
    finally:
        monkeypatch.undo()
        daqp_c.api.cache_clear()
    assert daqp_c.api() is not None and "C API: fl-cmpc's QP stage in the kernel" in daqp_c.status()
    other = ConstrainedMPC(planar, min_time, 26.0, 10.2, 20, 1e-3, 100.0, solver="proxsuite")
    assert other._native is not None and other._native.qp is None  # only DAQP is compiled


@kernel
def test_daqp_workspace_setup_failure_is_an_error() -> None:
    """DAQP's setup on an indefinite H fails (its exit flag -5): an error, the workspace freed, the process alive;
    a solve through the kernel's route is the binding's on a small QP (KKT: H x + g + Cᵀ z = 0)."""
    from mmpc.native import daqp_c

    functions, lib = daqp_c.api(), native.library()
    assert functions is not None and lib is not None
    with pytest.raises(RuntimeError, match="exit flag -5"):
        daqp_c.DaqpWorkspace(lib, functions, -np.eye(3), 3, 1e-6, 1000)
    H, C = np.diag([2.0, 1.0]), np.eye(2)
    ws = daqp_c.DaqpWorkspace(lib, functions, H, 2, 1e-6, 1000)
    g = np.array([-4.0, 1.0])
    x, z, _, flag = ws.solve(g, C, np.array([-1.0, -1.0]), np.array([1.0, 1.0]), None)
    assert flag == 1
    np.testing.assert_allclose(x, [1.0, -1.0])  # the unconstrained minimiser (2, -1) clipped on the first row
    np.testing.assert_allclose(H @ x + g + C.T @ z, 0.0, atol=1e-12)
    assert z[0] > 0.0 and z[1] == 0.0
