"""The type stub ``python/cohydra/_core.pyi`` describes the compiled module ``cohydra._core`` exactly.

The stub is parsed with :mod:`ast` (not imported) and compared with the runtime module: the same
names (functions, classes and aliases of classes; dunder attributes such as ``__doc__`` aside),
and for every function, class constructor and method the same parameter names in the same order,
the same parameters with defaults and the same default values, as :func:`inspect.signature` reads
them from the extension's text signatures. Class attributes declared as properties in the stub
must be properties (getset descriptors) at runtime. A function added to the bindings without a stub
entry, a renamed parameter or a changed default fails here.
"""

from __future__ import annotations

import ast
import inspect
from pathlib import Path
from typing import Any

import pytest
from cohydra._native import core

STUB = Path(__file__).resolve().parents[1] / "python" / "cohydra" / "_core.pyi"

#: (name, has default, default) per parameter, in order.
Params = list[tuple[str, bool, Any]]


def _is_type_alias(node: ast.stmt) -> bool:
    return isinstance(node, ast.AnnAssign) and "TypeAlias" in ast.unparse(node.annotation)


def _stub_params(func: ast.FunctionDef, *, method: bool) -> Params:
    """The parameters of a stub function (``self``/``cls`` of a method left out)."""
    args = func.args
    assert not (args.vararg or args.kwarg or args.kwonlyargs), f"{func.name}: only plain parameters are expected"
    positional = args.posonlyargs + args.args
    if method:
        positional = positional[1:]
    defaults: list[ast.expr | None] = [None] * (len(args.posonlyargs + args.args) - len(args.defaults))
    defaults += list(args.defaults)
    if method:
        defaults = defaults[1:]
    return [(a.arg, d is not None, ast.literal_eval(d) if d is not None else None) for a, d in zip(positional, defaults)]


def _runtime_params(obj: Any) -> Params:
    """The parameters of a runtime callable (``self`` of a method descriptor left out)."""
    out: Params = []
    for p in inspect.signature(obj).parameters.values():
        if p.name == "self" and p.kind is inspect.Parameter.POSITIONAL_ONLY:
            continue
        assert p.kind in (inspect.Parameter.POSITIONAL_ONLY, inspect.Parameter.POSITIONAL_OR_KEYWORD), (obj, p)
        has_default = p.default is not inspect.Parameter.empty
        out.append((p.name, has_default, p.default if has_default else None))
    return out


class Stub:
    """The top-level entries of a stub: functions, classes (with their methods and properties), class
    aliases (``Plant = RsPlant``) and constants (``NAME: int``)."""

    def __init__(self, source: str) -> None:
        self.functions: dict[str, ast.FunctionDef] = {}
        self.classes: dict[str, ast.ClassDef] = {}
        self.aliases: dict[str, str] = {}
        self.constants: set[str] = set()
        for node in ast.parse(source).body:
            if isinstance(node, ast.FunctionDef):
                self.functions[node.name] = node
            elif isinstance(node, ast.ClassDef):
                self.classes[node.name] = node
            elif isinstance(node, ast.Assign) and isinstance(node.value, ast.Name):
                for target in node.targets:
                    assert isinstance(target, ast.Name)
                    self.aliases[target.id] = node.value.id
            elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name) and not _is_type_alias(node):
                self.constants.add(node.target.id)
            elif not (isinstance(node, (ast.Import, ast.ImportFrom, ast.Expr)) or _is_type_alias(node)):
                raise AssertionError(f"unexpected stub entry: {ast.unparse(node)}")

    @property
    def names(self) -> set[str]:
        return set(self.functions) | set(self.classes) | set(self.aliases) | self.constants


def _members(cls: ast.ClassDef) -> tuple[dict[str, ast.FunctionDef], set[str]]:
    """The methods (``__new__`` included) and the properties of a stub class."""
    methods: dict[str, ast.FunctionDef] = {}
    props: set[str] = set()
    for node in cls.body:
        if isinstance(node, ast.FunctionDef):
            if any(isinstance(d, ast.Name) and d.id == "property" for d in node.decorator_list):
                props.add(node.name)
            else:
                methods[node.name] = node
    return methods, props


def _runtime_names(mod: Any) -> set[str]:
    return {n for n in dir(mod) if not (n.startswith("__") and n.endswith("__"))}


