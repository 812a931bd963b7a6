"""Output paths: a bad one is one line and exit 2 before any simulation; a failed command leaves nothing new.

Every writer goes through :mod:`mmpc.atomic`; ``mmpc run`` stages its outputs and renames them into place
only when all were written, so an earlier output never survives a later failure, and a file that existed
before is byte-for-byte unchanged.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from mmpc.app.cli import main
from mmpc.atomic import Outputs, check_writable, write_atomically
from mmpc.errors import MmpcError, OutputError, RenderError

ROOT = Path(__file__).resolve().parents[1]
SPEC = str(ROOT / "controllers/thesis_2dof_mpc.toml")
SHORT = ["--set", "task.duration=0.05"]
SENTINEL = b"existed before the command\n"


@pytest.fixture(scope="module")
def recording(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("rec") / "run.npz"
    assert main(["run", SPEC, *SHORT, "--record", str(out)]) == 0
    return out


@pytest.fixture
def no_simulation(monkeypatch: pytest.MonkeyPatch) -> None:
    """A bad output path must be found before the (possibly long) simulation starts."""

    def fail(*args: object, **kwargs: object) -> None:
        raise AssertionError("simulated before checking the output paths")

    monkeypatch.setattr("mmpc.app.experiment.run_spec", fail)


def _tree(root: Path) -> dict[str, bytes | None]:
    return {str(p.relative_to(root)): (p.read_bytes() if p.is_file() else None) for p in sorted(root.rglob("*"))}


def _one_line_error(capsys: pytest.CaptureFixture[str], path: str) -> str:
    captured = capsys.readouterr()
    # a run's warnings (the model's inertias, URDF effort limits) may come first, one line each
    err = "".join(line for line in captured.err.splitlines(keepends=True) if not line.startswith("mmpc: warning: "))
    assert captured.out == ""
    assert err.startswith("mmpc: error: ") and err.endswith("\n") and err.count("\n") == 1, err
    assert "Traceback" not in err and path in err, err
    return err


BAD_RUN = [
    pytest.param("--record", "{dir}", "is a directory", id="record-directory"),
    pytest.param("--record", "/proc/x.npz", "/proc refuses new files", id="record-proc"),
    pytest.param("--record", "{file}/x.npz", "is not a directory", id="record-under-a-file"),
    pytest.param("--plots", "/etc/passwd", "not a directory", id="plots-file"),
    pytest.param("--plots", "{file}", "not a directory", id="plots-file-tmp"),
    pytest.param("--html", "{dir}", "is a directory", id="html-directory"),
    pytest.param("--html", "/proc/x.html", "/proc refuses new files", id="html-proc"),
]


@pytest.mark.parametrize(("option", "value", "cause"), BAD_RUN)
def test_run_bad_output_path(
    option: str, value: str, cause: str, tmp_path: Path, capsys: pytest.CaptureFixture[str], no_simulation: None
) -> None:
    (tmp_path / "somedir").mkdir()
    (tmp_path / "afile").write_bytes(SENTINEL)
    (tmp_path / "existing.npz").write_bytes(SENTINEL)
    before = _tree(tmp_path)
    bad = value.format(dir=tmp_path / "somedir", file=tmp_path / "afile")
    good = {"--record": str(tmp_path / "existing.npz"), "--html": str(tmp_path / "new.html")}
    good.pop(option, None)
    argv = ["run", SPEC, *SHORT, option, bad, *(x for kv in good.items() for x in kv)]
    assert main(argv) == 2
    assert cause in _one_line_error(capsys, bad)
    assert _tree(tmp_path) == before  # nothing created, the existing recording untouched


@pytest.mark.parametrize(
    ("value", "cause"),
    [("{dir}", "is a directory"), ("/proc/x.html", "/proc refuses new files"), ("{file}/x.html", "not a directory")],
    ids=["directory", "proc", "under-a-file"],
)
def test_render_bad_html_path(
    value: str, cause: str, recording: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "somedir").mkdir()
    (tmp_path / "afile").write_bytes(SENTINEL)
    before = _tree(tmp_path)
    bad = value.format(dir=tmp_path / "somedir", file=tmp_path / "afile")
    assert main(["render", str(recording), "--html", bad]) == 2
    assert cause in _one_line_error(capsys, bad)
    assert _tree(tmp_path) == before


@pytest.mark.parametrize("command", [["tune", SPEC, "--method", "sweep"], ["reproduce", "chapter2"]], ids=str)
def test_plots_that_is_a_file(command: list[str], tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    afile = tmp_path / "afile"
    afile.write_bytes(SENTINEL)
    assert main([*command, "--plots", str(afile)]) == 2
    assert "not a directory" in _one_line_error(capsys, str(afile))
    assert _tree(tmp_path) == {"afile": SENTINEL}


def test_same_path_for_two_outputs(tmp_path: Path, capsys: pytest.CaptureFixture[str], no_simulation: None) -> None:
    out = str(tmp_path / "x.npz")
    assert main(["run", SPEC, *SHORT, "--record", out, "--html", out]) == 2
    assert "--record and --html" in _one_line_error(capsys, out)
    assert _tree(tmp_path) == {}


@pytest.mark.parametrize("existing", [False, True], ids=["new-recording", "existing-recording"])
def test_later_failure_leaves_no_recording(
    existing: bool, tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """Good --record, the HTML export fails afterwards: no recording (or the old one), nothing else."""

    def broken(*args: object, **kwargs: object) -> None:
        raise RenderError("meshcat server died")

    monkeypatch.setattr("mmpc.viz.render.render_result", broken)
    if existing:
        (tmp_path / "out").mkdir()
        (tmp_path / "out" / "run.npz").write_bytes(SENTINEL)
    before = _tree(tmp_path)
    rec, html = tmp_path / "out" / "run.npz", tmp_path / "new" / "sub" / "run.html"
    assert main(["run", SPEC, *SHORT, "--record", str(rec), "--plots", str(tmp_path / "plots"), "--html", str(html)])
    assert "meshcat server died" in capsys.readouterr().err
    assert _tree(tmp_path) == before  # no recording, no plots, no created directory, no temporary


def test_failed_rename_removes_new_outputs(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """Every output written, then one rename fails (a directory where a figure goes): the new ones go too."""

    def figures(result: object, out_dir: Path) -> list[Path]:
        (out_dir / "a.png").write_bytes(b"png")
        (out_dir / "b.png").write_bytes(b"png")
        return [out_dir / "a.png", out_dir / "b.png"]

    monkeypatch.setattr("mmpc.viz.figures.write_figures", figures)
    (tmp_path / "plots" / "b.png").mkdir(parents=True)
    (tmp_path / "old.npz").write_bytes(SENTINEL)
    before = _tree(tmp_path)
    new, old = tmp_path / "new.npz", tmp_path / "old.npz"
    for rec in (new, old):
        assert main(["run", SPEC, *SHORT, "--record", str(rec), "--plots", str(tmp_path / "plots")]) == 2
        assert "b.png: cannot write the plots: is a directory" in _one_line_error(capsys, "b.png")
        assert _tree(tmp_path) == before


def test_run_writes_every_output(tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch) -> None:
    def figures(result: object, out_dir: Path) -> list[Path]:
        (out_dir / "fig.png").write_bytes(b"png")
        return [out_dir / "fig.png"]

    monkeypatch.setattr("mmpc.viz.figures.write_figures", figures)
    (tmp_path / "run.npz").write_bytes(SENTINEL)
    rec, plots = tmp_path / "run.npz", tmp_path / "a" / "plots"
    assert main(["run", SPEC, *SHORT, "--record", str(rec), "--plots", str(plots)]) == 0
    out = capsys.readouterr().out
    assert f"wrote       {rec}\n" in out and f"wrote       {plots / 'fig.png'}\n" in out
    assert rec.read_bytes() != SENTINEL and (plots / "fig.png").read_bytes() == b"png"
    assert sorted(p.name for p in tmp_path.rglob("*")) == ["a", "fig.png", "plots", "run.npz"]


# the library: write_atomically, check_writable, Outputs, and the four writers on top of them


def test_write_atomically_failure_keeps_the_old_file(tmp_path: Path) -> None:
    target = tmp_path / "x.bin"
    target.write_bytes(SENTINEL)

    def half(fh: object) -> None:
        fh.write(b"half")  # type: ignore[attr-defined]
        raise ValueError("stop")

    with pytest.raises(ValueError, match="stop"):
        write_atomically(target, half)
    assert _tree(tmp_path) == {"x.bin": SENTINEL}
    with pytest.raises(ValueError):
        write_atomically(tmp_path / "new" / "deeper" / "x.bin", half)
    assert _tree(tmp_path) == {"x.bin": SENTINEL}  # the parents it created are gone too
    assert write_atomically(tmp_path / "d" / "y.bin", lambda fh: fh.write(b"12345")) == 5
    assert (tmp_path / "d" / "y.bin").read_bytes() == b"12345"
    assert (tmp_path / "d" / "y.bin").stat().st_mode & 0o777 == 0o644


def test_write_atomically_os_errors_are_one_line(tmp_path: Path) -> None:
    (tmp_path / "dir").mkdir()
    (tmp_path / "file").write_bytes(SENTINEL)

    def nospace(fh: object) -> None:
        raise OSError(28, os.strerror(28))

    cases = {
        tmp_path / "dir": "is a directory",
        tmp_path / "file" / "x": "is not a directory",
        Path("/proc/x.bin"): "refuses new files",
        tmp_path / "full.bin": "no space left on device",
    }
    for path, cause in cases.items():
        with pytest.raises(MmpcError) as info:
            write_atomically(path, nospace, "the thing")
        assert type(info.value) is OutputError and "\n" not in str(info.value)
        assert str(info.value).startswith(f"{path}: cannot write the thing: ") and cause in str(info.value)
        assert str(info.value).count("cannot write") == 1, str(info.value)  # the path named once, not twice
    assert _tree(tmp_path) == {"dir": None, "file": SENTINEL}


def test_check_writable_creates_nothing(tmp_path: Path) -> None:
    (tmp_path / "file").write_bytes(SENTINEL)
    assert check_writable(tmp_path / "a" / "b" / "x.npz") == tmp_path / "a" / "b" / "x.npz"
    assert check_writable(tmp_path / "plots", "dir") == tmp_path / "plots"
    assert check_writable(tmp_path / "file") == tmp_path / "file"
    for path, kind, cause in [
        (tmp_path, "file", "is a directory"),
        (tmp_path / "file", "dir", "not a directory"),
        (tmp_path / "file" / "sub", "dir", f"{tmp_path / 'file'} is not a directory"),
    ]:
        with pytest.raises(MmpcError, match=f"cannot write the file: {cause}") as info:
            check_writable(path, kind)  # type: ignore[arg-type]
        assert str(info.value) == f"{path}: cannot write the file: {cause}"
    with pytest.raises(OutputError) as info:
        check_writable("/proc/x.npz")
    assert str(info.value).count("cannot write") == 1, str(info.value)
    assert _tree(tmp_path) == {"file": SENTINEL}


def test_outputs_discard_on_error(tmp_path: Path) -> None:
    (tmp_path / "keep.txt").write_bytes(SENTINEL)
    with pytest.raises(KeyboardInterrupt), Outputs() as out:
        out.file(tmp_path / "keep.txt").write_bytes(b"new")
        (out.directory(tmp_path / "new" / "plots") / "f.png").write_bytes(b"png")
        raise KeyboardInterrupt
    assert _tree(tmp_path) == {"keep.txt": SENTINEL}


def test_the_four_writers_raise_one_line(recording: Path, tmp_path: Path) -> None:
    from mmpc.sim import load
    from mmpc.tune.sweep import new_figure, write_figure
    from mmpc.viz import html, style

    calls = {
        "the recording": lambda p: load(recording).save(p),
        "the HTML animation": lambda p: html._write_atomically(p, "<html></html>"),
        "the figure": lambda p: style.save(new_figure(), p),
        "the figure ": lambda p: write_figure(new_figure(), p),
    }
    for what, call in calls.items():
        target = tmp_path / "taken.png"
        target.mkdir()
        with pytest.raises(MmpcError, match=f"taken.png: cannot write {what.strip()}: is a directory"):
            call(target)
        assert _tree(tmp_path) == {"taken.png": None}
        target.rmdir()


@pytest.mark.parametrize(
    ("extra", "expect"),
    [
        (["--html", "{tmp}/a.html", "--fps", "nan"], "--fps = nan must be a positive frame rate"),
        (["--html", "{tmp}/a.html", "--fps", "0"], "--fps = 0.0 must be a positive frame rate"),
        (["--fps", "10"], "--fps applies with --html"),
        (["--camera", "fixed"], "--camera applies with --html"),
    ],
    ids=["fps-nan", "fps-zero", "fps-without-html", "camera-without-html"],
)
def test_run_animation_options_checked_before_the_simulation(
    extra: list[str], expect: str, tmp_path: Path, capsys: pytest.CaptureFixture[str], no_simulation: None
) -> None:
    """A bad --fps is refused before the run (not after minutes of simulation); --fps/--camera without --html
    would be silently ignored."""
    assert main(["run", SPEC, *SHORT, *[a.format(tmp=tmp_path) for a in extra]]) == 2
    assert expect in _one_line_error(capsys, expect.split(" ")[0])
    assert _tree(tmp_path) == {}
