"""Execution of a Monte-Carlo study's samples: the embedded Rust batch (:func:`run_embedded`, a thread pool
in this process) and Dask (:func:`run_dask`, chunks of samples on the workers); :func:`result_from` turns a
batch trace into a :class:`~cohydra.SimResult`.

Both hand the finished rows to a *sink* as they complete (:class:`MemorySink`, or a
:class:`~.checkpoint.Checkpoint` that writes them to disk), report the count of finished samples to
``on_progress`` and into a core ``CancelToken`` (whose sample trigger then stops the study), and turn
Ctrl-C (KeyboardInterrupt) into a cancellation that keeps what finished."""

from __future__ import annotations

import functools
import json
import math
import os
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any, Protocol

from .. import _native
from ..errors import ConfigError
from ..result import SimResult
from ..scenario import Scenario
from .columns import Columns
from .spec import Spec, sample_seed

__all__ = ["DASK_CPU_BOUND", "MemorySink", "Sink", "result_from", "run_dask", "run_embedded"]

#: Seconds between two looks at a running batch or at the pending Dask tasks.
POLL = 0.02
#: The longest the embedded backend waits for a burst of finished samples while its queue is full (s).
BURST = 0.1
#: Attempts of a Dask task that raised (a lost worker is handled by the scheduler, which re-runs the task
#: elsewhere, up to ``distributed.scheduler.allowed-failures`` times; then the chunk's rows are failed rows).
DASK_RETRIES = 2
#: Dask settings for a cluster whose cores the study's runs fill (``with dask.config.set(DASK_CPU_BOUND):``
#: around creating the cluster; worker processes started from it inherit them). Each Dask process keeps
#: periodic work of its own that takes CPU from the runs on a machine with no spare core: the workers'
#: statistical profiler samples every thread every 10 ms, every event loop checks itself for blocking
#: every 20 ms, the memory monitors look every 100 ms and the system monitor every 500 ms. These are
#: diagnostics (the dashboard's profile, blocked-loop warnings, memory limits checked each second instead of
#: ten times a second); the scheduling, retries and work stealing are unchanged.
#: ``benches/performance_report.py`` measures a 2-worker ``LocalCluster``'s idle CPU and its 2-worker
#: efficiency with and without them.
DASK_CPU_BOUND: dict[str, Any] = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "5s",
    "distributed.worker.memory.monitor-interval": "1s",
}


def result_from(raw: Mapping[str, Any], sc: Scenario) -> SimResult:
    """A SimResult like :func:`cohydra.run` builds it, from a batch trace."""
    spec, opts = sc.controller_spec(), sc.options()
    ctrl_info = {k: v for k, v in spec.items() if k != "nominal"}
    if "nominal" in spec:
        ctrl_info["nominal"] = sc.nominal_config.name if sc.nominal_config is not None else None
    info = {"scenario": sc.to_dict(), "config": sc.plant_config.name, "controller": ctrl_info, "options": opts}
    return SimResult(dict(raw), sc.plant_config, info, scenario=sc)


class Sink(Protocol):
    """Where finished rows go: ``add`` queues them, ``flush`` makes them durable, ``rows`` reads them all."""

    def add(self, rows: Iterable[Mapping[str, Any]]) -> None:
        """Queue finished rows."""

    def flush(self, force: bool = True) -> None:
        """Store the queued rows (``force=False``: only if they have waited long enough)."""

    def rows(self) -> Columns:
        """Every stored row (one per sample index)."""


class MemorySink:
    """Rows kept in memory, by column (a study without a checkpoint; about 0.4 KiB a row of 49 columns)."""

    def __init__(self) -> None:
        self._rows = Columns()

    def add(self, rows: Iterable[Mapping[str, Any]]) -> None:
        """Keep the rows."""
        self._rows.add(rows)

    def flush(self, force: bool = True) -> None:
        """Nothing to do: the rows are in memory."""

    def rows(self) -> Columns:
        """The rows kept."""
        return self._rows


