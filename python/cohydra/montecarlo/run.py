"""Monte-Carlo studies: many seeded closed-loop runs of one scenario, in parallel.

``cohydra.montecarlo(scenario, samples=..., vary={...}, seed=..., workers=...)``
draws the varied fields of every sample, runs all samples in the Rust core on
a thread pool (the GIL released), folds each run into scalar metrics while it
runs (no trajectory is kept unless asked for) and returns a :class:`Study`
whose :attr:`Study.table` is a pandas DataFrame with one row per sample.

What varies (``vary``: field → distribution)
-------------------------------------------
Fields are dotted paths below the scenario (see :mod:`cohydra.scenario`):

* ``plant.<config field>``: the plant configuration, e.g. ``plant.object.mass``,
  ``plant.friction.k_damp``, ``plant.robots[0].alpha``; ``[*]`` stands for every
  index (``plant.robots[*].actuators[*].bulk_modulus``: one draw for all);
* ``controller.<field>`` (``controller.k_d``), ``reference.<field>``,
  ``simulation.<field>`` (``simulation.duration``).

The controller's model stays the scenario's *nominal* (unvaried) configuration:
a varied plant is the "true" plant that the controller does not know, which is
what a robustness study is about. (Fields below ``controller.nominal`` can be
varied explicitly.)

Distributions (objects, strings, tuples or dicts)::

    uniform(40, 120)            "uniform(40, 120)"      ("uniform", 40, 120)
    normal(80, 10)              "normal(80, 10)"        {"dist": "normal", "mean": 80, "std": 10}
    loguniform(1e2, 1e4)        "loguniform(1e2, 1e4)"
    choice(300, 700, 900)       "choice(300, 700, 900)"
    scale(uniform(0.7, 1.3))    "scale:uniform(0.7, 1.3)"   "±30%"   "scale(0.7, 1.3)"

A ``scale`` form multiplies the field's nominal value (every element of a
list, every index of a ``[*]`` path) by the drawn factor: ``"±30%"`` is
``scale(uniform(0.7, 1.3))``. An explicit table of cases (``cases=``: a
DataFrame, a list of dicts or a dict of lists, columns = fields) gives fixed
values per sample instead of (or besides) random draws.

Seeds and replay
----------------
Sample ``i`` has its own seed, derived from (study seed, i) by NumPy's
``SeedSequence``; its draws come from a generator started at that seed, in the
order of ``vary``. The table, and any single run, can therefore be reproduced:
:func:`replay` (``cohydra.replay(study, i)``) re-runs sample ``i`` with every
channel. The table does not depend on the number of workers or the backend
(except the wall-time columns).

Table
-----
``index``, ``seed``, one column per varied field (the drawn value; for a
``scale`` form, the factor, in a column ``scale:<field>``), ``status``
(``ok``; ``stopped``: the run ended early, e.g. a non-finite state or a
singular model; ``diverged``: the position error passed ``max_position_error``;
``failed``: the sample could not run, e.g. an invalid drawn value), ``reason``,
``stopped_at`` (s), and the metrics, named like the flattened
:attr:`SimResult.metrics <cohydra.SimResult.metrics>`: ``max_abs_error.{x,y,psi}``,
``rms_error.*``, ``final_abs_error.*`` (m, rad); ``error.max_position_error_mm``,
``error.rms_position_error_mm``, ``error.max_angle_error_mrad``,
``error.rms_angle_error_mrad``; ``steady_state.position_error_mm``,
``steady_state.angle_error_mrad``, ``steady_state.max_position_error_mm`` (last
10 % of the run); ``segments.<label>.{max,rms}_position_error_mm``,
``…{max,rms}_angle_error_mrad``, ``….steady_position_error_mm`` per reference
segment; ``steady_internal_force.{fx,fy,tau}`` and ``max_abs_internal_force.*``
(N, N m); ``final_lift.<i>``, ``steady_lift.<i>`` (N), ``lift_ratio``;
``peak_abs_u`` (V), ``saturation_time`` (s), ``saturation_fraction``; ``p_min``,
``p_max`` (Pa); ``steps_accepted``, ``steps_rejected``; ``wall_time`` (s),
``real_time_factor``; with a controller that estimates LuGre friction (Ch. 6–7) on a LuGre plant,
``friction_estimate.{rms_F_fc_N,rms_error_N,relative_rms_error,correlation}.<k>`` per cylinder
(F̂_fc against F_fc, folded as the run streams). For a run that ended early the metrics cover what was
recorded; steady-state values of windows that did not finish are NaN.

Progress, interruption, backends
--------------------------------
A tqdm bar shows the finished samples and an ETA; ``progress=`` a callable
``(done, total) -> None`` is called instead as samples finish (``done`` counts
the rows of a resumed checkpoint too). Ctrl-C stops the study cleanly: running
samples are interrupted, finished rows are kept, a warning says ``montecarlo
interrupted: N of M samples finished`` and :attr:`Study.interrupted` is True.
``cancel=`` a :class:`cohydra.CancelToken` stops it the same way, from another
thread (``token.cancel()``) or deterministically:
``CancelToken(after_samples=20)`` stops once 20 samples of this call have
finished (those running then are interrupted, so the table holds at least 20
rows and fewer than 20 + the number of threads; with Dask, rows come in whole
chunks). ``backend="dask"`` (or ``client=`` a ``distributed.Client``) sends
chunks of sample indices to Dask workers, each of which prepares its samples
and runs the same Rust batch on its own threads; a worker lost mid-study has
its chunks re-run on another worker (the table is unchanged), and a chunk that
still fails (``KilledWorker`` after the scheduler's allowed failures) becomes
``failed`` rows naming the error.

Checkpoint and resume
---------------------
``checkpoint="DIR"`` writes the finished rows to ``DIR`` as they complete
(within half a second, and per finished Dask chunk; Parquet parts renamed into
place atomically, merged now and then; rows leave memory once written; see
:mod:`.checkpoint`), so a killed process, a crashed kernel or a lost client
loses only the samples in flight. ``DIR`` also holds
``spec.json``, what fixes the study. ``resume=True`` continues it: the call
must describe the same study (scenario document after overrides, ``vary``,
``cases``, ``seed``, ``samples``, ``max_position_error``; a missing ``seed`` is
taken from ``DIR``), otherwise a ConfigError names ``checkpoint``; only the
missing samples run, and the table equals that of an uninterrupted study in
every column except ``wall_time`` and ``real_time_factor`` (they measure the
machine). Without ``resume``, a ``DIR`` that already holds a checkpoint is
refused unless ``overwrite=True`` (which deletes that checkpoint's files, and
nothing else); a non-empty ``DIR`` that holds no checkpoint is always refused.
Traces (``traces=True``) are kept in memory for the samples run by the call.
"""

