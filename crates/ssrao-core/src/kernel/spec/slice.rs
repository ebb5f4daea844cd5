//! The slice integrals both visibility estimators end in: the cosine-weighted measure of a
//! half-slice (Jimenez et al. 2016) in closed form, from one horizon ([`half_slice`],
//! [`slice_visibility`]) or from a visibility bitmask of [`BITMASK_SECTORS`] sectors
//! ([`HalfSlice`], [`occluded_lanes`]), with the polynomial `acos` they share ([`acos_poly`]).

use crate::kernel::taps::LANES;
use glam::{Vec2, Vec3};

/// The coefficients of [`acos_poly`]'s polynomial in `|x|`, highest power first (Abramowitz &
/// Stegun 4.4.46 as published, rounded to f32 by the compiler); shared with its SIMD twin.
// The coefficients as published.
#[allow(clippy::excessive_precision)]
pub(crate) const ACOS_POLY: [f32; 8] = [
    -0.001_262_491_1,
    0.006_670_090_1,
    -0.017_088_125_6,
    0.030_891_881,
    -0.050_174_304_6,
    0.088_978_987_4,
    -0.214_598_801_6,
    1.570_796_305,
];

/// `acos` on `[-1, 1]` by Abramowitz & Stegun 4.4.46 (absolute error below 2e-8 in exact
/// arithmetic, about 2e-7 in f32): a polynomial the compiler can vectorise, where the library
/// call cannot be. Horner's rule over `ACOS_POLY` (adding a negative coefficient is the
/// published subtraction, exactly).
#[inline(always)]
pub fn acos_poly(x: f32) -> f32 {
    let a = x.abs();
    let p = ACOS_POLY[1..].iter().fold(ACOS_POLY[0], |p, &c| p * a + c);
    let r = (1.0 - a).max(0.0).sqrt() * p;
    if x < 0.0 {
        std::f32::consts::PI - r
    } else {
        r
    }
}

/// The normal projected into the half-slice of screen direction `(dir_x, dir_y)` (image rows
/// grow downwards): `(n . view, n . u, |n_p|)` with `u` the unit vector of the slice orthogonal
/// to `view`, i.e. `|n_p| cos(gamma)`, `|n_p| sin(gamma)` and `|n_p|` (see [`half_slice`]).
#[inline(always)]
pub(crate) fn slice_normal(dir_x: f32, dir_y: f32, view: Vec3, normal: Vec3) -> (f32, f32, f32) {
    let dir_y = -dir_y;
    let normal_on_view = normal.x * view.x + normal.y * view.y + normal.z * view.z;
    // u = (dir - view (dir . view)) / |...|, and |...|^2 = |dir|^2 - (dir . view)^2.
    let dir_on_view = dir_x * view.x + dir_y * view.y;
    let ortho_sq = (dir_x * dir_x + dir_y * dir_y) - dir_on_view * dir_on_view;
    let normal_on_dir = normal.x * dir_x + normal.y * dir_y;
    let normal_on_ortho = if ortho_sq > 0.0 {
        (normal_on_dir - normal_on_view * dir_on_view) / ortho_sq.sqrt()
    } else {
        0.0
    };
    let proj_length = (normal_on_view * normal_on_view + normal_on_ortho * normal_on_ortho).sqrt();
    (normal_on_view, normal_on_ortho, proj_length)
}

