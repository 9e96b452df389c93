"""Command-line interface: ``cohydra run``, ``cohydra scenarios``, ``cohydra demo``, ``cohydra reproduce``,
``cohydra montecarlo``.

``cohydra run R1 --out results/R1 [--mode sampled|continuous] [--duration S]
[--period S] [--no-progress] [--no-figures]`` runs a thesis scenario (a shipped id
or a scenario TOML path), writes channels.npz, metrics.json, run.json,
config.toml, scenario.toml and the figures into the output directory and prints
a summary; rig scenarios (R16–R19, the test rig of thesis Ch. 8) run the same way
(sampled only). ``cohydra scenarios`` lists the shipped scenarios with their titles.

``cohydra demo`` runs the canonical benchmark (two mirrored Magnum-like arms
carrying an 80 kg box) under the proportional baseline controller towards the
lift target (rest pose + 0.2 m in y), writes the channels, the figures and the
metrics JSON into the output directory and prints a summary.

``cohydra reproduce --out docs [--no-figures] [--quiet]`` runs every thesis
scenario and writes the reproduction report ``docs/reproduction.md`` with its
figures in ``docs/figures/`` (see :mod:`cohydra.reproduce`).

``cohydra montecarlo SCENARIO --samples N --vary FIELD=DIST ... [--seed S]
[--workers W] [--out DIR] [--checkpoint DIR [--resume | --overwrite]]`` runs a
Monte-Carlo study (see :mod:`cohydra.montecarlo`) and writes ``table.parquet``,
``summary.json``, ``study.json`` and the summary figure ``summary.png`` into the
output directory; with ``--checkpoint`` the finished rows are written there as
they complete, and the same command with ``--resume`` runs only the missing ones.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from .errors import CohydraError

__all__ = ["main", "build_parser"]


def _version() -> str:
    from . import __version__

    return __version__


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``cohydra`` command."""
    from .simulate import DEMO_DURATION, DEMO_GAIN

    parser = argparse.ArgumentParser(
        prog="cohydra",
        description="Simulate co-operating hydraulic manipulators carrying one rigid object.",
    )
    parser.add_argument("--version", action="version", version=f"cohydra {_version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    demo = sub.add_parser(
        "demo",
        help="run the lift demo on the canonical benchmark and save data, figures and metrics",
        description=(
            "Lift the payload of the canonical benchmark by 0.2 m with the proportional "
            "baseline controller; write channels.npz, metrics.json, run.json, config.toml "
            "and PNG figures into --out, and print a summary."
        ),
    )
    demo.add_argument("--out", required=True, metavar="DIR", help="output directory (created if missing)")
    demo.add_argument("--duration", type=float, default=DEMO_DURATION, metavar="S", help=f"simulated time in s (default {DEMO_DURATION:g})")
    demo.add_argument(
        "--gain", type=float, default=DEMO_GAIN, metavar="G",
        help=f"proportional gain in V/m (default {DEMO_GAIN:g}; above ≈ 34 V/m the loop is unstable on this plant)",
    )
    demo.add_argument("--config", default="magnum", metavar="NAME_OR_PATH",
                      help="shipped configuration name or TOML path (default magnum)")
    demo.add_argument("--no-progress", action="store_true", help="do not show a progress bar")

    run = sub.add_parser(
        "run",
        help="run a thesis scenario (R1, R2, ... or a scenario TOML file) and save data, figures and metrics",
        description=(
            "Run a scenario (see `cohydra scenarios`); write channels.npz, metrics.json, run.json, "
            "config.toml, scenario.toml and PNG figures into --out, and print a summary."
        ),
    )
    run.add_argument("scenario", metavar="SCENARIO", help="shipped scenario id (e.g. R1) or a scenario TOML path")
    run.add_argument("--out", metavar="DIR", help="output directory (default results/<id>)")
    run.add_argument("--mode", choices=("sampled", "continuous"), help="override the scenario's loop mode")
    run.add_argument("--duration", type=float, metavar="S", help="override the simulated time (s)")
    run.add_argument("--period", type=float, metavar="S", help="override the controller/output period (s)")
    run.add_argument("--no-progress", action="store_true", help="do not show a progress bar")
    run.add_argument("--no-figures", action="store_true", help="write data and metrics only")

    sub.add_parser("scenarios", help="list the shipped scenarios", description="List the shipped scenarios.")

    rep = sub.add_parser(
        "reproduce",
        help="run every thesis scenario and write the reproduction report (reproduction.md and figures)",
        description=(
            "Run R1-R15 (with R1t, R8b, R9b), compare with what the thesis reports and write "
            "DIR/reproduction.md and DIR/figures/<id>/*.png."
        ),
    )
    rep.add_argument("--out", default="docs", metavar="DIR", help="output directory (default docs)")
    rep.add_argument("--no-figures", action="store_true", help="write the report without drawing figures")
    rep.add_argument("--quiet", action="store_true", help="no progress output")

    mc = sub.add_parser(
        "montecarlo",
        help="run a Monte-Carlo study of a scenario (parallel, seeded) and save its table, figure and summary",
        description=(
            "Run SCENARIO N times with the --vary fields drawn per sample (seeded, replayable) on all "
            "cores; write table.parquet (one row per sample), summary.json, study.json and summary.png into --out. "
            "DIST is uniform(a,b), normal(mean,std), loguniform(a,b), choice(v1,v2,...), "
            "scale:<dist> (a factor on the nominal value) or ±P%% (scale:uniform(1-P/100,1+P/100)); "
            "FIELD is plant.<config field> ([*] for every index), controller.<field>, reference.<field> "
            "or simulation.<field>."
        ),
    )
    mc.add_argument("scenario", metavar="SCENARIO", help="shipped scenario id (e.g. R5) or a scenario TOML path")
    mc.add_argument("--samples", type=int, metavar="N", help="number of samples (default: the rows of --cases)")
    mc.add_argument("--vary", action="append", default=[], metavar="FIELD=DIST",
                    help="a varied field and its distribution, e.g. plant.object.mass=uniform(40,120); repeatable")
    mc.add_argument("--cases", metavar="FILE", help="explicit cases: a CSV or Parquet file, one column per field")
    mc.add_argument("--seed", type=int, metavar="S", help="study seed (default: fresh, recorded in study.json)")
    mc.add_argument("--workers", type=int, default=0, metavar="W", help="threads (default 0: one per core)")
    mc.add_argument("--out", metavar="DIR", help="output directory (default results/montecarlo-<id>)")
    mc.add_argument("--duration", type=float, metavar="S", help="override the simulated time (s)")
    mc.add_argument("--mode", choices=("sampled", "continuous"), help="override the scenario's loop mode")
    mc.add_argument("--max-position-error", type=float, metavar="M",
                    help="stop a run as diverged once its position error exceeds M metres")
    mc.add_argument("--keep-worst", type=int, default=0, metavar="K",
                    help="keep full traces of the K worst runs (by --worst-by) in DIR/traces/")
    mc.add_argument("--worst-by", default="error.max_position_error_mm", metavar="METRIC",
                    help="metric column ranking the worst runs (default error.max_position_error_mm)")
    mc.add_argument("--checkpoint", metavar="DIR",
                    help="write finished rows to DIR as they complete (Parquet parts), to resume a killed study")
    mc.add_argument("--resume", action="store_true",
                    help="continue the study in --checkpoint DIR (same arguments; --seed may be left out)")
    mc.add_argument("--overwrite", action="store_true",
                    help="start again in a --checkpoint DIR that holds a study's checkpoint")
    mc.add_argument("--dask", metavar="ADDRESS", help="run on a Dask cluster (scheduler address, e.g. tcp://host:8786)")
    mc.add_argument("--no-progress", action="store_true", help="do not show a progress bar")
    mc.add_argument("--no-figures", action="store_true", help="write the table and the summaries only")
    anim = sub.add_parser(
        "animate",
        help="animate a scenario's run or a saved result (GIF, or MP4 with ffmpeg)",
        description=(
            "Draw SCENARIO's run (or the result saved in RESULT_DIR by `cohydra run`) frame by frame: both arms "
            "with their cylinders, the object, the reference as a ghost, a clock and the internal force; for "
            "the rig its two actuators and the spring-coupled object."
        ),
    )
    anim.add_argument("source", metavar="SCENARIO|RESULT_DIR", help="shipped scenario id, scenario TOML, or a result directory")
    anim.add_argument("--out", required=True, metavar="FILE.(gif|mp4)", help="the animation to write")
    anim.add_argument("--speed", type=float, default=1.0, metavar="X",
                      help="simulated seconds per second of playback (default 1: real time; 0.25: slowed 4x)")
    anim.add_argument("--fps", type=int, default=25, help="frames per second (default 25)")
    anim.add_argument("--duration", type=float, metavar="S", help="simulate only S seconds (a scenario)")
    anim.add_argument("--no-progress", action="store_true", help="do not show a progress bar")
    fmu = sub.add_parser(
        "export-fmu",
        help="write an FMI 2.0 co-simulation FMU of a scenario's plant or closed loop (or of a configuration)",
        description=(
            "Write an FMU (FMI 2.0, co-simulation, linux64) of the plant of SCENARIO, or of --config NAME: "
            "inputs valve voltages and an external wrench, outputs pose, velocity, pistons, pressures, "
            "contact, internal and lifting forces; parameters payload mass, supply pressure, friction scale "
            "and the internal integrator's step and tolerance. With --with-controller, the scenario's "
            "closed loop: inputs a shift of the reference pose, outputs as the plant's plus the reference "
            "and the valve voltages."
        ),
    )
    fmu.add_argument("scenario", nargs="?", metavar="SCENARIO", help="shipped scenario id (e.g. R13) or a scenario TOML path")
    fmu.add_argument("--config", metavar="NAME_OR_PATH", help="a configuration instead of a scenario")
    fmu.add_argument("--out", required=True, metavar="FILE.fmu", help="the FMU to write")
    fmu.add_argument("--with-controller", action="store_true",
                     help="export the scenario's closed loop (its controller, period and integrator)")
    return parser


