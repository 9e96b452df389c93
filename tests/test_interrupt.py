"""Stopping a run from outside, deterministically: a :class:`cohydra.CancelToken` with a trigger at a
simulated time, a token cancelled before the run, and the Ctrl-C path (a SIGINT raised from the
progress callback at a given fraction of the run — the moment is fixed by the run, not by a wall clock).
The Monte-Carlo side (a study stopped after N samples) is in ``tests/test_montecarlo.py``."""

from __future__ import annotations

import re
import signal
from collections.abc import Callable
from typing import Any

import cohydra
import pytest
from cohydra import CancelToken, ConfigError, Interrupted, SimulationError

RUNS = [("R13", 0.5), ("R15", 0.5), ("R16", 0.5)]  # continuous dopri5, sampled LuGre, rig loop


def _stopped_at(err: BaseException) -> float:
    m = re.search(r"interrupted at t = ([0-9.]+) s", str(err))
    assert m, str(err)
    return float(m.group(1))


@pytest.mark.parametrize(("scenario", "duration"), RUNS)
def test_a_time_trigger_stops_the_run_at_that_simulated_time_every_time(scenario: str, duration: float) -> None:
    stops = []
    for _ in range(2):
        token = CancelToken(at_time=0.2)
        with pytest.raises(Interrupted) as info:
            cohydra.run(scenario, progress=False, duration=duration, cancel=token)
        assert token.cancelled
        stops.append(_stopped_at(info.value))
    # reports come every 1 % of the run: the stop is the first report at or after 0.2 s, plus one period
    assert stops[0] == stops[1]
    assert 0.2 <= stops[0] <= 0.2 + duration / 100 + 1e-3 + 1e-9, stops
    assert isinstance(info.value, SimulationError)  # an Interrupted is a SimulationError


def test_a_cancelled_token_stops_the_run_at_the_first_report_and_no_token_runs_through() -> None:
    token = CancelToken()
    token.cancel()
    with pytest.raises(Interrupted) as info:
        cohydra.run("R1", progress=False, duration=0.5, cancel=token)
    assert _stopped_at(info.value) <= 0.5 / 100 + 1e-3 + 1e-9
    res = cohydra.run("R1", progress=False, duration=0.5, cancel=CancelToken(at_time=10.0))  # never reached
    assert res.metrics.get("stopped") is None and res["t"][-1] == pytest.approx(0.5)


def test_a_bad_token_or_trigger_is_a_config_error() -> None:
    with pytest.raises(ConfigError, match="cancel"):
        cohydra.run("R1", progress=False, duration=0.1, cancel="stop")  # type: ignore[arg-type]
    for bad in (float("nan"), -1.0, float("inf")):
        with pytest.raises(ConfigError, match="at_time"):
            CancelToken(at_time=bad)


def _sigint_at(fraction: float, seen: list[float]) -> Callable[[Any], Callable[[float], None]]:
    """A replacement for ``cohydra._common.progress_callback`` that raises SIGINT (Ctrl-C) once the run
    reports ``fraction``; the handler runs at the core's signal check right after the callback."""

    def factory(_bar: Any) -> Callable[[float], None]:
        def cb(f: float) -> None:
            seen.append(f)
            if f >= fraction and len([s for s in seen if s >= fraction]) == 1:
                signal.raise_signal(signal.SIGINT)

        return cb

    return factory


@pytest.mark.usefixtures("sigint_raises")
@pytest.mark.parametrize(("scenario", "duration"), RUNS)
def test_ctrl_c_stops_the_run_and_cancels_its_token(monkeypatch: pytest.MonkeyPatch, scenario: str,
                                                     duration: float) -> None:
    import cohydra._common

    seen: list[float] = []
    monkeypatch.setattr(cohydra._common, "progress_callback", _sigint_at(0.3, seen))
    token = CancelToken()
    with pytest.raises(KeyboardInterrupt):
        cohydra.run(scenario, progress=False, duration=duration, cancel=token)
    assert token.cancelled
    assert max(seen) == pytest.approx(0.3, abs=0.011)  # no report after the Ctrl-C


def test_the_demo_loop_and_a_python_controller_take_a_token_too() -> None:
    import numpy as np

    with pytest.raises(Interrupted, match="interrupted at t = 0.5"):
        cohydra.simulate(duration=1.0, progress=False, cancel=CancelToken(at_time=0.5))
    plant = cohydra.Plant("magnum")
    with pytest.raises(Interrupted, match="interrupted at t = 0.1"):
        cohydra.simulate_python(plant, lambda m, xc: np.zeros(plant.n_cylinders), duration=1.0, progress=False,
                                cancel=CancelToken(at_time=0.1))