/// The visible arc of one half-slice (Jimenez et al. 2016): for screen direction `dir` (image
/// rows grow downwards), the slice plane holds `view` and `dir`; `normal` is projected into it,
/// its length `|n_p|` weighting the slice and its angle `gamma` to `view` centring the
/// cosine-weighted arc, and the visible arc ends at the horizon angle
/// `h = min(acos(horizon_cos), gamma + pi/2)`:
/// `|n_p| a(h)` with `a(h) = (-cos(2h - gamma) + cos(gamma) + 2 h sin(gamma)) / 4`, and the same
/// for an open horizon, `a(gamma + pi/2) = (2 cos(gamma) + (2 gamma + pi) sin(gamma)) / 4`.
///
/// With `u` the unit vector of the slice orthogonal to `view`, `|n_p| cos(gamma) = n . view` and
/// `|n_p| sin(gamma) = n . u`, and `cos(2h - gamma)` expands by the double-angle identities, so
/// the only transcendental functions are two [`acos_poly`]. Returns `(visible, open)`; `(0, 0)`
/// for a normal perpendicular to the slice.
#[inline(always)]
pub(crate) fn half_slice(dir_x: f32, dir_y: f32, horizon_cos: f32, view: Vec3, normal: Vec3) -> (f32, f32) {
    use std::f32::consts::{FRAC_PI_2, PI};
    let (normal_on_view, normal_on_ortho, proj_length) = slice_normal(dir_x, dir_y, view, normal);
    let in_slice = proj_length > 1e-6;
    let safe_length = if in_slice { proj_length } else { 1.0 };
    let cos_gamma = (normal_on_view / safe_length).clamp(-1.0, 1.0);
    let gamma = if normal_on_ortho < 0.0 {
        -acos_poly(cos_gamma)
    } else {
        acos_poly(cos_gamma)
    };
    let cos_theta = horizon_cos.clamp(-1.0, 1.0);
    let theta = acos_poly(cos_theta);
    let sin_theta = (1.0 - cos_theta * cos_theta).max(0.0).sqrt();
    let clamped = theta - gamma >= FRAC_PI_2;
    let h = if clamped { gamma + FRAC_PI_2 } else { theta };
    // |n_p| cos(2h - gamma), with |n_p| cos(gamma) and |n_p| sin(gamma) as above.
    let weighted_cos_2h_minus_gamma = if clamped {
        -normal_on_view
    } else {
        (2.0 * cos_theta * cos_theta - 1.0) * normal_on_view + (2.0 * cos_theta * sin_theta) * normal_on_ortho
    };
    let visible = 0.25 * (normal_on_view - weighted_cos_2h_minus_gamma + 2.0 * h * normal_on_ortho);
    let open = 0.25 * (2.0 * normal_on_view + (2.0 * gamma + PI) * normal_on_ortho);
    if in_slice {
        (visible, open)
    } else {
        (0.0, 0.0)
    }
}

/// Cosine-weighted visibility from the horizons of every direction of `dirs` (see
/// [`half_slice`]): the visible arcs summed and divided by the same sum for an open hemisphere
/// (rather than by N/2), which cancels the error of the finite set of slices, so an open surface
/// is exactly 1 whatever its tilt. Directions go [`LANES`] at a time through straight-line code
/// the compiler vectorises; the sums run in direction order, so every instruction set gives the
/// same bits.
#[inline(always)]
pub(crate) fn slice_visibility(dirs: &[Vec2], horizons: &[f32], view: Vec3, normal: Vec3) -> f32 {
    let (mut visible_total, mut open_total) = (0.0f32, 0.0f32);
    for (dirs, horizons) in dirs.chunks(LANES).zip(horizons.chunks(LANES)) {
        let (mut dir_x, mut dir_y, mut horizon) = ([0f32; LANES], [0f32; LANES], [-1f32; LANES]);
        for (l, dir) in dirs.iter().enumerate() {
            (dir_x[l], dir_y[l], horizon[l]) = (dir.x, dir.y, horizons[l]);
        }
        let (mut visible, mut open) = ([0f32; LANES], [0f32; LANES]);
        for l in 0..LANES {
            (visible[l], open[l]) = half_slice(dir_x[l], dir_y[l], horizon[l], view, normal);
        }
        for l in 0..dirs.len() {
            visible_total += visible[l];
            open_total += open[l];
        }
    }
    if open_total > 0.0 {
        (visible_total / open_total).clamp(0.0, 1.0)
    } else {
        1.0
    }
}

/// Sectors per half-slice of
/// [`Estimator::VisibilityBitmask`](crate::params::Estimator::VisibilityBitmask) (one bit each of a
/// `u32`).
pub const BITMASK_SECTORS: u32 = 32;

/// The bits of the sectors `0..count` (`count <= 32`).
#[inline(always)]
pub(crate) fn sectors_below(count: u32) -> u32 {
    if count >= 32 {
        u32::MAX
    } else {
        (1u32 << count) - 1
    }
}

/// One half-slice of the visibility bitmask, as [`half_slice`] sees it: the slice holds `view`
/// and the screen direction, `normal_on_view = n . view = |n_p| cos(gamma)` and
/// `normal_on_ortho = n . u = |n_p| sin(gamma)`. The hemisphere on this side spans angles
/// `theta` from the view vector up to the tangent plane at `gamma + pi/2`, whose cosine is
/// `-sin(gamma)`; the sectors divide that range evenly in `cos(theta)`, sector `i` covering
/// cosines `1 - i w .. 1 - (i + 1) w` with `w = (1 + sin(gamma)) / 32`. Even in the cosine
/// because the slice's measure `cos(theta - gamma) sin(theta) dtheta` is then a bounded weight
/// times `d cos(theta)`; and it needs no `acos` per sample.
#[derive(Clone, Copy, Default)]
pub(crate) struct HalfSlice {
    pub(crate) normal_on_view: f32,
    pub(crate) normal_on_ortho: f32,
    pub(crate) gamma: f32,
    /// `cos(gamma + pi/2)`, the cosine of the tangent-plane end.
    pub(crate) limit_cos: f32,
    /// `32 / (1 - limit_cos)`: sectors per unit of cosine (infinite for a vanishing side).
    pub(crate) sector_scale: f32,
    /// The cosine-weighted measure of the whole side, `a(gamma + pi/2)` of [`half_slice`].
    pub(crate) open: f32,
}

