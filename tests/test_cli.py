"""Specs and the ``mmpc`` CLI: every spec in controllers/ runs, JSON keys, errors exit 2 in one line."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mmpc.app.cli import main
from mmpc.app.spec import load_spec, schema_markdown
from mmpc.errors import MmpcError, SpecError

ROOT = Path(__file__).resolve().parents[1]
SPECS = sorted((ROOT / "controllers").glob("*.toml"))
SHORT = {"thesis_mmr_6dof.toml": 4.0, "tiago_mmr.toml": 4.0}
#: a coarser minimum-time transcription keeps the run short (the shipped 60 intervals: bench/near_limit.py)
EXTRA = {
    "thesis_2dof_cmpc_fast.toml": ["--set", "task.intervals=20"],
    "thesis_6dof_cmpc_fast.toml": ["--set", "task.intervals=16"],
    "panda_cmpc_fast.toml": ["--set", "task.intervals=8"],
}


def run_json(capsys, *argv: str) -> dict:
    assert main(["run", *argv, "--json"]) == 0
    out = capsys.readouterr().out
    return json.loads(out)


@pytest.mark.parametrize("spec", SPECS, ids=lambda p: p.stem)
def test_every_spec_runs(spec, capsys):
    duration = SHORT.get(spec.name, 0.3)
    data = run_json(capsys, str(spec), "--set", f"task.duration={duration}", *EXTRA.get(spec.name, []))
    assert data["metrics"]["max_abs_tau"] > 0
    assert np.all(np.isfinite(data["metrics"]["tau_max"]))


def test_json_has_the_public_keys(capsys):
    data = run_json(capsys, str(ROOT / "controllers/thesis_2dof_mpc.toml"), "--set", "task.duration=2.0")
    for key in ("kp", "kd", "h", "rho"):
        assert len(data["controller"][key]) == 2
    for key in ("settling_time", "overshoot", "tau_min", "tau_max", "final_error"):
        assert len(data["metrics"][key]) == 2
    assert isinstance(data["metrics"]["max_abs_tau"], float)
    assert data["controller"]["kp"] == pytest.approx([16.0, 16.0])


def test_set_overrides_a_key(capsys):
    spec = str(ROOT / "controllers/thesis_2dof_mpc.toml")
    a = run_json(capsys, spec, "--set", "task.duration=0.5", "--set", "controller.omega0=2")
    assert a["controller"]["kp"] == pytest.approx([4.0, 4.0])
    b = run_json(capsys, spec, "--set", "task.duration=0.5", "--set", 'sim.integrator="semi_implicit_euler"')
    assert b["metrics"]["tau_max"] != a["metrics"]["tau_max"]


def test_record_writes_a_loadable_recording(tmp_path, capsys):
    from mmpc.sim import load

    out = tmp_path / "run.npz"
    assert (
        main(["run", str(ROOT / "controllers/thesis_2dof_lq.toml"), "--set", "task.duration=0.2", "--record", str(out)])
        == 0
    )
    rec = load(out)
    assert rec.q.shape[1] == 2
    assert rec.metadata["robot"]["name"] == "planar_2dof"


BAD_SPECS = {
    "unknown-key": (
        "[robot]\nurdf='../urdf/planar_2dof.urdf'\ncolour='red'\n[task]\nduration=1\n[controller]\n"
        "kind='fl-pd'\nkp=1\nkd=1\n",
        "[robot] unknown key 'colour'",
    ),
    "wrong-type": (
        "[robot]\nurdf='../urdf/planar_2dof.urdf'\n[task]\nduration='long'\n[controller]\nkind='fl-pd'\nkp=1\nkd=1\n",
        "[task] duration: expected integer or number, got str",
    ),
    "missing-section": (
        "[robot]\nurdf='../urdf/planar_2dof.urdf'\n[task]\nduration=1\n",
        "missing section [controller]",
    ),
    "wrong-length": (
        "[robot]\nurdf='../urdf/planar_2dof.urdf'\n[task]\nduration=1\nq0=[0,0,0]\nq_goal=[1,1]\n"
        "[controller]\nkind='fl-pd'\nkp=1\nkd=1\n",
        "[task] q0: has 3 values, expected 2",
    ),
    "negative-dt": (
        "[robot]\nurdf='../urdf/planar_2dof.urdf'\n[task]\nduration=1\nq0=[0,0]\nq_goal=[1,1]\n"
        "[controller]\nkind='fl-pd'\nkp=1\nkd=1\n[sim]\ndt=-0.001\n",
        "[sim] dt: must be > 0",
    ),
    "period-not-multiple": (
        "[robot]\nurdf='../urdf/planar_2dof.urdf'\n[task]\nduration=1\nq0=[0,0]\nq_goal=[1,1]\n"
        "[controller]\nkind='fl-pd'\nkp=1\nkd=1\n[sim]\ndt=0.001\ncontrol_period=0.0015\n",
        "not a multiple of sim.dt",
    ),
    "h-zero": (
        "[robot]\nurdf='../urdf/planar_2dof.urdf'\n[task]\nduration=1\nq0=[0,0]\nq_goal=[1,1]\n"
        "[controller]\nkind='fl-mpc'\nh=0\nrho=0.1\n",
        "h",
    ),
    "rho-negative": (
        "[robot]\nurdf='../urdf/planar_2dof.urdf'\n[task]\nduration=1\nq0=[0,0]\nq_goal=[1,1]\n"
        "[controller]\nkind='fl-mpc'\nh=0.2\nrho=-0.1\n",
        "rho",
    ),
    "unattainable-zeta": (
        "[robot]\nurdf='../urdf/planar_2dof.urdf'\n[task]\nduration=1\nq0=[0,0]\nq_goal=[1,1]\n"
        "[controller]\nkind='fl-mpc'\ncost='velocity'\nomega0=4\nzeta=0.5\n",
        "zeta",
    ),
    "nan-state": (
        "[robot]\nurdf='../urdf/planar_2dof.urdf'\n[task]\nduration=1\nq0=[nan,0]\nq_goal=[1,1]\n"
        "[controller]\nkind='fl-pd'\nkp=1\nkd=1\n",
        "NaN and inf are not allowed",
    ),
    "outside-limits": (
        "[robot]\nurdf='../urdf/planar_2dof.urdf'\n[task]\nduration=1\nq0=[0,0]\nq_goal=[10,1]\n"
        "[controller]\nkind='fl-pd'\nkp=1\nkd=1\n",
        "outside its limits",
    ),
    "tau-limit-zero": (
        "[robot]\nurdf='../urdf/planar_2dof.urdf'\n[task]\nduration=1\nq0=[0,0]\nq_goal=[1,1]\n"
        "[controller]\nkind='fl-pd'\nkp=1\nkd=1\n[sim]\ntau_limit=0\n",
        "[sim] tau_limit: must be > 0",
    ),
    "unknown-robot": (
        "[robot]\nname='r2d2'\n[task]\nduration=1\n[controller]\nkind='fl-pd'\nkp=1\nkd=1\n",
        "unknown robot 'r2d2'",
    ),
    "bad-custom": (
        "[robot]\nurdf='../urdf/planar_2dof.urdf'\n[task]\nduration=1\nq0=[0,0]\nq_goal=[1,1]\n"
        "[controller]\nkind='nowhere.module:Thing'\n",
        "cannot import 'nowhere.module'",
    ),
    "not-toml": ("[robot\n", "not valid TOML"),
}


@pytest.mark.parametrize("name", sorted(BAD_SPECS))
def test_bad_spec_is_one_line_exit_2(name, tmp_path, capsys):
    text, expected = BAD_SPECS[name]
    spec = tmp_path / "controllers" / f"{name}.toml"
    spec.parent.mkdir()
    (tmp_path / "urdf").symlink_to(ROOT / "urdf")
    spec.write_text(text)
    out = tmp_path / "out.npz"
    code = main(["run", str(spec), "--record", str(out)])
    err = capsys.readouterr().err
    assert code == 2
    assert expected in err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert not out.exists()


def test_unknown_set_key_is_an_error_like_in_the_file(capsys):
    code = main(["run", str(ROOT / "controllers/thesis_2dof_mpc.toml"), "--set", "controller.omega=4"])
    assert code == 2
    assert "[controller] unknown key 'omega'" in capsys.readouterr().err


def test_cli_in_a_subprocess_has_no_traceback(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "mmpc.app.cli", "run", str(tmp_path / "missing.toml")], capture_output=True, text=True
    )
    assert proc.returncode == 2
    assert proc.stderr.strip().endswith("no such spec file")
    assert "Traceback" not in proc.stderr


def test_custom_controller_from_a_spec(tmp_path, capsys, monkeypatch):
    (tmp_path / "my_ctrl.py").write_text(
        "import numpy as np\n"
        "class Damped:\n"
        "    def __init__(self, robot, reference, gain):\n"
        "        self.robot, self.reference, self.gain = robot, reference, gain\n"
        "    def reset(self, t0, q, w):\n"
        "        pass\n"
        "    def __call__(self, t, q, v):\n"
        "        e = self.reference.sample(t).pos - q\n"
        "        return self.robot.inverse_dynamics(q, v, self.gain * e - 2 * np.sqrt(self.gain) * v)\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    spec = tmp_path / "custom.toml"
    spec.write_text(
        f"[robot]\nurdf='{ROOT / 'urdf/planar_2dof.urdf'}'\n[task]\nduration=3\nq0=[0,0]\nq_goal=[0.5,-0.5]\n"
        "[controller]\nkind='my_ctrl:Damped'\n[controller.params]\ngain=25.0\n"
    )
    data = run_json(capsys, str(spec))
    assert np.abs(data["metrics"]["final_error"]).max() < 1e-3


def test_spec_parsing_raises_only_mmpc_errors(tmp_path):
    from hypothesis import given, settings
    from hypothesis import strategies as st

    values = st.one_of(
        st.integers(),
        st.floats(),
        st.text(max_size=5),
        st.booleans(),
        st.lists(st.floats(), max_size=4),
        st.dictionaries(st.text(max_size=3), st.integers(), max_size=2),
    )
    keys = st.sampled_from(["urdf", "name", "duration", "q0", "kind", "omega0", "dt", "band", "zzz"])
    sections = st.sampled_from(["robot", "task", "controller", "sim", "metrics", "plant", "bogus"])

    @settings(max_examples=150, deadline=None)
    @given(st.dictionaries(sections, st.dictionaries(keys, values, max_size=4), max_size=5))
    def check(data):
        from mmpc.app.spec import validate

        try:
            validate(tmp_path / "x.toml", data)
        except MmpcError:
            pass

    check()


def test_docs_specs_is_generated_from_the_schema():
    text = (ROOT / "docs" / "specs.md").read_text()
    assert schema_markdown() in text, "docs/specs.md is stale: regenerate with python -m mmpc.app.spec"


def test_load_spec_missing_file():
    with pytest.raises(SpecError, match="no such spec file"):
        load_spec("/nonexistent.toml")


def test_gravity_key_sets_the_model_gravity(capsys):
    """τ1(0) = −(2 kp π + 2 g) on the thesis move (θ1 + θ2 = 0 at t = 0): g = 10 as in the thesis's tables."""
    data = run_json(
        capsys,
        str(ROOT / "controllers/thesis_2dof_mpc.toml"),
        "--set",
        "task.duration=0.2",
        "--set",
        "robot.gravity=10",
    )
    assert data["metrics"]["tau_min"][0] == pytest.approx(-(2 * 16.0 * np.pi + 20.0), abs=1e-9)