def compare(stub: Stub, mod: Any) -> list[str]:
    """Every difference between the stub and the runtime module, as readable lines (none: they agree)."""
    problems: list[str] = []
    runtime = _runtime_names(mod)
    for name in sorted(runtime - stub.names):
        problems.append(f"{name}: in the runtime module, missing from the stub")
    for name in sorted(stub.names - runtime):
        problems.append(f"{name}: in the stub, missing from the runtime module")
    for name in sorted(stub.names & runtime):
        obj = getattr(mod, name)
        if name in stub.constants:
            if callable(obj):
                problems.append(f"{name}: a constant in the stub, a {type(obj).__name__} at runtime")
        elif name in stub.aliases:
            target = getattr(mod, stub.aliases[name], None)
            if obj is not target:
                problems.append(f"{name}: the stub makes it an alias of {stub.aliases[name]}, the runtime does not")
        elif name in stub.functions:
            if inspect.isclass(obj) or not callable(obj):
                problems.append(f"{name}: a function in the stub, a {type(obj).__name__} at runtime")
                continue
            want, got = _runtime_params(obj), _stub_params(stub.functions[name], method=False)
            if want != got:
                problems.append(f"{name}: stub parameters {got}, runtime {want}")
        else:
            if not inspect.isclass(obj):
                problems.append(f"{name}: a class in the stub, a {type(obj).__name__} at runtime")
                continue
            problems += _compare_class(name, stub.classes[name], obj)
    return problems


def _compare_class(name: str, node: ast.ClassDef, cls: type) -> list[str]:
    problems: list[str] = []
    methods, props = _members(node)
    ctor = methods.pop("__new__", None) or methods.pop("__init__", None)
    if ctor is None:
        problems.append(f"{name}: the stub has no __new__/__init__")
    else:
        want, got = _runtime_params(cls), _stub_params(ctor, method=True)
        if want != got:
            problems.append(f"{name}(): stub parameters {got}, runtime {want}")
    own = {n: v for n, v in vars(cls).items() if not (n.startswith("__") and n.endswith("__"))}
    runtime_props = {n for n, v in own.items() if inspect.isgetsetdescriptor(v) or isinstance(v, property)}
    runtime_methods = {n for n in own if n not in runtime_props}
    stub_methods = {n for n in methods if not (n.startswith("__") and n.endswith("__"))}
    for member in sorted(runtime_props ^ props):
        where = "runtime" if member in runtime_props else "stub"
        problems.append(f"{name}.{member}: a property only in the {where}")
    for member in sorted(runtime_methods ^ stub_methods):
        where = "runtime" if member in runtime_methods else "stub"
        problems.append(f"{name}.{member}: a method only in the {where}")
    for member in sorted(runtime_methods & stub_methods):
        want, got = _runtime_params(getattr(cls, member)), _stub_params(methods[member], method=True)
        if want != got:
            problems.append(f"{name}.{member}: stub parameters {got}, runtime {want}")
    for member in sorted(n for n in methods if n.startswith("__") and n not in ("__new__", "__init__")):
        if member not in vars(cls):
            problems.append(f"{name}.{member}: in the stub, not defined by the runtime class")
    return problems


@pytest.fixture(scope="module")
def stub() -> Stub:
    return Stub(STUB.read_text(encoding="utf-8"))


def test_stub_matches_the_runtime_module(stub: Stub) -> None:
    problems = compare(stub, core())
    assert not problems, "the stub and cohydra._core differ:\n" + "\n".join(problems)


def test_the_comparison_finds_differences(stub: Stub) -> None:
    """The check can fail: a renamed parameter, a dropped default, a missing function or method."""
    source = STUB.read_text(encoding="utf-8")
    for old, new, expected in [
        ("def validate_config(config_json: str)", "def validate_config(config: str)", "validate_config: stub"),
        ('valve_side: str = "mean"', "valve_side: str", "plant_linear: stub"),
        ("rel: float = 1e-6", "rel: float = 1e-5", "rig_loop_jacobian: stub"),
        ("def fmu_binary() -> bytes: ...\n", "", "fmu_binary: in the runtime module"),
        ("    def wait(self, timeout: float, at_least: int = 1) -> bool: ...\n", "", "BatchRun.wait: a method only in the runtime"),
        ("    def sample_finished(self, done: int)", "    def sample_finished(self, n: int)", "CancelToken.sample_finished"),
        ("    @property\n    def n_states(self) -> int: ...\n", "    def n_states(self) -> int: ...\n",
         "RsPlant.n_states: a property only in the runtime"),
        ("\nPlant = RsPlant\n", "\n", "Plant: in the runtime module"),
    ]:
        assert old in source, old
        problems = compare(Stub(source.replace(old, new, 1)), core())
        assert any(p.startswith(expected) for p in problems), (old, problems)
