"""Base tracking (thesis sect. 3.4-3.5): IOTracking, the ``kind = "base"`` runner, the chapter 3 report.

Oracles: the analytic error dynamics ë + kd ė + kp e = 0 of an exactly I/O-linearized loop (first order in the
zero-order-hold step dt), the constraint residuals of the plant, and the thesis's gain formulas.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from mmpc import load_robot
from mmpc.app.cli import main
from mmpc.app.experiment import run_spec
from mmpc.app.spec import load_spec
from mmpc.base import DiffDriveModel
from mmpc.control.base_tracking import IOTracking
from mmpc.control.io_linearization import IOLinearization
from mmpc.control.laws import PDLaw
from mmpc.errors import ParameterError, SingularityError
from mmpc.plan.trajectory import StraightLine
from mmpc.sim import SimSettings, simulate

ROOT = Path(__file__).resolve().parents[1]
MPC = ROOT / "controllers" / "thesis_ddmr_mpc.toml"
PD = ROOT / "controllers" / "thesis_ddmr_pd.toml"


@pytest.fixture(scope="module")
def ddmr():
    return DiffDriveModel(load_robot(ROOT / "urdf" / "ddmr.urdf", root_joint="planar"))


def analytic_error(t: np.ndarray, e0: np.ndarray, ed0: np.ndarray, kp: float, kd: float) -> np.ndarray:
    """Solution of ë + kd ė + kp e = 0 (underdamped) per output, (len(t), n)."""
    sigma = kd / 2.0
    wd = math.sqrt(kp - sigma**2)
    t = t[:, None]
    return np.exp(-sigma * t) * (e0 * np.cos(wd * t) + (ed0 + sigma * e0) / wd * np.sin(wd * t))


def test_error_dynamics_are_the_analytic_second_order(ddmr):
    """Off the path, turning, on a curved-in-time reference: e = y_ref − y follows ë + kd ė + kp e = 0."""
    io = IOLinearization(ddmr, x_ca=0.2, y_ca=0.05)
    kp, kd = 16.0, 5.0  # omega0 = 4, zeta = 0.625
    ref = StraightLine([0.0, 0.0], [2.0, 1.0], 2.0, profile="quintic")  # non-zero reference acceleration
    q0 = ddmr.robot.neutral()
    q0[:3] = -0.2, 0.3, 1.2
    eta0 = np.array([3.0, -1.0])
    s0 = ref.sample(0.0)
    e0, ed0 = s0.pos - io.output(q0), s0.vel - io.output_velocity(q0, eta0)
    assert np.abs(e0).min() > 0.1 and np.abs(ed0).min() > 0.05
    dev = {}
    for dt in (2e-3, 1e-3):
        ctrl = IOTracking(io, PDLaw.create(kp, kd, 2), ref)
        rec = simulate(ddmr, ctrl, q0, eta0, SimSettings(dt=dt, duration=1.0))
        np.testing.assert_allclose(rec.y, [io.output(q) for q in rec.q], atol=1e-15)
        dev[dt] = (rec.y_ref - rec.y) - analytic_error(rec.t, e0, ed0, kp, kd)
        # constrained plant: no lateral slip, pure rolling, to round-off along the whole run
        for q, w in zip(rec.q, rec.w, strict=True):
            v = ddmr.velocity(q, w)
            assert abs(ddmr.lateral_slip_velocity(q, v)) < 1e-14
            assert max(map(abs, ddmr.rolling_residuals(q, v))) < 1e-14
    assert np.ptp(rec.q[:, 2]) > 0.3  # the base turned: Γ(θ) and V̄ really vary
    d1, d2 = np.abs(dev[1e-3]).max(), np.abs(dev[2e-3]).max()
    assert d1 < 5e-3 * np.abs(e0).max()  # 0.24 % of the initial error at 1 ms
    assert d2 / d1 == pytest.approx(2.0, rel=0.05)  # first order in dt: the zero-order hold of the torque
    richardson = 2.0 * dev[1e-3][::2] - dev[2e-3]  # same sample times: every other one of the 1 ms run
    assert np.abs(richardson).max() < 0.05 * d1


def test_thesis_mpc_tracks_the_line(capsys):
    data = _run_json(capsys, MPC, "task.duration=2.0")
    m, c = data["metrics"], data["controller"]
    assert c["kp"] == pytest.approx([81.0, 81.0]) and c["kd"] == pytest.approx([12.715, 12.715], abs=1e-3)
    assert c["offset"] == [0.1, 0.0]
    assert data["task"]["kind"] == "base" and data["task"]["reference_duration"] == 60.0
    # C starts on P_init at rest: the velocity step of the line is an impulse on ë + kd ė + kp e = 0
    v_y = 59.0 / 60.0
    wd = 9.0 * math.sqrt(1.0 - (0.999 / math.sqrt(2)) ** 2)
    sigma = 0.999 / math.sqrt(2) * 9.0
    t_peak = math.atan(wd / sigma) / wd
    assert m["max_tracking_error"][1] == pytest.approx(
        v_y * math.exp(-sigma * t_peak) * math.sin(wd * t_peak) / wd, rel=0.02
    )
    assert m["tracking_settling_time"][0] < 1.0  # eq. 3.47
    assert m["max_lateral_slip"] < 1e-14
    assert m["within_tau_limit"] and m["tau_limit"] == 150.0 and m["time_at_tau_limit"] == [0.0, 0.0]
    assert len(m["tau_min"]) == len(m["tau_max"]) == 2 and m["max_abs_tau"] > 1.0
    assert m["settling_time"] == [None, None]  # 2 s of a 60 s line: not at P_des


def test_run_extras_for_figures():
    res = run_spec(load_spec(MPC, ["task.duration=0.2"]))
    x = res.extras
    n = len(res.recording)
    for key in ("path", "path_ref", "tracking_error", "axle_path", "wheel_tau", "a_cmd"):
        assert x[key].shape == (n, 2), key
    assert x["heading"].shape == (n,) and x["t"].shape == (n,)
    np.testing.assert_allclose(x["path"][0], [1.0, 1.0], atol=1e-14)  # C placed on P_init
    np.testing.assert_allclose(x["axle_path"][0], [1.0, 1.0] - 0.1 * np.array([39.0, 59.0]) / math.hypot(39, 59))
    assert x["reference"].duration == 60.0 and x["tau_limit"] == 150.0


def test_torque_saturation_is_respected(capsys):
    data = _run_json(capsys, MPC, "task.duration=1.0", "sim.tau_limit=2.0")
    m = data["metrics"]
    assert m["max_abs_tau"] <= 2.0 + 1e-12 and m["tau_limit"] == 2.0 and m["within_tau_limit"]
    assert min(m["time_at_tau_limit"]) > 0.0  # the 11 N m of the start transient is clipped
    assert m["max_tracking_distance"] > 0.07  # worse than the unsaturated 0.060 m, but it still converges
    res = run_spec(load_spec(MPC, ["task.duration=3.0", "sim.tau_limit=2.0"]))
    assert np.linalg.norm(res.extras["tracking_error"][-1]) < 1e-3


def test_singular_offset_is_one_line_exit_2(capsys, ddmr):
    code = main(["run", str(MPC), "--set", "controller.offset=[0.0, 0.1]", "--set", "task.duration=0.1"])
    err = capsys.readouterr().err
    assert code == 2 and "[controller] offset" in err and "wheel axis" in err
    assert err.count("\n") == 1 and "Traceback" not in err
    with pytest.raises(SingularityError):
        IOLinearization(ddmr, 0.0)


def test_pd_baseline_runs(capsys):
    data = _run_json(capsys, PD, "task.duration=2.0")
    c, m = data["controller"], data["metrics"]
    assert c["kind"] == "fl-pd" and c["kp"] == [2.0, 2.0] and c["kd"] == [5.0, 5.0]
    # overdamped (zeta = 1.77), slow pole -0.44 1/s: a larger error than the MPC's, not settled after 2 s
    assert m["max_tracking_distance"] > 0.15
    assert m["tracking_settling_time"] == [None, None]


def test_ruckig_reference_is_tracked_to_the_hold_error(capsys):
    data = _run_json(capsys, ROOT / "controllers" / "ddmr_ruckig.toml", "task.duration=1.0")
    assert data["task"]["reference"] == "ruckig" and data["task"]["reference_duration"] == pytest.approx(60.0)
    assert data["metrics"]["max_tracking_distance"] < 1e-5  # only the zero-order hold against the jerk


def test_mmr_base_with_held_arm(tmp_path, ddmr):
    """The base of urdf/mmr_6dof.urdf tracks like the bare base, with the arm held at its posture."""
    spec = MPC.read_text().replace("../urdf/ddmr.urdf", str(ROOT / "urdf" / "mmr_6dof.urdf"))
    (tmp_path / "mmr.toml").write_text(spec)
    res = run_spec(load_spec(tmp_path / "mmr.toml", ["task.duration=0.5"]))
    ref = run_spec(load_spec(MPC, ["task.duration=0.5"]))
    rec = res.recording
    assert rec.tau.shape[1] == 8 and res.summary["robot"]["name"] != "ddmr"
    # straight motion at rest arm: the held-torque step is exact for both, so the errors coincide
    np.testing.assert_allclose(res.extras["tracking_error"], ref.extras["tracking_error"], atol=1e-9)
    base = DiffDriveModel(res.robot)
    arm_v = np.asarray(base.geometry.other_v_index)
    assert np.abs(rec.w[:, 2:]).max() < 1e-9
    assert np.abs(rec.q[:, arm_v] - rec.q[0, arm_v]).max() < 1e-9  # revolute arm joints: q index = v index
    assert np.abs(rec.tau[:, 2:]).max() > 1.0  # holding the arm against gravity takes torque
    # an explicit arm acceleration is passed through
    ctrl = IOTracking(IOLinearization(base, 0.1), PDLaw.create(4.0, 4.0, 2), StraightLine([0, 0], [1, 0], 1.0))
    q, eta = rec.q[3], rec.w[3]
    acc = np.linspace(-1.0, 1.0, 6)
    tau = ctrl.wheel_torques(0.1, q, eta, acc)
    np.testing.assert_allclose(base.rates(q, eta, tau).deta[2:], acc, atol=1e-9)


def test_iotracking_rejects_wrong_dimensions(ddmr):
    io = IOLinearization(ddmr, 0.1)
    with pytest.raises(ParameterError, match="expected 2"):
        IOTracking(io, PDLaw.create(1.0, 1.0, 3), StraightLine([0, 0], [1, 0], 1.0))
    with pytest.raises(ParameterError, match="dimension 3"):
        IOTracking(io, PDLaw.create(1.0, 1.0, 2), StraightLine([0, 0, 0], [1, 0, 0], 1.0))


def test_literal_eq_3_43_lags_by_h_times_speed(ddmr):
    """Without feed-forward (the thesis's printed law) the steady error is kd/kp |ẏ_ref| = h |ẏ_ref|."""
    io = IOLinearization(ddmr, 0.1)
    ref = StraightLine([0.0, 0.0], [6.0, 8.0], 10.0)  # 1 m/s
    q0 = ddmr.robot.neutral()
    q0[:2] = io.base_origin([0.0, 0.0], math.atan2(8.0, 6.0))
    q0[2] = math.atan2(8.0, 6.0)
    ctrl = IOTracking(io, PDLaw.create(81.0, 12.72, 2), ref, feedforward=False)
    rec = simulate(ddmr, ctrl, q0, np.zeros(2), SimSettings(dt=2e-3, duration=1.5))
    assert np.linalg.norm(rec.y_ref[-1] - rec.y[-1]) == pytest.approx(12.72 / 81.0, rel=1e-3)


def test_chapter3_report_gains_and_runs():
    from mmpc.app.reports.chapter3 import chapter3_report

    data = json.loads(chapter3_report(True, duration=0.3))
    rows = data["gains"]["rows"]
    assert rows["eq_3_43_at_printed_h_rho"]["k1"] == pytest.approx(80.98, abs=0.01)
    assert rows["eq_3_46_at_omega0_9"]["k1"] == pytest.approx(81.0) and rows["eq_3_46_at_omega0_9"][
        "h"
    ] == pytest.approx(0.157, abs=5e-4)
    assert rows["eq_3_46_at_omega0_8.5"]["k1"] == pytest.approx(72.25)
    assert rows["eq_3_46_at_omega0_8.5"]["k2"] == pytest.approx(12.0, abs=0.01)
    assert data["gains"]["printed_gains_are"]["omega0"] == pytest.approx(8.5, abs=1e-3)
    assert set(data["tracking"]) == {"mpc", "pd"}
    assert data["tracking"]["mpc"]["max_abs_tau"] > 0
    text = chapter3_report(False, duration=0.3)
    assert "80.98" in text and "omega0 = 8.5" in text  # computed: eq. 3.43 at the printed (h, rho), the fit


def _run_json(capsys, spec: Path, *overrides: str) -> dict:
    argv = ["run", str(spec), "--json"]
    for o in overrides:
        argv += ["--set", o]
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)
