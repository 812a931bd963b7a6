"""Every `mmpc ...` command line of the README runs, in order (the render line reads the run line's recording).

Outputs go to a temporary directory instead of out/. Some lines get flags that shorten them and nothing else
(the full runs take 80 s; the spec files are exercised in full by test_cli.py and `make demo`).
"""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import pytest

from mmpc.app.cli import main
from mmpc.app.resources import shipped_specs

ROOT = Path(__file__).resolve().parents[1]
COMMANDS = [
    re.sub(r"\s+#.*$", "", line.strip())
    for line in (ROOT / "README.md").read_text().splitlines()
    if line.startswith("    mmpc ")
]
SHORTER = {  # what a line gets appended, keyed by a word only it contains
    "thesis_mmr_6dof": ["--set", "task.duration=4.0"],
    "pso": ["--particles", "8", "--iterations", "2"],
    "robustness": ["--samples", "3"],
    "ur5_omni_obstacles": ["--set", "sim.dt=0.002"],
    "cmpc_fast": ["--set", "task.intervals=20"],
    "compare-plants": ["--set", "task.duration=0.3"],
}


def test_readme_lists_the_commands():
    assert len(COMMANDS) >= 8 and all(
        c.split()[1] in ("run", "specs", "render", "reproduce", "tune", "robustness", "identify", "compare-plants")
        for c in COMMANDS
    )


def test_readme_commands_run(tmp_path, monkeypatch, capsys):
    (tmp_path / "cwd").mkdir()
    monkeypatch.chdir(tmp_path / "cwd")  # "from any folder", as the README says: an empty one
    for command in COMMANDS:
        argv = [arg.replace("out/", f"{tmp_path}/") for arg in shlex.split(command)[1:]]
        for word, extra in SHORTER.items():
            if word in command:
                argv += extra
        assert main(argv) == 0, command
        out = capsys.readouterr()
        assert out.out.strip() or out.err.strip(), command
    for name in ("run.npz", "run.html", "mmr.html"):
        assert (tmp_path / name).stat().st_size > 0, name


@pytest.mark.parametrize(
    "spec", sorted({c.split()[2] for c in COMMANDS if c.split()[1] in ("run", "tune", "robustness")})
)
def test_readme_specs_exist(spec):
    """A path names a file of the repository; a bare name a shipped spec (mmpc specs)."""
    if spec.endswith(".toml"):
        assert (ROOT / spec).is_file()
    else:
        assert spec in shipped_specs()
