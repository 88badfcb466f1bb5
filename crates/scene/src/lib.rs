//! Synthetic scenes for vsi: flat objects at exact depths, their pinhole rendering with depth,
//! and the pupil-sampling reference renderer that the layered renderer is measured against.
//!
//! Conventions (see [`geometry`]): the pupil centre is the origin, `X` to the subject's right,
//! `Y` up, `Z` ahead; images are drawn as the subject sees the scene (columns to the right, rows
//! down) on a pinhole grid with equal tangent steps; depth is `Z` in metres; colours are linear
//! RGB, 1.0 being a white of [`Scene::white_cd_m2`] (objects given in cd/m2 are divided by
//! it, [`luminance`]). A scene file is parsed and fully resolved (units, defaults, textures loaded) before any
//! rendering, so every error names the file, the field and the value up front.

pub mod compare;
pub mod file;
pub mod geometry;
pub mod luminance;
pub mod pinhole;
pub mod reference;
pub mod texture;

pub use file::{load, parse, SceneError};
pub use geometry::{Hit, Shape, Surface, View};
pub use luminance::{DEFAULT_WHITE_CD_M2, MAX_LUMINANCE_CD_M2};
pub use pinhole::{rasterize, SceneImage};
pub use reference::{render_reference, ReferenceSettings, MAX_PUPIL_SAMPLES};
pub use texture::{Rgb, Texture};

use geometry::Vec3;

/// One flat object of a scene.
#[derive(Debug, Clone, PartialEq)]
pub struct Object {
    /// Name (from the file, or `object N`).
    pub name: String,
    /// Where it is.
    pub surface: Surface,
    /// What it looks like, in linear values relative to the scene's white.
    pub texture: Texture,
    /// The luminance in cd/m2 of its brightest colour when the file gave it
    /// (`luminance_cd_m2`: a lamp, a lit window), `None` for a colour relative to the white.
    /// The texture is already scaled to it; the rasterizer samples such objects more finely
    /// where they are small, so that a lamp keeps its light ([`pinhole`]).
    pub luminance_cd_m2: Option<f64>,
    /// Width and height in metres that texture coordinates are measured against: texture
    /// `(0, 0)` is the surface's top-left corner, `(w/2, h/2)` its centre.
    pub extent_m: [f64; 2],
}

impl Object {
    /// Colour at a hit on this object.
    pub fn color_at(&self, hit: &Hit) -> Rgb {
        self.texture.sample(
            hit.local_m[0] + 0.5 * self.extent_m[0],
            0.5 * self.extent_m[1] - hit.local_m[1],
        )
    }
}

/// A resolved scene, ready to render.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    /// Short name (the file's stem).
    pub name: String,
    /// Output pixel grid and field of view.
    pub view: View,
    /// Samples per pixel along each axis for antialiasing the colour image.
    pub supersample: usize,
    /// Colour where no object is hit (at infinite depth).
    pub background: Rgb,
    /// The luminance in cd/m2 that linear 1.0 stands for (what the scene was resolved with).
    pub white_cd_m2: f64,
    /// The objects, in file order.
    pub objects: Vec<Object>,
}

impl Scene {
    /// The nearest object hit by the ray `origin + t * direction` (`t > 0`), with the hit.
    pub fn trace(&self, origin: Vec3, direction: Vec3) -> Option<(&Object, Hit)> {
        self.trace_index(origin, direction)
            .map(|(i, hit)| (&self.objects[i], hit))
    }

    /// As [`Scene::trace`], with the object's index in [`Scene::objects`].
    pub fn trace_index(&self, origin: Vec3, direction: Vec3) -> Option<(usize, Hit)> {
        let mut best: Option<(usize, Hit)> = None;
        for (i, object) in self.objects.iter().enumerate() {
            if let Some(hit) = object.surface.intersect(origin, direction) {
                if best.as_ref().is_none_or(|(_, b)| hit.t < b.t) {
                    best = Some((i, hit));
                }
            }
        }
        best
    }

    /// The colour seen along a ray: the first surface hit, or the background.
    pub fn color_along(&self, origin: Vec3, direction: Vec3) -> Rgb {
        match self.trace(origin, direction) {
            Some((object, hit)) => object.color_at(&hit),
            None => self.background,
        }
    }
}
