"""The compiled core for its differential tests: skipped where it is not built, except in CI.

With ``CI=true`` (``.ci/run``) a missing core is a failure, not a skip: ``make test`` builds it,
so its absence there means the build is broken.
"""

import os
from types import ModuleType

import pytest

from wbc.compiled import load_core


@pytest.fixture(scope="session")
def core() -> ModuleType:
    module = load_core()
    if module is None:
        message = "the compiled core _wbc_core is not built (pip install . builds it)"
        if os.environ.get("CI") == "true":
            pytest.fail(message)
        pytest.skip(message)
    return module
