"""The bad-input catalogue: every user mistake is one line, exit code 2, a typed error, no output file.

Each case runs through the real CLI entry point (``mmpc.app.cli.main`` in-process; three through ``python -m
mmpc.app.cli`` in a subprocess), and through the equivalent API call, which must raise the expected
:mod:`mmpc.errors` type with the same message. Every ``run`` is given ``--record`` (an existing file),
``--html`` and ``--plots``; every ``render`` an existing ``--html`` file: nothing may be created or changed.

This file also generates docs/errors.md: ``MMPC_WRITE_DOCS=1 pytest tests/test_errors_doc.py`` writes it,
a plain run asserts that it is up to date. Temporary paths print as ``<tmp>``, the repository as ``<repo>``.
"""

from __future__ import annotations

import contextlib
import io
import os
import re
import subprocess
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pytest
from error_cases import BY_ID, CASES, ROOT, SENTINEL, Case, build_workspace
from error_cases_api import API_CASES, ApiCase

from mmpc import errors
from mmpc.app.cli import build_parser, main
from mmpc.errors import MmpcError

DOC = ROOT / "docs" / "errors.md"


def normalise(text: str, ws: Path) -> str:
    """Deterministic text: temporary and repository paths replaced, the installed robot list elided."""
    text = text.replace(str(ws), "<tmp>").replace(str(ROOT), "<repo>")
    return re.sub(r"example-robot-data name \([^)]*\)", "example-robot-data name (<the installed names>)", text)


@dataclass(frozen=True)
class Observation:
    code: int | None
    stdout: str
    stderr: str
    uncaught: str | None  # "TypeError: ..." when an exception escaped main()
    outputs_ok: bool  # no output created, the existing one unchanged, no temporary file left


_OBSERVED: dict[str, Observation] = {}


def _outputs(case: Case, out: Path) -> tuple[list[str], dict[str, bytes]]:
    out.mkdir(parents=True, exist_ok=True)
    if case.argv[0] == "run":
        (out / "existing.npz").write_bytes(SENTINEL)
        args = ["--record", str(out / "existing.npz"), "--html", str(out / "new.html"), "--plots", str(out / "plots")]
        return args, {"existing.npz": SENTINEL}
    if case.argv[0] == "render":
        (out / "existing.html").write_bytes(SENTINEL)
        return ["--html", str(out / "existing.html")], {"existing.html": SENTINEL}
    return [], {}


def _outputs_ok(out: Path, before: dict[str, bytes]) -> bool:
    now = {p.name: p.read_bytes() for p in out.iterdir()}
    return now == before


def argv_of(case: Case, ws: Path) -> list[str]:
    return [a.format(tmp=ws) for a in case.argv]


def observe(case: Case, ws: Path, capsys: pytest.CaptureFixture[str] | None = None) -> Observation:
    """Run the case through ``mmpc.app.cli.main`` once (cached: the per-case test and the doc share it)."""
    if case.id in _OBSERVED:
        return _OBSERVED[case.id]
    out = ws / "out" / case.id
    extra, before = _outputs(case, out)
    stdout, stderr = io.StringIO(), io.StringIO()
    code: int | None = None
    uncaught = None
    if capsys is not None:
        capsys.readouterr()
    with contextlib.ExitStack() as stack:
        if capsys is None:
            stack.enter_context(contextlib.redirect_stdout(stdout))
            stack.enter_context(contextlib.redirect_stderr(stderr))
        try:
            code = main([*argv_of(case, ws), *extra])
        except SystemExit as exc:
            code = exc.code if isinstance(exc.code, int) else 1
        except Exception as exc:
            uncaught = f"{type(exc).__name__}: {exc}".replace("\n", " ")
    if capsys is not None:
        captured = capsys.readouterr()
        stdout.write(captured.out)
        stderr.write(captured.err)
    obs = Observation(code, stdout.getvalue(), stderr.getvalue(), uncaught, _outputs_ok(out, before))
    _OBSERVED[case.id] = obs
    return obs


def api_call(case: Case, ws: Path) -> object:
    """The API equivalent of the case's command."""
    html = ["--html", str(ws / "api.html")] if case.argv[0] == "render" else []
    args = build_parser().parse_args([*argv_of(case, ws), *html])
    if case.argv[0] == "run":
        from mmpc.app.experiment import run_spec
        from mmpc.app.spec import load_spec

        return run_spec(load_spec(args.spec, args.set))
    if case.argv[0] == "render":
        from mmpc.viz.render import render_recording

        return render_recording(Path(args.recording), Path(args.html), fps=args.fps)
    if case.argv[0] == "identify":
        from mmpc.app.identify_cli import run_identify

        return run_identify(args)
    if case.argv[0] == "tune":  # the options of a method are the command's (mmpc.app.tune_cli)
        from mmpc.app.tune_cli import run_tune

        return run_tune(args)
    from mmpc.app.robustness import run_study
    from mmpc.app.spec import load_spec

    if "--sample" in case.argv:  # one sample's options are the command's (mmpc.app.robustness_cli)
        from mmpc.app.robustness_cli import run_robustness

        return run_robustness(args)
    from mmpc.app.robustness_cli import DEFAULT_SAMPLES

    samples = DEFAULT_SAMPLES if args.samples is None else args.samples
    return run_study(load_spec(args.spec, args.set), samples, args.seed, jobs=1)


