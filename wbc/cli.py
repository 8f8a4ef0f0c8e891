"""The ``wbc`` command line: one sub-command per module in :mod:`wbc.commands`.

Each module in ``wbc/commands/`` defines ``register(subparsers)`` that adds its parser and
sets ``func`` (called with the parsed arguments, returning an exit code).
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys
from typing import NoReturn

import wbc.commands
from wbc._optional import MissingDependencyError


class OneLineParser(argparse.ArgumentParser):
    """An argparse parser whose usage errors are one line (``wbc bench: error: …``), exit 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(
        prog="wbc", description="Unified admittance control for collaborative arms."
    )
    parser.add_argument("--version", action="version", version=f"wbc {_version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=OneLineParser)
    for info in sorted(pkgutil.iter_modules(wbc.commands.__path__), key=lambda i: i.name):
        if info.name.startswith("_"):
            continue
        module = importlib.import_module(f"wbc.commands.{info.name}")
        module.register(sub)
    return parser


def _version() -> str:
    from wbc import __version__

    return __version__


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except (ValueError, MissingDependencyError) as exc:  # bad input: one clear line
        print(f"wbc: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # a file that cannot be read or written: one line, not a traceback
        print(f"wbc: error: {describe_os_error(exc)}", file=sys.stderr)
        return 2


def describe_os_error(exc: OSError) -> str:
    """``"cannot write out/x.json: No such file or directory"``-style text for an OSError."""
    if exc.filename is None:
        return str(exc)
    names = str(exc.filename) + (f" -> {exc.filename2}" if exc.filename2 else "")
    return f"{names}: {exc.strerror or exc}"


if __name__ == "__main__":
    sys.exit(main())