def _row(spec: Spec, index: int, params: Mapping[str, Any], res: Mapping[str, Any]) -> dict[str, Any]:
    """A table row: index, seed, the sample's parameters, status, reason, stopped_at and the metrics."""
    row = {"index": index, "seed": sample_seed(spec.seed, index), **params, "status": res["status"],
           "reason": res["reason"], "stopped_at": res["stopped_at"]}
    row.update(res["metrics"])
    return row


def _failed(reason: str) -> dict[str, Any]:
    return {"status": "failed", "reason": reason, "stopped_at": None, "metrics": {}}


class _Counter:
    """Finished rows of one backend call: into the sink, the progress callback and (``token``, when the
    samples run outside a core batch that counts them) the token's sample trigger.

    The embedded backend passes no token: its ``BatchRun`` counts every finished sample, the refused
    ones too (``submit_refused``), and fires the trigger the moment the count is reached. A second
    count here, behind by the rows not yet drained, could fire it later than the core's own count and
    let more samples start than ``after_samples`` promises.
    """

    def __init__(self, sink: Sink, on_progress: Callable[[int], None] | None, token: Any, eager: bool) -> None:
        self.sink, self.on_progress, self.token, self.eager = sink, on_progress, token, eager
        self.done = 0

    def emit(self, rows: list[dict[str, Any]]) -> None:
        """Hand finished rows on (``eager``: written at once; else when the sink finds it due)."""
        if not rows:
            return
        self.sink.add(rows)
        self.sink.flush(force=self.eager)
        self.done += len(rows)
        if self.token is not None:
            self.token.sample_finished(self.done)
        if self.on_progress is not None:
            self.on_progress(self.done)


