"""Experiment specs: TOML → validated, typed sections.

A spec has the sections ``[robot]``, ``[task]``, ``[controller]``, ``[sim]``, and optionally ``[metrics]``,
``[plant]`` (model mismatch) and ``[base_controller]`` (the base's law in a mobile-manipulator task). The key
names are public interface (docs/specs.md is generated from :data:`SCHEMA`). Every problem is reported as
one :class:`~mmpc.errors.SpecError` line naming the file, the key and the cause. ``--set`` overrides are
TOML literals applied before validation, so an unknown key given with ``--set`` fails like one in the file.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mmpc.app.resources import find_spec
from mmpc.errors import SpecError

Check = Callable[[Any], str | None]  # returns the cause when the value is bad


@dataclass(frozen=True)
class Field:
    """One key of a section: accepted types, whether it is required, what it means."""

    types: tuple[type, ...]
    doc: str
    required: bool = False
    check: Check | None = None
    length_of: str | None = None  # for vectors: "nv", "nq", "n_arm", or None
    kinds: tuple[str, ...] | None = None  # the kinds that read the key (None: all); enforced for [task] only


def _positive(v: Any) -> str | None:
    values = v if isinstance(v, list) else [v]
    for x in values:
        if not math.isfinite(x) or x <= 0:
            return f"must be > 0 (got {x})"
    return None


def _nonneg(v: Any) -> str | None:
    values = v if isinstance(v, list) else [v]
    for x in values:
        if not math.isfinite(x) or x < 0:
            return f"must be >= 0 (got {x})"
    return None


def _finite_vector(v: Any) -> str | None:
    for x in v:
        if not math.isfinite(x):
            return f"contains {x}: NaN and inf are not allowed"
    return None


def _finite_vector_or_number(v: Any) -> str | None:
    return _finite_vector(v if isinstance(v, list) else [v])


def _one_of(*options: str) -> Check:
    def check(v: Any) -> str | None:
        return None if v in options else f"must be one of {', '.join(map(repr, options))} (got {v!r})"

    return check


NUM = (int, float)
VEC = (list,)
NUM_OR_VEC = (int, float, list)

SCHEMA: dict[str, dict[str, Field]] = {
    "robot": {
        "urdf": Field((str,), "URDF path, relative to the spec file (or `name`)"),
        "name": Field((str,), "example-robot-data name: `ur5`, `panda`, `tiago_no_hand`, ... (or `urdf`)"),
        "root_joint": Field((str,), "`planar` for a mobile base (x, y, yaw), `planar_se2`, `freeflyer`"),
        "ee_frame": Field((str,), "end-effector frame (default: `ee` or the robot's tool frame)"),
        "gravity": Field(
            NUM, "gravity magnitude [m/s²] along −z (default 9.81; the thesis's tables used 10)", check=_nonneg
        ),
        "wheel_radius": Field(
            NUM, "driving-wheel radius [m] when the URDF has no cylinder wheel visual (TIAGo)", check=_positive
        ),
    },
    "task": {
        "kind": Field(
            (str,),
            "`joint` (default), `base` or `mobile_manipulator`",
            check=_one_of("joint", "base", "mobile_manipulator"),
        ),
        "duration": Field(NUM, "simulated time [s]", required=True, check=_positive),
        "q0": Field(VEC, "joint task: initial configuration (nq values) [rad]", check=_finite_vector, kinds=("joint",)),
        "v0": Field(VEC, "joint task: initial velocity (nv values) [rad/s]", check=_finite_vector, kinds=("joint",)),
        "q_goal": Field(
            VEC, "joint task: goal configuration (nq values) [rad]", check=_finite_vector, kinds=("joint",)
        ),
        "reference": Field(
            (str,),
            "`step` (default), `ruckig` (jerk-limited, time-optimal) or `line`",
            check=_one_of("step", "ruckig", "line"),
        ),
        "v_max": Field(NUM_OR_VEC, "ruckig reference: velocity limit [rad/s or m/s]", check=_positive),
        "a_max": Field(NUM_OR_VEC, "ruckig reference: acceleration limit", check=_positive),
        "j_max": Field(NUM_OR_VEC, "ruckig reference: jerk limit", check=_positive),
        "p_start": Field(VEC, "base task: start of the point C path [x, y] [m]", check=_finite_vector, kinds=("base",)),
        "p_goal": Field(VEC, "base task: end of the point C path [x, y] [m]", check=_finite_vector, kinds=("base",)),
        "travel_time": Field(
            NUM,
            "base and mobile-manipulator tasks: time to travel the line [s]",
            check=_positive,
            kinds=("base", "mobile_manipulator"),
        ),
        "theta0": Field(
            NUM,
            "base task: initial heading [rad] (default: along the path)",
            check=_finite_vector_or_number,
            kinds=("base",),
        ),
        "base_start": Field(
            VEC, "mobile manipulator: base start A [x, y] [m]", check=_finite_vector, kinds=("mobile_manipulator",)
        ),
        "target": Field(
            VEC,
            "mobile manipulator: end-effector target N [x, y, z] [m]",
            check=_finite_vector,
            kinds=("mobile_manipulator",),
        ),
        "q0_arm": Field(
            VEC, "mobile manipulator: arm initial posture [rad]", check=_finite_vector, kinds=("mobile_manipulator",)
        ),
        "q_wrist": Field(
            VEC,
            "mobile manipulator: wrist set-points [rad] (thesis section 4.6)",
            check=_finite_vector,
            kinds=("mobile_manipulator",),
        ),
        "elbow": Field(
            (str,),
            "mobile manipulator: IK branch `up` or `down`",
            check=_one_of("up", "down"),
            kinds=("mobile_manipulator",),
        ),
        "mode": Field(
            (str,),
            "mobile manipulator: `two_phase` (thesis) or `whole_body`",
            check=_one_of("two_phase", "whole_body"),
            kinds=("mobile_manipulator",),
        ),
        "ik": Field(
            (str,),
            "mobile manipulator: `analytic` (thesis arm) or `dls` (any URDF arm)",
            check=_one_of("analytic", "dls"),
            kinds=("mobile_manipulator",),
        ),
        "arm_joints": Field(
            VEC, "mobile manipulator: names of the arm joints to control (default: all)", kinds=("mobile_manipulator",)
        ),
        "standoff_radius": Field(
            NUM,
            "mobile manipulator: distance R of M from N's ground point [m] (default (L2 + L3)/2, eq. 4.13)",
            check=_positive,
            kinds=("mobile_manipulator",),
        ),
        "position_tolerance": Field(
            NUM, "switch: base position tolerance [m]", check=_positive, kinds=("mobile_manipulator",)
        ),
        "speed_tolerance": Field(
            NUM, "switch: base speed tolerance [m/s]", check=_positive, kinds=("mobile_manipulator",)
        ),
        "dwell": Field(
            NUM, "switch: time the base must stay within tolerance [s]", check=_nonneg, kinds=("mobile_manipulator",)
        ),
    },
    "controller": {
        "kind": Field(
            (str,), "`fl-mpc`, `fl-lq`, `fl-pd`, `pid`, `fl-cmpc`, or `package.module:ClassName`", required=True
        ),
        "cost": Field(
            (str,),
            "predictive cost: `velocity` (eq. 2.34) or `effort` (eq. 2.81)",
            check=_one_of("velocity", "effort"),
            kinds=("fl-mpc", "fl-cmpc"),
        ),
        "effort_on": Field(
            (str,),
            "effort cost penalises `tracking` (a_cmd − ÿ_ref, default) or `absolute` a_cmd",
            check=_one_of("tracking", "absolute"),
            kinds=("fl-mpc", "fl-cmpc"),
        ),
        "omega0": Field(
            NUM_OR_VEC, "natural frequency [rad/s] (with `zeta`)", check=_positive, kinds=("fl-mpc", "fl-cmpc")
        ),
        "zeta": Field(NUM_OR_VEC, "damping ratio (with `omega0`)", check=_positive, kinds=("fl-mpc", "fl-cmpc")),
        "h": Field(NUM_OR_VEC, "prediction horizon [s] (with `rho`)", kinds=("fl-mpc", "fl-cmpc")),
        "rho": Field(NUM_OR_VEC, "weight factor (with `h`)", kinds=("fl-mpc", "fl-cmpc")),
        "kp": Field(
            NUM_OR_VEC, "proportional gain(s) [1/s²] (PID: N m/rad)", kinds=("fl-mpc", "fl-cmpc", "fl-pd", "pid")
        ),
        "kd": Field(
            NUM_OR_VEC, "derivative gain(s) [1/s] (PID: N m s/rad)", kinds=("fl-mpc", "fl-cmpc", "fl-pd", "pid")
        ),
        "ki": Field(NUM_OR_VEC, "PID integral gain(s) [N m/(rad s)]", check=_nonneg, kinds=("pid",)),
        "r": Field(NUM_OR_VEC, "LQ input weight R (eq. 2.49)", check=_positive, kinds=("fl-lq",)),
        "q_pos": Field(NUM_OR_VEC, "LQ state weight on the error (default 1)", check=_positive, kinds=("fl-lq",)),
        "q_vel": Field(
            NUM_OR_VEC,
            "LQ state weight on the error rate (default 0, as the thesis's gains)",
            check=_nonneg,
            kinds=("fl-lq",),
        ),
        "offset": Field(VEC, "base: point C offset [x_c^a, y_c^a] in the base frame [m]", check=_finite_vector),
        "horizon_steps": Field(
            (int,), "fl-cmpc: number of prediction steps (default 20)", check=_positive, kinds=("fl-cmpc",)
        ),
        "params": Field(
            (dict,),
            "custom controller: keyword arguments of its constructor; fl-cmpc: reference, "
            "torque_margin, step_period, blocks, solver; base fl-cmpc: step_period, blocks, solver, wheel_speed_max "
            "(docs/beyond.md)",
            kinds=("fl-cmpc", "custom"),
        ),
        "model": Field(
            (str,),
            "mobile manipulator: the controllers' model, `decoupled` (thesis) or `coupled`",
            check=_one_of("decoupled", "coupled"),
        ),
        "model_urdf": Field(
            (str,),
            "mobile manipulator, [base_controller]: URDF of the bare base the decoupled "
            "base controller uses (default: the robot with its arm locked)",
        ),
    },
    "sim": {
        "dt": Field(NUM, "integration step [s]", check=_positive),
        "integrator": Field((str,), "`rk4` or `semi_implicit_euler`", check=_one_of("rk4", "semi_implicit_euler")),
        "control_period": Field(NUM, "controller period [s], a multiple of dt", check=_positive),
        "tau_limit": Field(NUM_OR_VEC, "torque saturation [N m] (scalar or per actuator)", check=_positive),
        "delay_steps": Field((int,), "actuation delay in control periods", check=_nonneg),
        "noise_std": Field(NUM, "encoder noise standard deviation [rad]", check=_nonneg),
        "noise_seed": Field((int,), "seed of the encoder noise", check=_nonneg),
        "record_every": Field((int,), "keep one sample every N steps", check=_positive),
    },
    "metrics": {
        "band": Field(NUM, "settling band (fraction of the step, or rad/m when absolute)", check=_positive),
        "band_mode": Field((str,), "`relative` or `absolute`", check=_one_of("relative", "absolute")),
    },
    "plant": {
        "payload": Field(NUM, "unknown payload at the end effector [kg] (controller/plant mismatch)", check=_nonneg),
        "inertia_scale": Field(NUM_OR_VEC, "plant mass/inertia scale per body (mismatch)", check=_positive),
    },
}
REQUIRED_SECTIONS = ("robot", "task", "controller")
# the base controller of a mobile-manipulator task takes the same keys as [controller]
SCHEMA["base_controller"] = SCHEMA["controller"]


@dataclass(frozen=True)
class Spec:
    """A validated spec: one plain dict per section, and where it came from."""

    path: Path
    sections: dict[str, dict[str, Any]]

    def section(self, name: str) -> dict[str, Any]:
        return self.sections.get(name, {})

    def where(self, section: str, key: str | None = None) -> str:
        return f"{self.path}: [{section}]" + (f" {key}" if key else "")

    def error(self, section: str, key: str | None, cause: str) -> SpecError:
        return SpecError(f"{self.where(section, key)}: {cause}")

    def resolve(self, relative: str) -> Path:
        """A path in the spec, relative to the spec file's folder."""
        p = Path(relative)
        return p if p.is_absolute() else (self.path.parent / p)


