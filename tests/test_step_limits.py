"""The adaptive integrator's step limits (``[simulation]`` ``max_steps_per_period``, ``max_steps``,
``h_min``, ``on_step_limit``): a closed loop whose step collapses ends early and says why, instead of
crawling. The case: R5 (continuous tracking, dopri5) with ``controller.k_int = 1e6``, which puts a fast
mode into the loop; dopri5's step falls to ~2e-7 s (about 4500 steps per 1 ms period)."""

from __future__ import annotations

import re

import cohydra
import numpy as np
import pytest
from cohydra import ConfigError, SimulationError

STIFF = {"controller.k_int": 1e6, "simulation.duration": 0.05}


def _run(**changes: object) -> cohydra.SimResult:
    return cohydra.run(cohydra.Scenario.load("R5").with_changes({**STIFF, **changes}), progress=False)


def test_a_collapsing_step_stops_the_run_at_the_per_period_budget_naming_the_stiffest_state() -> None:
    res = _run()
    stopped = res.metrics["stopped"]
    assert stopped is not None, "the default budget (1000 steps per period) must stop this run"
    reason = stopped["reason"]
    assert "step limit per period (1000)" in reason, reason
    name = re.search(r"the largest error estimate is in state (\S+)", reason)
    assert name and name.group(1) in cohydra.Plant(res.config).state_names, reason
    assert f"at t = {stopped['t']:.6f} s" in reason
    assert stopped["t"] < 2e-3  # within the first periods: the collapse is immediate
    # a budget of one period: at most 1000 steps, accepted and rejected
    assert res.metrics["steps_accepted"] + res.metrics["steps_rejected"] <= 1000 * (stopped["t"] / 1e-3 + 1)
    assert np.isfinite(res["state"]).all()
    # the same stop every time (a count, not a clock)
    again = _run()
    assert again.metrics["stopped"] == stopped


def test_the_limits_are_configurable_and_raise_on_request() -> None:
    # no per-period budget, a run budget instead: the run stops at exactly that many steps
    res = _run(**{"simulation.max_steps_per_period": 0, "simulation.max_steps": 3000})
    assert "step limit (3000)" in res.metrics["stopped"]["reason"]
    assert res.metrics["steps_accepted"] + res.metrics["steps_rejected"] == 3000
    with pytest.raises(SimulationError, match=r"step limit per period \(1000\).*at t = "):
        _run(**{"simulation.on_step_limit": "raise"})


def test_a_normal_run_is_untouched_by_the_default_limits() -> None:
    """R5 as shipped takes ~1 step per period: the defaults never bind (its metrics are in the golden test)."""
    res = cohydra.run("R5", progress=False, duration=0.5)
    assert "stopped" not in res.metrics
    assert res.metrics["steps_accepted"] <= 5 * 500


@pytest.mark.parametrize(("field", "value", "match"), [
    ("simulation.h_min", 0.0, "h_min"),
    ("simulation.h_min", 1e-3, "h_min"),  # not below h_max = the period
    ("simulation.on_step_limit", "ignore", "on_step_limit"),
    ("simulation.max_steps_per_period", -1, "max_steps_per_period"),
])
def test_bad_limits_are_config_errors_naming_the_field(field: str, value: object, match: str) -> None:
    with pytest.raises(ConfigError, match=match) as info:
        cohydra.Scenario.load("R5").with_changes({field: value})
    assert info.value.field is not None and match in info.value.field


def test_a_study_sample_whose_step_collapses_is_a_stopped_row_with_the_reason() -> None:
    study = cohydra.montecarlo(cohydra.Scenario.load("R5").with_changes(STIFF), samples=2, seed=1,
                               vary={"controller.k_int": "uniform(9e5, 1e6)"}, progress=False, workers=1)
    assert list(study.table["status"]) == ["stopped", "stopped"]
    assert all("step limit per period (1000)" in r for r in study.table["reason"])
    assert (study.table["stopped_at"] < 2e-3).all()
