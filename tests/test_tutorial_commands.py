"""Every `mmpc ...` line of the tutorials' shell blocks (docs/tutorials/*.md) runs, from an empty folder.

The Python blocks run in tests/test_docs_site.py; the shell lines did not run anywhere, so a renamed option or
spec would have left a tutorial wrong. Lines run in page order in one empty working folder per page (the render
line reads the run line's recording); some get flags that shorten them and nothing else.
"""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import pytest

from mmpc.app.cli import main

ROOT = Path(__file__).resolve().parents[1]
PAGES = sorted((ROOT / "docs" / "tutorials").glob("*.md"))


def _commands(page: Path) -> list[str]:
    blocks = re.findall(r"```bash\n(.*?)```", page.read_text(), flags=re.S)
    lines = (re.sub(r"\s+#.*$", "", line.strip()) for block in blocks for line in block.splitlines())
    return [line for line in lines if line.startswith("mmpc ")]


COMMANDS = {page.name: _commands(page) for page in PAGES if _commands(page)}
SHORTER = {  # what a line gets appended (or replaced), keyed by a word only it contains
    "thesis_mmr_6dof": (["--set", "task.duration=0.5"], {}),
    "run thesis_2dof_mpc": (["--set", "task.duration=1.0"], {}),
    "robustness": ([], {"50": "1"}),  # not with --sample I: the replay runs one sample of the N-sample study
    "--method sweep": ([], {"1:10:0.05": "4:6:1", "3:9:1": "5:6:1", "2": "1"}),
    "--method pso": (["--particles", "3", "--iterations", "1"], {"2": "1"}),
}


def _argv(command: str) -> list[str]:
    argv = shlex.split(command)[1:]
    for word, (extra, swap) in SHORTER.items():
        if word == "robustness" and "--sample " in command:
            continue
        if word in command:
            argv = [swap.get(a, a) for a in argv] + extra
    return argv


def test_the_tutorials_have_commands() -> None:
    assert sum(map(len, COMMANDS.values())) >= 8, COMMANDS


@pytest.mark.parametrize("page", sorted(COMMANDS))
def test_tutorial_commands_run(
    page: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.chdir(tmp_path)  # an empty folder: the specs by their shipped names, out/ created by mmpc
    for command in COMMANDS[page]:
        assert main(_argv(command)) == 0, command
        out = capsys.readouterr()
        assert out.out.strip(), command
    for command in COMMANDS[page]:  # every file a line names under out/ was written
        for arg in shlex.split(command):
            if arg.startswith("out/"):
                assert (tmp_path / arg).exists(), (command, arg)
