//! `vsi scene`: rasterize a scene file with exact depth; with an eye, render what it sees by
//! the layered method, by sampling the pupil (the reference), or both with their difference.

use anyhow::{Context, Result};
use clap::ValueEnum;
use std::path::PathBuf;
use std::time::Instant;

/// Gain of the difference image: a 10% error shows as full white.
const DIFFERENCE_GAIN: f32 = 10.0;

/// PSF method names on the command line.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum PsfMethodArg {
    /// Fourier optics (diffraction).
    Wave,
    /// Geometric ray histogram.
    Geometric,
    /// Fourier while affordable, geometric beyond.
    Auto,
}

impl From<PsfMethodArg> for optics::psf::Method {
    fn from(m: PsfMethodArg) -> optics::psf::Method {
        match m {
            PsfMethodArg::Wave => optics::psf::Method::Wave,
            PsfMethodArg::Geometric => optics::psf::Method::Geometric,
            PsfMethodArg::Auto => optics::psf::Method::Auto,
        }
    }
}

/// The eye options shared by `vsi scene` and `vsi chart`.
#[derive(Debug, Clone, clap::Args)]
pub struct EyeArgs {
    /// The eye: a preset name or an eye file (JSON/TOML).
    #[arg(long)]
    pub eye: Option<String>,
    /// Pupil diameter in mm (default: the eye's measured pupil; larger needs --allow-extrapolation).
    #[arg(long)]
    pub pupil_mm: Option<f64>,
    /// Allow a pupil larger than the measured one (only for --reference: continues the polynomial).
    #[arg(long)]
    pub allow_extrapolation: bool,
    /// Accommodation in diopters relative to the eye's measured state.
    #[arg(
        long = "accommodation-D",
        alias = "accommodation-d",
        default_value_t = 0.0,
        allow_hyphen_values = true
    )]
    pub accommodation_d: f64,
    /// PSF method of the layered render [default: auto; geometric with --compare-reference].
    #[arg(long, value_enum)]
    pub psf_method: Option<PsfMethodArg>,
    /// Depth plane spacing in diopters [default: 1 arcmin / pupil diameter].
    #[arg(long)]
    pub spacing_d: Option<f64>,
}

impl EyeArgs {
    /// Layered-render settings from these options.
    pub fn simulate_settings(
        &self,
        default_method: optics::psf::Method,
    ) -> scene::simulate::SimulateSettings {
        scene::simulate::SimulateSettings {
            method: self.psf_method.map_or(default_method, Into::into),
            pupil_mm: self.pupil_mm,
            accommodation_d: self.accommodation_d,
            spacing_d: self.spacing_d,
            ..Default::default()
        }
    }
}

/// Render a synthetic scene file: its colour image and exact depth, or what an eye sees.
#[derive(Debug, clap::Args)]
pub struct SceneArgs {
    /// The scene file (TOML).
    pub scene: PathBuf,
    /// Output image (.png sRGB, .exr or .npy linear).
    #[arg(short = 'o', long)]
    pub output: PathBuf,
    /// Depth map output (EXR, metres along the line of sight; infinity where nothing is)
    /// [default without --eye: OUTPUT with "-depth.exr"].
    #[arg(long)]
    pub depth_out: Option<PathBuf>,
    #[command(flatten)]
    pub eye: EyeArgs,
    /// Render what the eye sees by tracing rays from many pupil points (exact, slow).
    #[arg(long, requires = "eye", conflicts_with = "compare_reference")]
    pub reference: bool,
    /// Render by both methods: OUTPUT is the layered render, beside it "-reference" and
    /// "-difference" (|layered - reference| x 10); prints PSNR and SSIM.
    #[arg(long, requires = "eye")]
    pub compare_reference: bool,
    /// Pupil points per pixel for the reference.
    #[arg(long, default_value_t = scene::ReferenceSettings::default().pupil_samples)]
    pub pupil_samples: usize,
    /// Keep the wavefront's tilt in the reference (by default it is removed, as in the PSFs).
    #[arg(long)]
    pub keep_tilt: bool,
}

/// The eye's wavefront for the reference: resolved, at the requested pupil.
pub fn wavefront_for(
    eye: &optics::Eye,
    pupil_mm: Option<f64>,
    allow_extrapolation: bool,
) -> Result<optics::Wavefront> {
    Ok(match pupil_mm {
        None => eye.wavefront.clone(),
        Some(p) => {
            let mode = if allow_extrapolation {
                optics::pupil::Extrapolation::Allow
            } else {
                optics::pupil::Extrapolation::Refuse
            };
            optics::pupil::rescale(&eye.wavefront, p, mode)
                .with_context(|| format!("--pupil-mm {p}"))?
        }
    })
}

