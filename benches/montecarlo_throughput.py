"""Throughput and memory of Monte-Carlo batches (a benchmark, not a test).

    python benches/montecarlo_throughput.py [--scenario R5] [--samples 40] [--duration S]

Prints, for one scenario with a payload / bulk-modulus / friction variation:

* runs per second on one thread and on all cores (``cohydra.montecarlo`` end to
  end, preparation of the samples included), and the parallel efficiency
  (all-core rate / single-thread rate; ideal = number of cores);
* the Python-side preparation time per sample (drawing, validating, serializing);
* the growth of the peak memory of a (warmed-up) process per sample of a batch,
  without and with full traces, for increasing run lengths: without traces it
  must not grow with the run length.

All numbers come from one run of this script on the machine at hand; compare ratios.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time

VARY = {
    "plant.object.mass": "uniform(40, 120)",
    "plant.robots[*].actuators[*].bulk_modulus": "±30%",
}
FRICTION = {"viscous": "plant.friction.k_damp", "lugre": "plant.friction.{f_st,f_sl,sigma2}"}

_CHILD = r"""
import json, resource, sys
import cohydra
args = json.loads(sys.argv[1])
kw = dict(vary=args["vary"], seed=1, workers=1, progress=False)
cohydra.montecarlo(args["scenario"], samples=1, duration=0.1, **kw)  # imports, allocator warm-up
before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
st = cohydra.montecarlo(args["scenario"], samples=args["samples"], duration=args["duration"],
                        traces=args["traces"], **kw)
assert (st.table["status"] == "ok").all(), st.table["status"].value_counts()
after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(json.dumps({"before_kib": before, "after_kib": after, "records": int(st.table["samples"].iloc[0])}))
"""


def _peak_rss(scenario: str, samples: int, duration: float, traces: bool) -> tuple[float, int]:
    """Peak-RSS growth (KiB per sample) of a fresh, warmed-up process running the batch, and records per run."""
    arg = json.dumps({"scenario": scenario, "samples": samples, "duration": duration, "traces": traces, "vary": VARY})
    out = subprocess.run([sys.executable, "-c", _CHILD, arg], capture_output=True, text=True, check=True)
    d = json.loads(out.stdout.strip().splitlines()[-1])
    return (d["after_kib"] - d["before_kib"]) / samples, d["records"]


def main() -> None:
    import cohydra
    from cohydra.montecarlo.spec import build_spec

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", default="R5", help="scenario id (default R5; R13 once it exists)")
    ap.add_argument("--samples", type=int, default=40, help="samples per throughput measurement")
    ap.add_argument("--duration", type=float, default=None, help="simulated time per run (default: the scenario's)")
    ap.add_argument("--no-memory", action="store_true", help="skip the memory measurement")
    args = ap.parse_args()

    sc = cohydra.load_scenario(args.scenario)
    friction = FRICTION.get(sc.plant_config["friction"]["model"])
    if friction:
        VARY[friction] = "±50%"
    duration = args.duration or float(sc.simulation["duration"])
    cores = os.cpu_count() or 1
    print(f"scenario {sc.id}, {duration:g} s simulated per run, {args.samples} samples, {cores} cores")
    print(f"varied: {VARY}")

    spec = build_spec(sc.with_changes({"simulation.duration": duration}), VARY, None, 1, args.samples, None)
    spec.job_template()  # once per study
    t0 = time.perf_counter()
    for i in range(args.samples):
        spec.sample_job(i, spec.params(i))
    prep = (time.perf_counter() - t0) / args.samples

    cohydra.montecarlo(sc, samples=2, vary=VARY, seed=0, workers=1, duration=duration, progress=False)  # warm-up
    rates = {}
    cpu_per_run = {}
    print(f"load average before: {os.getloadavg()[0]:.2f} (other processes compete for the cores)")
    for workers in (1, cores):
        c0 = resource.getrusage(resource.RUSAGE_SELF)
        t0 = time.perf_counter()
        st = cohydra.montecarlo(sc, samples=args.samples, vary=VARY, seed=1, workers=workers, duration=duration,
                                progress=False)
        wall = time.perf_counter() - t0
        c1 = resource.getrusage(resource.RUSAGE_SELF)
        cpu = (c1.ru_utime - c0.ru_utime) + (c1.ru_stime - c0.ru_stime)
        rates[workers] = args.samples / wall
        cpu_per_run[workers] = cpu / args.samples
        run_wall = float(st.table["wall_time"].mean())
        status = {str(k): int(v) for k, v in st.table["status"].value_counts().items()}
        print(f"  workers={workers}: {wall:.2f} s for {args.samples} runs -> {rates[workers]:.2f} runs/s "
              f"(CPU {cpu_per_run[workers] * 1e3:.1f} ms/run, mean run wall time {run_wall * 1e3:.1f} ms; {status})")
    eff = rates[cores] / rates[1]
    print(f"parallel efficiency on {cores} cores: {eff:.2f}x (ideal {cores}x); "
          f"CPU time per run, all cores / one thread: {cpu_per_run[cores] / cpu_per_run[1]:.3f}")
    print(f"Python preparation per sample: {prep * 1e3:.2f} ms")

    if args.no_memory:
        return
    n_mem = 8
    print(f"peak-memory growth per sample, fresh process, {n_mem} samples on one thread (KiB/sample):")
    print(f"  {'duration (s)':>12} {'records':>8} {'no traces':>10} {'traces':>10}")
    for factor in (0.5, 1.0, 2.0, 4.0):
        d = duration * factor
        no_tr, records = _peak_rss(args.scenario, n_mem, d, False)
        tr, _ = _peak_rss(args.scenario, n_mem, d, True)
        print(f"  {d:>12g} {records:>8d} {no_tr:>10.1f} {tr:>10.1f}")


if __name__ == "__main__":
    main()
