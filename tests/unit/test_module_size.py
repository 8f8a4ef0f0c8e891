"""Small modules, one concept each: every module of ``wbc`` stays near 300 lines, or says why.

A module longer than :data:`LIMIT` lines (``wc -l``, docstring included) must state its reason
in its docstring, in a paragraph that starts with ``Size:`` (e.g.
``wbc/controller/controller.py``: its stages share one object's state). :data:`PENDING` lists
the modules still to be split, each with the reason it was not split yet; a new module over
the limit fails the check until it is split or says why.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[2] / "wbc"
#: "Under ~300 lines" (docs/index.md, development notes), with slack for a docstring line.
LIMIT = 330
#: Modules over the limit that are still to be split: path (from the repository root) → why
#: not yet. Issue 14's module splits landed while other branches were changing these.
PENDING = {
    "wbc/scenarios/robustness.py": "issue 13's re-verification was editing it",
}


def states_its_size(source: str) -> bool:
    """Whether the module docstring has a paragraph starting with ``Size:``."""
    doc = ast.get_docstring(ast.parse(source)) or ""
    return any(paragraph.lstrip().startswith("Size:") for paragraph in doc.split("\n\n"))


def oversized() -> dict[str, int]:
    """Modules over :data:`LIMIT` lines that neither state a reason nor are pending."""
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        source = path.read_text(encoding="utf-8")
        name = path.relative_to(PACKAGE.parent).as_posix()
        lines = len(source.splitlines())
        if lines > LIMIT and not states_its_size(source) and name not in PENDING:
            out[name] = lines
    return out


def test_every_module_is_near_300_lines_or_says_why():
    assert oversized() == {}, (
        f"modules over {LIMIT} lines with no 'Size:' paragraph in their docstring: split them "
        "by concept, or state the reason"
    )


def test_every_pending_module_still_exists():
    missing = [name for name in PENDING if not (PACKAGE.parent / name).is_file()]
    assert missing == [], f"PENDING names modules that are gone: {missing}"


@pytest.mark.parametrize(
    ("source", "expected"),
    [
        ('"""A module.\n\nSize: 400 lines, because one object holds the state."""\n', True),
        ('"""A module.\n\nIts size is fine."""\n', False),
        ("x = 1\n", False),
    ],
)
def test_the_check_reads_a_stated_reason(source, expected):
    assert states_its_size(source) is expected