/// Resolves `--eye`.
pub fn resolve_eye(spec: &str) -> Result<optics::Eye> {
    vsi_io::eye_file::resolve_eye(spec).with_context(|| format!("--eye {spec}"))
}

/// Runs `vsi scene`.
pub fn run(args: &SceneArgs) -> Result<()> {
    let scene = scene::load(&args.scene)?;
    let view = scene.view;
    let (w, h) = (view.width, view.height);
    let Some(spec) = args.eye.eye.as_deref() else {
        let image = scene::rasterize(&scene);
        let depth_path = args
            .depth_out
            .clone()
            .unwrap_or_else(|| super::chart::depth_path_for(&args.output));
        // The depth first: a format that cannot hold it (a PNG and the sky) then leaves no
        // colour image behind either.
        super::output::image_kind(&args.output)?;
        super::output::write_depth(&depth_path, w, h, &image.depth_m)?;
        super::output::write_interleaved(&args.output, w, h, &image.rgb)?;
        let finite = image.depth_m.iter().filter(|d| d.is_finite());
        let (near, far) = finite.fold((f32::INFINITY, 0.0f32), |(n, f), d| (n.min(*d), f.max(*d)));
        let sky = image.depth_m.iter().any(|d| d.is_infinite());
        let depths = match (near.is_finite(), sky) {
            (true, true) => format!("depth {near:.3} to {far:.3} m and background at infinity"),
            (true, false) => format!("depth {near:.3} to {far:.3} m"),
            (false, _) => "no object in view, background at infinity".to_string(),
        };
        println!(
            "{}: {w} x {h} px at {:.3} arcmin/px, {depths} -> {} (depth {})",
            scene.name,
            image.arcmin_per_px,
            args.output.display(),
            depth_path.display()
        );
        return Ok(());
    };
    let eye = resolve_eye(spec)?;
    if args.pupil_samples == 0 {
        anyhow::bail!("--pupil-samples must be at least 1, got 0");
    }
    let image = scene::rasterize(&scene);
    if let Some(depth_path) = &args.depth_out {
        super::output::write_depth(depth_path, w, h, &image.depth_m)?;
    }
    let reference = |wavefront: &optics::Wavefront| {
        let settings = scene::ReferenceSettings {
            pupil_samples: args.pupil_samples,
            remove_tilt: !args.keep_tilt,
            accommodation_d: args.eye.accommodation_d,
        };
        scene::render_reference(&scene, wavefront, &settings)
    };
    if args.reference {
        let wavefront = wavefront_for(&eye, args.eye.pupil_mm, args.eye.allow_extrapolation)?;
        let rgb = reference(&wavefront);
        super::output::write_interleaved(&args.output, w, h, &rgb)?;
        println!(
            "reference: {} seen by {} ({:.2} mm pupil, {} pupil points), {w} x {h} px at {:.3} arcmin/px -> {}",
            scene.name,
            eye.name,
            wavefront.pupil_diameter_mm(),
            args.pupil_samples,
            view.arcmin_per_px(),
            args.output.display()
        );
        return Ok(());
    }
    let default_method = if args.compare_reference {
        optics::psf::Method::Geometric
    } else {
        optics::psf::Method::Auto
    };
    let settings = args.eye.simulate_settings(default_method);
    let start = Instant::now();
    let sim = scene::simulate::simulate(&image, &eye, &settings)?;
    let layered_s = start.elapsed().as_secs_f64();
    let layered = sim.image.to_interleaved();
    super::output::write_rgb(&args.output, w, h, sim.image.channels())?;
    println!(
        "layered: {} seen by {} ({:.2} mm pupil, {} planes, {} PSFs of {} px) -> {}",
        scene.name,
        eye.name,
        sim.pupil_mm,
        sim.planes_d.len(),
        sim.method,
        sim.psf_size,
        args.output.display()
    );
    if !args.compare_reference {
        return Ok(());
    }
    let wavefront = wavefront_for(&eye, args.eye.pupil_mm, false)?;
    let start = Instant::now();
    let exact = reference(&wavefront);
    let reference_s = start.elapsed().as_secs_f64();
    let ref_path = super::output::sibling(&args.output, "reference");
    let diff_path = super::output::sibling(&args.output, "difference");
    super::output::write_interleaved(&ref_path, w, h, &exact)?;
    let diff = scene::compare::difference(&layered, &exact, DIFFERENCE_GAIN);
    super::output::write_interleaved(&diff_path, w, h, &diff)?;
    let psnr = scene::compare::psnr_db(&layered, &exact);
    let ssim = scene::compare::ssim(&layered, &exact, w, h, 3);
    println!(
        "layered vs reference: PSNR {psnr:.2} dB, SSIM {ssim:.4}; reference took {:.1}x the layered time -> {}, {}",
        reference_s / layered_s.max(1e-9),
        ref_path.display(),
        diff_path.display()
    );
    Ok(())
}
