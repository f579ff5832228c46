"""Typed reading of YAML configuration with errors that name the file, the key and the value."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Iterable

import yaml

__all__ = ["ConfigError", "Fields", "load_yaml_mapping"]


class ConfigError(ValueError):
    """A configuration file that cannot be used: names the file, the key path and the value."""

    def __init__(self, file: str | Path, key: str, message: str) -> None:
        self.file = str(file)
        self.key = key
        self.detail = message
        where = f"{self.file}: " if self.file else ""
        where += f"{key}: " if key else ""
        super().__init__(where + message)


def load_yaml_mapping(path: str | Path) -> dict[str, Any]:
    """Read a YAML file whose top level must be a mapping."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(path, "", f"cannot read file ({exc.strerror})") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(exc, "problem", None) or str(exc)
        raise ConfigError(path, "", f"not valid YAML{where}: {problem}") from None
    if not isinstance(data, dict):
        raise ConfigError(path, "", f"top level must be a mapping, got {type(data).__name__}")
    return data


class Fields:
    """A view on one YAML mapping that reads typed fields and rejects unknown keys.

    ``Fields(data, file, "walls[2]")`` reports errors as ``file: walls[2].thickness: ...``.
    """

    def __init__(self, data: Any, file: str | Path, path: str = "") -> None:
        if not isinstance(data, dict):
            raise ConfigError(file, path, f"must be a mapping, got {_show(data)}")
        self.data = data
        self.file = file
        self.path = path
        self._used: set[str] = set()

    def key(self, name: str) -> str:
        """Full key path of a field, for messages."""
        return f"{self.path}.{name}" if self.path else name

    def error(self, name: str, message: str) -> ConfigError:
        """A ConfigError for one field of this mapping."""
        return ConfigError(self.file, self.key(name), message)

    def has(self, name: str) -> bool:
        """True when the field is present (and not null)."""
        return self.data.get(name) is not None

    def raw(self, name: str, default: Any = ..., *, required: bool = False) -> Any:
        """The field's value as written; ``required`` fields must be present."""
        self._used.add(name)
        if name not in self.data or self.data[name] is None:
            if required or default is ...:
                raise self.error(name, "missing required field")
            return default
        return self.data[name]

    def number(
        self,
        name: str,
        default: Any = ...,
        *,
        minimum: float | None = None,
        maximum: float | None = None,
        exclusive_minimum: bool = False,
    ) -> float:
        """A finite number within the given bounds."""
        value = self.raw(name, default)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise self.error(name, f"must be a finite number, got {_show(value)}")
        if minimum is not None and (value < minimum or (exclusive_minimum and value == minimum)):
            op = ">" if exclusive_minimum else ">="
            raise self.error(name, f"must be {op} {minimum}, got {_show(value)}")
        if maximum is not None and value > maximum:
            raise self.error(name, f"must be <= {maximum}, got {_show(value)}")
        return float(value)

    def integer(self, name: str, default: Any = ..., *, minimum: int | None = None) -> int:
        """An integer, at least ``minimum``."""
        value = self.raw(name, default)
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.error(name, f"must be an integer, got {_show(value)}")
        if minimum is not None and value < minimum:
            raise self.error(name, f"must be >= {minimum}, got {value}")
        return value

    def text(self, name: str, default: Any = ..., *, choices: Iterable[str] | None = None) -> str:
        """A non-empty string, optionally one of ``choices``."""
        value = self.raw(name, default)
        if not isinstance(value, str) or not value:
            raise self.error(name, f"must be a non-empty string, got {_show(value)}")
        if choices is not None and value not in set(choices):
            raise self.error(name, f"must be one of {', '.join(sorted(choices))}, got {value!r}")
        return value

    def boolean(self, name: str, default: Any = ...) -> bool:
        """true or false."""
        value = self.raw(name, default)
        if not isinstance(value, bool):
            raise self.error(name, f"must be true or false, got {_show(value)}")
        return value

    def point(self, name: str, value: Any = ...) -> tuple[float, float]:
        """An ``[x, y]`` pair of finite numbers (``value`` given: check it under ``name``)."""
        if value is ...:
            value = self.raw(name)
        if (
            not isinstance(value, (list, tuple))
            or len(value) != 2
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in value)
        ):
            raise self.error(name, f"must be a point [x, y] of two numbers, got {_show(value)}")
        return float(value[0]), float(value[1])

    def sub(self, name: str, *, required: bool = True) -> "Fields | None":
        """The nested mapping ``name`` (None when optional and absent)."""
        value = self.raw(name, None if not required else ...)
        if value is None:
            return None
        return Fields(value, self.file, self.key(name))

    def items(self, name: str, default: Any = ...) -> list[Any]:
        """A list field."""
        value = self.raw(name, default)
        if not isinstance(value, list):
            raise self.error(name, f"must be a list, got {_show(value)}")
        return value

    def finish(self) -> None:
        """Reject keys that were never read: a typo must not be silently ignored."""
        unknown = [k for k in self.data if k not in self._used]
        if unknown:
            known = ", ".join(sorted(self._used)) or "none"
            raise self.error(str(unknown[0]), f"unknown field (known here: {known})")


def _show(value: Any) -> str:
    if isinstance(value, str):
        return repr(value)
    if isinstance(value, (dict, list)):
        text = repr(value)
        return text if len(text) <= 60 else text[:57] + "..."
    return repr(value)
