"""The layer contract of the package: which part of ``wbc`` may import which.

Read from the source with :mod:`ast` (no import is executed), so an import inside a function
or under ``TYPE_CHECKING`` counts as much as one at the top. ``from wbc import X`` of a name
that is not a submodule is an import of the package root, which re-exports the controller,
so it counts as importing every layer.

The contract (lower layers never depend on higher ones). Every top-level part of ``wbc`` has
a rule (``test_every_part_of_wbc_has_a_rule``), so a new package must be placed in it.

Leaves and low layers may import only what is listed (a whitelist):

* ``errors``, ``defaults`` and ``_optional`` import nothing of ``wbc``; ``joint_rules`` and
  ``kinematics`` only ``errors`` (every layer may raise wbc's errors);
  ``contact`` (the report shared by sensing and control) and ``robots_catalog`` only ``errors``;
* ``mjcf_limits`` (an MJCF file's joint limits, read through MuJoCo) only ``_optional`` and
  ``errors``;
* ``robot`` only ``errors``, ``defaults``, ``joint_rules``, ``kinematics`` and
  ``robots_catalog``; ``robot_loading`` those, ``robot`` and ``mjcf_limits``;
* ``chains`` (the joints on the chains to the EE and the contacts) only ``robot``;
* ``admittance``, ``linalg`` and ``projection`` import nothing above them.

The other layers must never import what is listed (a blacklist):

* ``solvers`` never import ``controller``, ``simulation``, ``scenarios`` or ``viz`` (nor
  ``safety``, ``estimation`` and what sits above);
* ``compiled`` (the optional C++ core and its Python references, beside the solvers) never
  imports ``controller``, ``safety``, ``simulation``, ``estimation``, ``scenarios`` or ``viz``;
* ``safety`` (power-and-force limiting, called by the controller) never imports ``controller``
  or anything that drives it;
* ``controller`` never imports ``simulation``, ``scenarios`` or ``viz`` (nor ``estimation``);
* ``simulation`` never imports ``controller`` (nor ``solvers``, ``safety``, ``estimation``);
* ``estimation`` (contact sensing from joint torques) never imports ``controller``,
  ``solvers``, ``safety``, ``scenarios`` or ``viz``;
* ``viz`` (reads run logs) never imports ``controller``, ``solvers`` or ``scenarios``;
* ``scenarios`` and ``bench`` never import the command line (``commands``, ``cli``);
  ``commands`` never imports ``cli``.

``from wbc import X`` of a re-export counts as importing the package root, which re-exports
the controller: it is forbidden to every layer below ``scenarios`` and ``bench`` (those two
use the public API, as a user would).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[2] / "wbc"
ROOT = "<wbc root>"  # ``from wbc import X`` where X is a re-export, not a submodule

#: Above the controller: what drives it, from the top.
_DRIVERS = {"scenarios", "bench", "commands", "cli", ROOT}

#: Layer → the only top-level parts of ``wbc`` it may import (itself included).
ALLOWED = {
    "errors": {"errors"},
    "defaults": {"defaults"},
    "_optional": {"_optional"},
    "joint_rules": {"joint_rules", "errors"},
    "contact": {"contact", "errors"},
    "robots_catalog": {"robots_catalog", "errors"},
    "kinematics": {"kinematics", "errors"},
    "mjcf_limits": {"mjcf_limits", "_optional", "errors"},
    "robot": {"robot", "errors", "defaults", "joint_rules", "robots_catalog", "kinematics"},
    "robot_loading": {
        "robot_loading",
        "robot",
        "mjcf_limits",
        "errors",
        "defaults",
        "joint_rules",
        "robots_catalog",
        "kinematics",
    },
    "chains": {"chains", "robot"},
    "linalg": {"linalg", "errors", "defaults"},
    "projection": {"projection", "linalg", "errors", "defaults"},
    "admittance": {"admittance", "errors", "defaults"},
}
#: Layer → the top-level parts of ``wbc`` it must never import.
FORBIDDEN = {
    "solvers": {"controller", "simulation", "scenarios", "viz", "safety", "estimation"} | _DRIVERS,
    "compiled": {"controller", "simulation", "scenarios", "viz", "safety", "estimation"} | _DRIVERS,
    "safety": {"controller", "simulation", "estimation", "viz"} | _DRIVERS,
    "controller": {"simulation", "scenarios", "viz", "estimation"} | _DRIVERS,
    "simulation": {"controller", "solvers", "safety", "estimation", "viz"} | _DRIVERS,
    "estimation": {"controller", "solvers", "safety", "viz"} | _DRIVERS,
    "viz": {"controller", "solvers", "safety", "estimation"} | _DRIVERS,
    "scenarios": {"viz", "commands", "cli"},
    "bench": {"scenarios", "viz", "commands", "cli"},
    "commands": {"cli"},
}
#: Layers with no rule: the package root (it re-exports the public API) and the entry point.
UNRULED = {"__init__", "cli"}


def _is_submodule(parts: list[str]) -> bool:
    path = PACKAGE.joinpath(*parts)
    return path.with_suffix(".py").is_file() or (path / "__init__.py").is_file()


def wbc_imports(source: str, module: str) -> set[str]:
    """The top-level parts of ``wbc`` that ``source`` (the module ``module``) imports."""
    package = module.split(".")[:-1]  # a module's package; for ``__init__`` the package itself
    out: set[str] = set()
    for node in ast.walk(ast.parse(source)):
        targets: list[list[str]] = []
        if isinstance(node, ast.Import):
            targets = [alias.name.split(".") for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:  # relative: resolve against this module's package
                base = package[: len(package) - node.level + 1]
                name = base + (node.module.split(".") if node.module else [])
            else:
                name = (node.module or "").split(".")
            if name == ["wbc"]:
                targets = [["wbc", alias.name] for alias in node.names]
            else:
                targets = [name]
        for parts in targets:
            if parts[0] != "wbc":
                continue
            if len(parts) == 1:
                out.add(ROOT)
            elif len(parts) == 2 and not _is_submodule(parts[1:]):
                out.add(ROOT)  # a name re-exported by wbc/__init__.py
            else:
                out.add(parts[1])
    return out


def violations(layer: str, imported: set[str]) -> set[str]:
    """The imports of ``imported`` that the contract forbids to ``layer``."""
    if layer in ALLOWED:
        return imported - ALLOWED[layer]
    return imported & FORBIDDEN.get(layer, set())


def modules() -> list[tuple[str, str, Path]]:
    """``(layer, dotted module name, path)`` of every module under ``wbc/``."""
    out = []
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(PACKAGE).with_suffix("").parts
        layer = parts[0]
        out.append((layer, ".".join(("wbc", *parts)), path))
    return out


@pytest.mark.parametrize("layer", sorted({*ALLOWED, *FORBIDDEN}), ids=lambda layer: layer)
def test_layer_imports_nothing_it_must_not(layer):
    found = {
        name: sorted(bad)
        for lay, name, path in modules()
        if lay == layer
        and (bad := violations(lay, wbc_imports(path.read_text(encoding="utf-8"), name)))
    }
    assert found == {}, f"layer {layer!r} breaks the contract: {found}"


def test_every_contracted_layer_exists():
    layers = {layer for layer, _, _ in modules()}
    assert {*ALLOWED, *FORBIDDEN} <= layers


def test_every_part_of_wbc_has_a_rule():
    """A new top-level module or package must be placed in the contract."""
    layers = {layer for layer, _, _ in modules()}
    assert layers - {*ALLOWED, *FORBIDDEN, *UNRULED} == set()


@pytest.mark.parametrize(
    ("layer", "module", "source", "expected"),
    [
        ("simulation", "wbc.simulation.sensor", "def f():\n    from wbc import Contact\n", {ROOT}),
        ("simulation", "wbc.simulation.x", "import wbc.controller.contact\n", {"controller"}),
        ("solvers", "wbc.solvers.x", "from ..viz import scene\n", {"viz"}),
        ("controller", "wbc.controller.x", "from wbc.scenarios import runner\n", {"scenarios"}),
        ("admittance", "wbc.admittance.x", "from wbc.robot import Robot\n", {"robot"}),
        ("linalg", "wbc.linalg", "from wbc.solvers import kkt\n", {"solvers"}),
        ("simulation", "wbc.simulation.x", "from wbc import contact, errors\n", set()),
        ("admittance", "wbc.admittance.x", "from .discrete import zoh\nimport numpy\n", set()),
        ("estimation", "wbc.estimation.x", "import wbc\n", {ROOT}),
        ("estimation", "wbc.estimation.x", "from wbc.controller import config\n", {"controller"}),
        ("safety", "wbc.safety.x", "from wbc.controller.config import C\n", {"controller"}),
        ("joint_rules", "wbc.joint_rules", "from wbc.robot import Robot\n", {"robot"}),
        ("viz", "wbc.viz.x", "from wbc.solvers.kkt import solve\n", {"solvers"}),
        ("bench", "wbc.bench.x", "from wbc.commands import bench\n", {"commands"}),
    ],
)
def test_the_checker_sees_a_forbidden_import(layer, module, source, expected):
    """The check is not vacuous: each kind of forbidden import is caught, allowed ones are not."""
    assert violations(layer, wbc_imports(source, module)) == expected
