//! `vsi scene`: rasterize a scene file with exact depth, or render what an eye sees of it by
//! sampling the pupil (the reference).

use anyhow::{Context, Result};
use std::path::PathBuf;

/// Render a synthetic scene file: its colour image and exact depth, or what an eye sees.
#[derive(Debug, clap::Args)]
pub struct SceneArgs {
    /// The scene file (TOML).
    pub scene: PathBuf,
    /// Output PNG (sRGB).
    #[arg(short = 'o', long)]
    pub output: PathBuf,
    /// Depth map output (EXR, metres along the line of sight; infinity where nothing is).
    #[arg(long)]
    pub depth_out: Option<PathBuf>,
    /// The eye: a preset name or an eye file (JSON/TOML).
    #[arg(long)]
    pub eye: Option<String>,
    /// Render what the eye sees by tracing rays from many pupil points (exact, slow).
    #[arg(long, requires = "eye")]
    pub reference: bool,
    /// Pupil points per pixel for --reference.
    #[arg(long, default_value_t = scene::ReferenceSettings::default().pupil_samples)]
    pub pupil_samples: usize,
    /// Pupil diameter in mm (default: the eye's measured pupil; larger needs --allow-extrapolation).
    #[arg(long)]
    pub pupil_mm: Option<f64>,
    /// Allow a pupil larger than the measured one (continues the polynomial beyond the data).
    #[arg(long)]
    pub allow_extrapolation: bool,
    /// Accommodation in diopters relative to the eye's measured state.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub accommodation_d: f64,
    /// Keep the wavefront's tilt (by default it is removed: a fixating eye re-centres the image).
    #[arg(long)]
    pub keep_tilt: bool,
}

/// The eye's wavefront for this run: resolved, at the requested pupil.
pub fn wavefront_for(
    eye_spec: &str,
    pupil_mm: Option<f64>,
    allow_extrapolation: bool,
) -> Result<(optics::Eye, optics::Wavefront)> {
    let eye =
        vsi_io::eye_file::resolve_eye(eye_spec).with_context(|| format!("--eye {eye_spec}"))?;
    let wavefront = match pupil_mm {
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
    };
    Ok((eye, wavefront))
}

/// Runs `vsi scene`.
pub fn run(args: &SceneArgs) -> Result<()> {
    let scene = scene::load(&args.scene)?;
    let view = scene.view;
    if args.reference {
        let spec = args.eye.as_deref().unwrap_or_default();
        let (eye, wavefront) = wavefront_for(spec, args.pupil_mm, args.allow_extrapolation)?;
        if args.pupil_samples == 0 {
            anyhow::bail!("--pupil-samples must be at least 1, got 0");
        }
        let settings = scene::ReferenceSettings {
            pupil_samples: args.pupil_samples,
            remove_tilt: !args.keep_tilt,
            accommodation_d: args.accommodation_d,
        };
        let rgb = scene::render_reference(&scene, &wavefront, &settings);
        super::output::write_png(&args.output, view.width, view.height, 3, &rgb)?;
        println!(
            "reference: {} seen by {} ({:.2} mm pupil, {} pupil points), {} x {} px at {:.3} arcmin/px -> {}",
            scene.name,
            eye.name,
            wavefront.pupil_diameter_mm(),
            settings.pupil_samples,
            view.width,
            view.height,
            view.arcmin_per_px(),
            args.output.display()
        );
        if let Some(depth_path) = &args.depth_out {
            write_depth(&scene, depth_path)?;
        }
        return Ok(());
    }
    let image = scene::rasterize(&scene);
    super::output::write_png(&args.output, image.width, image.height, 3, &image.rgb)?;
    let depth_path = args
        .depth_out
        .clone()
        .unwrap_or_else(|| super::chart::depth_path_for(&args.output));
    super::output::write_depth_exr(&depth_path, image.width, image.height, &image.depth_m)?;
    let finite = image.depth_m.iter().filter(|d| d.is_finite());
    let (near, far) = finite.fold((f32::INFINITY, 0.0f32), |(n, f), d| (n.min(*d), f.max(*d)));
    println!(
        "{}: {} x {} px at {:.3} arcmin/px, depth {near:.3} to {far:.3} m{} -> {} (depth {})",
        scene.name,
        image.width,
        image.height,
        image.arcmin_per_px,
        if image.depth_m.iter().any(|d| d.is_infinite()) {
            " and background at infinity"
        } else {
            ""
        },
        args.output.display(),
        depth_path.display()
    );
    Ok(())
}

fn write_depth(scene: &scene::Scene, path: &std::path::Path) -> Result<()> {
    let image = scene::rasterize(scene);
    super::output::write_depth_exr(path, image.width, image.height, &image.depth_m)
}
