//! `vsi scene`: rasterize a scene file with exact depth; with an eye, render what it sees by
//! the layered method, by sampling the pupil (the reference), or both with their difference.

use anyhow::{bail, Context, Result};
use std::path::PathBuf;
use std::time::Instant;

/// Gain of the difference image: a 10% error shows as full white.
const DIFFERENCE_GAIN: f32 = 10.0;

/// The one simulator for `--eye` and the optics flags, resolved before any picture is made.
pub fn simulator_for(
    spec: &str,
    source: &super::eye_source::EyeSourceArgs,
    sim: &super::sim_args::SimArgs,
    default_method: optics::psf::Method,
) -> Result<render::Simulator> {
    let eye = resolve_eye(spec, source)?;
    let opts = sim.options(1, default_method)?.remove(0);
    render::Simulator::new(&eye, &opts)
        .map_err(super::sim_args::flag_error)
        .with_context(|| format!("--eye {spec}"))
}

/// `sim` again, or with `--pupil-mm auto` a simulator of its eye at the pupil the light of
/// `picture` sets ([`super::light::pupil_from_light`]).
pub fn adapt(
    sim: render::Simulator,
    args: &super::sim_args::SimArgs,
    default_method: optics::psf::Method,
    picture: &render::LinearImage,
    quiet: bool,
) -> Result<render::Simulator> {
    if args.pupils(1)?[0] != super::sim_args::PupilArg::Auto {
        return Ok(sim);
    }
    let eye = sim.eye().clone();
    let p = super::light::pupil_from_light(&eye, &args.light, args.ages(1)?[0], picture, quiet)?;
    let opts = render::SimulateOptions {
        pupil_mm: Some(p.pupil_mm),
        ..args.options(1, default_method)?.remove(0)
    };
    render::Simulator::new(&eye, &opts)
        .map_err(super::sim_args::flag_error)
        .with_context(|| format!("--eye {}", eye.name))
}

/// `keratoconus (5.00 mm pupil, colour, 23 planes, wave PSFs up to 91 px)`.
pub fn seen_by(sim: &render::Simulator, seen: &render::Simulation) -> String {
    let o = sim.optics();
    let colour = if o.channels.len() == 3 {
        "colour".to_string()
    } else {
        format!("mono {:.0} nm", o.channels[0].wavelength_nm)
    };
    let corrected =
        super::correct_args::summary(&o.correction).map_or(String::new(), |t| format!(", {t}"));
    format!(
        "{} ({:.2} mm pupil, {colour}, accommodation {:.2} D{corrected}, {} planes, {} PSFs up to {} px)",
        o.eye,
        o.pupil_mm,
        o.accommodation_d,
        seen.planes_d.len(),
        seen.method_summary(),
        seen.psf_sizes.iter().max().copied().unwrap_or(0)
    )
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
    /// Render what this eye sees (a preset name or an eye file).
    #[arg(long)]
    pub eye: Option<String>,
    #[command(flatten)]
    pub sim: super::sim_args::SimArgs,
    #[command(flatten)]
    pub eye_source: super::eye_source::EyeSourceArgs,
    #[command(flatten)]
    pub display: super::display::DisplayArgs,
    /// With --reference: allow a pupil larger than the measured one (continues the
    /// wavefront's polynomial beyond where it was measured).
    #[arg(long, requires = "reference")]
    pub allow_extrapolation: bool,
    /// Render what the eye sees by tracing rays from many pupil points (exact, slow).
    #[arg(long, requires = "eye", conflicts_with = "compare_reference")]
    pub reference: bool,
    /// Render by both methods: OUTPUT is the layered render, beside it "-reference" and
    /// "-difference" (|layered - reference| x 10); prints PSNR and SSIM.
    #[arg(long, requires = "eye")]
    pub compare_reference: bool,
    /// Pupil points per pixel for the reference (at most 16384).
    #[arg(
        long,
        default_value_t = scene::ReferenceSettings::default().pupil_samples as i64,
        allow_negative_numbers = true
    )]
    pub pupil_samples: i64,
    /// No summary line.
    #[arg(long)]
    pub quiet: bool,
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

/// Resolves `--eye`: a preset, an eye file, or a CSV table with the CSV flags.
pub fn resolve_eye(spec: &str, source: &super::eye_source::EyeSourceArgs) -> Result<optics::Eye> {
    source
        .resolve(spec)
        .with_context(|| format!("--eye {spec}"))
}

