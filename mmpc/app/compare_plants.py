"""``mmpc compare-plants SPEC``: one spec on both plant engines (Pinocchio, MuJoCo), the differences side by side.

The spec runs as written on ``[plant] engine = "pinocchio"`` and on ``"mujoco"`` (the MuJoCo-only keys
``friction``, ``contact``, ``ground`` are dropped from the Pinocchio run, which has no contact model); the table
has the final errors, the settling time, the largest torque, the tracking rms, the base's slip and wheel forces
(MuJoCo) and the clearance when the task reports one, and the largest difference of the two recordings' q at the
same instants. ``python -m mmpc.app.compare_plants [DOCS_PAGE]`` writes the table of every shipped spec into
docs/sim_to_sim.md (between its table markers).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from mmpc.app.experiment import run_spec
from mmpc.app.jsonio import dumps
from mmpc.app.results import RunResult
from mmpc.app.spec import Spec, load_spec
from mmpc.errors import ControllerError, DivergenceError, SpecError, one_line

__all__ = ["ENGINES", "PlantComparison", "add_parser", "compare_or_refused", "compare_plants", "main", "with_engine"]

#: The two engines compared, the reference first.
ENGINES = ("pinocchio", "mujoco")
_MUJOCO_KEYS = ("friction", "contact", "ground")


def with_engine(spec: Spec, engine: str) -> Spec:
    """``spec`` on ``[plant] engine`` = ``engine`` (for the Pinocchio engines, without the MuJoCo-only keys)."""
    table = dict(spec.section("plant"))
    table["engine"] = engine
    plant = dataclasses.replace(spec.plant, engine=engine)
    if engine != "mujoco":
        for name in _MUJOCO_KEYS:
            table.pop(name, None)
        plant = dataclasses.replace(plant, friction=None, contact=None, ground="plane")
    return dataclasses.replace(spec, sections={**spec.sections, "plant": table}, plant=plant)


def _peak(x: Any) -> float | None:
    """max |x| over a number or a (nested) list, None when there is nothing (or only None)."""
    if x is None:
        return None
    values = [abs(float(v)) for v in np.ravel(np.asarray(x, dtype=object)) if v is not None]
    return max(values) if values else None


#: The compared quantities: (label, unit, how to read it from a summary).
ROWS: tuple[tuple[str, str, Any], ...] = (
    ("final error (max |.|)", "rad, m", lambda s: _peak(s["metrics"].get("final_error"))),
    ("end-effector error to N", "m", lambda s: s["metrics"].get("ee_final_error")),
    ("base error to M", "m", lambda s: s["metrics"].get("base_final_error")),
    ("settling time (max)", "s", lambda s: _peak(s["metrics"].get("settling_time"))),
    ("max |tau|", "N m", lambda s: s["metrics"].get("max_abs_tau")),
    ("tracking rms (max)", "rad, m", lambda s: _peak(s["metrics"].get("tracking_rms"))),
    ("base tracking rms (max)", "m", lambda s: _peak(s["metrics"].get("base_tracking_rms"))),
    ("max lateral slip", "m/s", lambda s: _contact(s, "max_lateral_slip", s["metrics"].get("max_lateral_slip"))),
    ("max wheel slip ratio", "-", lambda s: _contact(s, "max_slip_ratio", None)),
    ("min wheel normal force", "N", lambda s: _contact(s, "min_normal_force", None)),
    ("max base tilt", "rad", lambda s: _contact(s, "max_tilt", None)),
    ("min clearance", "m", lambda s: s["metrics"].get("min_clearance")),
    ("min support margin", "m", lambda s: s["metrics"].get("min_support_margin")),
    ("max friction needed", "-", lambda s: s["metrics"].get("max_friction_needed")),
    ("steps touching the ground", "", lambda s: s.get("plant", {}).get("ground_contact_steps")),
    ("done", "", lambda s: s["metrics"].get("done")),
)


def _contact(summary: dict[str, Any], key: str, default: Any) -> Any:
    contact = summary.get("plant", {}).get("wheel_contact")
    return default if contact is None else contact[key]


@dataclass(frozen=True)
class PlantComparison:
    """A spec's runs on both engines: the summaries and the largest q difference at the same instants."""

    spec: str
    summaries: dict[str, dict[str, Any]]
    max_q_difference: float | None  # [rad, m] over the common samples; None if the recordings differ in shape
    q_difference_at: float | None  # [s] where it is largest
    notes: tuple[str, ...]
    #: When MuJoCo runs changed inertias: max |q_mujoco - q| of the Pinocchio plant given the same inertias (the
    #: engines' difference alone) [rad, m]; None otherwise.
    max_q_difference_same_inertias: float | None = None

    def rows(self) -> list[tuple[str, str, Any, Any]]:
        """(label, unit, Pinocchio, MuJoCo) for every quantity one of the runs has (a failed run: its error)."""
        out = []
        failed = {e: s["error"] for e, s in self.summaries.items() if "error" in s}
        if failed:
            out.append(("run", "", *(failed.get(e, "ok") for e in ENGINES)))
        for label, unit, read in ROWS:
            values = [None if e in failed else read(self.summaries[e]) for e in ENGINES]
            if any(v is not None for v in values):
                out.append((label, unit, *values))
        out.append(("max |q_mujoco - q_pinocchio|", "rad, m", 0.0, self.max_q_difference))
        if self.max_q_difference_same_inertias is not None:
            out.append(("  the same, MuJoCo's inertias", "rad, m", 0.0, self.max_q_difference_same_inertias))
        return out

    def as_dict(self) -> dict[str, Any]:
        return {
            "spec": self.spec,
            "rows": [{"quantity": r[0], "unit": r[1], "pinocchio": r[2], "mujoco": r[3]} for r in self.rows()],
            "max_q_difference": self.max_q_difference,
            "max_q_difference_same_inertias": self.max_q_difference_same_inertias,
            "q_difference_at": self.q_difference_at,
            "notes": list(self.notes),
            "mujoco_plant": self.summaries["mujoco"].get("plant"),
        }


