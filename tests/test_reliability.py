"""Reliability through the real CLI (issue 22): timing checked as a whole, completion per task kind, the
controller boundary, metrics defined or absent, one-line library messages, Ctrl-C, checkpoints, Dask."""

from __future__ import annotations

import json
import socket
from pathlib import Path

import numpy as np
import pytest

from mmpc import metrics
from mmpc.app.cli import main
from mmpc.errors import ControllerError, MmpcError, RobotLoadError

ROOT = Path(__file__).resolve().parents[1]
T2 = str(ROOT / "controllers/thesis_2dof_mpc.toml")
DDMR = str(ROOT / "controllers/thesis_ddmr_mpc.toml")
MMR = str(ROOT / "controllers/thesis_mmr_6dof.toml")
COPSO = str(ROOT / "controllers/thesis_6dof_copso.toml")


def cli(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    capsys.readouterr()
    code = main(list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


def one_error_line(err: str) -> str:
    assert err.count("\n") == 1 and err.startswith("mmpc: error: ") and "Traceback" not in err, err
    return err[len("mmpc: error: ") : -1]


# --- 1. timing ------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("sets", "expect"),
    [
        (
            ["sim.dt=2.0", "task.duration=1.0"],
            "sim.dt = 2 s is longer than the duration (1 s): the run would take no step",
        ),
        (
            ["sim.dt=0.2", "task.duration=1.0"],
            "sim.dt = 0.2 s gives 5 step(s) in the duration (1 s); a run needs at least 10",
        ),
        (["sim.dt=5.0"], "sim.dt = 5 s gives 1 step(s) in the duration (5 s)"),
        (["sim.control_period=2.0", "task.duration=1.0"], "sim.control_period = 2 s is longer than the duration (1 s)"),
        (
            ["sim.control_period=0.5", "sim.delay_steps=2", "task.duration=1.0"],
            "sim.delay_steps = 2 control period(s) of 0.5 s (1 s) is not shorter than the duration (1 s)",
        ),
    ],
)
def test_degenerate_timing_is_one_spec_error(capsys, sets, expect):
    argv = ["run", T2]
    for s in sets:
        argv += ["--set", s]
    code, out, err = cli(capsys, *argv)
    assert code == 2 and out == ""
    message = one_error_line(err)
    assert message.startswith(T2) and expect in message


def test_timing_at_the_limits_runs(capsys):
    # exactly MIN_STEPS steps, one control period as long as the run, a delay one period short of it
    for sets in (
        ["sim.dt=0.1", "task.duration=1.0"],
        ["sim.control_period=0.5", "sim.delay_steps=1", "task.duration=1.0"],
    ):
        argv = ["run", T2, "--json"]
        for s in sets:
            argv += ["--set", s]
        code, out, _ = cli(capsys, *argv)
        assert code == 0 and json.loads(out)["metrics"]["done"] is False


# --- 2. completion --------------------------------------------------------------------------------------


def test_joint_task_done_and_not_done(capsys):
    code, out, err = cli(capsys, "run", T2, "--json", "--set", "task.duration=2.0")
    m = json.loads(out)["metrics"]
    assert code == 0 and "task not done" not in err and m["done"] is True and m["done_reason"] is None
    code, out, err = cli(capsys, "run", T2, "--json", "--set", "task.duration=0.2")
    m = json.loads(out)["metrics"]
    assert (
        code == 0 and m["done"] is False and "joint(s) [0, 1] not within the band (5 % of the step)" in m["done_reason"]
    )
    assert f"mmpc: warning: task not done: {m['done_reason']}\n" in err
    code, out, err = cli(capsys, "run", T2, "--strict", "--set", "task.duration=0.2")
    assert code == 1 and "mmpc: warning: task not done: joint(s) [0, 1]" in err and "robot" in out


def test_base_task_not_done_before_its_reference_ends(capsys):
    code, out, err = cli(capsys, "run", DDMR, "--json", "--set", "task.duration=1.0")
    m = json.loads(out)["metrics"]
    assert code == 0 and m["done"] is False
    assert m["done_reason"] == "the reference ends at t = 60 s, after the run (t = 1 s)"
    assert "task not done: the reference ends" in err


def test_mobile_manipulator_not_done_when_the_end_effector_is_far(capsys):
    code, out, _ = cli(capsys, "run", MMR, "--json", "--strict", "--set", "task.duration=0.2")
    m = json.loads(out)["metrics"]
    assert code == 1 and m["done"] is False and m["task_time"] is None
    assert m["done_reason"].startswith("the end effector is ") and "(tolerance 0.01 m)" in m["done_reason"]
    assert m["ee_final_error"] > 1.0


# --- 3. the controller boundary -------------------------------------------------------------------------

FAULTY = """
import numpy as np

class Faulty:
    def __init__(self, robot, reference, mode):
        self.robot, self.mode, self.calls = robot, mode, 0

    def reset(self, t0, q, w):
        if self.mode == "reset":
            raise RuntimeError("no model")

    def __call__(self, t, q, v):
        self.calls += 1
        m = self.mode
        if m == "shape":
            return np.zeros(3)
        if m == "none":
            return None
        if m == "complex":
            return np.zeros(2, complex)
        if m == "text":
            return "torque"
        if m == "nan" and t >= 0.5:
            return np.array([0.0, np.nan])
        if m == "late_shape" and self.calls > 3:
            return np.zeros(1)
        if m == "raise" and self.calls == 11:
            raise ValueError("bad gain\\n  (second line)")
        return 20.0 * (np.array([0.5, -0.5]) - q) - 10.0 * v
"""


@pytest.fixture
def faulty_spec(tmp_path, monkeypatch):
    (tmp_path / "faulty_ctrl.py").write_text(FAULTY)
    monkeypatch.syspath_prepend(str(tmp_path))

    def spec(mode: str, extra: str = "") -> str:
        path = tmp_path / f"faulty_{mode}.toml"
        path.write_text(
            f"[robot]\nurdf='{ROOT / 'urdf/planar_2dof.urdf'}'\n[task]\nduration=1\nq0=[0,0]\nq_goal=[0.5,-0.5]\n"
            f"[controller]\nkind='faulty_ctrl:Faulty'\n[controller.params]\nmode='{mode}'\n{extra}"
        )
        return str(path)

    return spec


@pytest.mark.parametrize(
    ("mode", "expect"),
    [
        ("shape", "ControllerError: Faulty returned shape (3,) at t = 0 s, expected (2,)"),
        ("none", "ControllerError: Faulty returned None at t = 0 s, expected a torque of shape (2,)"),
        ("complex", "ControllerError: Faulty returned complex128 values at t = 0 s, expected real numbers"),
        ("text", "ControllerError: Faulty returned <U6 values at t = 0 s, expected real numbers"),
        ("nan", "ControllerError: Faulty returned NaN at t = 0.5 s (tau[1])"),
        ("late_shape", "ControllerError: Faulty returned shape (1,) at t = 0.003 s, expected (2,)"),
        ("raise", "ControllerError: Faulty raised ValueError at t = 0.01 s: bad gain (second line)"),
        ("reset", "ControllerError: Faulty.reset raised RuntimeError at t = 0 s: no model"),
    ],
)
def test_controller_faults_are_one_line(capsys, faulty_spec, mode, expect):
    code, out, err = cli(capsys, "run", faulty_spec(mode))
    assert code == 2 and out == ""
    assert one_error_line(err).startswith(expect)


@pytest.mark.parametrize("extra", ["", "[sim]\ntau_limit=5.0\ndelay_steps=1\n"])
def test_controller_guard_on_both_command_paths(faulty_spec, extra):
    from mmpc.app.experiment import run_spec
    from mmpc.app.spec import load_spec

    with pytest.raises(ControllerError, match=r"^Faulty returned NaN at t = 0\.5 s \(tau\[1\]\)$"):
        run_spec(load_spec(faulty_spec("nan", extra)))


def test_debug_prints_the_traceback(capsys, faulty_spec):
    code, _, err = cli(capsys, "run", faulty_spec("raise"), "--debug")
    assert code == 2 and "Traceback" in err and "ValueError: bad gain" in err
    assert err.endswith(
        "mmpc: error: ControllerError: Faulty raised ValueError at t = 0.01 s: bad gain (second line)\n"
    )


def test_a_working_custom_controller_is_not_flagged(capsys, faulty_spec):
    code, out, _ = cli(capsys, "run", faulty_spec("ok"), "--json")
    assert code == 0 and json.loads(out)["metrics"]["max_abs_tau"] > 0


# --- 4. metrics defined or absent -----------------------------------------------------------------------


def test_overshoot_of_a_negligible_step_is_null_with_a_note():
    t = np.linspace(0.0, 1.0, 11)
    y = np.c_[np.linspace(0.0, 1.1, 11), 1e-7 * np.linspace(0.0, 1.0, 11) + 1e-3 * np.sin(7 * t)]
    goal = np.array([1.0, 1e-7])
    m = metrics.step_metrics(t, y, goal, np.zeros((11, 2)))
    assert m["overshoot"][0] == pytest.approx(10.0) and m["overshoot"][1] is None
    assert m["settling_time"][1] is None and "settling_time[1] (step 1e-07)" in str(m["settling_note"])
    assert "overshoot[1] (step 1e-07): null" in str(m["overshoot_note"])
    assert m["overshoot_abs"][1] > 0  # the absolute overshoot stays defined
    # a step of exactly 0 keeps its convention; a normal run has no notes
    m0 = metrics.step_metrics(t, y[:, :1], np.array([1.0]), np.zeros((11, 1)))
    assert m0["overshoot_note"] is None and m0["settling_note"] is None
    assert metrics.overshoot(np.array([[0.0], [0.1], [0.0]]), np.zeros(1))[0] == [0.0]


def test_overshoot_note_through_the_cli(capsys):
    # joint 2 moves 1e-7 rad next to joint 1's pi: its relative overshoot is not a number worth printing
    code, out, _ = cli(
        capsys,
        "run",
        T2,
        "--json",
        "--set",
        "task.duration=0.5",
        "--set",
        "task.q_goal=[-1.5707963267948966,-1.5707962267948966]",
    )
    m = json.loads(out)["metrics"]
    assert code == 0 and m["overshoot"][1] is None and m["overshoot_note"].startswith("overshoot[1] (step 1e-07)")


# --- 5. library messages in one line --------------------------------------------------------------------


def test_every_mmpc_error_is_one_line():
    assert (
        str(RobotLoadError("x.urdf: Pinocchio says\n  line two\n\tline three"))
        == "x.urdf: Pinocchio says line two line three"
    )


def test_cli_folds_a_multiline_library_message(capsys, monkeypatch):
    import mmpc.app.experiment as experiment

    class Raw(MmpcError):
        def __str__(self) -> str:  # a message built after construction, as some libraries do
            return "urdf/x.urdf: first\nsecond"

    def fail(spec, progress=False):
        raise Raw()

    monkeypatch.setattr(experiment, "run_spec", fail)
    code, _, err = cli(capsys, "run", T2)
    assert code == 2 and one_error_line(err) == "urdf/x.urdf: first second"


# --- keys with no effect --------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("spec", "sets", "expect"),
    [
        (
            "tiago_mmr",
            ["task.elbow='up'"],
            "[task] elbow: applies to ik = 'analytic', not to ik = 'dls' (it would have no effect)",
        ),
        ("tiago_mmr", ["task.q_wrist=[0.0,0.0,0.0]"], "[task] q_wrist: applies to ik = 'analytic', not to ik = 'dls'"),
        (
            "thesis_mmr_6dof",
            ["task.arm_joints=['joint1']"],
            "[task] arm_joints: applies to ik = 'dls', not to ik = 'analytic'",
        ),
        (
            "tiago_mmr",
            ["task.arm_joints=['arm_1_joint','arm_2_joint','arm_1_joint']"],
            "[task] arm_joints: ['arm_1_joint'] given more than once",
        ),
        (
            "thesis_2dof_mpc",
            ["controller.params={gain=1.0}"],
            "[controller] params: read by 'fl-cmpc' and 'custom' only",
        ),
    ],
)
def test_keys_with_no_effect_are_errors(capsys, spec, sets, expect):
    argv = ["run", spec]
    for s in sets:
        argv += ["--set", s]
    code, _, err = cli(capsys, *argv)
    assert code == 2 and expect in one_error_line(err)


