"""Small modules, one concept each: every module of ``wbc`` stays near 300 lines, or says why.

A module longer than :data:`LIMIT` lines (``wc -l``, docstring included) must state its reason
in its docstring, in a paragraph that starts with ``Size:`` (e.g. ``wbc/solvers/problem.py``:
one class, whose constructor docstring is the API reference of every input). No module waits
on a list to be split any more (issue 14 split the last ones): a module over the limit fails
the check until it is split or says why. The paragraph gives the size (``Size: about N
lines``), and the module must stay within :data:`STATED_SLACK` of it: a module that grew past
its own stated size says so, or is split.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[2] / "wbc"
#: "Under ~300 lines" (docs/index.md, development notes), with slack for a docstring line.
LIMIT = 330
#: A module's ``wc -l`` may differ from the size its ``Size:`` paragraph states by this share.
STATED_SLACK = 0.1


def states_its_size(source: str) -> bool:
    """Whether the module docstring has a paragraph starting with ``Size:``."""
    doc = ast.get_docstring(ast.parse(source)) or ""
    return any(paragraph.lstrip().startswith("Size:") for paragraph in doc.split("\n\n"))


def stated_size(source: str) -> int | None:
    """The ``N`` of the docstring's ``Size: about N lines`` paragraph (``None``: no such)."""
    doc = ast.get_docstring(ast.parse(source)) or ""
    found = re.search(r"^\s*Size: about (\d+) lines", doc, flags=re.MULTILINE)
    return None if found is None else int(found.group(1))


def oversized() -> dict[str, int]:
    """Modules over :data:`LIMIT` lines that state no reason."""
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        source = path.read_text(encoding="utf-8")
        name = path.relative_to(PACKAGE.parent).as_posix()
        lines = len(source.splitlines())
        if lines > LIMIT and not states_its_size(source):
            out[name] = lines
    return out


def test_every_module_is_near_300_lines_or_says_why():
    assert oversized() == {}, (
        f"modules over {LIMIT} lines with no 'Size:' paragraph in their docstring: split them "
        "by concept, or state the reason"
    )


def test_a_stated_size_is_the_module_size():
    wrong = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        source = path.read_text(encoding="utf-8")
        if not states_its_size(source):
            continue
        stated, lines = stated_size(source), len(source.splitlines())
        if stated is None or abs(lines - stated) > STATED_SLACK * stated:
            wrong[path.relative_to(PACKAGE.parent).as_posix()] = (stated, lines)
    assert wrong == {}, (
        "(stated, wc -l): give each 'Size:' paragraph as 'Size: about N lines', N within "
        f"{STATED_SLACK:.0%} of the module's length"
    )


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
