//! The demo's night row: the built-in night street (`scenes/night-street.toml`) as four eyes
//! see it, each picture written through one filmic tone map so that they compare.

use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

use anyhow::{Context, Result};
use optics::straylight::Straylight;
use render::{SimulateOptions, StraylightChoice};
use vsi_io::tonemap::{DisplayMap, Tonemap};

/// The night street, built in so that the demo needs no files.
const NIGHT_TOML: &str = include_str!("../../scenes/night-street.toml");
/// Exposure of the night pictures (stops): the lit road, about 1 cd/m2, is linear 0.01 at
/// the display white of 100 cd/m2; 2^6 lifts it to 0.64, a mid grey under the filmic curve,
/// as an eye adapted to the street sees it. The lamps stay far above white.
pub const NIGHT_EXPOSURE_EV: f64 = 6.0;
/// Age of the reference observer of the night row (years).
const REFERENCE_AGE_YEARS: f64 = 25.0;

/// One eye of the night row.
struct NightEye {
    key: &'static str,
    label: &'static str,
    preset: &'static str,
    pupil_mm: Option<f64>,
    /// `None`: the eye's own straylight (the cataract preset's); otherwise this.
    straylight: Option<StraylightChoice>,
}

/// The eyes: the post-LASIK eye at its day and its night pupil, the cataract eye with its
/// straylight, and an aberration-free young eye with the CIE straylight of its age.
fn eyes() -> Result<[NightEye; 4]> {
    let young = Straylight::cie(
        REFERENCE_AGE_YEARS,
        optics::straylight::DEFAULT_PIGMENTATION,
    )?;
    Ok([
        NightEye {
            key: "post-lasik-3mm",
            label: "Post-LASIK, 3 mm day pupil",
            preset: "post-lasik",
            pupil_mm: Some(3.0),
            straylight: Some(StraylightChoice::Off),
        },
        NightEye {
            key: "post-lasik-6mm",
            label: "Post-LASIK, 6 mm night pupil",
            preset: "post-lasik",
            pupil_mm: Some(6.0),
            straylight: Some(StraylightChoice::Off),
        },
        NightEye {
            key: "cataract",
            label: "Cataract, with its straylight (log s 1.25), 4 mm",
            preset: "cataract",
            pupil_mm: None,
            straylight: None,
        },
        NightEye {
            key: "young",
            label: "Aberration-free 25-year-old, CIE straylight of that age",
            preset: "ideal",
            pupil_mm: None,
            straylight: Some(StraylightChoice::Model(young)),
        },
    ])
}

/// Renders the night row into `dir` (`night.png` as drawn, `night-KEY.png` as seen) and
/// returns its HTML section.
pub fn night_row(dir: &Path) -> Result<String> {
    let t = Instant::now();
    let street = scene::parse(
        NIGHT_TOML,
        "night-street.toml (built in)",
        "night-street",
        Path::new("."),
        scene::DEFAULT_WHITE_CD_M2,
    )?;
    let img = scene::rasterize(&street);
    let (linear, depth) = img.pictures()?;
    let (w, h) = (street.view.width, street.view.height);
    let display = DisplayMap::new(Tonemap::Filmic, NIGHT_EXPOSURE_EV)?;
    super::output::write_interleaved(
        &dir.join("night.png"),
        w,
        h,
        &img.rgb,
        img.arcmin_per_px,
        display,
    )?;
    let mut figures = String::new();
    for e in eyes()? {
        let eye = optics::presets::preset(e.preset)
            .with_context(|| format!("preset {} is missing", e.preset))?
            .eye();
        let sim = render::Simulator::new(
            &eye,
            &SimulateOptions {
                pupil_mm: e.pupil_mm,
                straylight: e.straylight.unwrap_or_default(),
                ..SimulateOptions::default()
            },
        )
        .map_err(super::sim_args::flag_error)?;
        let seen = sim
            .render(&linear, &depth, &render::simulator::Silent)
            .map_err(super::sim_args::flag_error)?;
        super::output::write_rgb(
            &dir.join(format!("night-{}.png", e.key)),
            w,
            h,
            seen.image.channels(),
            img.arcmin_per_px,
            display,
        )?;
        let _ = writeln!(
            figures,
            r#"<figure><img src="night-{key}.png" width="{w}"><figcaption>{label} ({planes} planes)</figcaption></figure>"#,
            key = e.key,
            label = e.label,
            planes = seen.planes_d.len(),
        );
    }
    println!("{:<40} {:.1} s", "Night street", t.elapsed().as_secs_f64());
    Ok(format!(
        r#"<div class="eye"><h2>Night: lamps and headlights on a street</h2>
<p class="note">The night street of <code>scenes/night-street.toml</code> ({w} x {h} px over {fov}&deg;):
sky 0.01 cd/m<sup>2</sup>, road about 1 cd/m<sup>2</sup>, lamps and headlights 10<sup>4</sup> to
10<sup>5</sup> cd/m<sup>2</sup>. The same eye after LASIK shows larger halos at its 6 mm night pupil than at
its 3 mm day pupil (spherical aberration grows with the pupil); the cataract's straylight veils the
whole street around each light. Every picture goes through one filmic tone map at +{ev} EV
(<code>--tonemap filmic --exposure {ev}</code>), so they compare.</p>
<div class="pics"><figure><img src="night.png" width="{w}"><figcaption>As drawn</figcaption></figure>
{figures}</div></div>
"#,
        fov = street.view.fov_deg,
        ev = NIGHT_EXPOSURE_EV,
    ))
}
