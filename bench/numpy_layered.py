#!/usr/bin/env python3
"""The numpy baseline of vsi's layered render, written as a user of numpy and scipy would.

The same steps as `vsi render` (docs/rendering.md), and nothing clever:

1. load the linear RGB image (H x W x 3 float) and its depth map (H x W, diopters);
2. depth planes at the multiples of the plane spacing that vsi reports in its sidecar, from the
   farthest depth to the nearest, empty planes skipped;
3. each plane's PSF (one, or R, G, B) from `vsi psf`, so both renders blur with the same PSFs;
4. each pixel split linearly in diopters between its two nearest planes;
5. each plane's layer (premultiplied colour and coverage) convolved with that plane's PSF by
   `scipy.signal.fftconvolve(..., mode='same')`, one call per colour channel and coverage;
6. layers composited far to near with "over", then colour divided by coverage;
7. the result written as linear float .npy, and compared with vsi's linear output (PSNR).

Only steps 4 to 6 are timed. Loading, the PSFs (computed by vsi before the clock starts) and
writing are free for numpy, while vsi's time is its whole process: the comparison so favours
numpy.

Where this differs from vsi, so that numpy does less work (ratio conservative) and PSNR is
not expected to be infinite:

- a pixel's two shares go to two layers (one per plane), as a user would split it; vsi keeps
  both shares in the far plane's layer and blurs each with its plane's PSF, which is twice the
  convolutions that this baseline does;
- no hidden-part fill behind nearer layers, no occluding-edge matting, no reduced-resolution
  layers (vsi convolves wide, smooth PSFs at a reduced resolution by default);
- each layer is convolved over its bounding box plus the PSF's reach, not the whole frame
  (`--whole-frame` for that), and scipy's FFTs get every core (`scipy.fft.set_workers`).

The scene is extended beyond the frame by edge replication, as vsi does, so the frame's edges
are not darkened by the zeros fftconvolve pads with.
"""

import argparse
import concurrent.futures
import json
import os
import subprocess
import sys
import time

import numpy as np
from scipy import fft as sp_fft
from scipy.signal import fftconvolve

# A depth within this fraction of a spacing of a grid plane is on it, so that f32 rounding in
# the depth map adds no plane that holds nothing (the same tolerance as vsi's plan_planes).
ON_PLANE = 1e-6
# Two plane lists agree when every plane is within this many diopters of the other's.
PLANE_TOLERANCE_D = 1e-9
# PSNR is of linear light against a peak of 1 (white in the scene's linear RGB).
PSNR_PEAK = 1.0


def plan_planes(depth, spacing_d):
    """Planes at the multiples of `spacing_d` bracketing the depths, those some pixel uses."""
    lo, hi = float(depth.min()), float(depth.max())
    if lo == hi:
        return np.array([lo])
    k0 = np.floor(lo / spacing_d + ON_PLANE)
    k1 = max(np.ceil(hi / spacing_d - ON_PLANE), k0)
    grid = (k0 + np.arange(int(k1 - k0) + 1)) * spacing_d
    far, t = split(depth, grid)
    used = np.zeros(len(grid), bool)
    used[np.unique(far)] = True
    used[np.unique(far[t > 0]) + 1] = True
    return grid[used]


def split(depth, planes):
    """Each pixel's far plane index and its weight t on the next nearer plane (linear in D)."""
    d = depth.astype(np.float64)
    far = np.clip(np.searchsorted(planes, d, side="right") - 1, 0, len(planes) - 1)
    has_next = far + 1 < len(planes)
    near = np.where(has_next, far + 1, far)
    gap = planes[near] - planes[far]
    t = np.where(has_next & (d > planes[far]), (d - planes[far]) / np.where(gap > 0, gap, 1), 0)
    return far, t


def fetch_psfs(vsi, eye, report, arcmin, planes, sizes, psf_dir):
    """Each plane's PSF (size x size x channels, float32) from `vsi psf`, with the settings of
    vsi's own render (pupil, accommodation, method, wavelengths) as its sidecar reports them."""
    os.makedirs(psf_dir, exist_ok=True)
    rgb = report["colour"] == "rgb"
    colour_flags = ["--rgb"] if rgb else ["--wavelength-nm", repr(report["channels"][0]["wavelength_nm"])]

    def one(item):
        i, (d, size) = item
        path = os.path.join(psf_dir, f"plane-{i:04d}-{d:.6f}D-{size}px.npy")
        if not os.path.exists(path):  # PSFs are not timed; reuse them across runs
            subprocess.run(
                [vsi, "psf", eye, "--arcmin-per-px", repr(arcmin), "--size", str(size),
                 "--object-D", repr(float(d)), "--accommodation-D", repr(report["accommodation_d"]),
                 "--pupil-mm", repr(report["pupil_mm"]), "--method", report["method_requested"],
                 *colour_flags, "-o", path],
                check=True, stdout=subprocess.DEVNULL)
        psf = np.load(path).astype(np.float32)
        return psf if psf.ndim == 3 else psf[:, :, None]

    with concurrent.futures.ThreadPoolExecutor(os.cpu_count()) as pool:
        return list(pool.map(one, enumerate(zip(planes, sizes))))


