"""Time the plant from Python: one derivative call, one outputs call, one
simulated second of the demo loop, and Python's share of a whole scenario run
(all in one run, so compare ratios).

    python benches/python_overhead.py

Python's share of ``cohydra.run("R15", mode="sampled")`` is everything outside the
core's loop (loading and validating the scenario, the initial state, building the
result and its metrics) over the whole call's wall time; median of several runs.

Compare with `cargo bench` (the same derivative without the Python boundary).
"""

from __future__ import annotations

import time

import numpy as np

import cohydra


def per_call(fn, n: int) -> float:
    fn()
    start = time.perf_counter()
    for _ in range(n):
        fn()
    return (time.perf_counter() - start) / n


def python_share(scenario: str = "R15", repeats: int = 7, **overrides) -> tuple[float, float, float]:
    """(whole call, core loop, Python's share) of ``cohydra.run(scenario)`` + its metrics, medians (s, s, 1)."""
    cohydra.run(scenario, progress=False, **overrides).metrics  # warm: imports, caches of the first call
    rows = []
    for _ in range(repeats):
        start = time.perf_counter()
        res = cohydra.run(scenario, progress=False, **overrides)
        _ = res.metrics
        whole = time.perf_counter() - start
        rows.append((whole, res.wall_time, (whole - res.wall_time) / whole))
    rows.sort(key=lambda r: r[2])
    return rows[len(rows) // 2]


def main() -> None:
    cfg = cohydra.load_config("magnum").with_changes({"friction.model": "lugre", "ground.enabled": False})
    plant = cohydra.Plant(cfg)
    s = plant.static_state([1.15, -0.45, 0.02], f_int=[50.0, 0.0, 10.0], on_ground=False)
    s[3:6] = (0.05, 0.1, -0.05)
    u = np.array([1.0, -2.0, 0.5, -1.0, 2.0, -0.5])
    t_der = per_call(lambda: plant.derivative(s, u), 20000)
    t_out = per_call(lambda: plant.outputs(s, u), 5000)
    start = time.perf_counter()
    res = cohydra.simulate("magnum", duration=1.0, progress=False)
    t_sim = time.perf_counter() - start
    print(f"derivative from Python: {t_der * 1e6:8.2f} µs per call")
    print(f"outputs from Python:    {t_out * 1e6:8.2f} µs per call")
    print(f"1 s of the demo loop (1 kHz control, RK4 at 10 kHz): {t_sim * 1e3:.1f} ms "
          f"(core wall time {res.metrics['wall_time'] * 1e3:.1f} ms, {res.metrics['real_time_factor']:.1f}x real time)")
    print(f"ratio: one simulated second = {t_sim / t_der:.0f} Python derivative calls")
    for sc, kw in (("R15", {"mode": "sampled"}), ("R15", {}), ("R13", {})):
        whole, loop, share = python_share(sc, **kw)
        label = f"{sc} ({kw.get('mode', 'as shipped')})"
        print(f"cohydra.run({label}): {whole * 1e3:.1f} ms, core loop {loop * 1e3:.1f} ms, "
              f"Python's share {share:.1%}")


if __name__ == "__main__":
    main()
