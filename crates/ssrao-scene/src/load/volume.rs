//! Volumes: NIfTI-1 (.nii, .nii.gz, .hdr + .img; the nifti crate), NIfTI-2 (read here: the
//! nifti crate reads only NIfTI-1), INRIMAGE-4 (.inr) and raw voxels with a sidecar header (NRRD
//! and MetaImage in their own modules). A
//! 4D file (a time series) shows its first volume. The isovalue is given, or chosen from the
//! histogram by Otsu's method (the threshold that best separates the values into two classes,
//! e.g. air and tissue).

use super::LoadError;
use crate::{Scene, ViewHint, Volume};
use glam::Vec3;
use std::path::Path;

/// Options of the volume loaders.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct VolumeOptions {
    /// Isovalue; `None` = Otsu threshold of the histogram.
    pub iso: Option<f32>,
    /// The most memory, in bytes, a volume may take once loaded ([`BYTES_PER_VOXEL`] a voxel);
    /// `None`: half the machine's physical memory ([`default_memory_budget`]).
    pub max_memory: Option<u64>,
}

/// Memory a voxel takes while a volume loads: its 4-byte value decoded, the copy of the first
/// volume of a series and the copy turned onto the patient's axes.
pub const BYTES_PER_VOXEL: u64 = 12;

/// Half the machine's physical memory (`MemTotal` of `/proc/meminfo`), or 8 GiB where it is not
/// known, and at most half the process's [address-space limit](address_space_limit): the
/// default most memory a volume may take. Under `ulimit -v` an allocation past the limit aborts
/// the process, so the limit is a budget like the memory itself.
pub fn default_memory_budget() -> u64 {
    let total = std::fs::read_to_string("/proc/meminfo").ok().and_then(|text| {
        let line = text.lines().find(|line| line.starts_with("MemTotal:"))?;
        let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
        kib.checked_mul(1024)
    });
    let physical = total.map_or(8 << 30, |bytes| bytes / 2);
    address_space_limit().map_or(physical, |limit| physical.min(limit / 2))
}

/// The process's address-space limit in bytes (`ulimit -v`: the soft limit "Max address space"
/// of `/proc/self/limits`), where one is set.
pub fn address_space_limit() -> Option<u64> {
    let limits = std::fs::read_to_string("/proc/self/limits").ok()?;
    let line = limits.lines().find(|line| line.starts_with("Max address space"))?;
    line.split_whitespace().nth(3)?.parse().ok()
}

/// The voxel count of an array of `sizes` (a header's claim), refused where the product
/// overflows or the volume would take more memory than `options` allow, with what it claims and
/// what it would need.
pub(super) fn voxel_count(path: &Path, sizes: &[usize], options: &VolumeOptions) -> Result<usize, LoadError> {
    let budget = options.max_memory.unwrap_or_else(default_memory_budget);
    let claimed = || sizes.iter().map(usize::to_string).collect::<Vec<_>>().join(" x ");
    let count = sizes.iter().try_fold(1usize, |count, &size| count.checked_mul(size));
    let needed = count.and_then(|count| (count as u64).checked_mul(BYTES_PER_VOXEL));
    match (count, needed) {
        (Some(count), Some(needed)) if needed <= budget => Ok(count),
        (_, needed) => Err(LoadError::new(
            path,
            format!(
                "a volume of {} voxels would need {} of memory, more than the {} allowed (--max-memory)",
                claimed(),
                needed.map_or("more than 16 EiB".to_string(), gibibytes),
                gibibytes(budget)
            ),
        )),
    }
}

/// `bytes` as GiB, for messages.
fn gibibytes(bytes: u64) -> String {
    format!("{:.1} GiB", bytes as f64 / (1u64 << 30) as f64)
}

/// How one voxel is stored on disk.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum VoxelType {
    U8,
    I8,
    U16,
    I16,
    U32,
    I32,
    I64,
    U64,
    F32,
    F64,
}

impl VoxelType {
    pub(super) fn size(self) -> usize {
        match self {
            VoxelType::U8 | VoxelType::I8 => 1,
            VoxelType::U16 | VoxelType::I16 => 2,
            VoxelType::U32 | VoxelType::I32 | VoxelType::F32 => 4,
            VoxelType::I64 | VoxelType::U64 | VoxelType::F64 => 8,
        }
    }

    /// `count` voxels of `body` from byte `start` (of the file `data_path`) as floats, or an error
    /// that says how short the file is.
    pub(super) fn decode_at(
        self,
        data_path: &Path,
        body: &[u8],
        start: usize,
        count: usize,
        big_endian: bool,
    ) -> Result<Vec<f32>, LoadError> {
        let needed = count * self.size();
        match body.get(start..start + needed) {
            Some(voxels) => Ok(self.decode(voxels, big_endian)),
            None => Err(LoadError::new(
                data_path,
                format!(
                    "truncated: {count} voxels of {} bytes need {needed} bytes, found {}",
                    self.size(),
                    body.len().saturating_sub(start)
                ),
            )),
        }
    }

    /// The voxels of `body` (whole voxels only) as floats.
    pub(super) fn decode(self, body: &[u8], big_endian: bool) -> Vec<f32> {
        let size = self.size();
        body.chunks_exact(size)
            .map(|chunk| {
                let mut b = [0u8; 8];
                b[..size].copy_from_slice(chunk);
                if big_endian {
                    b[..size].reverse();
                }
                match self {
                    VoxelType::U8 => b[0] as f32,
                    VoxelType::I8 => b[0] as i8 as f32,
                    VoxelType::U16 => u16::from_le_bytes([b[0], b[1]]) as f32,
                    VoxelType::I16 => i16::from_le_bytes([b[0], b[1]]) as f32,
                    VoxelType::U32 => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f32,
                    VoxelType::I32 => i32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f32,
                    VoxelType::I64 => i64::from_le_bytes(b) as f32,
                    VoxelType::U64 => u64::from_le_bytes(b) as f32,
                    VoxelType::F32 => f32::from_le_bytes([b[0], b[1], b[2], b[3]]),
                    VoxelType::F64 => f64::from_le_bytes(b) as f32,
                }
            })
            .collect()
    }
}