def _type_name(types: tuple[type, ...]) -> str:
    names = {int: "integer", float: "number", str: "string", list: "array", dict: "table", bool: "boolean"}
    return " or ".join(dict.fromkeys(names[t] for t in types))


def parse_override(text: str) -> tuple[str, str, Any]:
    """``section.key=value`` (value a TOML literal) → (section, key, value)."""
    if "=" not in text:
        raise SpecError(f"--set {text!r}: expected section.key=value")
    dotted, literal = text.split("=", 1)
    parts = dotted.strip().split(".")
    if len(parts) != 2 or not all(parts):
        raise SpecError(f"--set {text!r}: the key must be section.key (e.g. controller.omega0)")
    try:
        value = tomllib.loads(f"v = {literal.strip()}")["v"]
    except tomllib.TOMLDecodeError as exc:
        raise SpecError(f'--set {text!r}: the value is not a TOML literal ({exc}); quote strings: "rk4"') from None
    return parts[0], parts[1], value


def _check_value(path: Path, section: str, key: str, field: Field, value: Any) -> Any:
    where = f"{path}: [{section}] {key}"
    if isinstance(value, bool) or not isinstance(value, field.types):
        raise SpecError(f"{where}: expected {_type_name(field.types)}, got {type(value).__name__} {value!r}")
    if isinstance(value, int) and not -(2**63) <= value < 2**63:
        raise SpecError(f"{where}: integer {value} is out of range")
    if isinstance(value, int) and float in field.types and int in field.types:
        value = float(value)
    if isinstance(value, list):
        if key == "arm_joints":
            if not all(isinstance(x, str) for x in value):
                raise SpecError(f"{where}: expected an array of joint names, got {value!r}")
        elif all(isinstance(x, int | float) and not isinstance(x, bool) for x in value):
            if any(isinstance(x, int) and not -(2**63) <= x < 2**63 for x in value):
                raise SpecError(f"{where}: an integer of {value!r} is out of range")
            value = [float(x) for x in value]
        else:
            raise SpecError(f"{where}: expected an array of numbers, got {value!r}")
    if field.check is not None:
        cause = field.check(value)
        if cause:
            raise SpecError(f"{where}: {cause}")
    return value