impl HalfSlice {
    /// The half-slice of screen direction `(dir_x, dir_y)` (image rows grow downwards); `None`
    /// for a normal perpendicular to the slice (no weight).
    #[cfg(test)]
    fn new(dir_x: f32, dir_y: f32, view: Vec3, normal: Vec3) -> Option<HalfSlice> {
        let (weighted, slice) = HalfSlice::lane(dir_x, dir_y, view, normal);
        weighted.then_some(slice)
    }

    /// `HalfSlice::new` (tests) without branches, for lanes: whether the slice has weight, and the
    /// slice (its values are meaningless without weight).
    #[inline(always)]
    pub(crate) fn lane(dir_x: f32, dir_y: f32, view: Vec3, normal: Vec3) -> (bool, HalfSlice) {
        use std::f32::consts::PI;
        let (normal_on_view, normal_on_ortho, proj_length) = slice_normal(dir_x, dir_y, view, normal);
        let weighted = proj_length > 1e-6;
        let safe_length = if weighted { proj_length } else { 1.0 };
        let cos_gamma = (normal_on_view / safe_length).clamp(-1.0, 1.0);
        let gamma_magnitude = acos_poly(cos_gamma);
        let gamma = if normal_on_ortho < 0.0 {
            -gamma_magnitude
        } else {
            gamma_magnitude
        };
        let limit_cos = (-normal_on_ortho / safe_length).clamp(-1.0, 1.0);
        let span = 1.0 - limit_cos;
        let slice = HalfSlice {
            normal_on_view,
            normal_on_ortho,
            gamma,
            limit_cos,
            sector_scale: if span > 1e-6 {
                BITMASK_SECTORS as f32 / span
            } else {
                f32::INFINITY
            },
            open: 0.25 * (2.0 * normal_on_view + (2.0 * gamma + PI) * normal_on_ortho),
        };
        (weighted, slice)
    }

    /// The sector boundary nearest to cosine `cos_theta` (0 at the view vector, 32 at the
    /// tangent plane and below): rounding to the nearest boundary rather than outwards, so that
    /// an interval narrower than half a sector (a flat surface's own samples, within rounding of
    /// the tangent plane) sets nothing and quantisation errs both ways.
    #[inline(always)]
    pub(crate) fn sector(&self, cos_theta: f32) -> u32 {
        ((1.0 - cos_theta) * self.sector_scale + 0.5).clamp(0.0, BITMASK_SECTORS as f32 + 0.5) as u32
    }

    /// `a(theta)` of [`half_slice`] without its constant: `(-|n_p| cos(2 theta - gamma) + 2
    /// theta |n_p| sin(gamma)) / 4`, from `cos(theta)`, `sin(theta)` and `theta`.
    #[inline(always)]
    pub(crate) fn antiderivative(&self, cos_theta: f32, sin_theta: f32, theta: f32) -> f32 {
        let weighted_cos_2theta_minus_gamma = (2.0 * cos_theta * cos_theta - 1.0) * self.normal_on_view
            + (2.0 * cos_theta * sin_theta) * self.normal_on_ortho;
        0.25 * (2.0 * theta * self.normal_on_ortho - weighted_cos_2theta_minus_gamma)
    }

    /// `a` at sector boundary `i`; the last boundary is the tangent plane itself, so that the
    /// whole side integrates to [`HalfSlice::open`] exactly. Without branches, for lanes.
    #[inline(always)]
    pub(crate) fn antiderivative_at(&self, i: u32) -> f32 {
        let tangent_plane = i >= BITMASK_SECTORS;
        let boundary_cos = (1.0 - i as f32 / self.sector_scale).clamp(-1.0, 1.0);
        let boundary_theta = acos_poly(boundary_cos);
        let cos_theta = if tangent_plane { self.limit_cos } else { boundary_cos };
        let sin_theta = (1.0 - cos_theta * cos_theta).max(0.0).sqrt();
        let theta = if tangent_plane {
            self.gamma + std::f32::consts::FRAC_PI_2
        } else {
            boundary_theta
        };
        self.antiderivative(cos_theta, sin_theta, theta)
    }