/// Otsu's threshold over a 256-bin histogram of the finite values.
pub fn otsu_threshold(values: &[f32]) -> Option<f32> {
    let (lo, hi) = finite_range(values);
    otsu_within(values, lo, hi)
}

/// The least and greatest finite values (infinite, reversed, where there are none).
fn finite_range(values: &[f32]) -> (f32, f32) {
    values
        .iter()
        .filter(|v| v.is_finite())
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)))
}

/// The isovalue a volume is shown at when none is given: Otsu's threshold, with any class of
/// fewer than 8 voxels left out (one in a million in big volumes; none under 1000 voxels) and
/// the threshold found again among the rest.
/// One hot voxel at 1e30 would otherwise squeeze every other value into the histogram's first
/// bin and put the surface round that voxel alone; a small object is still a class of its own.
pub fn automatic_isovalue(values: &[f32]) -> Option<f32> {
    let (mut lo, mut hi) = finite_range(values);
    let outliers = outlier_voxels(values.iter().filter(|v| v.is_finite()).count());
    // Each round leaves out at least one value, and a handful of rounds covers a handful of
    // outliers at different magnitudes; more than that is data, not outliers.
    for _ in 0..8 {
        let iso = otsu_within(values, lo, hi)?;
        // One pass: each class's count, and the value next to the split on either side.
        let (mut above, mut below) = (0usize, 0usize);
        let (mut highest_below, mut lowest_above) = (f32::NEG_INFINITY, f32::INFINITY);
        for &v in values.iter().filter(|&&v| v >= lo && v <= hi) {
            if v >= iso {
                above += 1;
                lowest_above = lowest_above.min(v);
            } else {
                below += 1;
                highest_below = highest_below.max(v);
            }
        }
        if above < outliers {
            hi = highest_below;
        } else if below < outliers {
            lo = lowest_above;
        } else {
            return Some(iso);
        }
    }
    otsu_within(values, lo, hi)
}

/// How many voxels a class of values must hold to be taken for an object rather than for
/// outliers: 8 (a 2^3 block), one in a million in big volumes, and in volumes under 8000 voxels
/// one in a thousand (none under 1000: there every value is data).
fn outlier_voxels(finite_voxels: usize) -> usize {
    (finite_voxels / 1_000_000).max((finite_voxels / 1000).min(8))
}

/// Otsu's threshold over a 256-bin histogram of the values in `lo..=hi` (`None` where that range
/// is empty or a single value; `lo` and `hi` are never NaN).
fn otsu_within(values: &[f32], lo: f32, hi: f32) -> Option<f32> {
    if hi <= lo {
        return None;
    }
    const BINS: usize = 256;
    let mut histogram = [0u64; BINS];
    let scale = (BINS - 1) as f32 / (hi - lo);
    // A range under about 1e-36 (or over f32's largest) makes the scale infinite (or zero) in f32;
    // such volumes are binned in f64, every other one in f32 as it always was.
    let in_f32 = scale.is_finite() && scale > 0.0;
    let (lo_wide, scale_wide) = (lo as f64, (BINS - 1) as f64 / (hi as f64 - lo as f64));
    let bin = |v: f32| {
        let bin = if in_f32 {
            ((v - lo) * scale) as usize
        } else {
            ((v as f64 - lo_wide) * scale_wide) as usize
        };
        bin.min(BINS - 1)
    };
    for &v in values.iter().filter(|&&v| v >= lo && v <= hi) {
        histogram[bin(v)] += 1;
    }
    let total: u64 = histogram.iter().sum();
    let sum_all: f64 = histogram.iter().enumerate().map(|(i, &c)| i as f64 * c as f64).sum();
    // `best..=best_last`: the bins of the best split. Between two separated classes (a binary
    // mask, a label map) every empty bin splits alike; the middle of them puts the surface
    // half-way between the classes, where the interpolated values cross, rather than on the
    // outer voxels.
    let (mut weight_below, mut sum_below, mut best, mut best_last, mut best_variance) =
        (0u64, 0f64, 0usize, 0usize, -1f64);
    for (i, &count) in histogram.iter().enumerate() {
        weight_below += count;
        sum_below += i as f64 * count as f64;
        let weight_above = total - weight_below;
        if weight_below == 0 || weight_above == 0 {
            continue;
        }
        let mean_below = sum_below / weight_below as f64;
        let mean_above = (sum_all - sum_below) / weight_above as f64;
        let variance = weight_below as f64 * weight_above as f64 * (mean_below - mean_above).powi(2);
        if variance > best_variance {
            best_variance = variance;
            (best, best_last) = (i, i);
        } else if variance == best_variance && best_last + 1 == i {
            best_last = i;
        }
    }
    // The threshold sits at the upper edge of the best "below" bin, or in the middle of a run
    // of equally good ones.
    let edge = (best + best_last) as f32 * 0.5 + 1.0;
    Some(if in_f32 {
        lo + edge / scale
    } else {
        (lo_wide + edge as f64 / scale_wide) as f32
    })
}

/// The voxels a volume header names (`field`, on `line` of `header`): a single file beside the
/// header (where `references` allows it), read whole; a list or a numbered pattern of slices is
/// refused.
pub(super) fn read_data_file(
    header: &Path,
    field: &str,
    name: &str,
    line: usize,
    references: super::References,
) -> Result<(std::path::PathBuf, Vec<u8>), LoadError> {
    if name.to_ascii_uppercase().starts_with("LIST") || name.contains('%') || name.split_whitespace().count() > 1 {
        return Err(LoadError::at_line(
            header,
            line,
            format!("{field} '{name}': only a single data file is read, not a list or a pattern"),
        ));
    }
    let data_path = super::referenced_file(header, Path::new(name), references)
        .map_err(|message| LoadError::at_line(header, line, format!("{field}: {message}")))?;
    if let Some(kind) = super::not_a_regular_file(&data_path) {
        return Err(LoadError::new(
            &data_path,
            format!(
                "the data file of {} is {kind}: data is read from regular files only",
                header.display()
            ),
        ));
    }
    let bytes = std::fs::read(&data_path).map_err(|e| {
        LoadError::new(
            &data_path,
            format!("cannot read the data file of {}: {e}", header.display()),
        )
    })?;
    Ok((data_path, bytes))
}

