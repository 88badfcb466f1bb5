#!/usr/bin/env python3
"""Writes a clip with a depth map per frame from the built-in street scene: the car drives
from 8 m to 4 m and the held ticket drifts right, at any size. Each frame is one scene file
rasterized by `vsi scene` (colour PNG that records its angular size, depth EXR in metres).

    python3 bench/street_clip.py OUT_DIR [--frames 48] [--width 1280] [--height 720] [--vsi PATH]

writes OUT_DIR/in/%04d.png and OUT_DIR/depth/%04d.exr, frames numbered from 0.
"""
import argparse
import pathlib
import re
import subprocess

ROOT = pathlib.Path(__file__).resolve().parent.parent


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("out")
    ap.add_argument("--frames", type=int, default=48)
    ap.add_argument("--width", type=int, default=1280)
    ap.add_argument("--height", type=int, default=720)
    ap.add_argument("--vsi", default=str(ROOT / "target/release/vsi"))
    a = ap.parse_args()
    out = pathlib.Path(a.out)
    for sub in ("in", "depth", "scenes"):
        (out / sub).mkdir(parents=True, exist_ok=True)
    base = (ROOT / "scenes/street.toml").read_text()
    base = re.sub(r"^width = \d+", f"width = {a.width}", base, flags=re.M)
    base = re.sub(r"^height = \d+", f"height = {a.height}", base, flags=re.M)
    for f in range(a.frames):
        t = f / max(a.frames - 1, 1)
        car_z = 8.0 - 4.0 * t
        ticket_x = 0.085 + 0.05 * t
        text = base.replace("center_m = [1.6, -0.9, 8.0]", f"center_m = [1.6, -0.9, {car_z:.4f}]")
        text = text.replace("center_m = [0.085, -0.09, 0.5]", f"center_m = [{ticket_x:.4f}, -0.09, 0.5]")
        scene = out / "scenes" / f"{f:04d}.toml"
        # Textures named in the scene are found relative to its file: none are used here.
        scene.write_text(text)
        subprocess.run(
            [a.vsi, "scene", str(scene), "-o", str(out / "in" / f"{f:04d}.png"),
             "--depth-out", str(out / "depth" / f"{f:04d}.exr"), "--quiet"],
            check=True,
        )


if __name__ == "__main__":
    main()
