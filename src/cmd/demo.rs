//! `vsi demo`: everything vsi does, on built-in data, as a gallery that opens in a browser.
//!
//! It draws an ETDRS chart at 6 m and rasterizes the built-in street scene (depth 0.5 m to the
//! sky), then for each demo eye computes its PSF at the chart's distance and renders both
//! images as that eye sees them (layered method, automatic PSF method), and writes
//! `index.html` with the eye's pupil, RMS and refraction beside its pictures. No input files:
//! the eyes are presets and the scene is compiled in.

use anyhow::{Context, Result};
use optics::psf::{compute_psf, Grid, Method, PsfOptions};
use optics::refraction::{PowerVector, RefractionMethod};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The street scene, compiled in so the demo needs no files.
const STREET_TOML: &str = include_str!("../../scenes/street.toml");
/// Chart sampling and distance.
const CHART_ARCMIN_PER_PX: f64 = 1.0;
const CHART_DISTANCE_M: f64 = 6.0;
const CHART_LINES: &str = "1.0:-0.2";
const CHART_SEED: u64 = 2026;
/// PSF picture: side in pixels and sampling (that of the chart).
const PSF_SIZE: usize = 121;
/// Scale of the contact sheet's chart thumbnails (output pixels per chart pixel, 1/n).
const CONTACT_REDUCE: usize = 3;
/// The focus-pull animation: a presbyope (amplitude 0.5 D at 60) looks from the
/// end of the street to the ticket in their hand; focus reaches 2 m and stops there.
const PULL_PRESET: &str = "normal";
const PULL_AGE_YEARS: f64 = 60.0;
const PULL_TO_M: f64 = 0.5;
const PULL_FPS: f64 = 8.0;
const PULL_MOVING_FRAMES: usize = 12;
const PULL_HOLD_FRAMES: usize = 4;

/// Write the demo gallery: charts and a street scene seen by several eyes, with their PSFs.
#[derive(Debug, clap::Args)]
pub struct DemoArgs {
    /// Output folder (created if missing).
    #[arg(short = 'o', long, default_value = "demo-out")]
    pub output: PathBuf,
}

/// One eye of the demo.
struct DemoEye {
    /// File-name stem.
    key: &'static str,
    /// Heading in the gallery.
    label: &'static str,
    /// Preset name.
    preset: &'static str,
    /// Pupil diameter (mm), `None` for the measured one.
    pupil_mm: Option<f64>,
}

const EYES: [DemoEye; 7] = [
    DemoEye {
        key: "ideal",
        label: "Aberration-free eye",
        preset: "ideal",
        pupil_mm: None,
    },
    DemoEye {
        key: "normal",
        label: "Normal population (mean of 200 eyes)",
        preset: "normal",
        pupil_mm: None,
    },
    DemoEye {
        key: "myopia",
        label: "Myopia, -2 D",
        preset: "myopia",
        pupil_mm: None,
    },
    DemoEye {
        key: "astigmatism",
        label: "Astigmatism",
        preset: "astigmatism",
        pupil_mm: None,
    },
    DemoEye {
        key: "keratoconus",
        label: "Keratoconus",
        preset: "keratoconus",
        pupil_mm: None,
    },
    DemoEye {
        key: "post-lasik-day",
        label: "Post-LASIK, day (3 mm pupil)",
        preset: "post-lasik",
        pupil_mm: Some(3.0),
    },
    DemoEye {
        key: "post-lasik-night",
        label: "Post-LASIK, night (6 mm pupil)",
        preset: "post-lasik",
        pupil_mm: Some(6.0),
    },
];