/// The voxels of the three `spatial` axes (fastest first) of `data`, an array of `sizes`
/// (fastest axis first), at index 0 of every other axis: the first volume of a time series, the
/// first component of a vector or colour volume.
pub(super) fn spatial_voxels(data: &[f32], sizes: &[usize], spatial: [usize; 3]) -> Vec<f32> {
    let mut strides = Vec::with_capacity(sizes.len());
    let mut stride = 1;
    for &size in sizes {
        strides.push(stride);
        stride *= size;
    }
    let [a, b, c] = spatial.map(|axis| (sizes[axis], strides[axis]));
    let mut voxels = Vec::with_capacity(a.0 * b.0 * c.0);
    for k in 0..c.0 {
        for j in 0..b.0 {
            voxels.extend((0..a.0).map(|i| data[i * a.1 + j * b.1 + k * c.1]));
        }
    }
    voxels
}

/// The voxels of `data` (`dims`, `spacing`) resampled without interpolation onto the world's
/// axes: `directions[a]` is the direction of voxel axis `a` in the world (any length). Each voxel
/// axis goes to the world axis it is closest to (the largest components first, each world axis
/// once), reversed where it points the negative way; an oblique scan snaps to the nearest axes.
pub(super) fn orient(
    dims: [usize; 3],
    spacing: Vec3,
    data: Vec<f32>,
    directions: [Vec3; 3],
) -> ([usize; 3], Vec3, Vec<f32>) {
    let mut pairs: Vec<(f32, usize, usize)> = (0..3)
        .flat_map(|axis| (0..3).map(move |world| (axis, world)))
        .map(|(axis, world)| (directions[axis][world].abs(), axis, world))
        .collect();
    pairs.sort_by(|a, b| b.0.total_cmp(&a.0));
    let (mut world_of, mut taken) = ([usize::MAX; 3], [false; 3]);
    for (_, axis, world) in pairs {
        if world_of[axis] == usize::MAX && !taken[world] {
            (world_of[axis], taken[world]) = (world, true);
        }
    }
    let reversed = [0, 1, 2].map(|axis| directions[axis][world_of[axis]] < 0.0);
    if world_of == [0, 1, 2] && reversed == [false; 3] {
        return (dims, spacing, data);
    }
    let mut new_dims = [0; 3];
    let mut new_spacing = Vec3::ZERO;
    for axis in 0..3 {
        new_dims[world_of[axis]] = dims[axis];
        new_spacing[world_of[axis]] = spacing[axis];
    }
    let mut oriented = vec![0.0; data.len()];
    let mut index = 0;
    for k in 0..dims[2] {
        for j in 0..dims[1] {
            for i in 0..dims[0] {
                let mut target = [0; 3];
                for (axis, coordinate) in [i, j, k].into_iter().enumerate() {
                    target[world_of[axis]] = if reversed[axis] {
                        dims[axis] - 1 - coordinate
                    } else {
                        coordinate
                    };
                }
                oriented[target[0] + new_dims[0] * (target[1] + new_dims[1] * target[2])] = data[index];
                index += 1;
            }
        }
    }
    (new_dims, new_spacing, oriented)
}

/// The first view's direction (toward the eye): `preferred`, or where that sees at least twice as
/// much of the volume's cut faces (the box's faces where the object runs out of the scan, drawn
/// flat) as another and they cover a hundredth of the box's view or more, the one of its turns by
/// 180, 90 or 270 degrees about z that sees the least.
/// A scan that cuts the face off is then seen from behind rather than into its cut.
fn least_cut_direction(dims: [usize; 3], spacing: Vec3, data: &[f32], iso: f32, preferred: Vec3) -> Vec3 {
    let mut faces = Vec::with_capacity(6);
    for axis in 0..3 {
        let (a, b) = ((axis + 1) % 3, (axis + 2) % 3);
        for (side, sign) in [(0, -1.0), (dims[axis] - 1, 1.0)] {
            let mut inside = 0usize;
            for u in 0..dims[a] {
                for v in 0..dims[b] {
                    let mut index = [0usize; 3];
                    (index[axis], index[a], index[b]) = (side, u, v);
                    inside += (data[index[0] + dims[0] * (index[1] + dims[1] * index[2])] >= iso) as usize;
                }
            }
            let mut normal = Vec3::ZERO;
            normal[axis] = sign;
            let cell = spacing[a] * spacing[b];
            faces.push((normal, inside as f32 * cell, (dims[a] * dims[b]) as f32 * cell));
        }
    }
    // The cut area and the box's area seen from `direction`, both projected.
    let seen = |direction: Vec3| -> (f32, f32) {
        let direction = direction.normalize();
        faces.iter().fold((0.0, 0.0), |(cut, whole), (normal, cut_area, area)| {
            let facing = normal.dot(direction).max(0.0);
            (cut + facing * cut_area, whole + facing * area)
        })
    };
    // The half turn first: of views that see as little, the opposite one is the likeliest to show
    // the object as its file meant (its back rather than its side).
    let turns =
        [2, 1, 3].map(|quarter| glam::Quat::from_rotation_z(quarter as f32 * std::f32::consts::FRAC_PI_2) * preferred);
    let best = turns
        .into_iter()
        .min_by(|a, b| seen(*a).0.total_cmp(&seen(*b).0))
        .unwrap_or(preferred);
    // A cut of less than a hundredth of the box's view (an object grazing the scan's edge) is no
    // reason to leave the file's own view; the T1 head's cut face is 2.4% of it.
    let (cut, whole) = seen(preferred);
    if cut >= 0.01 * whole && seen(best).0 * 2.0 <= cut {
        best
    } else {
        preferred
    }
}