def validate(path: Path, data: dict[str, Any]) -> Spec:
    """Check sections, keys, types and domains; return the :class:`Spec`."""
    for section in data:
        if section not in SCHEMA:
            raise SpecError(f"{path}: unknown section [{section}] (known: {', '.join(SCHEMA)})")
    for section in REQUIRED_SECTIONS:
        if section not in data:
            raise SpecError(f"{path}: missing section [{section}]")
    sections: dict[str, dict[str, Any]] = {}
    for section, table in data.items():
        if not isinstance(table, dict):
            raise SpecError(f"{path}: [{section}] must be a table, got {type(table).__name__}")
        fields = SCHEMA[section]
        out: dict[str, Any] = {}
        for key, value in table.items():
            if key not in fields:
                raise SpecError(f"{path}: [{section}] unknown key '{key}' (known: {', '.join(fields)})")
            out[key] = _check_value(path, section, key, fields[key], value)
        for key, field in fields.items():
            if field.required and key not in out:
                raise SpecError(f"{path}: [{section}] missing key '{key}' ({field.doc})")
        sections[section] = out
    _check_kind_keys(path, "task", sections["task"], sections["task"].get("kind", "joint"))
    robot = sections["robot"]
    if ("urdf" in robot) == ("name" in robot):
        raise SpecError(f"{path}: [robot] needs exactly one of 'urdf' or 'name'")
    for name in ("controller", "base_controller"):
        if name in sections:
            _check_gain_choice(path, name, sections[name])
    return Spec(path=path, sections=sections)


