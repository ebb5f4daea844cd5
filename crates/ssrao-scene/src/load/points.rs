//! Point clouds (a PLY file of vertices and no faces; an `.xyz` file of bare `x y z` lines, as
//! scanners and particle codes write them) shown as spheres: a particle simulation or a granular
//! packing is a set of spheres, and a scan's points get a body the AO can see. The radius is the
//! file's own (a PLY `radius` property), else `--point-radius`, else [`auto_radius`]: touching
//! neighbours for an ordered cloud, a closed surface for a scan.

use super::LoadError;
use crate::{Scene, Sphere, ViewHint};
use glam::{DVec3, IVec3, Vec3};
use std::path::Path;

/// Points the nearest-neighbour spacing is measured on (evenly spread over the file): the
/// median of this many is stable to a percent, and the search stays a few milliseconds for
/// clouds of millions.
const SPACING_SAMPLES: usize = 4096;

/// Neighbours looked at for the automatic radius.
const NEIGHBOURS: usize = 4;

/// The median second-nearest neighbour of an ordered cloud (a lattice, a packing, beads on a
/// chain) is about as near as the nearest (1.0-1.1x); of points strewn at random it is 1.3x
/// (in space) to 1.6x (on a surface) farther.
const ORDERED_RATIO: f32 = 1.2;

/// The radius a point cloud is shown with, from the median distances of its points to their
/// nearest, second and fourth nearest neighbours (coincident points not counted). An ordered
/// cloud (the second neighbour about as near as the first) gets half the nearest distance, so
/// neighbours touch, as the particles of a packing or a lattice do. Points strewn at random
/// (a scan of a surface) have a nearest neighbour far nearer than their spacing, and spheres of
/// half that leave the surface mostly holes; they get the fourth-neighbour distance, whose
/// spheres cover a surface about three times over (unit-tested). `None` when no two points are
/// apart.
///
/// Neighbours are found in a grid of sorted cells (a k-d tree crate such as kiddo would add forty crates
/// for these medians), over up to 4096 points spread through the file. The first cell size is
/// the one at which the points would fill their box one per cell; a point whose neighbours are
/// not all found within three rings of cells is left out, and while more than half are left out
/// (a cloud along a line or a sheet, much sparser than its box) the cells grow fourfold.
pub fn auto_radius(points: &[Vec3]) -> Option<f32> {
    let (min, max) = bounds(points)?;
    let extent = max - min;
    if extent.max_element() <= 0.0 {
        return None;
    }
    // In f64: the box's volume in f32 underflows for clouds under 1e-13 across (and overflows
    // above 1e13), which would leave the first cell size 0 (or infinite) whatever the units.
    let volume = extent
        .max(Vec3::splat(extent.max_element() * 1e-3))
        .as_dvec3()
        .element_product();
    let mut cell = (volume / points.len() as f64).cbrt() as f32;
    let samples: Vec<usize> = (0..points.len())
        .step_by(points.len().div_ceil(SPACING_SAMPLES).max(1))
        .collect();
    let wanted = NEIGHBOURS.min(points.len() - 1).max(1);
    while cell.is_finite() && cell > 0.0 && cell <= 2.0 * extent.max_element() {
        let found = neighbour_spacing(points, &samples, min, cell, wanted);
        if found.len() * 2 >= samples.len() {
            let median = |k: usize| {
                let mut distances: Vec<f32> = found.iter().map(|d| d[k.min(wanted - 1)]).collect();
                let middle = distances.len() / 2;
                *distances.select_nth_unstable_by(middle, f32::total_cmp).1
            };
            let nearest = median(0);
            return Some(if median(1) <= ORDERED_RATIO * nearest {
                0.5 * nearest
            } else {
                median(NEIGHBOURS - 1)
            });
        }
        cell *= 4.0;
    }
    None
}

/// Rings of cells searched around a point's own.
const MAX_RING: i32 = 3;

