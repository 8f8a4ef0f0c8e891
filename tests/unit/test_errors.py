"""The exception hierarchy (wbc.errors): every deliberate error is a WbcError and a ValueError."""

import numpy as np
import pytest

import wbc
from wbc.admittance.ee_admittance import NonFiniteStateError
from wbc.errors import ConfigError, InvalidInputError, RobotModelError, SolverError, WbcError


def test_every_class_is_a_wbc_error_and_a_value_error():
    for cls in (InvalidInputError, ConfigError, RobotModelError, SolverError, NonFiniteStateError):
        assert issubclass(cls, WbcError) and issubclass(cls, ValueError), cls
    assert wbc.WbcError is WbcError


@pytest.mark.parametrize(
    ("kwargs", "cls"),
    [
        ({"mode": "teleop"}, InvalidInputError),
        ({"q": np.zeros(3)}, InvalidInputError),
        ({"qdot": np.full(4, np.nan)}, InvalidInputError),
        ({"mode": "autonomous"}, InvalidInputError),
        ({"contacts": [("link2", [1.0, 0.0, 0.0])]}, InvalidInputError),
        ({"contacts": [wbc.Contact("elbow", [1.0, 0.0, 0.0])]}, RobotModelError),
    ],
)
def test_a_bad_tick_raises_a_wbc_error(planar4, kwargs, cls):
    ctrl = wbc.UnifiedController(planar4)
    call = {"q": np.zeros(4), "qdot": np.zeros(4), **kwargs}
    with pytest.raises(cls):
        ctrl.step(**call)


def test_a_bad_controller_raises_a_wbc_error(planar4):
    with pytest.raises(InvalidInputError, match="wbc.Robot"):
        wbc.UnifiedController("planar4")  # type: ignore[arg-type]
    with pytest.raises(SolverError, match="does not match"):
        wbc.UnifiedController(planar4, solver=wbc.make_solver("osqp"))
    with pytest.raises(ConfigError, match="euler"):
        wbc.UnifiedController(planar4, wbc.ControllerConfig(discretization="euler", mass=0.01))
    with pytest.raises(WbcError, match="contact_axes"):
        wbc.UnifiedController(planar4, wbc.ControllerConfig(contact_axes=(2,)))