/// A scene of one volume. `anatomy`: the directions of its voxel axes in the patient's RAS
/// space (x right, y anterior, z superior), where the file says; the volume is then turned onto
/// those axes ([`orient`]) and seen from the front, the face toward the viewer. Without it the
/// voxel axes are the world's, seen from -y: the face of a scan stored in the usual axial order
/// (rows running posterior), as INRIMAGE and raw files are.
pub(super) fn volume_scene(
    path: &Path,
    dims: [usize; 3],
    spacing: Vec3,
    data: Vec<f32>,
    anatomy: Option<[Vec3; 3]>,
    options: &VolumeOptions,
) -> Result<Scene, LoadError> {
    if dims.iter().any(|&d| d < 2) {
        return Err(LoadError::new(
            path,
            format!("volume must be at least 2 voxels along each axis, got {dims:?}"),
        ));
    }
    if !(spacing.is_finite() && spacing.min_element() > 0.0) {
        return Err(LoadError::new(
            path,
            format!("voxel spacing must be positive, got {spacing:?}"),
        ));
    }
    let mut data = data;
    let mut warnings = Vec::new();
    let non_finite = data.iter().filter(|v| !v.is_finite()).count();
    if non_finite > 0 {
        let (lowest, _) = finite_range(&data);
        if !lowest.is_finite() {
            return Err(LoadError::new(path, "every voxel is NaN or infinite: no isosurface"));
        }
        fill_non_finite(&mut data, dims, lowest);
        warnings.push(format!(
            "{non_finite} of {} voxels are NaN or infinite; each is taken as the mean of its finite \
             neighbours, or where it has none as the lowest value ({})",
            data.len(),
            readable(lowest)
        ));
    }
    let iso = match options.iso {
        Some(iso) => iso,
        None => automatic_isovalue(&data).ok_or_else(|| {
            let message = if non_finite > 0 {
                format!(
                    "the volume's {} finite voxels all hold one value: no isosurface",
                    data.len() - non_finite
                )
            } else {
                "the volume is constant: no isosurface".to_string()
            };
            LoadError::new(path, message)
        })?,
    };
    let (lowest, highest) = data
        .iter()
        .filter(|v| v.is_finite())
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        });
    // A voxel is inside where its value is at least the isovalue: above every value nothing is
    // inside, at or below the lowest everything is (the surface would be the volume's box).
    if !(iso > lowest && iso <= highest) {
        return Err(LoadError::new(
            path,
            format!(
                "isovalue {} is outside the volume's values ({} to {}]: no isosurface",
                readable(iso),
                readable(lowest),
                readable(highest)
            ),
        ));
    }
    let mut scene = Scene::new(
        path.file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default(),
    );
    // Volumes are usually stored slice by slice along the body axis: z up. An oriented one is
    // seen from anterior; the same view as an unoriented one's from -y turned by 180 degrees about
    // z, which is what the usual axial order (LPS) becomes in RAS.
    let (dims, spacing, data) = match anatomy {
        Some(directions) => orient(dims, spacing, data, directions),
        None => (dims, spacing, data),
    };
    scene.warnings = warnings;
    let preferred = if anatomy.is_some() {
        Vec3::new(-0.3, 1.0, 0.2)
    } else {
        Vec3::new(0.3, -1.0, 0.2)
    };
    scene.view = ViewHint::Framing {
        direction: least_cut_direction(dims, spacing, &data, iso, preferred),
        up: Vec3::Z,
    };
    scene.volumes.push(Volume {
        dims,
        spacing,
        origin: Vec3::ZERO,
        data,
        iso,
        color: [0.85, 0.8, 0.72],
    });
    Ok(scene)
}

/// `value` for a message: in scientific notation where plain digits would run long (2.17e-13,
/// not 0.00000000000021714552), as it is otherwise.
fn readable(value: f32) -> String {
    if value != 0.0 && !(1e-3..1e7).contains(&value.abs()) {
        format!("{value:.4e}")
    } else {
        format!("{value}")
    }
}

/// Replaces each NaN or infinite voxel by the mean of its finite face neighbours, or by `lowest`
/// where it has none: a corrupt voxel inside an object then leaves no pit in its surface, and a
/// region of "no data" (NaN outside a mask, the usual use) lies below every surface. Either way
/// it no longer poisons the interpolation of its neighbours.
fn fill_non_finite(data: &mut [f32], dims: [usize; 3], lowest: f32) {
    let [nx, ny, nz] = dims;
    if data.len() != nx * ny * nz {
        data.iter_mut().filter(|v| !v.is_finite()).for_each(|v| *v = lowest);
        return;
    }
    let filled: Vec<(usize, f32)> = (0..data.len())
        .filter(|&index| !data[index].is_finite())
        .map(|index| {
            let (x, y, z) = (index % nx, index / nx % ny, index / (nx * ny));
            let neighbours = [
                (x > 0).then(|| index - 1),
                (x + 1 < nx).then(|| index + 1),
                (y > 0).then(|| index - nx),
                (y + 1 < ny).then(|| index + nx),
                (z > 0).then(|| index - nx * ny),
                (z + 1 < nz).then(|| index + nx * ny),
            ];
            let (sum, count) = neighbours
                .into_iter()
                .flatten()
                .map(|n| data[n])
                .filter(|v| v.is_finite())
                .fold((0f64, 0u32), |(sum, count), v| (sum + v as f64, count + 1));
            (index, if count > 0 { (sum / count as f64) as f32 } else { lowest })
        })
        .collect();
    for (index, value) in filled {
        data[index] = value;
    }
}

