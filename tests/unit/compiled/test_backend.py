"""``ControllerConfig.backend``: the config field, the fallback without the core, the routing.

Without the core, ``backend="compiled"`` runs the Python reference, warns once, and says so
(``UnifiedController.backend``, ``Command.backend``): the commands are then bit-identical to
the Python backend's. With the core, the controller's robot view and solver hook are the
compiled ones.
"""

from __future__ import annotations

from types import ModuleType

import numpy as np
import pytest

import wbc
from wbc.compiled import loader
from wbc.compiled.loader import CORE_MODULE, CoreMissingWarning
from wbc.compiled.robot_view import CompiledRobot
from wbc.compiled.solver_hook import is_compiled
from wbc.controller.config import ControllerConfig
from wbc.errors import ConfigError


def test_backend_field_is_checked_and_round_trips() -> None:
    assert ControllerConfig().backend == "python"
    cfg = ControllerConfig(backend="compiled")
    assert ControllerConfig.from_dict(cfg.to_dict()) == cfg
    with pytest.raises(ConfigError, match="backend"):
        ControllerConfig(backend="numba")


def _run(controller: wbc.UnifiedController, robot: wbc.Robot) -> list[wbc.Command]:
    q = robot.neutral() + 0.3
    commands = []
    for k in range(6):
        contacts = [wbc.Contact(3, np.array([4.0, -2.0, 0.0]))] if 2 <= k <= 4 else []
        command = controller.step(q, np.zeros(robot.nv), np.array([3.0, 1.0]), contacts)
        q = q + controller.config.period * command.qdot
        commands.append(command)
    return commands


def test_compiled_without_core_runs_python_and_warns(
    monkeypatch: pytest.MonkeyPatch, planar4: wbc.Robot
) -> None:
    monkeypatch.setitem(loader._cache, CORE_MODULE, None)
    monkeypatch.setattr(loader, "_warned", set())
    with pytest.warns(CoreMissingWarning, match="backend='compiled'"):
        compiled = wbc.UnifiedController(planar4, ControllerConfig(backend="compiled"))
    reference = wbc.UnifiedController(planar4, ControllerConfig())
    assert compiled.backend == "python"
    assert type(compiled.robot) is wbc.Robot
    ran, expected = _run(compiled, planar4), _run(reference, planar4)
    assert [c.backend for c in ran] == ["python"] * len(ran)
    for a, b in zip(ran, expected, strict=True):
        assert np.array_equal(a.qdot, b.qdot)
        assert a.solve.status == b.solve.status


def test_compiled_backend_routes_through_the_core(core: ModuleType, planar4: wbc.Robot) -> None:
    controller = wbc.UnifiedController(planar4, ControllerConfig(backend="compiled"))
    assert controller.backend == "compiled"
    assert isinstance(controller.robot, CompiledRobot)
    assert is_compiled(controller.solver)
    assert controller.solver.method == "kkt"
    commands = _run(controller, planar4)
    # The one-call tick runs the free-motion ticks; the contact ticks (and the ticks after a
    # release, while the contact memory holds the point) are declined to the Python tick.
    declined = "python (compiled declined: "
    assert [c.backend for c in commands] == ["compiled"] * 2 + [f"{declined}contacts)"] * 3 + [
        f"{declined}contact set active)"
    ]
    assert any(c.contacts for c in commands)


def test_compiled_backend_survives_a_live_config_change(
    core: ModuleType, planar4: wbc.Robot
) -> None:
    compiled = wbc.UnifiedController(planar4, ControllerConfig(backend="compiled"))
    reference = wbc.UnifiedController(planar4, ControllerConfig())
    first, expected_first = _run(compiled, planar4), _run(reference, planar4)
    for controller in (compiled, reference):
        controller.update_config(contact_damping=150.0, v_max=0.2)
    assert compiled.backend == "compiled" and isinstance(compiled.robot, CompiledRobot)
    assert is_compiled(compiled.solver)
    later, expected_later = _run(compiled, planar4), _run(reference, planar4)
    for a, b in zip(first + later, expected_first + expected_later, strict=True):
        np.testing.assert_allclose(a.qdot, b.qdot, rtol=1e-10, atol=1e-12)
    with pytest.raises(ValueError, match="backend"):
        compiled.update_config(backend="python")
