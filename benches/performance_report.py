"""Performance report: work-precision diagrams, throughput against the targets, and where one
closed-loop right-hand side spends its time (a benchmark script, not a test).

    python benches/performance_report.py --out docs [--baseline REV] [--quick]

Writes ``<out>/performance.md`` and ``<out>/figures/performance/work_precision.png``; every number
in the text is computed here, in this run (the machines are noisy: read ratios within one run).

* **Work precision** (R13 and R15 continuous, R15 sampled at 1 kHz): each integrator at a range of
  tolerances (rk4: steps), against a tight reference (dopri5, rtol 1e-10, atol 1e-12). The error
  is the largest position error ‖(x, y) − (x, y)_ref‖ over the recorded samples; the accuracy
  criterion of the scenarios is that the metrics ``max_position_error_mm`` and the final position
  error both lie within 1 % of the reference's. The wall time is the whole ``cohydra.run`` call
  (best of ``--repeats`` rounds, each of which runs every setting of the case once, so that the
  machine's speed drifting over a minute does not pick the fastest method).
* **Throughput**: the shipped scenarios as a ratio to real time, Python's share of a sampled run,
  and the Monte-Carlo parallel efficiency (2 workers / 1 worker, the embedded batch).
* **Where the time goes**: the criterion group ``rhs split`` of ``cargo bench --bench plant``.
* **Baseline** (``--baseline REV``): the same throughput runs with the package built from REV in a
  virtual environment of its own under ``target/perf-baseline`` (built once, reused), and its
  criterion figures of the plant derivative and the DSC update, in this same run, the two checkouts
  alternating round by round (each figure the fastest of its rounds).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
#: The reference: dopri5 at rtol 1e-10, atol 1e-12, with no step budget per period.
REF = {"simulation.integrator": "dopri5", "simulation.rtol": 1e-10, "simulation.atol": 1e-12,
       "simulation.max_steps_per_period": 0}
TOLS = (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8)
#: (case label, scenario, changes): the three cases of the diagrams.
#: R15 continuous runs 14.99 s: its sine reference ends at 15 s with a jump of the DSC's desired force,
#: which the tight reference cannot step across (its step falls below h_min in the last nanosecond).
CASES = (("R13 continuous", "R13", {}), ("R15 continuous", "R15", {"simulation.duration": 14.99}),
         ("R15 sampled 1 kHz", "R15", {"simulation.mode": "sampled"}))
CRITERION_1PCT = 0.01


def _best_run(sc: Any, repeats: int) -> tuple[Any, float]:
    import cohydra

    best, res = math.inf, None
    for _ in range(repeats):
        start = time.perf_counter()
        run = cohydra.run(sc, progress=False)
        _ = run.metrics
        wall = time.perf_counter() - start
        if wall < best:  # the fastest call, with its own core time (Python's share is of that call)
            best, res = wall, run
    return res, best


def _final_mm(m: dict[str, Any]) -> float:
    return 1e3 * math.hypot(m["final_abs_error"]["x"], m["final_abs_error"]["y"])


def methods(sampled: bool, quick: bool) -> list[tuple[str, str, dict[str, Any]]]:
    """(method, setting label, changes) of one diagram."""
    tols = TOLS[1:5] if quick else TOLS
    out = []
    if sampled:
        for dt in (1e-3, 5e-4, 2e-4, 1e-4):
            out.append(("rk4", f"dt {dt:g}", {"simulation.integrator": "rk4", "simulation.dt": dt}))
    for name in ("dopri5", "tsit5"):
        for tol in tols:
            out.append((name, f"rtol {tol:g}", {"simulation.integrator": name, "simulation.rtol": tol,
                                                "simulation.atol": tol * 1e-2}))
    for tol in (1e-4,):  # one setting: each step costs an exact Jacobian (tens of seconds on R15)
        out.append(("rodas4", f"rtol {tol:g}", {"simulation.integrator": "rodas4", "simulation.rtol": tol,
                                                "simulation.atol": tol * 1e-2}))
    return out


def work_precision(quick: bool, repeats: int, log: Any) -> list[dict[str, Any]]:
    """One row per (case, method, setting): wall time, steps, error against the reference, metrics."""
    import numpy as np

    import cohydra

    rows = []
    for label, sid, changes in CASES:
        base = cohydra.Scenario.load(sid).with_changes(changes)
        ref, ref_wall = _best_run(base.with_changes(REF), 1)
        rm = ref.metrics
        if rm.get("stopped"):
            raise RuntimeError(f"{label}: the reference stopped: {rm['stopped']}")
        ref_max, ref_final = rm["error"]["max_position_error_mm"], _final_mm(rm)
        log(f"{label}: reference {ref_wall:.2f} s, {ref.stats['steps_accepted']} steps")
        settings = methods("sampled" in label, quick)
        best: dict[int, tuple[Any, float]] = {}
        for r in range(repeats):  # every setting once a round: the machine's drift spreads over all of them
            for k, (method, _, ch) in enumerate(settings):
                if r and method == "rodas4":
                    continue  # one run: each step costs an exact Jacobian
                res, wall = _best_run(base.with_changes(ch), 1)
                if k not in best or wall < best[k][1]:
                    best[k] = (res, wall)
        for k, (method, setting, ch) in enumerate(settings):
            res, wall = best[k]
            m = res.metrics
            # a run that stopped early has fewer samples: its error is over the samples it has
            n = min(len(res), len(ref))
            err = float(np.max(np.hypot(*(res["X"][:n, :2] - ref["X"][:n, :2]).T)))
            d_max = abs(m["error"]["max_position_error_mm"] - ref_max) / ref_max
            d_final = abs(_final_mm(m) - ref_final) / ref_final
            rows.append({"case": label, "method": method, "setting": setting, "wall_s": wall,
                         "real_time": m["duration"] / wall, "steps": res.stats["steps_accepted"],
                         "rejected": res.stats["steps_rejected"], "error_m": err, "d_max": d_max,
                         "d_final": d_final, "meets": d_max <= CRITERION_1PCT and d_final <= CRITERION_1PCT,
                         "stopped": bool(m.get("stopped"))})
            log(f"  {method:7s} {setting:11s} {wall:7.3f} s  {rows[-1]['real_time']:6.0f}x  err {err:.2e} m  "
                f"Δmax {100 * d_max:.3f} %  Δfinal {100 * d_final:.3f} %")
    return rows


#: The throughput cases: the scenario files' integrators for R13 and R15 (continuous), and R15 sampled at
#: 1 kHz with the setting R15.toml names for sampled mode (rk4, one step a period).
SHIPPED = (("R13 continuous", "R13", {}), ("R15 continuous", "R15", {}),
           ("R15 sampled 1 kHz", "R15", {"simulation.mode": "sampled", "simulation.integrator": "rk4",
                                         "simulation.dt": 1e-3}))


#: The settings the code comparison with a baseline runs in both packages: what the scenario files named
#: before this work (dopri5 at rtol 1e-6, which every baseline has) and rk4 for the sampled case; the
#: files' present integrators (tsit5) are another factor, measured within this checkout.
COMPARED = {"simulation.integrator": "dopri5", "simulation.rtol": 1e-6, "simulation.atol": 1e-8}


def compared_cases() -> list[tuple[str, str, dict[str, Any]]]:
    """:data:`SHIPPED` with the continuous cases at :data:`COMPARED`'s settings."""
    return [(label, sid, changes if "simulation.integrator" in changes else {**COMPARED, **changes})
            for label, sid, changes in SHIPPED]