/// INRIMAGE-4: a text header of 256-byte blocks (`#INRIMAGE-4#{`, `KEY=VALUE` lines, `##}`),
/// then the voxels.
pub(super) fn load_inr(path: &Path, bytes: &[u8], options: &VolumeOptions) -> Result<Scene, LoadError> {
    let end = bytes
        .windows(4)
        .position(|w| w == b"##}\n")
        .ok_or_else(|| LoadError::new(path, "INR header has no '##}' terminator"))?;
    let header_len = (end + 4).div_ceil(256) * 256;
    let header = String::from_utf8_lossy(&bytes[..end]);
    if !header.starts_with("#INRIMAGE-4#{") {
        return Err(LoadError::at_line(path, 1, "not an INRIMAGE-4 header"));
    }
    let mut fields = std::collections::HashMap::new();
    for (n, line) in header.lines().enumerate().skip(1) {
        if let Some((k, v)) = line.split_once('=') {
            fields.insert(k.trim().to_string(), (n + 1, v.trim().to_string()));
        }
    }
    let number = |key: &str, default: Option<f64>| -> Result<f64, LoadError> {
        match fields.get(key) {
            Some((line, v)) => v
                .parse::<f64>()
                .map_err(|_| LoadError::at_line(path, *line, format!("{key}={v} is not a number"))),
            None => default.ok_or_else(|| LoadError::new(path, format!("INR header lacks {key}"))),
        }
    };
    let dim = |key: &str| -> Result<usize, LoadError> {
        let v = number(key, None)?;
        if v < 1.0 || v.fract() != 0.0 || v > 65536.0 {
            return Err(LoadError::new(path, format!("bad {key} {v}")));
        }
        Ok(v as usize)
    };
    let dims = [dim("XDIM")?, dim("YDIM")?, dim("ZDIM")?];
    if number("VDIM", Some(1.0))? != 1.0 {
        return Err(LoadError::new(path, "only scalar INR volumes (VDIM=1) are supported"));
    }
    let spacing = Vec3::new(
        number("VX", Some(1.0))? as f32,
        number("VY", Some(1.0))? as f32,
        number("VZ", Some(1.0))? as f32,
    );
    let kind = fields.get("TYPE").map(|(_, v)| v.as_str()).unwrap_or("float");
    let bits = fields
        .get("PIXSIZE")
        .map(|(_, v)| v.split_whitespace().next().unwrap_or("").to_string())
        .unwrap_or_else(|| "32".into());
    let big_endian = fields
        .get("CPU")
        .is_some_and(|(_, v)| matches!(v.as_str(), "sun" | "sgi"));
    let count = dims[0] * dims[1] * dims[2];
    let body = &bytes[header_len.min(bytes.len())..];
    if !matches!(bits.as_str(), "8" | "16" | "32" | "64") {
        return Err(LoadError::new(path, format!("unsupported PIXSIZE {bits}")));
    }
    let voxel = match (kind, bits.as_str()) {
        ("float", "32") => VoxelType::F32,
        ("float", "64") => VoxelType::F64,
        ("unsigned fixed", "8") => VoxelType::U8,
        ("unsigned fixed", "16") => VoxelType::U16,
        ("unsigned fixed", "32") => VoxelType::U32,
        ("signed fixed", "8") => VoxelType::I8,
        ("signed fixed", "16") => VoxelType::I16,
        ("signed fixed", "32") => VoxelType::I32,
        _ => {
            return Err(LoadError::new(
                path,
                format!("unsupported INR voxel type '{kind}' of {bits} bits"),
            ))
        }
    };
    let size = voxel.size();
    if body.len() < count * size {
        return Err(LoadError::new(
            path,
            format!(
                "truncated: {count} voxels of {size} bytes need {} \
            bytes after the header at byte {header_len}, found {}",
                count * size,
                body.len()
            ),
        ));
    }
    let data = voxel.decode(&body[..count * size], big_endian);
    volume_scene(path, dims, spacing, data, None, options)
}

/// The first 3D volume of a NIfTI file of `dim` (a 4D time series or a 5D vector field shows
/// volume 0, as viewers do), and how many volumes it holds.
fn first_volume(path: &Path, dim: &[u64]) -> Result<([usize; 3], u64), LoadError> {
    if dim.len() < 3 {
        return Err(LoadError::new(
            path,
            format!("a NIfTI volume needs 3 dimensions, got {dim:?}"),
        ));
    }
    let volumes = dim[3..].iter().map(|&d| d.max(1)).product::<u64>();
    Ok(([dim[0] as usize, dim[1] as usize, dim[2] as usize], volumes))
}

/// The voxel spacing from `pixdim[1..4]`; unit spacing when the file leaves it unset (0).
fn nifti_spacing(pixdim: [f64; 3]) -> Vec3 {
    let spacing = Vec3::new(pixdim[0].abs() as f32, pixdim[1].abs() as f32, pixdim[2].abs() as f32);
    if spacing.min_element() > 0.0 {
        spacing
    } else {
        Vec3::ONE
    }
}

/// The directions of a NIfTI file's voxel axes in its RAS space: the sform's where its code is
/// set (`srow` the rows of its 3 x 4 affine), else the qform's (the rotation of the quaternion
/// `(b, c, d)`, its third axis reversed where `qfac` is -1), else none (pixdim only: no
/// orientation, as the standard's method 1 says).
fn nifti_directions(
    sform_code: i64,
    srow: [[f64; 4]; 3],
    qform_code: i64,
    quatern: [f64; 3],
    qfac: f64,
) -> Option<[Vec3; 3]> {
    let directions = if sform_code > 0 {
        [0, 1, 2].map(|axis| Vec3::new(srow[0][axis] as f32, srow[1][axis] as f32, srow[2][axis] as f32))
    } else if qform_code > 0 {
        let [b, c, d] = quatern;
        let a = (1.0 - (b * b + c * c + d * d)).max(0.0).sqrt();
        let rotation = [
            [
                a * a + b * b - c * c - d * d,
                2.0 * (b * c - a * d),
                2.0 * (b * d + a * c),
            ],
            [
                2.0 * (b * c + a * d),
                a * a + c * c - b * b - d * d,
                2.0 * (c * d - a * b),
            ],
            [
                2.0 * (b * d - a * c),
                2.0 * (c * d + a * b),
                a * a + d * d - c * c - b * b,
            ],
        ];
        let qfac = if qfac < 0.0 { -1.0 } else { 1.0 };
        [0, 1, 2].map(|axis| {
            let sign = if axis == 2 { qfac } else { 1.0 };
            Vec3::new(
                rotation[0][axis] as f32,
                rotation[1][axis] as f32,
                rotation[2][axis] as f32,
            ) * sign as f32
        })
    } else {
        return None;
    };
    directions
        .iter()
        .all(|d| d.is_finite() && d.length_squared() > 0.0)
        .then_some(directions)
}

