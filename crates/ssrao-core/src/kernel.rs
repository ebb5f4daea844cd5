//! The AO kernel: the note's Section 3 algorithm, per pixel, on the CPU. This is the reference
//! every other implementation (the WGSL shader included) is tested against.
//!
//! For each covered pixel `p` (view-space position `P`, normal `N`):
//! 1. the integration radius is found (`MAX_LENGTH`, [`integration_radius`]) and B from Eq. 4;
//! 2. for each direction of Eq. 1, samples `o` are taken along the 2D ray at distances
//!    `t_1 < t_2 < ...` ([`tap_distances`]), snapped to the nearest pixel;
//! 3. the angular coefficient `c = (z_p - z_o) / |o - p|` is compared with the running maximum
//!    (starting at 0); only a sample that raises it is visible from `p` and contributes
//!    `max(0, N . (O - P) / |O - P|) / (B |O - P|^2 + 1)` (Eq. 3, 4), if its cosine exceeds
//!    `min_cos_angle`;
//! 4. each ray's sum is normalised (Eq. 2 or the author's hit count), rays are averaged (Eq. 1),
//!    and the result is mapped to accessibility.
//!
//! **Depth used by the horizon test.** The author compares window-space depth. Window depth is
//! affine in `1/z` for a perspective projection, and so is the depth of a 3D segment along its
//! projected 2D line; therefore `c_o >= max c_q` over the samples before `o` is *exactly* the
//! condition that the segment `P-O` passes in front of every sample in between. Any positive
//! affine map of window depth orders the coefficients identically, so ssrao uses the better
//! conditioned `key = 1/z` (perspective) or `key = -z` (orthographic), with `c = key_o - key_p`
//! over the pixel distance; background has `key = 0` (perspective) or `-inf`, which never counts.

use crate::camera::Camera;
use crate::directions::{direction_sets, set_index};
use crate::gbuffer::GBuffer;
use crate::params::{
    AoParams, ComputeSpace, NormalSource, Normalization, OcclusionTerm, OutputMapping, ParamError, RadiusMode,
};
use glam::{IVec2, Vec2, Vec3};
use rayon::prelude::*;
use std::borrow::Cow;

/// A single-channel float image (row-major, row 0 at the top).
#[derive(Clone, Debug, PartialEq)]
pub struct AoImage {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// One value per pixel. For AO: ambient accessibility, 1 = open, 0 = fully occluded;
    /// background pixels are 1.
    pub data: Vec<f32>,
}

impl AoImage {
    /// An image filled with `value`.
    pub fn filled(width: u32, height: u32, value: f32) -> AoImage {
        AoImage {
            width,
            height,
            data: vec![value; width as usize * height as usize],
        }
    }

    /// Value at pixel `(x, y)`.
    pub fn get(&self, x: u32, y: u32) -> f32 {
        self.data[y as usize * self.width as usize + x as usize]
    }
}

/// Why the kernel could not run.
#[derive(Debug, thiserror::Error)]
pub enum AoError {
    /// A parameter is out of range.
    #[error(transparent)]
    Param(#[from] ParamError),
    /// The G-buffer and the camera disagree on the image size.
    #[error("G-buffer is {gbuffer_width}x{gbuffer_height} but the camera viewport is {camera_width}x{camera_height}")]
    SizeMismatch {
        /// G-buffer width.
        gbuffer_width: u32,
        /// G-buffer height.
        gbuffer_height: u32,
        /// Camera width.
        camera_width: u32,
        /// Camera height.
        camera_height: u32,
    },
    /// The scene bounding radius is not a positive finite number.
    #[error("scene bounding radius must be a finite number > 0, got {0}")]
    BoundingRadius(f32),
}

/// Work counters of one kernel run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct AoStats {
    /// Depth fetches along rays (the benchmark's "taps").
    pub taps: u64,
    /// Samples that passed the horizon test and were evaluated with Eq. 3.
    pub visible_samples: u64,
}

