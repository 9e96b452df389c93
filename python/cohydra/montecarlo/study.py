"""A finished Monte-Carlo study (:class:`Study`): the table, summary, figure, save/load and replays."""

from __future__ import annotations

import json
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .._common import json_safe
from ..errors import ConfigError
from ..result import SimResult
from ..scenario import Scenario
from .columns import Columns
from .spec import Spec

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.figure import Figure

__all__ = ["KEY_METRICS", "Study", "table_from_rows"]

#: Metrics shown by default in :meth:`Study.plot` and :meth:`Study.summary`.
KEY_METRICS = (
    "error.max_position_error_mm",
    "error.rms_position_error_mm",
    "steady_state.position_error_mm",
    "steady_internal_force.tau",
    "peak_abs_u",
    "saturation_fraction",
)


def table_from_rows(rows: Columns, spec: Spec) -> pd.DataFrame:
    """The study table (DataFrame) of the stored rows, sorted by sample index, columns in a fixed order."""
    import pandas as pd

    front = ["index", "seed"] + [f.column for f in spec.fields] + ["status", "reason", "stopped_at"]
    if not len(rows):
        return pd.DataFrame(columns=front)
    return _with_dtypes(rows.frame(front)).reset_index(drop=True)


def _with_dtypes(df: pd.DataFrame) -> pd.DataFrame:
    """The table's fixed column types (also after a Parquet round trip: ``reason`` is objects, None if none)."""
    df["index"] = df["index"].astype("int64")
    df["seed"] = df["seed"].astype("uint64")
    df["stopped_at"] = df["stopped_at"].astype("float64")
    df["reason"] = df["reason"].astype("object").where(df["reason"].notna(), None)
    return df




