"""The calling thread's share of an embedded Monte-Carlo study (a benchmark, not a test).

    python benches/calling_thread.py [--samples 256] [--rounds 3]

Whole R13 runs with the payload varied, on 2 workers, alternating two ways of waiting for finished
samples while the queue is full: once a sample (``BatchRun.wait`` with ``at_least=1``, as before the
bursts) and in bursts (as shipped). Prints, per study, the calling thread's CPU a sample
(``time.thread_time``; on two cores it is taken from the two workers) and the utilization u₂, the
samples' summed run time over 2 × the call's wall time. One factor changes: the waiting.
"""

from __future__ import annotations

import argparse
import time

import cohydra
import cohydra._native as native

BASE = {"seed": 3, "progress": False, "vary": {"plant.object.mass": "±20%"}}


class _OncePerSample:
    """``BatchRun`` whose ``wait`` returns at the first finished sample (the waits before the bursts)."""

    def __init__(self, *args, **kw) -> None:
        self._run = _SHIPPED(*args, **kw)

    def wait(self, timeout: float, at_least: int = 1) -> bool:
        return self._run.wait(min(timeout, 0.02), 1)

    def __getattr__(self, name: str):
        return getattr(self._run, name)


_SHIPPED = native.ext.BatchRun


def study(once_per_sample: bool, samples: int) -> tuple[float, float]:
    native.ext.BatchRun = _OncePerSample if once_per_sample else _SHIPPED
    try:
        cpu, start = time.thread_time(), time.perf_counter()
        st = cohydra.montecarlo("R13", workers=2, samples=samples, **BASE)
        wall, cpu = time.perf_counter() - start, time.thread_time() - cpu
    finally:
        native.ext.BatchRun = _SHIPPED
    return cpu / samples, float(st.table["wall_time"].sum()) / (2 * wall)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--samples", type=int, default=256)
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args()
    cohydra.montecarlo("R13", samples=4, duration=0.3, **BASE)  # imports, caches
    for r in range(args.rounds):
        for once, label in ((True, "once a sample"), (False, "bursts")):
            cpu, u2 = study(once, args.samples)
            print(f"round {r}, {label:>13}: calling thread {cpu * 1e6:4.0f} µs a sample, u2 {u2:.4f}", flush=True)


if __name__ == "__main__":
    main()
