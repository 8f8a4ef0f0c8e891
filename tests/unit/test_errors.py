"""The exception hierarchy (wbc.errors): every deliberate error is a WbcError and a ValueError."""

import numpy as np
import pytest

import wbc
from wbc.admittance.ee_admittance import NonFiniteStateError
from wbc.controller import CooperativeConfig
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


def test_no_module_raises_a_bare_value_error():
    """Every deliberate ``raise`` in the package is one of ours, so ``except WbcError`` sees it."""
    import ast
    from pathlib import Path

    bare = []
    for path in sorted(Path(wbc.__file__).parent.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Raise) and isinstance(node.exc, ast.Call):
                func = node.exc.func
                if isinstance(func, ast.Name) and func.id == "ValueError":
                    bare.append(f"{path.name}:{node.lineno}")
    assert bare == []


@pytest.mark.parametrize(
    ("call", "cls"),
    [
        (lambda: wbc.make_solver("nope"), SolverError),
        (lambda: wbc.make_solver("kkt", rcond=2.0), SolverError),
        (lambda: wbc.load_config("settings.ini"), ConfigError),
        (lambda: CooperativeConfig(tank_refill=1.5), ConfigError),
        (lambda: wbc.load_robot("no_such_robot"), RobotModelError),
        (lambda: wbc.linalg.damped_pinv(np.eye(2), damping=-1.0), InvalidInputError),
    ],
)
def test_library_functions_raise_their_wbc_error(call, cls):
    with pytest.raises(cls):
        call()
