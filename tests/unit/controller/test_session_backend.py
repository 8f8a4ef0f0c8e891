"""``--backend`` / ``WBC_TEST_BACKEND`` (tests/conftest.py): the controllers the tests build
run on the session's backend, unless their config names one."""

import wbc
from wbc.controller.config import ControllerConfig


def test_controllers_run_on_the_session_backend(request, planar4):
    backend = request.config.getoption("backend")
    assert ControllerConfig().backend == backend
    assert ControllerConfig.from_dict({}).backend == backend
    assert wbc.UnifiedController(planar4).backend == backend
    command = wbc.UnifiedController(planar4).step(planar4.neutral(), [0.0] * 4)
    assert command.backend == backend


def test_a_named_backend_is_kept(planar4):
    assert wbc.UnifiedController(planar4, ControllerConfig(backend="python")).backend == "python"
