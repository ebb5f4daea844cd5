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
//! The truth-matched estimators march the same tap tables and integrate cosine-weighted
//! visibility in closed form: the horizon integral keeps the highest sample per direction, the
//! visibility bitmask the sectors its samples hide; ARCHITECTURE.md explains both.
//!
//! **Depth used by the horizon test.** The author compares window-space depth. Window depth is
//! affine in `1/z` for a perspective projection, and so is the depth of a 3D segment along its
//! projected 2D line; therefore `c_o >= max c_q` over the samples before `o` is *exactly* the
//! condition that the segment `P-O` passes in front of every sample in between. Any positive
//! affine map of window depth orders the coefficients identically, so ssrao uses the better
//! conditioned `key = 1/z` (perspective) or `key = -z` (orthographic), with `c = key_o - key_p`
//! over the pixel distance; background has `key = 0` (perspective) or `-inf`, which never counts.
//!
//! **Layout.** `taps` places the samples and `frame` sets up a frame and its shaded points;
//! `spec` holds each estimator's specification (scalar, one sample at a time, no SIMD) and
//! `simd` their x86-64 paths, which compute the same bits. [`AoKernel`] owns what is kept
//! between frames (tap tables, buffers), and its dispatcher chooses the path once per frame from
//! the estimator, the instruction set and the inputs.

mod frame;
pub mod half;
mod spec;
mod taps;

#[cfg(target_arch = "x86_64")]
mod simd;

pub use frame::{integration_radius, map_occlusion, Radius};
pub use spec::bitmask::RUN_LINK;
pub use spec::march::TANGENT_EPSILON;
pub use spec::slice::{acos_poly, BITMASK_SECTORS};
pub use taps::{quantized_radius, sample_offset, tap_distances, tap_distances_jittered, RADIUS_QUANTUM};

use crate::camera::Camera;
use crate::gbuffer::GBuffer;
use crate::params::{AoParams, ComputeSpace, Estimator, OcclusionTerm, ParamError, Resolution};
use frame::{horizon_keys, DepthPositions, Frame, PositionSource, StoredPositions};
use glam::Vec3;
use rayon::prelude::*;
use std::sync::OnceLock;
use taps::{TableKey, TableSet};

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

    /// The `width` x `height` window whose top-left pixel is `(left, top)` (clamped to the
    /// image): what a guard band ([`Camera::with_guard_band`]) is cut back to.
    pub fn crop(&self, left: u32, top: u32, width: u32, height: u32) -> AoImage {
        let (left, top, width, height) =
            crate::gbuffer::clamp_window(self.width, self.height, left, top, width, height);
        let data = crate::gbuffer::crop_window(&self.data, self.width, left, top, width, height);
        AoImage { width, height, data }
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

impl AoStats {
    /// The counters of two runs together.
    fn sum(self, other: AoStats) -> AoStats {
        AoStats {
            taps: self.taps + other.taps,
            visible_samples: self.visible_samples + other.visible_samples,
        }
    }
}

/// The kernel's instruction-set paths, narrowest first. Every path computes the same bits.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum SimdLevel {
    /// Portable scalar code: the specification.
    Scalar,
    /// AVX2: the directions of one pixel in 8 lanes, or, for every estimator, 16 pixels of a
    /// row (the split layout) as two halves of 8 lanes.
    Avx2,
    /// AVX-512: the note's estimator with 16 pixels of a row in 16 lanes (contiguous loads from
    /// the split layout) or two pixels' directions in 16 lanes, rises compacted and evaluated 16 at
    /// a time; the horizon integral and the visibility bitmask with 16 pixels of a row in 16
    /// lanes (the split-layout depths), or per pixel.
    Avx512,
}

impl SimdLevel {
    /// The widest path this CPU runs, checked once. `SSRAO_NO_SIMD=1` forces the scalar path and
    /// `SSRAO_NO_AVX512=1` caps it at AVX2 (to measure what each path gains).
    pub fn detected() -> SimdLevel {
        static LEVEL: OnceLock<SimdLevel> = OnceLock::new();
        *LEVEL.get_or_init(|| {
            if std::env::var_os("SSRAO_NO_SIMD").is_some() {
                return SimdLevel::Scalar;
            }
            #[cfg(target_arch = "x86_64")]
            {
                if std::is_x86_feature_detected!("avx512f")
                    && std::is_x86_feature_detected!("popcnt")
                    && std::env::var_os("SSRAO_NO_AVX512").is_none()
                {
                    return SimdLevel::Avx512;
                }
                if std::is_x86_feature_detected!("avx2") {
                    return SimdLevel::Avx2;
                }
            }
            SimdLevel::Scalar
        })
    }
}

