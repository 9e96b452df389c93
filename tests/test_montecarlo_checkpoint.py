"""Monte-Carlo checkpoints: rows on disk as they finish, resume after an interruption or a SIGKILL gives the
table of an uninterrupted study, the directory rules, a reader that survives a crash at any point, the CLI."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import textwrap
import time

import cohydra
import pandas as pd
import pyarrow.parquet as pq
import pytest
from cohydra.cli import main
from cohydra.montecarlo import Study
from cohydra.montecarlo import checkpoint as ckpt

# short R5 runs (0.1 s); a failed case at index 0 (a row without metrics) and a varied mass
CASES = {"controller.k_d": [-700.0] + [700.0] * 23}
STUDY = {"samples": 24, "vary": {"plant.object.mass": "uniform(60, 100)"}, "cases": CASES, "seed": 5,
         "duration": 0.1, "workers": 2, "progress": False}
#: Columns that measure the machine, not the model: they differ between two runs of a sample.
WALL = ["wall_time", "real_time_factor"]


def _frame(study):
    return study.table.drop(columns=WALL)


def _on_disk(directory):
    """Rows in the parts of a checkpoint (one per index), as a DataFrame sorted by index."""
    parts = [pd.read_parquet(p) for p in sorted(directory.glob("part-*.parquet"))]
    return pd.concat(parts).drop_duplicates("index").sort_values("index").set_index("index")


@pytest.fixture(scope="module")
def reference():
    """The uninterrupted study, in memory."""
    return cohydra.montecarlo("R5", **STUDY)


def _resume(directory, **kw):
    return cohydra.montecarlo("R5", checkpoint=directory, resume=True, **{**STUDY, **kw})


def test_interrupted_study_resumes_to_the_uninterrupted_table(reference, tmp_path):
    d = tmp_path / "cp"
    with pytest.warns(UserWarning, match="montecarlo interrupted"):
        first = cohydra.montecarlo("R5", checkpoint=d, cancel=cohydra.CancelToken(after_samples=9), **STUDY)
    # the batch counts every finished sample (the refused sample 0 too) and fires at 9; the sample then
    # running on the other thread may pass its last cancel check and finish: 9 or 10 rows
    assert first.interrupted and 9 <= len(first.table) < 11
    on_disk = _on_disk(d)
    assert sorted(on_disk.index) == sorted(first.table["index"])  # every finished row is on disk
    assert (d / "spec.json").is_file()
    calls = []
    again = _resume(d, progress=lambda done, total: calls.append(done))
    assert not again.interrupted and again.resumed == len(on_disk)
    # only the missing samples ran: the counts start above the rows on disk and end at the total
    assert calls[0] > len(on_disk) and calls[-1] == 24 and len(calls) <= 24 - len(on_disk)
    pd.testing.assert_frame_equal(_frame(again), _frame(reference))
    assert again.table.loc[0, "status"] == "failed"
    # the rows of the first call were read, not re-run (their wall times are those on disk)
    t = again.table.set_index("index")
    pd.testing.assert_series_equal(t.loc[on_disk.index, "wall_time"], on_disk["wall_time"])
    # a complete checkpoint resumes to the same table without running anything
    done = _resume(d)
    assert done.resumed == 24
    pd.testing.assert_frame_equal(done.table, again.table)
    # Study.save / load keep working, and record the checkpoint
    loaded = Study.load(again.save(tmp_path / "saved", figure=False))
    pd.testing.assert_frame_equal(loaded.table, again.table)
    assert loaded.checkpoint == str(d) and loaded.resumed == again.resumed


def test_a_different_study_or_a_used_directory_is_refused(tmp_path):
    d = tmp_path / "cp"
    small = {**STUDY, "samples": 4, "cases": None}
    cohydra.montecarlo("R5", checkpoint=d, **small)
    for change, what in [({"seed": 6}, "seed"), ({"samples": 5}, "samples"), ({"duration": 0.2}, "scenario"),
                         ({"vary": {"plant.object.mass": "uniform(60, 90)"}}, "vary"),
                         ({"max_position_error": 0.5}, "max_position_error")]:
        with pytest.raises(cohydra.ConfigError) as info:
            cohydra.montecarlo("R5", checkpoint=d, resume=True, **{**small, **change})
        assert info.value.field == "checkpoint" and what in str(info.value), change
    with pytest.raises(cohydra.ConfigError, match="resume=True") as info:
        cohydra.montecarlo("R5", checkpoint=d, **small)
    assert info.value.field == "checkpoint"
    # the seed may be left out on a resume: it is the checkpoint's
    kept = cohydra.montecarlo("R5", checkpoint=d, resume=True, **{**small, "seed": None})
    assert kept.seed == 5 and kept.resumed == 4
    # overwrite starts again (and deletes only the checkpoint's files)
    (d / "notes.txt").write_text("mine")
    with pytest.raises(cohydra.ConfigError, match="holds no study checkpoint"):
        cohydra.montecarlo("R5", checkpoint=d, overwrite=True, **small)
    (d / "notes.txt").unlink()
    fresh = cohydra.montecarlo("R5", checkpoint=d, overwrite=True, **{**small, "seed": 6})
    assert fresh.resumed == 0 and fresh.seed == 6 and len(fresh.table) == 4
    (tmp_path / "file").write_text("x")
    for bad, kw in [(tmp_path / "file", {}), (d, {"resume": True, "overwrite": True}), (3.5, {})]:
        with pytest.raises(cohydra.ConfigError) as info:
            cohydra.montecarlo("R5", checkpoint=bad, **{**small, **kw})
        assert info.value.field == "checkpoint"
    (d / "spec.json").write_text("{not json")
    for seed in (5, None):
        with pytest.raises(cohydra.ConfigError, match="cannot read") as info:
            cohydra.montecarlo("R5", checkpoint=d, resume=True, **{**small, "seed": seed})
        assert info.value.field == "checkpoint"
    # resume on a new directory starts the study
    new = cohydra.montecarlo("R5", checkpoint=tmp_path / "new", resume=True, **small)
    assert new.resumed == 0 and len(new.table) == 4


def test_reader_survives_a_crash_at_any_point(reference, tmp_path, monkeypatch):
    # write whatever finished at every look at the batch, and merge every 3 small parts: many merges
    monkeypatch.setattr(ckpt, "FLUSH_SECONDS", 0.0)
    monkeypatch.setattr(ckpt, "MERGE_COUNT", 3)
    merges = []
    merge = ckpt.Checkpoint._merge_small
    monkeypatch.setattr(ckpt.Checkpoint, "_merge_small", lambda self: (merges.append(1), merge(self)))
    d = tmp_path / "cp"
    study = cohydra.montecarlo("R5", checkpoint=d, **STUDY)
    parts = sorted(d.glob("part-*.parquet"))
    assert merges and sum(pq.ParquetFile(p).metadata.num_rows for p in parts) == 24
    pd.testing.assert_frame_equal(_frame(study), _frame(reference))
    # a crash between writing a merged part and deleting the merged ones leaves rows twice; a crash while
    # writing a part leaves a temporary file: the reader keeps one row per index and ignores the temporary
    shutil.copy(parts[0], d / "part-99999.parquet")
    (d / ".tmp-part-100000.parquet.123").write_bytes(b"PAR1 truncated")
    back = _resume(d)
    assert back.resumed == 24 and not list(d.glob(".tmp-*"))
    pd.testing.assert_frame_equal(back.table, study.table)
    # lose some rows (a part deleted): the resume runs them again
    lost = pq.read_table(parts[-1]).column("index").to_pylist()
    for p in d.glob("part-*.parquet"):
        if set(pq.read_table(p).column("index").to_pylist()) & set(lost):
            p.unlink()
    again = _resume(d)
    assert again.resumed <= 24 - len(lost)
    pd.testing.assert_frame_equal(_frame(again), _frame(reference))


# The study writes every finished batch of rows at once (FLUSH_SECONDS = 0) and, once k rows are on disk, its
# progress callback blocks: the kill then always comes mid-study, however fast the samples run.
_KILLED = """
import threading
import cohydra
from cohydra.montecarlo import checkpoint as ckpt
ckpt.FLUSH_SECONDS = 0.0
def hold(done, total):
    if ckpt.count_rows({dir!r}) >= {k}:
        threading.Event().wait()
