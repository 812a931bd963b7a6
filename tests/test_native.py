"""The native kernel (mmpc/native): Pinocchio's rnea/aba on a copied model, and the fused loop in C++.

Oracles: pin.rnea / pin.aba on the original model (the copy must give the same numbers bit for bit: the same
compiled functions on the same data), and the general Python loop of mmpc.sim.simulate (the kernel evaluates
its arithmetic operation for operation: equal bit for bit as well).
"""

from __future__ import annotations

import ctypes
import shutil
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from mmpc import load_robot, native
from mmpc.control.computed_torque import ComputedTorque
from mmpc.control.laws import PDLaw
from mmpc.errors import DivergenceError
from mmpc.native import build, loader
from mmpc.plan import JointSetpoint
from mmpc.sim import ArmPlant, SimSettings, simulate
from mmpc.sim.fused_loop import FusedArm

URDF = Path(__file__).resolve().parents[1] / "urdf"
FIELDS = ("t", "q", "w", "a", "tau", "y", "y_ref", "v_ref", "a_cmd", "phase")
HAS_COMPILER = bool(shutil.which("c++") or shutil.which("g++"))

pytestmark = [
    pytest.mark.skipif(
        not native.enabled(), reason="MMPC_NATIVE=0: the kernel's own tests run in the configuration with it"
    ),
    pytest.mark.skipif(
        native.library() is None and not HAS_COMPILER, reason=f"native kernel {native.status()}, and no compiler"
    ),
]


def test_the_kernel_is_built_where_a_compiler_is():
    """`make` builds it: with a compiler present, a missing kernel is a broken build, not a fallback."""
    assert native.library() is not None, native.status()


@pytest.fixture(scope="module")
def ur5():
    return load_robot("ur5", load_visuals=False)


def prismatic_model() -> pin.Model:
    """Every joint kind the kernel copies: R{X,Y,Z}, revolute about an axis, P{X,Y,Z}, prismatic along one."""
    rng = np.random.default_rng(3)
    joints = [
        pin.JointModelRZ(),
        pin.JointModelPX(),
        pin.JointModelRevoluteUnaligned(np.array([0.6, 0.0, 0.8])),
        pin.JointModelPY(),
        pin.JointModelRX(),
        pin.JointModelPrismaticUnaligned(np.array([0.0, 0.6, -0.8])),
        pin.JointModelPZ(),
        pin.JointModelRY(),
        pin.JointModelRUBY(),  # continuous: nq = 2 (cos, sin), nv = 1
    ]
    model, parent = pin.Model(), 0
    for i, joint in enumerate(joints):
        placement = pin.SE3(pin.exp3(rng.normal(size=3)), rng.normal(size=3))
        parent = model.addJoint(parent if i != 5 else 2, joint, placement, f"j{i}")  # a branch at joint 2
        model.appendBodyToJoint(parent, pin.Inertia.Random(), pin.SE3.Random())
    model.armature = rng.uniform(0.0, 0.3, model.nv)
    model.gravity.linear = np.array([0.3, -0.2, -9.7])
    return model


@pytest.mark.parametrize("name", ["ur5", "panda", "arm_6dof", "planar_2dof", "arm_3dof", "prismatic", "mmr_6dof"])
def test_copied_model_gives_pinocchios_rnea_aba_and_crba_bit_for_bit(name):
    if name == "prismatic":
        model = prismatic_model()
    elif name == "mmr_6dof":  # the thesis mobile manipulator: planar root, continuous wheels (nq = nv + 2)
        model = load_robot(URDF / "mmr_6dof.urdf", "planar").model
    else:
        source = str(URDF / f"{name}.urdf") if (URDF / f"{name}.urdf").is_file() else name
        robot = load_robot(source, load_visuals=False).with_payload(0.7)
        model = robot.model
    copy = native.NativeRobot.create(model)
    assert copy is not None
    data = model.createData()
    rng = np.random.default_rng(7)
    for _ in range(20):
        dq, v, a = (rng.uniform(-3.0, 3.0, model.nv) for _ in range(3))
        q = pin.integrate(model, pin.neutral(model), dq)
        assert np.array_equal(copy.rnea(q, v, a), pin.rnea(model, data, q, v, a))
        assert np.array_equal(copy.aba(q, v, a), pin.aba(model, data, q, v, a))
        assert np.array_equal(copy.crba(q), pin.crba(model, data, q))
        # the loop's own forms (shared_pass.hpp): the same operations regrouped, the same bits
        assert np.array_equal(copy.aba_shared(q, v, a), pin.aba(model, data, q, v, a))
        tau, ddq = copy.rnea_aba(q, v, a)
        assert np.array_equal(tau, pin.rnea(model, data, q, v, a))
        assert np.array_equal(ddq, pin.aba(model, data, q, v, tau))
        M, tau = copy.crba_rnea(q, v, a)  # a base's step: CRBA and RNEA on one forward sweep
        assert np.array_equal(M, pin.crba(model, data, q))
        assert np.array_equal(tau, pin.rnea(model, data, q, v, a))