def layered_render(image, depth, planes, psfs, whole_frame=False):
    """The layered render: split, convolve each plane's layer, composite far to near."""
    h, w, _ = image.shape
    # Edge-replicate the scene by the widest PSF's reach, so the frame's edges blur as if
    # the scene went on; the result is cropped back at the end.
    pad = max(p.shape[0] for p in psfs) // 2
    img = np.pad(image, ((pad, pad), (pad, pad), (0, 0)), mode="edge")
    dep = np.pad(depth, pad, mode="edge")
    far, t = split(dep, planes)
    colour = np.zeros_like(img)
    coverage = np.zeros_like(img)
    for k, psf in enumerate(psfs):  # planes ascend in diopters: farthest first
        weight = np.where(far == k, 1 - t, 0) + np.where(far == k - 1, t, 0)
        weight = weight.astype(np.float32)
        rows, cols = np.nonzero(weight.any(axis=1))[0], np.nonzero(weight.any(axis=0))[0]
        if len(rows) == 0:
            continue
        if whole_frame:
            box = np.s_[:, :]
        else:  # the layer's bounding box plus the PSF's reach
            reach = psf.shape[0] // 2
            box = np.s_[max(rows[0] - reach, 0):rows[-1] + reach + 1,
                        max(cols[0] - reach, 0):cols[-1] + reach + 1]
        wk = weight[box]
        for c in range(3):
            kernel = psf[:, :, min(c, psf.shape[2] - 1)]  # a mono PSF serves all channels
            if c == 0 or psf.shape[2] > 1:  # coverage once per distinct PSF
                alpha = fftconvolve(wk, kernel, mode="same")
            premult = fftconvolve(img[box][:, :, c] * wk, kernel, mode="same")
            under = 1 - alpha
            colour[box][:, :, c] = premult + under * colour[box][:, :, c]
            coverage[box][:, :, c] = alpha + under * coverage[box][:, :, c]
    out = np.divide(colour, coverage, out=np.zeros_like(colour), where=coverage > 0)
    return out[pad:pad + h, pad:pad + w]


def psnr(a, b):
    mse = float(np.mean((a.astype(np.float64) - b.astype(np.float64)) ** 2))
    return float("inf") if mse == 0 else 10 * np.log10(PSNR_PEAK ** 2 / mse)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--vsi", required=True, help="the vsi binary (for its PSFs)")
    ap.add_argument("--eye", required=True, help="the eye vsi rendered")
    ap.add_argument("--image", required=True, help="H x W x 3 float .npy, linear RGB")
    ap.add_argument("--depth", required=True, help="H x W float .npy, diopters")
    ap.add_argument("--sidecar", required=True, help="OUT.json of vsi's render of this eye")
    ap.add_argument("--psf-dir", required=True, help="where the PSFs from vsi psf are kept")
    ap.add_argument("--reference", help="vsi's linear output (.npy) to compare with")
    ap.add_argument("--whole-frame", action="store_true", help="convolve every layer whole")
    ap.add_argument("--workers", type=int, default=os.cpu_count(), help="scipy.fft threads")
    ap.add_argument("-o", "--output", required=True, help="linear float32 .npy")
    ap.add_argument("--result", help="write the figures here as JSON")
    args = ap.parse_args()

    image = np.load(args.image).astype(np.float32)
    depth = np.load(args.depth).astype(np.float32)
    with open(args.sidecar) as f:
        sidecar = json.load(f)
    report = sidecar["eyes"][0]
    arcmin = sidecar["arcmin_per_px"]
    planes = plan_planes(depth, report["plane_spacing_d"])
    vsi_planes = np.array(report["planes_d"])
    same_planes = len(planes) == len(vsi_planes) and bool(
        np.all(np.abs(planes - vsi_planes) <= PLANE_TOLERANCE_D))
    if not same_planes:
        print(f"numpy_layered: {len(planes)} planes, vsi reports {len(vsi_planes)}; "
              "using vsi's", file=sys.stderr)
        planes = vsi_planes
    sizes = report["psf_sizes_px"]

    t0 = time.perf_counter()
    psfs = fetch_psfs(args.vsi, args.eye, report, arcmin, planes, sizes, args.psf_dir)
    seconds_psf = time.perf_counter() - t0

    with sp_fft.set_workers(args.workers):
        t0 = time.perf_counter()
        out = layered_render(image, depth, planes, psfs, args.whole_frame)
        seconds = time.perf_counter() - t0
    np.save(args.output, out.astype(np.float32))

    result = {
        "eye": args.eye, "colour": report["colour"], "planes": len(planes),
        "planes_match_vsi": same_planes, "whole_frame": args.whole_frame,
        "workers": args.workers, "seconds_layered": seconds, "seconds_psf_untimed": seconds_psf,
    }
    if args.reference:
        ref = np.load(args.reference)
        result["psnr_db"] = psnr(out, ref)
        result["max_abs_diff"] = float(np.max(np.abs(out - ref)))
    print(json.dumps(result))
    if args.result:
        with open(args.result, "w") as f:
            json.dump(result, f, indent=1)


if __name__ == "__main__":
    main()