/// The sizes of every axis a NIfTI-1 header gives (`dim[1..=dim[0]]`, 16-bit, in the byte order
/// `sizeof_hdr` = 348 tells), or `None` for a header too short or of neither order.
fn nifti1_sizes(bytes: &[u8]) -> Option<Vec<usize>> {
    let header: [u8; 4] = bytes.get(..4)?.try_into().ok()?;
    let big_endian = match header {
        h if i32::from_le_bytes(h) == 348 => false,
        h if i32::from_be_bytes(h) == 348 => true,
        _ => return None,
    };
    let dim = |k: usize| {
        let b: [u8; 2] = bytes.get(40 + 2 * k..42 + 2 * k)?.try_into().ok()?;
        Some(if big_endian {
            i16::from_be_bytes(b)
        } else {
            i16::from_le_bytes(b)
        })
    };
    let axes = dim(0)?.clamp(0, 7) as usize;
    (1..=axes).map(|k| dim(k).map(|d| d.max(1) as usize)).collect()
}

/// NIfTI-1 through the nifti crate (scaling slope/intercept applied by it), from `bytes` (the
/// file as read, gunzipped); a detached header (`ni1`, `.hdr`) by path, for its `.img`.
pub(super) fn load_nifti(path: &Path, bytes: &[u8], options: &VolumeOptions) -> Result<Scene, LoadError> {
    use nifti::{InMemNiftiObject, NiftiObject, NiftiVolume, RandomAccessNiftiVolume, ReaderOptions};
    let detached = bytes.get(344..347) == Some(b"ni1");
    let image = path.with_extension("img");
    if let Some(kind) = detached.then(|| super::not_a_regular_file(&image)).flatten() {
        return Err(LoadError::new(
            &image,
            format!("is {kind}: data is read from regular files only"),
        ));
    }
    // The nifti crate allocates what the header claims, every volume of a series: checked first.
    if let Some(sizes) = nifti1_sizes(bytes) {
        voxel_count(path, &sizes, options)?;
    }
    let object = if detached {
        ReaderOptions::new().read_file(path)
    } else {
        InMemNiftiObject::from_reader(bytes)
    }
    .map_err(|e| LoadError::new(path, format!("NIfTI: {e}")))?;
    let header = object.header();
    let pixdim = header.pixdim;
    let srow = [header.srow_x, header.srow_y, header.srow_z].map(|row| row.map(f64::from));
    let anatomy = nifti_directions(
        header.sform_code.into(),
        srow,
        header.qform_code.into(),
        [header.quatern_b, header.quatern_c, header.quatern_d].map(f64::from),
        pixdim[0].into(),
    );
    let volume = object.volume();
    let dim: Vec<u64> = volume.dim().iter().map(|&d| d as u64).collect();
    let (dims, volumes) = first_volume(path, &dim)?;
    let spacing = nifti_spacing([pixdim[1] as f64, pixdim[2] as f64, pixdim[3] as f64]);
    let mut data = Vec::with_capacity(dims[0] * dims[1] * dims[2]);
    let mut coords = vec![0u16; dim.len()];
    for k in 0..dims[2] {
        for j in 0..dims[1] {
            for i in 0..dims[0] {
                coords[..3].copy_from_slice(&[i as u16, j as u16, k as u16]);
                data.push(
                    volume
                        .get_f32(&coords)
                        .map_err(|e| LoadError::new(path, format!("NIfTI voxel: {e}")))?,
                );
            }
        }
    }
    Ok(super::first_of(
        volume_scene(path, dims, spacing, data, anatomy, options)?,
        volumes,
        "volume",
    ))
}

/// Whether `bytes` start with a NIfTI-2 header (`sizeof_hdr` = 540 in either byte order).
pub(super) fn is_nifti2(bytes: &[u8]) -> bool {
    bytes.len() >= 8
        && (bytes[..4] == 540i32.to_le_bytes() || bytes[..4] == 540i32.to_be_bytes())
        && matches!(&bytes[4..8], b"n+2\0" | b"ni2\0")
}

