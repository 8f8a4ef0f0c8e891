"""What a scenario hands back to ``wbc reproduce``: summary, paper-vs-ours table, files."""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from wbc._optional import require


@dataclass(frozen=True)
class TableRow:
    """One line of the printed comparison: a quantity, the paper's value, ours.

    ``paper`` holds only the paper's own words or numbers ("—" where it states none);
    ``target`` what this project requires of itself (a test's bound), ``setup`` the plant and
    set-up that produced ``ours``. Tables whose rows leave both empty print three columns.
    """

    quantity: str
    paper: str
    ours: str
    target: str = ""
    setup: str = ""


@dataclass(frozen=True)
class ScenarioResult:
    """A finished scenario.

    Attributes:
        name: scenario name (the output sub-folder).
        summary: JSON-serialisable numbers (written to ``summary.json``).
        table: the comparison printed by ``wbc reproduce``.
        files: logs and plots written.
    """

    name: str
    summary: dict[str, Any]
    table: tuple[TableRow, ...]
    files: tuple[Path, ...] = field(default_factory=tuple)


def _clean(value: Any) -> Any:
    """JSON-safe: NaN/inf become ``None``, numpy scalars become floats."""
    if isinstance(value, dict):
        return {str(k): _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    if hasattr(value, "item") and not isinstance(value, (str, bytes)):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def write_summary(path: Path, summary: dict[str, Any]) -> Path:
    """Write ``summary.json`` with a ``provenance`` block: library versions, every run's config."""
    from wbc.scenarios.provenance import drain_runs

    summary = {**summary, "provenance": drain_runs()}
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(_clean(summary), indent=2, sort_keys=True) + "\n")
    return path


@contextmanager
def progress_bar(total: int, desc: str, enabled: bool = True) -> Iterator[Callable[[int], None]]:
    """A tqdm bar over ``total`` ticks; yields ``advance(n_done)`` for :func:`run_loop`."""
    tqdm = require("tqdm", "the scenarios' progress bars").tqdm
    bar = tqdm(
        total=total, desc=desc, unit="tick", disable=not enabled, leave=False, mininterval=0.5
    )

    def advance(_ticks_done: int) -> None:  # run_loop calls it once per tick
        bar.update(1)

    try:
        yield advance
    finally:
        bar.close()