def api_error(fn: Callable[[], object]) -> BaseException:
    try:
        fn()
    except Exception as exc:
        return exc
    raise AssertionError("the call did not raise")


@pytest.fixture(scope="module")
def ws(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("errors")
    build_workspace(path)
    return path


@pytest.fixture
def in_repo(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(ROOT)  # the commands name the repository's specs relative to it


def _params(cases: list[Case]) -> list[object]:
    return [
        pytest.param(k, id=k.id, marks=[pytest.mark.xfail(strict=True, reason=k.xfail)] if k.xfail else [])
        for k in cases
    ]


@pytest.mark.parametrize("case", _params(CASES))
def test_cli_case(case: Case, ws: Path, capsys: pytest.CaptureFixture[str], in_repo: None) -> None:
    obs = observe(case, ws, capsys)
    assert obs.uncaught is None, f"uncaught {obs.uncaught}"
    assert obs.code == 2
    assert obs.stdout == ""
    assert obs.stderr.count("\n") == 1 and obs.stderr.endswith("\n"), obs.stderr
    assert obs.stderr.startswith("mmpc: error: ") and "Traceback" not in obs.stderr
    message = normalise(obs.stderr[len("mmpc: error: ") : -1], ws)
    assert case.expect in message
    assert obs.outputs_ok, "an output file was created or changed"
    exc = api_error(lambda: api_call(case, ws))
    assert type(exc) is case.error, f"{type(exc).__name__}: {exc}"
    # a fault in a researcher's controller names its type in the line (ControllerError: ...)
    named = f"{type(exc).__name__}: " if isinstance(exc, errors.ControllerError) else ""
    assert named + normalise(str(exc), ws) == message


@pytest.mark.parametrize("case", API_CASES, ids=lambda k: k.id)
def test_api_case(case: ApiCase, ws: Path) -> None:
    exc = api_error(lambda: case.fn(ws))
    assert type(exc) is case.error, f"{type(exc).__name__}: {exc}"
    assert isinstance(exc, MmpcError)
    assert "\n" not in str(exc) and case.expect in str(exc)


@pytest.mark.parametrize("case_id", ["urdf-malformed", "spec-unknown-key", "rec-truncated"])
def test_subprocess_has_no_traceback(case_id: str, ws: Path) -> None:
    case = BY_ID[case_id]
    out = ws / "out-subprocess" / case_id
    extra, before = _outputs(case, out)
    proc = subprocess.run(
        [sys.executable, "-m", "mmpc.app.cli", *argv_of(case, ws), *extra], cwd=ROOT, capture_output=True, text=True
    )
    assert proc.returncode == 2
    assert proc.stdout == ""
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
    assert case.expect in proc.stderr
    assert _outputs_ok(out, before)


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


DOC_HEADER = """# Errors

Every mistake below gives one line on stderr, `mmpc: error: <message>`, and exit code 2, with no traceback;
the API raises the `mmpc.errors` type shown (all subclasses of `MmpcError`) with the same message. No output
is written when a command fails: in these runs every `mmpc run` was also given `--record` (an existing file,
left unchanged), `--html` and `--plots`, every `mmpc render` an existing `--html` file, and nothing was
created or changed. For a command, the exception column is what its API equivalent raises:
`run_spec(load_spec(SPEC, SETS))` for `run`, `render_recording(RECORDING, HTML, fps)` for `render`,
`run_study(load_spec(SPEC, SETS), N, S)` for `robustness` (`run_robustness(ARGS)` with `--sample`),
`run_identify(ARGS)` for `identify`, `run_tune(ARGS)` for `tune`.

This page is generated by `tests/test_errors_doc.py` (`MMPC_WRITE_DOCS=1 pytest tests/test_errors_doc.py`
rewrites it; a plain test run fails when it is stale). `<tmp>` is a temporary folder holding the bad files;
`controllers/...` are the repository's specs. A row marked **not clean yet** is a known bug (an xfail test).

| case | command or API call | exception | message |
|---|---|---|---|
"""


def doc_rows(ws: Path) -> list[str]:
    rows = []
    for case in CASES:
        obs = observe(case, ws)
        command = "`mmpc " + " ".join(normalise(a, ws) for a in argv_of(case, ws)) + "`"
        exc = api_error(lambda case=case: api_call(case, ws))
        if obs.uncaught is None and isinstance(exc, MmpcError):
            message = normalise(obs.stderr.removeprefix("mmpc: error: ").strip(), ws)
            kind = f"`{type(exc).__name__}`"
        else:
            message = "uncaught " + normalise(obs.uncaught or f"{type(exc).__name__}: {exc}", ws)
            kind = f"**not clean yet**: `{type(exc).__name__}`"
        rows.append(f"| {case.title} | {_cell(command)} | {kind} | {_cell(message)} |")
    for api in API_CASES:
        exc = api_error(lambda api=api: api.fn(ws))
        rows.append(
            f"| {api.title} | `{_cell(api.call)}` | `{type(exc).__name__}` | {_cell(normalise(str(exc), ws))} |"
        )
    return rows


def test_docs_errors_md_is_generated(ws: Path, in_repo: None) -> None:
    text = DOC_HEADER + "\n".join(doc_rows(ws)) + "\n"
    if os.environ.get("MMPC_WRITE_DOCS") == "1":
        DOC.write_text(text)
    assert DOC.is_file() and DOC.read_text() == text, (
        "docs/errors.md is stale: MMPC_WRITE_DOCS=1 pytest tests/test_errors_doc.py"
    )
