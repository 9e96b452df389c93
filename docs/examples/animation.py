"""An animation of R13 (dynamic surface control lifting the object 0.3 m) and one frame of it.

    python docs/examples/animation.py

runs R13 for 3 s, writes ``docs/figures/animation/r13.gif`` at half speed (the arms, their cylinders
with the piston extension, the object, the reference as a dashed ghost, a clock and the internal
force) and the frame at 1.5 s as ``docs/figures/animation/r13_frame.png``, the picture the README shows.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from PIL import Image

import cohydra


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(Path(__file__).resolve().parents[1] / "figures" / "animation"))
    args = ap.parse_args()
    out = Path(args.out)
    res = cohydra.run("R13", duration=3.0, progress=False)
    gif = res.animate(out / "r13.gif", speed=0.5, fps=10)
    with Image.open(gif) as im:
        im.seek(im.n_frames // 2)  # t = 1.5 s
        im.convert("RGB").save(out / "r13_frame.png")
    print(f"wrote {gif} and {out / 'r13_frame.png'}")


if __name__ == "__main__":
    main()
