//! What a frame sets up once for all its pixels ([`Frame`]: the horizon keys, the normals, the
//! tap tables, the camera's constants) and what every estimator needs about one shaded point
//! ([`Shaded`]: its position, normal, integration radius and Eq. 4's B), with the two places
//! positions come from (stored in the G-buffer or unprojected from depth).

use super::taps::{radius_slot, TableSet, TapTable, RADIUS_QUANTUM};
use super::SimdLevel;
use crate::camera::Camera;
use crate::directions::{set_index, step_jitter};
use crate::gbuffer::GBuffer;
use crate::params::{AoParams, ComputeSpace, NormalSource, OutputMapping, RadiusMode};
use glam::{IVec2, Vec2, Vec3};
use rayon::prelude::*;
use std::borrow::Cow;

/// The integration radius at one shaded point, after the pixel clamp.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Radius {
    /// Ray length in pixels, clamped to `[1, max_radius_px]`.
    pub pixels: f32,
    /// World radius scaled by the same clamp factor (`d_max` of Eq. 4).
    pub world: f32,
}

/// `MAX_LENGTH` at a point of linear depth `depth`, by the parameters' radius mode, with the
/// author's clamp: the pixel radius is clamped to `[1, max_radius_px]` (of the camera's frame
/// height, [`AoParams::max_radius_px_for`]) and the world radius is scaled by the same factor.
pub fn integration_radius(params: &AoParams, camera: &Camera, bounding_radius: f32, depth: f32) -> Radius {
    integration_radius_at(
        &params.with_clamp_for(camera.height),
        camera.pixels_per_unit(depth),
        camera.viewport_diagonal(),
        bounding_radius,
    )
}