def test_copies_are_checked_once_per_content_and_never_shared(monkeypatch):
    """create() checks a model's copy once and then clones it: every NativeRobot has its own data, so two
    threads (two bases) never share scratch space; a model changed in place is a new content, checked again."""
    import threading

    checks = []
    agrees = native.NativeRobot._agrees
    monkeypatch.setattr(native.NativeRobot, "_agrees", lambda self, m, tol=1e-9: checks.append(1) or agrees(self, m))
    model = prismatic_model()
    first, second = native.NativeRobot.create(model), native.NativeRobot.create(model.copy())
    assert len(checks) == 1 and first.handle != second.handle
    model.inertias[3] = pin.Inertia.Random()
    changed = native.NativeRobot.create(model)
    assert len(checks) == 2 and changed is not None
    rng = np.random.default_rng(4)
    q, v, tau = pin.neutral(model), rng.normal(size=model.nv), rng.normal(size=model.nv)
    assert np.array_equal(changed.aba(q, v, tau), pin.aba(model, model.createData(), q, v, tau))

    # two bases stepped in two threads at once give the serial results (ctypes releases the GIL in a call)
    from mmpc.base import DiffDriveModel

    robot = load_robot(URDF / "mmr_6dof.urdf", "planar")
    bases = [DiffDriveModel(robot), DiffDriveModel(robot.copy())]
    states = [robot.integrate(robot.neutral(), rng.uniform(-2.0, 2.0, robot.nv)) for _ in range(200)]
    eta, u = np.full(8, 0.5), np.full(8, 0.2)
    serial = [[b.native_step(q, eta, u, 1e-3, True)[1] for q in states] for b in bases]
    out: list[list[np.ndarray]] = [[], []]

    def work(i: int) -> None:
        for _ in range(5):
            out[i] = [bases[i].native_step(q, eta, u, 1e-3, True)[1] for q in states]

    workers = [threading.Thread(target=work, args=(i,)) for i in range(2)]
    for w in workers:
        w.start()
    for w in workers:
        w.join()
    assert all(np.array_equal(x, y) for i in range(2) for x, y in zip(out[i], serial[i], strict=True))


def test_models_the_kernel_cannot_copy_run_in_python():
    free_flyer = pin.buildSampleModelHumanoidRandom()  # a free-flyer root: nq != nv
    assert native.NativeRobot.create(free_flyer) is None
    slider = pin.Model()  # a translation joint (nq = nv = 3)
    j = slider.addJoint(0, pin.JointModelTranslation(), pin.SE3.Identity(), "slider")
    slider.appendBodyToJoint(j, pin.Inertia.Random(), pin.SE3.Identity())
    assert native.NativeRobot.create(slider) is None
    wheel = pin.Model()  # continuous about an arbitrary axis: its binding does not expose the axis
    j = wheel.addJoint(0, pin.JointModelRevoluteUnboundedUnaligned(), pin.SE3.Identity(), "wheel")
    wheel.appendBodyToJoint(j, pin.Inertia.Random(), pin.SE3.Identity())
    assert native.NativeRobot.create(wheel) is None
    spherical = pin.Model()  # nq = 4, nv = 3
    j = spherical.addJoint(0, pin.JointModelSpherical(), pin.SE3.Identity(), "ball")
    spherical.appendBodyToJoint(j, pin.Inertia.Random(), pin.SE3.Identity())
    assert native.NativeRobot.create(spherical) is None


class General(ComputedTorque):  # a subclass that refuses the fast path: simulate takes its general Python loop
    def fused_terms(self) -> None:
        return None


