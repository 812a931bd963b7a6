"""`mmpc run --html` and `mmpc render`: a recording round-trips to an animation; mismatches are refused."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from mmpc.app.cli import main
from mmpc.errors import RecordingError
from mmpc.sim import load
from mmpc.viz.render import render_recording

ROOT = Path(__file__).resolve().parents[1]
SPEC = str(ROOT / "controllers/thesis_2dof_mpc.toml")


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    out = tmp_path_factory.mktemp("rec") / "run.npz"
    assert main(["run", SPEC, "--set", "task.duration=0.5", "--record", str(out)]) == 0
    return out


def test_render_a_recording(recording, tmp_path):
    html = tmp_path / "anim.html"
    export = render_recording(recording, html, fps=20)
    assert html.is_file() and export.size_bytes == html.stat().st_size
    assert export.n_frames == 11


def test_run_html(tmp_path, capsys):
    html = tmp_path / "run.html"
    assert main(["run", SPEC, "--set", "task.duration=0.3", "--html", str(html)]) == 0
    assert html.is_file()
    assert "run.html" in capsys.readouterr().out


def test_recording_of_another_robot_is_refused(recording, tmp_path, capsys):
    rec = load(recording)
    meta = dict(rec.metadata)
    meta["robot"] = {**meta["robot"], "source": str(ROOT / "urdf/arm_3dof.urdf")}
    bad = tmp_path / "bad.npz"
    dataclasses.replace(rec, metadata=meta).save(bad)
    with pytest.raises(RecordingError, match="robot arm_3dof has nq = 3"):
        render_recording(bad, tmp_path / "x.html")
    assert main(["render", str(bad), "--html", str(tmp_path / "x.html")]) == 2
    assert "nq = 3" in capsys.readouterr().err
    assert not (tmp_path / "x.html").exists()


def test_truncated_recording_render_exit_2(recording, tmp_path, capsys):
    bad = tmp_path / "cut.npz"
    bad.write_bytes(recording.read_bytes()[:200])
    assert main(["render", str(bad), "--html", str(tmp_path / "y.html")]) == 2
    assert "truncated or corrupt" in capsys.readouterr().err
    assert not (tmp_path / "y.html").exists()