cohydra.montecarlo("R5", samples={n}, vary={{"plant.object.mass": "uniform(60, 100)"}}, seed=21, duration=0.1,
                   workers=1, progress=hold, checkpoint={dir!r})
raise SystemExit("the study finished before it was killed")
"""


def test_sigkill_mid_study_loses_only_the_samples_in_flight(tmp_path):
    n, k = 160, 25
    d = tmp_path / "cp"
    proc = subprocess.Popen([sys.executable, "-c", textwrap.dedent(_KILLED.format(n=n, k=k, dir=str(d)))])
    try:
        seen = 0
        for _ in range(20_000):  # polls of the directory, not a timeout: the study holds once k rows are written
            seen = ckpt.count_rows(d) if d.is_dir() else 0
            if seen >= k or proc.poll() is not None:
                break
            time.sleep(0.005)
        assert proc.poll() is None, "the study ended before it was killed"
        assert seen >= k
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.kill()
        proc.wait()
    assert proc.returncode == -signal.SIGKILL
    on_disk = _on_disk(d)
    assert k <= len(on_disk) < n  # what was on disk before the kill still is
    calls = []
    kw = {"samples": n, "vary": {"plant.object.mass": "uniform(60, 100)"}, "seed": 21, "duration": 0.1,
          "workers": 2}
    resumed = cohydra.montecarlo("R5", checkpoint=d, resume=True, progress=lambda done, total: calls.append(done),
                                 **kw)
    assert resumed.resumed == len(on_disk) and calls[-1] == n
    assert len(calls) <= n - len(on_disk)  # one call per finished batch of rows: only the missing ones ran
    t = resumed.table.set_index("index")
    pd.testing.assert_series_equal(t.loc[on_disk.index, "wall_time"], on_disk["wall_time"])  # not re-run
    whole = cohydra.montecarlo("R5", progress=False, **kw)
    pd.testing.assert_frame_equal(_frame(resumed), _frame(whole))


def test_cli_checkpoint_and_resume(reference, tmp_path, capsys):
    d, out = tmp_path / "cp", tmp_path / "out"
    cases = tmp_path / "cases.csv"
    pd.DataFrame(CASES).to_csv(cases, index=False)
    args = ["montecarlo", "R5", "--samples", "24", "--seed", "5", "--workers", "2", "--duration", "0.1",
            "--vary", "plant.object.mass=uniform(60,100)", "--cases", str(cases), "--out", str(out),
            "--no-progress", "--no-figures", "--checkpoint", str(d)]
    assert main(args) == 0
    assert main(args) == 1 and "resume" in capsys.readouterr().err
    assert main([*args, "--resume"]) == 0
    assert "24 read from" in capsys.readouterr().out
    pd.testing.assert_frame_equal(_frame(Study.load(out)), _frame(reference))
    assert main([a for a in args if a != str(d) and a != "--checkpoint"] + ["--resume"]) == 1
    assert "--checkpoint" in capsys.readouterr().err


def test_a_directory_being_written_is_locked(tmp_path):
    d = tmp_path / "cp"
    spec = cohydra.montecarlo("R5", **{**STUDY, "samples": 1, "cases": None})._spec
    held = ckpt.Checkpoint.open(d, spec)
    try:
        with pytest.raises(cohydra.ConfigError, match="being written by another study") as info:
            ckpt.Checkpoint.open(d, spec, resume=True)
        assert info.value.field == "checkpoint"
    finally:
        held.close()
    ckpt.Checkpoint.open(d, spec, resume=True).close()  # released: it opens again