from __future__ import annotations

import os
import time
import warnings
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from .. import _native
from ..cancel import inner as inner_token

if TYPE_CHECKING:
    from ..cancel import CancelToken
from ..errors import ConfigError
from ..result import SimResult
from ..scenario import Scenario, ScenarioSource
from .backends import MemorySink, Sink, result_from, run_dask, run_embedded
from .checkpoint import Checkpoint, stored_seed
from .spec import build_spec
from .study import Study, table_from_rows

__all__ = ["montecarlo", "replay"]


def montecarlo(scenario: ScenarioSource, samples: int | None = None, vary: Mapping[str, Any] | None = None, *,
               cases: Any = None, seed: int | None = None, workers: int = 0, backend: str = "embedded",
               client: Any = None, chunk_size: int | None = None, traces: bool = False,
               keep_worst: int = 0, worst_by: str = "error.max_position_error_mm",
               max_position_error: float | None = None,
               progress: bool | Callable[[int, int], None] = True, cancel: CancelToken | None = None,
               checkpoint: str | os.PathLike[str] | None = None, resume: bool = False, overwrite: bool = False,
               **overrides: Any) -> Study:
    """Run a Monte-Carlo study of a scenario.

    Parameters
    ----------
    scenario:
        A shipped id (``"R5"``), a scenario TOML path, a mapping or a :class:`~cohydra.Scenario`.
    samples:
        Number of samples (default: the number of ``cases``).
    vary:
        ``{field: distribution}`` (module docstring): e.g. ``{"plant.object.mass": "uniform(40, 120)",
        "plant.robots[*].actuators[*].bulk_modulus": "±30%", "controller.k_d": normal(700, 50)}``.
    cases:
        Explicit values per sample (DataFrame, list of dicts or dict of lists; columns = fields).
    seed:
        Study seed (default: fresh entropy, recorded in :attr:`Study.seed`; on a resume, the checkpoint's).
    workers:
        Threads of the embedded backend (0: one per core).
    backend, client:
        ``"embedded"`` (the in-process Rust thread pool) or ``"dask"``; passing a
        ``distributed.Client`` selects Dask. ``backend="dask"`` without a client uses
        ``distributed.get_client()`` (an existing client).
    chunk_size:
        Samples per Dask task (default: about four tasks per worker).
    traces:
        Keep every sample's full trajectory (:attr:`Study.traces`); memory grows with run length.
    keep_worst, worst_by:
        After the study, re-run the ``keep_worst`` samples with the largest ``worst_by`` with traces.
    max_position_error:
        Stop a run as ``diverged`` once its position error exceeds this (m).
    progress:
        ``True``: a tqdm progress bar with an ETA; ``False``: none; a callable ``(done, total) -> None``:
        called (in the calling thread) as samples finish, e.g. for a notebook widget.
    cancel:
        A :class:`cohydra.CancelToken`: the study stops when it is cancelled or its trigger fires
        (``after_samples=N``: once N samples of this call have finished), keeping the finished rows.
    checkpoint, resume, overwrite:
        A directory the finished rows are written to as they complete; ``resume=True`` continues the
        study it holds (running only the missing samples), ``overwrite=True`` starts it again (module
        docstring, "Checkpoint and resume").
    **overrides:
        Scenario overrides applied before the study, as for :func:`cohydra.run`
        (``duration=2.0``, ``mode="sampled"``, ``k_d=800``, ``plant__changes__object__mass=90``).

    Returns
    -------
    Study
        With :attr:`Study.table` (pandas DataFrame); ``Study.save(dir)`` writes Parquet, JSON and the figure.
        Interrupted (Ctrl-C or ``cancel``): the finished rows, :attr:`Study.interrupted` True and a
        warning ``montecarlo interrupted: N of M samples finished``.

    Raises
    ------
    ConfigError
        For an invalid scenario, an unknown field, a bad distribution or a value that is invalid
        at a distribution's bounds, naming the field; for a checkpoint directory that cannot be used
        (``checkpoint``). A sample that fails at run time never raises: it is a row with its status and
        reason.
    """
    from tqdm import tqdm

    sc = _apply_overrides(Scenario.load(scenario), overrides)
    rig = getattr(sc, "plant_kind", "planar") == "rig"
    token = _native.ext.CancelToken() if cancel is None else inner_token(cancel)
    if not (isinstance(progress, bool) or callable(progress)):
        raise ConfigError(f"must be True, False or a callable (done, total), got {progress!r}", field="progress")
    if seed is None and resume and checkpoint is not None:
        seed = stored_seed(checkpoint)
    if seed is None:
        seed = int(cast(int, np.random.SeedSequence().entropy)) % (2**63)  # drawn entropy is an int
    _check_count(seed, "seed", "must be a non-negative integer")
    _check_count(workers, "workers", "must be a non-negative integer (0: one per core)")
    _check_count(keep_worst, "keep_worst", "must be a non-negative integer")
    if client is not None:
        backend = "dask"
    if backend not in ("embedded", "dask"):
        raise ConfigError(f"unknown backend {backend!r} (embedded, dask)", field="backend")
    spec = build_spec(sc, vary or {}, cases, int(seed), samples, max_position_error)
    cp = None if checkpoint is None else Checkpoint.open(checkpoint, spec, resume, overwrite)
    sink: Sink = MemorySink() if cp is None else cp
    try:  # the checkpoint's lock is held until its rows are read back
        resumed: set[int] = set() if cp is None else cp.done()
        todo = [i for i in range(spec.samples) if i not in resumed]
        bar = tqdm(total=spec.samples, initial=len(resumed), disable=progress is not True, unit="run",
                   desc=f"montecarlo {sc.id}", smoothing=0.1)

        def on_progress(done: int) -> None:
            n = len(resumed) + done
            bar.update(max(0, min(n, spec.samples) - bar.n))  # bar.total is spec.samples
            if callable(progress) and not isinstance(progress, bool):
                progress(n, spec.samples)

        start = time.perf_counter()
        keep = traces and not rig
        try:
            if backend == "dask":
                if client is None:
                    from distributed import get_client

                    client = get_client()
                raw, interrupted = run_dask(spec, client, todo, keep, chunk_size, sink, on_progress, token)
            else:
                raw, interrupted = run_embedded(spec, todo, int(workers), keep, sink, on_progress, token)
        finally:
            bar.close()
        wall = time.perf_counter() - start
        table = table_from_rows(sink.rows(), spec)
    finally:
        if cp is not None:
            cp.close()
    study = Study(spec, table, _traces(spec, raw, table, rig and traces), interrupted, wall, backend,
                  checkpoint=None if checkpoint is None else str(checkpoint), resumed=len(resumed))
    if keep_worst and not interrupted and len(table):
        _keep_worst(study, spec, keep_worst, worst_by, int(workers), rig)
    if interrupted:
        warnings.warn(f"montecarlo interrupted: {len(table)} of {spec.samples} samples finished", stacklevel=2)
    return study


