//! Ambient occlusion baked at points — mesh vertices, samples of atoms' surfaces — from many
//! views, as the note's author planned pre-computed AO and as MeshLab's filter bakes it.
//!
//! Each of `views` directions spread evenly over the sphere (a Fibonacci lattice) gets an
//! orthographic G-buffer framing the whole scene. A point is seen from a view when it faces it
//! (`n · d > 0`) and the G-buffer's depth at its pixel is not nearer than its own by more than the
//! depth a surface at its slope spans in a pixel (or the pixel is background). Per point:
//!
//! - [`BakeMode::Screen`]: the mean of the screen-space AO at the point (the kernel's per-vertex
//!   variant on that view's G-buffer, the same quantity as a rendered frame, within the world
//!   radius of the parameters) over the views that see it, each weighted by `n · d`, so the views
//!   that see the point face-on, where the screen-space estimate is best, count the most;
//! - [`BakeMode::Visibility`]: the `n · d`-weighted fraction of the facing views that see it,
//!   which for evenly spread views estimates `(1/π) ∫ V(ω) cos θ dω` from outside the scene (no
//!   radius): [`crate::reference_points`] with a radius past the scene is its truth.
//!
//! In `Screen` mode a point no view sees (inside geometry, or deep in a cavity) gets 0 and is
//! counted in [`Baked::unseen`]; the other modes answer every facing direction, so such a point
//! has its value (0 unless it is open within the radius). Views run one after another, each parallel over its rows and points, so the
//! memory is one view's G-buffer (40 bytes a pixel) and about 40 bytes a point.

use crate::gbuffer::render_gbuffer_with;
use crate::intersect::Tracer;
use glam::Vec3;
use indicatif::ProgressBar;
use rayon::prelude::*;
use ssrao_core::{AoError, AoKernel, AoParams, Camera, Projection};

/// What a bake reads each point's value from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BakeMode {
    /// AO within the world radius, the reference's quantity, with the views' directions as the
    /// hemisphere's rays: a facing view's direction is open when nothing lies within the radius
    /// towards its eye (the G-buffer's depth says so for most points; a ray decides where the
    /// surface it shows lies past the radius).
    Local,
    /// The kernel's screen-space AO at the point (the per-vertex variant, the estimator and
    /// radius of `ssrao render`), averaged over the views that see it.
    Screen,
    /// The cosine-weighted fraction of directions from which the point is seen (no radius).
    Visibility,
}

/// Settings of a bake.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BakeParams {
    /// View directions over the sphere, [`MIN_VIEWS`] to [`MAX_VIEWS`].
    pub views: u32,
    /// Pixels on each side of a view's G-buffer, [`MIN_RESOLUTION`] to [`MAX_RESOLUTION`].
    pub resolution: u32,
    /// What each view contributes.
    pub mode: BakeMode,
    /// The AO parameters: the estimator of [`BakeMode::Screen`], the world radius of it and of
    /// [`BakeMode::Local`].
    pub ao: AoParams,
}

/// The fewest views of a bake.
pub const MIN_VIEWS: u32 = 1;
/// The most views of a bake (past where the average stops changing).
pub const MAX_VIEWS: u32 = 16384;
/// The smallest view side in pixels.
pub const MIN_RESOLUTION: u32 = 16;
/// The largest view side in pixels (a 335 MB G-buffer).
pub const MAX_RESOLUTION: u32 = 2896;

/// A bake's result.
#[derive(Clone, Debug, PartialEq)]
pub struct Baked {
    /// Per point, ambient accessibility in `[0, 1]` (1 open).
    pub values: Vec<f32>,
    /// Per point, whether some view saw it (the others' value is 0).
    pub seen: Vec<bool>,
    /// Points no view saw.
    pub unseen: usize,
}

