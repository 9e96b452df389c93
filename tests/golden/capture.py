"""Write ``tests/golden/metrics.json``: the full metrics and channel fingerprints of a few runs.

    python tests/golden/capture.py                # write the file
    python tests/golden/capture.py --sensitivity  # how far rounding alone moves each run

The stored file is the reference ``tests/test_golden.py`` compares with to 1e-9 relative: a
refactor that moves code between the core and Python must not change any result. Re-capture only
for a change that is meant to change results, and say so in the commit.

A change that reorders floating-point arithmetic (an algebraic identity, not a new model) moves a
run by its sensitivity to rounding, which for a few runs exceeds 1e-9: ``--sensitivity`` measures
it with the installed package, as each run's largest excess over the test's tolerance (1 = at the
tolerance) from the stored file, as it is and with the object's mass one ulp larger. Run it with the
package of the commit that wrote the file to see the runs' own sensitivity, and with a new one to see
whether its change is of the same size (then re-capturing is justified; say so in the commit).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

import cohydra

HERE = Path(__file__).resolve().parent
#: (label, scenario, overrides): every controller family, both modes, the rig.
RUNS: tuple[tuple[str, str, dict[str, Any]], ...] = (
    ("R1", "R1", {"duration": 4.0}),
    ("R5", "R5", {}),
    ("R9", "R9", {}),
    ("R10", "R10", {}),
    ("R13", "R13", {}),
    ("R15", "R15", {}),
    ("R15_sampled", "R15", {"mode": "sampled", "duration": 3.0}),
    ("R16", "R16", {"duration": 3.0}),
    ("R17", "R17", {"duration": 3.0}),
)
#: A Monte-Carlo study whose table columns are compared (wall times aside).
STUDY = {"scenario": "R13", "samples": 4, "seed": 7, "duration": 0.5,
         "vary": {"plant.object.mass": "uniform(60, 90)"}}
#: The golden test's tolerance: every number within ``math.isclose(rel_tol=REL, abs_tol=ABS)``.
REL = 1e-9
ABS = 1e-9
#: Columns that measure the machine, not the model.
WALL = ("wall_time", "real_time_factor")


def _clean(value: Any) -> Any:
    """JSON-safe, wall times dropped, non-finite floats as strings (so NaN compares with NaN)."""
    if isinstance(value, dict):
        return {str(k): _clean(v) for k, v in value.items() if k not in WALL}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [_clean(v) for v in value]
    if isinstance(value, (bool, np.bool_)) or value is None or isinstance(value, str):
        return value if not isinstance(value, np.bool_) else bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    out = float(value)
    return out if math.isfinite(out) else repr(out)


def fingerprint(res: cohydra.SimResult) -> dict[str, Any]:
    """Per channel: shape, sum and sum of squares (catches a changed or missing channel)."""
    out = {}
    for name in sorted(res.channels):
        arr = np.asarray(res[name])
        if arr.dtype.kind not in "fiub":
            continue
        a = arr.astype(np.float64)
        out[name] = {"shape": list(a.shape), "sum": float(np.nansum(a)), "sumsq": float(np.nansum(a * a)),
                     "last": _clean(a[-1].ravel()[:12]) if a.ndim and a.shape[0] else None}
    return out


def run_one(scenario: str, overrides: dict[str, Any]) -> dict[str, Any]:
    res = cohydra.run(scenario, progress=False, **overrides)
    return {"metrics": _clean(res.metrics), "channels": fingerprint(res)}


def study_table() -> dict[str, Any]:
    spec = dict(STUDY)
    study = cohydra.montecarlo(spec.pop("scenario"), samples=spec.pop("samples"), vary=spec.pop("vary"),
                               seed=spec.pop("seed"), workers=1, progress=False, **spec)
    df = study.table
    return {col: _clean(df[col].tolist()) for col in df.columns if not any(w in col for w in WALL)}


def capture() -> dict[str, Any]:
    return {"runs": {label: run_one(sc, ov) for label, sc, ov in RUNS}, "study": study_table()}


def excess(expected: Any, actual: Any, rel: float = REL, abs_tol: float = ABS) -> float:
    """The largest |a − e| / max(rel max(|a|, |e|), abs_tol) over the numbers of two captures (≤ 1:
    within ``math.isclose`` of the golden test); infinite for a changed shape or a non-number."""
    if isinstance(expected, dict) and isinstance(actual, dict):
        keys = set(expected) & set(actual)
        return max((excess(expected[k], actual[k], rel, abs_tol) for k in keys), default=0.0)
    if isinstance(expected, list) and isinstance(actual, list):
        if len(expected) != len(actual):
            return math.inf
        return max((excess(e, a, rel, abs_tol) for e, a in zip(expected, actual, strict=True)), default=0.0)
    if isinstance(expected, float) and isinstance(actual, (int, float)) and not isinstance(actual, bool):
        return abs(float(actual) - expected) / max(rel * max(abs(expected), abs(float(actual))), abs_tol)
    return 0.0 if expected == actual else math.inf


def sensitivity() -> dict[str, tuple[float, float]]:
    """Per planar run: (excess as it is, excess with the object's mass one ulp larger) from the stored file."""
    golden = json.loads((HERE / "metrics.json").read_text(encoding="utf-8"))["runs"]
    out = {}
    for label, scenario, overrides in RUNS:
        sc = cohydra.Scenario.load(scenario)
        if sc.plant_kind != "planar":
            continue
        mass = float(np.nextafter(sc.plant_config["object"]["mass"], math.inf))
        out[label] = (excess(golden[label], run_one(scenario, overrides)),
                      excess(golden[label], run_one(scenario, {**overrides, "plant__changes__object__mass": mass})))
    return out


if __name__ == "__main__":
    import sys

    if "--sensitivity" in sys.argv:
        print(f"{'run':<12} {'as it is':>12} {'mass + 1 ulp':>14}   (largest excess over the golden tolerance)")
        for label, (now, ulp) in sensitivity().items():
            print(f"{label:<12} {now:>12.3g} {ulp:>14.3g}")
        sys.exit(0)
    (HERE / "metrics.json").write_text(json.dumps(capture(), indent=1, sort_keys=True) + "\n", encoding="utf-8")
    print(f"wrote {HERE / 'metrics.json'}")
