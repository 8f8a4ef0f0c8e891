"""Shared fixtures and the hypothesis profiles.

Every run is derandomised (the examples are a fixed function of each test), with or without
``CI=true``, so that ``make test`` cannot be flaky. To hunt for new counterexamples run a
random profile with explicit seeds, e.g.::

    HYPOTHESIS_PROFILE=random pytest tests --hypothesis-seed=1

Hypothesis also draws, now and then, the numeric literals of the *local* modules imported so
far (its "constants" heuristic, which skips test files). Which ``wbc`` modules are imported
depends on which tests were collected, so the same derandomised test could draw different
examples alone and in the whole suite. Importing every ``wbc`` module here, before any test
runs, makes that set the same for every selection: a failure seen in CI reproduces with the
one test.

``--backend compiled`` (or ``WBC_TEST_BACKEND=compiled``) runs the tests on the compiled core:
every ``ControllerConfig`` that does not name a ``backend`` gets ``"compiled"`` (its default is
switched for the session), so each ``UnifiedController`` the tests and the scenarios build runs
the core's kernels (docs/compiled_core.md). ``make test`` runs the backend-sensitive tests once
more this way (the Makefile's ``BACKEND_TESTS``). Without the core the run is skipped, except
with ``CI=true``, where it is an error (``make test`` has built the core there), like the
``core`` fixture of ``tests/unit/compiled``.
"""

import dataclasses
import importlib
import os
import pkgutil

import pytest
from hypothesis import HealthCheck, settings

import wbc
from wbc.compiled import load_core

settings.register_profile(
    "deterministic", derandomize=True, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
settings.register_profile("ci", parent=settings.get_profile("deterministic"))
settings.register_profile(
    "random",
    derandomize=False,
    database=None,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "deterministic"))

for _module in pkgutil.walk_packages(wbc.__path__, "wbc."):
    importlib.import_module(_module.name)

BACKENDS = ("python", "compiled")
_MISSING_CORE = pytest.StashKey[str]()


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption(
        "--backend",
        default=os.environ.get("WBC_TEST_BACKEND", "python"),
        help="ControllerConfig's default backend for this run: python (default) or compiled "
        "(also WBC_TEST_BACKEND)",
    )


def pytest_configure(config: pytest.Config) -> None:
    backend = config.getoption("backend")
    if backend not in BACKENDS:
        raise pytest.UsageError(f"--backend must be one of {BACKENDS}, got {backend!r}")
    if backend == "python":
        return
    if load_core() is None:
        message = "--backend compiled: the compiled core _wbc_core is not built"
        if os.environ.get("CI") == "true":
            raise pytest.UsageError(f"{message} (CI=true: make test builds it)")
        config.stash[_MISSING_CORE] = message
        return
    _default_backend(backend)


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    message = config.stash.get(_MISSING_CORE, None)
    if message is not None:
        for item in items:
            item.add_marker(pytest.mark.skip(reason=message))


def pytest_report_header(config: pytest.Config) -> str:
    return f"wbc backend: {config.getoption('backend')}"


def _default_backend(backend: str) -> None:
    """Make ``backend`` the default of ``ControllerConfig.backend`` (for this process)."""
    cls = wbc.ControllerConfig
    names = [f.name for f in dataclasses.fields(cls) if f.init]
    defaults = list(cls.__init__.__defaults__ or ())
    defaults[names.index("backend") - (len(names) - len(defaults))] = backend
    cls.__init__.__defaults__ = tuple(defaults)
    cls.__dataclass_fields__["backend"].default = backend
    cls.backend = backend
    if cls().backend != backend:
        raise pytest.UsageError(f"could not make {backend!r} ControllerConfig's default backend")


@pytest.fixture(scope="module")
def planar4() -> wbc.Robot:
    """The paper's 4-DOF planar arm (``m = 2``), one per test module (module-scoped fixtures use
    it). Tests only read it; every controller takes its own Pinocchio ``data``."""
    return wbc.load_robot("planar4")