/// [`integration_radius`] from the pixels-per-unit at the shaded point and the viewport diagonal.
#[inline]
pub(crate) fn integration_radius_at(
    params: &AoParams,
    pixels_per_unit: f32,
    diagonal: f32,
    bounding_radius: f32,
) -> Radius {
    let (world, pixels) = match params.radius {
        RadiusMode::ObjectFraction(f) => {
            let world = f * bounding_radius;
            (world, world * pixels_per_unit)
        }
        RadiusMode::ViewFraction(f) => {
            let pixels = f * diagonal;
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

/// Horizon key of a linear depth (see the module docs): larger is closer to the viewer.
#[inline]
pub(crate) fn horizon_key(depth: f32, perspective: bool) -> f32 {
    match (depth.is_finite(), perspective) {
        (true, true) => 1.0 / depth,
        (true, false) => -depth,
        (false, true) => 0.0,
        (false, false) => f32::NEG_INFINITY,
    }
}

/// [`horizon_key`] of every pixel into `keys` (resized), in parallel (written branch-free so that
/// it vectorises).
pub(crate) fn horizon_keys(depth: &[f32], perspective: bool, keys: &mut Vec<f32>) {
    keys.resize(depth.len(), 0.0);
    keys.par_chunks_mut(1 << 14)
        .zip(depth.par_chunks(1 << 14))
        .for_each(|(keys, depth)| {
            for (key, &d) in keys.iter_mut().zip(depth) {
                let finite = d.is_finite();
                *key = match perspective {
                    true => {
                        if finite {
                            1.0 / d
                        } else {
                            0.0
                        }
                    }
                    false => {
                        if finite {
                            -d
                        } else {
                            f32::NEG_INFINITY
                        }
                    }
                };
            }
        });
}
/// Maps averaged occlusion to accessibility (1 = open): the occlusion factor, then the output
/// mapping.
#[inline]
pub fn map_occlusion(params: &AoParams, occlusion: f32) -> f32 {
    let x = (occlusion * params.occlusion_factor).clamp(0.0, 1.0);
    match params.mapping {
        OutputMapping::Smoothstep => 1.0 - x * x * (3.0 - 2.0 * x),
        OutputMapping::Linear => 1.0 - x,
    }
}

/// Everything a frame precomputes once for all pixels.
pub(crate) struct Frame<'a> {
    pub(crate) gbuffer: &'a GBuffer,
    pub(crate) camera: &'a Camera,
    pub(crate) params: &'a AoParams,
    pub(crate) bounding_radius: f32,
    /// The horizon keys, row-major (empty for the visibility estimators, which read depths).
    pub(crate) keys: Vec<f32>,
    pub(crate) normals: Cow<'a, [Vec3]>,
    /// Direction sets and tap tables (kept by the caller's kernel across frames).
    pub(crate) table_set: &'a TableSet,
    /// The instruction set the frame runs at (chosen once by the dispatcher; the specification
    /// ignores it).
    pub(crate) simd: SimdLevel,
    /// Pixels per world unit at depth 1 (perspective) or everywhere (orthographic).
    pub(crate) pixel_scale: f32,
    /// Viewport diagonal in pixels.
    pub(crate) diagonal: f32,
    /// [`Camera::view_plane_pixel_step`]: how the visibility estimators reconstruct their samples.
    pub(crate) plane_step: Vec2,
    /// [`Camera::view_plane_coords`] is the pixel's NDC times this (cached: it costs a tangent).
    pub(crate) plane_half: Vec2,
    /// How far the view plane's corner lies from the axis, `|(plane_half, 1)|` (perspective,
    /// at unit depth) or `|plane_half|` (orthographic): the extent of the bitmask row marches'
    /// rise floor.
    pub(crate) plane_extent: f32,
    /// The shorter side of a pixel on the view plane, `min(|plane_step.x|, |plane_step.y|)`.
    pub(crate) min_plane_step: f32,
}

/// The screen-space frame of one shaded point (the note's "all the computation can be carried
/// on in screen space"): coordinates `(u, v, W)` with `u, v` in pixels (v up) and
/// `W = key * K`, where `key` is the horizon key (`1/z` or `-z`) and `K = z_p f` (perspective) or
/// the pixel scale (orthographic) makes W locally match pixels. A projective map sends planes to
/// planes, so a view-space plane `n . X = n . P` is a plane here too, with normal
/// `(n_x, n_y, -(n . P) / z_p)` (perspective) or `n` (orthographic): an open plane stays exactly
/// unoccluded, and no sample needs unprojecting.
#[derive(Clone, Copy, Default)]
pub(crate) struct ScreenFrame {
    pub(crate) key_scale: f32,
    pub(crate) depth: f32,
    pub(crate) perspective: bool,
    pub(crate) normal: Vec3,
}

impl ScreenFrame {
    /// The frame of the shaded point `p` with normal `n` at linear `depth`.
    pub(crate) fn new(camera: &Camera, p: Vec3, n: Vec3, depth: f32, pixels_per_unit: f32) -> ScreenFrame {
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
    pub(crate) fn normal_of(&self, n: Vec3, x: Vec3) -> Vec3 {
        if self.perspective {
            Vec3::new(n.x, n.y, -n.dot(x) / self.depth).normalize_or_zero()
        } else {
            n
        }
    }

    /// `O - P` in screen space from the pixel offset (rows grow downwards) and the key difference.
    #[inline]
    pub(crate) fn offset(&self, offset: IVec2, key_difference: f32) -> Vec3 {
        Vec3::new(offset.x as f32, -(offset.y as f32), key_difference * self.key_scale)
    }
}

/// Where view-space positions come from: the MRT path or the depth-only path.
pub(crate) trait PositionSource {
    /// The view-space position of pixel `(x, y)`, row-major index `index`.
    fn at(&self, x: u32, y: u32, index: usize) -> Vec3;
    /// The stored positions, when there are any (lets the SIMD path gather them).
    fn stored(&self) -> Option<&[Vec3]> {
        None
    }
}

/// Positions stored in the G-buffer (the MRT path).
pub(crate) struct StoredPositions<'a>(pub(crate) &'a [Vec3]);

impl PositionSource for StoredPositions<'_> {
    #[inline]
    fn at(&self, _x: u32, _y: u32, index: usize) -> Vec3 {
        self.0[index]
    }
    fn stored(&self) -> Option<&[Vec3]> {
        Some(self.0)
    }
}

/// Positions unprojected from depth.
pub(crate) struct DepthPositions<'a>(pub(crate) &'a GBuffer, pub(crate) &'a Camera);

impl PositionSource for DepthPositions<'_> {
    #[inline]
    fn at(&self, x: u32, y: u32, index: usize) -> Vec3 {
        self.1.unproject(x, y, self.0.depth[index])
    }
}

/// Everything about the shaded pixel that its samples need.
#[derive(Clone, Copy)]
pub(crate) struct Shaded {
    pub(crate) index: usize,
    pub(crate) key: f32,
    pub(crate) position: Vec3,
    pub(crate) normal: Vec3,
    pub(crate) falloff_b: f32,
    pub(crate) pixels_per_unit: f32,
    pub(crate) screen: ScreenFrame,
}

