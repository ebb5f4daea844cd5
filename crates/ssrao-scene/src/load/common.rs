//! What the loaders share: recentring coordinates that lie far from the origin, the side a
//! scene is first seen from, and colour bytes to linear RGB.

use glam::{DVec3, Vec3};

/// How far from the origin, in multiples of its half-diagonal, a box of points may lie before
/// it is recentred: there f32 coordinates resolve 1.2e-4 of the box, about the depth precision of
/// a 16-bit buffer, and ordinary files (a molecule off its origin, a building beside its site's)
/// stay as they are.
const FAR: f64 = 1000.0;

/// The centre of the bounding box of `points` if it lies more than [`FAR`] half-diagonals from
/// the origin, else zero: the shift that keeps f32 coordinates precise.
pub(crate) fn far_offset(points: impl IntoIterator<Item = DVec3>) -> DVec3 {
    let (min, max) = points.into_iter().filter(|p| p.is_finite()).fold(
        (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
        |(min, max), p| (min.min(p), max.max(p)),
    );
    let centre = (min + max) * 0.5;
    if centre.is_finite() && centre.length() > FAR * ((max - min) * 0.5).length() {
        centre
    } else {
        DVec3::ZERO
    }
}

/// `points` (read in f64) less `offset`, as f32.
pub(crate) fn shifted(points: &[DVec3], offset: DVec3) -> Vec<Vec3> {
    points.iter().map(|&p| (p - offset).as_vec3()).collect()
}

/// An sRGB colour of `full_scale` (255 for 8 bits, 1 for fractions; as PLY, OFF and OBJ files
/// store them) in linear RGB.
pub(crate) fn srgb_to_linear(rgb: [f32; 3], full_scale: f32) -> [f32; 3] {
    rgb.map(|c| ssrao_core::shading::srgb_to_linear(c / full_scale))
}

/// Where a mesh is first seen from: in front (+z), a little above and to the right; but a flat
/// mesh (one side under a quarter of the next shortest: a terrain, a floor plan, a plate, a
/// facade) from the side of its thin axis, since along its plane it would be seen edge-on.
pub(crate) fn framing_direction(bounds: Option<(Vec3, Vec3)>) -> Vec3 {
    const FRONT: Vec3 = Vec3::new(0.3, 0.35, 1.0);
    let Some((min, max)) = bounds else {
        return FRONT;
    };
    let extent = (max - min).to_array();
    let thin = (0..3).min_by(|&a, &b| extent[a].total_cmp(&extent[b])).unwrap_or(2);
    let next = (0..3)
        .filter(|&a| a != thin)
        .map(|a| extent[a])
        .fold(f32::INFINITY, f32::min);
    if extent[thin] >= 0.25 * next || !next.is_finite() {
        return FRONT;
    }
    match thin {
        // A y-up terrain or floor: an aerial view, 40 degrees above it.
        1 => Vec3::new(0.3, 1.0, 1.0),
        // A facade in the yz plane: from +x.
        0 => Vec3::new(1.0, 0.35, 0.3),
        // Flat in z (a plate, or a z-up terrain): the front view already faces it.
        _ => FRONT,
    }
}

/// How many of `count` records a header announces to reserve room for, when each takes at least
/// `min_bytes` of the file's `bytes`: never more than the file can hold, so that a count of 1e9
/// in a file of a few bytes reserves nothing (the file then ends before its records, an error).
pub(crate) fn capacity_for(count: usize, bytes: usize, min_bytes: usize) -> usize {
    count.min(bytes / min_bytes.max(1))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Flat meshes are first seen from the side of their thin axis, everything else from the
    /// front: a terrain from above, a facade from +x; a cube, a figure and a z-flat plate in front.
    #[test]
    fn flat_meshes_are_framed_from_their_thin_side() {
        let framed = |extent: [f32; 3]| framing_direction(Some((Vec3::ZERO, Vec3::from_array(extent))));
        let front = Vec3::new(0.3, 0.35, 1.0);
        assert_eq!(framed([10.0, 0.5, 8.0]), Vec3::new(0.3, 1.0, 1.0));
        assert_eq!(framed([0.2, 3.0, 4.0]), Vec3::new(1.0, 0.35, 0.3));
        for extent in [[1.0, 1.0, 1.0], [0.5, 1.8, 0.3], [4.0, 3.0, 0.1], [1.0, 0.3, 1.0]] {
            assert_eq!(framed(extent), front, "{extent:?}");
        }
        assert_eq!(framing_direction(None), front);
    }
}
