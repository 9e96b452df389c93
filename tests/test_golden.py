"""Results do not move: full metrics and channel fingerprints against ``tests/golden/metrics.json``.

The stored file was written by ``python tests/golden/capture.py`` before code moved between the core
and the Python layer (issue 12); a refactor must reproduce every value to 1e-9 relative. The absolute
floor 1e-9 admits only summation-order rounding of quantities that are zero in exact arithmetic
(a sum of ~1e4 recorded values of size ~1e3 moves by ~1e-9 when its order changes).
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Any

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent / "golden"))
import capture  # noqa: E402

GOLDEN = json.loads((Path(__file__).resolve().parent / "golden" / "metrics.json").read_text(encoding="utf-8"))
REL, ABS = capture.REL, capture.ABS


def _diff(expected: Any, actual: Any, path: str, out: list[str]) -> None:
    if isinstance(expected, dict) and isinstance(actual, dict):
        for key in sorted(set(expected) | set(actual)):
            if key not in actual:
                out.append(f"{path}.{key}: missing")
            elif key not in expected:
                if not path.endswith(".channels"):  # a new channel adds data; a new metric would be news
                    out.append(f"{path}.{key}: new (not in the golden file)")
            else:
                _diff(expected[key], actual[key], f"{path}.{key}", out)
    elif isinstance(expected, list) and isinstance(actual, list):
        if len(expected) != len(actual):
            out.append(f"{path}: length {len(actual)} != {len(expected)}")
        else:
            for k, (e, a) in enumerate(zip(expected, actual, strict=True)):
                _diff(e, a, f"{path}[{k}]", out)
    elif isinstance(expected, float) and isinstance(actual, (int, float)) and not isinstance(actual, bool):
        if not math.isclose(expected, float(actual), rel_tol=REL, abs_tol=ABS):
            out.append(f"{path}: {actual!r} != {expected!r}")
    elif expected != actual:
        out.append(f"{path}: {actual!r} != {expected!r}")


def test_diff_finds_a_change() -> None:
    """The comparison itself can fail: a relative change of 1e-8 and a missing key are reported."""
    out: list[str] = []
    _diff({"a": 1.0, "b": [2.0]}, {"a": 1.0 + 1e-8, "c": 1}, "", out)
    _diff({"channels": {"x": 1.0}}, {"channels": {"x": 1.0, "y": 2.0}}, "", out)
    assert any(".a" in o for o in out) and any(".b: missing" in o for o in out) and any(".c: new" in o for o in out)


@pytest.mark.parametrize("label", [r[0] for r in capture.RUNS])
def test_run_unchanged(label: str) -> None:
    _, scenario, overrides = next(r for r in capture.RUNS if r[0] == label)
    out: list[str] = []
    _diff(GOLDEN["runs"][label], capture.run_one(scenario, overrides), label, out)
    assert not out, "\n".join(out[:40])


def test_study_table_unchanged() -> None:
    out: list[str] = []
    _diff(GOLDEN["study"], capture.study_table(), "study", out)
    assert not out, "\n".join(out[:40])
