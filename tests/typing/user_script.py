"""A user's script against cohydra's public API, fully annotated.

``tests/test_typing.py`` checks it with ``mypy --strict`` together with the package, so a change of
the public signatures that breaks code like this fails there. It also runs (about a second)::

    python tests/typing/user_script.py
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

import cohydra

#: What a robustness study of R13 varies: the payload and the oil's bulk modulus.
VARY: Mapping[str, str] = {
    "plant.object.mass": "uniform(60, 120)",
    "plant.robots[*].actuators[*].bulk_modulus": "±20%",
}


def tracking_error_mm(res: cohydra.SimResult) -> NDArray[np.float64]:
    """The planar position error ‖(e_x, e_y)‖ of every recorded sample (mm)."""
    e = np.asarray(res["e"], dtype=np.float64)
    err: NDArray[np.float64] = np.hypot(e[:, 0], e[:, 1]) * 1e3
    return err


def run_scenario(scenario: str = "R13", duration: float = 0.5) -> cohydra.SimResult:
    """A shortened shipped scenario, stopped early by a cancellation token if it runs past 10 s."""
    token = cohydra.CancelToken(at_time=10.0)
    res = cohydra.run(scenario, progress=False, duration=duration, cancel=token)
    assert not token.cancelled
    return res


def read_result(res: cohydra.SimResult) -> dict[str, float]:
    """A few numbers from a run's channels and metrics."""
    t: NDArray[Any] = res.t
    metrics: dict[str, Any] = res.metrics
    internal: NDArray[Any] = res["F_int"]
    names: list[str] = res.channels
    assert "u" in res and "X" in names and len(res) == t.size
    return {
        "duration": float(metrics["duration"]),
        "max_error_mm": float(tracking_error_mm(res).max()),
        "final_internal_force_x": float(internal[-1, 0]),
        "samples": float(len(res)),
    }


def linear_models(scenario: str = "R13") -> tuple[cohydra.Linearization, cohydra.Linearization]:
    """The closed loop of a scenario at its end, and the plant alone at rest."""
    closed = cohydra.linearize(scenario, t=0.2, inputs=("valves",), outputs=("pose", "internal_force"))
    plant_only = cohydra.linearize_plant("magnum", (1.15, -0.35, 0.0), f_int=(20.0, 0.0, 0.0))
    a: NDArray[Any] = closed.A
    b: NDArray[Any] = closed.B
    assert a.shape[0] == a.shape[1] == b.shape[0] and len(closed.inputs) == b.shape[1]
    slowest: list[dict[str, float]] = closed.slowest(2)
    assert len(slowest) <= 2 and isinstance(plant_only.stable, bool)
    return closed, plant_only


def robustness_study(samples: int = 200, seed: int = 16, workers: int = 0) -> cohydra.Study:
    """The Monte-Carlo study of R13 over :data:`VARY` (not run by :func:`main`: it takes minutes)."""
    return cohydra.montecarlo("R13", samples=samples, vary=dict(VARY), seed=seed, workers=workers,
                              max_position_error=0.05, progress=False, duration=2.0)


def worst_rows(study: cohydra.Study, k: int = 3) -> list[dict[str, Any]]:
    """The ``k`` worst samples of a study as plain rows."""
    rows: list[dict[str, Any]] = [{str(key): value for key, value in row.items()}
                                  for row in study.worst(k).to_dict(orient="records")]
    return rows


def static_plant_state(config: str = "magnum") -> tuple[NDArray[np.float64], dict[str, Any]]:
    """The plant at rest at a pose, holding an internal force, and its outputs there."""
    cfg: cohydra.Config = cohydra.load_config(config).replace(object__mass=90.0)
    plant = cohydra.Plant(cfg)
    x: NDArray[np.float64] = plant.static_state([1.15, -0.35, 0.0], f_int=(20.0, 0.0, 0.0), on_ground=False)
    out: dict[str, Any] = plant.outputs(x)
    energy: dict[str, float] = plant.energy(x)
    assert x.shape == (plant.n_states,) and energy["total"] == sum(v for k, v in energy.items() if k != "total")
    return x, out


def main() -> None:
    res = run_scenario()
    numbers = read_result(res)
    closed, plant_only = linear_models()
    x, out = static_plant_state()
    print(f"R13 (shortened): {numbers}")
    print(f"closed loop: {closed.A.shape[0]} states, stable: {closed.stable}; plant alone: {plant_only.A.shape[0]} states")
    print(f"static state: {x.size} entries, internal force {np.round(out['F_int'], 3)}")
    print(f"a study would vary {', '.join(VARY)} ({robustness_study.__name__} is not run here)")


if __name__ == "__main__":
    main()
