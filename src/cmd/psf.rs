//! `vsi psf`: one eye's object-space PSF to a file, with its figures as JSON and a plot.

use std::path::PathBuf;

use anyhow::Context;
use clap::{Args, ValueEnum};
use optics::psf::metrics::{encircled_energy_radius, radial_mtf};
use optics::psf::options::MAX_VERGENCE_D;
use optics::psf::visual::{visual_metrics, VisualMetrics, MAX_FOCUS_POSITIONS};
use optics::psf::{compute_psf, compute_rgb, ComputedPsf, Grid, Method, PsfOptions};
use vsi_io::psf_file::{write_psf, PsfFormat};

use crate::exit::Failure;

/// Method names on the command line.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum MethodArg {
    /// Fourier optics (diffraction).
    Wave,
    /// Geometric ray histogram.
    Geometric,
    /// Fourier while affordable, geometric beyond.
    Auto,
}

/// Arguments of `vsi psf`.
#[derive(Debug, Args)]
pub struct PsfArgs {
    /// Eye: a preset name or an eye file (JSON, TOML, or CSV with the --csv-* flags).
    pub eye: String,
    #[command(flatten)]
    pub eye_source: super::eye_source::EyeSourceArgs,
    /// Angular size of one output pixel (arcmin).
    #[arg(
        long = "arcmin-per-px",
        value_name = "A",
        allow_negative_numbers = true
    )]
    pub arcmin_per_px: f64,
    /// Side of the square output in pixels (odd, at most 1023).
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    pub size: i64,
    /// How to compute the PSF.
    #[arg(long, value_enum, default_value = "auto")]
    pub method: MethodArg,
    /// Object distance in diopters (0 = infinity, 2.5 = 40 cm).
    #[arg(
        long = "object-D",
        alias = "object-d",
        value_name = "D",
        default_value_t = 0.0,
        allow_negative_numbers = true
    )]
    pub object_d: f64,
    /// Accommodation in diopters, relative to the eye's state when it was measured.
    #[arg(
        long = "accommodation-D",
        alias = "accommodation-d",
        value_name = "A",
        default_value_t = 0.0,
        allow_negative_numbers = true
    )]
    pub accommodation_d: f64,
    /// Pupil diameter in mm (default: the measured pupil; smaller pupils are rescaled exactly).
    #[arg(long = "pupil-mm", value_name = "P", allow_negative_numbers = true)]
    pub pupil_mm: Option<f64>,
    /// Wavelength in nm (default: the measurement wavelength; others add chromatic defocus).
    #[arg(
        long = "wavelength-nm",
        value_name = "L",
        allow_negative_numbers = true
    )]
    pub wavelength_nm: Option<f64>,
    /// Keep tilt (ANSI j = 1, 2), which only shifts the image.
    #[arg(long = "keep-tilt")]
    pub keep_tilt: bool,
    /// Stiles-Crawford apodization with coefficient RHO (mm^-2; 0.05 when given bare).
    #[arg(
        long = "stiles-crawford",
        value_name = "RHO",
        num_args = 0..=1,
        default_missing_value = "0.05",
        allow_negative_numbers = true
    )]
    pub stiles_crawford: Option<f64>,
    /// Number of geometric rays (at most 2^25 = 33554432).
    #[arg(
        long,
        default_value_t = optics::psf::options::DEFAULT_RAYS as i64,
        allow_negative_numbers = true
    )]
    pub rays: i64,
    /// Red, green and blue PSFs at the display primaries (611.3, 549.1, 464.3 nm).
    #[arg(long)]
    pub rgb: bool,
    /// Output file: .npy (float64), .png (16-bit, for viewing) or .exr (linear float).
    #[arg(short = 'o', long = "output", value_name = "PSF")]
    pub output: PathBuf,
    /// Print the PSF's figures as one JSON object.
    #[arg(long)]
    pub json: bool,
    /// Also draw the PSF, the wavefront map and the MTF side by side into this PNG.
    #[arg(long, value_name = "OUT.png")]
    pub plot: Option<PathBuf>,
    /// Tabulate Strehl, VSOTF, VSX and NS at added defocus A to B diopters in steps of STEP
    /// (added to the object vergence; at most 401 positions).
    #[arg(
        long = "through-focus",
        value_name = "A:B:STEP",
        allow_hyphen_values = true
    )]
    pub through_focus: Option<String>,
    /// Draw the through-focus curves into this PNG (needs --through-focus).
    #[arg(long = "through-focus-plot", value_name = "OUT.png")]
    pub through_focus_plot: Option<PathBuf>,
}

