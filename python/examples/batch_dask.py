"""A batch: every eye of a list over every picture of a folder, mapped over Dask workers.

    pip install ./python "dask[distributed]"
    python python/examples/batch_dask.py photos/ out/

Each picture `NAME.npy` (float32 linear (H, W, 3), or uint8 sRGB) needs `NAME-depth.npy`
(metres, (H, W)). One task per eye renders all the pictures with one Simulator, so each
depth plane's PSFs are computed once per eye for all pictures of one sampling (same width at
this field of view), not once per picture; the GIL is released
while rendering, so threads of one worker render in parallel too.
"""

import pathlib
import sys

import numpy as np
from dask.distributed import Client

import vsi

EYES = [
    ("normal", dict(pupil_mm=4)),
    ("keratoconus", dict(pupil_mm=4, correct="sphcyl")),
    ("post-lasik", dict(pupil_mm=6)),
    ("presbyopic-lasik", dict(fixate_m=0.4, age=60)),
]
FOV_DEG = 40.0  # horizontal field of the photos


def render_all(eye_name, settings, pictures, out_dir):
    sim = vsi.Simulator(vsi.Eye.preset(eye_name), **settings)
    written = []
    for picture in pictures:
        picture = pathlib.Path(picture)
        image = np.load(picture)
        depth = np.load(picture.with_name(picture.stem + "-depth.npy"))
        seen = sim.render(image, depth, fov_deg=FOV_DEG)
        out = pathlib.Path(out_dir) / f"{picture.stem}-{eye_name}.npy"
        np.save(out, seen)
        written.append(str(out))
    return eye_name, sim.psfs_computed, written


if __name__ == "__main__":
    src, out_dir = pathlib.Path(sys.argv[1]), pathlib.Path(sys.argv[2])
    out_dir.mkdir(parents=True, exist_ok=True)
    pictures = sorted(str(p) for p in src.glob("*.npy") if not p.stem.endswith("-depth"))
    with Client() as client:
        futures = [client.submit(render_all, name, s, pictures, str(out_dir)) for name, s in EYES]
        for name, psfs, written in client.gather(futures):
            print(f"{name}: {len(written)} pictures, {psfs} PSFs computed")
