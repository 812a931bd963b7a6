"""Thesis chapter 2's tables: Tables 2.2 and 2.3, the sect. 2.4.2 comparison and the sect. 2.6.4 run, each a
:class:`Table` of printed values next to mmpc's (one :class:`Row` per quantity, one value per variant)."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from mmpc import metrics
from mmpc.app.controllers.laws import PredictiveConfig
from mmpc.app.experiment import run_spec
from mmpc.app.reports.chapter2_runs import (
    G_THESIS,
    OMEGA0S,
    RS,
    T22,
    T23,
    TORQUES,
    ZETA,
    chapter2_spec,
    lq_spec,
    mpc_spec,
    run_closed_loop,
    step_values,
    thesis_run,
)
from mmpc.control.gains import horizon_from_natural, settling_time_estimate
from mmpc.errors import MmpcError

__all__ = [
    "STEP_KEYS",
    "Block",
    "Row",
    "Table",
    "chapter2_tables",
    "comparison_2_4_2",
    "roots_rho",
    "table_2_2",
    "table_2_3",
    "three_dof_2_6_4",
    "truncates_to",
]


@dataclass(frozen=True)
class Row:
    """One quantity: the printed value (or None) and one value per variant (None: not applicable)."""

    quantity: str
    thesis: str | None
    values: tuple[float | None, ...]


@dataclass(frozen=True)
class Block:
    """One thesis column (an ω0, an R, a controller)."""

    label: str
    rows: tuple[Row, ...]


@dataclass(frozen=True)
class Table:
    """One thesis table: its columns (blocks), the variants compared, and the thesis's claims checked."""

    title: str
    variants: tuple[str, ...]
    blocks: tuple[Block, ...]
    checks: tuple[tuple[str, bool], ...] = ()


def truncates_to(value: float | None, printed: str) -> bool:
    """True when ``value`` truncated (toward zero) to the digits of ``printed`` gives ``printed``."""
    if value is None or not math.isfinite(value):
        return False
    mantissa, _, exp = printed.lower().partition("e")
    scale = 10.0 ** int(exp) if exp else 1.0
    decimals = len(mantissa.partition(".")[2])
    x = value / scale * 10**decimals
    return math.trunc(x + math.copysign(1e-9, x)) == round(float(mantissa) * 10**decimals)


Column = dict[str, float | None]  # one variant's values by quantity


def _rows(printed: Mapping[str, str | None], columns: list[Column], keys: list[str]) -> tuple[Row, ...]:
    return tuple(Row(k, printed.get(k), tuple(c.get(k) for c in columns)) for k in keys)


def _num(col: Column, key: str) -> float:
    """A value every run has (torque extrema, overshoot, energy)."""
    value = col[key]
    if value is None:
        raise MmpcError(f"chapter 2: the run has no {key}")
    return value


def _time(col: Column, key: str) -> float:
    """A settling time [s]; inf when the run has not settled."""
    value = col[key]
    return math.inf if value is None else value


STEP_KEYS = ["kp", "kd", *TORQUES, "t1", "t2", "D1", "D2"]


def _printed_step(values: tuple[str, ...]) -> dict[str, str | None]:
    tau, t, d = values[:4], values[4], values[5]
    return {**dict(zip(TORQUES, tau, strict=True)), "t1": t, "t2": t, "D1": d, "D2": d}


def roots_rho(omega0: float, normalized: bool) -> float:
    """ρ (eq. 2.43) from numpy.roots of eq. 2.44 corrected, in x = ω0 h (normalized) or in h: the round-off."""
    if normalized:
        h = np.roots([1.0, -4 * ZETA, 2.0]).real.min() / omega0
    else:
        h = np.roots([omega0**2, -4 * ZETA * omega0, 2.0]).real.min()
    return float((2 - (omega0 * h) ** 2) / (4 * omega0**2))