Q0 = np.array([0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0])
GOAL = np.array([1.0, -1.0, 1.2, -1.8, -1.2, 0.5])
SETTINGS = {
    "euler": {"integrator": "semi_implicit_euler"},
    "rk4": {"integrator": "rk4"},
    "saturated, 3 ms control, record 1 in 7": {"tau_limit": 20.0, "control_period": 3e-3, "record_every": 7},
    "per-joint limits, RK4, 5 ms control": {"tau_limit": (40.0, 40.0, 30.0, 8.0, 8.0, 8.0), "control_period": 5e-3},
    "encoder noise": {"noise_std": 1e-3, "noise_seed": 11},
    "delay of 1 period": {"delay_steps": 1, "integrator": "semi_implicit_euler"},
    "noise, delay 3, saturated, 2 ms control, RK4": {
        "noise_std": 2e-3,
        "noise_seed": 5,
        "delay_steps": 3,
        "tau_limit": 30.0,
        "control_period": 2e-3,
    },
}
PYTHON_FUSED = ("noise", "delay")  # cases the Python fused loop does not take (the general loop runs)


def run(plant_robot, ctrl_robot, cls, settings, monkeypatch, enabled=True, progress=False):
    monkeypatch.setenv("MMPC_NATIVE", "1" if enabled else "0")
    ctrl = cls(ctrl_robot, PDLaw.create(25.0, 8.0, 6), JointSetpoint(GOAL))
    return simulate(ArmPlant(plant_robot), ctrl, Q0, np.zeros(6), settings, progress=progress), ctrl


@pytest.mark.parametrize("case", list(SETTINGS))
def test_native_loop_equals_the_general_python_loop_bit_for_bit(ur5, case, monkeypatch):
    s = SimSettings(dt=1e-3, duration=1.5, **SETTINGS[case])
    fast, c_fast = run(ur5, ur5, ComputedTorque, s, monkeypatch)
    slow, c_slow = run(ur5, ur5, General, s, monkeypatch)
    python, _ = run(ur5, ur5, ComputedTorque, s, monkeypatch, enabled=False)
    for name in FIELDS:
        assert np.array_equal(getattr(fast, name), getattr(slow, name)), name
        np.testing.assert_allclose(getattr(python, name), getattr(slow, name), atol=1e-9, err_msg=name)
    if any(word in case for word in PYTHON_FUSED):
        monkeypatch.setenv("MMPC_NATIVE", "1")
        ctrl = ComputedTorque(ur5, PDLaw.create(25.0, 8.0, 6), JointSetpoint(GOAL))
        ctrl.reset(0.0, Q0, np.zeros(6))
        assert FusedArm.create(ArmPlant(ur5), ctrl, s) is not None  # the kernel really ran it
    assert np.array_equal(c_fast.a_cmd, c_slow.a_cmd) and np.array_equal(c_fast.y, c_slow.y)
    assert np.abs(fast.q[-1] - Q0).max() > 0.1  # the arm moved
    if "tau_limit" in SETTINGS[case]:  # and saturation was active
        assert np.isclose(np.abs(fast.tau).max(axis=0), s.tau_limit).any()


@pytest.mark.parametrize(
    "extra",
    [
        {"integrator": "semi_implicit_euler"},
        {"control_period": 5e-3, "record_every": 3, "tau_limit": 60.0},
        {"control_period": 5e-3, "noise_std": 1e-3, "delay_steps": 2},
    ],
    ids=["euler", "rk4, 5 ms control across chunk ends, record 1 in 3, saturated", "noise and delay across chunks"],
)
def test_native_loop_with_a_model_mismatch_and_a_progress_bar(ur5, extra, monkeypatch):
    """The plant carries a payload the controller ignores (two copies in the kernel); chunked calls whose ends
    (4096, 8192) fall inside a control period: the held torque carries over."""
    heavy = ur5.with_payload(2.0)
    s = SimSettings(dt=1e-3, duration=9.0, **extra)  # > 2 chunks of 4096 steps
    fast, _ = run(heavy, ur5, ComputedTorque, s, monkeypatch, progress=True)
    slow, _ = run(heavy, ur5, General, s, monkeypatch)
    for name in FIELDS:
        assert np.array_equal(getattr(fast, name), getattr(slow, name)), name
    assert np.abs(fast.q[-1] - GOAL).max() > 1e-4  # the payload's steady error: the plant really differs


