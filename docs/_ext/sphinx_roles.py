"""A griffe extension for the API reference (mkdocs.yml): the package's docstrings in Markdown.

The docstrings cross-reference with Sphinx roles (``:class:`~cohydra.SimResult```, ``:meth:`with_changes```,
``:mod:`.run```) and introduce literal blocks with a trailing ``::``. Markdown knows neither, so this
extension rewrites them when griffe has loaded the package, before any docstring is parsed:

* a role becomes an optional cross-reference (mkdocs-autorefs): a link to the object's entry when the
  reference documents it, plain code otherwise (private helpers, the report modules); ``~`` shows the
  last component only, as in Sphinx. Names are resolved in the scope of the docstring's object
  (members, imports, parents), relative ``.module`` names against its package.
* ``text::`` before an indented block becomes ``text:`` (the block is a Markdown code block already); a
  line of only ``::`` is dropped.

Nothing is written back to the sources.
"""

from __future__ import annotations

import html
import re
from typing import Any

import griffe

_ROLE = re.compile(r":(?:class|func|meth|attr|mod|data|obj|exc):`(?P<target>[^`]+)`")


def _lookup(pkg: griffe.Module, path: str) -> griffe.Object | griffe.Alias | None:
    """The object at the absolute dotted ``path`` inside ``pkg``, or None."""
    parts = path.split(".")
    if parts[0] != pkg.name:
        return None
    obj: Any = pkg
    for part in parts[1:]:
        try:
            obj = obj.members[part]
        except (KeyError, AttributeError, griffe.AliasResolutionError, griffe.CyclicAliasError):
            return None
    return obj


def _canonical(obj: griffe.Object | griffe.Alias) -> str:
    try:
        return obj.final_target.path if obj.is_alias else obj.path
    except (griffe.AliasResolutionError, griffe.CyclicAliasError):
        return obj.path


def _resolve(scope: griffe.Object, pkg: griffe.Module, target: str) -> str:
    """The full dotted path ``target`` names in the docstring of ``scope`` (``target`` itself if unknown)."""
    if target.startswith("."):  # relative to the package of the docstring's module
        module = scope.module
        base = module if module.is_init_module else module.parent
        path = f"{base.path if base is not None else pkg.name}{target}"
    else:
        head, _, rest = target.partition(".")
        try:
            path = scope.resolve(head) + (f".{rest}" if rest else "")
        except griffe.NameResolutionError:
            path = target
    obj = _lookup(pkg, path)
    return _canonical(obj) if obj is not None else path


def _roles(text: str, scope: griffe.Object, pkg: griffe.Module) -> str:
    def replace(match: re.Match[str]) -> str:
        target = match["target"].strip()
        short = target.startswith("~")
        target = target.lstrip("~")
        shown = target.rsplit(".", 1)[-1] if short else target.lstrip(".")
        ident = _resolve(scope, pkg, target)
        return (f'<autoref identifier="{html.escape(ident)}" optional>'
                f"<code>{html.escape(shown)}</code></autoref>")

    return _ROLE.sub(replace, text)


def _literal_blocks(text: str) -> str:
    lines = text.split("\n")
    out: list[str] = []
    for i, line in enumerate(lines):
        if line.rstrip().endswith("::"):
            indent = len(line) - len(line.lstrip())
            following = next((ln for ln in lines[i + 1:] if ln.strip()), "")
            if len(following) - len(following.lstrip()) > indent:  # a literal block follows
                stripped = line.rstrip()[:-2].rstrip()
                if stripped.strip():
                    out.append(stripped + ":")
                continue
        out.append(line)
    return "\n".join(out)


class SphinxRoles(griffe.Extension):
    """Rewrite Sphinx roles and ``::`` literal-block markers in every docstring of the package."""

    def on_package(self, *, pkg: griffe.Module, **kwargs: Any) -> None:
        seen: set[int] = set()

        def walk(obj: griffe.Object) -> None:
            if id(obj) in seen:
                return
            seen.add(id(obj))
            if obj.docstring is not None:
                obj.docstring.value = _roles(_literal_blocks(obj.docstring.value), obj, pkg)
            for member in obj.members.values():
                if not member.is_alias:
                    walk(member)  # type: ignore[arg-type]

        walk(pkg)
