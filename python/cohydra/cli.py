"""Command-line interface: ``cohydra run``, ``cohydra scenarios``, ``cohydra demo``, ``cohydra reproduce``.

``cohydra run R1 --out results/R1 [--mode sampled|continuous] [--duration S]
[--period S] [--no-progress] [--no-figures]`` runs a thesis scenario (a shipped id
or a scenario TOML path), writes channels.npz, metrics.json, run.json,
config.toml, scenario.toml and the figures into the output directory and prints
a summary. ``cohydra scenarios`` lists the shipped scenarios with their titles.

``cohydra demo`` runs the canonical benchmark (two mirrored Magnum-like arms
carrying an 80 kg box) under the proportional baseline controller towards the
lift target (rest pose + 0.2 m in y), writes the channels, the figures and the
metrics JSON into the output directory and prints a summary.

``cohydra reproduce --out docs [--no-figures] [--quiet]`` runs every thesis
scenario and writes the reproduction report ``docs/reproduction.md`` with its
figures in ``docs/figures/`` (see :mod:`cohydra.reproduce`).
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
            "Run R1-R9 (with R1t, R8b, R9b), compare with what the thesis reports and write "
            "DIR/reproduction.md and DIR/figures/<id>/*.png."
        ),
    )
    rep.add_argument("--out", default="docs", metavar="DIR", help="output directory (default docs)")
    rep.add_argument("--no-figures", action="store_true", help="write the report without drawing figures")
    rep.add_argument("--quiet", action="store_true", help="no progress output")
    return parser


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
    from .reproduce import reproduce

    path = reproduce(args.out, figures=not args.no_figures, log=(lambda s: None) if args.quiet else None)
    print(f"report written to {path}")
    return 0


def _list_scenarios() -> int:
    """Print the shipped scenarios."""
    from .scenario import Scenario, list_scenarios

    for sid in list_scenarios():
        sc = Scenario.load(sid)
        sim = sc.simulation
        print(f"{sid:<6} {sc.title}  [{sim['duration']:g} s, {sim['mode']}]")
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
    except CohydraError as exc:
        print(f"cohydra: error: {exc}", file=sys.stderr)
        return 1
    parser.error(f"unknown command {args.command!r}")
    return 2  # pragma: no cover - parser.error exits