/// Why a bake could not run.
#[derive(Debug, thiserror::Error)]
pub enum BakeError {
    /// Too few or too many views.
    #[error("bake views must be {MIN_VIEWS} to {MAX_VIEWS}, got {0}")]
    Views(u32),
    /// A view side out of range.
    #[error("bake resolution must be {MIN_RESOLUTION} to {MAX_RESOLUTION} pixels, got {0}")]
    Resolution(u32),
    /// Nothing to look at.
    #[error("the scene is empty: nothing to bake")]
    EmptyScene,
    /// The AO parameters were refused.
    #[error(transparent)]
    Ao(#[from] AoError),
}

/// `count` unit directions spread evenly over the sphere: the Fibonacci lattice (golden-angle
/// turns, heights at the centres of `count` equal bands), so each covers the same solid angle.
pub fn view_directions(count: u32) -> Vec<Vec3> {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..count)
        .map(|i| {
            let z = 1.0 - (2.0 * i as f64 + 1.0) / count as f64;
            let r = (1.0 - z * z).max(0.0).sqrt();
            let (s, c) = (golden * i as f64).sin_cos();
            Vec3::new((r * c) as f32, (r * s) as f32, z as f32)
        })
        .collect()
}

/// `count` points on a sphere with their outward normals, spread as [`view_directions`].
pub fn sphere_samples(center: Vec3, radius: f32, count: u32) -> impl Iterator<Item = (Vec3, Vec3)> {
    view_directions(count)
        .into_iter()
        .map(move |n| (center + n * radius, n))
}

/// The orthographic camera of a view: looking at the scene's bounding sphere from `direction`.
pub fn view_camera(center: Vec3, radius: f32, direction: Vec3, resolution: u32) -> Camera {
    // Any up that is not along the direction.
    let up = if direction.y.abs() < 0.9 { Vec3::Y } else { Vec3::X };
    Camera::framing(
        center,
        radius,
        direction,
        up,
        Projection::Orthographic { half_height: radius },
        resolution,
        resolution,
    )
}

/// Bakes `points` (world-space positions and normals) of the tracer's scene; `progress`, when
/// given, is advanced by one per view.
pub fn bake_points(
    tracer: &Tracer<'_>,
    points: &[(Vec3, Vec3)],
    params: &BakeParams,
    progress: Option<&ProgressBar>,
) -> Result<Baked, BakeError> {
    if !(MIN_VIEWS..=MAX_VIEWS).contains(&params.views) {
        return Err(BakeError::Views(params.views));
    }
    if !(MIN_RESOLUTION..=MAX_RESOLUTION).contains(&params.resolution) {
        return Err(BakeError::Resolution(params.resolution));
    }
    params.ao.validate().map_err(AoError::from)?;
    let scene = tracer.scene();
    let (center, radius) = scene.bounding_sphere().ok_or(BakeError::EmptyScene)?;
    let (_, framing_radius) = scene.framing_sphere().ok_or(BakeError::EmptyScene)?;
    // The world radius of `Local` (a radius in pixels has no meaning across views: the
    // reference's default stands in for it).
    let world_radius = match params.ao.radius {
        ssrao_core::RadiusMode::World(radius) => radius,
        ssrao_core::RadiusMode::ObjectFraction(fraction) => fraction * framing_radius,
        ssrao_core::RadiusMode::ViewFraction(_) => 0.1 * framing_radius,
    };
    let mut kernel = AoKernel::new();
    // Per point: the weighted sum of the views' values and the sum of the weights.
    let mut sums = vec![[0.0f32; 2]; points.len()];
    for direction in view_directions(params.views) {
        let camera = view_camera(center, radius, direction, params.resolution);
        let gbuffer = render_gbuffer_with(tracer, &camera);
        let seen = seen_from(tracer, direction, &camera, &gbuffer, points);
        match params.mode {
            BakeMode::Visibility => {
                sums.par_iter_mut().zip(&seen).for_each(|(sum, sight)| {
                    if let Some(sight) = sight {
                        sum[1] += sight.cos;
                        if sight.visible {
                            sum[0] += sight.cos;
                        }
                    }
                });
            }
            BakeMode::Local => {
                sums.par_iter_mut().zip(&seen).for_each(|(sum, sight)| {
                    let Some(sight) = sight else {
                        return;
                    };
                    // The surface the pixel shows lies `behind` towards the eye: within the
                    // radius it closes the direction; past it, a ray within the radius decides.
                    let open = sight.visible
                        || (sight.behind > world_radius && {
                            let epsilon = 1e-4 * sight.world.abs().max_element().max(world_radius);
                            let ray = crate::intersect::Ray {
                                origin: sight.world + direction * epsilon,
                                dir: direction,
                            };
                            !tracer.occluded(&ray, epsilon, world_radius)
                        });
                    sum[1] += sight.cos;
                    if open {
                        sum[0] += sight.cos;
                    }
                });
            }
            BakeMode::Screen => {
                let (indices, view_points): (Vec<u32>, Vec<(Vec3, Vec3)>) = seen
                    .iter()
                    .enumerate()
                    .filter_map(|(i, sight)| {
                        let sight = sight.filter(|sight| sight.visible)?;
                        Some((i as u32, (sight.position, sight.normal)))
                    })
                    .unzip();
                let values = kernel.vertex_ao(&gbuffer, &camera, framing_radius, &params.ao, &view_points)?;
                for ((&i, value), (_, normal)) in indices.iter().zip(values).zip(&view_points) {
                    let sum = &mut sums[i as usize];
                    sum[0] += normal.z * value;
                    sum[1] += normal.z;
                }
            }
        }
        if let Some(bar) = progress {
            bar.inc(1);
        }
    }
    // `Screen` weighs the views that see a point, the others every view it faces: there a point
    // no view sees has its answer, 0.
    let seen: Vec<bool> = sums.iter().map(|&[_, weight]| weight > 0.0).collect();
    let values = sums
        .iter()
        .zip(&seen)
        .map(|(&[sum, weight], &seen)| if seen { (sum / weight).clamp(0.0, 1.0) } else { 0.0 })
        .collect();
    let unseen = seen.iter().filter(|&&seen| !seen).count();
    Ok(Baked { values, seen, unseen })
}

