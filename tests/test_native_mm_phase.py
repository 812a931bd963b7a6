"""The mobile manipulator's phase test in the kernel (mmpc.sim.native_base, base_track.hpp) against the Python loop.

Oracle: the same spec run by the Python general loop (both kernel paths refused: MobileManipulatorController's own
``_maybe_switch``, np.linalg.norm, SwitchCondition.is_met), bit for bit: every recorded array (the phase included),
the summary (the switch time). The kernel must also stop *only* at the switch: the Python steps between its calls
are exactly one (the controller's call that re-plans the arm's goal by IK), none when the switch never comes. The
tolerance-at-the-bit case sets position_tolerance to the very error the Python controller computes at a step, so
that one ulp of difference in the kernel's norm would move the switch.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from mmpc import native
from mmpc.app.experiment import run_spec
from mmpc.app.spec import load_spec
from mmpc.control.mobile_manipulator import MobileManipulatorController
from mmpc.plan.two_phase import SwitchCondition
from mmpc.sim.native_base import NativeBaseTracking, numpy_ddot, numpy_gemv
from mmpc.sim.native_general import NativePlantStep

pytestmark = pytest.mark.skipif(
    native.library() is None or numpy_gemv() is None or numpy_ddot() is None,
    reason=f"native kernel {native.status()}, or no numpy BLAS",
)

ROOT = Path(__file__).resolve().parents[1]
FIELDS = ("t", "q", "w", "a", "tau", "y", "y_ref", "v_ref", "a_cmd", "phase")
# a 3 s line ending near the standoff point, then the arm phase (the thesis task, shortened)
SHORT = ["task.travel_time = 3.0", "task.duration = 5.0", "task.base_start = [28.0, 47.0]"]
LOOSE = ["task.position_tolerance = 0.05", "task.speed_tolerance = 0.05"]


def python_loop(m: pytest.MonkeyPatch) -> None:
    m.setattr(NativeBaseTracking, "create", classmethod(lambda cls, *a: None))
    m.setattr(NativePlantStep, "create", classmethod(lambda cls, *a: None))


def both(monkeypatch: pytest.MonkeyPatch, sets: list[str], progress: bool = False) -> dict[str, Any]:
    """The spec's run by the kernel (spied: its controller, the Python steps' spans) and by the Python loop."""
    spec = load_spec(ROOT / "controllers/thesis_mmr_6dof.toml", sets)
    spans: list[tuple[int, int]] = []
    controllers: list[Any] = []
    run, steps = NativeBaseTracking.run, NativeBaseTracking._python_steps

    def spy_run(self, controller, *args):
        controllers.append(controller)
        return run(self, controller, *args)

    def spy_steps(self, controller, i, *args):
        end = steps(self, controller, i, *args)
        spans.append((i, end))
        return end

    with monkeypatch.context() as m:
        m.setattr(NativeBaseTracking, "run", spy_run)
        m.setattr(NativeBaseTracking, "_python_steps", spy_steps)
        fast = run_spec(spec, progress=progress)
    assert len(controllers) == 1, "the kernel did not run the mobile manipulator"
    with monkeypatch.context() as m:
        python_loop(m)
        slow = run_spec(spec, progress=progress)
    for name in FIELDS:
        assert np.array_equal(getattr(fast.recording, name), getattr(slow.recording, name)), name
    assert fast.summary == slow.summary
    return {"fast": fast, "spans": spans, "ctrl": controllers[0], "dt": spec.sim.dt}


def switch_step(rec: Any) -> int | None:
    """The first recorded sample in the arm phase (every step recorded), or None."""
    hits = np.flatnonzero(rec.phase == 1)
    return int(hits[0]) if hits.size else None


CASES = {
    "loose tolerances, no dwell": LOOSE,
    "a 0.25 s dwell": [*LOOSE, "task.dwell = 0.25"],
    "3 ms control, 1 sample in 3": [*LOOSE, "sim.control_period = 3e-3", "sim.record_every = 3"],
    "semi-implicit Euler, 2 ms": [*LOOSE, 'sim.integrator = "semi_implicit_euler"', "sim.dt = 2e-3"],
}


@pytest.mark.parametrize("case", list(CASES))
def test_the_kernel_switches_at_the_python_controllers_step(monkeypatch, case):
    out = both(monkeypatch, SHORT + CASES[case])
    rec = out["fast"].recording
    assert set(rec.phase.tolist()) == {0, 1}  # it switched
    assert np.all(np.diff(rec.phase.astype(int)) >= 0)  # once
    (i, end), *rest = out["spans"]
    assert end - i == 1 and not rest  # one Python step: the switch's own call
    t_switch = out["ctrl"].switch_time
    assert t_switch is not None and t_switch >= 3.0
    assert t_switch == i * out["dt"]  # the kernel stopped at the step the controller switched


def test_a_dwell_across_the_kernels_chunks(monkeypatch):
    """With a progress bar the kernel runs 4096 steps a call: a dwell begun in one call ends in the next (the
    controller's _within_since carried across)."""
    sets = [*SHORT, *LOOSE, "task.dwell = 1.3", "task.duration = 5.0"]
    out = both(monkeypatch, sets, progress=True)
    rec = out["fast"].recording
    k = switch_step(rec)
    assert k is not None and rec.t[k] > 4.096 and rec.t[k] - 1.3 < 4.096  # the dwell spans the chunks' border
    assert [end - i for i, end in out["spans"]] == [1]


def test_a_switch_that_never_comes_stays_in_the_kernel(monkeypatch):
    out = both(monkeypatch, [*SHORT, "task.position_tolerance = 1e-9", "task.speed_tolerance = 1e-9"])
    assert set(out["fast"].recording.phase.tolist()) == {0}
    assert out["spans"] == []  # no Python step at all
    assert out["ctrl"].switch_time is None


def test_the_tolerances_at_the_bit(monkeypatch):
    """Each tolerance set to the very error or speed the Python controller computes at a step of the settling, the
    other loose: the switch happens exactly there (``<=`` holds with equality), in the kernel as in Python."""
    never = both(monkeypatch, [*SHORT, "task.position_tolerance = 1e-9", "task.speed_tolerance = 1e-9"])
    ctrl: MobileManipulatorController = never["ctrl"]
    rec = never["fast"].recording
    io, goal = ctrl.base.io, ctrl._c_goal
    start = int(np.searchsorted(rec.t, 3.0))  # the first step at the reference's end (every step recorded)
    err, speed = np.empty((2, rec.t.size - start))
    for n, k in enumerate(range(start, rec.t.size)):
        qb, eb = ctrl._base_q(rec.q[k]), ctrl._base_eta(rec.w[k])
        err[n] = np.linalg.norm(io.output(qb) - goal)
        speed[n] = np.linalg.norm(io.output_velocity(qb, eb))
    # the speed decides: the first step below 5 cm/s, its speed the tolerance (every earlier step is faster)
    j = int(np.flatnonzero(speed < 0.05)[0])
    assert j > 0 and err[j] <= 0.1
    sets = [*SHORT, "task.position_tolerance = 0.1", f"task.speed_tolerance = {float(speed[j])!r}"]
    by_speed = both(monkeypatch, sets)
    assert switch_step(by_speed["fast"].recording) == start + j
    assert [end - i for i, end in by_speed["spans"]] == [1]
    # the error decides: the first step's error (the later ones larger until well after), any speed
    later = int(np.flatnonzero(err <= err[0])[1]) if np.count_nonzero(err <= err[0]) > 1 else err.size
    assert later > 1
    sets = [*SHORT, f"task.position_tolerance = {float(err[0])!r}", "task.speed_tolerance = 100.0"]
    by_error = both(monkeypatch, sets)
    assert switch_step(by_error["fast"].recording) == start
    assert [end - i for i, end in by_error["spans"]] == [1]


def built_controller(monkeypatch, sets: list[str]) -> Any:
    """The thesis MM spec's controller as the kernel's create() sees it (the run stopped there)."""
    spec = load_spec(ROOT / "controllers/thesis_mmr_6dof.toml", sets)
    seen: list[Any] = []
    create = NativeBaseTracking.create

    def spy(cls, plant, controller, *args):
        seen.append(controller)
        return create(plant, controller, *args)

    class Built(Exception):
        pass

    def stop(self, *args):
        raise Built

    with monkeypatch.context() as m:
        m.setattr(NativeBaseTracking, "create", classmethod(spy))
        m.setattr(NativeBaseTracking, "run", stop)
        with pytest.raises(Built):
            run_spec(spec)
    return seen[0]


def test_the_phase_test_declines_what_the_kernel_does_not_run(monkeypatch):
    ctrl = built_controller(monkeypatch, SHORT + LOOSE)
    assert ctrl.kernel_terms() is not None

    class MySwitch(MobileManipulatorController):
        def _maybe_switch(self, t, q, eta):
            return super()._maybe_switch(t, q, eta)

    class Hysteresis(SwitchCondition):
        def is_met(self, position_error, speed):
            return super().is_met(position_error, speed)

    ctrl.__class__ = MySwitch
    assert ctrl.kernel_terms() is None
    ctrl.__class__ = MobileManipulatorController
    ctrl._switch = Hysteresis(0.05, 0.05)
    assert ctrl.kernel_terms() is None