def _q_difference(a: RunResult, b: RunResult) -> tuple[float | None, float | None]:
    """The largest |q_b ⊖ q_a| (``pin.difference``: a wheel's angle as an angle, not its cos and sin) at the same
    instants, and when."""
    ra, rb = a.recording, b.recording
    if ra.q.shape != rb.q.shape or not np.array_equal(ra.t, rb.t):
        return None, None
    robot = a.robot
    diff = np.array([np.abs(robot.difference(x, y)).max() for x, y in zip(ra.q, rb.q, strict=True)])
    k = int(np.argmax(diff))
    return float(diff[k]), float(ra.t[k])


def compare_plants(spec: Spec) -> PlantComparison:
    """Run ``spec`` on both engines (:data:`ENGINES`) and compare. A run that fails on one engine (it diverged, the
    controller raised) is part of the comparison: its summary is ``{"error": <the one line>}``."""
    results: dict[str, RunResult | None] = {}
    summaries: dict[str, dict[str, Any]] = {}
    for engine in ENGINES:
        try:
            results[engine] = run_spec(with_engine(spec, engine))
            summaries[engine] = results[engine].summary  # type: ignore[union-attr]
        except (DivergenceError, ControllerError) as exc:
            results[engine] = None
            summaries[engine] = {"error": f"{type(exc).__name__}: {one_line(exc)}"}
    a, b = results["pinocchio"], results["mujoco"]
    dq, at = (None, None) if a is None or b is None else _q_difference(a, b)
    notes = []
    changes = summaries["mujoco"].get("plant", {}).get("inertia_changes") or []
    same = None
    if changes:
        notes.append(
            f"MuJoCo runs {len(changes)} inertia(s) changed to a rigid body's (balanced/bounded): "
            + "; ".join(f"{c['link']} {c['reason']}" for c in changes)
            + "; the last row compares it with the Pinocchio plant given the same inertias (pinocchio_balanced)"
        )
        if b is not None:
            try:
                balanced = run_spec(with_engine(spec, "pinocchio_balanced"))
                same = _q_difference(balanced, b)[0]
            except (DivergenceError, ControllerError) as exc:
                notes.append(f"pinocchio_balanced: {type(exc).__name__}: {one_line(exc)}")
    return PlantComparison(str(spec.path), summaries, dq, at, tuple(notes), same)


