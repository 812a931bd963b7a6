"""``mmpc robustness``: the study's text report (:func:`format_table`) and the command itself."""

from __future__ import annotations

import argparse
import json

from mmpc.app.plant_engine import require_pinocchio
from mmpc.app.robustness import Study, run_study, sample_json, study_json
from mmpc.app.robustness_samples import robustness_sample
from mmpc.app.robustness_tasks import TaskStudy, run_task_study, task_study_json
from mmpc.app.spec import load_spec
from mmpc.errors import ParameterError

__all__ = ["DEFAULT_SAMPLES", "format_table", "format_task_table", "run_robustness"]

#: Samples of a study when --samples is not given.
DEFAULT_SAMPLES = 50


def _f(x: float | None, digits: int = 3) -> str:
    return "-" if x is None else f"{x:.{digits}g}"


def _vec(x: list[float] | tuple[float, ...] | None) -> str:
    return "-" if x is None else "[" + ", ".join(f"{v:.4g}" for v in x) + "]"


def _header(*columns: str) -> list[str]:
    """The Markdown table's header lines: controller, success, then ``columns``."""
    cols = ("controller", "success [95% CI]", *columns)
    return ["| " + " | ".join(cols) + " |", "|---" * len(cols) + "|"]


def _rate(rate: float, ci: tuple[float, float]) -> str:
    return f"{100 * rate:.0f} % [{100 * ci[0]:.0f}, {100 * ci[1]:.0f}]"


def format_table(study: Study) -> str:
    """The text report: what was perturbed, then one row per controller (a Markdown table), then the gains."""
    c, s = study.config, study.settings
    band = f"{100 * study.band:g} % of the step" if study.band_mode == "relative" else f"{study.band:g} rad"
    lines = [
        f"spec        {study.spec} ({study.samples} samples, seed {study.seed})",
        f"plant       mass/inertia x U({1 - c.mass_error:g}, {1 + c.mass_error:g}) per body, payload "
        f"U(0, {c.payload_max:g}) kg at the end effector; the controllers keep the nominal model",
        f"sensing     encoder noise {c.noise_std:g} rad; actuation delay {c.delay_steps} control period(s) of "
        f"{1e3 * s.dt * s.control_every:g} ms (dt = {1e3 * s.dt:g} ms, {s.integrator})",
        f"limits      {_vec(study.limits.values)} N m: {study.limits.source}",
        f"success     settled within {band} at t = {s.duration:g} s, and max |tau_j| within the limits",
        "",
        *_header(
            "settled",
            "in limits",
            "Ts med / worst [s]",
            "max abs tau med / worst [N m]",
            "final error med / worst [rad]",
            "steady error med / worst [rad]",
            "payload estimate error med / worst [kg]",
            "nominal Ts [s], max abs tau [N m]",
        ),
    ]
    for r in study.controllers:
        cells = (
            r.label,
            _rate(r.success_rate, r.success_ci95),
            f"{100 * r.settled_rate:.0f} %",
            f"{100 * r.within_limits_rate:.0f} %" + (f" ({r.diverged} diverged)" if r.diverged else ""),
            f"{_f(r.settling_time_median)} / {_f(r.settling_time_worst)}",
            f"{_f(r.max_abs_tau_median, 4)} / {_f(r.max_abs_tau_worst, 4)}",
            f"{_f(r.final_error_median, 2)} / {_f(r.final_error_worst, 2)}",
            f"{_f(r.steady_error_median, 2)} / {_f(r.steady_error_worst, 2)}",
            f"{_f(r.payload_error_median, 2)} / {_f(r.payload_error_worst, 2)}",
            f"{_f(r.nominal_settling_time)}, {_f(r.nominal_max_abs_tau, 4)}",
        )
        lines.append("| " + " | ".join(cells) + " |")
    lines += [
        "",
        "Ts '-': not settled by the end; steady error: the mean error over the last 10 % of the run; payload "
        "estimate error: |last adapted body's mass estimate − the plant's| at the end ('-': no estimate). "
        "Controllers:",
    ]
    lines += [f"- {r.label}: kp = {_vec(r.kp)}, kd = {_vec(r.kd)}; {r.how}" for r in study.controllers]
    return "\n".join(lines)