/// Table sets a kernel keeps, most recently used first: a viewer switching between a few
/// parameter sets finds each one's tables again.
const KEPT_TABLE_SETS: usize = 4;

/// Buffers (horizon keys, split layouts) a kernel keeps between frames.
const KEPT_BUFFERS: usize = 4;

/// The CPU kernel with what it keeps between frames: the direction sets and tap tables of the
/// parameters it last ran with (building them costs about a tenth of a frame) and the frame-sized
/// buffers of its last frame (a fresh multi-megabyte buffer per frame costs its page faults every
/// frame). A caller that renders frame after frame keeps one `AoKernel`; [`compute_ao`] is the
/// one-call convenience that makes a new one each time.
///
/// ```
/// use glam::Vec3;
/// use ssrao_core::{AoImage, AoKernel, Camera, GBuffer, Preset, Projection};
/// let camera = Camera {
///     eye: Vec3::new(0.0, 0.0, 4.0),
///     target: Vec3::ZERO,
///     up: Vec3::Y,
///     projection: Projection::Perspective { fov_y_deg: 45.0 },
///     width: 64,
///     height: 48,
///     near: 0.1,
///     far: 100.0,
/// };
/// // A wall facing the camera: nothing occludes it.
/// let mut gbuffer = GBuffer::new(64, 48);
/// for y in 0..48 {
///     for x in 0..64 {
///         let i = gbuffer.index(x, y);
///         gbuffer.depth[i] = 4.0;
///         gbuffer.position.as_mut().unwrap()[i] = camera.unproject(x, y, 4.0);
///         gbuffer.normal[i] = Vec3::Z;
///     }
/// }
/// let (mut kernel, mut image) = (AoKernel::new(), AoImage::filled(0, 0, 1.0));
/// for _frame in 0..3 {
///     kernel.compute_into(&gbuffer, &camera, 1.0, &Preset::Default.params(), &mut image).unwrap();
/// }
/// assert!(image.data.iter().all(|&accessibility| accessibility == 1.0));
/// ```

#[derive(Default)]
pub struct AoKernel {
    /// Recently used table sets, most recent first.
    table_sets: Vec<TableSet>,
    /// Buffers of finished frames, reused by the next.
    buffers: Vec<Vec<f32>>,
    /// The widest instruction set it may use (what the CPU has is still detected at run time);
    /// `None` = whatever the CPU has.
    simd_cap: Option<SimdLevel>,
    /// The reduced frame of the last half-resolution frame, reused by the next.
    half: Option<Box<half::HalfFrame>>,
}

/// How a frame is computed, chosen once per frame by [`Path::choose`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Path {
    /// The specification, pixel by pixel.
    Spec,
    /// Pixel by pixel, each pixel's directions in SIMD lanes.
    #[cfg(target_arch = "x86_64")]
    Pixels,
    /// The note's estimator in its common configuration with AVX-512: blocks of pixels per row,
    /// rises evaluated 16 at a time.
    #[cfg(target_arch = "x86_64")]
    SeedBlocks,
    /// The note's estimator in its common configuration by row groups (the split layout of
    /// the keys).
    #[cfg(target_arch = "x86_64")]
    SeedRows,
    /// The visibility estimators by row groups (the split layout of the depths).
    #[cfg(target_arch = "x86_64")]
    VisibilityRows,
}