@pytest.mark.parametrize("extra", [{}, {"delay_steps": 2, "noise_std": 1e-3}], ids=["plain", "noise and delay"])
def test_native_loop_diverges_where_the_general_loop_does(ur5, extra, monkeypatch):
    s = SimSettings(dt=5e-2, duration=5.0, integrator="semi_implicit_euler", max_speed=50.0, **extra)
    errors = []
    for cls in (ComputedTorque, General):
        monkeypatch.setenv("MMPC_NATIVE", "1")
        ctrl = cls(ur5, PDLaw.create(900.0, 60.0, 6), JointSetpoint(GOAL))
        with pytest.raises(DivergenceError) as info:
            simulate(ArmPlant(ur5), ctrl, Q0, np.zeros(6), s)
        errors.append(info.value)
    fast, slow = errors
    assert str(fast) == str(slow)
    for name in FIELDS:
        assert np.array_equal(getattr(fast.recording, name), getattr(slow.recording, name)), name


class Plain(ComputedTorque):  # a subclass that overrides nothing: keeps the fast path (the kernel)
    pass


@pytest.mark.parametrize("case", ["rk4", "noise, delay 3, saturated, 2 ms control, RK4"])
def test_a_subclass_that_overrides_nothing_runs_in_the_kernel_bit_for_bit(ur5, case, monkeypatch):
    from mmpc.sim import loop_kind

    s = SimSettings(dt=1e-3, duration=1.0, **SETTINGS[case])
    monkeypatch.setenv("MMPC_NATIVE", "1")
    assert loop_kind(ArmPlant(ur5), Plain(ur5, PDLaw.create(25.0, 8.0, 6), JointSetpoint(GOAL)), s) == "native"
    assert loop_kind(ArmPlant(ur5), General(ur5, PDLaw.create(25.0, 8.0, 6), JointSetpoint(GOAL)), s) == "general"
    mine, c_mine = run(ur5, ur5, Plain, s, monkeypatch)
    built_in, c_built_in = run(ur5, ur5, ComputedTorque, s, monkeypatch)
    for name in FIELDS:
        assert np.array_equal(getattr(mine, name), getattr(built_in, name)), name
    assert np.array_equal(c_mine.a_cmd, c_built_in.a_cmd) and np.array_equal(c_mine.y, c_built_in.y)


def test_the_switch_and_the_status(ur5, monkeypatch):
    ctrl = ComputedTorque(ur5, PDLaw.create(25.0, 8.0, 6), JointSetpoint(GOAL))
    ctrl.reset(0.0, Q0, np.zeros(6))
    monkeypatch.setenv("MMPC_NATIVE", "0")
    assert FusedArm.create(ArmPlant(ur5), ctrl, SimSettings()).native is None
    assert native.status() == "disabled (MMPC_NATIVE=0)"
    monkeypatch.setenv("MMPC_NATIVE", "1")
    assert FusedArm.create(ArmPlant(ur5), ctrl, SimSettings()).native is not None
    assert native.status().startswith("loaded from ")


def test_build_is_cached_by_key_and_reports_a_missing_compiler(monkeypatch, capsys):
    path = build.build()
    assert path.name == f"kernel-{build.key()}.so"
    package, _ = native.installed()  # the loader prefers the package's build (pip install) to the run-time one
    assert native.kernel_path() == (package or path)
    assert build.build() == path  # cached: no second compile
    monkeypatch.setenv("CXX", "/nonexistent/c++")
    assert build.main(["--force"]) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith("mmpc.native.build: /nonexistent/c++ --version failed") and "\n" not in err


