//! The optics options every rendering command shares (`vsi render`, `vsi chart --eye`,
//! `vsi scene --eye`), one spelling each, turned into the simulator's options before any file
//! is read; and the simulator's errors in the words of these flags.

use anyhow::{anyhow, bail, Result};
use clap::{Args, ValueEnum};
use optics::psf::options::{DEFAULT_RAYS, MAX_RAYS};
use optics::psf::Method;
use render::simulator::options::DEFAULT_AGE_YEARS;
use render::{Accommodation, SimulateError, SimulateOptions, Spectrum};

/// The PSF method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum MethodArg {
    /// Fourier optics while affordable, geometric beyond.
    Auto,
    /// Fourier optics (diffraction).
    Wave,
    /// Geometric ray histogram.
    Geometric,
}

impl From<MethodArg> for Method {
    fn from(m: MethodArg) -> Method {
        match m {
            MethodArg::Auto => Method::Auto,
            MethodArg::Wave => Method::Wave,
            MethodArg::Geometric => Method::Geometric,
        }
    }
}

/// How the eye looks: pupil, focus, wavelengths, PSF method, depth planes. Each flag needs
/// an eye (the argument `eye`: positional in `vsi render`, `--eye` elsewhere).
#[derive(Debug, Clone, Args)]
pub struct SimArgs {
    /// Pupil diameter in mm, or auto: the pupil the picture's light sets (Watson & Yellott
    /// 2012, from its mean luminance by --luminance, its angular area, --age and --eyes), at
    /// most the measured one [default: the eye's measured pupil; smaller is rescaled exactly,
    /// larger is refused]. With --compare, "A,B" gives each eye its own.
    #[arg(long, value_name = "MM", allow_hyphen_values = true, requires = "eye")]
    pub pupil_mm: Option<String>,
    /// Accommodation in diopters relative to the eye's measured state [default: 0, relaxed].
    /// With --compare, "A,B" gives each eye its own.
    #[arg(
        long = "accommodation-D",
        alias = "accommodation-d",
        value_name = "D",
        allow_hyphen_values = true,
        conflicts_with = "fixate_m",
        requires = "eye"
    )]
    pub accommodation_d: Option<String>,
    /// Distance in metres the eye fixates ("inf" allowed): it accommodates
    /// clamp(1/X + M, 0, amplitude), M its spherical equivalent at 555 nm, the amplitude
    /// 18.5 - 0.3 x age D (Hofstetter) for --age [default age: 20, 12.5 D].
    #[arg(long, value_name = "M", allow_hyphen_values = true, requires = "eye")]
    pub fixate_m: Option<String>,
    /// Age in years: the amplitude of accommodation (without --accommodation-D or
    /// --fixate-m the eye fixates infinity, and a hyperope accommodates what that age
    /// allows), the CIE straylight of --straylight cie, and the pupil of --pupil-mm auto.
    /// With --compare, "A,B" gives each eye its own.
    #[arg(
        long,
        value_name = "YEARS",
        allow_hyphen_values = true,
        requires = "eye"
    )]
    pub age: Option<String>,
    /// One PSF (at 555 nm, or --wavelength-nm) for all three colour channels, instead of one
    /// per display primary with its chromatic focus: faster, without colour fringes.
    #[arg(long, requires = "eye")]
    pub mono: bool,
    /// Colour: red, green and blue PSFs at the display primaries, each with its chromatic
    /// focus shift from the measurement wavelength (the default).
    #[arg(long, hide = true, conflicts_with_all = ["mono", "wavelength_nm"], requires = "eye")]
    pub rgb: bool,
    /// Wavelength of a one-channel render in nm (implies --mono).
    #[arg(
        long,
        value_name = "NM",
        allow_negative_numbers = true,
        requires = "eye"
    )]
    pub wavelength_nm: Option<f64>,
    /// PSF method [default: auto; geometric for vsi scene --compare-reference].
    #[arg(long, value_enum, alias = "psf-method", requires = "eye")]
    pub method: Option<MethodArg>,
    /// Rays per PSF for the geometric method (at most 2^25 = 33554432).
    #[arg(
        long,
        default_value_t = DEFAULT_RAYS as i64,
        requires = "eye",
        allow_negative_numbers = true
    )]
    pub rays: i64,
    /// Depth plane spacing in diopters [default: 1 arcmin / pupil, 0.0485 D at 6 mm].
    #[arg(
        long = "spacing-D",
        alias = "spacing-d",
        value_name = "D",
        allow_negative_numbers = true,
        requires = "eye"
    )]
    pub spacing_d: Option<f64>,
    /// Convolve every layer at full resolution (slower; for measurements that need sub-pixel
    /// positions).
    #[arg(long, requires = "eye")]
    pub exact: bool,
    /// Give each pixel of an occluding edge whole to its depth, instead of splitting it
    /// between the near and the far surface by their colours (boundary matting).
    #[arg(long, requires = "eye")]
    pub no_edge_matting: bool,
    /// Most memory the render may take, e.g. 8G or 512M [default: half the machine's memory];
    /// a picture that would need more is refused before rendering.
    #[arg(long, value_name = "SIZE", requires = "eye")]
    pub max_memory: Option<String>,
    /// Keep the wavefront's tilt (removed by default: it only shifts the picture).
    #[arg(long, requires = "eye")]
    pub keep_tilt: bool,
    #[command(flatten)]
    pub correct: super::correct_args::CorrectArgs,
    #[command(flatten)]
    pub light: super::light::LightArgs,
}

