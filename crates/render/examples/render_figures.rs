//! Benchmark figures for the README, as one process per run so that peak memory is the
//! render's own: `cargo run --release -p vsi-render --example render_figures -- MODE W H`
//! with MODE `fast`, `naive` or `flat`. Prints seconds, planes and peak resident memory.
//! MODE `write W H DIR` writes the scene instead, for timing `vsi render` end to end:
//! `DIR/ground.npy` (H x W x 3 linear RGB) and `DIR/ground-depth.npy` (H x W, diopters).

#[path = "../benches/scene.rs"]
mod scene;

use std::time::Instant;

use render::{render, DepthMap, RenderSettings};

/// A little-endian float32 `.npy` file (format 1.0, C order).
fn npy_f32(shape: &[usize], data: &[f32]) -> Vec<u8> {
    let dims: Vec<String> = shape.iter().map(|d| d.to_string()).collect();
    let shape = if dims.len() == 1 {
        format!("({},)", dims[0])
    } else {
        format!("({})", dims.join(", "))
    };
    let mut header = format!("{{'descr': '<f4', 'fortran_order': False, 'shape': {shape}, }}");
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(' ');
    }
    header.push('\n');
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend((header.len() as u16).to_le_bytes());
    out.extend(header.as_bytes());
    data.iter().for_each(|v| out.extend(v.to_le_bytes()));
    out
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let mode = args.get(1).map_or("fast", String::as_str);
    let w: usize = args.get(2).and_then(|v| v.parse().ok()).unwrap_or(1920);
    let h: usize = args.get(3).and_then(|v| v.parse().ok()).unwrap_or(1080);
    let accommodation: f64 = args.get(4).and_then(|v| v.parse().ok()).unwrap_or(0.0);
    let (img, mut depth) = scene::ground_plane(w, h);
    if mode == "write" {
        let dir = std::path::PathBuf::from(args.get(4).map_or(".", String::as_str));
        let rgb = img.to_interleaved();
        std::fs::write(dir.join("ground.npy"), npy_f32(&[h, w, 3], &rgb)).unwrap();
        let d = npy_f32(&[h, w], depth.diopters());
        std::fs::write(dir.join("ground-depth.npy"), d).unwrap();
        println!(
            "wrote {} (render with --depth-unit diopters --arcmin-per-px {})",
            dir.display(),
            img.arcmin_per_px()
        );
        return;
    }
    if mode == "flat" {
        depth = DepthMap::uniform(w, h, 1.0).unwrap();
    }
    let planes = scene::planes(&depth, img.arcmin_per_px(), accommodation);
    let settings = if mode == "naive" {
        RenderSettings::naive()
    } else {
        RenderSettings::default()
    };
    let t = Instant::now();
    let out = render(&img, &depth, &planes, &settings, &|_, _| {}).unwrap();
    let secs = t.elapsed().as_secs_f64();
    let reduced = out
        .layers
        .iter()
        .filter(|l| l.reduce.iter().any(|&f| f > 1))
        .count();
    let area: usize = out
        .layers
        .iter()
        .map(|l| l.region.width() * l.region.height())
        .sum();
    println!(
        "{mode} {w}x{h}: {secs:.3} s, {} planes ({reduced} reduced), {:.1} frames of layer area, \
         {:.1} ms/plane, peak {:.0} MB, threads {}",
        out.layers.len(),
        area as f64 / (w * h) as f64,
        1e3 * secs / out.layers.len() as f64,
        scene::peak_rss_mb(),
        rayon::current_num_threads()
    );
}
