"""One configuration layer: where robots, scenes, scenarios and run descriptions are found,
how their YAML is read, and typed fields whose errors name the file, the key and the value.

A command-line or parameter value is either a path (``./my_track.yaml``) or a bare name
(``basic``). A bare name is looked up, in order, in ``$ROB1A_CONFIG/<kind>/``, in the
current folder's ``config/<kind>/`` and in the shipped package data
(:mod:`rob1a_config`), so a user's own file of the same name wins.

YAML is read with :data:`YamlLoader`: PyYAML's safe loader, except that numbers such as
``1e308`` or ``1.0e5`` are floats (YAML 1.1 wants a dot and a signed exponent and would
read them as strings).
"""

from __future__ import annotations

import math
import os
import re
from pathlib import Path
from typing import Any, Iterable, Literal, overload

import yaml

from rob1a_interfaces.errors import Rob1aError

__all__ = [
    "ConfigError",
    "ConfigNotFound",
    "Fields",
    "YamlLoader",
    "config_roots",
    "known_names",
    "load_yaml_mapping",
    "parse_yaml",
    "read_yaml",
    "resolve_config",
]

KINDS = ("robots", "scenes", "scenarios", "runs", "params")


class ConfigError(Rob1aError):
    """A configuration file that cannot be used: names the file, the key path and the value."""

    def __init__(self, file: str | Path, key: str, message: str) -> None:
        self.file = str(file)
        self.key = key
        self.detail = message
        where = f"{self.file}: " if self.file else ""
        where += f"{key}: " if key else ""
        super().__init__(where + message)


class ConfigNotFound(ConfigError):
    """A robot, scene, scenario or run name or path that names no file."""

    def __init__(self, message: str) -> None:
        super().__init__("", "", message)


class YamlLoader(yaml.SafeLoader):
    """PyYAML's safe loader with floats however they are written (``1e308``, ``2.5E-3``)."""


class _CYamlLoader(getattr(yaml, "CSafeLoader", yaml.SafeLoader)):  # type: ignore[misc]
    """The same with libyaml's parser (when PyYAML has it): the same constructor and resolver,
    the text parsed in C, ~4x faster on our config files (a warm grading worker reads ~12
    of them per run)."""


# Only forms with a dot or an exponent are floats here: integers stay integers.
_FLOAT = re.compile(r"""^(?:[-+]?[0-9][0-9_]*(?:\.[0-9_]*(?:[eE][-+]?[0-9]+)?|[eE][-+]?[0-9]+)
                      |[-+]?\.[0-9_]+(?:[eE][-+]?[0-9]+)?
                      |[-+]?\.(?:inf|Inf|INF)
                      |\.(?:nan|NaN|NAN))$""", re.X)
for _loader in (YamlLoader, _CYamlLoader):
    _loader.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT, list("-+0123456789."))


def parse_yaml(text: str) -> Any:
    """YAML text to Python values with :class:`YamlLoader`; raises ``yaml.YAMLError``.

    Parsed by libyaml when PyYAML has it; text it refuses is parsed again by PyYAML's own
    parser, so a bad file's message (line, column, problem) is the same either way."""
    try:
        return yaml.load(text, Loader=_CYamlLoader)  # noqa: S506 - a CSafeLoader subclass
    except yaml.YAMLError:
        pass
    return yaml.load(text, Loader=YamlLoader)  # noqa: S506 - a SafeLoader subclass


def _shipped_root() -> Path:
    from importlib.resources import files

    return Path(str(files("rob1a_config")))


def config_roots() -> list[Path]:
    """Folders searched for bare names, in order: ``$ROB1A_CONFIG``, ``./config``, shipped."""
    roots = []
    if os.environ.get("ROB1A_CONFIG"):
        roots.append(Path(os.environ["ROB1A_CONFIG"]).expanduser())
    local = Path.cwd() / "config"
    if local.is_dir():
        roots.append(local)
    roots.append(_shipped_root())
    return roots


def known_names(kind: str) -> list[str]:
    """Every bare name of ``kind`` that :func:`resolve_config` would find."""
    return sorted({p.stem for root in config_roots() if (root / kind).is_dir() for p in (root / kind).glob("*.y*ml")})


def resolve_config(kind: str, name_or_path: str | os.PathLike[str]) -> Path:
    """The file for a ``kind`` ("robots", "scenes", "scenarios", "runs") name or path."""
    what = kind[:-1]
    text = str(name_or_path).strip()
    if not text:
        raise ConfigNotFound(f"empty {what} name")
    candidate = Path(text).expanduser()
    if candidate.suffix in (".yaml", ".yml") or os.sep in text:
        if candidate.is_file():
            return candidate
        if candidate.is_dir():
            raise ConfigNotFound(f"{what} file {text}: is a folder, not a file")
        raise ConfigNotFound(f"{what} file not found: {text}")
    tried = []
    for root in config_roots():
        for suffix in (".yaml", ".yml"):
            path = root / kind / f"{text}{suffix}"
            if path.is_file():
                return path
        tried.append(str(root / kind))
    known = known_names(kind)
    raise ConfigNotFound(f"unknown {what} {text!r} (looked in {', '.join(tried)}; known: {', '.join(known) or 'none'})")


def read_yaml(path: str | Path, what: str = "file", error: type[ConfigError] = ConfigError) -> Any:
    """The parsed content of a YAML file; an unreadable file, bytes that are not UTF-8 text
    or bad YAML raise ``error(file, "", message)`` naming the file and the ``what``."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise error(path, "", f"cannot read {what} ({exc.strerror or exc})") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise error(path, "", f"not a text (UTF-8) {what}: byte {exc.start} is {raw[exc.start]:#04x}") from None
    try:
        return parse_yaml(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise error(path, "", f"not valid YAML{where}: {problem}") from None


def load_yaml_mapping(path: str | Path, what: str = "file") -> dict[str, Any]:
    """Read a YAML file whose top level must be a mapping; every problem is a ConfigError."""
    data = read_yaml(path, what)
    if not isinstance(data, dict):
        raise ConfigError(path, "", f"top level must be a mapping, got {_kind(data)}")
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
            raise self.error(name, f"must be {op} {minimum:g}, got {_show(value)}")
        if maximum is not None and value > maximum:
            raise self.error(name, f"must be <= {maximum:g}, got {_show(value)}")
        return float(value)

    def integer(self, name: str, default: Any = ..., *, minimum: int | None = None,
                maximum: int | None = None) -> int:
        """An integer within the given bounds."""
        value = self.raw(name, default)
        if isinstance(value, bool) or not isinstance(value, int):
            kind = "a positive integer" if minimum == 1 else "an integer"
            raise self.error(name, f"must be {kind}, got {_show(value)}")
        if minimum is not None and value < minimum:
            raise self.error(name, f"must be >= {minimum}, got {value}")
        if maximum is not None and value > maximum:
            raise self.error(name, f"must be <= {maximum}, got {value}")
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

    @overload
    def sub(self, name: str, *, required: Literal[True] = True) -> "Fields": ...

    @overload
    def sub(self, name: str, *, required: bool) -> "Fields | None": ...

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


def _kind(value: Any) -> str:
    return "nothing (an empty file)" if value is None else type(value).__name__


def _show(value: Any) -> str:
    if isinstance(value, (dict, list)):
        text = repr(value)
        return text if len(text) <= 60 else text[:57] + "..."
    return repr(value)