/// For each of `samples` whose `wanted` nearest neighbours (at a positive distance) lie within
/// [`MAX_RING`] rings of cells of size `cell`, their distances, ascending (the first `wanted`).
fn neighbour_spacing(
    points: &[Vec3],
    samples: &[usize],
    min: Vec3,
    cell: f32,
    wanted: usize,
) -> Vec<[f32; NEIGHBOURS]> {
    let key = |p: Vec3| ((p - min) / cell).floor().as_ivec3();
    // The points sorted by cell (one sort, no allocation per cell: clouds of millions), a
    // cell's members found by binary search. Cells are packed 21 bits an axis; the cell sizes
    // tried keep every cell index of the box within that.
    let pack = |cell: IVec3| -> Option<u64> {
        const SPAN: i32 = 1 << 20;
        let inside = |c: i32| (-SPAN..SPAN).contains(&c);
        (inside(cell.x) && inside(cell.y) && inside(cell.z))
            .then(|| ((cell.x + SPAN) as u64) << 42 | ((cell.y + SPAN) as u64) << 21 | (cell.z + SPAN) as u64)
    };
    let mut sorted: Vec<(u64, u32)> = points
        .iter()
        .enumerate()
        .filter_map(|(index, &p)| pack(key(p)).map(|k| (k, index as u32)))
        .collect();
    sorted.sort_unstable_by_key(|&(k, _)| k);
    let members = |cell: IVec3| -> &[(u64, u32)] {
        let Some(k) = pack(cell) else { return &[] };
        let start = sorted.partition_point(|&(other, _)| other < k);
        let end = start + sorted[start..].partition_point(|&(other, _)| other == k);
        &sorted[start..end]
    };
    samples
        .iter()
        .filter_map(|&index| {
            let p = points[index];
            let home = key(p);
            // The `wanted` smallest squared distances so far, ascending.
            let mut nearest_sq = [f32::INFINITY; NEIGHBOURS];
            for ring in 0..=MAX_RING {
                for dz in -ring..=ring {
                    for dy in -ring..=ring {
                        for dx in -ring..=ring {
                            if dx.abs().max(dy.abs()).max(dz.abs()) != ring {
                                continue;
                            }
                            for &(_, other) in members(home + IVec3::new(dx, dy, dz)) {
                                let distance_sq = points[other as usize].distance_squared(p);
                                if distance_sq > 0.0 && distance_sq < nearest_sq[wanted - 1] {
                                    let at = nearest_sq[..wanted].partition_point(|&d| d < distance_sq);
                                    nearest_sq.copy_within(at..wanted - 1, at + 1);
                                    nearest_sq[at] = distance_sq;
                                }
                            }
                        }
                    }
                }
                // Any point beyond the rings searched is farther than this from `p`.
                if nearest_sq[wanted - 1].sqrt() <= ring as f32 * cell {
                    return Some(nearest_sq.map(f32::sqrt));
                }
            }
            None
        })
        .collect()
}

fn bounds(points: &[Vec3]) -> Option<(Vec3, Vec3)> {
    let first = *points.first()?;
    Some(
        points
            .iter()
            .fold((first, first), |(lo, hi), &p| (lo.min(p), hi.max(p))),
    )
}