/// Runs `vsi scene`.
pub fn run(args: &SceneArgs) -> Result<()> {
    let kind = super::output::image_kind(&args.output)?;
    // The map of the pictures of the scene; the difference image (a measurement) is clipped.
    let display = args
        .display
        .for_picture(&args.output, kind)?
        .unwrap_or_default();
    let mut files = super::outputs::Files::new();
    files.input("the scene", &args.scene);
    if let Some(e) = &args.eye {
        files.input("--eye", std::path::Path::new(e));
    }
    files.output("-o", &args.output)?;
    let depth_out = match (&args.depth_out, &args.eye) {
        (Some(p), _) => Some(p.clone()),
        (None, None) => Some(super::chart::depth_path_for(&args.output)),
        (None, Some(_)) => None,
    };
    if let Some(p) = &depth_out {
        files.output("--depth-out", p)?;
    }
    if args.compare_reference {
        files.output(
            "the reference",
            &super::output::sibling(&args.output, "reference"),
        )?;
        files.output(
            "the difference",
            &super::output::sibling(&args.output, "difference"),
        )?;
    }
    if (args.reference || args.compare_reference)
        && args
            .sim
            .correct
            .correct
            .as_deref()
            .is_some_and(|c| c != "none")
    {
        bail!(
            "--correct {}: the pupil-sampling reference (--reference, --compare-reference) renders the eye as measured; correct it in the eye file instead, or use the layered render",
            args.sim.correct.correct.as_deref().unwrap_or_default()
        );
    }
    let scene = scene::load(&args.scene, args.sim.light.luminance()?)?;
    let view = scene.view;
    let (w, h) = (view.width, view.height);
    let Some(spec) = args.eye.as_deref() else {
        let image = scene::rasterize(&scene);
        let depth_path = depth_out.expect("a scene without --eye writes its depth");
        let tx = vsi_io::atomic::begin();
        super::output::write_depth(&depth_path, w, h, &image.depth_m)?;
        super::output::write_interleaved(
            &args.output,
            w,
            h,
            &image.rgb,
            image.arcmin_per_px,
            display,
        )?;
        super::output::commit(tx)?;
        let finite = image.depth_m.iter().filter(|d| d.is_finite());
        let (near, far) = finite.fold((f32::INFINITY, 0.0f32), |(n, f), d| (n.min(*d), f.max(*d)));
        let sky = image.depth_m.iter().any(|d| d.is_infinite());
        let depths = match (near.is_finite(), sky) {
            (true, true) => format!("depth {near:.3} to {far:.3} m and background at infinity"),
            (true, false) => format!("depth {near:.3} to {far:.3} m"),
            (false, _) => "no object in view, background at infinity".to_string(),
        };
        if !args.quiet {
            println!(
                "{}: {w} x {h} px at {:.3} arcmin/px, {depths} -> {} (depth {})",
                scene.name,
                image.arcmin_per_px,
                args.output.display(),
                depth_path.display()
            );
        }
        return Ok(());
    };
    pupil_samples(args)?;
    if args.reference {
        return run_reference(args, &scene, spec, display);
    }
    let default_method = if args.compare_reference {
        optics::psf::Method::Geometric
    } else {
        optics::psf::Method::Auto
    };
    let sim = simulator_for(spec, &args.eye_source, &args.sim, default_method)?;
    args.sim.check_memory(w, h, 1)?;
    let image = scene::rasterize(&scene);
    let (linear, depth) = image.pictures()?;
    let sim = adapt(sim, &args.sim, default_method, &linear, args.quiet)?;
    let bar = super::progress::Bar::new(args.quiet, "");
    let seen = sim.render(&linear, &depth, &bar);
    bar.finish();
    let seen = seen.map_err(super::sim_args::flag_error)?;
    let layered = seen.image.to_interleaved();
    let arcmin = linear.arcmin_per_px();
    // The reference (slow) before anything is written: all outputs are committed together.
    let reference = if args.compare_reference {
        let wavefront = wavefront_for(
            &resolve_eye(spec, &args.eye_source)?,
            Some(sim.optics().pupil_mm),
            false,
        )?;
        let start = Instant::now();
        let exact = scene::render_reference(&scene, &wavefront, &reference_settings(args, &sim));
        Some((exact, start.elapsed().as_secs_f64()))
    } else {
        None
    };
    let tx = vsi_io::atomic::begin();
    super::output::write_rgb(&args.output, w, h, seen.image.channels(), arcmin, display)?;
    if let Some(depth_path) = &depth_out {
        super::output::write_depth(depth_path, w, h, &image.depth_m)?;
    }
    let ref_path = super::output::sibling(&args.output, "reference");
    let diff_path = super::output::sibling(&args.output, "difference");
    if let Some((exact, _)) = &reference {
        super::output::write_interleaved(&ref_path, w, h, exact, arcmin, display)?;
        let diff = scene::compare::difference(&layered, exact, DIFFERENCE_GAIN);
        let clip = vsi_io::tonemap::DisplayMap::default();
        super::output::write_interleaved(&diff_path, w, h, &diff, arcmin, clip)?;
    }
    super::output::commit(tx)?;
    if !args.quiet {
        println!(
            "layered: {} seen by {} -> {}",
            scene.name,
            seen_by(&sim, &seen),
            args.output.display()
        );
    }
    let Some((exact, reference_s)) = reference else {
        return Ok(());
    };
    let layered_s = seen.seconds_psf + seen.seconds_layers;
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

/// `--pupil-samples`, within 1 to [`scene::MAX_PUPIL_SAMPLES`].
fn pupil_samples(args: &SceneArgs) -> Result<usize> {
    super::count(
        "--pupil-samples",
        args.pupil_samples,
        scene::MAX_PUPIL_SAMPLES,
    )
}

/// The reference's settings for the optics `sim` resolved: the same accommodation and the
/// same chromatic focus shift per channel.
pub fn reference_settings(args: &SceneArgs, sim: &render::Simulator) -> scene::ReferenceSettings {
    let o = sim.optics();
    let shift = |c: usize| o.channels[c.min(o.channels.len() - 1)].focus_shift_d;
    scene::ReferenceSettings {
        // Checked by `run` before any work; the reference clamps to the same range.
        pupil_samples: pupil_samples(args).unwrap_or(scene::MAX_PUPIL_SAMPLES),
        remove_tilt: !args.sim.keep_tilt,
        accommodation_d: o.accommodation_d,
        focus_shift_d: [shift(0), shift(1), shift(2)],
    }
}

/// `vsi scene --eye E --reference`: the pupil-sampling render alone.
fn run_reference(
    args: &SceneArgs,
    scene: &scene::Scene,
    spec: &str,
    display: vsi_io::tonemap::DisplayMap,
) -> Result<()> {
    if args.sim.method.is_some() || args.sim.exact || args.sim.no_edge_matting {
        anyhow::bail!("--method, --exact and --no-edge-matting are for the layered render; --reference traces rays from the pupil (use --compare-reference for both)");
    }
    let eye = resolve_eye(spec, &args.eye_source)?;
    let mut opts = args
        .sim
        .options(1, optics::psf::Method::Geometric)?
        .remove(0);
    let pupil = opts.pupil_mm;
    let measured = eye.wavefront.pupil_diameter_mm();
    if args.allow_extrapolation && pupil.is_some_and(|p| p > measured) {
        // The optics (accommodation, channels) over the measured pupil; the reference
        // continues the polynomial beyond it.
        opts.pupil_mm = None;
    }
    let sim = render::Simulator::new(&eye, &opts)
        .map_err(super::sim_args::flag_error)
        .with_context(|| format!("--eye {spec}"))?;
    let wavefront = wavefront_for(&eye, pupil, args.allow_extrapolation)?;
    let rgb = scene::render_reference(scene, &wavefront, &reference_settings(args, &sim));
    let (w, h) = (scene.view.width, scene.view.height);
    let tx = vsi_io::atomic::begin();
    super::output::write_interleaved(
        &args.output,
        w,
        h,
        &rgb,
        scene.view.arcmin_per_px(),
        display,
    )?;
    if let Some(depth_path) = &args.depth_out {
        super::output::write_depth(depth_path, w, h, &scene::rasterize(scene).depth_m)?;
    }
    super::output::commit(tx)?;
    if !args.quiet {
        println!(
            "reference: {} seen by {} ({:.2} mm pupil, {} pupil points), {w} x {h} px at {:.3} arcmin/px -> {}",
            scene.name,
            eye.name,
            wavefront.pupil_diameter_mm(),
            args.pupil_samples,
            scene.view.arcmin_per_px(),
            args.output.display()
        );
    }
    Ok(())
}