def _check_kind_keys(path: Path, section: str, table: dict[str, Any], kind: str) -> None:
    """A key that the section's kind does not read is an error, not silently ignored."""
    for key in table:
        kinds = SCHEMA[section][key].kinds
        if kinds is not None and kind not in kinds:
            readers = " and ".join(kinds)
            raise SpecError(f"{path}: [{section}] key '{key}' applies to {readers}, not to kind '{kind}'")


def _check_gain_choice(path: Path, section: str, ctrl: dict[str, Any]) -> None:
    kind = ctrl["kind"]
    if kind not in ("fl-mpc", "fl-cmpc"):
        return
    pairs = [("omega0", "zeta"), ("h", "rho"), ("kp", "kd")]
    given = [p for p in pairs if p[0] in ctrl or p[1] in ctrl]
    if len(given) != 1:
        raise SpecError(f"{path}: [{section}] give exactly one of omega0+zeta, h+rho, kp+kd (got {given or 'none'})")
    a, b = given[0]
    if a not in ctrl or b not in ctrl:
        raise SpecError(f"{path}: [{section}] '{a}' and '{b}' go together")


def load_spec(path: str | Path, overrides: list[str] | None = None) -> Spec:
    """Read and validate a spec file, with ``--set`` overrides applied first."""
    path = find_spec(path)  # a file, else a shipped spec by its name (mmpc specs lists them)
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise SpecError(f"{path}: not valid TOML ({exc})") from None
    except UnicodeDecodeError:
        raise SpecError(f"{path}: not a text file") from None
    for text in overrides or []:
        section, key, value = parse_override(text)
        if section not in SCHEMA:
            raise SpecError(f"--set {text!r}: unknown section [{section}] (known: {', '.join(SCHEMA)})")
        if key not in SCHEMA[section]:
            raise SpecError(f"--set {text!r}: [{section}] unknown key '{key}' (known: {', '.join(SCHEMA[section])})")
        data.setdefault(section, {})[key] = value
    return validate(path, data)