impl Path {
    /// The path of a frame of `params` on `gbuffer` at instruction set `level` (at most what the
    /// CPU has): the row paths where their limits allow, the block or per-pixel SIMD paths
    /// otherwise, the specification without SIMD.
    fn choose(params: &AoParams, gbuffer: &GBuffer, level: SimdLevel) -> Path {
        if level == SimdLevel::Scalar {
            return Path::Spec;
        }
        #[cfg(target_arch = "x86_64")]
        {
            let directions = params.directions as usize;
            if params.estimator.is_visibility() {
                return if directions <= simd::rows::MAX_DIRECTIONS {
                    Path::VisibilityRows
                } else {
                    Path::Pixels
                };
            }
            // The common configuration with stored positions, within the block path's limits
            // (its rise lists pack a pixel index with a lane number into 32 bits).
            let common = params.estimator == Estimator::Seed
                && params.space == ComputeSpace::World
                && params.term == OcclusionTerm::Direction
                && directions <= 2 * taps::LANES
                && gbuffer.len() <= simd::seed::MAX_PIXELS
                && gbuffer.position.is_some();
            if common && directions <= simd::rows::MAX_DIRECTIONS && gbuffer.len() <= simd::rows::MAX_PIXELS {
                return Path::SeedRows;
            }
            if common && level == SimdLevel::Avx512 {
                return Path::SeedBlocks;
            }
            Path::Pixels
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            let _ = (params, gbuffer);
            Path::Spec
        }
    }
}

impl AoKernel {
    /// A kernel that keeps nothing yet and uses the widest instruction set the CPU has.
    pub fn new() -> AoKernel {
        AoKernel::default()
    }

    /// A kernel whose SIMD paths are capped at `level` (what this CPU supports is still
    /// detected at run time), for tests and benchmarks of each path.
    #[doc(hidden)]
    pub fn with_simd_cap(level: SimdLevel) -> AoKernel {
        AoKernel {
            simd_cap: Some(level),
            ..AoKernel::default()
        }
    }

    /// The instruction set a frame runs at.
    fn level(&self) -> SimdLevel {
        self.simd_cap
            .map_or(SimdLevel::detected(), |cap| cap.min(SimdLevel::detected()))
    }

    /// The AO image of a G-buffer, with work counters. `bounding_radius` is the scene's
    /// bounding-sphere radius (used by [`crate::RadiusMode::ObjectFraction`]).
    pub fn compute(
        &mut self,
        gbuffer: &GBuffer,
        camera: &Camera,
        bounding_radius: f32,
        params: &AoParams,
    ) -> Result<(AoImage, AoStats), AoError> {
        let mut image = AoImage {
            width: 0,
            height: 0,
            data: Vec::new(),
        };
        let stats = self.compute_into(gbuffer, camera, bounding_radius, params, &mut image)?;
        Ok((image, stats))
    }

