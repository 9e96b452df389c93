"""Plant configurations: loading, validation, editing and saving.

A configuration describes the robots, their hydraulic cylinders, the friction
model, the carried object, the optional ground and the initial-state rule.
Configurations are TOML files (the canonical benchmark ships as
``cohydra/data/magnum.toml``) with SI units; keys whose names end in ``_deg``
are in degrees; ``initial.pose`` is (x m, y m, ψ rad).

Validation is done by the Rust core, which returns the normalized document
(every default filled in) or raises :class:`~cohydra.errors.ConfigError`
naming the offending field with a dotted path such as
``robots[1].link_masses[2]``. Non-finite numbers cannot travel through JSON,
so they are caught here, with the same kind of path.
"""

from __future__ import annotations

import functools
import json
import math
import os
import re
import sys
from collections.abc import Mapping
from importlib import resources
from pathlib import Path
from typing import Any, Union

from . import _toml
from ._common import EqualByData, tree_copy
from ._native import pure
from .errors import ConfigError, StateError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on Python 3.10 only
    import tomli as tomllib

__all__ = ["Config", "load_config", "available_configs", "parse_path", "format_path"]

ConfigSource = Union[str, "os.PathLike[str]", Mapping[str, Any], "Config"]

_NAME = re.compile(r"^[A-Za-z0-9_-]+$")
_PATH = re.compile(r"^[A-Za-z_]\w*(\[\d+\])*(\.[A-Za-z_]\w*(\[\d+\])*)*$")
_TOKEN = re.compile(r"([A-Za-z_]\w*)|\[(\d+)\]")
_FIELD_PREFIX = re.compile(r"^invalid configuration field `[^`]*`: ")
_UNKNOWN = re.compile(r"unknown field `([^`]+)`")
_JSON_POSITION = re.compile(r" at line \d+ column \d+")
#: Largest integer magnitude a configuration document may hold (2⁶³ − 1, the core's integers; every
#: numeric field's domain ends far below it).
_INT_MAX = 2**63 - 1


# --------------------------------------------------------------------------- paths


def parse_path(path: str) -> list[str | int]:
    """Split a dotted field path into keys and list indices.

    ``"robots[1].actuators[0].stroke"`` becomes ``["robots", 1, "actuators", 0, "stroke"]``.

    Raises
    ------
    ConfigError
        If the path is malformed.
    """
    if not isinstance(path, str) or not _PATH.match(path):
        raise ConfigError(f"malformed field path {path!r}", field=str(path))
    return [m.group(1) if m.group(1) is not None else int(m.group(2)) for m in _TOKEN.finditer(path)]


def format_path(tokens: list[str | int]) -> str:
    """Join keys and indices back into a dotted path (inverse of :func:`parse_path`)."""
    out = ""
    for tok in tokens:
        if isinstance(tok, int):
            out += f"[{tok}]"
        else:
            out += ("." if out else "") + tok
    return out


def set_path(data: Any, path: str, value: Any) -> None:
    """Set the dotted ``path`` (``"robots[1].alpha"``) in nested dicts and lists to ``value``, creating
    missing tables on the way; ``None`` removes the key (so that its default applies). A malformed
    or unreachable path raises :class:`ConfigError` naming the part of the path that fails."""
    tokens = parse_path(path)
    node: Any = data
    for depth, tok in enumerate(tokens[:-1]):
        nxt = tokens[depth + 1]
        if isinstance(tok, int):
            if not isinstance(node, list) or not 0 <= tok < len(node):
                raise ConfigError("index out of range", field=format_path(tokens[: depth + 1]))
            node = node[tok]
        else:
            if not isinstance(node, dict):
                raise ConfigError("is not a table", field=format_path(tokens[:depth]) or "<root>")
            if node.get(tok) is None:
                node[tok] = [] if isinstance(nxt, int) else {}
            node = node[tok]
    last = tokens[-1]
    if isinstance(last, int):
        if not isinstance(node, list) or not 0 <= last < len(node):
            raise ConfigError("index out of range", field=path)
        node[last] = value
    elif not isinstance(node, dict):
        raise ConfigError("is not a table", field=format_path(tokens[:-1]))
    elif value is None:
        node.pop(last, None)
    else:
        node[last] = value


