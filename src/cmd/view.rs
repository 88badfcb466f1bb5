//! What every command that shows a picture to an eye shares: the flags that give the
//! picture's angular size, the eyes (one, or two side by side with `--compare`) resolved to
//! simulators, and depth maps checked against the distances vsi simulates.
//!
//! `vsi render`, `vsi video` and `vsi animate` flatten these into their arguments, so each
//! flag has one spelling and one meaning everywhere.

use std::path::Path;
use std::sync::Arc;

use anyhow::{anyhow, bail, Context, Result};
use clap::Args;
use optics::psf::options::{MAX_ARCMIN_PER_PX, MAX_VERGENCE_D};
use optics::psf::Method;
use raster::AngularSize;
use render::adapting::AdaptedPupil;
use render::{DepthMap, LinearImage, SimulateOptions, Simulator};
use vsi_io::depth_file::{read_depth, DepthOptions, DepthUnit};

use super::eye_source::{EyeSourceArgs, SideArg};
use super::sim_args::{flag_error, PupilArg, SimArgs};
use super::sim_cache::SimulatorCache;

/// Relative difference between a file's recorded angular size and a flag's beyond which vsi
/// warns (the flag wins).
const ANGULAR_DISAGREEMENT: f64 = 0.01;
/// Columns between the two pictures of a comparison.
const COMPARE_GAP_PX: usize = 8;

/// The picture's angular size: one of these, or what the file records.
#[derive(Debug, Clone, Args)]
pub struct AngularArgs {
    /// Horizontal field of view of the image in degrees (rectilinear lens): pixels are
    /// sampled at the angle they subtend at the image centre.
    #[arg(long, group = "angular", allow_negative_numbers = true)]
    pub fov_deg: Option<f64>,
    /// Angular size of one pixel in arcmin.
    #[arg(long, group = "angular", allow_negative_numbers = true)]
    pub arcmin_per_px: Option<f64>,
    /// Focal length in pixels of the camera that took the image.
    #[arg(long, group = "angular", allow_negative_numbers = true)]
    pub focal_px: Option<f64>,
    /// Focal length in mm of the camera that took the image, with --sensor-mm.
    #[arg(
        long,
        group = "angular",
        requires = "sensor_mm",
        allow_negative_numbers = true
    )]
    pub focal_mm: Option<f64>,
    /// Width of the camera's sensor in mm, with --focal-mm.
    #[arg(long, requires = "focal_mm", allow_negative_numbers = true)]
    pub sensor_mm: Option<f64>,
    /// Display pixel density (pixels per inch), with --viewing-distance-m.
    #[arg(
        long,
        group = "angular",
        requires = "viewing_distance_m",
        allow_negative_numbers = true
    )]
    pub display_ppi: Option<f64>,
    /// Viewing distance of the display in metres, with --display-ppi.
    #[arg(long, requires = "display_ppi", allow_negative_numbers = true)]
    pub viewing_distance_m: Option<f64>,
}

impl AngularArgs {
    /// The angular size the flags give, checked (`None`: the picture must say).
    pub fn angular(&self) -> Result<Option<AngularSize>> {
        let a = match (
            self.fov_deg,
            self.arcmin_per_px,
            self.focal_px,
            self.focal_mm.zip(self.sensor_mm),
            self.display_ppi.zip(self.viewing_distance_m),
        ) {
            (Some(f), ..) => AngularSize::FovDeg(f),
            (_, Some(a), ..) => AngularSize::ArcminPerPx(a),
            (_, _, Some(f), ..) => AngularSize::FocalPx(f),
            (_, _, _, Some((focal_mm, sensor_mm)), _) => AngularSize::FocalMm {
                focal_mm,
                sensor_mm,
            },
            (.., Some((ppi, viewing_distance_m))) => AngularSize::Display {
                ppi,
                viewing_distance_m,
            },
            _ => return Ok(None),
        };
        a.check()
            .map_err(|e| anyhow!("--{}: {e}", e.field.replace('_', "-")))?;
        Ok(Some(a))
    }
}