/// The scene of a point cloud at `positions` (the file's coordinates, recentred here where they
/// lie far from the origin): a sphere per point, of `radii[i]` where the file gives radii, else
/// `radius`, else [`auto_radius`]; `colors` per point or empty (then `color`).
pub(super) fn point_scene(
    path: &Path,
    positions: &[DVec3],
    radii: Option<Vec<f32>>,
    colors: Vec<[f32; 3]>,
    radius: Option<f32>,
    color: [f32; 3],
) -> Result<Scene, LoadError> {
    if positions.is_empty() {
        return Err(LoadError::new(path, "the file holds no points"));
    }
    let offset = crate::load::common::far_offset(positions.iter().copied());
    let points = crate::load::common::shifted(positions, offset);
    let (radii, how) = match (radii, radius) {
        (Some(radii), _) => {
            if let Some(bad) = radii.iter().position(|r| !(r.is_finite() && *r > 0.0)) {
                return Err(LoadError::new(
                    path,
                    format!(
                        "point {bad} has radius {}: radii must be finite and positive",
                        radii[bad]
                    ),
                ));
            }
            (radii, "the file's radii".to_string())
        }
        (None, Some(r)) => (vec![r; points.len()], format!("radius {r}")),
        (None, None) => {
            let r = auto_radius(&points)
                .ok_or_else(|| LoadError::new(path, "all its points coincide: give them a size with --point-radius"))?;
            (
                vec![r; points.len()],
                format!("radius {r:.4} from their spacing; --point-radius sets it"),
            )
        }
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let mut scene = Scene::new(format!("{name} ({} points as spheres, {how})", points.len()));
    scene.spheres = points
        .iter()
        .zip(&radii)
        .enumerate()
        .map(|(i, (&center, &radius))| Sphere {
            center,
            radius,
            color: colors.get(i).copied().unwrap_or(color),
        })
        .collect();
    scene.view = ViewHint::Framing {
        direction: crate::load::common::framing_direction(scene.bounds()),
        up: Vec3::Y,
    };
    scene.offset = offset;
    Ok(scene)
}

/// The fields of a point list's line, split at spaces, tabs and commas.
fn list_fields(line: &str) -> Vec<&str> {
    line.split(|c: char| c.is_whitespace() || c == ',')
        .filter(|f| !f.is_empty())
        .collect()
}

/// Whether `text` is a bare point list (its first line three or more numbers), not an XYZ
/// molecule (an atom count, a comment, then element and coordinates).
pub(super) fn is_point_list(text: &str) -> bool {
    let Some(first) = text
        .lines()
        .map(str::trim)
        .find(|line| !line.is_empty() && !line.starts_with('#'))
    else {
        return false;
    };
    let fields = list_fields(first);
    fields.len() >= 3 && fields.iter().all(|f| f.parse::<f64>().is_ok())
}

/// A point list: `x y z` per line (spaces, tabs or commas), optionally followed by more
/// columns, `#` starting a comment. Read as the tools that write them do:
/// - a first line of names (a CSV header) says which columns are `x`, `y`, `z` and the colour
///   (`r`/`red`, `g`/`green`, `b`/`blue`);
/// - a first line of one integer is a point count (Leica `.pts`), and seven columns there are
///   `x y z intensity r g b`;
/// - otherwise `x y z r g b` from six columns on (CloudCompare's and MeshLab's ASCII export).
///
/// Colours are 0..255 integers or 0..1 reals.
pub(super) fn load_point_list(
    path: &Path,
    text: &str,
    radius: Option<f32>,
    color: [f32; 3],
) -> Result<Scene, LoadError> {
    let mut positions = Vec::new();
    let mut colors = Vec::new();
    let mut columns = None;
    // Which columns hold x y z and the colour: from a header, else by the column count.
    let (mut axes, mut color_columns): ([usize; 3], Option<[usize; 3]>) = ([0, 1, 2], None);
    let mut counted = false;
    let mut first = true;
    for (number, line) in text.lines().enumerate() {
        let line = line.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let fields = list_fields(line);
        if std::mem::take(&mut first) {
            if fields.len() == 1 && fields[0].parse::<u64>().is_ok() {
                counted = true;
                continue;
            }
            if fields.iter().any(|f| f.parse::<f64>().is_err()) {
                let names: Vec<String> = fields
                    .iter()
                    .map(|f| f.trim_matches('"').to_ascii_lowercase())
                    .collect();
                let find = |wanted: &[&str]| names.iter().position(|n| wanted.contains(&n.as_str()));
                axes = match (find(&["x"]), find(&["y"]), find(&["z"])) {
                    (Some(x), Some(y), Some(z)) => [x, y, z],
                    _ => {
                        return Err(LoadError::at_line(
                            path,
                            number + 1,
                            format!("the header '{line}' names no x, y and z columns"),
                        ))
                    }
                };
                color_columns = match (find(&["r", "red"]), find(&["g", "green"]), find(&["b", "blue"])) {
                    (Some(r), Some(g), Some(b)) => Some([r, g, b]),
                    _ => Some([usize::MAX; 3]),
                };
                continue;
            }
        }
        let values: Vec<f64> = fields
            .iter()
            .map(|f| {
                f.parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| LoadError::at_line(path, number + 1, format!("'{f}' is not a number")))
            })
            .collect::<Result<_, _>>()?;
        if values.len() < 3 {
            return Err(LoadError::at_line(
                path,
                number + 1,
                format!("expected x y z, found '{line}'"),
            ));
        }
        match columns {
            None => {
                columns = Some(values.len());
                color_columns = color_columns.or(match values.len() {
                    7 if counted => Some([4, 5, 6]),
                    n if n >= 6 => Some([3, 4, 5]),
                    _ => None,
                });
            }
            Some(count) if count != values.len() => {
                return Err(LoadError::at_line(
                    path,
                    number + 1,
                    format!("{} columns where the first point has {count}", values.len()),
                ))
            }
            Some(_) => {}
        }
        let column = |index: usize| {
            values
                .get(index)
                .copied()
                .ok_or_else(|| LoadError::at_line(path, number + 1, format!("no column {} in '{line}'", index + 1)))
        };
        positions.push(DVec3::new(column(axes[0])?, column(axes[1])?, column(axes[2])?));
        if let Some([r, g, b]) = color_columns.filter(|c| c[0] != usize::MAX) {
            colors.push([column(r)?, column(g)?, column(b)?]);
        }
    }
    // Colour columns: all within 0..255; 0..1 reals unless any exceeds 1.
    let colors: Vec<[f32; 3]> = if !colors.is_empty() && colors.iter().flatten().all(|c| (0.0..=255.0).contains(c)) {
        let scale = if colors.iter().flatten().any(|&c| c > 1.0) {
            255.0
        } else {
            1.0
        };
        colors
            .iter()
            .map(|c| crate::load::common::srgb_to_linear([c[0] as f32, c[1] as f32, c[2] as f32], scale))
            .collect()
    } else {
        Vec::new()
    };
    point_scene(path, &positions, None, colors, radius, color)
}

