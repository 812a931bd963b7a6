"""The robust mobile-manipulator controller in the kernel (mmpc.sim.native_base, mm_robust.hpp) against Python.

controllers/thesis_mmr_robust.toml: RobustMobileManipulatorController with the base's integral action
(IntegralIOTracking, the band of conditional integration), the arm's momentum observer (τ_arm = RNEA − r) and the
URDF's torque limits (the controller's saturation, the observer told the saturated torque, and the simulator's).
Oracle: the same spec run by the Python general loop (both kernel paths refused), bit for bit: every recorded array
(the phase included), the summary, and the controller's final state (the integral z and its previous time, the
observer's r, integral, beta, previous torque and time): the kernel advances the Python objects' own arrays and
carries their times across its chunks and the switch's Python step. The helpers are tests/test_native_mm_phase.py's.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from test_native_mm_phase import FIELDS, LOOSE, SHORT, python_loop, switch_step

from mmpc import native
from mmpc.app.experiment import run_spec
from mmpc.app.spec import load_spec
from mmpc.control.mobile_manipulator import MobileManipulatorController
from mmpc.control.mobile_manipulator_robust import IntegralIOTracking, RobustMobileManipulatorController
from mmpc.control.observer import MomentumObserver
from mmpc.sim.native_base import NativeBaseTracking, numpy_ddot, numpy_gemv

pytestmark = pytest.mark.skipif(
    native.library() is None or numpy_gemv() is None or numpy_ddot() is None,
    reason=f"native kernel {native.status()}, or no numpy BLAS",
)

ROOT = Path(__file__).resolve().parents[1]
ROBUST = ROOT / "controllers/thesis_mmr_robust.toml"
# the base's plain predictive law (thesis_mmr_6dof.toml's) for fl-mpci; the arm's plain law for fl-dob
NO_INTEGRAL = (
    'kind = "fl-mpci"\nomega0 = 9.0\nzeta = 0.75\nsigma = 3.0\nintegral_band = 0.05\n',
    'kind = "fl-mpc"\ncost = "effort"\nh = 0.1483\nrho = 1e-4\n',
)
NO_OBSERVER = ('kind = "fl-dob"\ncost = "velocity"\n', 'kind = "fl-mpc"\ncost = "velocity"\n')
NO_OBSERVER_GAIN = ("observer_gain = 50.0\n", "")
NO_LIMIT = ('tau_limit = "urdf"', "")
#: the wheels' and the second arm joint's limits lowered below the robust laws' peak torques (8.9, 62 N m)
SATURATING = ["sim.tau_limit = [5.0, 5.0, 100.0, 40.0, 100.0, 100.0, 100.0, 100.0]"]


def spec_file(tmp_path: Path, *edits: tuple[str, str]) -> Path:
    """The robust spec with its text edited (the URDFs' paths made absolute)."""
    text = ROBUST.read_text().replace('"../urdf/', f'"{ROOT}/urdf/')
    for old, new in edits:
        assert old in text, old
        text = text.replace(old, new)
    path = tmp_path / "robust.toml"
    path.write_text(text)
    return path


def state(ctrl: Any) -> dict[str, Any]:
    """The robust controller's state the kernel advances (and the phase test's)."""
    out: dict[str, Any] = {"phase": ctrl.phase, "switch": ctrl.switch_time, "since": ctrl._within_since}
    if isinstance(ctrl.base, IntegralIOTracking):
        out |= {"z": ctrl.base.z.copy(), "z_t": ctrl.base._t_prev}
    obs = ctrl.observer
    if obs is not None:
        out |= {"r": obs.r.copy(), "integral": obs._integral.copy(), "beta": obs._beta.copy()}
        out |= {"tau_prev": obs._tau_prev.copy(), "t_prev": obs._t_prev}
    return out


def same_state(a: dict[str, Any], b: dict[str, Any]) -> bool:
    return a.keys() == b.keys() and all(np.array_equal(a[n], b[n]) if a[n] is not None else b[n] is None for n in a)


def both(monkeypatch: pytest.MonkeyPatch, path: Path, sets: list[str], progress: bool = False) -> dict[str, Any]:
    """The spec's run by the kernel (spied: its controller, the Python steps' spans) and by the Python loop (its
    controller kept by a reset wrapper, which also keeps it out of the kernel)."""
    spec = load_spec(path, sets)
    spans: list[tuple[int, int]] = []
    fast_ctrl: list[Any] = []
    slow_ctrl: list[Any] = []
    run, steps = NativeBaseTracking.run, NativeBaseTracking._python_steps
    reset = RobustMobileManipulatorController.reset

    def spy_run(self, controller, *args):
        fast_ctrl.append(controller)
        return run(self, controller, *args)

    def spy_steps(self, controller, i, *args):
        end = steps(self, controller, i, *args)
        spans.append((i, end))
        return end

    def spy_reset(self, t0, q, w):
        slow_ctrl.append(self)
        return reset(self, t0, q, w)

    with monkeypatch.context() as m:
        m.setattr(NativeBaseTracking, "run", spy_run)
        m.setattr(NativeBaseTracking, "_python_steps", spy_steps)
        fast = run_spec(spec, progress=progress)
    assert len(fast_ctrl) == 1, "the kernel did not run the robust mobile manipulator"
    assert isinstance(fast_ctrl[0], RobustMobileManipulatorController)
    with monkeypatch.context() as m:
        python_loop(m)
        m.setattr(RobustMobileManipulatorController, "reset", spy_reset)
        slow = run_spec(spec, progress=progress)
    for name in FIELDS:
        assert np.array_equal(getattr(fast.recording, name), getattr(slow.recording, name)), name
    assert fast.summary == slow.summary
    assert len(slow_ctrl) == 1 and same_state(state(fast_ctrl[0]), state(slow_ctrl[0]))
    return {"fast": fast, "spans": spans, "ctrl": fast_ctrl[0], "dt": spec.sim.dt}


CASES: dict[str, tuple[tuple[tuple[str, str], ...], list[str]]] = {
    "the shipped laws": ((), []),
    "the integral always on (no band)": ((), []),
    "a band no error exceeds": ((), ["base_controller.integral_band = 1e9"]),
    "no integral (the base's plain law)": ((NO_INTEGRAL,), []),
    "no observer (the arm's plain law), limits that saturate": ((NO_OBSERVER, NO_OBSERVER_GAIN), SATURATING),
    "no limit": ((NO_LIMIT,), []),
    "limits that saturate": ((), SATURATING),
    "3 ms control, 1 sample in 3": ((), ["sim.control_period = 3e-3", "sim.record_every = 3"]),
    "whole body": ((), ['task.mode = "whole_body"']),
    "a 1 kg payload, a heavier base": ((), ["plant.payload = 1.0", "plant.inertia_scale = 1.1"]),
}


@pytest.mark.parametrize("case", list(CASES))
def test_the_kernel_runs_the_python_robust_loop(monkeypatch, tmp_path, case):
    edits, sets = CASES[case]
    if "no band" in case:  # the spec always has a band (its default 0.6 m): None as a Python caller gives it
        init = IntegralIOTracking.__init__

        def no_band(self, io, law, reference, integral_band=None):
            init(self, io, law, reference, None)

        monkeypatch.setattr(IntegralIOTracking, "__init__", no_band)
    out = both(monkeypatch, spec_file(tmp_path, *edits), SHORT + LOOSE + sets)
    ctrl: RobustMobileManipulatorController = out["ctrl"]
    assert isinstance(ctrl.base, IntegralIOTracking) == (NO_INTEGRAL not in edits)
    assert (ctrl.observer is None) == (NO_OBSERVER in edits)
    assert (ctrl.tau_limit is None) == (NO_LIMIT in edits)
    if "no band" in case:
        assert ctrl.base.integral_band is None
    rec = out["fast"].recording
    assert set(rec.phase.tolist()) == {0, 1}  # it switched, once, at the kernel's stop
    (i, end), *rest = out["spans"]
    assert end - i == 1 and not rest
    assert ctrl.switch_time == i * out["dt"]
    if ctrl.observer is not None:
        assert np.abs(ctrl.observer.r).max() > 0.0
    if isinstance(ctrl.base, IntegralIOTracking):
        assert np.abs(ctrl.base.z).max() > 0.0
    if "saturate" in case:
        limit = np.array([5.0, 5.0, 100.0, 40.0, 100.0, 100.0, 100.0, 100.0])
        hit = np.abs(rec.tau) == limit
        assert hit[:, :2].any() and hit[:, 3].any()  # the wheels and the second arm joint at their limits
        assert np.all(np.abs(rec.tau) <= limit)


def test_a_band_that_freezes_the_integral_for_part_of_the_run(monkeypatch, tmp_path):
    """integral_band = 2 mm: C's error exceeds it during the drive (z frozen) and is within it at other control
    steps (z advancing), on both outputs."""
    out = both(monkeypatch, spec_file(tmp_path), [*SHORT, *LOOSE, "base_controller.integral_band = 0.002"])
    rec = out["fast"].recording
    base = rec.phase == 0
    e = np.abs(rec.y_ref[base, :2] - rec.y[base, :2])
    assert (e > 0.002).any(axis=0).all() and (e <= 0.002).any(axis=0).all()
    assert np.abs(out["ctrl"].base.z).max() > 0.0


def test_the_state_across_the_kernels_chunks_and_a_dwell(monkeypatch, tmp_path):
    """With a progress bar the kernel runs 4096 steps a call: the integral's and the observer's times are carried
    across each border, and a dwell begun in one call ends in the next."""
    out = both(monkeypatch, spec_file(tmp_path), [*SHORT, *LOOSE, "task.dwell = 1.3"], progress=True)
    rec = out["fast"].recording
    k = switch_step(rec)
    assert k is not None and rec.t[k] > 4.096 and rec.t[k] - 1.3 < 4.096
    assert [end - i for i, end in out["spans"]] == [1]


def test_a_switch_that_never_comes_stays_in_the_kernel(monkeypatch, tmp_path):
    out = both(monkeypatch, spec_file(tmp_path), [*SHORT, "task.position_tolerance = 1e-9"])
    assert set(out["fast"].recording.phase.tolist()) == {0}
    assert out["spans"] == []


def test_the_plain_controller_under_the_simulators_saturation(monkeypatch):
    """sim.tau_limit on the thesis's spec (no robust law): the simulator's saturation in the kernel, bit for bit."""
    from test_native_mm_phase import both as plain_both

    out = plain_both(monkeypatch, [*SHORT, *LOOSE, *SATURATING])
    assert (np.abs(out["fast"].recording.tau[:, :2]) == 5.0).any()


def test_what_the_kernel_does_not_run_declines(tmp_path):
    """Subclasses overriding a method the kernel replaces, of the controller, its integral tracker or its observer,
    decline to the Python controller (the plant's kernel step); so does a plain controller on an integral tracker."""
    spec = load_spec(spec_file(tmp_path), [*SHORT, *LOOSE])
    seen: list[Any] = []
    create = NativeBaseTracking.create

    def spy(cls, plant, controller, command, stages):
        seen.append((plant, controller, command, stages))
        return create(plant, controller, command, stages)

    with pytest.MonkeyPatch.context() as m:
        m.setattr(NativeBaseTracking, "create", classmethod(spy))
        run_spec(spec)
    plant, ctrl, command, stages = seen[0]
    assert ctrl.kernel_terms() is not None and NativeBaseTracking.create(plant, ctrl, command, stages) is not None

    class MyCall(RobustMobileManipulatorController):
        def __call__(self, t, q, w):
            return super().__call__(t, q, w)

    class MyIntegral(IntegralIOTracking):
        def command(self, t, q, eta):
            return super().command(t, q, eta)

    class MyObserver(MomentumObserver):
        def update(self, t, q, v):
            return super().update(t, q, v)

    ctrl.__class__ = MyCall
    assert ctrl.kernel_terms() is None
    ctrl.__class__ = RobustMobileManipulatorController
    base, obs = ctrl.base, ctrl.observer
    base.__class__ = MyIntegral
    assert base.integral_terms() is None and ctrl.kernel_terms() is None
    base.__class__ = IntegralIOTracking
    assert base.tracking_terms() is None  # a kernel without the integral must not run it
    obs.__class__ = MyObserver
    assert ctrl.kernel_terms() is None
    obs.__class__ = MomentumObserver
    assert ctrl.kernel_terms() is not None
    plain = ctrl.__class__
    ctrl.__class__ = MobileManipulatorController  # the plain controller on the integral tracker
    assert ctrl.kernel_terms() is None
    ctrl.__class__ = plain
