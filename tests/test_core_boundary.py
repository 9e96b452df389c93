"""One run crosses into the core a small, fixed number of times, independent of its length.

Every callable of the extension module ``cohydra._core`` (functions, class constructors and
methods) is wrapped by a counter; two runs of the same scenario with very different numbers of
recorded samples must make the same calls. A per-sample call (e.g. ``Plant.outputs`` for each
recorded state) shows up as a count that grows with the run.
"""

from __future__ import annotations

import collections
from collections.abc import Iterator
from typing import Any

import cohydra
import pytest
from cohydra import scenario_spec
from cohydra._native import core, pure

#: The most calls a scenario run may make (configuration and scenario validation, reference
#: segments and evaluation, initial state, the run itself).
MAX_CALLS = 10


@pytest.fixture()
def counted(monkeypatch: pytest.MonkeyPatch) -> Iterator[collections.Counter[str]]:
    mod = core()
    counts: collections.Counter[str] = collections.Counter()

    def wrap(name: str, func: Any) -> Any:
        def counted_call(*args: Any, **kwargs: Any) -> Any:
            counts[name] += 1
            return func(*args, **kwargs)

        return counted_call

    for name in dir(mod):
        obj = getattr(mod, name)
        if name.startswith("__") or not callable(obj) or (isinstance(obj, type) and issubclass(obj, BaseException)):
            continue
        if isinstance(obj, type):
            for meth in dir(obj):
                if not meth.startswith("__") and callable(getattr(obj, meth, None)):
                    monkeypatch.setattr(obj, meth, wrap(f"{name}.{meth}", getattr(obj, meth)))
        monkeypatch.setattr(mod, name, wrap(name, obj))
    yield counts


def _calls(counts: collections.Counter[str], scenario: str, **overrides: Any) -> tuple[dict[str, int], int]:
    pure.cache_clear()  # a fresh process: nothing validated yet
    scenario_spec.clear_caches()
    counts.clear()
    res = cohydra.run(scenario, progress=False, **overrides)
    _ = res.metrics, res.summary()
    return dict(counts), len(res)


def test_the_counter_sees_a_per_sample_call(counted: collections.Counter[str]) -> None:
    """The counter can fail: calling Plant.outputs per recorded sample is counted once per sample."""
    res = cohydra.run("R13", progress=False, duration=0.05)
    counted.clear()
    plant = cohydra.Plant(res.config)
    for s in res["state"]:
        plant.outputs(s)
    assert sum(counted.values()) >= len(res)


@pytest.mark.parametrize(("scenario", "short", "long"), [
    ("R13", {"duration": 0.1}, {"duration": 0.6, "record_every": 1}),
    ("R15", {"mode": "sampled", "duration": 0.2}, {"mode": "sampled", "duration": 1.5}),
    ("R1", {"duration": 0.2}, {"duration": 2.0}),
    ("R17", {"duration": 0.2}, {"duration": 1.0}),
])
def test_calls_do_not_grow_with_the_run(counted: collections.Counter[str], scenario: str,
                                        short: dict[str, Any], long: dict[str, Any]) -> None:
    few, n_few = _calls(counted, scenario, **short)
    many, n_many = _calls(counted, scenario, **long)
    assert n_many >= 4 * n_few  # the long run records many more samples …
    assert few == many  # … with the same calls into the core
    assert sum(many.values()) <= MAX_CALLS, many


@pytest.mark.parametrize("scenario", ["R6", "R19"])
def test_the_metrics_come_with_the_run(counted: collections.Counter[str], scenario: str) -> None:
    """A scenario run's metrics are computed by the core with the run, not in a second call."""
    calls, _ = _calls(counted, scenario, duration=0.2)
    assert "run_metrics" not in calls, calls


@pytest.mark.parametrize("scenario", ["R1", "R15", "R17"])
def test_a_scenario_is_validated_in_one_call(counted: collections.Counter[str], scenario: str) -> None:
    """The controller, reference, simulation (and rig) tables are checked by one call into the core; a
    shipped scenario is read and validated once per process (the second load makes no call)."""
    pure.cache_clear()
    scenario_spec.clear_caches()
    counted.clear()
    first = cohydra.load_scenario(scenario)
    assert counted["validate_scenario"] == 1, dict(counted)
    assert sum(counted.values()) <= 3, dict(counted)  # + the plant's (and a nominal plant's) configuration
    counted.clear()
    again = cohydra.load_scenario(scenario)
    assert not counted, dict(counted)
    assert again == first and again.to_dict() is not first.to_dict()  # equal data, copies out


# --------------------------------------------------------------------------- no panic crosses the boundary

def test_a_panic_in_the_core_is_a_simulation_error() -> None:
    """A panic inside a bound function arrives as cohydra.SimulationError (not pyo3's PanicException,
    a BaseException that `except Exception` does not catch)."""
    with pytest.raises(cohydra.SimulationError, match=r"internal error \(panic\): boom 42"):
        core()._panic_for_test("boom 42")


def test_every_bound_function_is_guarded() -> None:
    """Every `#[pyfunction]` and every function of a `#[pymethods]` block wraps its body in `guard(…)`
    (which turns a panic into a SimulationError); the check finds an unguarded function."""
    import pathlib
    import re

    src = pathlib.Path(__file__).resolve().parents[1] / "crates" / "pybind" / "src"

    def bodies(text: str) -> list[tuple[str, str]]:
        out = []
        starts = [m.end() for m in re.finditer(r"^#\[pyfunction\]", text, re.M)]
        for m in re.finditer(r"^#\[pymethods\]\s*\nimpl[^{]*\{", text, re.M):
            block_end = re.compile(r"^\}", re.M).search(text, m.end()).start()
            starts += [f.start() for f in re.finditer(r"^    (?:pub(?:\(crate\))? )?fn ", text[:block_end], re.M) if f.start() > m.end()]
        for s in starts:
            f = re.compile(r"\bfn\s+(\w+)").search(text, s)
            depth, j = 0, f.end()
            while True:  # the body's opening brace: the first `{` outside the parameter list
                c = text[j]
                depth += c == "("
                depth -= c == ")"
                if c == "{" and depth == 0:
                    break
                j += 1
            out.append((f.group(1), text[j + 1:j + 200]))
        return out

    found = {}
    for path in sorted(src.glob("*.rs")):
        for name, body in bodies(path.read_text(encoding="utf-8")):
            found[f"{path.name}:{name}"] = bool(re.match(r"\s*guard\(", body))
    assert len(found) >= 30, found  # all of them were seen
    unguarded = [k for k, ok in found.items() if not ok]
    assert not unguarded, unguarded
    # the check can fail
    assert not bodies("#[pyfunction]\nfn f(x: usize) -> PyResult<()> {\n    Ok(())\n}\n")[0][1].lstrip().startswith("guard(")