/// An angular size as the flags that give it spell it, for errors.
pub(super) fn flag_words(a: &AngularSize) -> String {
    match *a {
        AngularSize::ArcminPerPx(v) => format!("--arcmin-per-px {v}"),
        AngularSize::FovDeg(v) => format!("--fov-deg {v}"),
        AngularSize::FocalPx(v) => format!("--focal-px {v}"),
        AngularSize::FocalMm {
            focal_mm,
            sensor_mm,
        } => format!("--focal-mm {focal_mm} with --sensor-mm {sensor_mm}"),
        AngularSize::Focal35mm(v) => format!("a 35 mm equivalent focal length of {v} mm"),
        AngularSize::Display {
            ppi,
            viewing_distance_m,
        } => format!("--display-ppi {ppi} with --viewing-distance-m {viewing_distance_m}"),
    }
}

/// The arcmin per pixel of a `w x h` picture from `path`: the flag's angular size, else the
/// one the file records; refused beyond what vsi renders. A file that records another size
/// than the flag gets a warning (unless `quiet`).
pub fn picture_arcmin(
    flag: Option<AngularSize>,
    recorded: Option<AngularSize>,
    (w, h): (usize, usize),
    path: &Path,
    quiet: bool,
) -> Result<f64> {
    let angular = match flag.or(recorded) {
        Some(a) => a,
        None => bail!(
            "{}: the image does not say its angular size: give --fov-deg, --arcmin-per-px, --focal-px, --focal-mm with --sensor-mm, or --display-ppi with --viewing-distance-m",
            path.display()
        ),
    };
    let arcmin = angular
        .arcmin_per_px(w, h)
        .map_err(|e| anyhow!("{}: {e}", path.display()))?;
    let given = match flag {
        Some(a) => flag_words(&a),
        None => "the angular size the file records".to_string(),
    };
    if arcmin > MAX_ARCMIN_PER_PX {
        bail!(
            "{}: {given} makes a pixel {arcmin:.3} arcmin wide, more than the {MAX_ARCMIN_PER_PX} vsi renders ({w} x {h} px)",
            path.display()
        );
    }
    if let (Some(_), Some(AngularSize::ArcminPerPx(r))) = (flag, recorded) {
        // Both said: the flag wins, but a file that disagrees deserves a word.
        if (r - arcmin).abs() > ANGULAR_DISAGREEMENT * r && !quiet {
            eprintln!(
                "vsi: warning: {} records {r:.4} arcmin per pixel; using the flag's {arcmin:.4}",
                path.display()
            );
        }
    }
    Ok(arcmin)
}

/// A second eye beside the first.
#[derive(Debug, Clone, Args)]
pub struct CompareArgs {
    /// A second eye rendered beside the first (before / after).
    #[arg(long)]
    pub compare: Option<String>,
    /// The --compare eye's side, as --side is the first eye's.
    #[arg(long, value_enum, value_name = "OD|OS", requires = "compare")]
    pub compare_side: Option<SideArg>,
    /// The --compare eye's coefficients are mirrored, as --mirrored-x says of the first eye's.
    #[arg(long, requires = "compare")]
    pub compare_mirrored_x: bool,
    /// Labels of the two sides of --compare, "LEFT,RIGHT" [default: the eyes' names], drawn
    /// above the pictures in a built-in font (A-Z, 0-9 and punctuation, upper case; other
    /// characters as spaces) and cut to the picture's width.
    #[arg(long, requires = "compare")]
    pub labels: Option<String>,
}

/// The eyes of a command, each resolved with its options to a simulator, and their labels.
pub struct Eyes {
    /// One simulator per eye: the first, then the --compare eye.
    pub simulators: Vec<Arc<Simulator>>,
    /// Their labels (names, or --labels).
    pub labels: Vec<String>,
    /// Each eye's options and whether its pupil waits for the picture's light.
    options: Vec<(SimulateOptions, bool)>,
    /// The pupils the picture's light set, for the eyes with `--pupil-mm auto`.
    pub adapted: Vec<Option<AdaptedPupil>>,
}

impl Eyes {
    /// Resolves `eye` (and `compare.compare`) with `source`'s reading flags and `sim`'s
    /// options, every check made before any picture is read.
    pub fn resolve(
        eye: &str,
        source: &EyeSourceArgs,
        compare: &CompareArgs,
        sim: &SimArgs,
    ) -> Result<Eyes> {
        Eyes::resolve_with(eye, source, compare, sim, None)
    }

