"""vsi's Python package against the CLI: the same render, the same PSF, the same eye numbers;
bad input raises ValueError; one Simulator computes its PSFs once for many frames.

Run by `cargo test` (tests/cli/cli_python.rs) with VSI_BIN set to the CLI it compares with;
without VSI_BIN the comparisons with the CLI are skipped.
"""

import json
import os
import subprocess
import threading
import time

import numpy as np
import pytest

import vsi

VSI_BIN = os.environ.get("VSI_BIN")
needs_cli = pytest.mark.skipif(not VSI_BIN, reason="VSI_BIN (the vsi binary) is not set")


def cli(*args):
    """Runs the vsi binary; its stdout."""
    done = subprocess.run([VSI_BIN, *map(str, args)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    return done.stdout


def scene(h=96, w=128):
    """A small picture with edges and colour, and a depth map with a near square on a far
    slope (metres)."""
    y, x = np.mgrid[0:h, 0:w]
    img = np.stack(
        [
            0.5 + 0.5 * np.sin(x / 5.0),
            ((x // 8 + y // 8) % 2).astype(float),
            np.clip(y / h, 0, 1),
        ],
        axis=-1,
    ).astype(np.float32)
    depth = (3.0 + 2.0 * y / h).astype(np.float32)
    depth[h // 4 : h // 2, w // 4 : w // 2] = 0.6
    return img, depth


@needs_cli
def test_render_equals_vsi_render(tmp_path):
    img, depth = scene()
    np.save(tmp_path / "img.npy", img)
    np.save(tmp_path / "depth.npy", depth)
    settings = dict(pupil_mm=4.0, fixate_m=1.0, age=40)
    cli(
        "render", "keratoconus", "--image", tmp_path / "img.npy", "--depth", tmp_path / "depth.npy",
        "--arcmin-per-px", 1.5, "--pupil-mm", 4, "--fixate-m", 1, "--age", 40,
        "--quiet", "-o", tmp_path / "out.npy",
    )
    want = np.load(tmp_path / "out.npy")
    sim = vsi.Simulator(vsi.Eye.preset("keratoconus"), **settings)
    got = sim.render(img, depth, arcmin_per_px=1.5)
    assert got.dtype == np.float32 and got.shape == img.shape
    assert np.abs(got - want).max() <= 1e-6


@needs_cli
def test_uint8_is_srgb_as_the_cli_reads_it(tmp_path):
    img, _ = scene(64, 80)
    codes = (img * 255).round().astype(np.uint8)
    np.save(tmp_path / "img.npy", codes)
    cli(
        "render", "myopia", "--image", tmp_path / "img.npy", "--distance-m", 2,
        "--fov-deg", 2, "--mono", "--correct", "sphcyl", "--quiet", "-o", tmp_path / "out.npy",
    )
    want = np.load(tmp_path / "out.npy")
    sim = vsi.Simulator(vsi.Eye.preset("myopia"), mono=True, correct="sphcyl")
    got = sim.render(codes, 2.0, fov_deg=2)
    assert np.abs(got - want).max() <= 1e-6


@needs_cli
@pytest.mark.parametrize("rgb", [False, True])
def test_psf_equals_vsi_psf_npy(tmp_path, rgb):
    args = [
        "psf", "normal", "--arcmin-per-px", 0.5, "--size", 63, "--object-D", 1.5,
        "--pupil-mm", 5, "-o", tmp_path / "psf.npy",
    ]
    cli(*(args + (["--rgb"] if rgb else [])))
    want = np.load(tmp_path / "psf.npy")
    got = vsi.Eye.preset("normal").psf(arcmin_per_px=0.5, size=63, object_D=1.5, pupil_mm=5, rgb=rgb)
    assert got.shape == want.shape and got.dtype == np.float64
    assert np.abs(got - want).max() <= 1e-12


@needs_cli
def test_refraction_and_rms_equal_vsi_eye_info():
    info = json.loads(cli("eye", "info", "keratoconus", "--pupil-mm", 4, "--json"))
    eye = vsi.Eye.preset("keratoconus")
    rx = eye.refraction(pupil_mm=4)
    for key in ["M_D", "J0_D", "J45_D", "sphere_D", "cylinder_D", "axis_deg"]:
        assert rx[key] == pytest.approx(info[key], abs=1e-12), key
    for key in ["sphere_D", "cylinder_D", "axis_deg"]:
        assert rx["at_555nm"][key] == pytest.approx(info["refraction_at_555nm"][key], abs=1e-12)
    assert eye.rms(pupil_mm=4) == pytest.approx(info["rms_um"], abs=1e-12)
    assert eye.rms(pupil_mm=4, higher_order=True) == pytest.approx(info["rms_higher_order_um"], abs=1e-12)


@needs_cli
def test_fit_slopes_equals_vsi_eye_fit(tmp_path):
    # Slopes of a known eye on a square lenslet grid, as an aberrometer would report them.
    truth = vsi.Eye.preset("astigmatism")
    pitch = 0.4
    g = np.arange(-2.8, 2.81, pitch)
    x, y = [a.ravel() for a in np.meshgrid(g, g)]
    keep = np.hypot(x, y) < 2.9
    x, y = x[keep], y[keep]
    # Slopes of the defocus-and-astigmatism wavefront W = c3 Z(2,-2) + c4 Z(2,0) + c5 Z(2,2)
    # (um over a 6 mm pupil): dW/dx in um/mm = mrad.
    c = truth.coeffs_um
    r = truth.pupil_mm / 2
    u, v = x / r, y / r
    sx = (c[3] * 2 * np.sqrt(6) * v + c[4] * 4 * np.sqrt(3) * u + c[5] * 2 * np.sqrt(6) * u) / r
    sy = (c[3] * 2 * np.sqrt(6) * u + c[4] * 4 * np.sqrt(3) * v - c[5] * 2 * np.sqrt(6) * v) / r
    table = tmp_path / "slopes.csv"
    with open(table, "w") as f:
        f.write("x_mm,y_mm,slope_x,slope_y\n")
        for row in zip(x, y, sx, sy):
            f.write(",".join(repr(float(a)) for a in row) + "\n")
    cli("eye", "fit", table, "--pupil-mm", 6, "--order", 4, "--wavelength-nm", 555, "-o", tmp_path / "fit.json")
    want = vsi.Eye.load(tmp_path / "fit.json")
    got = vsi.Eye.fit_slopes(x, y, sx, sy, pupil_mm=6, order=4, wavelength_nm=555)
    assert np.abs(got.coeffs_um - want.coeffs_um).max() <= 1e-12
    assert np.abs(got.coeffs_um[3:6] - c[3:6]).max() < 1e-6


def test_zernike_orderings_and_files_agree(tmp_path):
    # Defocus is ANSI j = 4 and Noll j = 4 (counted from 1); 0.5 um either way.
    ansi = vsi.Eye.from_zernike([0, 0, 0, 0, 0.5], pupil_mm=5, wavelength_nm=555)
    noll = vsi.Eye.from_zernike([0, 0, 0, 0.5], pupil_mm=5, wavelength_nm=555, ordering="noll")
    assert np.allclose(ansi.coeffs_um[:5], noll.coeffs_um[:5])
    ansi.save(tmp_path / "eye.json")
    back = vsi.Eye.load(tmp_path / "eye.json")
    assert np.array_equal(back.coeffs_um, ansi.coeffs_um) and back.pupil_mm == 5
    table = tmp_path / "eye.csv"
    table.write_text("j,c_um\n4,0.5\n")
    csv = vsi.Eye.load(table, pupil_mm=5, wavelength_nm=555)
    assert csv.coeffs_um[4] == 0.5
    # -M = 4 sqrt(3) c4 / r^2: 0.5 um over a 2.5 mm radius is -0.554 D.
    assert ansi.refraction()["M_D"] == pytest.approx(-4 * np.sqrt(3) * 0.5 / 2.5**2)


def test_ten_frames_compute_the_psfs_once():
    img, depth = scene(48, 64)
    sim = vsi.Simulator(vsi.Eye.preset("normal"), pupil_mm=3, mono=True)
    assert sim.psfs_computed == 0
    sim.render(img, depth, arcmin_per_px=2)
    first = sim.psfs_computed
    assert first >= len(sim.planes_D(depth)) > 1
    rng = np.random.default_rng(7)
    for _ in range(9):
        frame = np.clip(img + rng.normal(0, 0.02, img.shape), 0, None).astype(np.float32)
        sim.render(frame, depth, arcmin_per_px=2)
    assert sim.psfs_computed == first


def test_the_gil_is_released_while_rendering():
    img, depth = scene(256, 320)
    sim = vsi.Simulator(vsi.Eye.preset("keratoconus"))
    done = threading.Event()
    ticks = 0

    def render():
        sim.render(img, depth, arcmin_per_px=1)
        done.set()

    t = threading.Thread(target=render)
    t.start()
    while not done.is_set():
        ticks += 1
        time.sleep(0.001)
    t.join()
    # Holding the GIL, the render would leave this loop no chance to run.
    assert ticks > 20


@pytest.mark.parametrize(
    "make, says",
    [
        (lambda: vsi.Eye.preset("keratoconis"), "keratoconus"),
        (lambda: vsi.Simulator(vsi.Eye.preset("normal"), pupil_mm=9), "pupil_mm = 9"),
        (lambda: vsi.Simulator(vsi.Eye.preset("normal"), accommodation_D=1, fixate_m=2), "not both"),
        (lambda: vsi.Simulator(vsi.Eye.preset("normal"), correct="rx"), "rx=("),
        (lambda: vsi.Simulator(vsi.Eye.preset("normal"), correct="glasses"), "glasses"),
        (lambda: vsi.Simulator(vsi.Eye.preset("normal"), correct="rx", rx=(-2, -1, 200)), "axis"),
        (lambda: vsi.Simulator(vsi.Eye.preset("normal"), rx=(-2, -1, 20)), 'correct="rx"'),
        (lambda: vsi.Eye.preset("normal").save("eye.toml"), ".json"),
        # A broadcast view claims 3.6e9 values: refused from its shape, never copied.
        (lambda: vsi.Simulator(vsi.Eye.preset("normal"), mono=True).planes_D(np.broadcast_to(2.0, (60000, 60000))), "pixels"),
        (lambda: vsi.Simulator(vsi.Eye.preset("normal"), straylight="cie"), "age"),
        (lambda: vsi.Simulator(vsi.Eye.preset("normal"), method="magic"), "magic"),
        (lambda: vsi.Eye.from_zernike([0, 0, 0, 0, float("nan")], 5, 555), "finite"),
        (lambda: vsi.Eye.from_zernike([0.1], 5, 555, ordering="zemax"), "zemax"),
        (lambda: vsi.Eye.from_zernike([0.1], 50, 555), "pupil"),
        (lambda: vsi.Eye.preset("normal").psf(arcmin_per_px=0.5, size=64), "odd"),
        (lambda: vsi.Eye.preset("normal").psf(arcmin_per_px=0.5, size=10**6), "size"),
        (lambda: vsi.Eye.preset("normal").rms(pupil_mm=7), "7"),
        (lambda: vsi.Eye.fit_slopes([0.0], [0.0, 1.0], [0.0], [0.0], pupil_mm=6), "y_mm"),
    ],
)
def test_bad_settings_raise_value_error(make, says):
    with pytest.raises(ValueError, match=None) as e:
        make()
    assert says in str(e.value), str(e.value)


@pytest.mark.parametrize(
    "image, depth, kw, says",
    [
        (np.full((8, 8, 3), np.nan, np.float32), 2.0, {}, "row 0, column 0"),
        (-np.ones((8, 8, 3), np.float32), 2.0, {}, "negative"),
        (np.ones((8, 8, 4), np.float32), 2.0, {}, "shape"),
        (np.ones((8, 8, 3), np.int32), 2.0, {}, "uint8"),
        ("picture.png", 2.0, {}, "numpy array"),
        (np.ones((8, 8, 3), np.float32), np.ones((4, 8)), {}, "4 px"),
        (np.ones((8, 8, 3), np.float32), np.broadcast_to(2.0, (60000, 60000)), {}, "60000 x 60000"),
        (np.ones((8, 8, 3), np.float32), 2.0, {"arcmin_per_px": None, "fov_deg": 179}, "fov_deg"),
        (np.ones((8, 8, 3), np.float32), -1.0, {}, "negative"),
        (np.ones((8, 8, 3), np.float32), 0.001, {}, "nearer"),
        (np.ones((8, 8, 3), np.float32), np.full((8, 8), np.nan), {}, "hole"),
        (np.ones((8, 8, 3), np.float32), 2.0, {"arcmin_per_px": None}, "angular size"),
        (np.ones((8, 8, 3), np.float32), 2.0, {"fov_deg": 10}, "not both"),
        (np.ones((8, 8, 3), np.float32), 2.0, {"arcmin_per_px": 1e6}, "arcmin"),
    ],
)
def test_bad_pictures_raise_value_error(image, depth, kw, says):
    sim = vsi.Simulator(vsi.Eye.preset("normal"), mono=True)
    args = {"arcmin_per_px": 1.0, **kw}
    args = {k: v for k, v in args.items() if v is not None}
    with pytest.raises(ValueError) as e:
        sim.render(image, depth, **args)
    assert says in str(e.value), str(e.value)


def test_numbers_of_any_kind_are_a_flat_depth():
    sim = vsi.Simulator(vsi.Eye.preset("normal"), mono=True)
    for d in [2, 2.0, np.float32(2), np.float64(2), np.array(2.0)]:
        assert sim.planes_D(d) == sim.planes_D(2.0), repr(d)


def test_holes_are_filled_when_asked():
    img, depth = scene(32, 40)
    depth = depth.copy()
    depth[3, 4] = np.nan
    sim = vsi.Simulator(vsi.Eye.preset("normal"), mono=True)
    out = sim.render(img, depth, arcmin_per_px=1, fill_holes=True)
    assert np.isfinite(out).all()


def test_a_missing_eye_file_is_file_not_found(tmp_path):
    with pytest.raises(FileNotFoundError):
        vsi.Eye.load(tmp_path / "nobody.json")
    bad = tmp_path / "bad.json"
    bad.write_text('{"name": "x", "pupil_diameter_mm": NaN}')
    with pytest.raises(ValueError):
        vsi.Eye.load(bad)