/// The added defocus positions of `--through-focus A:B:STEP`: A, A + STEP, ... up to B.
fn focus_positions(text: &str) -> anyhow::Result<Vec<f64>> {
    let bad = |why: &str| anyhow::anyhow!("--through-focus {text}: {why}");
    let parts: Vec<&str> = text.split(':').collect();
    let [a, b, step] = parts.as_slice() else {
        return Err(bad("expected A:B:STEP, three numbers of diopters"));
    };
    let num = |s: &str| -> anyhow::Result<f64> {
        match s.trim().parse::<f64>() {
            Ok(v) if v.is_finite() && v.abs() <= MAX_VERGENCE_D => Ok(v),
            _ => Err(bad(&format!(
                "`{s}` is not a number of diopters from -{MAX_VERGENCE_D} to {MAX_VERGENCE_D}"
            ))),
        }
    };
    let (a, b, step) = (num(a)?, num(b)?, num(step)?);
    if step <= 0.0 {
        return Err(bad("STEP must be positive"));
    }
    if a > b {
        return Err(bad("A must not exceed B"));
    }
    // Slack so that 0:1:0.1 reaches 1 despite rounding.
    let count = ((b - a) / step * (1.0 + 1e-12) + 1e-9).floor() + 1.0;
    if count > MAX_FOCUS_POSITIONS as f64 {
        return Err(bad(&format!(
            "{count} positions; at most {MAX_FOCUS_POSITIONS}"
        )));
    }
    Ok((0..count as usize).map(|i| a + i as f64 * step).collect())
}

fn figures(c: &ComputedPsf) -> serde_json::Value {
    let r = |f| encircled_energy_radius(&c.psf, f);
    serde_json::json!({
        "method": c.method.to_string(),
        "arcmin_per_px": c.psf.arcmin_per_px(),
        "size": c.psf.size(),
        "strehl": c.strehl,
        "strehl_center": c.strehl_center,
        "rms_um": c.rms_um,
        "ee50_arcmin": r(0.5),
        "ee80_arcmin": r(0.8),
        "energy_outside_window": c.psf.energy_outside_window(),
        "wavelength_nm": c.wavelength_nm,
        "pupil_mm": c.pupil_mm,
        "object_D": c.object_diopters,
        "accommodation_D": c.accommodation_diopters,
        "vergence_D": c.vergence_d,
        "fft_len": c.fft_len,
        "fine_samples_per_px": c.fine_per_px,
        "rays": c.rays,
        "max_phase_step_rad": c.max_phase_step_rad,
    })
}