# --------------------------------------------------------------------------- checks


def _to_plain(value: Any, path: list[str | int]) -> Any:
    """Convert to plain JSON-able Python values, rejecting non-finite numbers.

    NumPy arrays and scalars become lists and Python numbers, tuples become
    lists. A NaN or infinity raises :class:`ConfigError` naming its path.
    """
    if type(value).__module__ == "numpy":
        value = value.tolist()
    if isinstance(value, Mapping):
        out = {}
        for key, val in value.items():
            if not isinstance(key, str):
                raise ConfigError(f"keys must be strings, got {key!r}", field=format_path(path) or "<root>")
            out[key] = _to_plain(val, path + [key])
        return out
    if isinstance(value, (list, tuple)):
        return [_to_plain(v, path + [i]) for i, v in enumerate(value)]
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) > _INT_MAX:
        raise ConfigError(f"must be at most {_INT_MAX:.3e} in magnitude, got an integer of {len(str(abs(value)))} digits",
                          field=format_path(path))
    if value is None or isinstance(value, (bool, int, str)):
        return value
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ConfigError(f"must be finite, got {value}", field=format_path(path))
        return value
    raise ConfigError(f"unsupported value of type {type(value).__name__}", field=format_path(path))


def _fix_unknown_field(err: ConfigError) -> ConfigError:
    """Make an unknown-key error name the key itself (``object.bogus``, not ``object``)."""
    match = _UNKNOWN.search(err.message)
    if not match:
        return err
    key = match.group(1)
    parent = (err.field or "").strip()
    if parent in ("", ".", "<root>", "<toml>"):
        field = key
    elif parent == key or parent.endswith("." + key):
        return err
    else:
        field = f"{parent}.{key}"
    return ConfigError(_FIELD_PREFIX.sub("", err.message), field=field)


def _validate(data: Mapping[str, Any], source: str | None = None) -> dict[str, Any]:
    """Validate a raw configuration mapping with the Rust core; return it normalized."""
    if not isinstance(data, Mapping):
        raise ConfigError(f"a configuration must be a mapping, got {type(data).__name__}")
    plain = _to_plain(data, [])
    try:
        text = pure("validate_config", json.dumps(plain, allow_nan=False))
    except StateError as err:
        # the only state the validation builds is the initial one: an
        # unreachable initial pose is a configuration error
        raise ConfigError(str(err), field="initial.pose") from None
    except ConfigError as err:
        fixed = _fix_unknown_field(err)
        # the message without the core's "invalid configuration field `…`: " (the field is kept apart, so
        # that a caller which prefixes it, e.g. `plant.changes.`, does not repeat it) and without positions
        # in the internal JSON text, which mean nothing to the user
        fixed = ConfigError(_FIELD_PREFIX.sub("", _JSON_POSITION.sub("", fixed.message)), field=fixed.field)
        if source and source not in fixed.message:
            fixed = ConfigError(f"{_FIELD_PREFIX.sub('', fixed.message)} (in {source})", field=fixed.field)
        raise fixed from None
    out: dict[str, Any] = json.loads(text)
    return out


# --------------------------------------------------------------------------- loading


def available_configs() -> list[str]:
    """Names of the configurations shipped with cohydra (``"magnum"``, ...)."""
    return list(_shipped_configs())


@functools.lru_cache(maxsize=1)
def _shipped_configs() -> tuple[str, ...]:
    # part of the installed package: listed once per process
    data = resources.files("cohydra").joinpath("data")
    return tuple(sorted(p.name[: -len(".toml")] for p in data.iterdir() if p.name.endswith(".toml")))