/// A point as one view has it: facing the view with `cos = n · d > 0`.
#[derive(Clone, Copy, Debug)]
struct Sight {
    /// View-space position.
    position: Vec3,
    /// View-space unit normal (its `z` is `cos`).
    normal: Vec3,
    /// `n · d`.
    cos: f32,
    /// Nothing in front of it at its pixel.
    visible: bool,
    /// How far behind the surface its pixel shows it lies (0 when visible).
    behind: f32,
    /// World-space position.
    world: Vec3,
}

/// Per point, how `camera` (orthographic, looking along `-direction`) sees it: `None` where it
/// faces away or has no normal.
fn seen_from(
    tracer: &Tracer<'_>,
    direction: Vec3,
    camera: &Camera,
    gbuffer: &ssrao_core::GBuffer,
    points: &[(Vec3, Vec3)],
) -> Vec<Option<Sight>> {
    let view = camera.view_matrix();
    let projection = camera.projection_matrix();
    let (width, height) = (camera.width as f32, camera.height as f32);
    let Projection::Orthographic { half_height } = camera.projection else {
        unreachable!("bake views are orthographic")
    };
    let pixel = 2.0 * half_height / height;
    points
        .par_iter()
        .map(|&(world, normal)| {
            let normal = view.transform_vector3(normal).try_normalize()?;
            let cos = normal.z;
            if cos <= 0.0 {
                return None;
            }
            let position = view.transform_point3(world);
            let depth = -position.z;
            let clip = projection * position.extend(1.0);
            let px = ((clip.x / clip.w + 1.0) * 0.5 * width).floor();
            let py = ((1.0 - clip.y / clip.w) * 0.5 * height).floor();
            let inside = px >= 0.0 && py >= 0.0 && px < width && py < height;
            let index = py as usize * camera.width as usize + px as usize;
            let nearest = if inside { gbuffer.depth[index] } else { f32::INFINITY };
            let behind = (depth - nearest).max(0.0);
            let visible = inside && depth >= camera.near && depth <= camera.far && {
                // The pixel's ray meets a plane through the point at most half a pixel diagonal
                // from it, `0.71 pixel x tan` deeper or nearer, half a pixel more for curvature.
                // In front of what the pixel shows, or on its tangent plane to a tenth of a
                // pixel (the same surface, tilted), the point is seen; farther behind than that
                // band, hidden; within it (grazing views, parts that pass through each other,
                // thin gaps) a ray from the point towards the eye decides. (Seeing points a
                // quarter pixel behind without a ray lit the junctions of the teddy bear's
                // parts.)
                let tan = ((1.0 - cos * cos).max(0.0).sqrt() / cos).min(8.0);
                let on_plane = || {
                    let shown = gbuffer.position_at(camera, px as u32, py as u32);
                    (position - shown).dot(gbuffer.normal[index]) >= -0.1 * pixel
                };
                behind <= 0.0
                    || on_plane()
                    || (behind <= pixel * (0.5 + 0.75 * tan) && {
                        let epsilon = 1e-4 * world.abs().max_element().max(half_height);
                        let ray = crate::intersect::Ray {
                            origin: world + direction * epsilon,
                            dir: direction,
                        };
                        !tracer.occluded(&ray, epsilon, f32::INFINITY)
                    })
            };
            Some(Sight {
                position,
                normal,
                cos,
                visible,
                behind: if visible { 0.0 } else { behind },
                world,
            })
        })
        .collect()
}