    /// [`AoKernel::compute`] writing into `out` (resized to the G-buffer), so that a caller
    /// rendering frame after frame reuses one image instead of allocating (and page-faulting in)
    /// a new one per frame.
    // The dispatcher enters the SIMD paths at the instruction set it checked.
    #[allow(unsafe_code)]
    pub fn compute_into(
        &mut self,
        gbuffer: &GBuffer,
        camera: &Camera,
        bounding_radius: f32,
        params: &AoParams,
        out: &mut AoImage,
    ) -> Result<AoStats, AoError> {
        validate_inputs(gbuffer, camera, bounding_radius, params)?;
        if params.resolution == Resolution::Half {
            return self.compute_half_into(gbuffer, camera, bounding_radius, params, out);
        }
        let params = &params.with_clamp_for(camera.height);
        let level = self.level();
        let path = Path::choose(params, gbuffer, level);
        let width = gbuffer.width as usize;
        out.width = gbuffer.width;
        out.height = gbuffer.height;
        out.data.resize(gbuffer.len(), 1.0);
        let perspective = camera.is_perspective();
        let mut keys = self.take_buffer();
        #[cfg(target_arch = "x86_64")]
        let mut split = None;
        match path {
            #[cfg(target_arch = "x86_64")]
            Path::SeedRows => {
                let values = self.take_buffer();
                // SAFETY: the level is at most what the CPU has (`AoKernel::level`).
                split = Some(unsafe {
                    simd::rows::SplitLayout::keys(&gbuffer.depth, width, perspective, &mut keys, values, level)
                });
            }
            #[cfg(target_arch = "x86_64")]
            Path::VisibilityRows => {
                let values = self.take_buffer();
                // SAFETY: as above.
                split = Some(unsafe { simd::rows::SplitLayout::depth(&gbuffer.depth, width, values, level) });
            }
            // The visibility estimators read depths, not keys.
            _ if params.estimator.is_visibility() => {}
            _ => horizon_keys(&gbuffer.depth, perspective, &mut keys),
        }
        let mut uncached = None;
        let table_set = table_set(&mut self.table_sets, &mut uncached, params, gbuffer.width);
        let frame = Frame::new(gbuffer, camera, bounding_radius, params, table_set, keys, level);
        let stats = match (path, &gbuffer.position) {
            (Path::Spec, Some(stored)) => by_pixel(&frame, &StoredPositions(stored), &mut out.data, spec::pixel),
            (Path::Spec, None) => by_pixel(&frame, &DepthPositions(gbuffer, camera), &mut out.data, spec::pixel),
            #[cfg(target_arch = "x86_64")]
            (path, positions) => {
                // SAFETY (every SIMD path): the frame's level is AVX2 at least (`Path::choose`)
                // and at most what the CPU has; the split layout exists for the row paths.
                match (path, positions, &split) {
                    (Path::SeedRows, Some(stored), Some(split)) => by_band(&mut out.data, width, |y0, rows, stats| {
                        frame.split_seed_rows(stored, split, y0, rows, stats)
                    }),
                    (Path::VisibilityRows, Some(stored), Some(split)) => {
                        by_band(&mut out.data, width, |y0, rows, stats| {
                            frame.visibility_rows(&StoredPositions(stored), split, y0, rows, stats)
                        })
                    }
                    (Path::VisibilityRows, None, Some(split)) => by_band(&mut out.data, width, |y0, rows, stats| {
                        frame.visibility_rows(&DepthPositions(gbuffer, camera), split, y0, rows, stats)
                    }),
                    (Path::SeedBlocks, Some(stored), _) => by_row(&mut out.data, width, |y, row, stats| {
                        frame.wide_seed_row(stored, y, row, stats)
                    }),
                    (Path::Pixels, Some(stored), _) => by_pixel(
                        &frame,
                        &StoredPositions(stored),
                        &mut out.data,
                        |frame, positions, x, y, stats| unsafe { simd::pixel(frame, positions, x, y, stats) },
                    ),
                    (Path::Pixels, None, _) => by_pixel(
                        &frame,
                        &DepthPositions(gbuffer, camera),
                        &mut out.data,
                        |frame, positions, x, y, stats| unsafe { simd::pixel(frame, positions, x, y, stats) },
                    ),
                    (path, ..) => unreachable!("{path:?} without its inputs"),
                }
            }
        };
        let keys = frame.keys;
        self.give_back(keys);
        #[cfg(target_arch = "x86_64")]
        if let Some(split) = split {
            self.give_back(split.values);
        }
        Ok(stats)
    }

    /// [`AoKernel::compute_into`] at [`Resolution::Half`]: the kernel on the reduced frame, then
    /// the upsample ([`half`]). The counters are the reduced frame's.
    fn compute_half_into(
        &mut self,
        gbuffer: &GBuffer,
        camera: &Camera,
        bounding_radius: f32,
        params: &AoParams,
        out: &mut AoImage,
    ) -> Result<AoStats, AoError> {
        let mut reduced = self.half.take().unwrap_or_default();
        let reduced_camera = half::downsample(gbuffer, camera, &mut reduced.gbuffer);
        let reduced_params = params.for_half_resolution(camera.height);
        let stats = self.compute_into(
            &reduced.gbuffer,
            &reduced_camera,
            bounding_radius,
            &reduced_params,
            &mut reduced.ao,
        );
        if stats.is_ok() {
            half::upsample(
                &reduced.ao,
                &reduced.gbuffer,
                gbuffer,
                camera.is_perspective(),
                &mut reduced.keys,
                out,
            );
        }
        self.half = Some(reduced);
        stats
    }

