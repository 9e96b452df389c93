"""Animations of a run: watch the arms move.

``res.animate("run.gif")`` (or ``cohydra animate R13 --out r13.gif``) draws, frame by frame, both arms
(links, joints, and each cylinder between its mounts with the barrel and the extended rod), the
object, the reference pose as a dashed ghost, a clock, and a side panel with the internal force
and a cursor at the frame's time. For the test rig (Ch. 8) it draws the two actuators on their line
and the two parts of the object joined by the spring.

The geometry comes from the core (``Plant.drawing``: the plant's own kinematics and triangle
mounts, one call for all frames); this module only places the recorded samples on frames and draws.
Frames are taken every ``speed / fps`` seconds of simulated time (``speed`` 1: real time, 0.25:
four times slower). A ``.gif`` is written with Pillow, an ``.mp4`` with ffmpeg when it is installed;
without a path the matplotlib animation is returned (``anim.to_jshtml()`` in a notebook).
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path
from typing import Any

import numpy as np

from ._native import core
from .errors import CohydraError, ConfigError

__all__ = ["animate", "animation_frames"]


def _frame_indices(t: np.ndarray, speed: float, fps: int, max_frames: int | None) -> np.ndarray:
    """The recorded sample nearest to each frame time t0, t0 + speed/fps, … ≤ t_end."""
    if not (np.isfinite(speed) and speed > 0):
        raise ConfigError(f"must be positive, got {speed}", "speed")
    if isinstance(fps, bool) or not isinstance(fps, (int, np.integer)) or not 1 <= fps <= 100:
        raise ConfigError(f"must be a whole number of frames per second in [1, 100], got {fps!r}", "fps")
    if len(t) == 0:
        raise ConfigError("the run recorded no samples", "res")
    times = np.arange(t[0], t[-1] + 1e-12, speed / fps)
    if max_frames is not None:
        if max_frames < 1:
            raise ConfigError(f"must be at least 1, got {max_frames}", "max_frames")
        times = times[:max_frames]
    idx = np.clip(np.searchsorted(t, times), 0, len(t) - 1)
    prev = np.clip(idx - 1, 0, len(t) - 1)
    return np.where(np.abs(t[prev] - times) < np.abs(t[idx] - times), prev, idx)


def animation_frames(res: Any, *, speed: float = 1.0, fps: int = 25, max_frames: int | None = None) -> dict[str, Any]:
    """What each frame shows: ``t`` (the frame's sample times), ``index`` (their rows in the run), and
    for the planar plant the core's drawing of the pose (``joints``, ``cylinders``, ``retracted``,
    ``object``) and of the reference (``ghost``: object corners, or None where the reference pose
    cannot be drawn); for the rig ``tips`` (the two rod ends on the line), ``barrels`` (each barrel's
    front end) and ``ghost`` (the reference displacement). Lengths in m."""
    t = np.asarray(res.t)
    idx = _frame_indices(t, speed, fps, max_frames)
    out: dict[str, Any] = {"t": t[idx], "index": idx, "rig": res.is_rig}
    if res.is_rig:
        acts = res.config.to_dict()["actuators"]
        d = np.array([float(a["direction"]) for a in acts])
        x0 = np.array([float(a["x0"]) for a in acts])
        gap = 0.15  # the drawn spring between the plates at the start (m)
        front = np.array([-gap / 2, gap / 2]) - d * x0  # where each barrel ends; a tip is front + d x
        xp = np.asarray(res["x_piston"])[idx]
        out.update(tips=front + d * xp, barrels=front, strokes=np.array([float(a["stroke"]) for a in acts]),
                   directions=d, ghost=np.asarray(res["X_d"])[idx, 0] - np.asarray(res["X"])[idx, 0])
        return out
    from .plant import Plant

    plant = Plant(res.config)
    poses = np.ascontiguousarray(np.asarray(res["X"])[idx], dtype=float)
    out.update(core().plant_drawing(plant._inner, poses))
    try:
        ghost = core().plant_drawing(plant._inner, np.ascontiguousarray(np.asarray(res["X_d"])[idx], dtype=float))["object"]
    except CohydraError:  # a reference the arms cannot reach is not drawn
        ghost = None
    out["ghost"] = ghost
    return out


def _internal_force_panel(ax: Any, res: Any) -> Any:
    """The internal force against time with a cursor line (returned)."""
    t, f = np.asarray(res.t), np.asarray(res["F_int"])
    labels = ["tension (N)"] if res.is_rig else ["F_int,x (N)", "F_int,y (N)", "M_int (N m)"]
    for k, lab in enumerate(labels):
        ax.plot(t, f[:, k], lw=1.2, label=lab)
    ax.set_xlabel("t (s)")
    ax.set_title("internal force")
    ax.legend(loc="best", fontsize=8)
    ax.grid(True, alpha=0.3)
    return ax.axvline(t[0], color="k", lw=1)


def _spring(x0: float, x1: float, y: float, n: int = 8, h: float = 0.015) -> tuple[np.ndarray, np.ndarray]:
    """A zigzag from x0 to x1 at height y."""
    xs = np.linspace(x0, x1, 2 * n + 1)
    ys = y + h * np.array([0.0] + [(-1) ** k for k in range(2 * n - 1)] + [0.0])
    return xs, ys


def animate(res: Any, path: str | os.PathLike[str] | None = None, *, speed: float = 1.0, fps: int = 25,
            max_frames: int | None = None, dpi: int = 80) -> Any:
    """Animate a run (a :class:`~cohydra.SimResult`).

    Parameters
    ----------
    res:
        The run.
    path:
        ``.gif`` (Pillow) or ``.mp4`` (ffmpeg) file to write; None returns the matplotlib
        ``FuncAnimation``.
    speed:
        Simulated seconds per second of playback (1: real time; 0.25: four times slower).
    fps:
        Frames per second of playback (a whole number in [1, 100]).
    max_frames:
        Stop after this many frames.
    dpi:
        Resolution of the written file.

    Returns
    -------
    The path written, or the animation.
    """
    import matplotlib

    if path is not None:
        matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    from matplotlib.animation import FFMpegWriter, FuncAnimation, PillowWriter
    from matplotlib.patches import Polygon

    writer: PillowWriter | FFMpegWriter | None = None
    if path is not None:
        path = Path(path)
        if path.suffix == ".gif":
            writer = PillowWriter(fps=fps)
        elif path.suffix == ".mp4":
            if shutil.which("ffmpeg") is None:
                raise ConfigError("an .mp4 needs ffmpeg, which is not installed: write a .gif instead", "path")
            writer = FFMpegWriter(fps=fps)
        else:
            raise ConfigError(f"must end in .gif or .mp4, got {path.name!r}", "path")
    fr = animation_frames(res, speed=speed, fps=fps, max_frames=max_frames)
    fig, (ax, side) = plt.subplots(1, 2, figsize=(10, 4.2), gridspec_kw={"width_ratios": [1.6, 1]})
    cursor = _internal_force_panel(side, res)
    clock = ax.text(0.02, 0.95, "", transform=ax.transAxes, va="top", family="monospace")
    ax.set_aspect("equal")
    ax.set_title(f"{res.info.get('scenario', {}).get('id', '') or res.config.name}: {speed:g}× real time")
    if fr["rig"]:
        tips, front, strokes, d = fr["tips"], fr["barrels"], fr["strokes"], fr["directions"]
        for i in range(2):
            lo, hi = sorted([front[i], front[i] - d[i] * strokes[i]])
            ax.add_patch(Polygon([[lo, -0.03], [hi, -0.03], [hi, 0.03], [lo, 0.03]], closed=True, color="0.55"))
        rods = [ax.plot([], [], color="0.2", lw=3)[0] for _ in range(2)]
        plates = [ax.plot([], [], color="tab:blue", lw=6)[0] for _ in range(2)]
        spring = ax.plot([], [], color="tab:orange", lw=1.5)[0]
        ghost = ax.plot([], [], color="tab:green", ls="--", lw=1.5)[0]
        span = np.concatenate([front - d * strokes, tips.ravel()])
        ax.set_xlim(span.min() - 0.05, span.max() + 0.05)
        ax.set_ylim(-0.15, 0.15)
        ax.set_xlabel("line position (m)")

        def draw(k: int) -> list[Any]:
            for i in range(2):
                rods[i].set_data([tips[k, i] - d[i] * strokes[i], tips[k, i]], [0, 0])  # piston to rod end
                plates[i].set_data([tips[k, i], tips[k, i]], [-0.06, 0.06])
            spring.set_data(*_spring(tips[k, 0], tips[k, 1], 0.0))
            g = fr["ghost"][k]
            ghost.set_data([tips[k, 0] + g, tips[k, 0] + g], [-0.08, 0.08])
            return [*rods, *plates, spring, ghost]
    else:
        joints, cyl, retracted, obj, gh = fr["joints"], fr["cylinders"], fr["retracted"], fr["object"], fr["ghost"]
        n, nc = joints.shape[1], cyl.shape[1]
        links = [ax.plot([], [], "-o", color="0.25", lw=3, ms=5)[0] for _ in range(n)]
        barrels = [ax.plot([], [], color="tab:gray", lw=6, solid_capstyle="butt")[0] for _ in range(nc)]
        rods = [ax.plot([], [], color="tab:red", lw=2)[0] for _ in range(nc)]
        body = ax.add_patch(Polygon(obj[0], closed=True, color="tab:blue", alpha=0.8))
        ghost_patch = ax.add_patch(Polygon(obj[0], closed=True, fill=False, ls="--", ec="tab:green", lw=1.5))
        pts = np.concatenate([joints.reshape(-1, 2), cyl.reshape(-1, 2), obj.reshape(-1, 2)])
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        pad = 0.05 * (hi - lo).max()
        ax.set_xlim(lo[0] - pad, hi[0] + pad)
        ax.set_ylim(lo[1] - pad, hi[1] + pad)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")

        def draw(k: int) -> list[Any]:
            for i in range(n):
                links[i].set_data(joints[k, i, :, 0], joints[k, i, :, 1])
            for c in range(nc):
                a, b = cyl[k, c]
                u = (b - a) / max(np.linalg.norm(b - a), 1e-12)
                m = a + u * retracted[c]  # the barrel's length is the cylinder fully retracted
                barrels[c].set_data([a[0], m[0]], [a[1], m[1]])
                rods[c].set_data([m[0], b[0]], [m[1], b[1]])
            body.set_xy(obj[k])
            if gh is not None:
                ghost_patch.set_xy(gh[k])
            return [*links, *barrels, *rods, body, ghost_patch]

    def update(k: int) -> list[Any]:
        drawn = draw(k)
        clock.set_text(f"t = {fr['t'][k]:7.3f} s")
        cursor.set_xdata([fr["t"][k], fr["t"][k]])
        return [*drawn, clock, cursor]

    update(0)
    fig.tight_layout()
    anim = FuncAnimation(fig, update, frames=len(fr["t"]), interval=1000.0 / fps, blit=False)
    if path is None:
        return anim
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    anim.save(str(out), writer=writer, dpi=dpi)
    plt.close(fig)
    return out