# --- 6. Ctrl-C, no partial outputs, checkpoints ---------------------------------------------------------

TUNE = ["tune", COPSO, "--method", "pso", "--particles", "6", "--iterations", "5", "--jobs", "1", "--json"]
TUNE += ["--set", "task.duration=0.3", "--tau-max", "60"]


def _without_wall(text: str) -> dict[str, object]:
    out = json.loads(text)
    out.pop("wall_time")
    return out


def _interrupt_after(monkeypatch, module, name, calls):
    real = getattr(module, name)
    count = {"n": 0}

    def wrapped(*a, **k):
        count["n"] += 1
        if count["n"] > calls:
            raise KeyboardInterrupt
        return real(*a, **k)

    monkeypatch.setattr(module, name, wrapped)


def test_copso_checkpoint_resumes_bit_for_bit(capsys, tmp_path, monkeypatch):
    import mmpc.tune.pso as pso

    code, full, _ = cli(capsys, *TUNE)
    assert code == 0
    ck, plots = tmp_path / "swarm.npz", tmp_path / "plots"
    with monkeypatch.context() as m:
        _interrupt_after(m, pso, "arm_evaluation", 3)  # iterations 0, 1, 2 done, interrupted in 3
        code, out, err = cli(capsys, *TUNE, "--checkpoint", str(ck), "--plots", str(plots))
    assert code == 130 and out == "" and err == "mmpc: interrupted\n"
    assert ck.is_file() and not plots.exists()  # the figures are staged: none after an interruption
    assert json.loads(str(np.load(ck)["meta"]))["iteration"] == 2
    assert sorted(p.name for p in tmp_path.iterdir()) == ["swarm.npz"]  # no temporary left
    code, resumed, _ = cli(capsys, *TUNE, "--checkpoint", str(ck))
    assert code == 0 and _without_wall(resumed) == _without_wall(full)
    # a finished checkpoint returns the same result again; another seed's is refused
    assert _without_wall(cli(capsys, *TUNE, "--checkpoint", str(ck))[1]) == _without_wall(full)
    code, _, err = cli(capsys, *TUNE, "--checkpoint", str(ck), "--seed", "1")
    assert code == 2 and "a checkpoint of another run (its seed differ)" in one_error_line(err)


