r"""Thesis chapter 2 next to mmpc: Tables 2.2 and 2.3, the sect. 2.4.2 comparison, the sect. 2.6.4 run.

Every column is a nonlinear closed loop on ``urdf/planar_2dof.urdf`` (computed torque, eq. 2.28, with the
predictive law eq. 2.38 or the LQ law eq. 2.53) started from the spec files in ``controllers/``. Values:

* ``mmpc``: the spec as it is (g = 9.81 m/s², exact h = √2/ω0, RK4 1 ms), metrics as mmpc defines them:
  settling into ±5 % of the step, overshoot in % of the step (:mod:`mmpc.metrics`);
* ``thesis def``: the same run, metrics as the thesis apparently computed them (docs/errata.md, "Chapter 2
  tables"): band ±0.05 rad, D(%) = 100 × overshoot in rad;
* ``swapped`` / ``Q = I`` (Table 2.3): start and goal exchanged / the stated Q = I (q_vel = 1), thesis defs;
* ``g=10``: the thesis's constants, found here: g = 10 m/s², h typed in with 4 decimals (Table 2.2),
  Table 2.3 with start and goal swapped; RK4 0.1 ms (close to continuous), thesis defs;
* ``solver``: the same constants integrated like Simulink's ode45 (:func:`simulink_ode45`: Dormand–Prince,
  RelTol = 1e-6, AbsTol "auto", max step = stop time/50, stop time 10 s, 3 s for R = 1/150); extrema over
  the solver's output points, settling by linear interpolation of the last exit from ±0.05 rad.

A value that truncates to the printed digits (the thesis truncates: docs/errata.md) is marked ``=``.
"""

from __future__ import annotations

import json
import re

from mmpc.app.reports.chapter2_runs import OMEGA0S, RS
from mmpc.app.reports.chapter2_tables import Table, chapter2_tables, truncates_to

__all__ = ["LEGEND", "chapter2_report", "format_table", "table_json"]


def _cell(value: float | None, printed: str | None) -> str:
    if value is None:
        return "-"
    text = f"{value:.4g}" if value != 0 and (abs(value) < 1e-3 or abs(value) >= 1e5) else f"{value:.4f}"
    return text + ("=" if printed is not None and truncates_to(value, printed) else "")


def format_table(table: Table) -> str:
    head = ["quantity", "thesis", *table.variants]
    lines = [table.title, "=" * len(table.title)]
    for block in table.blocks:
        body = [[r.quantity, r.thesis or "-", *(_cell(v, r.thesis) for v in r.values)] for r in block.rows]
        widths = [max(len(x) for x in col) for col in zip(head, *body, strict=True)]
        lines += ["", block.label, "  ".join(h.rjust(w) for h, w in zip(head, widths, strict=True))]
        lines += ["  ".join(x.rjust(w) for x, w in zip(row, widths, strict=True)) for row in body]
    lines += [""] + [f"check: {'yes' if ok else 'NO '}  {text}" for text, ok in table.checks]
    return "\n".join(lines)


def table_json(table: Table) -> dict:
    blocks = {}
    for b in table.blocks:
        blocks[b.label] = {
            r.quantity: {
                "thesis": None if r.thesis is None else float(r.thesis),
                **dict(zip(table.variants, r.values, strict=True)),
                "agrees": [r.thesis is not None and truncates_to(v, r.thesis) for v in r.values],
            }
            for r in b.rows
        }
    return {"title": table.title, "variants": list(table.variants), "columns": blocks, "checks": dict(table.checks)}


LEGEND = re.sub(
    r":\w+:`([^`]*)`|``([^`]*)``", lambda m: m.group(1) or m.group(2), __doc__.split("Values:", 1)[1].strip()
)


def chapter2_report(
    json_output: bool = False,
    omega0s: tuple[float, ...] = OMEGA0S,
    rs: tuple[float, ...] = RS,
    extras: bool = True,
) -> str:
    """The chapter 2 report: plain-text tables (or one JSON object with the same numbers)."""
    tables = chapter2_tables(omega0s, rs, extras)
    if json_output:
        return json.dumps({"chapter": "chapter2", "tables": [table_json(t) for t in tables]})
    return "\n\n".join(["mmpc reproduce chapter2", LEGEND, *(format_table(t) for t in tables)])
