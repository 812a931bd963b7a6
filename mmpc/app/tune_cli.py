"""``mmpc tune SPEC --method sweep|pso``: graphical ω0 tuning or COPSO on a spec's arm task.

The spec gives the robot, the move (``[task]`` q0 → q_goal, or a ruckig reference), the simulation
(``[sim]``: dt, duration, integrator, control period, saturation), the settling band (``[metrics]``), the
plant mismatch (``[plant]``) and the law: ``[controller]`` ``cost`` and ``zeta`` (the sweep's damping; with
``kp``/``kd`` or ``h``/``rho`` instead, ζ of the first joint's gains). Constraints come from ``--tau-max`` and
``--settling-max``; the COPSO search box from ``--kp-bounds LO:HI`` / ``--kd-bounds LO:HI`` when the CLI
offers them, else :class:`mmpc.tune.pso.GainBounds`. Arm (``kind = "joint"``) tasks run batched
(:func:`mmpc.sim.batch.simulate_batch`); a base task (``kind = "base"``) runs the ω0 sweep and COPSO of the
gains of C's two outputs (eq. 4.10) as batches of whole kernel runs over worker processes
(:mod:`mmpc.app.base_tune`; 5 s of the task unless ``--set task.duration=...``); a mobile-manipulator task
(``kind = "mobile_manipulator"``) tunes one part's law, ``--part arm`` (``[controller]``, default) or ``--part
base`` (``[base_controller]``), each candidate the whole two-phase task (:mod:`mmpc.app.mm_tune`).
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from mmpc.app.plant_engine import require_pinocchio
from mmpc.app.registry import CONTROLLERS, law_of
from mmpc.app.spec import Spec, load_spec, vector
from mmpc.app.tune_output import batched_pso_output, print_result, pso_fields, staged_plots, sweep_output
from mmpc.control.gains import natural_from_gains
from mmpc.errors import ParameterError
from mmpc.tune.parallel import Evaluator, PlantChange, TuningProblem, make_evaluator
from mmpc.tune.pso import ArmConstraints, GainBounds, PSOSettings, plot_convergence, tune_gains
from mmpc.tune.sweep import omega0_grid, sweep_omega0

__all__ = ["law_zeta", "parse_tau_max", "problem_from_spec", "run_tune", "tau_max_for"]


def problem_from_spec(spec: Spec) -> TuningProblem:
    """The tuning problem of a joint-task spec (robot, move, settings, band, cost, plant mismatch)."""
    from mmpc.app.tasks.joint import joint_task

    if spec.task_kind != "joint":
        raise spec.error(
            "task",
            "kind",
            f"'{spec.task_kind}': mmpc tune supports arm (joint), base and mobile_manipulator tasks only",
        )
    from mmpc.app.stateful_tune import has_gain_keys

    ctrl = spec.controller
    if ctrl.kind == "fl-cmpc" or (ctrl.registration.law is None and not has_gain_keys(ctrl.config)):
        kinds = tuple(
            c.name
            for c in CONTROLLERS
            if c.name != "fl-cmpc" and (c.law is not None or (c.config is not None and has_gain_keys(c.config)))
        )
        raise spec.error("controller", "kind", f"'{ctrl.kind}': tuning needs a computed-torque law with gains {kinds}")
    task = joint_task(spec, what="tuning")
    target = task.q_goal if spec.task.reference == "step" else task.reference
    scale = spec.plant.inertia_scale
    return TuningProblem(
        source=task.robot.source,
        q0=task.q0,
        target=target,
        settings=task.settings,
        v0=None if spec.task.v0 is None else task.v0,
        plant=PlantChange(float(spec.plant.payload), scale),
        band=float(task.band),
        band_mode=task.band_mode,
        cost=getattr(ctrl.config, "cost", "velocity"),
        label=spec.path.stem,
    )


def parse_tau_max(value: str | float | None) -> tuple[float, ...] | None:
    """``--tau-max``: one value, or one per joint comma-separated (``87,87,87,87,12,12,12``) [N m]."""
    if value is None:
        return None
    if isinstance(value, int | float):
        return (float(value),)
    try:
        values = tuple(float(x) for x in str(value).split(","))
    except ValueError:
        raise ParameterError(f"--tau-max {value!r}: expected a number or comma-separated numbers [N m]") from None
    ArmConstraints(values)  # each finite and > 0
    return values


def tau_max_for(value: str | float | None, n: int, what: str = "joints") -> float | tuple[float, ...] | None:
    """The torque constraint of ``--tau-max`` for ``n`` actuators (``what``: their plural name): one value for
    all, or a tuple of ``n``."""
    values = parse_tau_max(value)
    if values is None or len(values) == 1:
        return None if values is None else values[0]
    if len(values) != n:
        one = what[:-1]
        raise ParameterError(f"--tau-max {value!r}: {len(values)} values for {n} {what} (give one, or one per {one})")
    return values


def law_zeta(spec: Spec, n: int) -> float:
    """The sweep's damping: ``[controller] zeta`` (one value), else ζ of the first output's gains."""
    zeta = getattr(spec.controller.config, "zeta", None)
    if zeta is not None:
        z = vector(spec, "controller", "zeta", n, zeta if not isinstance(zeta, tuple) else list(zeta))
        if len(set(z)) != 1:
            raise spec.error("controller", "zeta", "the sweep needs one damping for all joints")
        return float(z[0])
    if spec.controller.registration.law is None:  # a kind with state (mmpc.app.stateful_tune): its built law's gains
        from mmpc.app.tasks.joint import build_controller, joint_task

        report = build_controller(joint_task(spec, what="tuning")).report
        if report.kp is None or report.kd is None:
            raise spec.error("controller", "zeta", "the sweep needs a damping: give zeta")
        return natural_from_gains(float(report.kp[0]), float(report.kd[0])).zeta
    law, _ = law_of(spec.controller.kind, spec.controller.config, n, spec.where("controller"))
    return natural_from_gains(float(law.kp[0]), float(law.kd[0])).zeta


def _bounds(args: argparse.Namespace) -> GainBounds:
    def pair(name: str, default: tuple[float, float]) -> tuple[float, float]:
        text = getattr(args, name, None)
        if text is None:
            return default
        try:
            lo, hi = (float(x) for x in str(text).split(":"))
        except ValueError:
            raise ParameterError(f"--{name.replace('_', '-')} {text!r}: expected LO:HI") from None
        return lo, hi

    d = GainBounds()
    kp = pair("kp_bounds", (d.kp_min, d.kp_max))
    kd = pair("kd_bounds", (d.kd_min, d.kd_max))
    return GainBounds(kp[0], kp[1], kd[0], kd[1])


def _sweep(args: argparse.Namespace, spec: Spec, problem: TuningProblem, evaluator: Evaluator) -> dict[str, Any]:
    grid = omega0_grid(args.omega0)
    zeta = law_zeta(spec, problem.n)
    res = sweep_omega0(problem, evaluator, grid, zeta, tau_limit=args.tau_max, settling_limit=args.settling_max)
    return sweep_output(args, res, problem.label)


def _pso(args: argparse.Namespace, problem: TuningProblem, evaluator: Evaluator, progress: bool) -> dict[str, Any]:
    settings = PSOSettings(particles=args.particles, iterations=args.iterations)
    constraints = ArmConstraints(args.tau_max, args.settling_max)
    checkpoint = getattr(args, "checkpoint", None)
    res = tune_gains(
        problem, evaluator, _bounds(args), constraints, settings, args.seed, progress=progress, checkpoint=checkpoint
    )
    out = pso_fields(args, res, settings)
    if args.plots:
        name = f"{problem.label + '_' if problem.label else ''}copso_convergence.png"
        title = f"COPSO fitness convergence ({problem.label})"
        out["written"] = staged_plots(args.plots, lambda d: [plot_convergence(res.pso, d / name, title)])
    return out


def run_tune(args: argparse.Namespace) -> int:
    """The ``mmpc tune`` command (``args`` from :func:`mmpc.app.cli.build_parser`). Returns the exit code."""
    from mmpc.app.jsonio import dumps

    method_options(args)
    spec = load_spec(args.spec, args.set)
    require_pinocchio(spec, "tune")
    ArmConstraints(parse_tau_max(args.tau_max), args.settling_max)  # the same checks for the sweep as for COPSO
    if getattr(args, "checkpoint", None) is not None:
        if args.method != "pso":
            raise ParameterError("--checkpoint: only --method pso has a state to resume (the sweep is one batch)")
        from mmpc.atomic import check_writable

        check_writable(args.checkpoint, "file", "the COPSO checkpoint")
    part = getattr(args, "part", None)
    if spec.task_kind == "mobile_manipulator":
        return _run_mm(args, spec)
    if part is not None:
        raise ParameterError(f"--part {part}: only a mobile-manipulator task has parts to tune (arm, base)")
    if spec.task_kind == "base":
        args.tau_max = tau_max_for(args.tau_max, 2)  # the two wheels
        return _run_base(args, spec)
    problem = problem_from_spec(spec)
    args.tau_max = tau_max_for(args.tau_max, problem.n)
    progress = not args.json and sys.stderr.isatty()
    start = time.perf_counter()
    evaluator = _evaluator(args, spec, problem)
    try:
        if args.method == "sweep":
            out = _sweep(args, spec, problem, evaluator)
        else:
            out = _pso(args, problem, evaluator, progress)
    finally:
        evaluator.close()
    wall = time.perf_counter() - start
    out["wall_time"] = wall
    out["workers"] = evaluator.workers
    out["spec"] = str(spec.path)
    if args.json:
        print(dumps(out))
    else:
        print_result(out, problem.label, evaluator.workers, wall)
    return 0


#: The options each method reads, with their defaults (``mmpc tune --help``); the other method's are refused.
METHOD_OPTIONS: dict[str, dict[str, Any]] = {
    "sweep": {"omega0": "1:10:0.05"},
    "pso": {"seed": 0, "particles": 100, "iterations": 50, "kp_bounds": None, "kd_bounds": None},
}


def method_options(args: argparse.Namespace) -> None:
    """Refuse an option of the other method (it would be ignored), then fill this method's defaults."""
    other = "pso" if args.method == "sweep" else "sweep"
    given = [name for name in METHOD_OPTIONS[other] if getattr(args, name, None) is not None]
    if given:
        flags = ", ".join("--" + name.replace("_", "-") for name in given)
        raise ParameterError(f"{flags}: read by --method {other} only, not by --method {args.method}")
    for name, default in METHOD_OPTIONS[args.method].items():  # the other method's stay None (args reusable)
        if getattr(args, name, None) is None:
            setattr(args, name, default)


