"""Animations: frame count and size of the written GIF, the drawn arm tips (and the rig's rods) move
with the run, playback speed sets the number of frames, bad requests name the field, the CLI."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from PIL import Image, ImageChops

import cohydra
from cohydra.animate import animation_frames


@pytest.fixture(scope="module")
def r13() -> cohydra.SimResult:
    return cohydra.run("R13", progress=False, duration=1.0)


def test_gif_has_the_frames_and_size_and_the_arm_tips_move(r13: cohydra.SimResult, tmp_path: Path) -> None:
    path = r13.animate(tmp_path / "r13.gif", fps=10)
    with Image.open(path) as im:
        assert im.n_frames == 11  # t = 0, 0.1, …, 1.0 s at real time
        assert im.size == (800, 336)  # the 10 × 4.2 in figure at 80 dpi
        im.seek(0)
        first = im.convert("RGB")
        im.seek(im.n_frames - 1)
        last = im.convert("RGB")
    assert ImageChops.difference(first, last).getbbox() is not None, "the last frame differs from the first"
    fr = animation_frames(r13, fps=10)
    np.testing.assert_allclose(fr["t"], np.linspace(0.0, 1.0, 11), atol=1e-9)
    tips = fr["joints"][:, :, 3, :]  # end effectors
    moved = np.linalg.norm(tips[-1] - tips[0], axis=-1)
    assert (moved > 0.01).all(), f"both arm tips move with the object ({moved} m)"
    # the tips hold the object: they move as the recorded pose does
    rise = r13["X"][fr["index"][-1], 1] - r13["X"][0, 1]
    np.testing.assert_allclose(tips[-1, :, 1] - tips[0, :, 1], rise, atol=1e-3)
    assert fr["ghost"] is not None and fr["ghost"].shape == (11, 4, 2)


def test_slower_playback_has_more_frames(r13: cohydra.SimResult) -> None:
    assert len(animation_frames(r13, fps=10, speed=0.5)["t"]) == 21
    assert len(animation_frames(r13, fps=10, speed=2.0)["t"]) == 6
    assert len(animation_frames(r13, fps=10, max_frames=3)["t"]) == 3


def test_the_rig_draws_its_actuators_and_the_object(tmp_path: Path) -> None:
    res = cohydra.run("R17", progress=False, duration=0.6)
    fr = animation_frames(res, fps=10)
    assert fr["rig"] and fr["tips"].shape == (7, 2)
    # the rod tips move as the pistons do, actuator 2 in the opposite direction
    xp = res["x_piston"][fr["index"]]
    np.testing.assert_allclose(fr["tips"] - fr["tips"][0], (xp - xp[0]) * fr["directions"], atol=1e-12)
    assert np.abs(fr["tips"][:, 0] - fr["tips"][0, 0]).max() > 1e-3
    path = res.animate(tmp_path / "rig.gif", fps=10)
    with Image.open(path) as im:
        assert im.n_frames == 7


def test_bad_requests_name_the_field(r13: cohydra.SimResult, tmp_path: Path) -> None:
    with pytest.raises(cohydra.ConfigError, match="path"):
        r13.animate(tmp_path / "x.avi")
    with pytest.raises(cohydra.ConfigError, match="speed"):
        animation_frames(r13, speed=0.0)
    with pytest.raises(cohydra.ConfigError, match="fps"):
        animation_frames(r13, fps=0)


def test_without_a_path_the_animation_is_returned(r13: cohydra.SimResult) -> None:
    from matplotlib.animation import FuncAnimation

    anim = r13.animate(max_frames=2)
    assert isinstance(anim, FuncAnimation)
    html = anim.to_jshtml()  # what a notebook shows
    assert html.count("data:image/png;base64") == 2


def test_cli_animates_a_scenario_and_a_saved_result(r13: cohydra.SimResult, tmp_path: Path) -> None:
    from cohydra.cli import main

    assert main(["animate", "R13", "--duration", "0.2", "--fps", "10", "--no-progress", "--out", str(tmp_path / "a.gif")]) == 0
    with Image.open(tmp_path / "a.gif") as im:
        assert im.n_frames == 3
    saved = r13.save(tmp_path / "run", figures=False)
    assert main(["animate", str(saved), "--fps", "5", "--out", str(tmp_path / "b.gif")]) == 0
    with Image.open(tmp_path / "b.gif") as im:
        assert im.n_frames == 6
