"""The ``mmpc`` command line: ``run``, ``specs``, ``reproduce``, ``render``, ``tune``, ``robustness``,
``compare-plants``, ``identify``.

Every error is one line on stderr and exit code 2, with no traceback (``--debug`` prints it too); outputs are
written atomically. ``mmpc run`` reports a task that is not done (``metrics.done``) on stderr, ``mmpc: warning:
task not done: <reason>``, and still exits 0 (the run itself worked); ``--strict`` makes it exit 1. Ctrl-C
exits 130 and a closed pipe 141, quietly.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import traceback
from pathlib import Path
from typing import Any, Literal, NoReturn

from mmpc.app.doctor import configure_logging, run_doctor
from mmpc.app.jsonio import dumps
from mmpc.errors import MmpcError, ParameterError, one_line


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:  # one line, exit 2 (argparse prints the usage too)
        sys.stderr.write(f"mmpc: error: {message}\n")
        raise SystemExit(2)


def _fmt(values: Any, digits: int = 4) -> str:
    if values is None:
        return "-"
    if isinstance(values, list):
        return "[" + ", ".join(_fmt(v, digits) for v in values) + "]"
    if isinstance(values, float):
        return f"{values:.{digits}g}"
    return str(values)


def print_summary(summary: dict[str, Any]) -> None:
    c, m = summary["controller"], summary["metrics"]
    print(f"robot       {summary['robot']['name']} (nq={summary['robot']['nq']}, nv={summary['robot']['nv']})")
    print(f"controller  {c['kind']}  kp={_fmt(c['kp'])}  kd={_fmt(c['kd'])}  h={_fmt(c['h'])}  rho={_fmt(c['rho'])}")
    for phase in summary.get("plan", {}).get("phases", []):
        print(f"phase       {phase['name']}: {phase['t_start']:.3f} s → {phase['t_end']:.3f} s")
    if "standoff" in summary.get("plan", {}):
        print(f"standoff    M = {_fmt(summary['plan']['standoff'])} m")
    adapted = summary.get("adaptation", {})
    for body, m0, m1 in zip(
        adapted.get("bodies", []), adapted.get("mass_initial", []), adapted.get("mass_final", []), strict=True
    ):
        print(f"adapted     {body}: mass {m0:.4g} -> {m1:.4g} kg")
    for key in (
        "settling_time",
        "overshoot",
        "final_error",
        "tracking_rms",
        "ee_final_error",
        "tau_min",
        "tau_max",
        "max_abs_tau",
        "energy",
    ):
        if key in m:
            print(f"{key:<12}{_fmt(m[key])}")


#: What each output is, in the one-line error of an unwritable path.
RECORDING, PLOTS, HTML = "the recording", "the plots", "the HTML animation"


def _check_outputs(args: argparse.Namespace) -> None:
    """Refuse an unwritable or doubly used output path before any simulation (nothing is created)."""
    from mmpc.atomic import check_writable

    seen: dict[Path, str] = {}
    outputs: tuple[tuple[str, Literal["file", "dir"], str], ...] = (
        ("record", "file", RECORDING),
        ("plots", "dir", PLOTS),
        ("html", "file", HTML),
    )
    if not args.html:  # the animation's options would have no effect
        for option in ("fps", "camera"):
            if getattr(args, option) is not None:
                raise ParameterError(f"--{option} applies with --html; without it, it would have no effect")
    else:
        args.fps = 30.0 if args.fps is None else args.fps
        args.camera = args.camera or "auto"
        if not (math.isfinite(args.fps) and args.fps > 0):  # before the simulation, not after it
            raise ParameterError(f"--fps = {args.fps!r} must be a positive frame rate [1/s]")
    for option, kind, what in outputs:
        value = getattr(args, option, None)
        if not value:
            continue
        path = check_writable(value, kind, what)
        key = path.resolve()
        if key in seen:
            raise MmpcError(f"{value}: given to both --{seen[key]} and --{option}")
        seen[key] = option


def cmd_run(args: argparse.Namespace) -> int:
    from mmpc.app.experiment import run_spec
    from mmpc.app.notices import print_warnings
    from mmpc.app.spec import load_spec
    from mmpc.atomic import Outputs

    spec = load_spec(args.spec, args.set)
    _check_outputs(args)
    result = run_spec(spec, progress=args.progress)
    print_warnings(result)  # "mmpc: warning: ..." on stderr: inertias, URDF effort limits exceeded
    staged: list[Path] = []
    export = None
    with Outputs() as out:  # every output staged, renamed into place only when all were written
        if args.record:
            staged.append(result.recording.save(out.file(args.record, RECORDING)))
        if args.plots:
            from mmpc.viz.figures import figure_notes, write_figures

            for note in figure_notes(result):
                sys.stderr.write(f"mmpc: note: --plots: {note}\n")

            staged.extend(write_figures(result, out.directory(args.plots, PLOTS)))
        if args.html:
            from mmpc.viz.render import render_result

            export = render_result(result, out.file(args.html, HTML), fps=args.fps, camera=args.camera)
            staged.append(export.path)
        written = [out.final(p) for p in staged]
        out.commit()
    if export is not None and not args.json:
        path = Path(args.html)
        print(f"html        {path} ({export.size_bytes / 1e6:.2f} MB, {export.n_frames} frames)")
    summary = result.summary
    if args.json:
        print(dumps(summary))
    else:
        print_summary(summary)
        for path in written:
            print(f"wrote       {path}")
    done = summary["metrics"].get("done", True)
    if not done:
        sys.stdout.flush()
        sys.stderr.write(f"mmpc: warning: task not done: {summary['metrics'].get('done_reason')}\n")
        return 1 if args.strict else 0
    return 0


def cmd_specs(args: argparse.Namespace) -> int:
    from mmpc.app.resources import shipped_specs, spec_summary, specs_dir

    names = shipped_specs()
    width = max(map(len, names))
    for name in names:
        print(f"{name:<{width}}  {spec_summary(specs_dir() / f'{name}.toml')}")
    return 0


def cmd_render(args: argparse.Namespace) -> int:
    from mmpc.atomic import Outputs
    from mmpc.viz.render import render_recording

    html = Path(args.html)
    with Outputs() as out:
        export = render_recording(Path(args.recording), out.file(html, HTML), fps=args.fps, camera=args.camera)
        out.commit()
    print(f"wrote {html} ({export.size_bytes / 1e6:.2f} MB, {export.n_frames} frames)")
    return 0


def cmd_reproduce(args: argparse.Namespace) -> int:
    from mmpc.app.reproduce import reproduce, write_overlays
    from mmpc.atomic import Outputs, check_writable

    if args.plots:
        check_writable(args.plots, "dir", PLOTS)
    print(reproduce(args.chapter, json_output=args.json))
    if args.plots:
        with Outputs() as out:
            staged = write_overlays(args.chapter, out.directory(args.plots, PLOTS))
            written = [out.final(p) for p in staged]
            out.commit()
        if not args.json:
            for path in written:
                print(f"wrote       {path}")
    return 0


def cmd_tune(args: argparse.Namespace) -> int:
    from mmpc.app.tune_cli import run_tune
    from mmpc.atomic import check_writable

    if args.plots:
        check_writable(args.plots, "dir", PLOTS)

    return run_tune(args)


def cmd_robustness(args: argparse.Namespace) -> int:
    from mmpc.app.robustness_cli import run_robustness

    return run_robustness(args)


def cmd_identify(args: argparse.Namespace) -> int:
    from mmpc.app.identify_cli import run_identify

    return run_identify(args)


def _debug(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--debug", action="store_true", help="print the full traceback of an error too")


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="mmpc", description=__doc__.splitlines()[0])
    p.add_argument("--quiet", action="store_true", help="do not print why the native kernel is not used")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    run = sub.add_parser("run", help="simulate a spec and report its metrics")
    run.add_argument("spec", help="experiment spec (TOML file, or the name of a shipped spec: mmpc specs)")
    run.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="SECTION.KEY=VALUE",
        help="override a spec key with a TOML literal (repeatable)",
    )
    run.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    run.add_argument("--record", metavar="FILE.npz", help="save the recording")
    run.add_argument("--plots", metavar="DIR", help="write the thesis figures of this experiment (PNG and SVG)")
    run.add_argument("--html", metavar="OUT.html", help="write a self-contained animation")
    run.add_argument("--fps", type=float, default=None, help="with --html: animation frame rate (default 30)")
    run.add_argument(
        "--camera",
        choices=["auto", "follow", "fixed"],
        default=None,
        help="with --html: animation camera: follow the robot, fixed, or auto (the default: follow mobile robots)",
    )
    run.add_argument("--progress", action="store_true", help="show a progress bar")
    run.add_argument("--strict", action="store_true", help="exit 1 when the task is not done (metrics.done)")
    _debug(run)
    run.set_defaults(func=cmd_run)

    specs = sub.add_parser("specs", help="list the shipped specs (run one by its name: mmpc run thesis_2dof_mpc)")
    specs.set_defaults(func=cmd_specs)

    render = sub.add_parser("render", help="render a recording as a self-contained HTML animation")
    render.add_argument("recording", help="recording (.npz) from mmpc run --record")
    render.add_argument("--html", required=True, metavar="OUT.html")
    render.add_argument("--fps", type=float, default=30.0)
    render.add_argument("--camera", choices=["auto", "follow", "fixed"], default="auto")
    render.set_defaults(func=cmd_render)

    rep = sub.add_parser("reproduce", help="print a thesis chapter's tables next to mmpc's numbers")
    rep.add_argument("chapter", choices=["chapter2", "chapter3", "chapter4"])
    rep.add_argument("--json", action="store_true")
    rep.add_argument("--plots", metavar="DIR", help="write the chapter's comparison overlays (PNG and SVG)")
    rep.set_defaults(func=cmd_reproduce)

    tune = sub.add_parser("tune", help="tune gains: omega0 sweep or constrained PSO")
    tune.add_argument("spec")
    tune.add_argument("--method", choices=["sweep", "pso"], required=True)
    tune.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE")
    tune.add_argument(
        "--part",
        default=None,
        metavar="arm|base",
        help="a mobile-manipulator task: tune the arm's [controller] (default) or the base's [base_controller]",
    )
    tune.add_argument("--omega0", default=None, metavar="START:STOP:STEP", help="sweep grid (default 1:10:0.05)")
    tune.add_argument(
        "--tau-max", default=None, help="torque constraint [N m]: one value, or one per joint (comma-separated)"
    )
    tune.add_argument("--settling-max", type=float, default=None, help="settling-time constraint [s]")
    tune.add_argument("--seed", type=int, default=None, help="COPSO seed (default 0)")
    tune.add_argument("--particles", type=int, default=None, help="COPSO swarm size (default 100)")
    tune.add_argument("--iterations", type=int, default=None, help="COPSO iterations (default 50)")
    tune.add_argument("--kp-bounds", default=None, metavar="LO:HI", help="COPSO kp box [1/s²] (default 1:100)")
    tune.add_argument("--kd-bounds", default=None, metavar="LO:HI", help="COPSO kd box [1/s] (default 1:30)")
    tune.add_argument("--jobs", type=int, default=-1, help="joblib workers (default: all cores)")
    tune.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT", help="a Dask cluster")
    tune.add_argument("--plots", metavar="DIR")
    tune.add_argument("--json", action="store_true")
    tune.add_argument(
        "--checkpoint",
        metavar="FILE",
        help="COPSO: save the swarm after each iteration and resume from FILE if it exists (same result)",
    )
    _debug(tune)
    tune.set_defaults(func=cmd_tune)

    rob = sub.add_parser("robustness", help="Monte-Carlo robustness study of a spec")
    rob.add_argument("spec")
    rob.add_argument("--samples", type=int, default=None, help="samples of the study (default 50)")
    rob.add_argument("--seed", type=int, default=0)
    rob.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE")
    rob.add_argument("--sample", type=int, default=None, metavar="I", help="replay sample I alone")
    rob.add_argument("--jobs", type=int, default=None, help="joblib workers (default: all cores)")
    rob.add_argument("--json", action="store_true")
    rob.add_argument(
        "--checkpoint", metavar="FILE", help="keep the finished samples in FILE and resume from it if it exists"
    )
    _debug(rob)
    rob.set_defaults(func=cmd_robustness)

    from mmpc.app.compare_plants import add_parser as add_compare_plants

    add_compare_plants(sub, _debug)
    ident = sub.add_parser("identify", help="least-squares payload identification from a recorded excitation run")
    ident.add_argument("recording", help="recording (.npz) of an excitation run (mmpc run --record)")
    ident.add_argument("--bodies", default=None, metavar="J1,J2", help="joints (default: the end effector's)")
    ident.add_argument("--noise-std", type=float, default=None, help="encoder noise [rad] (default: the run's)")
    ident.add_argument("--noise-seed", type=int, default=0, help="seed of the encoder noise (default 0)")
    ident.add_argument("--window", type=float, default=0.2, help="Savitzky-Golay window [s] (default 0.2)")
    ident.add_argument("--json", action="store_true")
    _debug(ident)
    ident.set_defaults(func=cmd_identify)

    doc = sub.add_parser("doctor", help="versions, the native kernel's status and the optional extras found")
    doc.set_defaults(func=lambda args: run_doctor())
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    configure_logging(args.quiet)
    try:
        return int(args.func(args) or 0)
    except MmpcError as exc:
        if getattr(args, "debug", False):
            traceback.print_exception(exc, file=sys.stderr)
        # a library's message (Pinocchio's URDF errors, a TOML decoder) folded into the one line
        sys.stderr.write(f"mmpc: error: {type(exc).__name__ + ': ' if _named(exc) else ''}{one_line(exc)}\n")
        return 2
    except KeyboardInterrupt:
        sys.stderr.write("mmpc: interrupted\n")
        return 130
    except BrokenPipeError:  # `mmpc run ... --json | head -1`: the reader left; exit quietly as a shell tool does
        # stdout is dead: point it at devnull so the interpreter's final flush does not raise again
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 141


def _named(exc: MmpcError) -> bool:
    """Errors from a researcher's own code carry their type in the line (``ControllerError: ...``)."""
    from mmpc.errors import ControllerError

    return isinstance(exc, ControllerError)


if __name__ == "__main__":
    raise SystemExit(main())