def shipped(repeats: int, cases: list[tuple[str, str, dict[str, Any]]]) -> list[dict[str, Any]]:
    """The whole call of each case (label, scenario, changes), and Python's share of it."""
    import cohydra

    out = []
    cohydra.run("R13", progress=False, duration=0.1)  # warm: imports and caches
    for label, sid, changes in cases:
        res, wall = _best_run(cohydra.Scenario.load(sid).with_changes(changes), repeats)
        sim = res.info["scenario"]["simulation"]
        setting = f"dt {sim['dt']:g}" if sim["integrator"] == "rk4" else f"rtol {sim['rtol']:g}"
        out.append({"case": label, "integrator": f"{sim['integrator']} {setting}",
                    "wall_s": wall, "core_s": res.wall_time, "real_time": res.metrics["duration"] / wall,
                    "python_share": (wall - res.wall_time) / wall})
    return out


def _study_stats(study: Any, workers: int, wall: float, cpu: float) -> dict[str, float]:
    """Samples per second of one study's call, the mean core run time of a sample, the utilization:
    the samples' summed core run time over ``workers`` × the call's wall time (1 when every worker runs
    a sample all the call long; a 2-worker efficiency splits exactly as 2 u₂ / u₁ × r₁ / r₂), and the
    CPU time of the calling thread a sample (``cpu``: its total; with two workers on two cores it is
    taken from them)."""
    t = study.table["wall_time"]
    return {"rate": len(t) / wall, "run_s": float(t.mean()), "util": float(t.sum()) / (workers * wall),
            "py_cpu_s": cpu / len(t)}


def _alternating(calls: dict[int, Any], rounds: int, between: Any = None) -> dict[int, dict[str, float]]:
    """Each ``calls[workers]()`` (a study, timed) in turn for ``rounds`` rounds, the fastest round of each
    kept: the machine's speed drifts over seconds, and one study after the other would compare the drift.
    ``between()``, when given, runs at the start of every round (a measurement to take alongside). Each
    kept round also gets ``fastest_runs_s``: the sum over the samples of each one's fastest run time over
    all the rounds (the studies draw the same samples, so sample i runs ``rounds`` times with each worker
    count; interference only adds time to a run)."""
    best: dict[int, dict[str, float]] = {}
    fastest: dict[int, dict[int, float]] = {w: {} for w in calls}
    for _ in range(rounds):
        if between is not None:
            between()
        for workers, call in calls.items():
            start, cpu = time.perf_counter(), time.thread_time()
            st = call()
            stats = _study_stats(st, workers, time.perf_counter() - start, time.thread_time() - cpu)
            for i, t in zip(st.table["index"], st.table["wall_time"]):
                fastest[workers][int(i)] = min(float(t), fastest[workers].get(int(i), math.inf))
            if stats["rate"] > best.get(workers, {"rate": 0.0})["rate"]:
                best[workers] = stats
    for workers, stats in best.items():
        stats["fastest_runs_s"] = sum(fastest[workers].values())
    return best


#: Seconds over which the CPU use of an idle Dask cluster is measured.
IDLE_S = 2.0


def _dask_study(workers: int, call: Any, config: dict[str, Any]) -> tuple[dict[str, float], dict[str, float]]:
    """One timed study ``call(client)`` on a Dask ``LocalCluster`` of ``workers`` worker processes (one thread
    each) with the Dask settings ``config``, opened for it alone (an idle cluster's scheduler and workers
    keep using CPU, which a second cluster left open would take from this one's runs) and warmed by a
    short study first: the study's :func:`_study_stats` and the CPU seconds it used in this process (the client and the scheduler)
    and in the child processes (the workers), on two cores what this process uses the two workers cannot;
    and the cores the cluster uses idle (``idle_cores``: its CPU seconds over :data:`IDLE_S` seconds of
    doing nothing, before the study)."""
    import dask
    import psutil
    from distributed import Client, LocalCluster

    import cohydra

    with dask.config.set(config), LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        cohydra.montecarlo("R13", client=client, samples=2 * workers, duration=0.3, seed=3, progress=False)  # import
        me = psutil.Process()
        procs = [me, *me.children(recursive=True)]

        def cpu() -> list[float]:
            return [sum(p.cpu_times()[:2]) for p in procs]

        before = cpu()
        time.sleep(IDLE_S)
        idle = sum(cpu()) - sum(before)
        before, start, thread = cpu(), time.perf_counter(), time.thread_time()
        st = call(client)
        wall, after = time.perf_counter() - start, cpu()
        used = [a - b for a, b in zip(after, before)]
        stats = _study_stats(st, workers, wall, time.thread_time() - thread)
    return stats, {"wall_s": wall, "client_cpu_s": used[0], "workers_cpu_s": sum(used[1:]),
                   "runs_s": float(st.table["wall_time"].sum()), "idle_cores": idle / IDLE_S}