def table_2_2(omega0s: tuple[float, ...] = OMEGA0S) -> Table:
    """Table 2.2: predictive law, velocity cost, ζ = √2/2, ω0 ∈ {1, 4, 8, 9}."""
    blocks = []
    for w in omega0s:
        p, hz = T22[w], horizon_from_natural(w, ZETA, "velocity")
        ours, g10, solver = run_closed_loop(mpc_spec(w)), thesis_run("2.2", w, False), thesis_run("2.2", w)
        runs, defs = (ours, ours, g10, solver), ("mmpc", "thesis", "thesis", "thesis-interp")
        cols = [step_values(run, d) | {"kp": run.kp, "kd": run.kd} for run, d in zip(runs, defs, strict=True)]
        for c in cols[:2]:
            c.update(h=hz.h, rho=hz.rho)
        for c in cols[2:]:
            c.update(h=round(hz.h, 4), rho=float(p[1]), rho_roots_x=roots_rho(w, True))
            c.update(rho_roots_h=roots_rho(w, False))
        printed = {"h": p[0], "rho": p[1], "rho_roots_x": p[1], "rho_roots_h": p[1], **_printed_step(p[2:])}
        if w == 4.0:
            printed.update(kp="15.99", kd="5.65")  # sect. 2.3.3
        keys = ["h", "rho", "rho_roots_x", "rho_roots_h", *STEP_KEYS]
        blocks.append(Block(f"omega0 = {w:g} rad/s", _rows(printed, cols, keys)))
    return Table("Table 2.2 (MPC, velocity cost)", ("mmpc", "thesis def", "g=10", "solver"), tuple(blocks))


def table_2_3(rs: tuple[float, ...] = RS) -> Table:
    """Table 2.3: LQ (eq. 2.53), R ∈ {1, 1/100, 1/150, 1/200}; also Q = I and start/goal swapped."""
    blocks, checks = [], []
    for r in rs:
        ours, swapped = run_closed_loop(lq_spec(r)), run_closed_loop(lq_spec(r, swapped=True))
        q_eye = run_closed_loop(lq_spec(r, q_vel=1.0, duration=max(12 * r**0.25, 6.0)))
        runs = (ours, ours, swapped, q_eye, thesis_run("2.3", r, False), thesis_run("2.3", r))
        defs = ("mmpc", "thesis", "thesis", "thesis", "thesis", "thesis-interp")
        cols = [step_values(run, d) | {"kp": run.kp, "kd": run.kd} for run, d in zip(runs, defs, strict=True)]
        printed = _printed_step(T23[r])
        if r == 1 / 150:
            printed.update(kp="12.24", kd="4.94")  # sect. 2.4.2
        label = "R = 1" if r == 1 else f"R = 1/{round(1 / r)}"
        blocks.append(Block(label, _rows(printed, cols, STEP_KEYS)))
        pairs = (("tau1_min", "tau1_max"), ("tau1_max", "tau1_min"), ("tau2_min", "tau2_max"), ("tau2_max", "tau2_min"))
        negated = all(math.isclose(_num(cols[2], a), -_num(cols[0], b), rel_tol=1e-9, abs_tol=1e-9) for a, b in pairs)
        checks.append((f"{label}: swapped torques are the negated unswapped ones", negated))
    variants = ("mmpc", "thesis def", "swapped", "Q = I", "g=10", "solver")
    return Table("Table 2.3 (LQ, Q = diag(1, 0))", variants, tuple(blocks), tuple(checks))


def comparison_2_4_2(window: float = 5.0) -> Table:
    """Sect. 2.4.2: MPC h = 0.1961, ρ = 0.0312 vs LQ R = 1/150, with our PID baseline (gains are ours)."""
    specs = ("thesis_2dof_mpc_97nm.toml", "thesis_2dof_lq.toml", "thesis_2dof_pid.toml")
    runs = [run_closed_loop(chapter2_spec(s, [])) for s in specs]
    g10 = [run_closed_loop(chapter2_spec(s, [f"task.duration={window}"]), G_THESIS) for s in specs[:2]]
    cols = []
    for i, run in enumerate(runs):
        ours, thesis = step_values(run, "mmpc"), step_values(run, "thesis")
        col: dict[str, float | None] = {"kp": run.kp, "kd": run.kd}
        col["max_abs_tau"] = float(np.abs(run.tau).max())
        col["max_abs_tau_g10"] = float(np.abs(g10[i].tau).max()) if i < 2 else None
        col.update(t1=ours["t1"], t2=ours["t2"], t1_rad=thesis["t1"], t2_rad=thesis["t2"])
        col.update(D1=ours["D1"], D2=ours["D2"], D1_rad=thesis["D1"], D2_rad=thesis["D2"])
        keep = run.t <= window + 1e-12
        col["energy"] = metrics.energy(run.t[keep], run.tau[keep])  # ∫ τᵀτ dt over [0, window]
        cols.append(col)
    keys = ["kp", "kd", "max_abs_tau", "max_abs_tau_g10", "t1", "t2", "t1_rad", "t2_rad"]
    keys += ["D1", "D2", "D1_rad", "D2_rad", "energy"]
    printed = [{"kp": "12.25", "kd": "6.30", "max_abs_tau": "97", "max_abs_tau_g10": "97"}]
    printed.append({"kp": "12.24", "kd": "4.94", "max_abs_tau": "97", "max_abs_tau_g10": "97"})
    printed.append({})
    labels = ("MPC h=0.1961 rho=0.0312", "LQ R=1/150", "PID (our gains)")
    blocks = tuple(Block(lab, _rows(p, [c], keys)) for lab, p, c in zip(labels, printed, cols, strict=True))
    mpc, lq, pid = cols
    checks = (
        ("max|tau| ~ 97 N m, MPC and LQ (within 1 N m)", all(abs(_num(c, "max_abs_tau") - 97) < 1 for c in cols[:2])),
        (
            "MPC overshoot < 0.01 rad ('without overshooting')",
            max(_num(mpc, "D1_rad"), _num(mpc, "D2_rad")) / 100 < 0.01,
        ),
        (
            "MPC overshoot < LQ overshoot",
            max(_num(mpc, "D1"), _num(mpc, "D2")) < min(_num(lq, "D1"), _num(lq, "D2")),
        ),
        (
            f"MPC energy < LQ energy (0-{window:g} s, 'energy consumption lower')",
            _num(mpc, "energy") < _num(lq, "energy"),
        ),
        (
            "MPC and LQ settle faster than PID (0.05 rad band)",
            max(_time(mpc, "t1_rad"), _time(lq, "t1_rad")) < _time(pid, "t1_rad"),
        ),
    )
    return Table(f"Sect. 2.4.2 comparison (energy over 0-{window:g} s)", ("mmpc",), blocks, checks)


