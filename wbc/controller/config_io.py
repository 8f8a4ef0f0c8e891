"""Configuration files: :func:`load_config` (TOML, JSON, optionally YAML) and :func:`save_config`.

A file holds the fields of :class:`~wbc.controller.config.ControllerConfig` at its top level,
the nested configs as tables; anything left out keeps its default::

    period = 0.001
    method = "kkt"
    mass = [5.0, 5.0]            # one entry per operational axis, or a scalar
    contact_damping = 100.0

    [cooperative]
    min_damping = 5.0

    [solver_options]             # extra keyword arguments of make_solver
    max_iter = 50

TOML is read with the standard library (``tomllib``) and written by :func:`dumps_toml`, a
writer for exactly this shape (numbers, booleans, strings, lists of them, one level of
tables), so saving needs no extra package. ``load_config(save_config(c, path)) == c``.
"""

from __future__ import annotations

import json
import math
import tomllib
from pathlib import Path
from typing import Any

from wbc.controller.config import ControllerConfig
from wbc.errors import ConfigError

SUFFIXES = (".toml", ".json", ".yaml", ".yml")


def load_config(path: str | Path) -> ControllerConfig:
    """Read a :class:`ControllerConfig` from a ``.toml``, ``.json`` or ``.yaml`` file.

    Raises:
        ValueError: unknown suffix, a file that does not parse, an unknown field or a bad
            value (the message names the file and the field).
        OSError: the file cannot be read.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in SUFFIXES:
        raise ConfigError(f"config file {path} must end in {', '.join(SUFFIXES)}")
    if not path.is_file():
        raise ConfigError(f"config file {path} not found")
    text = path.read_text(encoding="utf-8")
    try:
        if suffix == ".toml":
            data = tomllib.loads(text)
        elif suffix == ".json":
            data = json.loads(text)
        else:
            from wbc._optional import require

            data = require("yaml", f"reading {path.name}").safe_load(text)
    except (tomllib.TOMLDecodeError, json.JSONDecodeError) as err:
        raise ConfigError(f"config file {path}: not valid {suffix[1:].upper()}: {err}") from None
    except ValueError:
        raise
    except Exception as err:  # YAML's own error types
        if type(err).__module__.startswith("yaml"):
            raise ConfigError(f"config file {path}: not valid YAML: {err}") from None
        raise
    if data is None:
        data = {}
    try:
        return ControllerConfig.from_dict(data)
    except ValueError as err:
        raise ConfigError(f"config file {path}: {err}") from None


def save_config(config: ControllerConfig, path: str | Path) -> Path:
    """Write ``config`` as TOML (``.toml``) or JSON (``.json``); returns the path."""
    if not isinstance(config, ControllerConfig):
        raise ConfigError(f"expected a ControllerConfig, got {type(config).__name__}")
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".toml":
        text = dumps_toml(config.to_dict())
    elif suffix == ".json":
        text = json.dumps(config.to_dict(), indent=2) + "\n"
    else:
        raise ConfigError(f"config file {path} must end in .toml or .json")
    path.write_text(text, encoding="utf-8")
    return path


def dumps_toml(data: dict[str, Any]) -> str:
    """TOML text for a dict of scalars, lists and one level of tables (``None`` is omitted).

    Floats are written with ``repr`` (shortest round-trip form), so reading back gives the
    same bits.
    """
    top = [
        f"{key} = {_value(key, v)}"
        for key, v in data.items()
        if v is not None and not isinstance(v, dict)
    ]
    lines = top
    for key, table in data.items():
        if isinstance(table, dict):
            lines += ["", f"[{_key(key)}]"]
            for name, v in table.items():
                if v is None:
                    continue
                if isinstance(v, dict):
                    raise ConfigError(
                        f"{key}.{name}: nested tables deeper than one level are not supported"
                    )
                lines.append(f"{_key(name)} = {_value(f'{key}.{name}', v)}")
    return "\n".join(lines) + "\n"


def _key(name: str) -> str:
    bare = name.replace("_", "").replace("-", "").isalnum() and name.isascii()
    return name if bare else json.dumps(name)


def _value(where: str, v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            raise ConfigError(f"{where}: non-finite value {v!r} cannot be saved")
        return repr(v)
    if isinstance(v, str):
        if any(0xD800 <= ord(c) <= 0xDFFF for c in v):
            raise ConfigError(f"{where}: a lone surrogate cannot be written to a UTF-8 file")
        # JSON string escapes are valid TOML basic-string escapes; TOML also forbids raw DEL.
        return json.dumps(v, ensure_ascii=False).replace("\x7f", "\\u007f")
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_value(f"{where}[{i}]", x) for i, x in enumerate(v)) + "]"
    raise ConfigError(f"{where}: cannot write a {type(v).__name__} to TOML")