/// The integration radius at one shaded point, after the pixel clamp.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Radius {
    /// Ray length in pixels, clamped to `[1, max_radius_px]`.
    pub pixels: f32,
    /// World radius scaled by the same clamp factor (`d_max` of Eq. 4).
    pub world: f32,
}

/// `MAX_LENGTH` at a point of linear depth `depth`, by the parameters' radius mode, with the
/// author's clamp: the pixel radius is clamped to `[1, max_radius_px]` and the world radius is
/// scaled by the same factor.
pub fn integration_radius(params: &AoParams, camera: &Camera, bounding_radius: f32, depth: f32) -> Radius {
    let pixels_per_unit = camera.pixels_per_unit(depth);
    let (world, pixels) = match params.radius {
        RadiusMode::ObjectFraction(f) => {
            let world = f * bounding_radius;
            (world, world * pixels_per_unit)
        }
        RadiusMode::ViewFraction(f) => {
            let pixels = f * camera.viewport_diagonal();
            (pixels / pixels_per_unit, pixels)
        }
        RadiusMode::World(r) => (r, r * pixels_per_unit),
    };
    let clamped = pixels.clamp(1.0, params.max_radius_px);
    Radius {
        pixels: clamped,
        world: world * clamped / pixels.max(1e-30),
    }
}

/// Distances along a ray (pixels) of its samples: `t_1 = s`, `t_{j+1} = t_j + s + k t_j^2`
/// (the note's `step(d) = k d^2` on top of the base step `s`), while `t <= radius` and at most
/// `steps` samples. `s = step_px`, or `radius / steps` when `step_px` is 0.
pub fn tap_distances(params: &AoParams, radius_px: f32, out: &mut Vec<f32>) {
    out.clear();
    let base = if params.step_px > 0.0 {
        params.step_px
    } else {
        radius_px / params.steps as f32
    };
    // A relative slack keeps the last of `steps` equal steps despite rounding.
    let limit = radius_px * (1.0 + 1e-5);
    let mut t = base;
    while t <= limit && out.len() < params.steps as usize {
        out.push(t);
        t += base + params.step_growth * t * t;
    }
}

/// Horizon key of a linear depth (see the module docs): larger is closer to the viewer.
#[inline]
fn horizon_key(depth: f32, perspective: bool) -> f32 {
    match (depth.is_finite(), perspective) {
        (true, true) => 1.0 / depth,
        (true, false) => -depth,
        (false, true) => 0.0,
        (false, false) => f32::NEG_INFINITY,
    }
}

/// Maps averaged occlusion to accessibility (1 = open).
#[inline]
pub fn map_occlusion(params: &AoParams, occlusion: f32) -> f32 {
    let x = (occlusion * params.occlusion_factor).clamp(0.0, 1.0);
    match params.mapping {
        OutputMapping::Smoothstep => 1.0 - x * x * (3.0 - 2.0 * x),
        OutputMapping::Linear => 1.0 - x,
    }
}

/// Everything a frame precomputes once for all pixels.
struct Frame<'a> {
    gbuffer: &'a GBuffer,
    camera: &'a Camera,
    params: &'a AoParams,
    bounding_radius: f32,
    keys: Vec<f32>,
    normals: Cow<'a, [Vec3]>,
    direction_sets: Vec<Vec<Vec2>>,
}

/// Computes the AO image of a G-buffer. `bounding_radius` is the scene's bounding-sphere radius
/// (used by [`RadiusMode::ObjectFraction`]).
pub fn compute_ao(
    gbuffer: &GBuffer,
    camera: &Camera,
    bounding_radius: f32,
    params: &AoParams,
) -> Result<AoImage, AoError> {
    compute_ao_with_stats(gbuffer, camera, bounding_radius, params).map(|(image, _)| image)
}