def three_dof_2_6_4() -> Table:
    """Sect. 2.6.4: 3-DOF arm, effort cost, ω0 = 2.79, ζ = 0.999/√2: T(±5 %) ≤ 1.7 s and |τ| ≤ 100 N m?"""
    spec = chapter2_spec("thesis_3dof_mpc.toml", [])
    law = spec.controller.config
    if not isinstance(law, PredictiveConfig) or law.omega0 is None or isinstance(law.omega0, tuple):
        raise spec.error("controller", "omega0", "the sect. 2.6.4 run needs one omega0 and zeta")
    res = run_spec(spec)
    m, c = res.summary["metrics"], res.summary["controller"]
    rad = metrics.settling_time(res.recording.t, res.recording.q, res.summary["task"]["q_goal"], 0.05, "absolute")
    col: dict[str, float | None] = {"h": c["h"][0], "rho": c["rho"][0], "kp": c["kp"][0], "kd": c["kd"][0]}
    col["T_eq_2_93"] = settling_time_estimate(law.omega0, law.zeta)
    for j in range(3):
        col[f"t{j + 1}"], col[f"t{j + 1}_rad"] = m["settling_time"][j], rad[j]
        col[f"tau{j + 1}_min"], col[f"tau{j + 1}_max"] = m["tau_min"][j], m["tau_max"][j]
    col["max_abs_tau"] = m["max_abs_tau"]
    printed = {"h": "0.5064", "rho": "6.5021e-5", "kp": "7.78", "kd": "3.94", "T_eq_2_93": "1.7"}
    keys = list(col)
    checks = (
        ("settling <= 1.7 s, band 5 % of the step", all(x is not None and x <= 1.7 for x in m["settling_time"])),
        ("settling <= 1.7 s, band 0.05 rad (Tables 2.2/2.3)", all(x is not None and x <= 1.7 for x in rad)),
        ("|tau| <= 100 N m", m["max_abs_tau"] <= 100.0),
    )
    block = Block(f"omega0 = {law.omega0:g} rad/s", _rows(printed, [col], keys))
    return Table("Sect. 2.6.4 (3-DOF arm)", ("mmpc",), (block,), checks)


def chapter2_tables(
    omega0s: tuple[float, ...] = OMEGA0S, rs: tuple[float, ...] = RS, extras: bool = True
) -> list[Table]:
    """All chapter 2 tables; ``omega0s``/``rs`` select columns, ``extras`` adds sect. 2.4.2 and 2.6.4."""
    for w in omega0s:
        if w not in T22:
            raise MmpcError(f"omega0 = {w} is not a column of Table 2.2 (one of {list(T22)})")
    for r in rs:
        if r not in T23:
            raise MmpcError(f"R = {r} is not a column of Table 2.3 (one of {list(T23)})")
    tables = [table_2_2(omega0s), table_2_3(rs)]
    return [*tables, comparison_2_4_2(), three_dof_2_6_4()] if extras else tables
