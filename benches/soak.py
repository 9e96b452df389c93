"""Soak: long work completes with flat memory.

    python benches/soak.py [--out DIR] [--hours 1.0] [--samples 20000] [--study-duration 0.3]

Two cases, each with the process's resident memory (RSS, from /proc/self/status) sampled by a
background thread every 0.2 s while the work runs:

1. ``run``: scenario R15 in sampled mode at 1 kHz for ``--hours`` of simulated time (default one hour,
   3.6 million controller periods), recording one sample per simulated second
   (``simulation.record_every = 1000``) so that the trajectory itself stays small;
2. ``study``: a ``--samples``-sample Monte-Carlo study (default 20 000) of R13 shortened to
   ``--study-duration`` s (±20 % object mass), traces off, on every core.

Each case is warmed up first (a short run or a 4-sample study) so that imports and caches are not
counted as growth. Without a checkpoint a study keeps every finished row in memory for its table
(a few KiB per sample: growth is expected, proportional to the samples); ``--checkpoint DIR`` adds the
study with its rows written to DIR, whose memory should stay flat until the table is read back at
the end. The run's own trajectory grows with its recorded rows (rows × channels × 8 bytes).

"Flat" is judged on the RSS growth from the end of the first tenth of the work (start-up, imports
and first allocations done) to the end, against the RSS at that point: the script prints both, the
peak, and the work's wall time; ``--out`` writes ``soak.json`` and ``soak.png`` (RSS over wall time).
A benchmark script, not a test: the numbers depend on the machine and its load.
"""

from __future__ import annotations

import argparse
import json
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any


def rss_mib() -> float:
    """Resident set size of this process (MiB)."""
    with open("/proc/self/status", encoding="ascii") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    raise RuntimeError("no VmRSS in /proc/self/status")


def sampled(work: Callable[[], Any], every: float = 0.2) -> tuple[Any, list[tuple[float, float]], float]:
    """Run ``work()`` while a thread samples (wall time, RSS); returns (result, samples, wall time)."""
    samples: list[tuple[float, float]] = []
    stop = threading.Event()
    start = time.perf_counter()

    def sampler() -> None:
        while not stop.is_set():
            samples.append((time.perf_counter() - start, rss_mib()))
            stop.wait(every)

    th = threading.Thread(target=sampler, daemon=True)
    th.start()
    try:
        out = work()
    finally:
        stop.set()
        th.join()
    wall = time.perf_counter() - start
    samples.append((wall, rss_mib()))
    return out, samples, wall


def summary(name: str, samples: list[tuple[float, float]], wall: float, extra: dict[str, Any]) -> dict[str, Any]:
    """RSS at a tenth of the work, at the end, the growth in between and the peak."""
    tenth = next(r for t, r in samples if t >= 0.1 * wall)
    end = samples[-1][1]
    return {"case": name, "wall_time_s": wall, "rss_at_10pct_mib": tenth, "rss_end_mib": end,
            "growth_after_10pct_mib": end - tenth, "growth_after_10pct_rel": (end - tenth) / tenth,
            "rss_peak_mib": max(r for _, r in samples), "samples": samples, **extra}


def soak_run(hours: float) -> dict[str, Any]:
    """Case 1: R15 sampled at 1 kHz for ``hours`` of simulated time."""
    import cohydra

    cohydra.run("R15", progress=False, mode="sampled", duration=0.1)  # warm-up: imports and caches
    duration = 3600.0 * hours
    res, samples, wall = sampled(lambda: cohydra.run("R15", progress=False, mode="sampled", duration=duration,
                                                     record_every=1000))
    stopped = res.metrics.get("stopped")
    return summary("run", samples, wall, {"simulated_s": duration, "recorded_rows": len(res),
                                          "real_time_factor": duration / wall, "stopped": stopped,
                                          "final_abs_error_y_m": float(res.metrics["final_abs_error"]["y"])})


def soak_study(n: int, duration: float, checkpoint: Path | None = None) -> dict[str, Any]:
    """Case 2: an ``n``-sample study of R13 shortened to ``duration`` s, traces off; with ``checkpoint``
    (a directory, emptied first) the finished rows go to Parquet parts there instead of memory."""
    import shutil

    import cohydra

    if checkpoint is not None:
        shutil.rmtree(checkpoint, ignore_errors=True)
    kw: dict[str, Any] = {} if checkpoint is None else {"checkpoint": str(checkpoint)}

    # warm up outside the measurement: imports (pandas, pyarrow: tens of MiB), caches, the thread pool
    cohydra.montecarlo("R13", samples=4, seed=1, progress=False, vary={"plant.object.mass": "±20%"}, duration=duration)
    study, samples, wall = sampled(lambda: cohydra.montecarlo("R13", samples=n, seed=13, progress=False,
                                                              vary={"plant.object.mass": "±20%"}, duration=duration,
                                                              **kw))
    counts = study.table["status"].value_counts().to_dict()
    name = "study" if checkpoint is None else "study (checkpoint)"
    return summary(name, samples, wall, {"samples_run": len(study.table), "status_counts": counts,
                                            "samples_per_s": len(study.table) / wall})


def figure(results: list[dict[str, Any]], path: Path) -> None:
    """RSS over wall time, one panel per case."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(results), figsize=(5 * len(results), 3.2), squeeze=False)
    for ax, r in zip(axes[0], results):
        t, rss = zip(*r["samples"])
        ax.plot(t, rss)
        ax.axvline(0.1 * r["wall_time_s"], color="0.6", ls="--", lw=0.8)
        ax.set(xlabel="wall time (s)", ylabel="RSS (MiB)", title=r["case"], ylim=(0, 1.2 * max(rss)))
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--hours", type=float, default=1.0)
    ap.add_argument("--samples", type=int, default=20000)
    ap.add_argument("--study-duration", type=float, default=0.3)
    ap.add_argument("--checkpoint", type=Path, default=None,
                    help="also run the study with checkpoint=DIR (rows on disk instead of in memory)")
    ap.add_argument("--cases", default="run,study", help="comma-separated: run, study")
    args = ap.parse_args()
    cases = set(args.cases.split(","))
    results = []
    if "run" in cases:
        results.append(soak_run(args.hours))
    if "study" in cases:
        results.append(soak_study(args.samples, args.study_duration))
    if args.checkpoint is not None:
        results.append(soak_study(args.samples, args.study_duration, args.checkpoint))
    for r in results:
        print(f"{r['case']:>5}: wall {r['wall_time_s']:.1f} s, RSS {r['rss_at_10pct_mib']:.1f} MiB at 10 % → "
              f"{r['rss_end_mib']:.1f} MiB at the end (growth {r['growth_after_10pct_mib']:+.1f} MiB, "
              f"{100 * r['growth_after_10pct_rel']:+.1f} %), peak {r['rss_peak_mib']:.1f} MiB",
              {k: v for k, v in r.items() if k not in ("samples", "case") and not k.startswith("rss")
               and not k.startswith("growth") and k != "wall_time_s"})
    if args.out:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "soak.json").write_text(json.dumps(results, indent=1, default=str))
        figure(results, args.out / "soak.png")
        print("wrote", args.out / "soak.json", args.out / "soak.png")


if __name__ == "__main__":
    main()
