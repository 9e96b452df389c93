"""Monte-Carlo studies: many seeded closed-loop runs of one scenario, in parallel (see :mod:`.run`).

Modules: :mod:`.distributions` and :mod:`.fields` (what a ``vary`` spec means) ← :mod:`.spec` (the study's
samples) ← :mod:`.backends` (embedded Rust batch, Dask), :mod:`.checkpoint` (finished rows on disk, resume)
and :mod:`.study` (:class:`Study`) ← :mod:`.run` (:func:`montecarlo`, :func:`replay`).
"""

from .backends import DASK_CPU_BOUND
from .distributions import Dist, choice, loguniform, normal, parse_dist, scale, uniform
from .run import montecarlo, replay
from .spec import sample_seed
from .study import KEY_METRICS, Study

__all__ = [
    "Dist", "uniform", "normal", "loguniform", "choice", "scale", "parse_dist",
    "Study", "montecarlo", "replay", "KEY_METRICS", "sample_seed", "DASK_CPU_BOUND",
]
