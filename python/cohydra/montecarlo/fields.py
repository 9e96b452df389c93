"""The varied fields of a Monte-Carlo study: a dotted path below the scenario (``plant.object.mass``,
``plant.robots[*].alpha``, ``plant.friction.{f_st,f_sl}``) resolved to its scenario change paths and nominal
values (:func:`resolve_field`, :class:`Field`)."""

from __future__ import annotations

import copy
import re
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from ..errors import ConfigError
from ..scenario import Scenario
from .distributions import Dist

__all__ = ["Field", "resolve_field"]

_SECTIONS = ("plant", "controller", "reference", "simulation", "rig")
_MISSING = object()
_FIELD_PATH = re.compile(r"^[A-Za-z_]\w*(?:\[(?:\d+|\*)\])*(?:\.[A-Za-z_]\w*(?:\[(?:\d+|\*)\])*)*$")
_FIELD_TOKEN = re.compile(r"([A-Za-z_]\w*)|\[(\d+|\*)\]")


def _expand(node: Any, tokens: list[Any], prefix: list[Any], field: str) -> list[tuple[list[Any], Any]]:
    """Concrete paths (tokens) and nominal values for a path with ``*`` indices; missing → _MISSING."""
    if not tokens:
        return [(prefix, copy.deepcopy(node))]
    tok, rest = tokens[0], tokens[1:]
    if tok == "*":
        if not isinstance(node, list) or not node:
            raise ConfigError("[*] needs a non-empty list here", field=field)
        out = []
        for i, child in enumerate(node):
            out += _expand(child, rest, prefix + [i], field)
        return out
    if isinstance(tok, int):
        if not isinstance(node, list) or not 0 <= tok < len(node):
            raise ConfigError(f"index {tok} out of range", field=field)
        return _expand(node[tok], rest, prefix + [tok], field)
    if not isinstance(node, Mapping) or tok not in node:
        if any(t == "*" for t in rest):
            raise ConfigError("no such field", field=field)
        return [(prefix + tokens, _MISSING)]
    return _expand(node[tok], rest, prefix + [tok], field)


def field_tokens(path: str) -> list[Any]:
    """The keys and list indices of a dotted path with concrete indices (``robots[0].alpha`` →
    ``["robots", 0, "alpha"]``)."""
    return [m.group(1) if m.group(1) else int(m.group(2)) for m in _FIELD_TOKEN.finditer(path)]


def _fmt_tokens(tokens: list[Any]) -> str:
    out = ""
    for t in tokens:
        out += f"[{t}]" if isinstance(t, int) else ("." if out else "") + str(t)
    return out


@dataclass
class Field:
    """A varied field: its name, distribution (None: from the cases table) and concrete targets."""

    name: str
    dist: Dist | None
    targets: list[tuple[str, Any]]  # (scenario change path, nominal value)

    @property
    def column(self) -> str:
        """The table column of this field (``scale:<name>`` for a scale form)."""
        return f"scale:{self.name}" if self.dist is not None and self.dist.relative else self.name

    def changes(self, value: Any) -> dict[str, Any]:
        """Scenario changes for one drawn value."""
        out = {}
        for path, nominal in self.targets:
            if self.dist is not None and self.dist.relative:
                out[path] = _scaled(nominal, value)
            else:
                out[path] = value
        return out


def _scaled(nominal: Any, factor: float) -> Any:
    if isinstance(nominal, list):
        return [_scaled(v, factor) for v in nominal]
    return float(nominal) * float(factor)


_BRACES = re.compile(r"\{([^{}]*)\}")


def resolve_field(name: str, base: Scenario, dist: Dist | None) -> Field:
    """Map a field name to its scenario change paths; errors name the field.

    ``{a,b}`` in a name is a group: ``plant.friction.{f_st,f_sl}`` varies both with one draw.
    """
    if not isinstance(name, str) or not name:
        raise ConfigError(f"a varied field is a dotted path, got {name!r}", field=str(name))
    group = _BRACES.search(name)
    if group:
        parts = [p.strip() for p in group.group(1).split(",")]
        if len(parts) < 2 or not all(parts):
            raise ConfigError("a group {a,b,...} needs at least two names", field=name)
        targets: list[tuple[str, Any]] = []
        for part in parts:
            sub = name[:group.start()] + part + name[group.end():]
            try:
                targets += resolve_field(sub, base, dist).targets
            except ConfigError as err:
                raise ConfigError(f"{err.message} (in {sub!r})", field=name) from None
        return Field(name, dist, targets)
    section = re.split(r"[.\[]", name, maxsplit=1)[0]
    rest = name[len(section):].lstrip(".")
    if section not in _SECTIONS or not rest:
        raise ConfigError(f"unknown field {name!r}: a varied field starts with "
                          f"{', '.join(s + '.' for s in _SECTIONS)} (e.g. plant.object.mass, controller.k_d)",
                          field=name)
    if not _FIELD_PATH.match(rest):
        raise ConfigError(f"malformed field path {name!r}", field=name)
    tokens: list[Any] = [m.group(1) if m.group(1) else ("*" if m.group(2) == "*" else int(m.group(2)))
                         for m in _FIELD_TOKEN.finditer(rest)]
    rig = getattr(base, "plant_kind", "planar") == "rig"
    if section == "rig" and not rig:
        raise ConfigError(f"{name!r}: rig.* fields exist only in rig scenarios (plant.kind = \"rig\")", field=name)
    if section == "plant":
        if tokens[0] in ("config", "changes", "kind"):
            raise ConfigError("vary the plant through its configuration fields (plant.object.mass), "
                              "not plant.config / plant.changes / plant.kind", field=name)
        root: Any = base.plant_config.to_dict()
        found = _expand(root, tokens, [], name)
        # a rig scenario keeps its plant fields directly under [plant]
        targets = [(f"plant.{_fmt_tokens(p)}" if rig else f"plant.changes.{_fmt_tokens(p)}", nom) for p, nom in found]
    else:
        root = base.to_dict()[section]
        if section == "controller" and tokens[0] == "type":
            raise ConfigError("the controller type cannot be varied", field=name)
        found = _expand(root, tokens, [], name)
        targets = [(f"{section}.{_fmt_tokens(p)}", nom) for p, nom in found]
    for path, nominal in targets:
        if nominal is _MISSING:
            if section == "plant":
                raise ConfigError(f"unknown field {name!r}: the plant configuration has no such field", field=name)
            if dist is not None and dist.relative:
                raise ConfigError(f"{name!r} has no nominal value in the scenario to scale", field=name)
        elif dist is not None and dist.relative and not _numeric(nominal):
            raise ConfigError(f"a scale form needs a numeric nominal value, {name!r} is {nominal!r}", field=name)
    return Field(name, dist, targets)


def _numeric(v: Any) -> bool:
    if isinstance(v, list):
        return bool(v) and all(_numeric(x) for x in v)
    return isinstance(v, (int, float)) and not isinstance(v, bool)