    /// The author's per-vertex variant: accessibility of each shaded point `(position, normal)`
    /// (view space; a mesh vertex), evaluated with the same kernel at the pixel it projects to,
    /// sampling the G-buffer around it. Points outside the view or the depth range get 1. The GPU
    /// twin is `vertex_main` in `ao.wgsl`; the renderer interpolates the values across triangles.
    pub fn vertex_ao(
        &mut self,
        gbuffer: &GBuffer,
        camera: &Camera,
        bounding_radius: f32,
        params: &AoParams,
        points: &[(Vec3, Vec3)],
    ) -> Result<Vec<f32>, AoError> {
        validate_inputs(gbuffer, camera, bounding_radius, params)?;
        let params = &params.with_clamp_for(camera.height);
        let level = self.level();
        let mut keys = self.take_buffer();
        if !params.estimator.is_visibility() {
            horizon_keys(&gbuffer.depth, camera.is_perspective(), &mut keys);
        }
        let mut uncached = None;
        let table_set = table_set(&mut self.table_sets, &mut uncached, params, gbuffer.width);
        let frame = Frame::new(gbuffer, camera, bounding_radius, params, table_set, keys, level);
        let projection = camera.projection_matrix();
        let values = match &gbuffer.position {
            Some(stored) => vertices(&frame, &StoredPositions(stored), &projection, points),
            None => vertices(&frame, &DepthPositions(gbuffer, camera), &projection, points),
        };
        let keys = frame.keys;
        self.give_back(keys);
        Ok(values)
    }

    /// A buffer of a finished frame, or a new one.
    fn take_buffer(&mut self) -> Vec<f32> {
        self.buffers.pop().unwrap_or_default()
    }

    /// Keeps `buffer` for the next frame.
    fn give_back(&mut self, buffer: Vec<f32>) {
        if self.buffers.len() < KEPT_BUFFERS && buffer.capacity() > 0 {
            self.buffers.push(buffer);
        }
    }
}

/// The table set of `params` on an image `width` pixels wide: a kept one (moved to the front),
/// or a new one, kept unless it is too large ([`TableSet::is_cached`]; then it lives in
/// `uncached` for this frame).
fn table_set<'k>(
    table_sets: &'k mut Vec<TableSet>,
    uncached: &'k mut Option<TableSet>,
    params: &AoParams,
    width: u32,
) -> &'k TableSet {
    let key = TableKey::of(params, width);
    if let Some(found) = table_sets.iter().position(|set| set.key == key) {
        let set = table_sets.remove(found);
        table_sets.insert(0, set);
        return &table_sets[0];
    }
    let set = TableSet::new(params, width);
    if !set.is_cached() {
        return uncached.insert(set);
    }
    table_sets.insert(0, set);
    table_sets.truncate(KEPT_TABLE_SETS);
    &table_sets[0]
}