@functools.lru_cache(maxsize=64)
def _parse_toml(text: str) -> dict[str, Any]:
    return tomllib.loads(text)


def _read_toml(text: str, label: str) -> dict[str, Any]:
    """Parse TOML text (each distinct text once; a fresh copy each call); a syntax error becomes a
    ConfigError naming ``label``."""
    try:
        return tree_copy(_parse_toml(text))
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"TOML syntax error in {label}: {exc}") from None


def load_config(source: ConfigSource = "magnum") -> Config:
    """Load and validate a plant configuration.

    Parameters
    ----------
    source:
        * the name of a shipped configuration, e.g. ``"magnum"`` (the canonical
          benchmark of two mirrored Magnum-like arms carrying an 80 kg box);
        * a path to a TOML file;
        * a mapping with the same structure as the TOML document;
        * an existing :class:`Config` (returned unchanged).

    Returns
    -------
    Config
        The validated configuration with every default filled in.

    Raises
    ------
    ConfigError
        For a missing file, a TOML syntax error (naming the file) or an invalid
        value (naming the field, e.g. ``robots[0].link_masses[1]``).
    """
    if isinstance(source, Config):
        return source
    if isinstance(source, Mapping):
        return Config._from_normalized(_validate(source), None)
    if isinstance(source, (str, os.PathLike)):
        text_source = os.fspath(source)
        if _NAME.match(text_source) and text_source in available_configs():
            res = resources.files("cohydra").joinpath("data", f"{text_source}.toml")
            label = f"{text_source}.toml"
            raw = _read_toml(res.read_text(encoding="utf-8"), label)
            return Config._from_normalized(_validate(raw, label), text_source)
        path = Path(text_source)
        if not path.is_file():
            raise ConfigError(
                f"no configuration file {text_source!r}, and no shipped configuration of that name "
                f"(shipped: {', '.join(available_configs())})"
            )
        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise ConfigError(f"cannot read {path}: {exc}") from None
        raw = _read_toml(text, str(path))
        return Config._from_normalized(_validate(raw, str(path)), str(path))
    raise ConfigError(
        f"cannot load a configuration from a {type(source).__name__}; "
        "give a name, a path, a mapping or a Config"
    )


# --------------------------------------------------------------------------- Config


class _Dotted(EqualByData):
    """Read access by dotted path to a normalized mapping ``self._data`` (copies out), shared by
    :class:`Config` and the rig's :class:`cohydra.rig.RigConfig`."""

    __slots__ = ()
    _data: dict[str, Any]

    def __getitem__(self, key: str) -> Any:
        """Value at a top-level key or a dotted path (``"robots[0].alpha"``), copied."""
        node: Any = self._data
        for tok in parse_path(key) if isinstance(key, str) else [key]:
            try:
                node = node[tok]
            except (KeyError, IndexError, TypeError):
                raise KeyError(key) from None
        return tree_copy(node)

    def _peek(self, key: str) -> Any:
        """The value at a top-level key, not copied: for the package's own read-only use (the metrics
        read the robots' parameters several times a run; a deep copy each time was most of a run's
        Python time). Callers must not modify it."""
        return self._data[key]

    def get(self, key: str, default: Any = None) -> Any:
        """Like :meth:`__getitem__`, with a default for a missing key."""
        try:
            return self[key]
        except (KeyError, ConfigError):
            return default

    def __contains__(self, key: object) -> bool:
        """Whether a top-level key or dotted path exists."""
        return isinstance(key, str) and self.get(key, _MISSING) is not _MISSING

    def to_dict(self) -> dict[str, Any]:
        """A deep copy of the normalized configuration."""
        return tree_copy(self._data)

    def to_json(self) -> str:
        """The normalized configuration as JSON (what the Rust core reads)."""
        return json.dumps(self._data)