def format_task_table(study: TaskStudy) -> str:
    """The text report of a base or mobile-manipulator study."""
    c = study.config
    mm = study.task_kind == "mobile_manipulator"
    what = "end effector's distance to N" if mm else "C's distance to its goal"
    success = f"the end effector within {1e3 * c.ee_tolerance:g} mm of N at the end" if mm else "metrics.done"
    lines = [
        f"spec        {study.spec} ({study.samples} samples, seed {study.seed})",
        f"plant       base mass/inertia x U({1 - c.base_mass_error:g}, {1 + c.base_mass_error:g})"
        + (f", arm payload U(0, {c.payload_max:g}) kg at the end effector" if mm else "")
        + "; the controllers keep the nominal model",
        f"sensing     encoder noise {c.noise_std:g} (unless the spec sets sim.noise_std); actuation delay "
        f"{c.delay_steps} control period(s) (unless sim.delay_steps)",
        f"success     {success}",
        "",
        *_header(
            "final error med / worst [m]", "max abs tau med / worst [N m]", "nominal final error [m], max abs tau [N m]"
        ),
    ]
    for r in study.controllers:
        cells = (
            r.label,
            _rate(r.success_rate, r.success_ci95) + (f" ({r.diverged} diverged)" if r.diverged else ""),
            f"{_f(r.error_median, 2)} / {_f(r.error_worst, 2)}",
            f"{_f(r.max_abs_tau_median, 4)} / {_f(r.max_abs_tau_worst, 4)}",
            f"{_f(r.nominal_error, 2)}, {_f(r.nominal_max_abs_tau, 4)}",
        )
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", f"final error: the {what} at the end. Controllers:"]
    lines += [f"- {r.label}: {r.how}" for r in study.controllers]
    return "\n".join(lines)


def run_robustness(args: argparse.Namespace) -> int:
    """``mmpc robustness SPEC --samples N --seed S [--set ...] [--json]``, plus ``--sample I`` (replay one
    sample) and ``--jobs J`` when the parser offers them."""
    index = getattr(args, "sample", None)
    checkpoint = getattr(args, "checkpoint", None)
    if index is not None:  # one sample replayed alone: the study's options would be ignored
        for flag, value in (("--jobs", getattr(args, "jobs", None)), ("--checkpoint", checkpoint)):
            if value is not None:
                raise ParameterError(f"{flag}: not read with --sample (one sample is replayed alone)")
        if args.samples is not None and not 0 <= index < args.samples:
            raise ParameterError(f"--sample {index}: not a sample of the {args.samples}-sample study (0 <= I < N)")
    if args.samples is None:
        args.samples = DEFAULT_SAMPLES
    spec = load_spec(args.spec, args.set)
    require_pinocchio(spec, "robustness")
    if checkpoint is not None and index is None:
        from mmpc.atomic import check_writable

        check_writable(checkpoint, "file", "the checkpoint")
    if spec.task_kind in ("base", "mobile_manipulator") and index is None:  # --sample: the joint study's
        task_study = run_task_study(
            spec, args.samples, args.seed, jobs=getattr(args, "jobs", None), checkpoint=checkpoint
        )
        print(json.dumps(task_study_json(task_study), allow_nan=False) if args.json else format_task_table(task_study))
        return 0
    if index is None:
        study = run_study(spec, args.samples, args.seed, jobs=getattr(args, "jobs", None), checkpoint=checkpoint)
        print(json.dumps(study_json(study), allow_nan=False) if args.json else format_table(study))
        return 0
    r = robustness_sample(spec, args.seed, index)
    if args.json:
        print(json.dumps(sample_json(r), allow_nan=False))
        return 0
    p = r.perturbation
    print(f"sample {p.index} of seed {args.seed}: inertia scale {_vec(p.inertia_scale)}, payload {p.payload:.4g} kg")
    for o in r.outcomes:
        print(
            f"  {o.label:<14} success {o.success!s:<5}  Ts {_f(o.settling_time)} s  max |tau| "
            f"{_f(o.max_abs_tau, 4)} N m  final error {_f(o.final_error)} rad"
        )
    return 0