/// NIfTI-2, the 64-bit successor of NIfTI-1 (540-byte header, 64-bit dimensions and offsets),
/// which the nifti crate does not read. `n+2` holds the voxels after the header; `ni2` is a
/// header whose voxels are in the `.img` file beside it. Slope and intercept applied.
pub(super) fn load_nifti2(path: &Path, bytes: &[u8], options: &VolumeOptions) -> Result<Scene, LoadError> {
    const HEADER: usize = 540;
    if bytes.len() < HEADER {
        return Err(LoadError::new(
            path,
            format!("NIfTI-2 header truncated: {} of {HEADER} bytes", bytes.len()),
        ));
    }
    let big_endian = bytes[..4] == 540i32.to_be_bytes();
    let field = |offset: usize| -> [u8; 8] {
        let mut b = [0u8; 8];
        b.copy_from_slice(&bytes[offset..offset + 8]);
        if big_endian {
            b.reverse();
        }
        b
    };
    let int64 = |offset: usize| i64::from_le_bytes(field(offset));
    let float64 = |offset: usize| f64::from_le_bytes(field(offset));
    let mut datatype_bytes = [bytes[12], bytes[13]];
    if big_endian {
        datatype_bytes.reverse();
    }
    let datatype = i16::from_le_bytes(datatype_bytes);
    let rank = int64(16);
    if !(1..=7).contains(&rank) {
        return Err(LoadError::new(path, format!("NIfTI-2: bad dim[0] = {rank}")));
    }
    let dim: Vec<i64> = (1..=rank as usize).map(|i| int64(16 + 8 * i)).collect();
    if dim.iter().any(|&d| !(1..=65536).contains(&d)) {
        return Err(LoadError::new(path, format!("NIfTI-2: bad dimensions {dim:?}")));
    }
    let dim: Vec<u64> = dim.iter().map(|&d| d as u64).collect();
    let (dims, volumes) = first_volume(path, &dim)?;
    voxel_count(path, &dims, options)?;
    let voxel = match datatype {
        2 => VoxelType::U8,
        4 => VoxelType::I16,
        8 => VoxelType::I32,
        16 => VoxelType::F32,
        64 => VoxelType::F64,
        256 => VoxelType::I8,
        512 => VoxelType::U16,
        768 => VoxelType::U32,
        1024 => VoxelType::I64,
        1280 => VoxelType::U64,
        other => {
            return Err(LoadError::new(
                path,
                format!("NIfTI-2: unsupported datatype {other} (scalar integer and float types are read)"),
            ))
        }
    };
    let spacing = nifti_spacing([float64(112), float64(120), float64(128)]);
    let (slope, intercept) = (float64(176), float64(184));
    let int32 = |offset: usize| {
        let mut b = [bytes[offset], bytes[offset + 1], bytes[offset + 2], bytes[offset + 3]];
        if big_endian {
            b.reverse();
        }
        i32::from_le_bytes(b)
    };
    let anatomy = nifti_directions(
        int32(348).into(),
        [400, 432, 464].map(|row| [0, 1, 2, 3].map(|k| float64(row + 8 * k))),
        int32(344).into(),
        [float64(352), float64(360), float64(368)],
        float64(104),
    );
    let detached;
    let (body, offset) = if &bytes[4..8] == b"ni2\0" {
        let image = path.with_extension("img");
        detached = super::read_bytes(&image)?;
        (&detached[..], 0)
    } else {
        let offset = int64(168);
        if offset < HEADER as i64 {
            return Err(LoadError::new(path, format!("NIfTI-2: bad vox_offset {offset}")));
        }
        (bytes, offset as usize)
    };
    let count = dims[0] * dims[1] * dims[2];
    let needed = count * voxel.size();
    if body.len() < offset + needed {
        return Err(LoadError::new(
            path,
            format!(
                "truncated: {count} voxels of {} bytes from byte {offset} need {} bytes, found {}",
                voxel.size(),
                offset + needed,
                body.len()
            ),
        ));
    }
    let mut data = voxel.decode(&body[offset..offset + needed], big_endian);
    // The standard: a slope of 0 (or not finite) means the values are stored unscaled.
    if slope != 0.0 && slope.is_finite() && intercept.is_finite() {
        for value in &mut data {
            *value = (*value as f64 * slope + intercept) as f32;
        }
    }
    Ok(super::first_of(
        volume_scene(path, dims, spacing, data, anatomy, options)?,
        volumes,
        "volume",
    ))
}

/// The sidecar of a raw volume: `FILE.raw` is described by `FILE.raw.txt`, `key = value` lines:
/// `dims = X Y Z` and `type = uint8|int8|uint16|int16|uint32|int32|float32|float64` (required),
/// `spacing = SX SY SZ` (default 1 1 1), `endian = little|big` (default little), `offset = BYTES`
/// (default 0). `#` starts a comment.
pub fn raw_sidecar_path(path: &Path) -> std::path::PathBuf {
    let mut name = path.as_os_str().to_owned();
    name.push(".txt");
    std::path::PathBuf::from(name)
}

