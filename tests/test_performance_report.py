"""The verdict rule of ``benches/performance_report.py``'s Targets table, on made-up measurements (the
report itself is a benchmark, run by hand; its rule decides what the page calls holding)."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benches"))
import performance_report as pr  # noqa: E402


def _wp(case: str, method: str, setting: str, real_time: float, meets: bool = True) -> dict:
    return {"case": case, "method": method, "setting": setting, "real_time": real_time, "meets": meets,
            "stopped": False}


def _mc(eff: float, u1: float, u2: float, ceiling: float | None, dask: float | None = None) -> dict:
    study = {"samples": 512, "efficiency": eff, "util_1": u1, "util_2": u2, "prep_share": 0.002}
    mc = {"study": study, "machine": {"process_ceiling": ceiling} if ceiling else None}
    if dask is not None:
        d = {"efficiency": dask, "util_1": u1, "util_2": u2}
        mc["dask"] = {"cpu_bound": d, "default": {**d, "efficiency": dask - 0.05}}
    return mc


def _verdict(rows: list[dict], start: str) -> dict:
    return next(v for v in rows if v["target"].startswith(start))


SHIP = [{"case": "R15 sampled 1 kHz", "integrator": "rk4 dt 0.001", "real_time": 230.0, "python_share": 0.03},
        {"case": "R13 continuous", "integrator": "tsit5 rtol 1e-05", "real_time": 160.0, "python_share": 0.07}]


def test_throughput_below_target_is_answered_only_when_no_setting_reaches_it() -> None:
    wp = [_wp("R15 sampled 1 kHz", "rk4", "dt 0.001", 234.0), _wp("R13 continuous", "tsit5", "rtol 1e-05", 160.0)]
    v = pr.verdicts(wp, SHIP, _mc(1.97, 0.98, 0.98, 1.93), None, {}, None)
    assert _verdict(v, "R15 sampled 1 kHz, whole").get("verdict") == "answered"
    assert _verdict(v, "R13 continuous").get("verdict") == "holds"
    assert _verdict(v, "R15 sampled 1 kHz, Python").get("verdict") == "holds"
    # a setting that reaches 500x within 1 % exists: the shipped one misses
    wp.append(_wp("R15 sampled 1 kHz", "tsit5", "rtol 1e-3", 600.0))
    assert _verdict(pr.verdicts(wp, SHIP, _mc(1.97, 0.98, 0.98, 1.93), None, {}, None),
                    "R15 sampled 1 kHz, whole")["verdict"] == "misses"
    # ... but one that reaches it outside the accuracy does not count
    wp[-1]["meets"] = False
    assert _verdict(pr.verdicts(wp, SHIP, _mc(1.97, 0.98, 0.98, 1.93), None, {}, None),
                    "R15 sampled 1 kHz, whole")["verdict"] == "answered"


def test_fast_but_inaccurate_shipped_setting_does_not_hold() -> None:
    wp = [_wp("R13 continuous", "tsit5", "rtol 1e-05", 160.0, meets=False)]
    v = pr.verdicts(wp, SHIP[1:], _mc(1.97, 0.98, 0.98, 1.93), None, {}, None)
    assert _verdict(v, "R13 continuous")["verdict"] != "holds"
    # a shipped setting the work-precision runs did not measure is not shown to be accurate
    v = pr.verdicts([_wp("R13 continuous", "tsit5", "rtol 1e-04", 160.0)], SHIP[1:], _mc(1.97, 0.98, 0.98, 1.93),
                    None, {}, None)
    assert _verdict(v, "R13 continuous")["verdict"] != "holds"


@pytest.mark.parametrize(("eff", "u2", "ceiling", "expected"), [
    (1.96, 0.98, 1.93, "holds"),
    (1.93, 0.98, 1.92, "answered"),   # the batch is busy and reaches the machine's ceiling, itself below the target
    (1.70, 0.98, 1.94, "misses"),     # the ceiling is below the target, but the batch falls short of it
    (1.92, 0.90, 1.93, "misses"),     # the batch loses time outside the runs
    (1.92, 0.98, 1.97, "misses"),     # the machine could do it: the batch's contention is the miss
    (1.92, 0.98, None, "misses"),     # no ceiling measured: nothing to answer with
])
def test_efficiency_rule(eff: float, u2: float, ceiling: float | None, expected: str) -> None:
    v = pr.verdicts([], [], _mc(eff, 0.98, u2, ceiling, dask=eff), None, {}, None)
    assert _verdict(v, "Monte-Carlo, embedded")["verdict"] == expected
    assert _verdict(v, "Monte-Carlo, Dask")["verdict"] == ("holds" if eff >= 1.8 else expected)


def test_criterion_is_judged_on_the_fastest_samples() -> None:
    base = {"criterion": {"derivative/2 robots/lugre": {"median": 1.0, "fastest": 0.9}}}
    now = {"derivative/2 robots/lugre": {"median": 0.62, "fastest": 0.61}}  # medians 1.61x, fastest 1.48x
    v = pr.verdicts([], [], _mc(1.97, 0.98, 0.98, 1.93), base, now, None)
    assert _verdict(v, "criterion")["verdict"] == "misses"
    now["derivative/2 robots/lugre"]["fastest"] = 0.59
    v = pr.verdicts([], [], _mc(1.97, 0.98, 0.98, 1.93), base, now, None)
    assert _verdict(v, "criterion")["verdict"] == "holds"
