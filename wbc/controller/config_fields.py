"""How a configuration's fields are checked and normalised (the machinery under
:mod:`wbc.controller.config`, apart from the configs themselves).

Per-axis quantities accept a scalar or a sequence and are stored as a tuple of floats; every
number is finite, within ±:data:`CONFIG_LIMIT`, and a positive one above its inverse. Nested
configs may be given as dicts. A violation is a :class:`~wbc.errors.ConfigError` naming the
field.
"""

from __future__ import annotations

import math
from dataclasses import fields, is_dataclass
from typing import Any

import numpy as np

from wbc.errors import ConfigError
from wbc.safety.pfl_config import PowerForceLimitingConfig

#: Annotation name → config class, for fields that hold a nested config (given as the class or
#: a dict). :mod:`wbc.controller.config` registers its classes here once they are defined.
NESTED_CONFIGS: dict[str, type[Any]] = {}

PerAxis = float | tuple[float, ...]

#: Every number of a configuration lies within ±CONFIG_LIMIT, and every positive one above
#: 1/CONFIG_LIMIT: products and squares of such numbers (``4ζ² m v²``, ``√(K M)``, ``T/m``)
#: stay far from overflow, so the state stays finite (a ``v_max = 1e160`` once overflowed).
CONFIG_LIMIT = 1e9


def _number(where: str, value: Any) -> float:
    """A real number (int, float, NumPy scalar) as float; strings and bools are rejected."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.number)):
        kind = "string" if isinstance(value, str) else type(value).__name__
        raise ConfigError(f"{where} must be a number, got the {kind} {value!r}")
    x = float(value)
    if not math.isfinite(x):
        raise ConfigError(f"{where} must be finite, got {value!r}")
    return x


def _coerce(where: str, kind: str, value: Any) -> Any:
    """``value`` checked against the field's annotation ``kind`` and put in canonical form."""
    if kind == "PerAxis":
        if isinstance(value, (tuple, list, np.ndarray)):
            items = (
                np.asarray(value, dtype=object).reshape(-1)
                if isinstance(value, np.ndarray)
                else value
            )
            if isinstance(value, np.ndarray) and value.ndim != 1:
                raise ConfigError(
                    f"{where} must be a number or a 1-D sequence, got shape {value.shape}"
                )
            if len(items) == 0:
                raise ConfigError(f"{where} must not be empty")
            return tuple(_number(f"{where}[{i}]", v) for i, v in enumerate(items))
        return _number(where, value)
    if kind == "tuple[int, ...]":
        if not isinstance(value, (tuple, list, np.ndarray)):
            raise ConfigError(f"{where} must be a sequence of axis indices, got {value!r}")
        out = []
        for i, v in enumerate(np.asarray(value, dtype=object).reshape(-1)):
            if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, np.integer)):
                raise ConfigError(f"{where}[{i}] must be an integer, got {v!r}")
            out.append(int(v))
        return tuple(out)
    if kind == "float":
        return _number(where, value)
    if kind == "float | None":
        return None if value is None else _number(where, value)
    if kind == "bool":
        if not isinstance(value, (bool, np.bool_)):
            raise ConfigError(f"{where} must be true or false, got {value!r}")
        return bool(value)
    if kind == "int":
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
            raise ConfigError(f"{where} must be an integer, got {value!r}")
        return int(value)
    if kind == "str":
        if not isinstance(value, str):
            raise ConfigError(f"{where} must be a string, got {value!r}")
        return value
    if kind == "dict[str, Any]":
        if not isinstance(value, dict) or not all(isinstance(k, str) for k in value):
            raise ConfigError(f"{where} must be a table (dict) with string keys, got {value!r}")
        return dict(value)
    if kind == "PowerForceLimitingConfig | None":
        return _pfl(where, value)
    nested = NESTED_CONFIGS.get(kind)
    if nested is not None:
        if isinstance(value, dict):
            if not hasattr(nested, "from_dict"):
                try:
                    return nested(**value)
                except TypeError as err:
                    raise ConfigError(f"{where}: {err}") from None
            return nested.from_dict(value, prefix=f"{where}.")
        if not isinstance(value, nested):
            raise ConfigError(f"{where} must be a {kind} or a dict, got {type(value).__name__}")
        return value
    raise TypeError(f"no rule for {where}: {kind}")  # a new field type: add a rule above