def run_embedded(spec: Spec, indices: Sequence[int], workers: int, traces: bool, sink: Sink,
                 on_progress: Callable[[int], None] | None = None, token: Any = None) -> tuple[dict[int, Any], bool]:
    """Run some samples of a study on the Rust batch; rows go to ``sink`` as they finish.

    Returns the raw traces (by index; with ``traces``) and whether the study was interrupted (by
    ``token``, a core ``CancelToken``, or Ctrl-C) before every sample finished. Samples are prepared
    (drawn, validated, serialized) here and queued while the batch already runs the first ones, at most
    a few per thread ahead of the finished ones (bounded memory); a sample that does not validate is a
    failed row. ``on_progress(done)`` gets the number of samples finished by this call.
    """
    token = _native.ext.CancelToken() if token is None else token
    run = _native.ext.BatchRun(int(workers), bool(traces), cancel=token)
    ahead = max(64, 8 * (int(workers) or os.cpu_count() or 1))
    count = _Counter(sink, on_progress, None, eager=False)  # the batch counts for the trigger
    params: dict[int, dict[str, Any]] = {}
    raw: dict[int, Any] = {}
    interrupted = False

    def drain(results: list[tuple[int, dict[str, Any]]]) -> None:
        rows = []
        for i, res in results:
            trace = res.pop("trace", None)
            if trace is not None:
                raw[i] = trace
            p = params.pop(i)
            if res["status"] == "failed" and not res["metrics"] and spec.job_template() is not None:
                # a templated sample the core found invalid: the reason the scenario path gives (as without it)
                try:
                    spec.scenario_for(i, p)
                except ConfigError as err:
                    res = _failed(str(err))
            rows.append(_row(spec, i, p, res))
        count.emit(rows)

    try:
        last = time.monotonic()
        for i in indices:
            while run.submitted() - run.done() >= ahead and not token.cancelled and not run.finished():
                # the queue is full: handle finished samples in bursts of a quarter of it (or what
                # finished within BURST s, for the progress bar), not one wake-up a sample
                run.wait(BURST, ahead // 4)
                drain(run.take())
            if token.cancelled:
                break
            p = spec.params(i)
            try:
                job = spec.sample_job(i, p)
            except ConfigError as err:
                run.submit_refused()  # counted by the batch, like the samples it runs
                count.emit([_row(spec, i, p, _failed(str(err)))])
                continue
            params[i] = p
            run.submit(i, *job)
            if time.monotonic() - last > POLL:
                drain(run.take())
                last = time.monotonic()
        run.close()
        while not run.finished():
            run.wait(POLL)  # returns as soon as a sample finishes or the batch ends
            drain(run.take())
    except KeyboardInterrupt:
        token.cancel()
        run.cancel()
        interrupted = True
    except BaseException:  # e.g. a progress callable that raised: stop the batch, write what finished
        run.cancel()
        sink.flush()
        raise
    drain(run.join())
    sink.flush()
    return raw, (interrupted or token.cancelled) and count.done < len(indices)


@functools.lru_cache(maxsize=4)
def _worker_spec(spec_json: str) -> Spec:
    """A study's spec on a Dask worker, built once per worker process and study (its scenario validated
    and its job template probed once, not once per chunk: a worker runs several chunks of a study)."""
    return Spec.from_dict(json.loads(spec_json))


def _dask_chunk(spec_json: str, indices: list[int], traces: bool) -> tuple[list[dict[str, Any]], dict[int, Any]]:
    """Run some samples on a Dask worker (with the worker's threads); returns rows and raw traces."""
    spec = _worker_spec(spec_json)
    threads = 0
    try:
        from distributed import get_worker

        threads = int(get_worker().state.nthreads)
    except (ImportError, ValueError, AttributeError):
        pass
    sink = MemorySink()
    raw, _ = run_embedded(spec, indices, threads, traces, sink)
    return sink.rows().records(), raw


def _task_error(fut: Any) -> str:
    """The reason of a failed row of a Dask chunk that did not finish."""
    if fut.status != "error":
        return f"dask: the task ended as {fut.status}"
    err = fut.exception()
    try:
        text = str(err)
    except Exception:  # an exception whose message cannot be formed
        text = repr(err)
    return f"dask: {type(err).__name__}: {text}"


def run_dask(spec: Spec, client: Any, indices: Sequence[int], traces: bool, chunk_size: int | None, sink: Sink,
             on_progress: Callable[[int], None] | None = None, token: Any = None) -> tuple[dict[int, Any], bool]:
    """Run some samples of a study in chunks on a Dask ``client``; rows go to ``sink`` as chunks finish.

    Returns the raw traces and whether it was interrupted (as :func:`run_embedded`). A worker lost
    mid-study has its chunks re-run by the scheduler on another worker; a chunk that still fails (a
    ``KilledWorker`` after the allowed failures, an error raised on the worker) becomes failed rows
    naming the error. On cancellation the pending chunks are cancelled and the finished rows kept.
    """
    token = _native.ext.CancelToken() if token is None else token
    indices = list(indices)
    n_workers = max(len(client.scheduler_info().get("workers", {})), 1)
    size = chunk_size or max(1, math.ceil(len(indices) / (4 * n_workers)))
    chunks = [indices[a:a + size] for a in range(0, len(indices), size)]
    spec_json = json.dumps(spec.to_dict())
    pending = {client.submit(_dask_chunk, spec_json, c, traces, pure=False, retries=DASK_RETRIES): c
               for c in chunks}
    count = _Counter(sink, on_progress, token, eager=True)  # a chunk is written as it finishes
    raw: dict[int, Any] = {}
    interrupted = False
    try:
        while pending and not token.cancelled:
            ready = [f for f in pending if f.done()]
            if not ready:
                time.sleep(POLL)
            for fut in ready:
                chunk = pending.pop(fut)
                if fut.status == "finished":
                    rows, tr = fut.result()
                    raw.update(tr)
                else:  # "error" (e.g. KilledWorker) or "cancelled" (e.g. the client was closed)
                    why = _task_error(fut)
                    rows = [_row(spec, i, spec.params(i), _failed(why)) for i in chunk]
                count.emit(rows)
                if token.cancelled:
                    break
    except KeyboardInterrupt:
        token.cancel()
        interrupted = True
    if pending:
        client.cancel(list(pending))
    return raw, (interrupted or token.cancelled) and count.done < len(indices)