def _animate(args: argparse.Namespace) -> int:
    """Write an animation of a scenario's run or of a saved result."""
    from pathlib import Path

    from .result import SimResult
    from .scenario import run

    src = Path(args.source)
    if src.is_dir():
        res = SimResult.load(src)
    else:
        res = run(args.source, progress=not args.no_progress, duration=args.duration)
    path = res.animate(args.out, speed=args.speed, fps=args.fps)
    print(f"animation written to {path}")
    return 0


def _export_fmu(args: argparse.Namespace) -> int:
    """Write an FMU."""
    from .fmu import export_fmu

    path = export_fmu(args.scenario, args.out, config=args.config, with_controller=args.with_controller)
    print(f"FMU written to {path}")
    return 0


def _run_demo(args: argparse.Namespace) -> int:
    """Run the demo and write its outputs."""
    from .simulate import simulate

    res = simulate(args.config, gain=args.gain, duration=args.duration, progress=not args.no_progress)
    out = res.save(args.out)
    print(res.summary())
    print(f"results written to {out}")
    return 0


def _run_scenario(args: argparse.Namespace) -> int:
    """Run a scenario and write its outputs."""
    from .scenario import Scenario, run

    sc = Scenario.load(args.scenario)
    res = run(sc, progress=not args.no_progress, mode=args.mode, duration=args.duration, period=args.period)
    out = res.save(args.out or f"results/{sc.id}", figures=not args.no_figures)
    print(res.summary())
    print(f"results written to {out}")
    return 0


