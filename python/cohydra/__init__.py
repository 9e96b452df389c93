"""cohydra: co-operating hydraulic manipulators carrying one rigid object.

A Rust-accelerated simulator of several hydraulic robot arms rigidly grasping a
common planar object, with the thesis controllers and a sampled-data loop.

Quick use::

    import cohydra
    cfg = cohydra.load_config("magnum")
    plant = cohydra.Plant(cfg)
    res = cohydra.simulate(cfg, duration=5.0)
    print(res.summary())
    res = cohydra.run("R1")          # a thesis scenario (see cohydra.list_scenarios())
    res.save("results/R1")
    rig = cohydra.run("R16")         # the test rig of thesis Ch. 8 (plant.kind = "rig", cohydra.rig)
"""

from __future__ import annotations

from importlib import metadata as _metadata

from .cancel import CancelToken
from .config import Config, available_configs, load_config
from .errors import CohydraError, ConfigError, Interrupted, SimulationError, StateError
from .fmu import export_fmu
from .linearize import Linearization, linearize, linearize_plant
from .montecarlo import Study, montecarlo, replay
from .plant import Plant
from .pycontrol import simulate_python
from .result import SimResult
from .rig import RigConfig
from .scenario import Scenario, list_scenarios, load_scenario, run
from .simulate import DEMO_GAIN, lift_target, simulate

try:
    __version__: str = _metadata.version("cohydra")
except _metadata.PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0.0.0"

__all__ = [
    "load_config",
    "available_configs",
    "Config",
    "Plant",
    "simulate",
    "simulate_python",
    "linearize",
    "export_fmu",
    "linearize_plant",
    "Linearization",
    "montecarlo",
    "replay",
    "Study",
    "lift_target",
    "DEMO_GAIN",
    "SimResult",
    "RigConfig",
    "run",
    "Scenario",
    "list_scenarios",
    "load_scenario",
    "CancelToken",
    "CohydraError",
    "ConfigError",
    "Interrupted",
    "StateError",
    "SimulationError",
    "__version__",
]