/// Every covered pixel of the image `out` by `pixel`, rows in parallel.
fn by_pixel<P: PositionSource + Sync>(
    frame: &Frame<'_>,
    positions: &P,
    out: &mut [f32],
    pixel: impl Fn(&Frame<'_>, &P, u32, u32, &mut AoStats) -> f32 + Sync,
) -> AoStats {
    let width = frame.gbuffer.width as usize;
    // Pixels four apart share a direction set: visiting them in that order keeps consecutive
    // pixels' taps on the same cache lines (each pixel's result is independent of the order).
    let stride = if frame.table_set.direction_sets.len() > 1 { 4 } else { 1 };
    by_row(out, width, |y, row, stats| {
        for x in (0..stride).flat_map(|phase| (phase..width).step_by(stride)) {
            if frame.gbuffer.is_covered(y as usize * width + x) {
                row[x] = pixel(frame, positions, x as u32, y, stats);
            }
        }
    })
}

/// `row(y, pixels, stats)` for every row of the image `out` (`width` pixels per row, set to 1
/// first), in parallel; the counters summed.
fn by_row(out: &mut [f32], width: usize, row: impl Fn(u32, &mut [f32], &mut AoStats) + Sync) -> AoStats {
    out.par_chunks_mut(width.max(1))
        .enumerate()
        .map(|(y, pixels)| {
            let mut stats = AoStats::default();
            pixels.fill(1.0);
            row(y as u32, pixels, &mut stats);
            stats
        })
        .reduce(AoStats::default, AoStats::sum)
}

/// `band(y0, rows, stats)` for every band of [`simd::rows::SPLIT_BAND`] rows from row `y0` of
/// the image `out` (set to 1 first), in parallel; the counters summed.
#[cfg(target_arch = "x86_64")]
fn by_band(out: &mut [f32], width: usize, band: impl Fn(u32, &mut [f32], &mut AoStats) + Sync) -> AoStats {
    let rows = simd::rows::SPLIT_BAND;
    out.par_chunks_mut(width * rows)
        .enumerate()
        .map(|(index, pixels)| {
            let mut stats = AoStats::default();
            pixels.fill(1.0);
            band((index * rows) as u32, pixels, &mut stats);
            stats
        })
        .reduce(AoStats::default, AoStats::sum)
}

/// The per-vertex variant's values of `points` (see [`AoKernel::vertex_ao`]), in parallel.
// As the dispatcher: the SIMD path at the instruction set the frame records.
#[allow(unsafe_code)]
fn vertices<P: PositionSource + Sync>(
    frame: &Frame<'_>,
    positions: &P,
    projection: &glam::Mat4,
    points: &[(Vec3, Vec3)],
) -> Vec<f32> {
    points
        .par_iter()
        .map(|&(position, normal)| {
            let Some((x, y, depth, key)) = spec::vertex::vertex_pixel(frame.camera, projection, position) else {
                return 1.0;
            };
            let normal = normal.normalize_or_zero();
            let mut stats = AoStats::default();
            if frame.simd == SimdLevel::Scalar {
                return spec::shade_point(frame, positions, x, y, depth, key, position, normal, &mut stats);
            }
            #[cfg(target_arch = "x86_64")]
            {
                // SAFETY: the frame's level is AVX2 at least (checked above) and at most what
                // the CPU has.
                unsafe { simd::shade_point(frame, positions, x, y, depth, key, position, normal, &mut stats) }
            }
            #[cfg(not(target_arch = "x86_64"))]
            unreachable!("no SIMD level off x86-64")
        })
        .collect()
}

fn validate_inputs(gbuffer: &GBuffer, camera: &Camera, bounding_radius: f32, params: &AoParams) -> Result<(), AoError> {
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
    Ok(())
}

/// Computes the AO image of a G-buffer with a new [`AoKernel`]. `bounding_radius` is the scene's
/// bounding-sphere radius (used by [`crate::RadiusMode::ObjectFraction`]).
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
    AoKernel::new().compute(gbuffer, camera, bounding_radius, params)
}

/// [`compute_ao_with_stats`] writing into `out` (resized to the G-buffer). A caller rendering
/// frame after frame keeps an [`AoKernel`] and calls [`AoKernel::compute_into`] instead, which
/// also keeps the tap tables.
pub fn compute_ao_into(
    gbuffer: &GBuffer,
    camera: &Camera,
    bounding_radius: f32,
    params: &AoParams,
    out: &mut AoImage,
) -> Result<AoStats, AoError> {
    AoKernel::new().compute_into(gbuffer, camera, bounding_radius, params, out)
}

/// [`AoKernel::vertex_ao`] with a new kernel.
pub fn vertex_ao(
    gbuffer: &GBuffer,
    camera: &Camera,
    bounding_radius: f32,
    params: &AoParams,
    points: &[(Vec3, Vec3)],
) -> Result<Vec<f32>, AoError> {
    AoKernel::new().vertex_ao(gbuffer, camera, bounding_radius, params, points)
}

/// [`compute_ao_with_stats`] restricted to the specification (the SIMD paths must match it bit
/// for bit; tests compare them).
#[doc(hidden)]
pub fn compute_ao_scalar(
    gbuffer: &GBuffer,
    camera: &Camera,
    bounding_radius: f32,
    params: &AoParams,
) -> Result<(AoImage, AoStats), AoError> {
    AoKernel::with_simd_cap(SimdLevel::Scalar).compute(gbuffer, camera, bounding_radius, params)
}

/// [`compute_ao_with_stats`] with the SIMD paths capped at `level` (what this CPU supports is
/// still detected at run time), for tests and benchmarks of each path.
#[doc(hidden)]
pub fn compute_ao_with_simd(
    gbuffer: &GBuffer,
    camera: &Camera,
    bounding_radius: f32,
    params: &AoParams,
    level: SimdLevel,
) -> Result<(AoImage, AoStats), AoError> {
    AoKernel::with_simd_cap(level).compute(gbuffer, camera, bounding_radius, params)
}