    /// [`Eyes::resolve`], taking each simulator from `cache` when it holds one of the same
    /// eye and options (a server's renders share their PSFs this way).
    pub fn resolve_with(
        eye: &str,
        source: &EyeSourceArgs,
        compare: &CompareArgs,
        sim: &SimArgs,
        cache: Option<&SimulatorCache>,
    ) -> Result<Eyes> {
        let specs: Vec<&str> = std::iter::once(eye)
            .chain(compare.compare.as_deref())
            .collect();
        let options = sim.options(specs.len(), Method::Auto)?;
        sim.memory_limit()?;
        // --side and --mirrored-x describe the first eye, --compare-side and
        // --compare-mirrored-x the second; the CSV flags describe the format of both.
        let compare_source = EyeSourceArgs {
            side: compare.compare_side,
            mirrored_x: compare.compare_mirrored_x,
            ..source.clone()
        };
        let mut simulators = Vec::new();
        for (i, (spec, opts)) in specs.iter().zip(&options).enumerate() {
            let source = if i == 0 { source } else { &compare_source };
            let eye = source
                .resolve(spec)
                .with_context(|| format!("eye {spec:?}"))?;
            let sim = match cache {
                Some(c) => c.get(&eye, opts),
                None => Simulator::new(&eye, opts).map(Arc::new),
            };
            simulators.push(
                sim.map_err(flag_error)
                    .with_context(|| format!("eye {spec:?}"))?,
            );
        }
        let labels = match &compare.labels {
            // A corrected side says how, so that "before" and "after" of one eye differ.
            None => simulators
                .iter()
                .map(|s| {
                    let o = s.optics();
                    match o.correction.correction {
                        optics::correction::Correction::None => o.eye.clone(),
                        ref c => format!("{} {}", o.eye, c.name()),
                    }
                })
                .collect(),
            Some(text) => {
                let l: Vec<String> = text.split(',').map(|s| s.trim().to_string()).collect();
                if l.len() != 2 {
                    bail!("--labels takes two labels, \"LEFT,RIGHT\", got {text:?}");
                }
                l
            }
        };
        let auto = sim.pupils(specs.len())?;
        let options = options
            .into_iter()
            .zip(auto)
            .map(|(o, p)| (o, p == PupilArg::Auto))
            .collect();
        Ok(Eyes {
            adapted: vec![None; simulators.len()],
            simulators,
            labels,
            options,
        })
    }

    /// Sets the pupil of each eye with `--pupil-mm auto` from the light of `picture` (the
    /// first frame of a clip), warning (unless `quiet`) where the eye's measured pupil is
    /// smaller than the one that light would open.
    pub fn adapt(&mut self, picture: &LinearImage, sim: &SimArgs, quiet: bool) -> Result<()> {
        let ages = sim.ages(self.simulators.len())?;
        for (i, (opts, auto)) in self.options.iter().enumerate() {
            if !auto {
                continue;
            }
            let eye = self.simulators[i].eye().clone();
            let p = super::light::pupil_from_light(&eye, &sim.light, ages[i], picture, quiet)?;
            let opts = SimulateOptions {
                pupil_mm: Some(p.pupil_mm),
                ..opts.clone()
            };
            self.simulators[i] = Arc::new(
                Simulator::new(&eye, &opts)
                    .map_err(flag_error)
                    .with_context(|| format!("eye {:?}", eye.name))?,
            );
            self.adapted[i] = Some(p);
        }
        Ok(())
    }

    /// Whether any eye's pupil waits for the picture's light.
    pub fn needs_light(&self) -> bool {
        self.options.iter().any(|(_, auto)| *auto)
    }

    /// The prefix of eye `i`'s progress bar: its label when there are two.
    pub fn bar_label(&self, i: usize) -> String {
        if self.simulators.len() > 1 {
            format!("{}: ", self.labels[i])
        } else {
            String::new()
        }
    }
}

/// The pictures of one or two eyes as one: the picture itself, or the two side by side under
/// their labels.
pub fn join_sides(mut pictures: Vec<LinearImage>, labels: &[String]) -> Result<LinearImage> {
    if pictures.len() == 2 {
        return Ok(render::label::labelled_row(
            &[
                (&pictures[0], labels[0].as_str()),
                (&pictures[1], labels[1].as_str()),
            ],
            COMPARE_GAP_PX,
        )?);
    }
    Ok(pictures.pop().expect("one picture"))
}

/// The dioptric distance of a flat scene `m` metres away, checked (`--distance-m`).
pub fn flat_diopters(m: f64) -> Result<f64> {
    distance_d("--distance-m", m)
}

