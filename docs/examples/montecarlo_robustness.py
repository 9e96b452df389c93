"""Robustness of a tracking controller to payload, bulk modulus and friction (Monte-Carlo).

    python docs/examples/montecarlo_robustness.py --scenario R13 --samples 1000

runs the scenario 1000 times with

* the payload mass uniform on 40–120 kg (the controller's model keeps the
  scenario's nominal 80 kg: the plant varies, the controller does not know it),
* the bulk modulus of every cylinder scaled by one factor uniform on ±30 %,
* the friction scaled by one factor uniform on ±50 % (viscous: ``k_damp``;
  LuGre: ``f_st``, ``f_sl`` and the viscous ``sigma2`` together),

on all cores, writes the study (``table.parquet``, ``study.json``,
``summary.json``, ``summary.png``) into ``--out`` and copies the summary figure
and JSON to ``--figures`` (``docs/figures/montecarlo/<id>/`` by default), then
prints the worst runs and how to replay one.
"""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

import cohydra


def robustness_vary(scenario: cohydra.Scenario) -> dict[str, str]:
    """Payload 40–120 kg, bulk modulus ±30 %, friction ±50 % (the active friction model's parameters)."""
    model = scenario.plant_config["friction"]["model"]
    friction = {"viscous": "plant.friction.k_damp",
                "lugre": "plant.friction.{f_st,f_sl,sigma2}"}.get(model)
    vary = {
        "plant.object.mass": "uniform(40, 120)",
        "plant.robots[*].actuators[*].bulk_modulus": "±30%",
    }
    if friction is not None:
        vary[friction] = "±50%"
    return vary


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", default="R13", help="scenario id or TOML path (default R13)")
    ap.add_argument("--samples", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=2026)
    ap.add_argument("--workers", type=int, default=0, help="threads (0: one per core)")
    ap.add_argument("--duration", type=float, default=None, help="override the simulated time (s)")
    ap.add_argument("--out", default=None, help="study directory (default results/montecarlo_robustness_<id>)")
    ap.add_argument("--figures", default=None, help="where the figure goes (default docs/figures/montecarlo/<id>)")
    args = ap.parse_args()

    sc = cohydra.load_scenario(args.scenario)
    if args.duration is not None:
        sc = sc.with_changes({"simulation.duration": args.duration})
    vary = robustness_vary(sc)
    study = cohydra.montecarlo(sc, samples=args.samples, vary=vary, seed=args.seed, workers=args.workers,
                               keep_worst=3, worst_by="error.max_position_error_mm")
    out = study.save(args.out or f"results/montecarlo_robustness_{sc.id}")
    figures = Path(args.figures or Path(__file__).resolve().parents[1] / "figures" / "montecarlo" / sc.id)
    figures.mkdir(parents=True, exist_ok=True)
    for name in ("summary.png", "summary.json"):
        shutil.copy(out / name, figures / name)

    s = study.summary()
    print(f"{sc.id}: {s['finished']} runs, {s['status']}, {s['wall_time']:.1f} s "
          f"({s['runs_per_second']:.1f} runs/s), seed {study.seed}")
    for name, q in s["metrics"].items():
        print(f"  {name:<36} median {q['median']:.4g}  p95 {q['p95']:.4g}  max {q['max']:.4g}")
    cols = ["index", *study.parameters, "status", "error.max_position_error_mm", "peak_abs_u"]
    print("worst runs by max position error:")
    print(study.worst(5)[cols].to_string(index=False))
    print(f"study in {out}, figure in {figures / 'summary.png'}")
    print("replay one: cohydra.replay(cohydra.Study.load(out), index)")


if __name__ == "__main__":
    main()
