"""Batch least-squares identification (mmpc.identify, ``mmpc identify``) against known payloads."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from mmpc.app.cli import main
from mmpc.errors import ParameterError
from mmpc.identify import differentiate, identify_bodies
from mmpc.robot import load_robot

ROOT = Path(__file__).resolve().parents[1]

SPEC_2DOF = """
[robot]
urdf = "{urdf}"

[task]
q0 = [0.3, -0.5]
q_goal = [-0.4, 0.8]
duration = 4.0
reference = "fourier"
excitation_time = 4.0
excitation_amplitude = 0.6

[controller]
kind = "fl-mpc"
omega0 = 5.0
zeta = 1.0

[plant]
payload = 0.4

[sim]
dt = 1e-3
integrator = "rk4"
noise_std = 1e-3
delay_steps = 1
"""


def test_savitzky_golay_derivatives_of_a_polynomial_and_a_sine():
    t = np.arange(0.0, 2.0, 1e-3)
    q = np.column_stack([1 + 2 * t - 3 * t**2 + 0.5 * t**3, np.sin(2 * np.pi * 0.5 * t)])
    qf, v, a, half = differentiate(t, q, 0.2)
    inner = slice(half, -half)
    np.testing.assert_allclose(qf[inner, 0], q[inner, 0], atol=1e-10)
    np.testing.assert_allclose(v[inner, 0], (2 - 6 * t + 1.5 * t**2)[inner], atol=1e-8)
    np.testing.assert_allclose(a[inner, 0], (-6 + 3 * t)[inner], atol=1e-5)
    w = 2 * np.pi * 0.5
    np.testing.assert_allclose(a[inner, 1], (-(w**2) * np.sin(w * t))[inner], atol=2e-3 * w**2)
    with pytest.raises(ParameterError, match="uniformly spaced"):
        differentiate(np.r_[t[:10], t[11:20]], q[:19], 0.005)
    with pytest.raises(ParameterError, match="window"):
        differentiate(t, q, 1e-3)


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    d = tmp_path_factory.mktemp("ident")
    spec = d / "exc.toml"
    spec.write_text(SPEC_2DOF.format(urdf=ROOT / "urdf" / "planar_2dof.urdf"))
    rec = d / "exc.npz"
    assert main(["--quiet", "run", str(spec), "--record", str(rec), "--json"]) == 0
    return rec


def test_payload_identified_within_2_percent_with_encoder_noise(recording, capsys):
    from mmpc.sim.recording import load

    rec = load(recording)
    robot = load_robot(ROOT / "urdf" / "planar_2dof.urdf", load_visuals=False)
    exact = identify_bodies(robot, rec.t, rec.q, rec.tau)
    assert exact.added_mass[0] == pytest.approx(0.4, rel=1e-2)  # noise-free: the filter's own error only
    capsys.readouterr()
    assert main(["identify", str(recording), "--json"]) == 0  # the run's noise_std (1e-3 rad)
    out = json.loads(capsys.readouterr().out)
    assert out["noise_std"] == 1e-3
    assert out["added_mass"][0] == pytest.approx(0.4, rel=0.02)
    assert out["bodies"] == ["joint2"]
    # a 20 ms window differentiates the noise: the errors in the variables bias the estimate
    assert main(["identify", str(recording), "--json", "--window", "0.02"]) == 0
    biased = json.loads(capsys.readouterr().out)
    assert abs(biased["added_mass"][0] - 0.4) > 5 * abs(out["added_mass"][0] - 0.4)


def test_identify_errors(recording, capsys):
    assert main(["identify", str(recording), "--bodies", "nope"]) == 2
    assert "--bodies: joint 'nope' does not exist" in capsys.readouterr().err
    assert main(["identify", str(recording), "--noise-std", "-1"]) == 2
    assert "--noise-std" in capsys.readouterr().err
    assert main(["identify", str(recording.with_suffix(".missing.npz"))]) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1


def test_identify_reads_a_robot_with_locked_joints(tmp_path, capsys):
    """A run with ``[robot] lock_joints`` records the reduced q: mmpc identify loads the robot with the same joints
    locked (as mmpc render does), instead of refusing the recording as another robot's."""
    rec = tmp_path / "locked.npz"
    sets = [
        "task.duration=0.6",
        "robot.lock_joints=['joint6']",
        "task.q0=[0.0, -1.0, 0.4, 2.3, 0.4]",
        "task.q_goal=[0.5, 0.0, 1.5, 3.1, 0.8]",
        "controller.kp=21.0",
        "controller.kd=9.0",
    ]
    argv = ["run", str(ROOT / "controllers/thesis_6dof_excitation.toml"), "--record", str(rec)]
    assert main([*argv, *[a for s in sets for a in ("--set", s)]]) == 0
    capsys.readouterr()
    assert main(["identify", str(rec), "--window", "0.1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["bodies"] == ["joint5"]  # joint6 locked: the end effector rides on joint 5's body
    assert out["equations"] > 0 and np.isfinite(out["residual_rms"])


def _realisable(p) -> bool:
    """An independent test of physical consistency: m > 0 and the inertia about the centre of mass (parallel axis
    theorem) has non-negative principal moments obeying the triangle inequalities."""
    m, h = p[0], np.array(p[1:4])
    xx, xy, yy, xz, yz, zz = p[4:]
    inertia = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
    if m <= 0:
        return False
    c = h / m
    central = inertia - m * (c @ c * np.eye(3) - np.outer(c, c))
    lam = np.sort(np.linalg.eigvalsh(central))
    tol = 1e-12 * max(1.0, abs(lam).max())
    return bool(lam[0] >= -tol and lam[0] + lam[1] >= lam[2] - tol)


def test_identification_says_whether_the_estimate_is_a_body(recording, capsys):
    from mmpc.sim.recording import load

    rec = load(recording)
    robot = load_robot(ROOT / "urdf" / "planar_2dof.urdf", load_visuals=False)
    pin_params = robot.model.inertias[1].toDynamicParameters()
    assert _realisable(pin_params)  # the oracle accepts a real body ...
    bad = np.array(pin_params, dtype=float)
    bad[4] = -1.0
    assert not _realisable(bad)  # ... and refuses a negative moment
    for window in (0.2, 0.02):
        result = identify_bodies(robot, rec.t, rec.q, rec.tau, [1, 2], window)
        assert result.consistent == tuple(_realisable(p) for p in result.parameters)
    capsys.readouterr()
    assert main(["identify", str(recording), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert main(["identify", str(recording)]) == 0
    text = capsys.readouterr().out
    assert ("not physically consistent" in text) == (not all(out["consistent"]))