/// The next line of a LAMMPS dump after the `ITEM:` line `number`, which announced `what`.
fn next_line<'a>(
    lines: &mut impl Iterator<Item = (usize, &'a str)>,
    path: &Path,
    number: usize,
    what: &str,
) -> Result<(usize, &'a str), LoadError> {
    lines
        .next()
        .ok_or_else(|| LoadError::at_line(path, number, format!("LAMMPS dump: the file ends before its {what}")))
}

/// The first frame of a LAMMPS dump (`dump atom` or `dump custom`, text): a sphere per atom at
/// `x y z` (or unwrapped `xu yu zu`, or `xs ys zs` scaled to the box, orthogonal boxes), of its
/// `radius` or half its `diameter` column where the dump has one, coloured by `type`.
pub(super) fn load_lammps_dump(path: &Path, text: &str, radius: Option<f32>) -> Result<Scene, LoadError> {
    let mut lines = text.lines().enumerate().map(|(n, line)| (n + 1, line.trim()));
    let (mut count, mut bounds) = (None::<usize>, Vec::<[f64; 2]>::new());
    let (header_line, columns) = loop {
        let (number, line) = lines
            .next()
            .ok_or_else(|| LoadError::new(path, "LAMMPS dump: no 'ITEM: ATOMS' section"))?;
        let Some(item) = line.strip_prefix("ITEM:") else {
            continue;
        };
        let item = item.trim();
        if item.starts_with("NUMBER OF ATOMS") {
            let (at, value) = next_line(&mut lines, path, number, "atom count")?;
            count =
                Some(value.parse().map_err(|_| {
                    LoadError::at_line(path, at, format!("LAMMPS dump: '{value}' is not an atom count"))
                })?);
        } else if item.starts_with("BOX BOUNDS") {
            bounds.clear();
            for _ in 0..3 {
                let (at, value) = next_line(&mut lines, path, number, "box bounds")?;
                let numbers: Vec<f64> = value.split_whitespace().filter_map(|f| f.parse().ok()).collect();
                if numbers.len() < 2 {
                    return Err(LoadError::at_line(
                        path,
                        at,
                        format!("LAMMPS dump: '{value}' is not a box bound"),
                    ));
                }
                bounds.push([numbers[0], numbers[1]]);
            }
            if item.contains("xy") {
                // A triclinic box: its bounds are not the box's edges, and scaled
                // coordinates would need the tilt factors.
                bounds.clear();
            }
        } else if let Some(names) = item.strip_prefix("ATOMS") {
            break (number, names.split_whitespace().collect::<Vec<_>>());
        }
    };
    let count = count.ok_or_else(|| {
        LoadError::at_line(
            path,
            header_line,
            "LAMMPS dump: no 'ITEM: NUMBER OF ATOMS' before the atoms",
        )
    })?;
    let column = |names: &[&str]| names.iter().find_map(|name| columns.iter().position(|c| c == name));
    let (position, scaled) = match (column(&["x", "xu"]), column(&["xs", "xsu"])) {
        (Some(x), _) => (x, false),
        (None, Some(xs)) => (xs, true),
        (None, None) => {
            return Err(LoadError::at_line(
                path,
                header_line,
                "LAMMPS dump: the atoms have no x, xu or xs column",
            ))
        }
    };
    let axes = [position, position + 1, position + 2];
    if axes.iter().any(|&axis| axis >= columns.len())
        || !["y", "z"]
            .iter()
            .enumerate()
            .all(|(k, axis)| columns[position + k + 1].starts_with(axis))
    {
        return Err(LoadError::at_line(
            path,
            header_line,
            "LAMMPS dump: the coordinates are not three columns x y z",
        ));
    }
    if scaled && bounds.len() != 3 {
        return Err(LoadError::at_line(
            path,
            header_line,
            "LAMMPS dump: scaled coordinates need an orthogonal box (dump x y z instead)",
        ));
    }
    let (radius_column, diameter_column, type_column) = (column(&["radius"]), column(&["diameter"]), column(&["type"]));
    // At least "1 1 0 0 0\n" an atom.
    let capacity = super::common::capacity_for(count, text.len(), 10);
    let (mut positions, mut radii, mut colors) = (Vec::with_capacity(capacity), Vec::new(), Vec::new());
    for read in 0..count {
        let (number, line) = lines.next().ok_or_else(|| {
            LoadError::new(
                path,
                format!("LAMMPS dump: the file ends after {read} of its {count} atoms"),
            )
        })?;
        let fields: Vec<&str> = line.split_whitespace().collect();
        if fields.len() < columns.len() {
            return Err(LoadError::at_line(
                path,
                number,
                format!(
                    "LAMMPS dump: {} columns where the header names {}",
                    fields.len(),
                    columns.len()
                ),
            ));
        }
        let value = |index: usize| {
            fields[index]
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    LoadError::at_line(
                        path,
                        number,
                        format!("LAMMPS dump: '{}' is not a number", fields[index]),
                    )
                })
        };
        let mut p = DVec3::new(value(axes[0])?, value(axes[1])?, value(axes[2])?);
        if scaled {
            p = DVec3::new(
                bounds[0][0] + p.x * (bounds[0][1] - bounds[0][0]),
                bounds[1][0] + p.y * (bounds[1][1] - bounds[1][0]),
                bounds[2][0] + p.z * (bounds[2][1] - bounds[2][0]),
            );
        }
        positions.push(p);
        match (radius_column, diameter_column) {
            (Some(r), _) => radii.push(value(r)? as f32),
            (None, Some(d)) => radii.push(0.5 * value(d)? as f32),
            (None, None) => {}
        }
        if let Some(t) = type_column {
            let kind = value(t)? as usize;
            colors.push(super::molecule::chain_color(kind.saturating_sub(1)));
        }
    }
    let radii = (!radii.is_empty()).then_some(radii);
    point_scene(path, &positions, radii, colors, radius, [0.8; 3])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_radius_of_a_lattice_is_half_its_spacing() {
        // A 20^3 lattice of spacing 0.3, a few points doubled (coincident points do not count).
        let mut points = Vec::new();
        for k in 0..20 {
            for j in 0..20 {
                for i in 0..20 {
                    points.push(Vec3::new(i as f32, j as f32, k as f32) * 0.3 + Vec3::new(5.0, -2.0, 1.0));
                }
            }
        }
        points.extend_from_within(..50);
        let radius = auto_radius(&points).unwrap();
        assert!((radius - 0.15).abs() < 1e-5, "radius {radius}");
        // In any units: the box's volume underflowed in f32 below 1e-13 across (the search then
        // never ended) and overflowed above 1e13 (no radius).
        for scale in [1e-15f32, 1e-9, 1e9, 1e15] {
            let scaled: Vec<Vec3> = points.iter().map(|&p| p * scale).collect();
            let radius = auto_radius(&scaled).map(|r| r / scale);
            assert!(
                radius.is_some_and(|r| (r - 0.15).abs() < 1e-4),
                "scale {scale}: {radius:?}"
            );
        }
    }

    #[test]
    fn spheres_of_the_radius_cover_a_scanned_surface() {
        // 20,000 random points on a sphere of radius 10 (a scan): their spheres close the
        // surface, neither holes everywhere nor a blob.
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut uniform = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 40) as f32 / (1u64 << 24) as f32
        };
        let count = 20_000;
        let points: Vec<Vec3> = (0..count)
            .map(|_| {
                let (height, azimuth) = (2.0 * uniform() - 1.0, std::f32::consts::TAU * uniform());
                let ring = (1.0 - height * height).sqrt();
                Vec3::new(ring * azimuth.cos(), height, ring * azimuth.sin()) * 10.0
            })
            .collect();
        let radius = auto_radius(&points).unwrap();
        let coverage = count as f32 * std::f32::consts::PI * radius * radius / (4.0 * std::f32::consts::PI * 100.0);
        // Discs strewn at random with a total area three times the surface's leave 5% of it
        // uncovered (e^-3).
        assert!(
            (2.5..4.0).contains(&coverage),
            "radius {radius}: covers the surface {coverage} times"
        );
    }

    #[test]
    fn a_few_points_take_the_neighbours_they_have() {
        // Nine points on a square grid, 2 apart: corners have two neighbours at 2 and the
        // fourth at 4; ordered, touching.
        let points: Vec<Vec3> = (0..9)
            .map(|i| Vec3::new((i % 3) as f32, (i / 3) as f32, 0.0) * 2.0)
            .collect();
        assert_eq!(auto_radius(&points), Some(1.0));
    }

    #[test]
    fn points_along_a_line_with_an_outlier_far_away() {
        // Beads 0.5 apart on a line, and one stray point 10^4 away, which makes the box a
        // sliver that the first cells far undersample.
        let mut points: Vec<Vec3> = (0..2000).map(|i| Vec3::new(i as f32 * 0.5, 1.0, -3.0)).collect();
        points.push(Vec3::new(0.0, 1.0e4, 0.0));
        // A chain is ordered: touching beads.
        assert_eq!(auto_radius(&points), Some(0.25));
    }

    #[test]
    fn coincident_points_have_no_radius() {
        assert_eq!(auto_radius(&[Vec3::ONE; 5]), None);
        assert_eq!(auto_radius(&[Vec3::ONE]), None);
    }

    #[test]
    fn point_lists_are_told_from_xyz_molecules() {
        assert!(is_point_list("1.0 2.0 3.0\n4 5 6\n"));
        assert!(is_point_list("# x,y,z\n1.0,2.0,3.0,255,0,0\n"));
        assert!(!is_point_list("3\nwater\nO 0 0 0\nH 0 0 1\nH 0 1 0\n"));
        assert!(!is_point_list("12 atoms\n"));
    }
}
