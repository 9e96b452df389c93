"""Execution of a Monte-Carlo study's samples: the embedded Rust batch (:func:`run_embedded`, a thread pool
in this process) and Dask (:func:`run_dask`, chunks of samples on the workers); :func:`result_from` turns a
batch trace into a :class:`~cohydra.SimResult`."""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from .._native import core
from ..errors import ConfigError
from ..result import SimResult
from ..scenario import Scenario
from .spec import Spec, sample_seed

__all__ = ["result_from", "run_dask", "run_embedded"]


def result_from(raw: Mapping[str, Any], sc: Scenario) -> SimResult:
    """A SimResult like :func:`cohydra.run` builds it, from a batch trace."""
    spec, opts = sc.controller_spec(), sc.options()
    ctrl_info = {k: v for k, v in spec.items() if k != "nominal"}
    if "nominal" in spec:
        ctrl_info["nominal"] = sc.nominal_config.name if sc.nominal_config is not None else None
    info = {"scenario": sc.to_dict(), "config": sc.plant_config.name, "controller": ctrl_info, "options": opts}
    return SimResult(dict(raw), sc.plant_config, info, scenario=sc)


def run_embedded(spec: Spec, indices: Sequence[int], workers: int, traces: bool,
          on_progress: Callable[[int], None] | None) -> tuple[dict[int, dict[str, Any]], dict[int, Any], bool]:
    """Rows (by index) and raw traces of some samples of a study, run on the Rust batch.

    Samples are prepared (drawn, validated, serialized) here and queued one by one while the
    batch thread already runs the first ones; a sample that does not validate is a failed row.
    Ctrl-C (KeyboardInterrupt) cancels the batch and keeps what finished.
    """
    run = core().BatchRun(int(workers), bool(traces))
    params: dict[int, dict[str, Any]] = {}
    failed: dict[int, dict[str, Any]] = {}
    interrupted = False

    def report() -> None:
        if on_progress is not None:
            on_progress(run.done() + len(failed))

    try:
        for i in indices:
            p = spec.params(i)
            params[i] = p
            try:
                job = spec.job(spec.scenario_for(i, p))
            except ConfigError as err:
                failed[i] = {"status": "failed", "reason": str(err), "stopped_at": None, "metrics": {}}
                continue
            run.submit(i, *job)
            report()
        run.close()
        while not run.finished():
            time.sleep(0.05)
            report()
    except KeyboardInterrupt:
        run.cancel()
        interrupted = True
    results = run.join()
    report()
    rows: dict[int, dict[str, Any]] = dict(failed)
    raw_traces: dict[int, Any] = {}
    for i, res in results:
        if res.get("trace") is not None:
            raw_traces[i] = res.pop("trace")
        rows[i] = res
    out = {}
    for i in sorted(rows):
        res = rows[i]
        row = {"index": i, "seed": sample_seed(spec.seed, i), **params[i], "status": res["status"],
               "reason": res["reason"], "stopped_at": res["stopped_at"]}
        row.update(res["metrics"])
        out[i] = row
    return out, raw_traces, interrupted


def _dask_chunk(spec_json: str, indices: list[int], traces: bool) -> tuple[list[dict[str, Any]], dict[int, Any]]:
    """Run some samples on a Dask worker (with the worker's threads); returns rows and raw traces."""
    spec = Spec.from_dict(json.loads(spec_json))
    threads = 0
    try:
        from distributed import get_worker

        threads = int(get_worker().state.nthreads)
    except (ImportError, ValueError, AttributeError):
        pass
    rows, raw, _ = run_embedded(spec, indices, threads, traces, None)
    return [rows[i] for i in sorted(rows)], raw


def run_dask(spec: Spec, client: Any, traces: bool, chunk_size: int | None,
              on_progress: Callable[[int], None] | None) -> tuple[dict[int, dict[str, Any]], dict[int, Any], bool]:
    """Rows (by index), raw traces and whether Ctrl-C stopped it: the study's samples in chunks on a Dask ``client``."""
    from distributed import as_completed

    n = spec.samples
    n_workers = max(len(client.scheduler_info().get("workers", {})), 1)
    size = chunk_size or max(1, math.ceil(n / (4 * n_workers)))
    chunks = [list(range(a, min(a + size, n))) for a in range(0, n, size)]
    spec_json = json.dumps(spec.to_dict())
    futures = [client.submit(_dask_chunk, spec_json, c, traces, pure=False) for c in chunks]
    rows: dict[int, dict[str, Any]] = {}
    raw: dict[int, Any] = {}
    interrupted = False
    try:
        for fut in as_completed(futures):
            got, tr = fut.result()
            rows.update({r["index"]: r for r in got})
            raw.update(tr)
            if on_progress is not None:
                on_progress(len(rows))
    except KeyboardInterrupt:
        client.cancel(futures)
        interrupted = True
    return rows, raw, interrupted
