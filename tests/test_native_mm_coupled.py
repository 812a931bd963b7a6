"""The coupled mobile-manipulator controller in the kernel (mmpc.sim.native_base, base_track.hpp) against Python.

``controller.model = "coupled"``: one computed torque of the whole robot, IOTracking on the robot's own model with
the arm law's accelerations as the other joints' u (``IOTracking.wheel_torques(t, q, eta, a_arm)``), and
``task.mode = "whole_body"`` (the arm heads for its goal while the base drives) on both models. Oracle: the same
spec run by the Python general loop (both kernel paths refused), bit for bit: every recorded array (the phase
included) and the summary; the kernel stops only at the switch (one Python step, the controller's own call that
re-plans the arm's goal by IK), none when the switch never comes. The helpers are tests/test_native_mm_phase.py's.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from test_native_mm_phase import LOOSE, SHORT, both, built_controller, switch_step

from mmpc import native
from mmpc.app.experiment import run_spec
from mmpc.app.spec import load_spec
from mmpc.control.base_tracking import IOTracking
from mmpc.control.mobile_manipulator import MobileManipulatorController
from mmpc.sim.native_base import NativeBaseTracking, numpy_ddot, numpy_gemv

pytestmark = pytest.mark.skipif(
    native.library() is None or numpy_gemv() is None or numpy_ddot() is None,
    reason=f"native kernel {native.status()}, or no numpy BLAS",
)

ROOT = Path(__file__).resolve().parents[1]
COUPLED = ['controller.model = "coupled"']
WHOLE_BODY = ['task.mode = "whole_body"']

CASES = {
    "coupled, loose tolerances": [*COUPLED, *LOOSE],
    "coupled, a 0.25 s dwell": [*COUPLED, *LOOSE, "task.dwell = 0.25"],
    "coupled, 3 ms control, 1 sample in 3": [*COUPLED, *LOOSE, "sim.control_period = 3e-3", "sim.record_every = 3"],
    "coupled, semi-implicit Euler": [*COUPLED, *LOOSE, 'sim.integrator = "semi_implicit_euler"', "sim.dt = 2e-3"],
    "coupled, whole body": [*COUPLED, *WHOLE_BODY, *LOOSE],
    "decoupled, whole body": [*WHOLE_BODY, *LOOSE],
}


def models(out: dict[str, Any]) -> tuple[bool, str]:
    ctrl: MobileManipulatorController = out["ctrl"]
    return ctrl.coupled, ctrl.mode


@pytest.mark.parametrize("case", list(CASES))
def test_the_kernel_runs_the_python_controllers_loop(monkeypatch, case):
    out = both(monkeypatch, SHORT + CASES[case])  # asserts every recorded array and the summary equal
    assert models(out) == (case.startswith("coupled"), "whole_body" if "whole body" in case else "two_phase")
    rec = out["fast"].recording
    assert set(rec.phase.tolist()) == {0, 1}  # it switched, once
    assert np.all(np.diff(rec.phase.astype(int)) >= 0)
    (i, end), *rest = out["spans"]
    assert end - i == 1 and not rest  # one Python step: the switch's own call
    t_switch = out["ctrl"].switch_time
    assert t_switch is not None and t_switch >= 3.0 and t_switch == i * out["dt"]
    if "whole body" in case:  # the arm already moved towards its goal during the base phase
        q_arm = rec.q[rec.phase == 0][:, out["ctrl"].arm_q]
        assert np.abs(q_arm[-1] - q_arm[0]).max() > 0.1


def test_a_coupled_dwell_across_the_kernels_chunks(monkeypatch):
    """With a progress bar the kernel runs 4096 steps a call: the dwell spans the border of two calls."""
    out = both(monkeypatch, [*SHORT, *COUPLED, *LOOSE, "task.dwell = 1.3"], progress=True)
    rec = out["fast"].recording
    k = switch_step(rec)
    assert k is not None and rec.t[k] > 4.096 and rec.t[k] - 1.3 < 4.096
    assert [end - i for i, end in out["spans"]] == [1]


def test_a_coupled_switch_that_never_comes_stays_in_the_kernel(monkeypatch):
    out = both(monkeypatch, [*SHORT, *COUPLED, "task.position_tolerance = 1e-9", "task.speed_tolerance = 1e-9"])
    assert set(out["fast"].recording.phase.tolist()) == {0}
    assert out["spans"] == []
    assert out["ctrl"].switch_time is None


def test_the_coupled_terms_and_what_still_declines(monkeypatch):
    ctrl = built_controller(monkeypatch, [*SHORT, *COUPLED, *LOOSE])
    terms = ctrl.kernel_terms()
    assert ctrl.coupled and terms is not None and terms.arm_model is None
    assert terms.base.base.n_eta == 2 + ctrl.n_arm  # the controller's model is the whole robot
    # the base tracker alone, with the arm's hold law of its own (hold_acceleration), is Python's
    assert ctrl.base.tracking_terms() is None
    assert ctrl.base.tracking_terms(other_joints=True) is not None

    class MyCall(MobileManipulatorController):
        def __call__(self, t, q, w):
            return super().__call__(t, q, w)

    class MyTorques(IOTracking):
        def wheel_torques(self, t, q, eta, joint_acc=None):
            return super().wheel_torques(t, q, eta, joint_acc)

    ctrl.__class__ = MyCall
    assert ctrl.kernel_terms() is None
    ctrl.__class__ = MobileManipulatorController
    ctrl.base.__class__ = MyTorques
    assert ctrl.kernel_terms() is None


def test_a_subclass_runs_in_python(monkeypatch):
    """A subclass overriding a method the kernel replaces runs its own code: the general loop's plant step only."""
    calls: list[float] = []

    class Counting(MobileManipulatorController):
        def __call__(self, t, q, w):
            calls.append(t)
            return super().__call__(t, q, w)

    spec = load_spec(ROOT / "controllers/thesis_mmr_6dof.toml", [*SHORT, *COUPLED, *LOOSE, "task.duration = 3.1"])
    runs: list[Any] = []
    with monkeypatch.context() as m:
        m.setattr("mmpc.app.tasks.mobile_manipulator.MobileManipulatorController", Counting)
        m.setattr(NativeBaseTracking, "run", lambda self, *a: runs.append(1))
        res = run_spec(spec)
    assert not runs  # the kernel's loop never ran
    assert len(calls) >= res.recording.t.size  # the controller's own call at every step (and at reset)