def _check_count(value: Any, field: str, message: str) -> None:
    """Refuse anything but a non-negative integer (bool included), naming ``field``."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
        raise ConfigError(f"{message}, got {value!r}", field=field)


def _traces(spec: Any, raw: Mapping[int, Any], table: Any, rig_traces: bool) -> dict[int, SimResult]:
    """The kept traces as SimResults; rig traces: the samples re-run with every channel (the batch keeps
    metrics only)."""
    from ..scenario import run as _run_sc

    if rig_traces:
        return {int(i): _run_sc(spec.scenario_for(int(i)), progress=False) for i in table["index"]}
    return {i: result_from(r, spec.scenario_for(i)) for i, r in raw.items()}


def _keep_worst(study: Study, spec: Any, k: int, by: str, workers: int, rig: bool) -> None:
    """Re-run the ``k`` worst samples (by ``by``) with traces into ``study.traces``."""
    from ..scenario import run as _run_sc

    worst = [int(i) for i in study.worst(k, by)["index"] if int(i) not in study.traces]
    if worst and rig:
        study.traces.update({i: _run_sc(spec.scenario_for(i), progress=False) for i in worst})
    elif worst:
        raw_w, _ = run_embedded(spec, worst, workers, True, MemorySink())
        study.traces.update({i: result_from(r, spec.scenario_for(i)) for i, r in raw_w.items()})


def _apply_overrides(sc: Scenario, overrides: Mapping[str, Any]) -> Scenario:
    """``sc`` with the keyword overrides of :func:`cohydra.run` (``duration=2``, ``k_i=0.5``) applied."""
    sim = ("mode", "period", "duration")
    return sc.with_overrides({f"simulation.{k}": v for k, v in overrides.items() if k in sim},
                             {k: v for k, v in overrides.items() if k not in sim})


def replay(study: Study, index: int, progress: bool = False) -> SimResult:
    """Re-run sample ``index`` of ``study`` and return its full :class:`~cohydra.SimResult`.

    The sample's scenario is rebuilt from the study seed and the index, so the run is the one
    whose metrics are in ``study.table`` (the controller's model is the nominal configuration).
    Raises :class:`~cohydra.SimulationError` if that run cannot start, like :func:`cohydra.run`.
    """
    if not isinstance(study, Study):
        raise ConfigError(f"replay needs a Study, got {type(study).__name__}", field="study")
    return study.replay(index, progress=progress)
