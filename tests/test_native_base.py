"""The base's tracking loop in the kernel (mmpc.sim.native_base) against the Python general loop, bit for bit.

Oracle: the same run with the kernel's loop refused (``NativeBaseTracking.create`` returning ``None``, and the
plant's kernel step refused too: the Python general loop of mmpc.sim.closed_loop, the controller's Python code).
Also the whole thesis base task (controllers/thesis_ddmr_mpc.toml, cut short) through the task runner.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from mmpc import load_robot, native
from mmpc.base import DiffDriveModel
from mmpc.control.base_tracking import IOTracking
from mmpc.control.io_linearization import IOLinearization
from mmpc.control.laws import PDLaw
from mmpc.errors import DivergenceError
from mmpc.plan import StraightLine
from mmpc.sim import SimSettings, simulate
from mmpc.sim.native_base import NativeBaseTracking, numpy_gemv
from mmpc.sim.native_general import NativePlantStep

URDF = Path(__file__).resolve().parents[1] / "urdf"
FIELDS = ("t", "q", "w", "a", "tau", "y", "y_ref", "v_ref", "a_cmd", "phase")

pytestmark = pytest.mark.skipif(
    native.library() is None or numpy_gemv() is None, reason=f"native kernel {native.status()}, or no numpy BLAS"
)


@pytest.fixture(scope="module")
def ddmr():
    return load_robot(URDF / "ddmr.urdf", "planar")


def controller(base, profile="linear", feedforward=True, cls=IOTracking, law_cls=PDLaw, ref_cls=StraightLine):
    io = IOLinearization(base, 0.1, 0.02)
    start = io.output(base.robot.neutral())
    law = law_cls(*(x.copy() for x in (PDLaw.create(81.0, 12.7, 2).kp, PDLaw.create(81.0, 12.7, 2).kd, np.ones(2))))
    return cls(io, law, ref_cls(start, start + np.array([3.0, 2.0]), 2.0, profile), feedforward=feedforward)


def python_loop(monkeypatch):
    monkeypatch.setattr(NativeBaseTracking, "create", classmethod(lambda cls, *a: None))
    monkeypatch.setattr(NativePlantStep, "create", classmethod(lambda cls, *a: None))


def runs(ddmr, settings, monkeypatch, **kw):
    out = []
    for kernel in (True, False):
        if not kernel:
            python_loop(monkeypatch)
        plant, ctrl_base = DiffDriveModel(ddmr), DiffDriveModel(ddmr)
        ctrl = controller(ctrl_base, **kw)
        out.append((simulate(plant, ctrl, ddmr.neutral(), np.zeros(2), settings, progress=settings.duration > 4), ctrl))
    monkeypatch.undo()
    return out


CASES = {
    "fl-mpc, RK4": ({}, {}),
    "literal law (no feed-forward), quintic reference": ({}, {"feedforward": False, "profile": "quintic"}),
    "Euler, 3 ms control, record 1 in 4": (
        {"integrator": "semi_implicit_euler", "control_period": 3e-3, "record_every": 4},
        {},
    ),
    "longer than the reference and a 4096-step chunk, progress bar": ({"duration": 5.0, "control_period": 2e-3}, {}),
}


@pytest.mark.parametrize("case", list(CASES))
def test_the_kernel_runs_the_base_controller_bit_for_bit(ddmr, case, monkeypatch):
    extra, kw = CASES[case]
    s = SimSettings(**{"dt": 1e-3, "duration": 1.0, **extra})
    (fast, c_fast), (slow, c_slow) = runs(ddmr, s, monkeypatch, **kw)
    for name in FIELDS:
        assert np.array_equal(getattr(fast, name), getattr(slow, name)), name
    for name in ("y", "y_ref", "v_ref", "a_cmd"):
        assert np.array_equal(getattr(c_fast, name), getattr(c_slow, name)), name
    assert np.abs(fast.q[-1] - ddmr.neutral()).max() > 0.1  # it moved


def test_the_kernel_is_taken_and_declines_what_it_does_not_run(ddmr):
    base = DiffDriveModel(ddmr)

    def create(ctrl, plant=base, plain=True):  # plain: no noise, saturation or delay (simulate's command); not: noise
        command = SimpleNamespace(plain=plain, rng=None if plain else np.random.default_rng(0), delay=0, compute=None)
        return NativeBaseTracking.create(plant, ctrl, SimpleNamespace(**vars(command), lim=None), 4)

    assert create(controller(DiffDriveModel(ddmr))) is not None

    class MyTracking(IOTracking):
        def command(self, t, q, eta):
            return super().command(t, q, eta)

    class MyLaw(PDLaw):
        def __call__(self, e, e_dot, a_ref, out=None):
            return super().__call__(e, e_dot, a_ref, out)

    class MyLine(StraightLine):
        def sample(self, t):
            return super().sample(t)

    class Rubbing(DiffDriveModel):
        def rates(self, q, eta, tau):
            return super().rates(q, eta, tau - 0.1 * eta)

    for ctrl in (
        controller(DiffDriveModel(ddmr), cls=MyTracking),
        controller(DiffDriveModel(ddmr), law_cls=MyLaw),
        controller(DiffDriveModel(ddmr), ref_cls=MyLine),
    ):
        assert create(ctrl) is None
    assert create(controller(DiffDriveModel(ddmr)), plant=Rubbing(ddmr)) is None
    assert create(controller(DiffDriveModel(ddmr)), plain=False) is None
    mm = DiffDriveModel(load_robot(URDF / "mmr_6dof.urdf", "planar"))
    ref = StraightLine([0.3, 0.0], [1.0, 1.0], 1.0)
    arm_base = IOTracking(IOLinearization(mm, 0.3), PDLaw.create(81.0, 12.7, 2), ref)
    assert arm_base.tracking_terms() is None  # the other joints (an arm) are held by a Python PD: not in the kernel


def test_divergence_stops_where_the_python_loop_does(ddmr, monkeypatch):
    s = SimSettings(dt=2e-2, duration=3.0, integrator="semi_implicit_euler", max_speed=30.0)
    errors = []
    for kernel in (True, False):
        if not kernel:
            python_loop(monkeypatch)
        base = DiffDriveModel(ddmr)
        io = IOLinearization(base, 0.1)
        start = io.output(ddmr.neutral())
        ctrl = IOTracking(io, PDLaw.create(5000.0, 300.0, 2), StraightLine(start, start + np.array([3.0, 2.0]), 1.0))
        with pytest.raises(DivergenceError) as info:
            simulate(DiffDriveModel(ddmr), ctrl, ddmr.neutral(), np.zeros(2), s)
        errors.append(info.value)
    monkeypatch.undo()
    assert str(errors[0]) == str(errors[1])
    for name in FIELDS:
        assert np.array_equal(getattr(errors[0].recording, name), getattr(errors[1].recording, name)), name


def test_the_thesis_base_task_is_the_python_loops_bit_for_bit(monkeypatch):
    from mmpc.app.experiment import run_spec
    from mmpc.app.spec import load_spec

    spec = load_spec(Path(__file__).resolve().parents[1] / "controllers/thesis_ddmr_mpc.toml", ["task.duration = 2.0"])
    fast = run_spec(spec)
    python_loop(monkeypatch)
    slow = run_spec(spec)
    for name in FIELDS:
        assert np.array_equal(getattr(fast.recording, name), getattr(slow.recording, name)), name
    assert fast.summary == slow.summary


def test_the_thesis_mobile_manipulator_is_the_python_loops_bit_for_bit(monkeypatch):
    """The whole two-phase task, shortened: the base phase and its phase test in the kernel, the switch's step
    (re-planned by IK) in Python, the arm phase in the kernel again; a 3 ms control period and 1 sample in 3 recorded
    (tests/test_native_mm_phase.py: the switch's step itself)."""
    import mmpc.app.tasks.mobile_manipulator as mm_task
    from mmpc.app.experiment import run_spec
    from mmpc.app.spec import load_spec

    root = Path(__file__).resolve().parents[1]
    # a 3 s line, the switch soon after (loose tolerances), then the arm phase
    sets = ["task.travel_time = 3.0", "task.duration = 6.0", "task.position_tolerance = 0.05"]
    sets += ["task.speed_tolerance = 0.05", "task.base_start = [28.0, 47.0]"]
    taken = []
    create = NativeBaseTracking.create

    def spy(*args):
        out = create(*args)
        taken.append(out is not None)
        return out

    monkeypatch.setattr(NativeBaseTracking, "create", spy)
    for extra in ([], ["sim.control_period = 3e-3", "sim.record_every = 3"]):
        spec = load_spec(root / "controllers/thesis_mmr_6dof.toml", sets + extra)
        fast = run_spec(spec)
        assert taken[-1], "the kernel did not run the mobile manipulator"
        with monkeypatch.context() as m:
            python_loop(m)
            slow = run_spec(spec)
        assert set(fast.recording.phase.tolist()) == {0, 1}  # it switched
        for name in FIELDS:
            assert np.array_equal(getattr(fast.recording, name), getattr(slow.recording, name)), name
        assert fast.summary == slow.summary
    assert mm_task is not None


def test_a_planned_arm_motion_is_tracked_by_the_python_controller_bit_for_bit(monkeypatch, safe_line):
    """With an obstacle across the arm's motion the arm phase follows a planned trajectory (issue 20), which the
    kernel's set-point arm law does not run: that phase stays the Python controller's, the recordings equal the
    Python loop's."""
    from mmpc.app.experiment import run_spec
    from mmpc.app.spec import load_spec

    lamp = 'scene.obstacles=[{shape = "sphere", size = [0.15], xyz = [30.165, 50.278, 1.357]}]'
    sets = ["task.base_start=[27.0, 45.0]", "task.travel_time=8.0", "task.duration=16.0", "sim.dt=0.002", lamp]
    # the unshaped safe task (conftest: the line, the set-point arm law): with support_margin = 0.02 the planned
    # path around this lamp is refused (its static margin is 8 mm)
    spec = load_spec(safe_line, sets)
    fast = run_spec(spec)
    assert fast.summary["scene"]["plan"]["arm"]["motion"].startswith("planned")
    with monkeypatch.context() as m:
        python_loop(m)
        slow = run_spec(spec)
    assert set(fast.recording.phase.tolist()) == {0, 1}
    for name in FIELDS:
        assert np.array_equal(getattr(fast.recording, name), getattr(slow.recording, name)), name
    assert fast.summary == slow.summary


def test_general_loop_route_says_where_the_steps_run():
    """mmpc.sim.general_loop_route names the kernel path the general loop takes, without running it."""
    from mmpc.app.spec import load_spec
    from mmpc.app.tasks.base import base_task, build_base_controller
    from mmpc.sim import general_loop_route, loop_kind

    task = base_task(load_spec(Path(__file__).resolve().parents[1] / "controllers/thesis_ddmr_mpc.toml", []))
    controller = build_base_controller(task).controller
    assert loop_kind(task.plant, controller, task.settings) == "general"
    assert general_loop_route(task.plant, controller, task.settings) == "kernel_tracking"
    noisy = dataclasses.replace(task.settings, noise_std=1e-3)  # noise: the controller runs in Python
    assert general_loop_route(task.plant, controller, noisy) == "kernel_step"