def compare_or_refused(path: Path, overrides: tuple[str, ...] = ()) -> PlantComparison:
    """:func:`compare_plants` of the spec at ``path``; for a spec the MuJoCo plant refuses (a base it does not model,
    an omnidirectional one), the Pinocchio run and the refusal as the MuJoCo run's error (the docs table's row)."""
    try:
        return compare_plants(load_spec(path, list(overrides)))
    except SpecError as exc:
        pinocchio = run_spec(with_engine(load_spec(path, list(overrides)), "pinocchio")).summary
        refused = {"error": f"SpecError: {one_line(exc).split(': ', 1)[-1]}"}
        return PlantComparison(str(path), {"pinocchio": pinocchio, "mujoco": refused}, None, None, ())


def _fmt(v: Any) -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return "nan" if math.isnan(v) else f"{v:.4g}"
    return str(v)


def format_table(c: PlantComparison) -> str:
    lines = [f"{'quantity':<30} {'unit':<7} {'pinocchio':>12} {'mujoco':>12}"]
    lines += [f"{label:<30} {unit:<7} {_fmt(p):>12} {_fmt(m):>12}" for label, unit, p, m in c.rows()]
    if c.q_difference_at is not None:
        lines.append(f"{'(largest at t)':<30} {'s':<7} {'':>12} {_fmt(c.q_difference_at):>12}")
    lines += [f"note: {n}" for n in c.notes]
    return "\n".join(lines)


def add_parser(sub: Any, debug: Any) -> None:
    """The ``compare-plants`` subcommand on the CLI's subparsers (``debug`` adds ``--debug``)."""
    p = sub.add_parser("compare-plants", help="run a spec on the Pinocchio and the MuJoCo plant, print the differences")
    p.add_argument("spec", help="experiment spec (TOML file, or the name of a shipped spec)")
    p.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    debug(p)
    p.set_defaults(func=cmd_compare_plants)


def cmd_compare_plants(args: argparse.Namespace) -> int:
    comparison = compare_plants(load_spec(args.spec, args.set))
    print(dumps(comparison.as_dict()) if args.json else format_table(comparison))
    return 0


# --- the docs page's table --------------------------------------------------------------------------------------
START, END = "<!-- compare-plants table: start -->", "<!-- compare-plants table: end -->"
_DOC_ROWS = (
    "run",
    "final error (max |.|)",
    "end-effector error to N",
    "settling time (max)",
    "max |tau|",
    "tracking rms (max)",
    "max lateral slip",
    "max wheel slip ratio",
    "max base tilt",
    "min support margin",
    "steps touching the ground",
    "done",
    "max |q_mujoco - q_pinocchio|",
    "  the same, MuJoCo's inertias",
)


def markdown_table(comparisons: list[PlantComparison]) -> str:
    head = "| spec | quantity | unit | Pinocchio | MuJoCo |\n|---|---|---|---|---|\n"
    body = []
    for c in comparisons:
        name = c.spec if c.spec.endswith(")") else Path(c.spec).stem
        for label, unit, p, m in c.rows():
            if label in _DOC_ROWS:
                cells = (name, label, unit, _fmt(p), _fmt(m))
                body.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
                name = ""
    return head + "\n".join(body) + "\n"


def main(argv: list[str] | None = None) -> int:
    """Write the table of every shipped spec into the page (default docs/sim_to_sim.md of the working folder)."""
    from mmpc.app.resources import shipped_specs, specs_dir

    page = Path(argv[0] if argv else "docs/sim_to_sim.md")
    text = page.read_text()
    if START not in text or END not in text:
        raise SystemExit(f"{page}: the table markers {START} / {END} are missing")
    comparisons = []
    for name in shipped_specs():
        print(f"compare-plants {name}", file=sys.stderr)
        path = specs_dir() / f"{name}.toml"
        c = compare_or_refused(path)
        comparisons.append(c)
        if c.summaries["mujoco"].get("plant", {}).get("ground_contact_steps"):
            # an arm that reaches the ground on MuJoCo: again without it, the comparison of the engines' dynamics
            print(f"compare-plants {name} --set plant.ground='none'", file=sys.stderr)
            again = compare_plants(load_spec(path, ['plant.ground="none"']))
            comparisons.append(dataclasses.replace(again, spec=f"{name} (ground = none)"))
    table = markdown_table(comparisons)
    before, rest = text.split(START, 1)
    after = rest.split(END, 1)[1]
    page.write_text(f"{before}{START}\n{table}{END}{after}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