def _reproduce(args: argparse.Namespace) -> int:
    """Write the reproduction report."""
    from .report import reproduce

    path = reproduce(args.out, figures=not args.no_figures, log=(lambda s: None) if args.quiet else None)
    print(f"report written to {path}")
    return 0


def _parse_vary(items: Sequence[str]) -> dict[str, str]:
    """``FIELD=DIST`` arguments as a dict (the distribution is parsed by cohydra.montecarlo)."""
    from .errors import ConfigError

    out: dict[str, str] = {}
    for item in items:
        field, sep, dist = item.partition("=")
        if not sep or not field.strip() or not dist.strip():
            raise ConfigError(f"--vary takes FIELD=DIST (e.g. plant.object.mass=uniform(40,120)), got {item!r}",
                              field="--vary")
        out[field.strip()] = dist.strip()
    return out


def _montecarlo(args: argparse.Namespace) -> int:
    """Run a Monte-Carlo study and write its outputs."""
    from .montecarlo import montecarlo
    from .scenario import Scenario

    sc = Scenario.load(args.scenario)
    cases = None
    if args.cases:
        import pandas as pd

        cases = pd.read_parquet(args.cases) if args.cases.endswith(".parquet") else pd.read_csv(args.cases)
    overrides = {k: v for k, v in (("duration", args.duration), ("mode", args.mode)) if v is not None}
    if (args.resume or args.overwrite) and not args.checkpoint:
        from .errors import ConfigError

        raise ConfigError("--resume and --overwrite need --checkpoint DIR", field="--checkpoint")
    client = None
    if args.dask:
        from distributed import Client

        client = Client(args.dask)
    try:
        study = montecarlo(sc, samples=args.samples, vary=_parse_vary(args.vary), cases=cases, seed=args.seed,
                           workers=args.workers, client=client, max_position_error=args.max_position_error,
                           keep_worst=args.keep_worst, worst_by=args.worst_by, progress=not args.no_progress,
                           checkpoint=args.checkpoint, resume=args.resume, overwrite=args.overwrite, **overrides)
    finally:
        if client is not None:
            client.close()
    out = study.save(args.out or f"results/montecarlo-{sc.id}", figure=not args.no_figures)
    s = study.summary()
    status = ", ".join(f"{k} {v}" for k, v in s["status"].items())
    rate = f", {s['runs_per_second']:.3g} runs/s" if s.get("runs_per_second") else ""
    resumed = f" ({study.resumed} read from {study.checkpoint})" if study.resumed else ""
    print(f"{sc.id}: {s['finished']} of {s['samples']} samples{resumed} ({status}) in {s['wall_time']:.3g} s{rate}; "
          f"seed {study.seed}" + (" — INTERRUPTED" if study.interrupted else ""))
    for name, q in s["metrics"].items():
        print(f"  {name:<36} median {q['median']:.4g}  p95 {q['p95']:.4g}  max {q['max']:.4g}")
    print(f"results written to {out}")
    if study.interrupted and args.checkpoint:
        print(f"finished rows are in {args.checkpoint}: run the same command with --resume to complete the study")
    return 0


def _list_scenarios() -> int:
    """Print the shipped scenarios."""
    from .scenario import Scenario, list_scenarios

    for sid in list_scenarios():
        sc = Scenario.load(sid)
        sim = sc.simulation
        kind = ", rig" if getattr(sc, "plant_kind", "planar") == "rig" else ""
        print(f"{sid:<6} {sc.title}  [{sim['duration']:g} s, {sim['mode']}{kind}]")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``cohydra`` command; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help(sys.stderr)
        return 2
    try:
        if args.command == "demo":
            return _run_demo(args)
        if args.command == "run":
            return _run_scenario(args)
        if args.command == "scenarios":
            return _list_scenarios()
        if args.command == "reproduce":
            return _reproduce(args)
        if args.command == "montecarlo":
            return _montecarlo(args)
        if args.command == "export-fmu":
            return _export_fmu(args)
        if args.command == "animate":
            return _animate(args)
    except CohydraError as exc:
        print(f"cohydra: error: {exc}", file=sys.stderr)
        return 1
    parser.error(f"unknown command {args.command!r}")
    return 2  # pragma: no cover - parser.error exits