def _evaluator(args: argparse.Namespace, spec: Spec, problem: TuningProblem) -> Evaluator:
    """The batched evaluator of a PD law; a kind with state gets a fresh controller per candidate
    (:mod:`mmpc.app.stateful_tune`, local worker processes)."""
    from mmpc.app.stateful_tune import StatefulEvaluator, StatefulTuningProblem, is_stateful

    if not is_stateful(spec):
        return make_evaluator(problem, args.jobs, args.scheduler)
    if args.scheduler is not None:
        raise ParameterError(
            f"--scheduler: a '{spec.controller.kind}' controller is tuned on local worker processes only"
        )
    return StatefulEvaluator(StatefulTuningProblem(str(spec.path), tuple(args.set or ())), args.jobs)


def _run_base(args: argparse.Namespace, spec: Spec) -> int:
    """``mmpc tune BASE_SPEC``: the base's ω0 sweep (Figs. 3.7–3.9) or COPSO of its gains, batched over worker
    processes, one kernel run per candidate (:mod:`mmpc.app.base_tune`)."""
    from mmpc.app.base_sweep import sweep_base_batched
    from mmpc.app.base_tune import BaseEvaluator, BaseTuningProblem, tune_base

    duration = None if spec.is_overridden("task", "duration") else 5.0
    label = spec.path.stem
    problem = BaseTuningProblem(str(spec.path), tuple(args.set or ()), duration, label)

    def sweep(evaluator: Any, grid: np.ndarray) -> dict[str, Any]:
        zeta = law_zeta(spec, 2)
        res = sweep_base_batched(evaluator, grid, zeta, tau_limit=args.tau_max, settling_limit=args.settling_max)
        return sweep_output(args, res, label)

    def pso(evaluator: Any, bounds: GainBounds, constraints: ArmConstraints, settings: PSOSettings) -> dict[str, Any]:
        progress = not args.json and sys.stderr.isatty()
        checkpoint = getattr(args, "checkpoint", None)
        res = tune_base(
            problem, evaluator, bounds, constraints, settings, args.seed, progress=progress, checkpoint=checkpoint
        )
        return batched_pso_output(args, res, settings, label, "4.10")

    return _run_batched(args, spec, "a base task", lambda: BaseEvaluator(problem, args.jobs), sweep, pso)