def _pfl(where: str, value: Any) -> Any:
    """``power_force_limiting``: None, a PowerForceLimitingConfig, or its fields as a dict."""
    if value is None or isinstance(value, PowerForceLimitingConfig):
        return value
    if not isinstance(value, dict):
        raise ConfigError(
            f"{where} must be a PowerForceLimitingConfig, a dict or None, "
            f"got {type(value).__name__}"
        )
    from wbc.safety.pfl_config import MonitoredPoint

    fields_ = dict(value)
    points = fields_.get("points", ())
    if isinstance(points, (list, tuple)):
        fields_["points"] = tuple(MonitoredPoint(**p) if isinstance(p, dict) else p for p in points)
    try:
        return PowerForceLimitingConfig(**fields_)
    except TypeError as err:
        raise ConfigError(f"{where}: {err}") from None


def normalise_fields(config: Any, prefix: str = "") -> None:
    """Check every field's type and store it in canonical form (frozen: ``object.__setattr__``).

    Raises:
        ValueError: naming the field (``prefix`` + name), e.g. ``"cooperative.min_damping"``.
    """
    for f in fields(config):
        value = _coerce(prefix + f.name, str(f.type), getattr(config, f.name))
        object.__setattr__(config, f.name, value)


def _to_plain(value: Any) -> Any:
    if isinstance(value, tuple):
        return list(value)
    if isinstance(value, dict):
        return {k: _to_plain(v) for k, v in value.items()}
    if hasattr(value, "to_dict"):
        return value.to_dict()
    if is_dataclass(value) and not isinstance(value, type):
        return {f.name: _to_plain(getattr(value, f.name)) for f in fields(value)}
    return value


class DictIO:
    """``to_dict`` / ``from_dict`` shared by the config dataclasses."""

    def to_dict(self) -> dict[str, Any]:
        """Every field as plain Python (tuples become lists, nested configs dicts)."""
        return {f.name: _to_plain(getattr(self, f.name)) for f in fields(self)}  # type: ignore[arg-type]

    @classmethod
    def from_dict(cls, data: dict[str, Any], prefix: str = ""):  # noqa: ANN206
        """Build from a (possibly partial) dict; missing fields keep their defaults.

        Raises:
            ValueError: not a dict, an unknown key, or a bad value (the message names it).
        """
        if not isinstance(data, dict):
            raise ConfigError(
                f"{prefix.rstrip('.') or cls.__name__} must be a table (dict), "
                f"got {type(data).__name__}"
            )
        known = {f.name for f in fields(cls)}  # type: ignore[arg-type]
        unknown = sorted(set(data) - known)
        if unknown:
            raise ConfigError(
                f"unknown field {prefix}{unknown[0]} in {cls.__name__} "
                f"(known: {', '.join(sorted(known))})"
            )
        values = {}
        for f in fields(cls):  # type: ignore[arg-type]
            if f.name in data:
                values[f.name] = _coerce(prefix + f.name, str(f.type), data[f.name])
        try:
            return cls(**values)
        except ValueError as err:
            if prefix and not str(err).startswith(prefix):
                raise ConfigError(f"{prefix}{err}") from None
            raise


def axis_values(name: str, value: PerAxis) -> tuple[float, ...]:
    items = value if isinstance(value, tuple) else (value,)
    if not items:
        raise ConfigError(f"{name} must not be empty")
    out = []
    for v in items:
        try:
            x = float(v)
        except (TypeError, ValueError) as exc:
            raise ConfigError(
                f"{name} must be a number or a tuple of numbers, got {value!r}"
            ) from exc
        if not math.isfinite(x):
            raise ConfigError(f"{name} must be finite, got {value!r}")
        if abs(x) > CONFIG_LIMIT:
            raise ConfigError(
                f"{name}={value!r} is beyond ±{CONFIG_LIMIT:g}: no arm needs it, and the "
                "controller's products of such numbers would overflow"
            )
        out.append(x)
    return tuple(out)


def check_positive(name: str, value: PerAxis) -> None:
    if any(v <= 0.0 for v in axis_values(name, value)):
        raise ConfigError(f"{name} must be > 0, got {value!r}")
    if any(v < 1.0 / CONFIG_LIMIT for v in axis_values(name, value)):
        raise ConfigError(
            f"{name}={value!r} is below {1.0 / CONFIG_LIMIT:g}: its inverse would overflow"
        )


def check_non_negative(name: str, value: PerAxis) -> None:
    if any(v < 0.0 for v in axis_values(name, value)):
        raise ConfigError(f"{name} must be ≥ 0, got {value!r}")