def test_checkpoint_file_that_is_not_one(capsys, tmp_path):
    bad = tmp_path / "bad.npz"
    bad.write_text("not a checkpoint\n")
    code, _, err = cli(capsys, *TUNE, "--checkpoint", str(bad))
    assert code == 2 and one_error_line(err).startswith(f"{bad}: not a COPSO checkpoint")
    code, _, err = cli(capsys, "tune", COPSO, "--method", "sweep", "--checkpoint", str(bad))
    assert code == 2 and "only --method pso" in one_error_line(err)


ROBUST = ["robustness", T2, "--samples", "4", "--seed", "3", "--jobs", "1", "--json", "--set", "task.duration=0.3"]


def test_robustness_checkpoint_resumes(capsys, tmp_path, monkeypatch):
    import mmpc.app.robustness as robustness

    code, full, _ = cli(capsys, *ROBUST)
    assert code == 0
    ck = tmp_path / "study.pkl"
    with monkeypatch.context() as m:
        _interrupt_after(m, robustness, "robustness_sample", 2)
        code, out, err = cli(capsys, *ROBUST, "--checkpoint", str(ck))
    assert code == 130 and out == "" and err == "mmpc: interrupted\n"
    import pickle

    assert sorted(pickle.loads(ck.read_bytes())["results"]) == [0, 1]
    calls = {"n": 0}
    real = robustness.robustness_sample

    def counted(*a, **k):
        calls["n"] += 1
        return real(*a, **k)

    monkeypatch.setattr(robustness, "robustness_sample", counted)
    code, resumed, _ = cli(capsys, *ROBUST, "--checkpoint", str(ck))
    assert code == 0 and calls["n"] == 2 and json.loads(resumed) == json.loads(full)
    code, _, err = cli(capsys, *ROBUST, "--checkpoint", str(ck), "--seed", "4")
    assert code == 2 and "a checkpoint of another study" in one_error_line(err)


# --- 7. Dask --------------------------------------------------------------------------------------------


def test_unreachable_dask_scheduler_is_one_line(capsys):
    pytest.importorskip("distributed")
    with socket.socket() as s:  # a port that was free a moment ago: nothing listens on it
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    code, out, err = cli(capsys, *TUNE, "--scheduler", f"tcp://127.0.0.1:{port}")
    assert code == 2 and out == ""
    assert one_error_line(err).startswith(f"cannot reach the Dask scheduler at tcp://127.0.0.1:{port} within 10 s")