def _run_mm(args: argparse.Namespace, spec: Spec) -> int:
    """``mmpc tune MM_SPEC --part arm|base``: the ω0 sweep or COPSO of the arm's or the base's gains, each
    candidate the whole two-phase task, batched over worker processes (:mod:`mmpc.app.mm_tune`)."""
    from mmpc.app.mm_tune import MMEvaluator, MMTuningProblem, actuators, part_zeta, sweep_mm, tune_mm

    label = spec.path.stem
    problem = MMTuningProblem(str(spec.path), tuple(args.set or ()), getattr(args, "part", None) or "arm", label)
    args.tau_max = tau_max_for(args.tau_max, actuators(problem), "joints" if problem.part == "arm" else "wheels")

    def sweep(evaluator: Any, grid: np.ndarray) -> dict[str, Any]:
        res = sweep_mm(evaluator, grid, part_zeta(problem), tau_limit=args.tau_max, settling_limit=args.settling_max)
        out = {"part": problem.part, **sweep_output(args, res.sweep, f"{label}_{problem.part}")}
        out.update(_mm_fields(res.candidates))
        if res.sweep.choice is not None:
            i = res.sweep.index(res.sweep.choice)
            out["at_choice"].update({k: out[k][i] for k in ("ee_final_error", "switch_time", "task_time")})
        return out

    def pso(evaluator: Any, bounds: GainBounds, constraints: ArmConstraints, settings: PSOSettings) -> dict[str, Any]:
        progress = not args.json and sys.stderr.isatty()
        checkpoint = getattr(args, "checkpoint", None)
        res = tune_mm(
            problem, evaluator, bounds, constraints, settings, args.seed, progress=progress, checkpoint=checkpoint
        )
        eq = "4.9" if problem.part == "arm" else "4.10"
        out = {"part": problem.part, **batched_pso_output(args, res, settings, f"{label}_{problem.part}", eq)}
        out.update({k: v[0] for k, v in _mm_fields(res.metrics).items()})
        return out

    return _run_batched(args, spec, "a mobile-manipulator task", lambda: MMEvaluator(problem, args.jobs), sweep, pso)


