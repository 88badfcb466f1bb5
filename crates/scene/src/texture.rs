//! Surface textures: solid colour, checkerboard, value noise, and rasters (a chart or an image).
//!
//! Conventions: colours are linear-light RGB. A texture is looked up at texture coordinates in
//! metres from the surface's top-left corner, x to the right and y down along the surface.
//! Rasters are sampled bilinearly between texel centres; texel `(0, 0)` covers
//! `[0, texel_m) x [0, texel_m)`.

use std::sync::Arc;

/// Linear RGB.
pub type Rgb = [f32; 3];

/// A linear-light RGB raster, row-major, interleaved.
#[derive(Debug, Clone, PartialEq)]
pub struct RgbRaster {
    /// Width in texels.
    pub width: usize,
    /// Height in texels.
    pub height: usize,
    /// `width * height * 3` values.
    pub data: Vec<f32>,
}

impl RgbRaster {
    fn texel(&self, x: usize, y: usize) -> Rgb {
        let i = 3 * (y * self.width + x);
        [self.data[i], self.data[i + 1], self.data[i + 2]]
    }
}

/// What a raster shows beyond its edges.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Beyond {
    /// A plain colour (a chart's paper).
    Color(Rgb),
    /// The raster repeats (tiles).
    Repeat,
}

/// A surface texture.
#[derive(Debug, Clone, PartialEq)]
pub enum Texture {
    /// One colour.
    Solid(Rgb),
    /// Squares of side `size_m`, alternating two colours; the top-left square has the first.
    Checker { size_m: f64, colors: [Rgb; 2] },
    /// Smooth value noise with features about `scale_m` across, summed over `octaves` (each
    /// half the size and half the weight of the last), blending two colours.
    Noise {
        scale_m: f64,
        seed: u64,
        octaves: u32,
        colors: [Rgb; 2],
    },
    /// A raster whose top-left corner is at `origin_m` and whose texels are `texel_m` metres
    /// wide and tall.
    Raster {
        raster: Arc<RgbRaster>,
        origin_m: [f64; 2],
        texel_m: [f64; 2],
        beyond: Beyond,
    },
}

impl Texture {
    /// The colour at texture coordinates `(x, y)` in metres (x right, y down).
    pub fn sample(&self, x_m: f64, y_m: f64) -> Rgb {
        match self {
            Texture::Solid(c) => *c,
            Texture::Checker { size_m, colors } => {
                let k = (x_m / size_m).floor() as i64 + (y_m / size_m).floor() as i64;
                colors[k.rem_euclid(2) as usize]
            }
            Texture::Noise {
                scale_m,
                seed,
                octaves,
                colors,
            } => {
                let f = fbm(x_m / scale_m, y_m / scale_m, *seed, *octaves) as f32;
                mix(colors[0], colors[1], f)
            }
            Texture::Raster {
                raster,
                origin_m,
                texel_m,
                beyond,
            } => sample_raster(
                raster,
                (x_m - origin_m[0]) / texel_m[0],
                (y_m - origin_m[1]) / texel_m[1],
                *beyond,
            ),
        }
    }
}

impl Texture {
    /// The colours this texture can show: every colour it returns is one of these or a blend
    /// of them (value noise and bilinear lookup blend with weights in `0..1`), so the
    /// brightest of them is the brightest it shows.
    fn palette(&self) -> impl Iterator<Item = Rgb> + '_ {
        let (listed, beyond): (&[f32], Option<Rgb>) = match self {
            Texture::Solid(c) => (c, None),
            Texture::Checker { colors, .. } | Texture::Noise { colors, .. } => {
                (colors.as_flattened(), None)
            }
            Texture::Raster { raster, beyond, .. } => (
                &raster.data,
                match beyond {
                    Beyond::Color(c) => Some(*c),
                    Beyond::Repeat => None,
                },
            ),
        };
        listed
            .chunks_exact(3)
            .map(|c| [c[0], c[1], c[2]])
            .chain(beyond)
    }

    /// The luminance (Rec.709 `Y`, relative to white) of the brightest colour this texture
    /// shows, and its largest colour component.
    pub fn peak(&self) -> (f64, f64) {
        self.palette().fold((0.0, 0.0), |(y, m), c| {
            let top = c.iter().fold(0.0f32, |a, &v| a.max(v)) as f64;
            (y.max(crate::luminance::rec709_y(c)), m.max(top))
        })
    }

    /// The same texture with every colour multiplied by `k`.
    pub fn scaled(&self, k: f32) -> Texture {
        let times = |c: Rgb| c.map(|v| v * k);
        match self {
            Texture::Solid(c) => Texture::Solid(times(*c)),
            Texture::Checker { size_m, colors } => Texture::Checker {
                size_m: *size_m,
                colors: colors.map(times),
            },
            Texture::Noise {
                scale_m,
                seed,
                octaves,
                colors,
            } => Texture::Noise {
                scale_m: *scale_m,
                seed: *seed,
                octaves: *octaves,
                colors: colors.map(times),
            },
            Texture::Raster {
                raster,
                origin_m,
                texel_m,
                beyond,
            } => Texture::Raster {
                raster: Arc::new(RgbRaster {
                    width: raster.width,
                    height: raster.height,
                    data: raster.data.iter().map(|v| v * k).collect(),
                }),
                origin_m: *origin_m,
                texel_m: *texel_m,
                beyond: match beyond {
                    Beyond::Color(c) => Beyond::Color(times(*c)),
                    Beyond::Repeat => Beyond::Repeat,
                },
            },
        }
    }
}