/// Runs `vsi psf`.
pub fn run(a: PsfArgs) -> anyhow::Result<()> {
    // Refuse a bad output name before any work.
    PsfFormat::from_path(&a.output)?;
    if let Some(p) = &a.plot {
        if PsfFormat::from_path(p).ok() != Some(PsfFormat::Png) {
            anyhow::bail!("--plot {}: the plot is written as .png", p.display());
        }
    }
    let mut files = super::outputs::Files::new();
    files.input("eye", std::path::Path::new(&a.eye));
    files.output("-o", &a.output)?;
    if let Some(p) = &a.plot {
        files.output("--plot", p)?;
    }
    let focus = a
        .through_focus
        .as_deref()
        .map(focus_positions)
        .transpose()?;
    if let Some(p) = &a.through_focus_plot {
        if focus.is_none() {
            anyhow::bail!(
                "--through-focus-plot {}: needs --through-focus",
                p.display()
            );
        }
        if PsfFormat::from_path(p).ok() != Some(PsfFormat::Png) {
            anyhow::bail!(
                "--through-focus-plot {}: the plot is written as .png",
                p.display()
            );
        }
        files.output("--through-focus-plot", p)?;
    }
    let size = super::count("--size", a.size, optics::psf::options::MAX_SIZE)?;
    let rays = super::count("--rays", a.rays, optics::psf::options::MAX_RAYS)?;
    let eye = a.eye_source.resolve(&a.eye)?;
    let grid = Grid::new(size, a.arcmin_per_px).map_err(|e| match e {
        optics::psf::ComputeError::BadSize(n) => anyhow::anyhow!("--size {n}: {e}"),
        optics::psf::ComputeError::OutOfRange { field, .. } => {
            anyhow::anyhow!("--{}: {e}", field.replace('_', "-"))
        }
        e => e.into(),
    })?;
    let opts = PsfOptions {
        method: match a.method {
            MethodArg::Wave => Method::Wave,
            MethodArg::Geometric => Method::Geometric,
            MethodArg::Auto => Method::Auto,
        },
        object_diopters: a.object_d,
        accommodation_diopters: a.accommodation_d,
        pupil_mm: a.pupil_mm,
        wavelength_nm: a.wavelength_nm,
        keep_tilt: a.keep_tilt,
        stiles_crawford: a.stiles_crawford,
        rays,
        ..PsfOptions::default()
    };
    let resolved = opts.resolve(&eye)?;
    let computed: Vec<ComputedPsf> = if a.rgb {
        compute_rgb(&eye, &opts, grid)?.into()
    } else {
        vec![compute_psf(&eye, &opts, grid)?]
    };
    let psfs: Vec<_> = computed.iter().map(|c| &c.psf).collect();
    let tx = vsi_io::atomic::begin();
    write_psf(&a.output, &psfs).map_err(|e| Failure(e.to_string()))?;
    // The green channel stands for an RGB triple in the figures and the plot.
    let main = &computed[computed.len() / 2];
    if let Some(p) = &a.plot {
        let title = format!(
            "{}: {} PSF, pupil {} mm, {} nm, object {} D, accommodation {} D",
            eye.name,
            main.method,
            main.pupil_mm,
            main.wavelength_nm,
            main.object_diopters,
            main.accommodation_diopters
        );
        report::plot_psf(
            p,
            &title,
            &main.psf,
            &resolved.wavefront,
            main.vergence_d,
            main.wavelength_nm,
            &radial_mtf(&main.psf),
        )
        .map_err(|e| Failure(e.to_string()))
        .with_context(|| "writing the plot".to_string())?;
    }
    // The visual metrics of the main channel: its own wavelength, vergence and pupil.
    let main_resolved = PsfOptions {
        wavelength_nm: Some(main.wavelength_nm),
        ..opts.clone()
    }
    .resolve(&eye)?;
    let mut vergences = vec![main.vergence_d];
    if let Some(f) = &focus {
        vergences.extend(f.iter().map(|d| main.vergence_d + d));
    }
    let metrics = match visual_metrics(&main_resolved, &vergences) {
        Ok(m) => Some(m),
        Err(e) if focus.is_none() => {
            eprintln!("vsi: warning: no visual metrics: {e}");
            None
        }
        Err(e) => return Err(Failure(format!("--through-focus: {e}")).into()),
    };
    let through: Vec<(f64, VisualMetrics)> = match (&focus, &metrics) {
        (Some(f), Some(m)) => f.iter().copied().zip(m[1..].iter().copied()).collect(),
        _ => Vec::new(),
    };
    if let Some(p) = &a.through_focus_plot {
        let title = format!(
            "{}: through focus, pupil {} mm, {} nm",
            eye.name, main.pupil_mm, main.wavelength_nm
        );
        report::plot_through_focus(p, &title, &through)
            .map_err(|e| Failure(e.to_string()))
            .with_context(|| "writing the through-focus plot".to_string())?;
    }
    super::output::commit(tx)?;
    if !a.json && focus.is_some() {
        println!(
            "{:>10} {:>8} {:>8} {:>8} {:>8}",
            "defocus_D", "strehl", "vsotf", "vsx", "ns"
        );
        for (d, m) in &through {
            println!(
                "{:>10.3} {:>8.4} {:>8.4} {:>8.4} {:>8.4}",
                d, m.strehl, m.vsotf, m.vsx, m.ns
            );
        }
    }
    if a.json {
        let mut v = figures(main);
        let at = metrics.as_ref().map(|m| m[0]);
        v["vsotf"] = at.map(|m| m.vsotf).into();
        v["vsx"] = at.map(|m| m.vsx).into();
        v["ns"] = at.map(|m| m.ns).into();
        if focus.is_some() {
            v["through_focus"] = through
                .iter()
                .map(|(d, m)| {
                    serde_json::json!({
                        "defocus_D": d,
                        "vergence_D": main.vergence_d + d,
                        "strehl": m.strehl,
                        "vsotf": m.vsotf,
                        "vsx": m.vsx,
                        "ns": m.ns,
                    })
                })
                .collect::<Vec<_>>()
                .into();
        }
        v["eye"] = eye.name.clone().into();
        v["output"] = a.output.display().to_string().into();
        if a.rgb {
            v["channels"] = computed.iter().map(figures).collect::<Vec<_>>().into();
        }
        println!("{v}");
    }
    Ok(())
}
