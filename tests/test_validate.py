"""mmpc.validate: each helper returns the converted value or raises one line naming the value."""

from __future__ import annotations

import numpy as np
import pytest

from mmpc.errors import ParameterError, RobotLoadError
from mmpc.validate import (
    finite,
    finite_vector,
    integer,
    nonnegative,
    one_of,
    positive,
    positive_vector,
    require,
    vector,
)


def test_scalars() -> None:
    assert positive("dt", 0.001) == 0.001 and isinstance(positive("n", np.int64(3)), float)
    assert nonnegative("rho", 0.0) == 0.0 and finite("x", -2) == -2.0
    for bad, match in ((0.0, r"dt = 0.0 must be finite and > 0"), (float("nan"), "nan"), ("1", "not a number")):
        with pytest.raises(ParameterError, match=match):
            positive("dt", bad)
    with pytest.raises(ParameterError, match=r"rho = -1.0 must be finite and >= 0"):
        nonnegative("rho", -1.0)
    with pytest.raises(RobotLoadError, match="not a number"):
        finite("mass", True, error=RobotLoadError)


def test_integer_and_one_of() -> None:
    assert integer("pso.particles", 4, 1) == 4 and integer("k", np.int32(0)) == 0
    for bad in (0, 2.0, True):
        with pytest.raises(ParameterError, match=rf"pso.particles = {bad!r} must be an integer >= 1"):
            integer("pso.particles", bad, 1)
    assert one_of("camera", "follow", ("auto", "follow")) == "follow"
    with pytest.raises(ParameterError, match="camera = 'chase' must be one of auto, follow"):
        one_of("camera", "chase", ("auto", "follow"))


def test_vectors() -> None:
    assert vector("kp", 2.0, 3).tolist() == [2.0, 2.0, 2.0]
    assert positive_vector("v_max", [1, 2], 2).tolist() == [1.0, 2.0]
    assert finite_vector("q", [[1, 2]], (2, 3)).tolist() == [1.0, 2.0]
    with pytest.raises(ParameterError, match=r"v_max\[1\] = 0.0 must be finite and > 0"):
        positive_vector("v_max", [1, 0], 2)
    with pytest.raises(ParameterError, match="kp has 2 entries, expected 1 or 3"):
        vector("kp", [1, 2], 3)
    with pytest.raises(ParameterError, match="q has 1 entries, expected 2 or 3"):
        finite_vector("q", [1], (2, 3))
    with pytest.raises(ParameterError, match="is not a numeric vector"):
        vector("kp", "a", 2)


def test_require() -> None:
    require(np.bool_(True), ParameterError, "unused")
    with pytest.raises(RobotLoadError, match=r"^x\.urdf: no joint 'j'$"):
        require(False, RobotLoadError, "x.urdf: no joint 'j'")
