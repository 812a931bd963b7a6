"""The ``Examples:`` blocks in the docstrings of the main public functions run, and print what they show."""

from __future__ import annotations

import doctest
import importlib

import pytest

#: Modules whose docstrings carry examples (load_robot, simulate, simulate_batch, predictive_law, MujocoArmPlant,
#: compose_mobile_manipulator, DiffDriveModel.closed_form_dynamics, the base batch).
MODULES = (
    "mmpc.robot",
    "mmpc.sim.closed_loop",
    "mmpc.sim.batch",
    "mmpc.control.predictive",
    "mmpc.sim.mujoco_plant",
    "mmpc.compose.arm_on_base",
    "mmpc.sim.mujoco.arm",
    "mmpc.base.diff_drive",
    "mmpc.sim.base_batch",
)

#: Modules whose example runs the native kernel (their API returns None without it, as documented).
KERNEL_EXAMPLES = {"mmpc.sim.base_batch"}


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    from mmpc import native

    if name in KERNEL_EXAMPLES and native.library() is None:
        pytest.skip(f"{name}'s example runs the native kernel, which is not loaded ({native.status()})")
    result = doctest.testmod(importlib.import_module(name), optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.attempted > 0, f"{name} has no docstring example"
    assert result.failed == 0