impl<'a> Frame<'a> {
    /// A frame for `params` (clamp resolved) on `gbuffer`, with the horizon `keys` the dispatcher
    /// built for it, the tap tables of `table_set`, run at `simd` (at most what the CPU has).
    pub(crate) fn new(
        gbuffer: &'a GBuffer,
        camera: &'a Camera,
        bounding_radius: f32,
        params: &'a AoParams,
        table_set: &'a TableSet,
        keys: Vec<f32>,
        simd: SimdLevel,
    ) -> Frame<'a> {
        let (plane_step, plane_half) = (camera.view_plane_pixel_step(), camera.view_plane_coords_scale());
        Frame {
            gbuffer,
            camera,
            params,
            bounding_radius,
            keys,
            normals: match params.normals {
                NormalSource::GBuffer => Cow::Borrowed(&gbuffer.normal),
                NormalSource::Depth => Cow::Owned(gbuffer.normals_from_depth(camera)),
            },
            table_set,
            simd,

            pixel_scale: camera.pixels_per_unit(1.0),
            diagonal: camera.viewport_diagonal(),
            plane_step,
            plane_half,
            plane_extent: if camera.is_perspective() {
                plane_half.extend(1.0).length()
            } else {
                plane_half.length()
            },
            min_plane_step: plane_step.x.abs().min(plane_step.y.abs()),
        }
    }

    /// The shaded point of covered pixel `(x, y)`: its linear depth, horizon key, view-space
    /// position and normal.
    #[inline(always)]
    pub(crate) fn pixel_point<P: PositionSource>(&self, positions: &P, x: u32, y: u32) -> (f32, f32, Vec3, Vec3) {
        let index = self.gbuffer.index(x, y);
        // The visibility estimators read no keys, and none are built for them.
        let key = self.keys.get(index).copied().unwrap_or(0.0);
        (
            self.gbuffer.depth[index],
            key,
            positions.at(x, y, index),
            self.normals[index],
        )
    }

    /// What every path needs about a shaded point (view-space `position` and `normal`, linear
    /// `depth`, horizon `key`) whose samples are taken around pixel `(x, y)`: the integration
    /// radius, B of Eq. 4 and the tap table of its radius and direction set.
    #[inline(always)]
    pub(crate) fn setup(
        &self,
        x: u32,
        y: u32,
        depth: f32,
        key: f32,
        position: Vec3,
        normal: Vec3,
    ) -> (Shaded, &TapTable, f32) {
        let gb = self.gbuffer;
        let params = self.params;
        let (pixels_per_unit, radius) = self.radius_at(depth);
        let shaded = Shaded {
            index: gb.index(x, y),
            key,
            position,
            normal,
            falloff_b: params.falloff_b(radius.world),
            pixels_per_unit,
            screen: if params.space == ComputeSpace::Screen {
                ScreenFrame::new(self.camera, position, normal, depth, pixels_per_unit)
            } else {
                ScreenFrame::default()
            },
        };
        let set = set_index(self.table_set.direction_sets.len(), x, y);
        let table = self.table(set, radius_slot(radius.pixels));
        (shaded, table, radius.world)
    }

    /// Pixels per world unit at a shaded point of linear `depth`, and its integration radius.
    #[inline(always)]
    pub(crate) fn radius_at(&self, depth: f32) -> (f32, Radius) {
        // Same value as `Camera::pixels_per_unit(depth)`, without its per-call tangent.
        let pixels_per_unit = if self.camera.is_perspective() {
            self.pixel_scale / depth
        } else {
            self.pixel_scale
        };
        (
            pixels_per_unit,
            integration_radius_at(self.params, pixels_per_unit, self.diagonal, self.bounding_radius),
        )
    }

    /// The tap table of direction set `set` at radius slot `radius_slot` (built on first use).
    #[inline]
    pub(crate) fn table(&self, set: usize, radius_slot: usize) -> &TapTable {
        self.table_set.tables[radius_slot * self.table_set.direction_sets.len() + set].get_or_init(|| {
            Box::new(TapTable::new(
                self.params,
                &self.table_set.direction_sets[set],
                radius_slot as f32 * RADIUS_QUANTUM,
                step_jitter(self.table_set.direction_sets.len(), set),
                self.gbuffer.width as usize,
            ))
        })
    }

    /// Whether every sample of `table` around pixel `(x, y)` lies inside the image.
    #[inline]
    pub(crate) fn is_interior(&self, table: &TapTable, x: u32, y: u32) -> bool {
        let (x, y, r) = (x as i32, y as i32, table.reach);
        x >= r && y >= r && x + r < self.gbuffer.width as i32 && y + r < self.gbuffer.height as i32
    }
}