/// What the gallery says about one eye.
struct EyeRow {
    key: &'static str,
    label: &'static str,
    description: String,
    pupil_mm: f64,
    rms_um: f64,
    ho_rms_um: f64,
    refraction: String,
    chart_method: String,
    street_planes: usize,
    street_method: String,
    seconds: f64,
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// Runs `vsi demo`.
pub fn run(args: &DemoArgs) -> Result<()> {
    let start = Instant::now();
    let dir = &args.output;
    std::fs::create_dir_all(dir)
        .with_context(|| format!("cannot create {}", dir.display()))
        .map_err(|e| anyhow::Error::new(crate::exit::Failure(format!("{e:#}"))))?;
    // The gallery is replaced whole or not at all.
    let tx = vsi_io::atomic::begin();

    let mut spec = chart::ChartSpec::new(chart::ChartKind::Etdrs, CHART_ARCMIN_PER_PX);
    spec.distance_m = CHART_DISTANCE_M;
    spec.lines = Some(chart::layout::parse_lines(CHART_LINES)?);
    spec.seed = CHART_SEED;
    let drawn = chart::draw(&spec)?;
    let (cw, ch) = (drawn.width(), drawn.height());
    super::output::write_gray(
        &dir.join("chart.png"),
        cw,
        ch,
        drawn.luminance(),
        CHART_ARCMIN_PER_PX,
        vsi_io::tonemap::DisplayMap::default(),
    )?;
    let (chart_image, chart_depth) = super::chart::chart_image(&drawn)?;

    let street = scene::parse(
        STREET_TOML,
        "street.toml (built in)",
        "street",
        Path::new("."),
        scene::DEFAULT_WHITE_CD_M2,
    )?;
    let street_img = scene::rasterize(&street);
    let (street_linear, street_depth) = street_img.pictures()?;
    let (sw, sh) = (street.view.width, street.view.height);
    super::output::write_interleaved(
        &dir.join("street.png"),
        sw,
        sh,
        &street_img.rgb,
        street_img.arcmin_per_px,
        vsi_io::tonemap::DisplayMap::default(),
    )?;
    super::output::write_depth(&dir.join("street-depth.exr"), sw, sh, &street_img.depth_m)?;

    let mut rows = Vec::new();
    let mut thumbs: Vec<[Vec<f32>; 3]> = Vec::new();
    for e in &EYES {
        let t = Instant::now();
        let eye = optics::presets::preset(e.preset)
            .with_context(|| format!("preset {} is missing", e.preset))?
            .eye();
        // One simulator per eye: the chart and the street share its resolved optics.
        let sim = render::Simulator::new(
            &eye,
            &render::SimulateOptions {
                pupil_mm: e.pupil_mm,
                ..Default::default()
            },
        )
        .map_err(super::sim_args::flag_error)?;
        let chart_sim = sim
            .render(&chart_image, &chart_depth, &render::simulator::Silent)
            .map_err(super::sim_args::flag_error)?;
        super::output::write_rgb(
            &dir.join(format!("chart-{}.png", e.key)),
            cw,
            ch,
            chart_sim.image.channels(),
            CHART_ARCMIN_PER_PX,
            vsi_io::tonemap::DisplayMap::default(),
        )?;
        let street_sim = sim
            .render(&street_linear, &street_depth, &render::simulator::Silent)
            .map_err(super::sim_args::flag_error)?;
        super::output::write_rgb(
            &dir.join(format!("street-{}.png", e.key)),
            sw,
            sh,
            street_sim.image.channels(),
            street_img.arcmin_per_px,
            vsi_io::tonemap::DisplayMap::default(),
        )?;

        // The PSF picture at the wavelength a one-channel render uses, not the measurement's.
        let opts = PsfOptions {
            method: Method::Auto,
            object_diopters: 1.0 / CHART_DISTANCE_M,
            pupil_mm: e.pupil_mm,
            wavelength_nm: Some(render::simulator::options::MONO_WAVELENGTH_NM),
            ..PsfOptions::default()
        };
        let psf = compute_psf(&eye, &opts, Grid::new(PSF_SIZE, CHART_ARCMIN_PER_PX)?)?;
        let peak = psf
            .psf
            .data()
            .iter()
            .cloned()
            .fold(0.0, f64::max)
            .max(f64::MIN_POSITIVE);
        let shown: Vec<f32> = psf.psf.data().iter().map(|v| (v / peak) as f32).collect();
        super::output::write_gray(
            &dir.join(format!("psf-{}.png", e.key)),
            PSF_SIZE,
            PSF_SIZE,
            &shown,
            CHART_ARCMIN_PER_PX,
            vsi_io::tonemap::DisplayMap::default(),
        )?;

        let w = match e.pupil_mm {
            Some(p) => {
                optics::pupil::rescale(&eye.wavefront, p, optics::pupil::Extrapolation::Refuse)?
            }
            None => eye.wavefront.clone(),
        };
        let rx = PowerVector::from_wavefront(&w, RefractionMethod::Zernike).to_sphero_cylinder();
        rows.push(EyeRow {
            key: e.key,
            label: e.label,
            description: optics::presets::preset(e.preset)
                .map(|p| p.description.to_string())
                .unwrap_or_default(),
            pupil_mm: w.pupil_diameter_mm(),
            rms_um: w.rms_um(),
            ho_rms_um: w.rms_higher_order_um(),
            // Adding 0.0 turns a -0.0 into +0.0 for printing.
            refraction: format!(
                "{:+.2} D sph {:+.2} D cyl x {:.0}",
                rx.sphere_d + 0.0,
                rx.cylinder_d + 0.0,
                rx.axis_deg + 0.0
            ),
            chart_method: chart_sim.method_summary(),
            street_planes: street_sim.planes_d.len(),
            street_method: street_sim.method_summary(),
            seconds: t.elapsed().as_secs_f64(),
        });
        thumbs.push(chart_sim.image.channels().clone());
        println!("{:<40} {:.1} s", e.label, t.elapsed().as_secs_f64());
    }

    let t = Instant::now();
    let pull_frames = focus_pull(dir, &street_linear, &street_depth)?;
    println!(
        "{:<40} {:.1} s",
        "Focus pull (animated PNG)",
        t.elapsed().as_secs_f64()
    );

    let (contact, cw2, ch2) = contact_sheet(&thumbs, cw, ch);
    super::output::write_rgb(
        &dir.join("contact.png"),
        cw2,
        ch2,
        &contact,
        (CONTACT_REDUCE as f64) * CHART_ARCMIN_PER_PX,
        vsi_io::tonemap::DisplayMap::default(),
    )?;
    let night = super::demo_night::night_row(dir)?;
    let html = index_html(&rows, &drawn, &street, pull_frames, &night);
    vsi_io::write_bytes_atomic(&dir.join("index.html"), html.as_bytes())
        .map_err(|e| anyhow::Error::new(crate::exit::Failure(e.to_string())))?;
    super::output::commit(tx)?;
    println!(
        "demo: {} eyes, {:.1} s -> {}",
        rows.len(),
        start.elapsed().as_secs_f64(),
        dir.join("index.html").display()
    );
    Ok(())
}

/// Writes `focus-pull.apng`: the street as a presbyope's focus moves from infinity to the
/// ticket ([`PULL_AGE_YEARS`]); returns its number of frames.
fn focus_pull(dir: &Path, image: &render::LinearImage, depth: &render::DepthMap) -> Result<usize> {
    let eye = optics::presets::preset(PULL_PRESET)
        .with_context(|| format!("preset {PULL_PRESET} is missing"))?
        .eye();
    let positions = super::animate::positions(super::animate::Ease::Smooth, PULL_MOVING_FRAMES);
    let steps = super::animate::focus_pull(
        &eye,
        &render::SimulateOptions::default(),
        (0.0, 1.0 / PULL_TO_M),
        Some(PULL_AGE_YEARS),
        &positions,
    )?;
    let frames = PULL_MOVING_FRAMES + 2 * PULL_HOLD_FRAMES;
    let output = vsi_io::video::VideoOutput::Apng(dir.join("focus-pull.apng"));
    let settings = vsi_io::video::EncodeSettings {
        fps: PULL_FPS,
        bitrate_bps: None,
        png_depth: vsi_io::image_file::PngDepth::Eight,
        display: vsi_io::tonemap::DisplayMap::default(),
    };
    let mut writer = vsi_io::video::VideoWriter::create(
        &output,
        image.width(),
        image.height(),
        frames,
        &settings,
    )?;
    super::animate::play(
        steps,
        image,
        depth,
        PULL_HOLD_FRAMES,
        &mut writer,
        &|| {},
        &std::sync::atomic::AtomicBool::new(false),
    )?;
    writer
        .finish()
        .map_err(|e| anyhow::Error::new(crate::exit::Failure(e.to_string())))?;
    Ok(frames)
}

/// The chart simulations side by side (first four, then the rest in a second row), reduced.
fn contact_sheet(thumbs: &[[Vec<f32>; 3]], w: usize, h: usize) -> ([Vec<f32>; 3], usize, usize) {
    const PER_ROW: usize = 4;
    const GAP: usize = 4;
    const BACKGROUND: f32 = 0.2;
    let (tw, th) = (w / CONTACT_REDUCE, h / CONTACT_REDUCE);
    let rows = thumbs.len().div_ceil(PER_ROW);
    let (sw, sh) = (
        PER_ROW * tw + (PER_ROW + 1) * GAP,
        rows * th + (rows + 1) * GAP,
    );
    let mut out: [Vec<f32>; 3] = std::array::from_fn(|_| vec![BACKGROUND; sw * sh]);
    for (k, t) in thumbs.iter().enumerate() {
        let (x0, y0) = (
            GAP + (k % PER_ROW) * (tw + GAP),
            GAP + (k / PER_ROW) * (th + GAP),
        );
        for (o, t) in out.iter_mut().zip(t) {
            for y in 0..th {
                for x in 0..tw {
                    let mut s = 0.0;
                    for dy in 0..CONTACT_REDUCE {
                        for dx in 0..CONTACT_REDUCE {
                            s += t[(y * CONTACT_REDUCE + dy) * w + x * CONTACT_REDUCE + dx];
                        }
                    }
                    o[(y0 + y) * sw + x0 + x] = s / (CONTACT_REDUCE * CONTACT_REDUCE) as f32;
                }
            }
        }
    }
    (out, sw, sh)
}

fn index_html(
    rows: &[EyeRow],
    drawn: &chart::Chart,
    street: &scene::Scene,
    pull_frames: usize,
    night: &str,
) -> String {
    let mut h = String::new();
    let _ = write!(
        h,
        r#"<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>vsi demo: what these eyes see</title>
<style>
body {{ font-family: system-ui, sans-serif; margin: 1.5em; background: #f4f4f2; color: #222; }}
h1 {{ font-size: 1.5em; }} h2 {{ font-size: 1.15em; margin: 0.2em 0; }}
.eye {{ background: #fff; border-radius: 6px; padding: 0.8em; margin: 1em 0; box-shadow: 0 1px 3px #0002; }}
.pics {{ display: flex; flex-wrap: wrap; gap: 0.8em; align-items: flex-start; }}
figure {{ margin: 0; }} figcaption {{ font-size: 0.8em; color: #555; }}
img {{ image-rendering: auto; border: 1px solid #ccc; }} img.psf {{ image-rendering: pixelated; width: 242px; background: #000; }}
table {{ border-collapse: collapse; font-size: 0.9em; }} td {{ padding: 0.1em 0.8em 0.1em 0; }}
.note {{ font-size: 0.85em; color: #555; max-width: 60em; }}
</style></head><body>
<h1>vsi demo: what these eyes see</h1>
<p class="note">Each row is one eye. The ETDRS chart is {cw} x {chh} px at {a:.2} arcmin per pixel, {d} m away
(a logMAR 0 letter is 5 arcmin: view the pictures at their pixel size from a distance where one pixel subtends
{a:.2} arcmin to see them at their true size). The street is {sw} x {sh} px over {fov}&deg; ({sa:.2} arcmin per pixel),
with depths from 0.5 m to the sky at infinity. Images are rendered by the layered method: depth planes spaced
1 arcmin / pupil diameter in diopters, PSFs by Fourier optics where affordable, else by rays (far from focus). The PSF is at the
chart's distance, {a:.2} arcmin per pixel, shown relative to its peak. Refraction is the Zernike (second-order)
sphero-cylinder over the pupil; RMS over the pupil used, piston excluded.</p>
<div class="pics"><figure><img src="chart.png" width="{cw}"><figcaption>The chart as drawn</figcaption></figure>
<figure><img src="street.png" width="{sw}"><figcaption>The street as drawn (depth in street-depth.exr)</figcaption></figure></div>
<div class="eye"><h2>Focus pull: a {age}-year-old looks from the street to the ticket in their hand</h2>
<p class="note">The normal-population eye, relaxed for the far end of the street, fixates nearer and nearer
until the ticket {to} m away ({pull} frames at {fps} frames per second, <code>vsi animate focus-pull</code>).
At {age} the amplitude of accommodation is {amp} D (Hofstetter's average, 18.5 - 0.3 x age): focus
reaches about {reach} m and stops there, so the sign and the pole sharpen while the ticket stays blurred.</p>
<figure><img src="focus-pull.apng" width="{sw}"><figcaption>Focus pull (animated PNG)</figcaption></figure></div>
"#,
        age = PULL_AGE_YEARS,
        to = PULL_TO_M,
        pull = pull_frames,
        fps = PULL_FPS,
        amp = render::accommodation::amplitude_d(PULL_AGE_YEARS),
        reach = 1.0 / render::accommodation::amplitude_d(PULL_AGE_YEARS),
        cw = drawn.width(),
        chh = drawn.height(),
        a = drawn.arcmin_per_px(),
        d = drawn.distance_m(),
        sw = street.view.width,
        sh = street.view.height,
        fov = street.view.fov_deg,
        sa = street.view.arcmin_per_px(),
    );
    for r in rows {
        let _ = write!(
            h,
            r#"<div class="eye"><h2>{label}</h2>
<table><tr><td>pupil</td><td>{pupil:.1} mm</td><td>RMS</td><td>{rms:.3} um</td><td>higher-order RMS</td><td>{ho:.3} um</td></tr>
<tr><td>refraction</td><td colspan="5">{rx}</td></tr>
<tr><td>PSFs</td><td colspan="5">chart: {cm}; street: {sm}, {planes} depth planes; {secs:.1} s</td></tr></table>
<p class="note">{desc}</p>
<div class="pics">
<figure><img class="psf" src="psf-{key}.png"><figcaption>PSF at {d} m</figcaption></figure>
<figure><img src="chart-{key}.png" width="{cw}"><figcaption>ETDRS chart at {d} m</figcaption></figure>
<figure><img src="street-{key}.png" width="{sw}"><figcaption>Street</figcaption></figure>
</div></div>
"#,
            label = escape(r.label),
            pupil = r.pupil_mm,
            rms = r.rms_um,
            ho = r.ho_rms_um,
            rx = escape(&r.refraction),
            cm = escape(&r.chart_method),
            sm = escape(&r.street_method),
            planes = r.street_planes,
            secs = r.seconds,
            desc = escape(&r.description),
            key = r.key,
            d = drawn.distance_m(),
            cw = drawn.width(),
            sw = street.view.width,
        );
    }
    h.push_str(night);
    h.push_str("<p class=\"note\">Made by <code>vsi demo</code>.</p></body></html>\n");
    h
}