def _mm_fields(m: Any) -> dict[str, list[Any]]:
    """Per candidate: the end effector's final error to N [m], the switch and task times [s] (None: none)."""

    def listed(x: np.ndarray) -> list[Any]:
        return [None if not np.isfinite(v) else float(v) for v in x]

    return {
        "ee_final_error": listed(m.ee_final_error),
        "switch_time": listed(m.switch_time),
        "task_time": listed(m.task_time),
        "final_error": m.final_error.tolist(),
    }


def _run_batched(
    args: argparse.Namespace,
    spec: Spec,
    what: str,
    make: Callable[[], Any],
    sweep: Callable[[Any, np.ndarray], dict[str, Any]],
    pso: Callable[[Any, GainBounds, ArmConstraints, PSOSettings], dict[str, Any]],
) -> int:
    """The base's and the mobile manipulator's ``mmpc tune``: options checked before the pool, then the sweep or
    COPSO on the evaluator ``make()`` builds, the answer printed (or as JSON)."""
    from mmpc.app.jsonio import dumps

    if args.scheduler is not None:
        raise ParameterError(f"--scheduler: {what} runs on local worker processes only (--jobs)")
    start = time.perf_counter()
    label = spec.path.stem
    settings = (  # bad values fail before the pool
        PSOSettings(particles=args.particles, iterations=args.iterations) if args.method == "pso" else None
    )
    constraints = ArmConstraints(args.tau_max, args.settling_max)
    bounds = _bounds(args)
    grid = omega0_grid(args.omega0) if args.method == "sweep" else None
    evaluator = make()
    try:
        if args.method == "sweep":
            assert grid is not None
            out = sweep(evaluator, grid)
        else:
            assert settings is not None
            out = pso(evaluator, bounds, constraints, settings)
    finally:
        evaluator.close()
    out["wall_time"] = time.perf_counter() - start
    out["workers"] = evaluator.workers
    out["spec"] = str(spec.path)
    if args.json:
        print(dumps(out))
    else:
        print_result(out, label, evaluator.workers, out["wall_time"])
    return 0
