"""The paper's experiments as scenarios, each ``reproduce(out_dir, robot_name, method, quick,
progress) -> ScenarioResult``; :data:`SCENARIOS` maps the names ``wbc reproduce`` accepts.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable

from wbc.errors import InvalidInputError
from wbc.scenarios.result import ScenarioResult, TableRow

#: Scenario name → module under :mod:`wbc.scenarios` (imported on demand).
SCENARIOS: dict[str, str] = {
    "collision": "collision",
    "sweep": "sweep",
    "autonomous": "autonomous",
    "resume": "resume",
    "cooperative": "cooperative",
    "unified": "unified",
    "reflexes": "reflexes",
    "iso15066": "iso15066",
    "contact1d": "contact1d",
    "panda-collision": "panda_collision",
    "robustness": "robustness",
}


def get_scenario(name: str) -> Callable[..., ScenarioResult]:
    """The ``reproduce`` function of scenario ``name``; ``ValueError`` if unknown."""
    if name not in SCENARIOS:
        raise InvalidInputError(
            f"unknown scenario {name!r}; choose from {sorted(SCENARIOS)} or 'all'"
        )
    module = importlib.import_module(f"wbc.scenarios.{SCENARIOS[name]}")
    return module.reproduce


__all__ = ["SCENARIOS", "ScenarioResult", "TableRow", "get_scenario"]
