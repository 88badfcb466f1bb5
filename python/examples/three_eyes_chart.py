"""What three eyes see of an eye chart at 6 m, side by side (notebook style).

    pip install ./python matplotlib
    vsi chart --kind etdrs --distance-m 6 --arcmin-per-px 0.5 -o chart.png   # the chart
    python python/examples/three_eyes_chart.py chart.png

The chart's depth is one distance, so a number serves as the depth map.
"""

import sys

import matplotlib.pyplot as plt
import numpy as np

import vsi

ARCMIN_PER_PX = 0.5  # as the chart was drawn
DISTANCE_M = 6.0


def srgb(linear):
    """Linear light to sRGB for display (clipped at white)."""
    v = np.clip(linear, 0, 1)
    return np.where(v <= 0.0031308, 12.92 * v, 1.055 * v ** (1 / 2.4) - 0.055)


def read_png(path):
    image = plt.imread(path)  # floats 0..1 of the sRGB codes
    codes = (image[..., :3] * 255).round().astype(np.uint8)
    return codes  # uint8 is taken as sRGB by vsi


chart = read_png(sys.argv[1] if len(sys.argv) > 1 else "chart.png")
eyes = [
    ("normal, 3 mm pupil", vsi.Simulator(vsi.Eye.preset("normal"), pupil_mm=3, fixate_m=DISTANCE_M)),
    ("myopia -2 D", vsi.Simulator(vsi.Eye.preset("myopia"), pupil_mm=4)),
    ("keratoconus, best glasses", vsi.Simulator(vsi.Eye.preset("keratoconus"), pupil_mm=4, correct="sphcyl")),
]
fig, axes = plt.subplots(1, len(eyes), figsize=(5 * len(eyes), 5))
for ax, (label, sim) in zip(axes, eyes):
    seen = sim.render(chart, DISTANCE_M, arcmin_per_px=ARCMIN_PER_PX)
    ax.imshow(srgb(seen))
    ax.set_title(f"{label}\n{sim.optics['pupil_mm']:.1f} mm pupil")
    ax.axis("off")
fig.tight_layout()
fig.savefig("three_eyes.png", dpi=100)
print("wrote three_eyes.png")
