"""The documentation site builds with no warning (mkdocs --strict), and its API reference has every public name."""

from __future__ import annotations

import importlib
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: The API pages (docs/api/NAME.md) and the package each documents.
API = {"mmpc": "mmpc", "control": "mmpc.control", "sim": "mmpc.sim", "plan": "mmpc.plan", "tune": "mmpc.tune"}
API |= {"viz": "mmpc.viz", "base": "mmpc.base", "scene": "mmpc.scene", "support": "mmpc.support"}


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    out = tmp_path_factory.mktemp("site")
    cmd = [sys.executable, "-m", "mkdocs", "build", "--strict", "--quiet", "--site-dir", str(out)]
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, f"mkdocs build --strict failed (pip install -e '.[docs]'):\n{proc.stderr[-3000:]}"
    return out


def test_the_site_builds_with_every_page(site):
    for page in ("index", "tutorials/quickstart", "cli", "specs", "errors", "reproduction", "performance"):
        assert (site / page / "index.html" if page != "index" else site / "index.html").is_file(), page


@pytest.mark.parametrize("page", sorted(API))
def test_every_public_name_is_in_the_api_reference(site, page):
    module = importlib.import_module(API[page])
    ids = set(re.findall(r'id="([^"]+)"', (site / "api" / page / "index.html").read_text()))
    missing = [name for name in module.__all__ if f"{API[page]}.{name}" not in ids]
    assert not missing, f"docs/api/{page}.md lacks {missing}"


def test_the_cli_reference_is_current():
    from mmpc.app.cli_doc import cli_markdown

    text = (ROOT / "docs" / "cli.md").read_text()
    assert text == cli_markdown(), "docs/cli.md is stale: regenerate with python -m mmpc.app.cli_doc"


TUTORIALS = sorted((ROOT / "docs" / "tutorials").glob("*.md"))
BLOCKS = [
    (page.name, i, block)
    for page in TUTORIALS
    for i, block in enumerate(re.findall(r"```python\n(.*?)```", page.read_text(), flags=re.S))
    if not block.startswith("--8<--")  # the included examples run in tests/test_examples.py
]


def test_the_tutorials_have_snippets():
    assert len(BLOCKS) >= 4


@pytest.mark.parametrize(("page", "index", "block"), BLOCKS, ids=[f"{p}[{i}]" for p, i, _ in BLOCKS])
def test_tutorial_snippet_runs(page, index, block, monkeypatch, capsys):
    from mmpc.base import BASE_KINDS

    monkeypatch.chdir(ROOT)  # the snippets name urdf/ relative to the repository
    kinds = dict(BASE_KINDS)
    try:
        exec(compile(block, f"docs/tutorials/{page}[{index}]", "exec"), {"__name__": "__tutorial__"})
    finally:  # a snippet that registers a kind leaves the registry as it was
        BASE_KINDS.clear()
        BASE_KINDS.update(kinds)
    assert capsys.readouterr().out.strip(), "a snippet prints what it shows"