fn mix(a: Rgb, b: Rgb, t: f32) -> Rgb {
    [
        a[0] + (b[0] - a[0]) * t,
        a[1] + (b[1] - a[1]) * t,
        a[2] + (b[2] - a[2]) * t,
    ]
}

/// Bilinear lookup at texel coordinates (texel centres at `k + 0.5`).
fn sample_raster(r: &RgbRaster, tx: f64, ty: f64, beyond: Beyond) -> Rgb {
    let (w, h) = (r.width as f64, r.height as f64);
    if let Beyond::Color(c) = beyond {
        if !(0.0..w).contains(&tx) || !(0.0..h).contains(&ty) {
            return c;
        }
    }
    let (fx, fy) = (tx - 0.5, ty - 0.5);
    let (x0, y0) = (fx.floor(), fy.floor());
    let (ax, ay) = ((fx - x0) as f32, (fy - y0) as f32);
    let index = |k: f64, n: usize| -> usize {
        match beyond {
            Beyond::Repeat => (k as i64).rem_euclid(n as i64) as usize,
            Beyond::Color(_) => k.clamp(0.0, (n - 1) as f64) as usize,
        }
    };
    let (xa, xb) = (index(x0, r.width), index(x0 + 1.0, r.width));
    let (ya, yb) = (index(y0, r.height), index(y0 + 1.0, r.height));
    let top = mix(r.texel(xa, ya), r.texel(xb, ya), ax);
    let bottom = mix(r.texel(xa, yb), r.texel(xb, yb), ax);
    mix(top, bottom, ay)
}

/// A lattice value in `0..1` for integer coordinates and a seed (SplitMix64 finaliser).
fn lattice(ix: i64, iy: i64, seed: u64) -> f64 {
    let mut z = seed
        ^ (ix as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ (iy as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64
}

/// Value noise in `0..1`: lattice values blended with a C1 smoothstep.
fn value_noise(x: f64, y: f64, seed: u64) -> f64 {
    let (x0, y0) = (x.floor(), y.floor());
    let s = |t: f64| t * t * (3.0 - 2.0 * t);
    let (sx, sy) = (s(x - x0), s(y - y0));
    let (ix, iy) = (x0 as i64, y0 as i64);
    let top = lattice(ix, iy, seed) * (1.0 - sx) + lattice(ix + 1, iy, seed) * sx;
    let bottom = lattice(ix, iy + 1, seed) * (1.0 - sx) + lattice(ix + 1, iy + 1, seed) * sx;
    top * (1.0 - sy) + bottom * sy
}

/// Fractal sum of value noise, normalised to `0..1`.
fn fbm(x: f64, y: f64, seed: u64, octaves: u32) -> f64 {
    let (mut sum, mut weight, mut total, mut f) = (0.0, 1.0, 0.0, 1.0);
    for o in 0..octaves.max(1) {
        sum += weight * value_noise(x * f, y * f, seed.wrapping_add(o as u64));
        total += weight;
        weight *= 0.5;
        f *= 2.0;
    }
    sum / total
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn checker_alternates_from_the_top_left() {
        let t = Texture::Checker {
            size_m: 0.1,
            colors: [[1.0; 3], [0.0; 3]],
        };
        assert_eq!(t.sample(0.05, 0.05), [1.0; 3]);
        assert_eq!(t.sample(0.15, 0.05), [0.0; 3]);
        assert_eq!(t.sample(0.15, 0.15), [1.0; 3]);
        assert_eq!(t.sample(-0.05, 0.05), [0.0; 3]);
    }

    #[test]
    fn raster_lookup_hits_texel_centres_and_interpolates_between() {
        let r = Arc::new(RgbRaster {
            width: 2,
            height: 1,
            data: vec![0.0, 0.0, 0.0, 1.0, 1.0, 1.0],
        });
        let t = Texture::Raster {
            raster: r,
            origin_m: [0.0, 0.0],
            texel_m: [1.0, 1.0],
            beyond: Beyond::Color([0.5; 3]),
        };
        assert_eq!(t.sample(0.5, 0.5), [0.0; 3]);
        assert_eq!(t.sample(1.5, 0.5), [1.0; 3]);
        assert_eq!(t.sample(1.0, 0.5), [0.5; 3]);
        assert_eq!(t.sample(2.5, 0.5), [0.5; 3]);
    }

    #[test]
    fn noise_is_smooth_deterministic_and_in_range() {
        let mut prev = fbm(0.0, 0.3, 9, 3);
        for k in 1..1000 {
            let v = fbm(k as f64 * 0.01, 0.3, 9, 3);
            assert!((0.0..=1.0).contains(&v));
            assert!((v - prev).abs() < 0.05);
            prev = v;
        }
        assert_eq!(fbm(1.234, 5.6, 9, 3), fbm(1.234, 5.6, 9, 3));
        assert_ne!(fbm(1.234, 5.6, 9, 3), fbm(1.234, 5.6, 10, 3));
    }
}
