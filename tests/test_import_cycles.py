"""The dependency graph has no cycle: Rust modules of every crate and the modules of the Python package.

Rust: each ``use crate::a::b`` / ``crate::a::b::`` path in a file of ``crates/*/src`` is an edge from
that file's module to the deepest module the path names (``mod.rs`` files, which only re-export,
are skipped as sources). Python: every ``import`` / ``from … import`` in ``python/cohydra``,
function-level ones included (a lazy import hides a cycle, it does not remove it). A cycle is any
strongly connected component with more than one module.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
_CRATE_PATH = re.compile(r"\bcrate((?:::[a-z_][a-z0-9_]*)+)")
_USE_GROUP = re.compile(r"\buse\s+crate::([a-z_][a-z0-9_:]*)::\{([^;]*)\};", re.S)


def strongly_connected(graph: dict[str, set[str]]) -> list[list[str]]:
    """Tarjan's components with more than one node (the cycles), sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []
    counter = [0]

    def visit(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return sorted(out)


def rust_graph(src: Path) -> dict[str, set[str]]:
    """Module → modules it uses, for one crate's ``src`` folder."""
    modules = {}
    for path in src.rglob("*.rs"):
        rel = path.relative_to(src).with_suffix("")
        parts = [p for p in rel.parts if p not in ("lib", "mod")]
        modules["::".join(parts)] = path
    graph: dict[str, set[str]] = {m: set() for m in modules}

    def resolve(path: str) -> str | None:
        parts = path.split("::")
        while parts:
            name = "::".join(parts)
            if name in modules:
                return name
            parts.pop()
        return None

    for name, path in modules.items():
        if path.name in ("mod.rs", "lib.rs"):
            continue
        text = re.sub(r"//[^\n]*", "", path.read_text(encoding="utf-8"))
        text = text.split("#[cfg(test)]")[0]  # unit tests may use anything
        targets = [m.group(1)[2:] for m in _CRATE_PATH.finditer(text)]
        for group in _USE_GROUP.finditer(text):
            targets += [f"{group.group(1)}::{item.strip().split('::')[0]}" for item in group.group(2).split(",")
                        if item.strip()]
        for target in targets:
            dep = resolve(target)
            if dep is not None and dep != name:
                graph[name].add(dep)
    return graph


def python_graph(pkg: Path) -> dict[str, set[str]]:
    """Module → package modules it imports (``cohydra.x``), including imports inside functions."""
    names = {}
    for path in pkg.rglob("*.py"):
        rel = path.relative_to(pkg.parent).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__init__":
            parts.pop()
        names[".".join(parts)] = path
    graph: dict[str, set[str]] = {n: set() for n in names}
    for name, path in names.items():
        is_pkg = path.name == "__init__.py"
        base = name.split(".") if is_pkg else name.split(".")[:-1]
        tree = ast.parse(path.read_text(encoding="utf-8"))
        typing_only = {id(n) for block in ast.walk(tree) if _is_type_checking(block)
                       for stmt in block.body for n in ast.walk(stmt)}
        for node in ast.walk(tree):
            if id(node) in typing_only:  # `if TYPE_CHECKING:` imports never run
                continue
            found: list[str] = []
            if isinstance(node, ast.Import):
                found = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    anchor = base[: len(base) - node.level + 1]
                    mod = ".".join(anchor + ([node.module] if node.module else []))
                else:
                    mod = node.module or ""
                found = [f"{mod}.{a.name}" for a in node.names] + [mod]
            for target in found:
                parts = target.split(".")
                while parts and ".".join(parts) not in names:
                    parts.pop()
                dep = ".".join(parts)
                # a module importing its own package (`from . import x` resolves to `cohydra.x`) is no edge
                if parts and dep != name and not name.startswith(dep + "."):
                    graph[name].add(dep)
    return graph


def _is_type_checking(node: ast.AST) -> bool:
    return isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test)


def test_the_cycle_finder_finds_a_cycle() -> None:
    assert strongly_connected({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert strongly_connected({"a": {"b"}, "b": set()}) == []


def test_rust_crates_have_no_import_cycle() -> None:
    for src in sorted(ROOT.glob("crates/*/src")):
        cycles = strongly_connected(rust_graph(src))
        assert not cycles, f"{src.parent.name}: modules that use each other: {cycles}"


def test_python_package_has_no_import_cycle() -> None:
    cycles = strongly_connected(python_graph(ROOT / "python" / "cohydra"))
    assert not cycles, f"modules that import each other: {cycles}"