/// A `--pupil-mm` value of one eye.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PupilArg {
    /// The measured pupil.
    Measured,
    /// This diameter (mm).
    Mm(f64),
    /// The pupil the picture's light sets.
    Auto,
}

/// `text` with its auto values as the 0 that stands in for them.
fn numbers_text(text: &str, auto: &[bool]) -> String {
    text.split(',')
        .zip(auto)
        .map(|(v, &a)| if a { "0" } else { v })
        .collect::<Vec<_>>()
        .join(",")
}

/// `"A"` or `"A,B"` as one value per side (one value serves every side).
fn per_side(flag: &str, text: &Option<String>, sides: usize) -> Result<Vec<Option<f64>>> {
    let Some(text) = text else {
        return Ok(vec![None; sides]);
    };
    let values: Vec<f64> = text
        .split(',')
        .map(|v| {
            let v = v.trim();
            v.parse::<f64>()
                .map_err(|_| anyhow!("{flag} {text:?}: {v:?} is not a number"))
        })
        .collect::<Result<_>>()?;
    match values.len() {
        1 => Ok(vec![Some(values[0]); sides]),
        n if n == sides => Ok(values.into_iter().map(Some).collect()),
        n if sides == 1 => bail!("{flag} takes one value here, got {n} ({text:?})"),
        n => bail!("{flag} takes one value or one per eye ({sides}), got {n} ({text:?})"),
    }
}

impl SimArgs {
    /// Each eye's `--pupil-mm`: measured, a diameter, or auto.
    pub fn pupils(&self, sides: usize) -> Result<Vec<PupilArg>> {
        let Some(text) = &self.pupil_mm else {
            return Ok(vec![PupilArg::Measured; sides]);
        };
        let auto: Vec<bool> = text
            .split(',')
            .map(|v| v.trim().eq_ignore_ascii_case("auto"))
            .collect();
        // The numbers are checked as any per-eye value, auto standing in as 0.
        let numbers = numbers_text(text, &auto);
        // Errors quote the value as typed, auto included.
        let values = per_side("--pupil-mm", &Some(numbers), sides).map_err(|e| {
            anyhow!(e.to_string().replace(
                &format!("{:?}", numbers_text(text, &auto)),
                &format!("{text:?}")
            ))
        })?;
        Ok((0..sides)
            .map(|i| {
                let a = if auto.len() == 1 { auto[0] } else { auto[i] };
                match (a, values[i]) {
                    (true, _) => PupilArg::Auto,
                    (false, Some(mm)) => PupilArg::Mm(mm),
                    (false, None) => PupilArg::Measured,
                }
            })
            .collect())
    }

    /// Each eye's `--age`.
    pub fn ages(&self, sides: usize) -> Result<Vec<Option<f64>>> {
        per_side("--age", &self.age, sides)
    }

    /// The simulator's options for each of `sides` eyes (an auto pupil as the measured one
    /// until the picture's light is known: [`super::view::Eyes::adapt`]).
    pub fn options(&self, sides: usize, default_method: Method) -> Result<Vec<SimulateOptions>> {
        let pupil: Vec<Option<f64>> = self
            .pupils(sides)?
            .into_iter()
            .map(|p| match p {
                PupilArg::Mm(mm) => Some(mm),
                PupilArg::Measured | PupilArg::Auto => None,
            })
            .collect();
        self.light.luminance()?;
        self.light.eyes()?;
        let accommodation = per_side("--accommodation-D", &self.accommodation_d, sides)?;
        let fixate = per_side("--fixate-m", &self.fixate_m, sides)?;
        let age = per_side("--age", &self.age, sides)?;
        let spectrum = Spectrum::from_settings(self.mono, self.wavelength_nm);
        let method = self.method.map_or(default_method, Into::into);
        let rays = super::count("--rays", self.rays, MAX_RAYS)?;
        let correction = self.correct.corrections(sides)?;
        let straylight: Vec<_> = age
            .iter()
            .map(|&a| self.light.straylight(a))
            .collect::<Result<_>>()?;
        Ok((0..sides)
            .map(|i| SimulateOptions {
                pupil_mm: pupil[i],
                accommodation: Accommodation::from_settings(accommodation[i], fixate[i], age[i]),
                spectrum,
                method,
                rays,
                spacing_d: self.spacing_d,
                exact: self.exact,
                edge_matting: !self.no_edge_matting,
                keep_tilt: self.keep_tilt,
                straylight: straylight[i],
                starburst: self.light.starburst,
                correction: correction[i],
                ..SimulateOptions::default()
            })
            .collect())
    }
}