/// Rays per side of [`orient_points`]' test.
const ORIENT_RAYS: u32 = 32;

/// Whether any of [`ORIENT_RAYS`] cosine-weighted rays from `p` about `n` leaves the scene's
/// bounding sphere unoccluded.
fn escapes(tracer: &Tracer<'_>, p: Vec3, n: Vec3, reach: f32) -> bool {
    let origin = p + n * (1e-4 * p.abs().max_element().max(reach * 1e-3));
    let strata = (ORIENT_RAYS as f32).sqrt().ceil() as u32;
    (0..strata * strata).any(|s| {
        let u1 = ((s / strata) as f32 + 0.5) / strata as f32;
        let u2 = ((s % strata) as f32 + 0.5) / strata as f32;
        let dir = crate::reference::cosine_direction(n, u1, u2);
        !tracer.occluded(&crate::intersect::Ray { origin, dir }, 0.0, reach)
    })
}

/// `points` with each normal that faces into a closed solid turned to the side that is open: a
/// point from which no ray along its normal's side leaves the scene but some along the other
/// side do (a mesh wound inside out in places, as files without normals often are; also the
/// inside of a closed room, which views from outside see only from behind). A point enclosed on
/// both sides (inside a closed cavity, or inside a solid) and one open on its own side (a plane's
/// top under a sphere, however occluded) keeps its normal. Returns the points and how many were
/// turned.
pub fn orient_points(tracer: &Tracer<'_>, points: &[(Vec3, Vec3)]) -> (Vec<(Vec3, Vec3)>, usize) {
    let reach = 2.0 * tracer.scene().bounding_sphere().map_or(1.0, |(_, r)| r);
    let oriented: Vec<(Vec3, Vec3, bool)> = points
        .par_iter()
        .map(|&(p, n)| {
            let Some(unit) = n.try_normalize() else {
                return (p, n, false);
            };
            if escapes(tracer, p, unit, reach) || !escapes(tracer, p, -unit, reach) {
                (p, n, false)
            } else {
                (p, -n, true)
            }
        })
        .collect();
    let turned = oriented.iter().filter(|(_, _, turned)| *turned).count();
    (oriented.into_iter().map(|(p, n, _)| (p, n)).collect(), turned)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn view_directions_are_unit_and_balanced() {
        let directions = view_directions(256);
        assert!(directions.iter().all(|d| (d.length() - 1.0).abs() < 1e-5));
        let mean = directions.iter().copied().sum::<Vec3>() / 256.0;
        assert!(mean.length() < 0.01, "mean {mean}");
        // Cosine-weighted over the hemisphere about any axis: the mean of max(0, n.d) is 1/4.
        for axis in [Vec3::X, Vec3::Y, Vec3::Z, Vec3::new(1.0, 2.0, 3.0).normalize()] {
            let mean_cos = directions.iter().map(|d| d.dot(axis).max(0.0)).sum::<f32>() / 256.0;
            assert!((mean_cos - 0.25).abs() < 0.005, "{axis}: {mean_cos}");
        }
    }
}