/// The vergence (diopters) of a distance `m` metres that `flag` gave, checked: positive or
/// infinite, and no nearer than the 1 cm vsi simulates.
pub fn distance_d(flag: &str, m: f64) -> Result<f64> {
    if m.is_nan() || m <= 0.0 {
        bail!("{flag} must be a positive distance in metres (or inf), got {m}");
    }
    let d = if m.is_infinite() { 0.0 } else { 1.0 / m };
    if d > MAX_VERGENCE_D {
        bail!(
            "{flag} {m} is nearer than the {} m vsi simulates",
            1.0 / MAX_VERGENCE_D
        );
    }
    Ok(d)
}

/// How a command reads depth: the depth map's unit, scale and hole filling, or a flat scene.
#[derive(Debug, Clone, Args)]
pub struct DepthFlags {
    /// Unit of the depth maps' values.
    #[arg(long, default_value = "m", value_parser = ["m", "mm", "diopters"])]
    pub depth_unit: String,
    /// Factor applied to every depth value before its unit.
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    pub depth_scale: f64,
    /// Fill depth holes (0 in integer formats, NaN in float) from the nearest valid depths.
    #[arg(long)]
    pub fill_holes: bool,
    /// A flat scene at this distance in metres (an eye chart on a wall); `inf` for infinity.
    #[arg(long, allow_negative_numbers = true)]
    pub distance_m: Option<f64>,
}

impl DepthFlags {
    /// The depth reading these flags give, checked: a flat scene takes no map options.
    pub fn reading(&self, quiet: bool) -> Result<DepthReading> {
        if let Some(m) = self.distance_m {
            flat_diopters(m)?;
            if self.depth_scale != 1.0 || self.fill_holes || self.depth_unit != "m" {
                bail!("--depth-unit, --depth-scale and --fill-holes are for depth maps, not a flat scene at --distance-m {m}");
            }
        }
        DepthReading::new(&self.depth_unit, self.depth_scale, self.fill_holes, quiet)
    }

    /// The depth in words for a sidecar: the map (or maps) and its unit, or the flat scene.
    pub fn describe(&self, map: Option<&str>) -> String {
        match (map, self.distance_m) {
            (Some(m), _) => format!("{m} ({}, scale {})", self.depth_unit, self.depth_scale),
            (None, Some(d)) => format!("flat at {d} m"),
            (None, None) => String::new(),
        }
    }
}

/// How depth maps are read: their unit, scale and hole filling, as the flags spell them.
#[derive(Debug, Clone)]
pub struct DepthReading {
    /// `--depth-unit` as typed.
    pub unit_text: String,
    /// Its parsed value.
    pub unit: DepthUnit,
    /// `--depth-scale`.
    pub scale: f64,
    /// `--fill-holes`.
    pub fill_holes: bool,
    /// No notes on stderr.
    pub quiet: bool,
}

impl DepthReading {
    /// The reading that the flags give.
    pub fn new(unit_text: &str, scale: f64, fill_holes: bool, quiet: bool) -> Result<Self> {
        // Checked with the other flags, before any file is read.
        if !(scale.is_finite() && scale > 0.0) {
            bail!("--depth-scale {scale}: must be a positive, finite factor");
        }
        Ok(DepthReading {
            unit_text: unit_text.to_string(),
            unit: unit_text.parse().map_err(anyhow::Error::msg)?,
            scale,
            fill_holes,
            quiet,
        })
    }

    /// The depth map in `path`, of a `w x h` picture, in diopters, checked: nearer than the
    /// 1 cm vsi simulates is most likely a unit mistake, and the message says which flags to
    /// look at.
    pub fn read(&self, path: &Path, w: usize, h: usize) -> Result<DepthMap> {
        let read = read_depth(
            path,
            &DepthOptions {
                unit: self.unit,
                scale: self.scale,
                fill_holes: self.fill_holes,
                expected_size: Some((w, h)),
            },
        )?;
        let d = read.depth;
        if let Some(i) = d.diopters().iter().position(|&v| v as f64 > MAX_VERGENCE_D) {
            bail!(
                "{}: depth at row {}, column {} is {:.4} m ({:.1} D), nearer than the {} m vsi simulates; check --depth-unit ({}) and --depth-scale ({})",
                path.display(),
                i / w,
                i % w,
                1.0 / d.diopters()[i],
                d.diopters()[i],
                1.0 / MAX_VERGENCE_D,
                self.unit_text,
                self.scale
            );
        }
        if read.holes_filled > 0 && !self.quiet {
            eprintln!(
                "vsi: {}: filled {} depth holes from the nearest valid depths",
                path.display(),
                read.holes_filled
            );
        }
        Ok(d)
    }
}