def vector(spec: Spec, section: str, key: str, n: int, value: Any | None = None) -> list[float]:
    """A scalar-or-array key as a list of ``n`` floats; a wrong length is a SpecError naming the key."""
    v = spec.section(section).get(key) if value is None else value
    if isinstance(v, list):
        if len(v) != n:
            raise spec.error(section, key, f"has {len(v)} values, expected {n}")
        return list(v)
    return [float(v)] * n


def schema_markdown() -> str:
    """The key reference of docs/specs.md, generated from :data:`SCHEMA`."""
    lines = []
    for section, fields in SCHEMA.items():
        if section == "base_controller":
            lines.append(
                "### [base_controller]\n\nSame keys as `[controller]`: the base's law in a mobile-manipulator task.\n"
            )
            continue
        lines.append(f"### [{section}]\n")
        lines.append("| key | type | required | meaning |")
        lines.append("|---|---|---|---|")
        for key, f in fields.items():
            only = "" if f.kinds is None or section == "task" else f" (kinds: {', '.join(f.kinds)})"
            lines.append(f"| `{key}` | {_type_name(f.types)} | {'yes' if f.required else ''} | {f.doc}{only} |")
        lines.append("")
    return "\n".join(lines)


SPECS_DOC_HEADER = """# Experiment specs

An experiment is one TOML file in `controllers/`: `[robot]`, `[task]`, `[controller]`, `[sim]`, optionally
`[metrics]`, `[plant]` (controller/plant mismatch) and `[base_controller]`. The key names below are public
interface: scripts depend on them; names may be added, never changed. Any key can be overridden from the
command line with a TOML literal: `mmpc run SPEC --set controller.omega0=4 --set sim.integrator="rk4"`.
Paths are relative to the spec file. A bad key, type, length or value is one line naming the file and the
key, exit code 2.

Gains of `fl-mpc` come from exactly one of `omega0`+`zeta` (eq. 2.41–2.44 / 2.90–2.91), `h`+`rho`
(eq. 2.38 / 2.85), or `kp`+`kd` (identified back to (h, rho) by eq. 4.11). A scalar gain applies to every
controlled output; an array gives one per output.

This reference is generated from `mmpc.app.spec.SCHEMA` (`python -m mmpc.app.spec` rewrites it; a test checks it).
A [task] key whose description names a task kind (`joint task:`, `base task:`, `mobile manipulator:`) is read by
that kind only; given to another kind it is an error, not ignored. A [controller] key lists the controller kinds
that read it ("custom": `package.module:Class`); others ignore it, so that `--set controller.kind=...` can
compare laws on one spec.

"""


if __name__ == "__main__":
    out = Path(__file__).resolve().parents[2] / "docs" / "specs.md"  # run from the repository
    out.write_text(SPECS_DOC_HEADER + schema_markdown())
    print(f"wrote {out}")