/// [`compute_ao`] that also returns work counters.
pub fn compute_ao_with_stats(
    gbuffer: &GBuffer,
    camera: &Camera,
    bounding_radius: f32,
    params: &AoParams,
) -> Result<(AoImage, AoStats), AoError> {
    params.validate()?;
    if gbuffer.width != camera.width || gbuffer.height != camera.height {
        return Err(AoError::SizeMismatch {
            gbuffer_width: gbuffer.width,
            gbuffer_height: gbuffer.height,
            camera_width: camera.width,
            camera_height: camera.height,
        });
    }
    if !(bounding_radius.is_finite() && bounding_radius > 0.0) {
        return Err(AoError::BoundingRadius(bounding_radius));
    }
    let perspective = camera.is_perspective();
    let frame = Frame {
        gbuffer,
        camera,
        params,
        bounding_radius,
        keys: gbuffer.depth.iter().map(|&d| horizon_key(d, perspective)).collect(),
        normals: match params.normals {
            NormalSource::GBuffer => Cow::Borrowed(&gbuffer.normal),
            NormalSource::Depth => Cow::Owned(gbuffer.normals_from_depth(camera)),
        },
        direction_sets: direction_sets(params),
    };
    let width = gbuffer.width as usize;
    let mut data = vec![1.0f32; gbuffer.len()];
    let stats = data
        .par_chunks_mut(width.max(1))
        .enumerate()
        .map(|(y, row)| {
            let mut taps = Vec::with_capacity(params.steps as usize);
            let mut stats = AoStats::default();
            for (x, out) in row.iter_mut().enumerate() {
                let index = y * width + x;
                if gbuffer.is_covered(index) {
                    *out = match &gbuffer.position {
                        Some(positions) => {
                            frame.pixel(&StoredPositions(positions), x as u32, y as u32, &mut taps, &mut stats)
                        }
                        None => frame.pixel(
                            &DepthPositions(gbuffer, camera),
                            x as u32,
                            y as u32,
                            &mut taps,
                            &mut stats,
                        ),
                    };
                }
            }
            stats
        })
        .reduce(AoStats::default, |a, b| AoStats {
            taps: a.taps + b.taps,
            visible_samples: a.visible_samples + b.visible_samples,
        });
    Ok((
        AoImage {
            width: gbuffer.width,
            height: gbuffer.height,
            data,
        },
        stats,
    ))
}

/// The screen-space frame of one shaded point (the note's "all the computation can be carried
/// on in screen space"): coordinates `(u, v, W)` with `u, v` in pixels (v up) and
/// `W = key * K`, where `key` is the horizon key (`1/z` or `-z`) and `K = z_p f` (perspective) or
/// the pixel scale (orthographic) makes W locally match pixels. A projective map sends planes to
/// planes, so a view-space plane `n . X = n . P` is a plane here too, with normal
/// `(n_x, n_y, -(n . P) / z_p)` (perspective) or `n` (orthographic): an open plane stays exactly
/// unoccluded, and no sample needs unprojecting.
struct ScreenFrame {
    key_scale: f32,
    depth: f32,
    perspective: bool,
    normal: Vec3,
}

impl ScreenFrame {
    fn new(camera: &Camera, p: Vec3, n: Vec3, depth: f32, pixels_per_unit: f32) -> ScreenFrame {
        let perspective = camera.is_perspective();
        let key_scale = if perspective {
            depth * depth * pixels_per_unit
        } else {
            pixels_per_unit
        };
        let mut frame = ScreenFrame {
            key_scale,
            depth,
            perspective,
            normal: Vec3::ZERO,
        };
        frame.normal = frame.normal_of(n, p);
        frame
    }

    /// Screen-space normal of the plane through view-space point `x` with view normal `n`.
    #[inline]
    fn normal_of(&self, n: Vec3, x: Vec3) -> Vec3 {
        if self.perspective {
            Vec3::new(n.x, n.y, -n.dot(x) / self.depth).normalize_or_zero()
        } else {
            n
        }
    }

    /// `O - P` in screen space from the pixel offset (rows grow downwards) and the key difference.
    #[inline]
    fn offset(&self, offset: IVec2, key_difference: f32) -> Vec3 {
        Vec3::new(offset.x as f32, -(offset.y as f32), key_difference * self.key_scale)
    }
}

/// Where view-space positions come from: the MRT path or the depth-only path.
trait PositionSource {
    fn at(&self, x: u32, y: u32, index: usize) -> Vec3;
}

