"""Monte-Carlo studies on Dask: the embedded table from a local cluster, rows written as chunks finish,
deterministic interruption, a worker killed mid-study (its chunks re-run elsewhere, the table unchanged) and
chunks that cannot finish (failed rows, no hang). One cluster for the module (its start-up dominates)."""

from __future__ import annotations

import os
import signal
from types import SimpleNamespace

import cohydra
import pandas as pd
import pytest
from cohydra.montecarlo.backends import MemorySink, run_dask
from cohydra.montecarlo.spec import build_spec

distributed = pytest.importorskip("distributed")

STUDY = {"samples": 16, "vary": {"plant.object.mass": "uniform(60, 100)", "plant.friction.k_damp": "±30%"},
         "seed": 13, "duration": 0.3, "progress": False}
#: Columns that measure the machine, not the model.
WALL = ["wall_time", "real_time_factor"]


def _frame(study):
    return study.table.drop(columns=WALL)


@pytest.fixture(scope="module")
def client():
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                  silence_logs=50) as cluster, distributed.Client(cluster) as c:
        yield c


@pytest.fixture
def dask(client):
    """The module's client with a worker up (the worker test kills one; its nanny restarts it, which may
    fail on a loaded machine: the tests do not depend on it)."""
    client.wait_for_workers(1, timeout=120)
    return client


@pytest.fixture(scope="module")
def embedded():
    return cohydra.montecarlo("R5", workers=2, **STUDY)


def test_dask_local_cluster_gives_the_embedded_table_and_writes_chunks_as_they_finish(dask, embedded, tmp_path):
    d = tmp_path / "cp"
    with pytest.warns(UserWarning, match="montecarlo interrupted: 8 of 16"):
        first = cohydra.montecarlo("R5", client=dask, chunk_size=4, checkpoint=d,
                                   cancel=cohydra.CancelToken(after_samples=8), **STUDY)
    assert first.interrupted and len(list(d.glob("part-*.parquet"))) == 2  # one part per finished chunk
    calls = []
    study = cohydra.montecarlo("R5", client=dask, chunk_size=4, checkpoint=d, resume=True,
                               **{**STUDY, "progress": lambda done, total: calls.append(done)})
    assert study.backend == "dask" and study.resumed == 8
    assert calls == [12, 16]  # one report per finished chunk, only the missing ones ran
    assert len(list(d.glob("part-*.parquet"))) == 4
    pd.testing.assert_frame_equal(_frame(study), _frame(embedded))


def test_dask_study_stops_on_the_token_and_on_ctrl_c(dask, embedded):
    with pytest.warns(UserWarning, match="montecarlo interrupted"):
        study = cohydra.montecarlo("R5", client=dask, chunk_size=1, cancel=cohydra.CancelToken(after_samples=4),
                                   **STUDY)
    assert study.interrupted and 4 <= len(study.table) < 4 + 2

    def ctrl_c(done, total):
        if done >= 3:
            raise KeyboardInterrupt

    with pytest.warns(UserWarning, match="montecarlo interrupted"):
        stopped = cohydra.montecarlo("R5", client=dask, chunk_size=1, **{**STUDY, "progress": ctrl_c})
    assert stopped.interrupted and 3 <= len(stopped.table) < 16
    for s in (study, stopped):
        got = _frame(s).set_index("index")
        pd.testing.assert_frame_equal(got, _frame(embedded).set_index("index").loc[got.index])


def test_a_worker_killed_mid_study_changes_nothing(dask, embedded):
    dask.wait_for_workers(2, timeout=120)
    pids = dask.run(os.getpid)  # worker address -> pid
    killed = []

    def kill_one(done, total):
        # once the first chunk has finished, kill (SIGKILL) a worker that is running a chunk
        if not killed:
            busy = [w for w, keys in dask.processing().items() if keys and w in pids]
            killed.append((pids[busy[0]], len(dask.processing()[busy[0]])) if busy else (None, 0))
            if busy:
                os.kill(killed[0][0], signal.SIGKILL)

    study = cohydra.montecarlo("R5", client=dask, chunk_size=2, **{**STUDY, "progress": kill_one})
    assert killed and killed[0][1] > 0, "no worker was running a chunk after the first one finished"
    assert not study.interrupted
    assert (study.table["status"] == "ok").all()
    pd.testing.assert_frame_equal(_frame(study), _frame(embedded))
    assert killed[0][0] not in dask.run(os.getpid).values()  # the worker process is gone


class _Future:
    """A finished or failed Dask future, as far as run_dask looks at one."""

    def __init__(self, status, value=None, error=None):
        self.status, self._value, self._error = status, value, error

    def done(self):
        return True

    def result(self):
        return self._value

    def exception(self):
        return self._error


class _Client:
    """A client whose chunks run at once in this process, except the one holding sample ``lost``, which
    ends as the scheduler ends a task whose workers kept dying (KilledWorker)."""

    def __init__(self, lost):
        self.lost, self.cancelled = lost, []

    def scheduler_info(self):
        return {"workers": {"a": {}, "b": {}}}

    def submit(self, fn, spec_json, chunk, traces, **kw):
        if self.lost in chunk:
            worker = SimpleNamespace(address="tcp://127.0.0.1:4001")
            return _Future("error", error=distributed.KilledWorker("chunk", worker, 3))
        return _Future("finished", value=fn(spec_json, chunk, traces))

    def cancel(self, futures):
        self.cancelled.extend(futures)


def test_a_chunk_that_cannot_finish_becomes_failed_rows(embedded):
    spec = build_spec(cohydra.load_scenario("R5").with_changes({"simulation.duration": 0.3}),
                      STUDY["vary"], None, STUDY["seed"], STUDY["samples"], None)
    sink = MemorySink()
    _, interrupted = run_dask(spec, _Client(lost=5), range(16), False, 4, sink)
    rows = {r["index"]: r for r in sink.rows().records()}
    assert not interrupted and sorted(rows) == list(range(16))
    for i in range(4, 8):
        assert rows[i]["status"] == "failed" and rows[i]["reason"].startswith("dask: KilledWorker")
        assert rows[i]["plant.object.mass"] == embedded.table.loc[i, "plant.object.mass"]  # the drawn values
    assert all(rows[i]["status"] == "ok" for i in range(16) if not 4 <= i < 8)


def test_cpu_bound_settings_are_dask_settings_and_reach_the_worker_processes():
    """``DASK_CPU_BOUND`` names settings Dask has (a renamed one would be silently ignored), and a cluster
    created inside ``dask.config.set(DASK_CPU_BOUND)`` runs its worker processes with them; the same study
    gives the same table as with Dask's defaults."""
    import dask as dask_config
    from cohydra.montecarlo import DASK_CPU_BOUND

    missing = object()
    for key, value in DASK_CPU_BOUND.items():
        default = dask_config.config.get(key, default=missing)
        assert default is not missing, key
        assert default != value, f"{key} is Dask's default already"
    with dask_config.config.set(DASK_CPU_BOUND), \
            distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None,
                                     silence_logs=50) as cluster, distributed.Client(cluster) as c:
        seen = c.run(lambda: {k: dask_config.config.get(k) for k in DASK_CPU_BOUND})
        study = cohydra.montecarlo("R5", client=c, **STUDY)
    assert list(seen.values()) == [DASK_CPU_BOUND]
    ref = cohydra.montecarlo("R5", workers=1, **STUDY)
    pd.testing.assert_frame_equal(_frame(study), _frame(ref))