def montecarlo_efficiency(samples: int, study: int, rounds: int = 3, dask: bool = True) -> dict[str, Any]:
    """R13 with the payload varied, for 0.3 s (``samples`` samples) and for its whole 6 s (half as
    many, and a study of ``study`` samples): samples per second on the embedded batch with 1 and 2
    workers, the Python preparation of one sample (its parameters and batch job, as the batch prepares
    it) against the core's mean run time, and for the study of whole runs a Dask ``LocalCluster`` of 1
    and 2 worker processes (one thread each); 1 and 2 workers alternate for ``rounds`` rounds and the
    fastest of each is kept. The rows differ in what a call's fixed cost (the study's set-up before the
    first sample, its table after the last, the last sample running alone) weighs against its runs."""
    import cohydra
    from cohydra.montecarlo.spec import build_spec

    vary = {"plant.object.mass": "±20%"}
    base = {"seed": 3, "progress": False, "vary": vary}
    cohydra.montecarlo("R13", samples=4, duration=0.3, **base)  # warm
    out: dict[str, Any] = {"rounds": rounds}
    full = max(8, samples // 2)  # whole runs: half as many
    machine: dict[str, float] = {}

    def ceiling() -> None:  # the machine's own 2-core ceiling, a round of it in each round of the study
        for k, v in machine_scaling(rounds=1).items():
            machine[k] = min(v, machine.get(k, math.inf))
        alone, pair = process_study(study // 2, 1, base), process_study(study // 2, 2, base)
        for k, v in (("alone_rate", alone["sum"]), ("pair_rate", pair["all"]), ("pair_rate_sum", pair["sum"])):
            machine[k] = max(v, machine.get(k, 0.0))

    for label, duration, n in (("short", 0.3, samples), ("full", None, full), ("study", None, study)):
        kw = {**base, **({"duration": duration} if duration else {})}
        best = _alternating({w: (lambda w=w: cohydra.montecarlo("R13", workers=w, samples=n, **kw)) for w in (1, 2)},
                            rounds, between=ceiling if label == "study" else None)
        sc = cohydra.Scenario.load("R13")
        spec = build_spec(sc.with_changes({"simulation.duration": duration}) if duration else sc, vary, None, 3, n,
                          None)
        spec.job_template()  # built once per study, before the first sample
        start = time.perf_counter()
        for i in range(n):
            spec.sample_job(i, spec.params(i))
        prep = (time.perf_counter() - start) / n
        out[label] = {"duration": duration or float(sc.simulation["duration"]), "samples": n,
                      "rate_1": best[1]["rate"], "rate_2": best[2]["rate"], "efficiency": best[2]["rate"] / best[1]["rate"],
                      "prep_s": prep, "run_s": best[1]["run_s"], "prep_share": prep / best[1]["run_s"],
                      "templated": spec.job_template() is not None,
                      "run_s_2": best[2]["run_s"], "util_1": best[1]["util"], "util_2": best[2]["util"],
                      "py_cpu_s": best[2]["py_cpu_s"],
                      "quiet_contention": best[2]["fastest_runs_s"] / best[1]["fastest_runs_s"]}
    if dask:
        from cohydra.montecarlo import DASK_CPU_BOUND

        # Dask's defaults, then cohydra.montecarlo.DASK_CPU_BOUND (its diagnostics' periodic work slowed):
        # one factor, the two alternating with 1 and 2 workers in every round
        configs = {"default": {}, "cpu_bound": DASK_CPU_BOUND}
        best: dict[tuple[str, int], tuple[dict[str, float], dict[str, float]]] = {}
        for _ in range(rounds):
            for name, config in configs.items():
                for n in (1, 2):  # each on a cluster of its own
                    got = _dask_study(n, lambda c: cohydra.montecarlo("R13", client=c, samples=study, **base), config)
                    if got[0]["rate"] > best.get((name, n), ({"rate": 0.0}, {}))[0]["rate"]:
                        best[(name, n)] = got
        out["dask"] = {name: {"rate_1": best[(name, 1)][0]["rate"], "rate_2": best[(name, 2)][0]["rate"],
                              "efficiency": best[(name, 2)][0]["rate"] / best[(name, 1)][0]["rate"],
                              "run_s_1": best[(name, 1)][0]["run_s"], "run_s_2": best[(name, 2)][0]["run_s"],
                              "util_1": best[(name, 1)][0]["util"], "util_2": best[(name, 2)][0]["util"],
                              "cpu": best[(name, 2)][1], "idle_1": best[(name, 1)][1]["idle_cores"]}
                       for name in configs}
        out["dask"]["config"] = DASK_CPU_BOUND
    out["machine"] = {**machine, "ceiling": 2 * machine["alone_s"] / machine["pair_s"], "rounds": rounds,
                      "process_ceiling": machine["pair_rate_sum"] / machine["alone_rate"],
                      "process_ceiling_all": machine["pair_rate"] / machine["alone_rate"], "process_samples": study // 2}
    return out


_CRIT = re.compile(r"^(?P<name>\S.*?)\s*\n?\s*time:\s*\[(?P<lo>[\d.]+) (?P<ulo>\S+) (?P<mid>[\d.]+) (?P<umid>\S+)", re.M)
_UNIT = {"ns": 1e-9, "µs": 1e-6, "us": 1e-6, "ms": 1e-3, "s": 1.0}


def criterion(cwd: Path, pattern: str) -> dict[str, float]:
    """Median times (s) of the criterion benchmarks matching ``pattern``, run in ``cwd``."""
    return {name: t["median"] for name, t in criterion_samples(cwd, pattern).items()}


def criterion_samples(cwd: Path, pattern: str) -> dict[str, dict[str, float]]:
    """The criterion benchmarks matching ``pattern``, run in ``cwd``: each one's median (s, criterion's
    estimate, from its output) and its fastest sample (the smallest of the samples' mean times a call,
    from criterion's ``new/sample.json``). On a machine shared with other work, interference only adds
    time to a sample, so the fastest sample is the estimate least moved by it (the medians swing with
    the load of the minute they were taken in)."""
    proc = subprocess.run(["cargo", "bench", "--bench", "plant", "--", pattern], cwd=cwd, capture_output=True,
                          text=True, check=True)
    out = {m["name"].strip(): {"median": float(m["mid"]) * _UNIT[m["umid"]]} for m in _CRIT.finditer(proc.stdout)}
    for bench in (cwd / "target" / "criterion").glob("**/new/benchmark.json"):
        name = json.loads(bench.read_text(encoding="utf-8")).get("full_id")
        sample = bench.with_name("sample.json")
        if name in out and sample.exists():
            s = json.loads(sample.read_text(encoding="utf-8"))  # times (ns) of iters calls, sample by sample
            out[name]["fastest"] = 1e-9 * min(t / n for t, n in zip(s["times"], s["iters"]))
    return out


#: The two criterion benchmarks compared with the baseline.
PAIR = "derivative/2 robots/lugre$|controller/7 DSC update$"


def criterion_pair(base_src: Path, rounds: int) -> tuple[dict[str, dict[str, float]], dict[str, dict[str, float]]]:
    """The :data:`PAIR` benchmarks of the baseline checkout and of this one, alternating for ``rounds``
    rounds: for each, the fastest sample over all rounds (``fastest``, the figure the target is judged
    on) and the fastest of the rounds' medians (``median``). On a machine whose speed drifts over
    minutes, two figures taken minutes apart compare the drift, not the code."""
    best: tuple[dict[str, dict[str, float]], dict[str, dict[str, float]]] = ({}, {})
    for _ in range(rounds):
        for keep, src in zip(best, (base_src, ROOT)):
            for name, t in criterion_samples(src, PAIR).items():
                for k, v in t.items():
                    keep.setdefault(name, {})[k] = min(v, keep.get(name, {}).get(k, math.inf))
    return best


def baseline_python(rev: str) -> Path:
    """A virtual environment with the package built from ``rev`` (built once under target/perf-baseline)."""
    base = ROOT / "target" / "perf-baseline" / rev
    py = base / "venv" / "bin" / "python"
    if py.exists():
        return py
    src = base / "src"
    if not src.exists():
        subprocess.run(["git", "worktree", "add", "--detach", str(src), rev], cwd=ROOT, check=True)
    subprocess.run([sys.executable, "-m", "venv", str(base / "venv")], check=True)
    subprocess.run([str(py), "-m", "pip", "install", "-q", str(src)], check=True,
                   env={**os.environ, "CARGO_TARGET_DIR": str(base / "target")})
    return py


def run_baseline(rev: str, repeats: int, cases: list[tuple[str, str, dict[str, Any]]]) -> dict[str, Any]:
    """The throughput runs of :func:`shipped` (the same cases and settings) with the baseline's package
    (a subprocess in its venv) and with this one, alternating for ``repeats`` rounds, the fastest call of
    each case kept (``shipped`` and ``now``): minutes apart, the two would compare the machine's drift."""
    py = baseline_python(rev)
    code = (f"import json, sys; sys.path.insert(0, {str(Path(__file__).parent)!r}); import performance_report as p; "
            f"print(json.dumps(p.shipped(1, json.loads({json.dumps(json.dumps(cases))}))))")
    best: dict[str, list[dict[str, Any]]] = {"shipped": [], "now": []}

    def keep(which: str, rows: list[dict[str, Any]]) -> None:
        if not best[which]:
            best[which] = rows
        best[which] = [r if r["wall_s"] < b["wall_s"] else b for r, b in zip(rows, best[which])]

    for _ in range(repeats):
        proc = subprocess.run([str(py), "-c", code], capture_output=True, text=True, check=True, cwd="/")
        keep("shipped", json.loads(proc.stdout.strip().splitlines()[-1]))
        keep("now", shipped(1, cases))
    base = ROOT / "target" / "perf-baseline" / rev
    return {**best, "instructions": instructions(base / "src", base / "target")}


#: What `crates/core/examples/profile_rhs.rs` repeats, and how often under callgrind.
INSTR_CASES = {"derivative": 20000, "dsc": 20000, "r15": 1}
#: The periods of `profile_rhs r15`'s run (15 s at 1 kHz).
R15_PERIODS = 15000
#: What `crates/core/examples/profile_closed_loop.rs` repeats (one closed-loop right-hand side of R15: the
#: plant's one pass, and the measurement then the plant derivative), and how often under callgrind.
CLOSED_LOOP_CASES = {"one": 20000, "two": 20000}
_IR = re.compile(r"Collected\s*:\s*(\d+)")


def instructions(src: Path, target: Path | None = None, example: str = "profile_rhs",
                 cases: dict[str, int] | None = None) -> dict[str, float] | None:
    """Instructions per repetition of each case of ``example`` (:data:`INSTR_CASES` for ``profile_rhs``;
    ``valgrind --tool=callgrind``, the set-up alone, case ``none``, subtracted), built from the checkout
    ``src``; None without valgrind. Instruction counts do not depend on what else the machine runs, so they
    decide ratios that timings on a noisy machine cannot; ``profile_rhs`` is copied into an older checkout,
    whose public API it only uses."""
    if shutil.which("valgrind") is None:
        return None
    path = src / "crates" / "core" / "examples" / f"{example}.rs"
    if not path.exists():
        shutil.copy(ROOT / "crates" / "core" / "examples" / f"{example}.rs", path)
    env = {**os.environ, **({"CARGO_TARGET_DIR": str(target)} if target else {})}
    subprocess.run(["cargo", "build", "--release", "--example", example], cwd=src, env=env, check=True,
                   capture_output=True)
    exe = (target or src / "target") / "release" / "examples" / example

    def count(what: str, n: int) -> int:
        proc = subprocess.run(["valgrind", "--tool=callgrind", "--callgrind-out-file=/dev/null", str(exe), what, str(n)],
                              capture_output=True, text=True, check=True)
        return int(_IR.search(proc.stderr)[1])

    setup = count("none", 1)
    return {what: (count(what, n) - setup) / n for what, n in (cases or INSTR_CASES).items()}


#: A process of :func:`process_study`: imports and warms cohydra, says so, waits for a line on stdin, then
#: times a 1-worker study of R13 with the study's keywords (argv[2], JSON) and prints its rate.
_PROCESS_STUDY = """
import json, sys, time
import cohydra
samples, kw = int(sys.argv[1]), json.loads(sys.argv[2])
cohydra.montecarlo("R13", samples=4, duration=0.3, **kw)
print("ready", flush=True)
sys.stdin.readline()
start = time.perf_counter()
st = cohydra.montecarlo("R13", workers=1, samples=samples, **kw)
print(json.dumps({"samples": len(st.table), "wall_s": time.perf_counter() - start}), flush=True)
"""


def process_study(samples: int, copies: int, kw: dict[str, Any]) -> dict[str, float]:
    """Samples per second of ``copies`` independent processes, each a 1-worker study of ``samples`` whole R13
    runs with the keywords ``kw`` of :func:`cohydra.montecarlo` (copy k with ``kw["seed"] + k``), started together (each imported and warmed first): ``sum``, the sum of each one's samples over its
    own wall time, and ``all``, all their samples over the slowest one's wall time (lower: the faster one's
    core idles while the slower one finishes). Two copies against one is the 2-worker efficiency of the same
    work with nothing shared but the machine (no batch, no process, no calling thread in common): the
    machine's ceiling for that study, ``sum`` its generous reading."""
    procs = [subprocess.Popen([sys.executable, "-c", _PROCESS_STUDY, str(samples),
                               json.dumps({**kw, "seed": kw["seed"] + k})], stdin=subprocess.PIPE,
                              stdout=subprocess.PIPE, text=True) for k in range(copies)]
    for p in procs:
        if p.stdout.readline().strip() != "ready":
            raise RuntimeError("a process study did not start")
    for p in procs:
        p.stdin.write("go\n")
        p.stdin.flush()
    got = [json.loads(p.communicate()[0].strip().splitlines()[-1]) for p in procs]
    return {"sum": sum(g["samples"] / g["wall_s"] for g in got),
            "all": sum(g["samples"] for g in got) / max(g["wall_s"] for g in got)}


def machine_scaling(rounds: int = 3, reps: int = 10) -> dict[str, float]:
    """The machine's own 2-core ceiling: the time a run of `profile_rhs r15` (pure Rust, no cohydra batch)
    takes alone (``alone_s``) and with a second copy side by side (``pair_s``), best of ``rounds``;
    2 × alone / side-by-side is what any 2-worker efficiency can reach here."""
    exe = ROOT / "target" / "release" / "examples" / "profile_rhs"
    if not exe.exists():  # a fresh checkout: build the example first
        subprocess.run(["cargo", "build", "--release", "--example", "profile_rhs"], cwd=ROOT, check=True, capture_output=True)
    per = re.compile(r"([\d.]+) µs each")

    def one() -> float:
        out = subprocess.run([str(exe), "r15", str(reps)], capture_output=True, text=True, check=True).stdout
        return float(per.search(out)[1]) * 1e-6

    alone, pair = math.inf, math.inf
    for _ in range(rounds):
        alone = min(alone, one())
        procs = [subprocess.Popen([str(exe), "r15", str(reps)], stdout=subprocess.PIPE, text=True) for _ in range(2)]
        times = [float(per.search(p.communicate()[0])[1]) * 1e-6 for p in procs]
        pair = min(pair, max(times))
    return {"alone_s": alone, "pair_s": pair}


def figure(rows: list[dict[str, Any]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cases = list(dict.fromkeys(r["case"] for r in rows))
    fig, axes = plt.subplots(1, len(cases), figsize=(5.2 * len(cases), 4.2), squeeze=False)
    for ax, case in zip(axes[0], cases):
        for method in dict.fromkeys(r["method"] for r in rows if r["case"] == case):
            pts = [r for r in rows if r["case"] == case and r["method"] == method and math.isfinite(r["error_m"])]
            if not pts:
                continue
            line, = ax.loglog([r["wall_s"] for r in pts], [max(r["error_m"], 1e-16) for r in pts], "o-", label=method)
            for r in pts:
                if r["meets"]:
                    ax.plot(r["wall_s"], max(r["error_m"], 1e-16), "o", mfc="none", mec="k", ms=10)
        ax.set(title=case, xlabel="wall time of the whole call (s)", ylabel="max position error vs reference (m)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
    fig.suptitle("Work precision (circled: metrics within 1 % of the reference)")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


#: The explicit pairs whose steps cost the same: seven stages, the first the last of the step before.
FSAL7 = ("dopri5", "tsit5")


def fewest_steps(rows: list[dict[str, Any]], case: str) -> dict[str, Any] | None:
    """The :data:`FSAL7` setting of ``case`` that meets the criterion with the fewest steps (with the rejected)."""
    ok = [r for r in rows if r["case"] == case and r["meets"] and not r["stopped"] and r["method"] in FSAL7]
    return min(ok, key=lambda r: r["steps"] + r["rejected"]) if ok else None


def fastest_meeting(rows: list[dict[str, Any]], case: str) -> dict[str, Any] | None:
    ok = [r for r in rows if r["case"] == case and r["meets"] and not r["stopped"]]
    return min(ok, key=lambda r: r["wall_s"]) if ok else None


#: The thresholds of the targets (real-time factors, shares, speed-ups, efficiencies).
TARGETS = {"continuous": 150.0, "sampled": 500.0, "python_share": 0.05, "criterion": 1.5, "embedded": 1.95,
           "dask": 1.8, "prep_share": 0.01}


def verdicts(wp: list[dict[str, Any]], ship: list[dict[str, Any]], mc: dict[str, Any],
             base: dict[str, Any] | None, crit_now: dict[str, dict[str, float]],
             instr: dict[str, float] | None) -> list[dict[str, str]]:
    """Each target with its value in this run and a verdict, by a fixed rule: **holds** when the value
    meets the threshold; a throughput target below it is **answered** when no setting tried in the
    work-precision runs meets the threshold at the accuracy criterion (the diagrams and the profile are then
    the answer), a 2-worker efficiency below it is **answered** when the utilization 2 u₂ / u₁ meets the
    threshold, the machine's own ceiling (two independent processes running the same study, measured in the
    same rounds) does not, and the efficiency reaches that ceiling (what is missing is the machine's
    contention, not the batch's); anything else **misses**."""
    out: list[dict[str, str]] = []

    def add(target: str, value: str, ok: bool, answered: bool = False, why: str = "") -> None:
        out.append({"target": target, "value": value,
                    "verdict": "holds" if ok else ("answered" if answered else "misses"), "why": "" if ok else why})

    for r in ship:
        label, sampled = r["case"], "sampled" in r["case"]
        goal = TARGETS["sampled" if sampled else "continuous"]
        method, setting = r["integrator"].split(" ", 1)
        row = next((w for w in wp if w["case"] == label and w["method"] == method and w["setting"] == setting), None)
        # the shipped setting at the criterion (not measured in the work-precision runs: not shown to be)
        accurate = row is not None and row["meets"] and not row["stopped"]
        tried = [w for w in wp if w["case"] == label]
        any_fast = [w for w in tried if w["meets"] and not w["stopped"] and w["real_time"] >= goal]
        why = (f"no setting of the {len(tried)} tried reaches {goal:.0f}x within 1 % (fastest: "
               f"{max((w['real_time'] for w in tried if w['meets']), default=0):.0f}x)")
        if sampled and instr and {"derivative", "dsc", "r15"} <= instr.keys():
            # the floor of a 1 kHz period with rk4's one step: 4 plant derivatives and 1 DSC update
            floor = (4 * instr["derivative"] + instr["dsc"]) / (instr["r15"] / R15_PERIODS)
            why += (f"; in instructions, the 4 plant derivatives and the DSC update of a period are "
                    f"{100 * floor:.0f} % of a period of the whole R15 run (`profile_rhs r15`), so with everything "
                    f"else free the call would reach about {r['real_time'] / floor:.0f}x")
        add(f"{label}, whole call ≥ {goal:.0f}x real time at the 1 % accuracy",
            f"{r['real_time']:.0f}x ({r['integrator']}{'' if accurate else ', NOT shown within 1 %'})",
            r["real_time"] >= goal and accurate, answered=not any_fast, why=why)
        if sampled:
            add(f"{label}, Python's share of the whole call < {100 * TARGETS['python_share']:.0f} %",
                f"{100 * r['python_share']:.1f} %", r["python_share"] < TARGETS["python_share"])
    if base:
        for name, t0 in base["criterion"].items():
            t1 = crit_now.get(name, {})
            if "fastest" in t0 and "fastest" in t1:
                sp = t0["fastest"] / t1["fastest"]
                add(f"criterion `{name}` ≥ {TARGETS['criterion']:g}x faster than the baseline", f"{sp:.2f}x",
                    sp >= TARGETS["criterion"])
    m, ceiling = mc["study"], (mc.get("machine") or {}).get("process_ceiling")

    def eff(label: str, e: float, u1: float, u2: float, goal: float) -> None:
        util = 2 * u2 / u1
        if not ceiling:
            why = "no machine ceiling measured"
        elif util < goal:
            why = f"the call loses time outside the runs: utilization 2 u₂ / u₁ = {util:.3f}x"
        elif ceiling >= goal:
            why = (f"the call keeps both workers busy ({util:.3f}x), but two independent processes, each a 1-worker "
                   f"study of the same runs, reached {ceiling:.2f}x in the same rounds: its runs slowed each other more")
        elif e < ceiling:
            why = (f"the machine's ceiling ({ceiling:.2f}x, two independent processes running the same study) is below "
                   f"the target, but the call reached less than it: its runs slowed each other more")
        else:
            why = (f"the call keeps both workers busy ({util:.3f}x) and reaches the machine's ceiling, two independent "
                   f"processes running the same study ({ceiling:.2f}x), which is below the target")
        add(label, f"{e:.2f}x (utilization {util:.3f}x, machine ceiling {ceiling:.2f}x)" if ceiling else f"{e:.2f}x",
            e >= goal, answered=bool(ceiling) and util >= goal and e >= ceiling and ceiling < goal, why=why)
    eff(f"Monte-Carlo, embedded, {m['samples']} whole runs: 2-worker efficiency ≥ {TARGETS['embedded']:g}x",
        m["efficiency"], m["util_1"], m["util_2"], TARGETS["embedded"])
    if "dask" in mc:
        d = mc["dask"]["cpu_bound"]
        eff(f"Monte-Carlo, Dask LocalCluster (`DASK_CPU_BOUND`), {m['samples']} whole runs: 2 workers ≥ "
            f"{TARGETS['dask']:g}x one", d["efficiency"], d["util_1"], d["util_2"], TARGETS["dask"])
        out[-1]["value"] += f"; Dask's default settings: {mc['dask']['default']['efficiency']:.2f}x"
    add(f"Monte-Carlo: Python preparation a sample < {100 * TARGETS['prep_share']:.0f} % of a run",
        f"{100 * m['prep_share']:.2f} %", m["prep_share"] < TARGETS["prep_share"])
    return out


def markdown(wp: list[dict[str, Any]], ship: list[dict[str, Any]], mc: dict[str, float], split: dict[str, float],
             base: dict[str, Any] | None, rev: str | None, crit_now: dict[str, dict[str, float]],
             instr: dict[str, float] | None, figdir: str) -> str:
    L = ["# Performance", "",
         "Generated by `python benches/performance_report.py --out docs` on one machine in one run; "
         "the machines are noisy, so compare ratios within this page. Every number below is computed by the script.", ""]
    L += ["## Targets", "", "Each target with its value in this run. **holds**: the value meets it. **answered**: a "
          "throughput below its target that no setting tried in the work-precision runs reaches at the 1 % accuracy "
          "(the diagrams and the profile below are the answer), or a 2-worker efficiency whose utilization meets the "
          "target and which reaches the machine's own ceiling (two independent processes running the same study), "
          "where that ceiling is below the target. **misses**: anything else.", "",
          "| target | this run | verdict | why |", "|---|---|---|---|"]
    for v in verdicts(wp, ship, mc, base, crit_now, instr):
        L.append(f"| {v['target']} | {v['value']} | {v['verdict']} | {v['why']} |")
    L += [""]
    L += ["## Throughput of the shipped scenarios", "",
          "| case | integrator | whole call (s) | core loop (s) | real-time factor | Python's share |", "|---|---|---|---|---|---|"]
    for r in ship:
        L.append(f"| {r['case']} | {r['integrator']} | {r['wall_s']:.3f} | {r['core_s']:.3f} | {r['real_time']:.0f}x | "
                 f"{100 * r['python_share']:.1f} % |")
    if base:
        L += ["", f"The code against the package built from `{rev}` (the baseline), in this run, both with the "
              "same settings (the continuous cases at dopri5 rtol 1e-6, atol 1e-8, as the files named before):", "",
              "| case | integrator | baseline whole call (s) | now (s) | now / baseline speed-up |", "|---|---|---|---|---|"]
        for b, r in zip(base["shipped"], base["now"]):
            L.append(f"| {b['case']} | {r['integrator']} | {b['wall_s']:.3f} | {r['wall_s']:.3f} | "
                     f"{b['wall_s'] / r['wall_s']:.2f}x |")
    L += ["", f"Monte-Carlo, R13 with the payload varied (`cohydra.montecarlo`, whole calls; 1 and 2 workers "
          f"alternating, the fastest of {mc['rounds']} rounds each):", "",
          "| runs | samples | 1 worker (samples/s) | 2 workers | 2-worker efficiency | Python preparation a sample | "
          "share of a sample's run |", "|---|---|---|---|---|---|---|"]
    for label in ("short", "full", "study"):
        m = mc[label]
        L.append(f"| {m['duration']:g} s | {m['samples']} | {m['rate_1']:.1f} | {m['rate_2']:.1f} | {m['efficiency']:.2f}x | "
                 f"{1e6 * m['prep_s']:.0f} µs | {100 * m['prep_share']:.2f} % of {1e3 * m['run_s']:.1f} ms |")
    how = "the study's job template" if mc["short"]["templated"] else "the scenario of each sample"
    L += ["", f"A sample is prepared through {how} (its parameters drawn, its four JSON documents written)."]
    L += ["", "Where a 2-worker efficiency below 2x goes: it is exactly 2 u₂ / u₁ × r₁ / r₂, with r the mean core "
          "run time of a sample (two runs side by side slow each other: the machine's own contention) and u the "
          "utilization, the samples' summed run time over workers × the call's wall time (what the call spends "
          "outside the runs: preparation, the last sample alone, building the table).", "",
          "| runs | samples | r₂ / r₁ (contention) | u₁ | u₂ | 2 u₂ / u₁ (utilization) | calling thread's CPU a sample (2 workers) | "
          "r₂ / r₁ of each sample's fastest run | 2 u₂ / u₁ over that |",
          "|---|---|---|---|---|---|---|---|---|"]
    for label in ("short", "full", "study"):
        m = mc[label]
        L.append(f"| {m['duration']:g} s | {m['samples']} | {m['run_s_2'] / m['run_s']:.3f} | {m['util_1']:.3f} | {m['util_2']:.3f} | "
                 f"{2 * m['util_2'] / m['util_1']:.3f}x | {1e6 * m['py_cpu_s']:.0f} µs | {m['quiet_contention']:.3f} | "
                 f"{2 * m['util_2'] / m['util_1'] / m['quiet_contention']:.2f}x |")
    L += ["", f"The last two columns use each sample's fastest run over the {mc['rounds']} rounds with each worker "
          "count (the studies draw the same samples; interference only adds time to a run), as criterion's fastest "
          "sample does: the contention and the efficiency the batch reaches when the machine leaves the runs alone. "
          "They are shown beside the whole-call figures, which the Targets table judges."]
    if mc.get("machine"):
        m = mc["machine"]
        L += ["", f"The machine's own ceiling: one whole R15 sampled run in pure Rust (`profile_rhs r15`, no cohydra "
              f"batch) takes {m['alone_s']:.3f} s alone and {m['pair_s']:.3f} s with a second copy beside it "
              f"(the fastest of each over {m['rounds']} rounds, one at the start of each round of the {mc['study']['samples']}-sample "
              f"study), so two independent processes reached {m['ceiling']:.2f}x: the machine's own contention, "
              "measured without cohydra's batch and as noisy as the figures above. The same for the study itself: two "
              f"independent Python processes, each a 1-worker study of {m['process_samples']} whole R13 runs, started "
              f"together, ran {m['pair_rate_sum']:.1f} samples/s (the sum of each one's rate; "
              f"{m['pair_rate']:.1f} counting both processes' samples over the slower one's wall time) against "
              f"{m['alone_rate']:.1f} for one alone (the fastest of each over the rounds): {m['process_ceiling']:.2f}x "
              f"({m['process_ceiling_all']:.2f}x), the 2-worker efficiency of the same work with nothing shared but "
              "the machine. The Targets table judges the efficiencies against the first, the generous reading (an "
              "efficiency below the target is answered only when this ceiling is below it too and the efficiency "
              "reaches it)."]
        if mc["study"]["efficiency"] > m["process_ceiling"]:
            L[-1] += (f" The embedded batch's {mc['study']['efficiency']:.2f}x above it is the machine's noise between "
                      "the moments the two were measured.")
    if "dask" in mc:
        cfg = ", ".join(f"`{k}: {v}`" for k, v in mc["dask"]["config"].items())
        L += ["", f"The study of {mc['study']['samples']} whole runs on a Dask `LocalCluster` (worker processes, one "
              "thread each, each cluster opened for its own study alone), with Dask's default settings and with "
              f"`cohydra.montecarlo.DASK_CPU_BOUND` ({cfg}: the diagnostics' periodic work slowed), the two "
              "alternating in every round:", "",
              "| settings | 1 worker (samples/s) | 2 workers | efficiency | r₂ / r₁ (contention) | u₁ | u₂ | "
              "2 u₂ / u₁ | idle cluster, 1 worker (cores) | idle cluster, 2 workers (cores) | "
              "client process's CPU during the 2-worker study |", "|---|---|---|---|---|---|---|---|---|---|---|"]
        for name, label in (("default", "Dask's defaults"), ("cpu_bound", "`DASK_CPU_BOUND`")):
            d = mc["dask"][name]
            c = d["cpu"]
            L.append(f"| {label} | {d['rate_1']:.1f} | {d['rate_2']:.1f} | {d['efficiency']:.2f}x | "
                     f"{d['run_s_2'] / d['run_s_1']:.3f} | {d['util_1']:.3f} | {d['util_2']:.3f} | "
                     f"{2 * d['util_2'] / d['util_1']:.3f}x | {d['idle_1']:.3f} | {c['idle_cores']:.3f} | "
                     f"{c['client_cpu_s']:.2f} s of {c['wall_s']:.2f} s |")
        L += ["", "An idle cluster's CPU is its processes' CPU seconds over "
              f"{IDLE_S:g} s before the study (the scheduler's, the nannies' and the workers' event loops, "
              "heartbeats and monitors). On two cores, what the cluster uses besides the runs is taken from them: "
              "it shows as contention, not as utilization."]
    L += [""]
    L += ["## Work-precision diagrams", "",
          f"![work precision]({figdir}/work_precision.png)", "",
          "Error: the largest position error against the reference over the recorded samples. "
          "Accuracy criterion: the run's maximum and final position errors within 1 % of the reference's.", ""]
    for case in dict.fromkeys(r["case"] for r in wp):
        best = fastest_meeting(wp, case)
        L += [f"### {case}", "", "| method | setting | wall (s) | real-time factor | steps (rejected) | error (m) | Δ max error | Δ final error | meets 1 % |",
              "|---|---|---|---|---|---|---|---|---|"]
        for r in (r for r in wp if r["case"] == case):
            L.append(f"| {r['method']} | {r['setting']} | {r['wall_s']:.3f} | {r['real_time']:.0f}x | {r['steps']} ({r['rejected']}) | "
                     f"{r['error_m']:.2e} | {100 * r['d_max']:.3f} % | {100 * r['d_final']:.3f} % | {'yes' if r['meets'] else 'no'} |")
        L += ["", (f"Fastest setting that meets the criterion: {best['method']} {best['setting']} "
                   f"({best['wall_s']:.3f} s, {best['real_time']:.0f}x real time)." if best else
                   "No setting tried meets the criterion.")]
        fewest = fewest_steps(wp, case)
        mine = next((s for s in ship if s["case"] == case), None)
        row = mine and next((r for r in wp if r["case"] == case and f"{r['method']} {r['setting']}" == mine["integrator"]), None)
        if fewest and row and row["method"] in FSAL7:
            n0, n1 = fewest["steps"] + fewest["rejected"], row["steps"] + row["rejected"]
            pts = [r for r in wp if r["case"] == case and r["method"] in FSAL7]
            inverted = sum(1 for a in pts for b in pts if a["method"] == b["method"]
                           and a["steps"] + a["rejected"] > b["steps"] + b["rejected"] and a["wall_s"] < b["wall_s"])
            if inverted:
                L[-1] += (f" In {inverted} pair{'s' if inverted > 1 else ''} of settings of one method the one with more steps ran in less time: "
                          "times this close are within the machine's noise; the work is not.")
            L[-1] += (" Among the dopri5 and tsit5 "
                      "settings that meet the criterion (seven-stage pairs stepped by the same code: a step, accepted "
                      f"or rejected, costs the same in both), the fewest steps are {fewest['method']} {fewest['setting']}'s, {n0} with the rejected. "
                      f"The scenario file's setting, {mine['integrator']}, takes {n1}: "
                      f"{100 * (n1 / n0 - 1):.1f} % more.")
        L += [""]
    L += ["## Where one closed-loop right-hand side goes", "",
          "`cargo bench --bench plant -- \"rhs split\"` (R15: 2 robots, LuGre, DSC with K_int 3; median of criterion):", "",
          "| part | time (µs) |", "|---|---|"]
    for name, t in split.items():
        L.append(f"| {name.split('/', 1)[-1]} | {t * 1e6:.3f} |")
    one = next((t for n, t in split.items() if "one pass" in n), None)
    two = next((t for n, t in split.items() if "measure then derive" in n), None)
    if one and two:
        L += ["", f"One pass (the measurement and ẋ share the robot terms and M's factorization) takes "
              f"{one * 1e6:.2f} µs against {two * 1e6:.2f} µs measured-then-derived: {two / one:.2f}x."]
    if base:
        L += ["", "Criterion, this run, now against the baseline (the two checkouts' benchmarks alternating round by "
              "round). The target is judged on each benchmark's fastest sample over the rounds (a sample is criterion's "
              "mean over a batch of calls; on a shared machine interference only adds time to a sample, so the fastest "
              "is the figure least moved by it); the fastest of the rounds' medians is shown beside it:", "",
              "| benchmark | baseline fastest (µs) | now fastest (µs) | speed-up | baseline median (µs) | now median (µs) | "
              "speed-up of the medians |", "|---|---|---|---|---|---|---|"]
        for name, t0 in base["criterion"].items():
            t1 = crit_now.get(name)
            if t1 and "fastest" in t0 and "fastest" in t1:
                L.append(f"| {name} | {t0['fastest'] * 1e6:.3f} | {t1['fastest'] * 1e6:.3f} | {t0['fastest'] / t1['fastest']:.2f}x | "
                         f"{t0['median'] * 1e6:.3f} | {t1['median'] * 1e6:.3f} | {t0['median'] / t1['median']:.2f}x |")
    if instr:
        L += ["", "Instructions per call (`valgrind --tool=callgrind` on `cargo run --release --example profile_rhs WHAT N`, "
              "the set-up subtracted; unlike times, these do not move with the machine's load):", ""]
        labels = {"derivative": "plant derivative (2 robots, LuGre)", "dsc": "DSC update",
                  "r15": "R15 sampled 1 kHz, 15 s, rk4 one step a period",
                  "closed loop one": "closed-loop rhs of R15, one pass (`profile_closed_loop one`)",
                  "closed loop two": "closed-loop rhs of R15, measure then derive (`profile_closed_loop two`)"}
        old = (base or {}).get("instructions") or {}
        L += ["| call | baseline | now | baseline / now |", "|---|---|---|---|"]
        for what, n in instr.items():
            b = old.get(what)
            L.append(f"| {labels.get(what, what)} | {f'{b:,.0f}' if b else '–'} | {n:,.0f} | "
                     f"{f'{b / n:.2f}x' if b else '–'} |")
        if "closed loop one" in instr and "closed loop two" in instr:
            L += ["", f"In instructions, the closed-loop right-hand side's one pass needs "
                  f"{instr['closed loop two'] / instr['closed loop one']:.2f}x fewer than measuring then deriving "
                  "(the timed split above is a median of criterion on a noisy machine; the baseline has no one pass, "
                  "hence the dashes)."]
    return "\n".join(L) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=ROOT / "docs")
    ap.add_argument("--baseline", default=None, help="a git revision to measure in the same run")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--samples", type=int, default=256,
                    help="Monte-Carlo samples per worker count of the 0.3 s runs (the whole runs: half as many)")
    ap.add_argument("--study", type=int, default=512,
                    help="samples of the Monte-Carlo study of whole runs (embedded and Dask)")
    ap.add_argument("--quick", action="store_true", help="fewer tolerances (a smoke run)")
    ap.add_argument("--from-json", type=Path, default=None,
                    help="write performance.md again from a run's performance.json (no measurement)")
    args = ap.parse_args()
    if args.from_json:
        d = json.loads(args.from_json.read_text(encoding="utf-8"))
        text = markdown(d["work_precision"], d["shipped"], d["montecarlo"], d["rhs_split"], d["baseline"],
                        args.baseline or d.get("baseline_rev"), d["criterion"], d["instructions"], "figures/performance")
        (args.out / "performance.md").write_text(text, encoding="utf-8")
        print(f"wrote {args.out / 'performance.md'} from {args.from_json}")
        return
    log = lambda s: print(s, flush=True)  # noqa: E731
    wp = work_precision(args.quick, args.repeats, log)
    ship = shipped(args.repeats, list(SHIPPED))
    log(json.dumps(ship, indent=1))
    mc = montecarlo_efficiency(args.samples, args.study, args.repeats)
    log(json.dumps(mc))
    split = criterion(ROOT, "rhs split")
    instr = instructions(ROOT)
    if instr is not None:
        instr.update({f"closed loop {k}": v for k, v in
                      (instructions(ROOT, example="profile_closed_loop", cases=CLOSED_LOOP_CASES) or {}).items()})
    base = run_baseline(args.baseline, args.repeats, compared_cases()) if args.baseline else None
    if base:
        base["criterion"], crit_now = criterion_pair(ROOT / "target" / "perf-baseline" / args.baseline / "src",
                                                     args.repeats)
    else:
        crit_now = criterion_samples(ROOT, PAIR)
    figdir = args.out / "figures" / "performance"
    figure(wp, figdir / "work_precision.png")
    text = markdown(wp, ship, mc, split, base, args.baseline, crit_now, instr, "figures/performance")
    (args.out / "performance.md").write_text(text, encoding="utf-8")
    (figdir / "performance.json").write_text(json.dumps({"work_precision": wp, "shipped": ship, "montecarlo": mc,
                                                         "rhs_split": split, "criterion": crit_now, "instructions": instr,
                                                         "baseline": base, "baseline_rev": args.baseline},
                                                        indent=1, default=str))
    log(f"wrote {args.out / 'performance.md'}")


if __name__ == "__main__":
    main()