/// A raw volume with its sidecar header (see [`raw_sidecar_path`]).
pub(super) fn load_raw(path: &Path, bytes: &[u8], options: &VolumeOptions) -> Result<Scene, LoadError> {
    let sidecar = raw_sidecar_path(path);
    if let Some(kind) = super::not_a_regular_file(&sidecar) {
        return Err(LoadError::new(
            &sidecar,
            format!("is {kind}: a raw volume's header must be a regular file"),
        ));
    }
    let text = std::fs::read_to_string(&sidecar).map_err(|e| {
        // The voxels of a MetaImage or NRRD pair: its header is the file to open.
        let header = ["mhd", "nhdr"]
            .map(|extension| path.with_extension(extension))
            .into_iter()
            .find(|header| header.exists());
        let message = match header {
            Some(header) => format!("these are the voxels of {}: open that header instead", header.display()),
            None => format!(
                "a raw volume needs a sidecar header {} (dims, type, spacing): {e}",
                sidecar.display()
            ),
        };
        LoadError::new(path, message)
    })?;
    let mut fields = std::collections::HashMap::new();
    for (n, line) in text.lines().enumerate() {
        let line = line.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let (key, value) = line
            .split_once('=')
            .ok_or_else(|| LoadError::at_line(&sidecar, n + 1, format!("expected 'key = value', found '{line}'")))?;
        fields.insert(key.trim().to_ascii_lowercase(), (n + 1, value.trim().to_string()));
    }
    let numbers = |key: &str, count: usize| -> Result<Option<Vec<f64>>, LoadError> {
        let Some((line, value)) = fields.get(key) else {
            return Ok(None);
        };
        let parsed: Vec<f64> = value
            .split_whitespace()
            .map(|t| t.parse::<f64>())
            .collect::<Result<_, _>>()
            .map_err(|_| LoadError::at_line(&sidecar, *line, format!("{key} = {value}: expected {count} numbers")))?;
        if parsed.len() != count || parsed.iter().any(|v| !v.is_finite()) {
            return Err(LoadError::at_line(
                &sidecar,
                *line,
                format!("{key} = {value}: expected {count} numbers"),
            ));
        }
        Ok(Some(parsed))
    };
    let dims = numbers("dims", 3)?.ok_or_else(|| LoadError::new(&sidecar, "missing 'dims = X Y Z'"))?;
    if dims.iter().any(|&d| d < 1.0 || d.fract() != 0.0 || d > 65536.0) {
        return Err(LoadError::new(&sidecar, format!("bad dims {dims:?}")));
    }
    let dims = [dims[0] as usize, dims[1] as usize, dims[2] as usize];
    let spacing = numbers("spacing", 3)?
        .map(|s| Vec3::new(s[0] as f32, s[1] as f32, s[2] as f32))
        .unwrap_or(Vec3::ONE);
    let offset = numbers("offset", 1)?.map(|o| o[0]).unwrap_or(0.0);
    if offset < 0.0 || offset.fract() != 0.0 {
        return Err(LoadError::new(&sidecar, format!("bad offset {offset}")));
    }
    let big = match fields.get("endian").map(|(l, v)| (*l, v.to_ascii_lowercase())) {
        None => false,
        Some((_, v)) if v == "little" => false,
        Some((_, v)) if v == "big" => true,
        Some((line, v)) => {
            return Err(LoadError::at_line(
                &sidecar,
                line,
                format!("endian = {v}: expected little or big"),
            ))
        }
    };
    let (line, kind) = fields
        .get("type")
        .cloned()
        .ok_or_else(|| LoadError::new(&sidecar, "missing 'type = ...'"))?;
    let voxel = match kind.as_str() {
        "uint8" => VoxelType::U8,
        "int8" => VoxelType::I8,
        "uint16" => VoxelType::U16,
        "int16" => VoxelType::I16,
        "uint32" => VoxelType::U32,
        "int32" => VoxelType::I32,
        "float32" => VoxelType::F32,
        "float64" => VoxelType::F64,
        other => return Err(LoadError::at_line(&sidecar, line, format!("unknown type '{other}'"))),
    };
    let size = voxel.size();
    let count = voxel_count(path, &dims, options)?;
    let needed = count * size;
    // Compared in f64 first: an offset of 1e300 saturates to usize::MAX, where `start + needed`
    // would wrap.
    if offset > bytes.len() as f64 {
        return Err(LoadError::new(
            &sidecar,
            format!(
                "offset = {offset:e} is past the end of the data ({} bytes)",
                bytes.len()
            ),
        ));
    }
    let start = offset as usize;
    if bytes.len() - start < needed {
        return Err(LoadError::new(
            path,
            format!(
                "truncated: {count} voxels of {size} bytes after offset {start} need {} bytes, file has {}",
                start + needed,
                bytes.len()
            ),
        ));
    }
    let data = voxel.decode(&bytes[start..start + needed], big);
    volume_scene(path, dims, spacing, data, None, options)
}

#[cfg(test)]
mod tests {
    use super::{orient, volume_scene, VolumeOptions};
    use crate::ViewHint;
    use glam::Vec3;
    use std::path::Path;

    /// The first view's direction of a 24^3 volume holding a ball of radius 8 centred at `centre`
    /// (voxels).
    fn first_view_of_ball(centre: Vec3) -> Vec3 {
        let n = 24;
        let data = (0..n * n * n)
            .map(|i| {
                let p = Vec3::new((i % n) as f32, (i / n % n) as f32, (i / (n * n)) as f32);
                if p.distance(centre) <= 8.0 {
                    1.0
                } else {
                    0.0
                }
            })
            .collect();
        let options = VolumeOptions {
            iso: Some(0.5),
            max_memory: None,
        };
        let scene = volume_scene(Path::new("ball.raw"), [n; 3], Vec3::ONE, data, None, &options).unwrap();
        match scene.view {
            ViewHint::Framing { direction, .. } => direction,
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn the_first_view_looks_at_the_object_not_at_where_the_scan_cuts_it() {
        // Whole inside the box: the usual view from -y.
        assert_eq!(first_view_of_ball(Vec3::splat(11.5)), Vec3::new(0.3, -1.0, 0.2));
        // Cut open by the box's -y face: seen from +y instead.
        let direction = first_view_of_ball(Vec3::new(11.5, 2.0, 11.5));
        assert!(direction.y > 0.9 && (direction.z - 0.2).abs() < 1e-5, "{direction}");
        // Cut by the -x face, which the usual view (from +x a little) does not see: kept.
        assert_eq!(
            first_view_of_ball(Vec3::new(2.0, 11.5, 11.5)),
            Vec3::new(0.3, -1.0, 0.2)
        );
    }

    /// A scan tilted by 20 degrees snaps to the nearest axes: voxel x (pointing mostly -y) becomes
    /// y reversed, voxel y (mostly +x) becomes x; an axis nearer to none keeps its turn order.
    #[test]
    fn an_oblique_scan_snaps_to_the_nearest_axes() {
        let (sin, cos) = 20f32.to_radians().sin_cos();
        let directions = [Vec3::new(sin, -cos, 0.0), Vec3::new(cos, sin, 0.0), Vec3::Z];
        let data: Vec<f32> = (0..2 * 3 * 4).map(|v| v as f32).collect();
        let (dims, spacing, turned) = orient([2, 3, 4], Vec3::new(1.0, 2.0, 3.0), data.clone(), directions);
        assert_eq!((dims, spacing), ([3, 2, 4], Vec3::new(2.0, 1.0, 3.0)));
        // Voxel (i, j, k) lands at (j, 1 - i, k).
        for (index, &value) in data.iter().enumerate() {
            let (i, j, k) = (index % 2, index / 2 % 3, index / 6);
            assert_eq!(turned[j + 3 * ((1 - i) + 2 * k)], value);
        }
        // Already on the axes: returned as it is.
        let same = orient([2, 3, 4], Vec3::ONE, data.clone(), [Vec3::X, Vec3::Y * 2.0, Vec3::Z]);
        assert_eq!(same.2, data);
    }
}
