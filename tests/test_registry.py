"""A new controller kind is one registration: its config dataclass and its builder, then a spec runs it."""

from dataclasses import dataclass
from pathlib import Path

import pytest

from mmpc.app.controllers.laws import joint_builder
from mmpc.app.experiment import run_spec
from mmpc.app.registry import CONTROLLERS, BuiltController, ControllerKind, LawReport
from mmpc.app.schema import NUM, Field, key, positive
from mmpc.app.spec import load_spec, schema_markdown
from mmpc.control.computed_torque import ComputedTorque
from mmpc.control.laws import PDLaw
from mmpc.errors import SpecError

SPEC = Path(__file__).resolve().parents[1] / "controllers" / "thesis_2dof_mpc.toml"


@dataclass(frozen=True)
class CriticalConfig:
    omega_c: float = key(Field(NUM, "critically damped loop's frequency [rad/s]", check=positive), 2.0)


def build_critical(task, c: CriticalConfig) -> BuiltController:
    law = PDLaw.create([c.omega_c**2] * task.n, [2 * c.omega_c] * task.n, task.n)
    return BuiltController(
        ComputedTorque(task.robot, law, task.reference),
        LawReport("critical", law.kp.tolist(), law.kd.tolist(), None, None),
    )


@pytest.fixture
def critical():
    CONTROLLERS.register(ControllerKind("critical", CriticalConfig, "a critically damped PD", joint=build_critical))
    yield
    CONTROLLERS.unregister("critical")


def test_a_kind_registered_here_runs_from_a_spec(critical):
    res = run_spec(load_spec(SPEC, ["task.duration=0.2", "controller.kind='critical'", "controller.omega_c=3.0"]))
    assert res.summary["controller"] == {"kind": "critical", "kp": [9.0, 9.0], "kd": [6.0, 6.0], "h": None, "rho": None}
    assert "`omega_c`" in schema_markdown() and "(kinds: critical)" in schema_markdown()
    with pytest.raises(SpecError, match=r"\[controller\] omega_c: must be > 0"):
        load_spec(SPEC, ["controller.kind='critical'", "controller.omega_c=-1.0"])


def test_an_unregistered_key_is_unknown():
    with pytest.raises(SpecError, match="unknown key 'omega_c'"):
        load_spec(SPEC, ["controller.omega_c=3.0"])
    assert joint_builder("fl-pd") is not None
