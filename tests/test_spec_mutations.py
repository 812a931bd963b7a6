"""Property test: every shipped spec, mutated (a key's type or value, a missing or an extra key, a missing or an
unknown section), either runs or fails with one ``mmpc: error:`` line (an :class:`~mmpc.errors.MmpcError`) —
never another exception, never a traceback.

Runs through ``mmpc.app.cli.main``; durations are cut to 50 ms (unless the mutation is the duration itself)
and mutated numbers come from a small set of edge values (0, negatives, NaN, inf, huge, tiny, wrong types), so
the whole test takes a few seconds.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import tomllib
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mmpc.app.cli import main

ROOT = Path(__file__).resolve().parents[1]
SPECS = {p.stem: tomllib.loads(p.read_text()) for p in sorted((ROOT / "controllers").glob("*.toml"))}
SHORT = 0.05  # [s]

EDGE_VALUES = st.one_of(
    st.sampled_from([0, -1, 1, 3, 10**30, 0.0, -1.0, 1e-3, 0.5, 2.0, 1e300, math.nan, math.inf, -math.inf]),
    st.sampled_from(["", "rk4", "planar", "up", "dls", "fl-pd", "x:Y", "urdf/none.urdf"]),
    st.booleans(),
    st.lists(st.sampled_from([0.0, 1.0, -2.0, math.nan, "a"]), max_size=4),
    st.sampled_from([{}, {"gain": 1.0}, {"horizon": "x"}]),
)


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{json.dumps(k)} = {_toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(v)


def to_toml(data: dict[str, Any]) -> str:
    lines = []
    for section, table in data.items():
        if not isinstance(table, dict):
            lines.append(f"{section} = {_toml_value(table)}")
            continue
        lines.append(f"[{section}]")
        lines += [f"{json.dumps(k)} = {_toml_value(v)}" for k, v in table.items()]
    return "\n".join(lines) + "\n"


@st.composite
def mutated_specs(draw: st.DrawFn) -> tuple[str, dict[str, Any], str]:
    name = draw(st.sampled_from(sorted(SPECS)))
    data = json.loads(json.dumps(SPECS[name]))  # a deep copy (the shipped specs hold no NaN)
    sections = sorted(data)
    kind = draw(st.sampled_from(["value", "missing_key", "extra_key", "missing_section", "extra_section"]))
    section = draw(st.sampled_from(sections))
    keys = sorted(data[section])
    what = f"{name}: {kind} [{section}]"
    if kind == "value" and keys:
        key = draw(st.sampled_from(keys))
        data[section][key] = draw(EDGE_VALUES)
        what += f" {key} = {data[section][key]!r}"
    elif kind == "missing_key" and keys:
        key = draw(st.sampled_from(keys))
        del data[section][key]
        what += f" {key}"
    elif kind == "extra_key":
        key = draw(st.sampled_from(["colour", "dt", "elbow", "params", "offset", "q_wrist", "kind"]))
        data[section][key] = draw(EDGE_VALUES)
        what += f" {key} = {data[section][key]!r}"
    elif kind == "missing_section":
        del data[section]
    else:
        data[draw(st.sampled_from(["simulation", "plant", "base_controller", "metrics"]))] = {"band": 0.1}
    task = data.get("task")
    if isinstance(task, dict):
        d = task.get("duration")
        if isinstance(d, int | float) and not isinstance(d, bool) and (math.isnan(d) or d > SHORT):
            task["duration"] = SHORT
    return name, data, what


@pytest.fixture(scope="module")
def workspace(tmp_path_factory: pytest.TempPathFactory) -> Path:
    ws = tmp_path_factory.mktemp("mutations")
    (ws / "urdf").symlink_to(ROOT / "urdf")
    (ws / "controllers").mkdir()
    return ws


def test_every_shipped_spec_is_covered():
    kinds = {s.get("task", {}).get("kind", "joint") for s in SPECS.values()}
    assert len(SPECS) >= 15 and kinds == {"joint", "base", "mobile_manipulator"}


def test_mutated_specs_run_or_fail_with_one_line(workspace: Path) -> None:
    outcomes: dict[str, int] = {}

    @settings(max_examples=45, deadline=None, suppress_health_check=[HealthCheck.too_slow], database=None)
    @given(mutated_specs())
    def check(case: tuple[str, dict[str, Any], str]) -> None:
        name, data, what = case
        path = workspace / "controllers" / f"{name}.toml"
        path.write_text(to_toml(data))
        out, err = io.StringIO(), io.StringIO()
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = main(["run", str(path), "--json"])  # any other exception escapes and fails the test
        stderr = err.getvalue()
        assert "Traceback" not in stderr, what
        if code == 0:
            assert json.loads(out.getvalue())["metrics"]["done"] in (True, False), what
            # warnings only, one line each (task not done, the model's inertias, URDF effort limits)
            assert all(line.startswith("mmpc: warning: ") for line in stderr.splitlines()), (what, stderr)
        else:
            assert code == 2 and out.getvalue() == "", what
            errors = [line for line in stderr.splitlines() if not line.startswith("mmpc: warning: ")]
            assert len(errors) == 1 and errors[0].startswith("mmpc: error: ") and stderr.endswith("\n"), (what, stderr)
        outcomes[str(code)] = outcomes.get(str(code), 0) + 1

    check()
    assert set(outcomes) == {"0", "2"}, outcomes  # both kinds of outcome were exercised