class Config(_Dotted):
    """A validated, normalized plant configuration.

    A Config is immutable in practice: :attr:`data`, :meth:`to_dict` and item
    access return copies, and :meth:`with_changes` / :meth:`replace` return a
    new, re-validated Config.

    Examples
    --------
    >>> cfg = load_config("magnum")
    >>> cfg["object.mass"]
    80.0
    >>> heavy = cfg.with_changes({"object.mass": 90.0, "robots[1].alpha": 0.4, "robots[0].alpha": 0.6})
    """

    __slots__ = ("_data", "_source")

    def __init__(self, data: Mapping[str, Any], source: str | None = None) -> None:
        """Validate ``data`` (a mapping shaped like the TOML document)."""
        self._data: dict[str, Any] = _validate(data)
        self._source = source

    @classmethod
    def _from_normalized(cls, data: dict[str, Any], source: str | None) -> Config:
        """Wrap an already validated, normalized mapping without re-validating it."""
        obj = cls.__new__(cls)
        obj._data = data
        obj._source = source
        return obj

    # ------------------------------------------------------------------ access

    @property
    def data(self) -> dict[str, Any]:
        """The normalized configuration as nested dicts and lists (a copy)."""
        return tree_copy(self._data)

    @property
    def source(self) -> str | None:
        """Where the configuration came from (shipped name or file path), if known."""
        return self._source

    @property
    def name(self) -> str:
        """The configuration's ``name`` field, else the file stem, else ``""``."""
        name = self._data.get("name") or ""
        if not name and self._source:
            name = Path(self._source).stem
        return name

    @property
    def n_robots(self) -> int:
        """Number of robots."""
        return len(self._data["robots"])

    @property
    def n_cylinders(self) -> int:
        """Number of hydraulic cylinders (three per robot)."""
        return sum(len(r.get("actuators", ())) for r in self._data["robots"])

    # ------------------------------------------------------------------ editing

    def with_changes(self, changes: Mapping[str, Any]) -> Config:
        """Return a new validated Config with some fields changed.

        Parameters
        ----------
        changes:
            Mapping from dotted paths (``"object.mass"``, ``"robots[1].alpha"``,
            ``"robots[0].actuators[2].stroke"``, ``"initial.pose[1]"``) to new
            values. A value of ``None`` removes the key, so that its default applies.

        Raises
        ------
        ConfigError
            For a malformed or unreachable path, or if the result is invalid.
        """
        data = tree_copy(self._data)
        for path, value in changes.items():
            set_path(data, path, value)
        return Config._from_normalized(_validate(data), self._source)

    def replace(self, **changes: Any) -> Config:
        """Keyword form of :meth:`with_changes`; ``__`` separates levels.

        ``cfg.replace(gravity=9.8, object__mass=90.0)`` is
        ``cfg.with_changes({"gravity": 9.8, "object.mass": 90.0})``.
        """
        return self.with_changes({key.replace("__", "."): val for key, val in changes.items()})

    # ------------------------------------------------------------------ output

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the normalized configuration as a TOML file; return its path."""
        target = Path(path)
        target.parent.mkdir(parents=True, exist_ok=True)
        header = (
            f"cohydra plant configuration {self.name!r} (normalized, defaults filled in).\n"
            "SI units (radians); keys ending in _deg are in degrees."
        )
        target.write_text(_toml.dumps(self._data, header), encoding="utf-8")
        return target

    def __repr__(self) -> str:
        """Short description: name, robots, cylinders, payload, friction, ground."""
        obj = self._data.get("object", {})
        friction = self._data.get("friction", {}).get("model")
        ground = self._data.get("ground", {}).get("enabled")
        return (
            f"Config(name={self.name!r}, robots={self.n_robots}, cylinders={self.n_cylinders}, "
            f"object_mass={obj.get('mass')} kg, friction={friction!r}, ground={ground})"
        )


_MISSING = object()