def test_a_closed_pipe_exits_quietly(tmp_path):
    """`mmpc specs | true`: the reader is gone before mmpc writes (importing takes ~1 s); mmpc exits 141, the
    shell's code for a closed pipe, with nothing on stderr."""
    import subprocess
    import sys

    script = f"{sys.executable} -m mmpc.app.cli specs | true; echo ${{PIPESTATUS[0]}}"
    proc = subprocess.run(["bash", "-c", script], capture_output=True, text=True, cwd=tmp_path)
    assert proc.stderr == ""
    assert proc.stdout.strip() == "141"


def test_the_doc_generators_write_where_they_are_told(tmp_path):
    """`python -m mmpc.app.spec OUT` / `python -m mmpc.app.cli_doc OUT`: no path derived from the package's location
    (an installed wheel has no docs/); the default is docs/ of the working folder."""
    from mmpc.app.cli_doc import main as write_cli_doc
    from mmpc.app.spec import write_specs_doc

    write_specs_doc([str(tmp_path / "specs.md")])
    write_cli_doc([str(tmp_path / "cli.md")])
    assert (tmp_path / "specs.md").read_text() == (ROOT / "docs" / "specs.md").read_text()
    assert (tmp_path / "cli.md").read_text() == (ROOT / "docs" / "cli.md").read_text()