class Study:
    """A finished (or interrupted) Monte-Carlo study.

    Attributes
    ----------
    table:
        pandas DataFrame, one row per finished sample (see the module docstring for the columns).
    traces:
        ``{index: SimResult}`` for the samples whose full trajectories were kept.
    scenario:
        The base (unvaried) :class:`~cohydra.Scenario`.
    seed, samples:
        The study seed and the number of samples asked for.
    interrupted:
        Whether Ctrl-C or a cancellation token stopped it (the table then holds the samples that finished).
    checkpoint, resumed:
        The checkpoint directory the rows were written to (None without one) and the number of rows
        read from it when the study was resumed (0 otherwise); the others ran in this call.
    """

    def __init__(self, spec: Spec, table: pd.DataFrame, traces: Mapping[int, SimResult] | None = None,
                 interrupted: bool = False, wall_time: float | None = None, backend: str = "embedded",
                 checkpoint: str | None = None, resumed: int = 0) -> None:
        self._spec = spec
        self.table = table
        self.traces: dict[int, SimResult] = dict(traces or {})
        self.interrupted = bool(interrupted)
        self.wall_time = wall_time
        self.backend = backend
        self.checkpoint = checkpoint
        self.resumed = int(resumed)

    @property
    def scenario(self) -> Scenario:
        """The base (unvaried) scenario."""
        return self._spec.scenario

    @property
    def seed(self) -> int:
        """The study seed."""
        return self._spec.seed

    @property
    def samples(self) -> int:
        """Number of samples asked for."""
        return self._spec.samples

    @property
    def vary(self) -> dict[str, str]:
        """The varied fields and their distributions (as strings; ``"cases"`` for table columns)."""
        return {f.name: (str(f.dist) if f.dist is not None else "cases") for f in self._spec.fields}

    @property
    def parameters(self) -> list[str]:
        """The table's parameter columns."""
        return [f.column for f in self._spec.fields]

    def scenario_for(self, index: int) -> Scenario:
        """The scenario of sample ``index`` (varied fields applied, the controller's model nominal)."""
        self._check_index(index)
        return self._spec.scenario_for(index)

    def replay(self, index: int, progress: bool = False) -> SimResult:
        """Re-run sample ``index`` with every channel (see :func:`replay`)."""
        from ..scenario import run

        return run(self.scenario_for(index), progress=progress)

    def _check_index(self, index: int) -> None:
        if isinstance(index, bool) or not isinstance(index, (int, np.integer)) or not 0 <= index < self.samples:
            raise ConfigError(f"must be a sample index in [0, {self.samples})", field="index")

    def worst(self, k: int = 5, by: str = "error.max_position_error_mm") -> pd.DataFrame:
        """The ``k`` rows with the largest ``by`` (NaN last)."""
        if by not in self.table.columns:
            raise ConfigError(f"no column {by!r} in the table", field="by")
        return self.table.sort_values(by, ascending=False, na_position="last").head(k)

    def ok(self) -> pd.DataFrame:
        """The rows whose run completed."""
        return self.table[self.table["status"] == "ok"]

    def summary(self, metrics: Sequence[str] = KEY_METRICS) -> dict[str, Any]:
        """JSON-safe summary: counts per status, and quantiles of ``metrics`` over the completed runs, each
        with its readable ``label`` and ``unit``."""
        t = self.table
        ok = self.ok()
        out: dict[str, Any] = {
            "scenario": self.scenario.id, "samples": self.samples, "finished": int(len(t)),
            "interrupted": self.interrupted, "seed": self.seed, "vary": self.vary, "backend": self.backend,
            "status": {str(k): int(v) for k, v in t["status"].value_counts().items()} if len(t) else {},
            "wall_time": self.wall_time, "resumed": self.resumed,
            "runs_per_second": ((len(t) - self.resumed) / self.wall_time) if self.wall_time else None,
            "metrics": {},
        }
        reasons = t.loc[t["status"] != "ok", "reason"].dropna()
        out["reasons"] = {str(k): int(v) for k, v in reasons.value_counts().head(10).items()}
        from .. import _native

        # each metric's readable label and unit, from the core that names the metrics
        labels = dict(zip(metrics, _native.ext.metric_info(list(metrics))))
        for m in metrics:
            if m not in t.columns:
                continue
            v = ok[m].to_numpy(dtype=float)
            v = v[np.isfinite(v)]
            if v.size == 0:
                continue
            q = np.quantile(v, [0.0, 0.05, 0.5, 0.95, 1.0])
            label, unit = labels.get(m) or (m, "")
            out["metrics"][m] = {"label": label, "unit": unit, "mean": float(np.mean(v)), "std": float(np.std(v)), "min": float(q[0]),
                                 "p05": float(q[1]), "median": float(q[2]), "p95": float(q[3]), "max": float(q[4])}
        safe: dict[str, Any] = json_safe(out)
        return safe

    def plot(self, metrics: Sequence[str] = KEY_METRICS, scatter: Sequence[str] | None = None, *,
             map_params: tuple[str, str] | None = None, map_metric: str | None = None, threshold: float | None = None,
             worst_by: str = "error.max_position_error_mm", n_worst: int = 5) -> Figure:
        """Summary figure (:mod:`cohydra.montecarlo.figure`): histograms of ``metrics`` labelled with their
        names and units (far outliers counted in a named overflow bin), the ``scatter`` metrics against
        each varied parameter, a robustness map of two varied parameters (``map_params``, default the
        first two; colour = ``map_metric``, default the first metric; a contour at ``threshold``), and
        the ``n_worst`` samples by ``worst_by`` with their parameters. No panel is left empty."""
        from .figure import summary_figure

        fig: Figure = summary_figure(self, metrics, scatter, map_params=map_params, map_metric=map_metric,
                                     threshold=threshold, worst_by=worst_by, n_worst=n_worst)
        return fig

    def _repr_html_(self) -> str:
        """The notebook view: samples, status counts, metric quantiles with units, and the figure."""
        from .._html import study_html

        return study_html(self)

    def save(self, directory: str | os.PathLike[str], figure: bool = True) -> Path:
        """Write ``table.parquet``, ``study.json`` (what :meth:`load` and replays need), ``summary.json``,
        the figure ``summary.png`` and the traces kept (``traces/<index>/``); return the directory."""
        out = Path(directory)
        out.mkdir(parents=True, exist_ok=True)
        self.table.to_parquet(out / "table.parquet", index=False)
        meta = {"spec": self._spec.to_dict(), "interrupted": self.interrupted, "wall_time": self.wall_time,
                "backend": self.backend, "traces": sorted(int(i) for i in self.traces),
                "checkpoint": self.checkpoint, "resumed": self.resumed}
        (out / "study.json").write_text(json.dumps(json_safe(meta), indent=1), encoding="utf-8")
        (out / "summary.json").write_text(json.dumps(self.summary(), indent=1), encoding="utf-8")
        if figure and len(self.table):
            import matplotlib.pyplot as plt

            fig = self.plot()
            fig.savefig(out / "summary.png", dpi=110)
            plt.close(fig)
        for i, res in self.traces.items():
            res.save(out / "traces" / str(i), figures=False)
        return out

    @classmethod
    def load(cls, directory: str | os.PathLike[str]) -> Study:
        """Read a study written by :meth:`save` (table and spec; traces are not reloaded)."""
        import pandas as pd

        d = Path(directory)
        meta = json.loads((d / "study.json").read_text(encoding="utf-8"))
        spec = Spec.from_dict(meta["spec"])
        return cls(spec, _with_dtypes(pd.read_parquet(d / "table.parquet")), interrupted=meta.get("interrupted", False),
                   wall_time=meta.get("wall_time"), backend=meta.get("backend", "embedded"),
                   checkpoint=meta.get("checkpoint"), resumed=meta.get("resumed", 0))

    def __repr__(self) -> str:
        return (f"Study(scenario={self.scenario.id!r}, samples={self.samples}, finished={len(self.table)}, "
                f"seed={self.seed}, vary={self.vary})")