struct StoredPositions<'a>(&'a [Vec3]);

impl PositionSource for StoredPositions<'_> {
    #[inline]
    fn at(&self, _x: u32, _y: u32, index: usize) -> Vec3 {
        self.0[index]
    }
}

struct DepthPositions<'a>(&'a GBuffer, &'a Camera);

impl PositionSource for DepthPositions<'_> {
    #[inline]
    fn at(&self, x: u32, y: u32, index: usize) -> Vec3 {
        self.1.unproject(x, y, self.0.depth[index])
    }
}

impl Frame<'_> {
    /// Accessibility of one covered pixel.
    fn pixel<P: PositionSource>(&self, positions: &P, x: u32, y: u32, taps: &mut Vec<f32>, stats: &mut AoStats) -> f32 {
        let gb = self.gbuffer;
        let params = self.params;
        let (width, height) = (gb.width as i32, gb.height as i32);
        let index = gb.index(x, y);
        let depth = gb.depth[index];
        let key_p = self.keys[index];
        let p = positions.at(x, y, index);
        let n = self.normals[index];
        let radius = integration_radius(params, self.camera, self.bounding_radius, depth);
        let b = params.falloff_b(radius.world);
        let pixels_per_unit = self.camera.pixels_per_unit(depth);
        let screen = ScreenFrame::new(self.camera, p, n, depth, pixels_per_unit);
        tap_distances(params, radius.pixels, taps);
        let planned = taps.len().max(1) as f32;
        let dirs = &self.direction_sets[set_index(self.direction_sets.len(), x, y)];
        let origin = IVec2::new(x as i32, y as i32);
        let mut total = 0.0f32;
        for dir in dirs {
            let mut horizon = 0.0f32;
            let mut sum = 0.0f32;
            let mut hits = 0u32;
            for &t in taps.iter() {
                let offset = (*dir * t).round().as_ivec2();
                if offset == IVec2::ZERO {
                    continue;
                }
                let q = origin + offset;
                if q.x < 0 || q.y < 0 || q.x >= width || q.y >= height {
                    break;
                }
                stats.taps += 1;
                let q_index = q.y as usize * width as usize + q.x as usize;
                let pixel_distance = offset.as_vec2().length();
                let coefficient = (self.keys[q_index] - key_p) / pixel_distance;
                if coefficient <= horizon {
                    continue;
                }
                horizon = coefficient;
                stats.visible_samples += 1;
                let (cosine, distance_sq) = match params.space {
                    ComputeSpace::World => {
                        let to_occluder = positions.at(q.x as u32, q.y as u32, q_index) - p;
                        let distance_sq = to_occluder.length_squared();
                        if distance_sq <= 0.0 {
                            continue;
                        }
                        let unit = to_occluder / distance_sq.sqrt();
                        let cosine = match params.term {
                            OcclusionTerm::Direction => n.dot(unit),
                            OcclusionTerm::OccluderNormal => -self.normals[q_index].dot(unit),
                        };
                        (cosine, distance_sq)
                    }
                    ComputeSpace::Screen => {
                        let to_occluder = screen.offset(offset, self.keys[q_index] - key_p);
                        let length_sq = to_occluder.length_squared();
                        if length_sq <= 0.0 {
                            continue;
                        }
                        let unit = to_occluder / length_sq.sqrt();
                        let cosine = match params.term {
                            OcclusionTerm::Direction => screen.normal.dot(unit),
                            OcclusionTerm::OccluderNormal => {
                                let o = positions.at(q.x as u32, q.y as u32, q_index);
                                -screen.normal_of(self.normals[q_index], o).dot(unit)
                            }
                        };
                        (cosine, length_sq / (pixels_per_unit * pixels_per_unit))
                    }
                };
                if cosine > params.min_cos_angle {
                    sum += cosine / (b * distance_sq + 1.0);
                    hits += 1;
                }
            }
            total += match params.normalization {
                Normalization::Hits => sum / hits.max(1) as f32,
                Normalization::Steps => sum / planned,
            };
        }
        map_occlusion(params, total / dirs.len() as f32)
    }
}