@pytest.mark.parametrize("urdf", ["ddmr.urdf", "mmr_6dof.urdf"])
def test_base_reduced_dynamics_in_the_kernel_equal_the_numpy_terms(urdf, monkeypatch):
    """DiffDriveModel's M̄, V̄ (eq. 3.24-3.25) from one kernel call equal the CRBA/RNEA + numpy products."""
    from mmpc.base import DiffDriveModel

    robot = load_robot(URDF / urdf, "planar")
    fast = DiffDriveModel(robot)
    monkeypatch.setenv("MMPC_NATIVE", "0")
    slow = DiffDriveModel(robot)
    assert fast._native is not None and slow._native is None
    rng = np.random.default_rng(2)
    for _ in range(10):
        q = robot.integrate(robot.neutral(), rng.uniform(-2.0, 2.0, robot.nv))
        eta = rng.uniform(-3.0, 3.0, fast.n_eta)
        a, b = fast.reduced_dynamics(q, eta), slow.reduced_dynamics(q, eta)
        np.testing.assert_allclose(a.M_bar, b.M_bar, rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(a.V_bar, b.V_bar, rtol=1e-13, atol=1e-12)
        np.testing.assert_allclose(fast.velocity(q, eta), slow.velocity(q, eta), rtol=0, atol=0)
        first = fast.reduced_dynamics(q, eta)
        fast.reduced_dynamics(q, 2.0 * eta)  # results are fresh arrays: a later call does not change them
        assert np.array_equal(first.M_bar, a.M_bar) and np.array_equal(first.V_bar, a.V_bar)


@pytest.mark.parametrize("urdf", ["ddmr.urdf", "mmr_6dof.urdf"])
def test_base_step_in_the_kernel_equals_the_python_integrators(urdf, monkeypatch):
    """DiffDriveModel.native_step (eq. 3.27 at every stage, pin's integrate, S refilled per stage) against
    rk4_step_rate / semi_implicit_euler_step_rate on the Python rates, at random states."""
    from mmpc.base import DiffDriveModel
    from mmpc.sim.integrators import rk4_step_rate, semi_implicit_euler_step_rate

    robot = load_robot(URDF / urdf, "planar")
    fast = DiffDriveModel(robot)
    monkeypatch.setenv("MMPC_NATIVE", "0")
    slow = DiffDriveModel(robot)
    assert fast.has_native_step and not slow.has_native_step
    rng = np.random.default_rng(8)
    for _ in range(20):
        q = robot.integrate(robot.neutral(), rng.uniform(-3.0, 3.0, robot.nv))
        eta, tau = rng.uniform(-4.0, 4.0, fast.n_eta), rng.uniform(-3.0, 3.0, fast.n_eta)

        def f(q_, w_, tau=tau):
            return slow.rates(q_, w_, tau)

        for rk4, dt in ((True, 1e-3), (False, 1e-3), (True, 0.05)):
            if rk4:
                ref = rk4_step_rate(q, eta, dt, f, robot.integrate)
            else:
                ref = semi_implicit_euler_step_rate(q, eta, dt, f, robot.integrate, slow.tangent)
            got = fast.native_step(q, eta, tau, dt, rk4)
            for x, y in zip(got, ref, strict=True):
                np.testing.assert_allclose(x, y, rtol=1e-13, atol=1e-13)
    assert np.array_equal(fast.selection_matrix(q), slow.selection_matrix(q))  # S's buffer left consistent


def test_base_run_in_the_kernel_and_its_singular_inertia(monkeypatch):
    """A whole base run takes the kernel's step and equals the Python loop to round-off; a reduced inertia that
    is not positive definite raises the Python path's SingularityError."""
    from mmpc.base import DiffDriveModel
    from mmpc.errors import SingularityError

    robot = load_robot(URDF / "ddmr.urdf", "planar")
    q0 = robot.neutral()

    class Torques:  # a constant torque: open loop, the plant alone
        def reset(self, t, q, w):
            pass

        def __call__(self, t, q, w):
            return np.array([0.4, 0.3])

    recs = []
    for flag in ("1", "0"):
        monkeypatch.setenv("MMPC_NATIVE", flag)
        base = DiffDriveModel(robot)
        assert base.has_native_step == (flag == "1")
        recs.append(simulate(base, Torques(), q0, np.zeros(2), SimSettings(dt=1e-3, duration=2.0)))
    for name in ("q", "w", "a", "tau"):
        np.testing.assert_allclose(getattr(recs[0], name), getattr(recs[1], name), rtol=1e-12, atol=1e-12)
    assert np.abs(recs[0].q[-1] - q0).max() > 0.1  # it moved

    # M̄ = Sᵀ M S is positive definite whenever the copy passed its ABA check (M is), so the kernel's failed
    # Cholesky is reached here through an S with a zero column: the same SingularityError as LAPACK's
    monkeypatch.setenv("MMPC_NATIVE", "1")
    base = DiffDriveModel(robot)
    S = base.selection_matrix(q0)
    S[:, 1] = 0.0
    base._step = native.NativeRobot.create(robot.model).base_step(S, ((1.0, 0.0), (0.0, 0.0)), 2)
    with pytest.raises(SingularityError, match="not positive definite"):
        simulate(base, Torques(), q0, np.zeros(2), SimSettings(dt=1e-3, duration=0.01))


@pytest.mark.parametrize("urdf", ["planar_2dof.urdf", "arm_3dof.urdf", "arm_6dof.urdf", "panda"])
@pytest.mark.parametrize("integrator", ["semi_implicit_euler", "rk4"])
def test_batch_setpoint_in_the_kernel_equals_the_python_batch_bit_for_bit(urdf, integrator, monkeypatch):
    """simulate_batch's common case (set point, exact identity, no limit) in batch.hpp: every metric the same bits
    as mmpc.sim.batch.BatchLoop, block reductions (300 steps: blocks of 128, 128, 45), divergence freeze included."""
    import dataclasses

    from mmpc.sim import batch
    from mmpc.sim.batch import simulate_batch

    taken: list[bool] = []
    real = batch.native_run
    monkeypatch.setattr(batch, "native_run", lambda *a: taken.append(real(*a)) or taken[-1])
    robot = load_robot(URDF / urdf if urdf.endswith(".urdf") else urdf, load_visuals=False)
    n = robot.nv
    rng = np.random.default_rng(1)
    kp, kd = rng.uniform(1.0, 400.0, (9, n)), rng.uniform(0.5, 40.0, (9, n))
    kp[0] = 1e7  # diverges
    lo, hi = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
    q0, goal = (lo + (hi - lo) * rng.uniform(0.3, 0.7, n) for _ in range(2))
    settings = SimSettings(dt=1e-3, duration=0.3, integrator=integrator, max_speed=200.0)
    out = []
    for flag in ("1", "0"):
        monkeypatch.setenv("MMPC_NATIVE", flag)
        out.append(simulate_batch(robot, kp, kd, q0, goal, settings, band_mode="absolute" if n == 3 else "relative"))
    fast, slow = out
    assert taken == [True, False]  # the kernel ran the first, Python the second
    assert fast.diverged[0] and fast.diverged.sum() == 1
    # a batch of one candidate is that candidate of the larger batch (in either loop: the sums run in order)
    for flag in ("1", "0"):
        monkeypatch.setenv("MMPC_NATIVE", flag)
        one = simulate_batch(robot, kp[3:4], kd[3:4], q0, goal, settings)
        assert np.array_equal(one.energy, fast.energy[3:4]) and np.array_equal(one.sum_e2, fast.sum_e2[3:4])
    for field in dataclasses.fields(fast):
        x, y = getattr(fast, field.name), getattr(slow, field.name)
        if isinstance(x, np.ndarray):
            assert np.array_equal(x, y, equal_nan=True), field.name
        else:
            assert x == y or (x is None and y is None), field.name


def test_the_loader_checks_the_layout_the_pinocchio_and_the_sources(monkeypatch):
    """The loaded library agrees with the loader on the ABI, the argument-struct sizes, the Pinocchio it was
    compiled against and (the package's build) its sources; a difference in any of them rejects it."""
    lib = native.library()
    assert loader.layout_mismatch(lib) is None
    monkeypatch.setattr(loader, "ABI_VERSION", loader.ABI_VERSION + 1)
    assert loader.layout_mismatch(lib).startswith("ABI ")
    monkeypatch.undo()
    monkeypatch.setattr(loader, "BatchArgs", type("BatchArgs", (ctypes.Structure,), {"_fields_": []}))
    assert loader.layout_mismatch(lib).startswith("argument struct sizes ")
    monkeypatch.undo()
    monkeypatch.setattr(pin, "__version__", "4.1.999")
    assert loader.layout_mismatch(lib).startswith("built against Pinocchio ")
    monkeypatch.undo()
    lib.mmpc_source_hash.restype = ctypes.c_char_p
    if lib.mmpc_source_hash():  # the package's build records its sources' hash (the run-time build: its file name)
        assert lib.mmpc_source_hash().decode() == build.source_hash()
        monkeypatch.setattr(build, "source_hash", lambda: "0" * 16)
        assert "other kernel sources" in loader.layout_mismatch(lib)


def test_the_status_says_which_build_is_loaded():
    package, why = native.installed()
    assert (package is None) == bool(why)
    kind = "the package's build" if package is not None else "run-time build"
    assert native.status() == f"loaded from {native.kernel_path()} ({kind})"