    /// The cosine-weighted measure of the sectors set in `mask`, one closed-form term per run
    /// of set bits.
    #[cfg(test)]
    fn occluded(&self, mask: u32) -> f32 {
        let mut lanes = [HalfSlice::default(); LANES];
        lanes[0] = *self;
        occluded_lanes(&lanes, [mask, 0, 0, 0, 0, 0, 0, 0])[0]
    }
}

/// The lowest run of set bits of `mask`, as sector boundaries `(from, to)`; `(0, 0)` for none.
#[inline(always)]
pub(crate) fn lowest_run(mask: u32) -> (u32, u32) {
    if mask == 0 {
        return (0, 0);
    }
    let from = mask.trailing_zeros();
    (from, from + (mask >> from).trailing_ones())
}

/// `HalfSlice::occluded` (tests) of `N` slices and masks at once, run by run: straight-line code
/// per lane, which the compiler vectorises (each lane adds its runs in the scalar order).
#[inline(always)]
pub(crate) fn occluded_lanes<const N: usize>(slices: &[HalfSlice; N], mut masks: [u32; N]) -> [f32; N] {
    let mut total = [0f32; N];
    while masks.iter().any(|&mask| mask != 0) {
        let (mut from, mut to) = ([0u32; N], [0u32; N]);
        for l in 0..N {
            (from[l], to[l]) = lowest_run(masks[l]);
        }
        for l in 0..N {
            let term = slices[l].antiderivative_at(to[l]) - slices[l].antiderivative_at(from[l]);
            if masks[l] != 0 {
                total[l] += term;
            }
            masks[l] &= !sectors_below(to[l]);
        }
    }
    for l in 0..N {
        total[l] = total[l].clamp(0.0, slices[l].open.max(0.0));
    }
    total
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f32::consts::{FRAC_PI_2, PI};

    #[test]
    fn acos_poly_matches_the_library_acos() {
        let mut worst = 0.0f32;
        for i in 0..=20_000 {
            let x = -1.0 + i as f32 / 10_000.0;
            worst = worst.max((acos_poly(x) - x.acos()).abs());
        }
        assert!(worst < 5e-7, "largest error {worst}");
        assert_eq!(acos_poly(1.0), 0.0);
    }

    /// The slice integral as first written, with library trigonometry.
    fn half_slice_by_trig(dir: Vec2, horizon_cos: f32, view: Vec3, normal: Vec3) -> (f32, f32) {
        let dir = Vec3::new(dir.x, -dir.y, 0.0);
        let ortho = (dir - view * dir.dot(view)).normalize_or_zero();
        let axis = ortho.cross(view);
        let projected = normal - axis * normal.dot(axis);
        let length = projected.length();
        if length <= 1e-6 {
            return (0.0, 0.0);
        }
        let cos_gamma = (projected.dot(view) / length).clamp(-1.0, 1.0);
        let gamma = cos_gamma.acos() * if ortho.dot(projected) < 0.0 { -1.0 } else { 1.0 };
        let arc = |h: f32| 0.25 * (-(2.0 * h - gamma).cos() + cos_gamma + 2.0 * h * gamma.sin());
        let theta = horizon_cos.clamp(-1.0, 1.0).acos();
        let h = gamma + (theta - gamma).min(FRAC_PI_2);
        (length * arc(h), length * arc(gamma + FRAC_PI_2))
    }

    #[test]
    fn half_slice_matches_the_trigonometric_form() {
        let mut worst = 0.0f32;
        for v in 0..6 {
            let view = Vec3::new(0.3 * (v as f32 - 2.5), 0.2 * (v as f32 - 3.0), 1.0).normalize();
            for n in 0..12 {
                let (a, b) = (n as f32 * 0.52, (n % 5) as f32 * 0.31 - 0.6);
                let normal = (view + Vec3::new(a.cos() * b, a.sin(), b)).normalize();
                for d in 0..8 {
                    let angle = d as f32 * PI / 4.0 + 0.1;
                    let dir = Vec2::new(angle.cos(), angle.sin());
                    for h in 0..21 {
                        let horizon_cos = -1.0 + h as f32 * 0.1;
                        let fast = half_slice(dir.x, dir.y, horizon_cos, view, normal);
                        let slow = half_slice_by_trig(dir, horizon_cos, view, normal);
                        worst = worst.max((fast.0 - slow.0).abs()).max((fast.1 - slow.1).abs());
                    }
                }
            }
        }
        // Both are f32: near |cos| = 1, where acos is ill-conditioned, each is off by a few 1e-6.
        assert!(worst < 1e-5, "largest difference {worst}");
    }

    /// The bitmask's closed form against quadrature of the slice measure
    /// `|n_p| cos(theta - gamma) sin(theta)` over each run's angles, and its bookkeeping: a full
    /// mask is the open side, disjoint masks add, an empty mask is 0, and a mask equal to the
    /// horizon's occluded arc gives the horizon integral's answer.
    #[test]
    fn bitmask_sectors_integrate_the_slice_measure() {
        let quadrature = |slice: &HalfSlice, projected: f32, from: f32, to: f32| {
            let steps = 4000;
            let (a, b) = (from as f64, to as f64);
            let gamma = slice.gamma as f64;
            (0..steps)
                .map(|k| {
                    let theta = a + (b - a) * (k as f64 + 0.5) / steps as f64;
                    (theta - gamma).cos() * theta.sin() * (b - a) / steps as f64
                })
                .sum::<f64>() as f32
                * projected
        };
        let mut checked = 0;
        for v in 0..4 {
            let view = Vec3::new(0.3 * (v as f32 - 1.5), 0.2 * (v as f32 - 2.0), 1.0).normalize();
            for n in 0..10 {
                let (a, b) = (n as f32 * 0.61, (n % 4) as f32 * 0.35 - 0.5);
                let normal = (view + Vec3::new(a.cos() * b, a.sin(), b)).normalize();
                for d in 0..8 {
                    let angle = d as f32 * PI / 4.0 + 0.2;
                    let Some(slice) = HalfSlice::new(angle.cos(), angle.sin(), view, normal) else {
                        continue;
                    };
                    if !slice.sector_scale.is_finite() {
                        continue;
                    }
                    let projected = (slice.normal_on_view.powi(2) + slice.normal_on_ortho.powi(2)).sqrt();
                    let theta_at = |i: u32| (1.0 - i as f32 / slice.sector_scale).clamp(-1.0, 1.0).acos();
                    assert!((slice.occluded(u32::MAX) - slice.open).abs() < 1e-6);
                    assert_eq!(slice.occluded(0), 0.0);
                    let whole = quadrature(&slice, projected, 0.0, slice.gamma + FRAC_PI_2);
                    assert!((whole - slice.open).abs() < 1e-4, "{whole} vs {}", slice.open);
                    for (from, to) in [(0u32, 5u32), (3, 17), (10, 32), (31, 32), (0, 1)] {
                        let mask = sectors_below(to) & !sectors_below(from);
                        let end = if to == 32 {
                            slice.gamma + FRAC_PI_2
                        } else {
                            theta_at(to)
                        };
                        let expect = quadrature(&slice, projected, theta_at(from), end);
                        let got = slice.occluded(mask);
                        assert!((got - expect).abs() < 2e-5, "sectors {from}..{to}: {got} vs {expect}");
                        let other = !mask & 0x0f0f_0f0f;
                        let sum = slice.occluded(mask) + slice.occluded(other);
                        assert!((slice.occluded(mask | other) - sum).abs() < 1e-5);
                        checked += 1;
                    }
                    // Occluding everything from a horizon down equals the horizon integral.
                    for i in [4u32, 12, 20, 28] {
                        let horizon_cos = 1.0 - i as f32 / slice.sector_scale;
                        let (visible, open) = half_slice(angle.cos(), angle.sin(), horizon_cos, view, normal);
                        let from_mask = slice.open - slice.occluded(!sectors_below(i));
                        assert!((open - slice.open).abs() < 1e-6);
                        assert!((visible - from_mask).abs() < 2e-5, "{visible} vs {from_mask}");
                    }
                }
            }
        }
        assert!(checked > 1000, "{checked} runs checked");
    }

    #[test]
    fn sector_rounding_ignores_slivers_and_clamps_to_the_tangent_plane() {
        let view = Vec3::Z;
        let slice = HalfSlice::new(1.0, 0.0, view, Vec3::new(0.3, 0.0, 1.0).normalize()).unwrap();
        let width = 1.0 / slice.sector_scale;
        // A cosine just inside the tangent plane rounds to the last boundary: nothing is set.
        assert_eq!(slice.sector(slice.limit_cos + 0.4 * width), BITMASK_SECTORS);
        assert_eq!(slice.sector(slice.limit_cos - 1.0), BITMASK_SECTORS);
        assert_eq!(slice.sector(1.0), 0);
        assert_eq!(slice.sector(1.0 - 2.6 * width), 3);
        assert_eq!(sectors_below(0), 0);
        assert_eq!(sectors_below(32), u32::MAX);
        assert_eq!(sectors_below(3), 0b111);
    }
}