/// Bytes in a kibibyte, for memory sizes.
const KIB: f64 = 1024.0;
/// Share of the machine's memory a render may take when --max-memory is not given.
const DEFAULT_MEMORY_SHARE: f64 = 0.5;
/// Memory assumed when the machine's cannot be read (bytes).
const FALLBACK_MEMORY_BYTES: u64 = 8 << 30;

/// The machine's physical memory (bytes), from `/proc/meminfo` where there is one.
fn machine_memory() -> u64 {
    std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|t| {
            let line = t.lines().find(|l| l.starts_with("MemTotal:"))?;
            let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
            kib.checked_mul(1024)
        })
        .unwrap_or(FALLBACK_MEMORY_BYTES)
}

/// `8G`, `512M`, `1.5G`, `100000` (bytes).
fn parse_size(text: &str) -> Result<u64> {
    let t = text.trim();
    let (num, unit) = match t.char_indices().find(|(_, c)| c.is_ascii_alphabetic()) {
        Some((i, _)) => (&t[..i], t[i..].to_ascii_uppercase()),
        None => (t, String::new()),
    };
    let scale = match unit.trim_end_matches("IB").trim_end_matches('B') {
        "" => 1.0,
        "K" => KIB,
        "M" => KIB * KIB,
        "G" => KIB * KIB * KIB,
        "T" => KIB * KIB * KIB * KIB,
        _ => bail!("--max-memory {text:?}: give a size such as 8G, 512M or a number of bytes"),
    };
    let v: f64 = num.trim().parse().map_err(|_| {
        anyhow!("--max-memory {text:?}: give a size such as 8G, 512M or a number of bytes")
    })?;
    if !(v.is_finite() && v > 0.0) {
        bail!("--max-memory {text:?}: must be positive");
    }
    Ok((v * scale).min(u64::MAX as f64) as u64)
}

impl SimArgs {
    /// The memory a render may take (bytes): --max-memory, or half the machine's.
    pub fn memory_limit(&self) -> Result<u64> {
        match &self.max_memory {
            Some(t) => parse_size(t),
            None => Ok((machine_memory() as f64 * DEFAULT_MEMORY_SHARE) as u64),
        }
    }

    /// Refuses, before rendering, a picture of `width x height` (rendered `sides` times and
    /// joined) whose render would take more than the memory limit.
    pub fn check_memory(&self, width: usize, height: usize, sides: usize) -> Result<()> {
        let limit = self.memory_limit()?;
        // Renders run one after the other; the finished ones (12 bytes a pixel) and their
        // join wait beside the next.
        let finished = (width as u64 * height as u64).saturating_mul(12 * 2 * (sides as u64 - 1));
        let need = render::simulator::peak_bytes(width, height).saturating_add(finished);
        if need > limit {
            bail!(
                "rendering {width} x {height} px needs about {}, more than the {} allowed (--max-memory, default half the machine's memory): give a smaller picture or a larger --max-memory",
                bytes_text(need),
                bytes_text(limit)
            );
        }
        Ok(())
    }
}

/// A memory size in words: MiB below a GiB (so that 10M reads as 10 MiB, not 0.0 GiB), GiB
/// with two decimals above.
pub fn bytes_text(bytes: u64) -> String {
    let mib = bytes as f64 / (KIB * KIB);
    if mib < KIB {
        format!("{mib:.0} MiB")
    } else {
        format!("{:.2} GiB", mib / KIB)
    }
}

/// The flag that sets a simulator field.
fn flag_of(field: &str) -> &'static str {
    match field {
        "pupil_mm" => "--pupil-mm",
        "accommodation_D" => "--accommodation-D",
        "fixate_m" => "--fixate-m",
        "age" => "--age",
        "wavelength_nm" => "--wavelength-nm",
        "spacing_D" => "--spacing-D",
        "rays" => "--rays",
        "arcmin_per_px" => "the image's angular size",
        _ => "",
    }
}

/// A simulator error with the flag to change: bad input, exit 2.
pub fn flag_error(e: SimulateError) -> anyhow::Error {
    match &e {
        SimulateError::Setting { field, .. } => match flag_of(field) {
            "" => anyhow!(e),
            flag => anyhow!("{flag}: {e}"),
        },
        SimulateError::PupilTooLarge { .. } => anyhow!("--pupil-mm: {e}"),
        SimulateError::TooManyPlanes { .. } => anyhow!("--spacing-D: {e}"),
        SimulateError::Correction(_) => anyhow!("--correct: {e}"),
        SimulateError::Starburst(_) => anyhow!(
            "--starburst: the picture's pixels are too fine or too few for the starburst model ({e}); give the picture more arcmin per pixel"
        ),
        _ => anyhow!(e),
    }
}

// The help of --fixate-m quotes the default age.
const _: () = assert!(DEFAULT_AGE_YEARS == 20.0);
