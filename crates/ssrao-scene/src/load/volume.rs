//! Volumes: NIfTI-1 (.nii, .nii.gz; the nifti crate) and INRIMAGE-4 (.inr). The isovalue is
//! given, or chosen from the histogram by Otsu's method (the threshold that best separates the
//! values into two classes, e.g. air and tissue).

use super::LoadError;
use crate::{Scene, ViewHint, Volume};
use glam::Vec3;
use std::path::Path;

/// Options of the volume loaders.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct VolumeOptions {
    /// Isovalue; `None` = Otsu threshold of the histogram.
    pub iso: Option<f32>,
}

/// Otsu's threshold over a 256-bin histogram of the finite values.
pub fn otsu_threshold(values: &[f32]) -> Option<f32> {
    let (lo, hi) = values
        .iter()
        .filter(|v| v.is_finite())
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
    // Only finite values were folded, so this also covers an empty or constant input.
    if hi <= lo {
        return None;
    }
    const BINS: usize = 256;
    let mut histogram = [0u64; BINS];
    let scale = (BINS - 1) as f32 / (hi - lo);
    for &v in values.iter().filter(|v| v.is_finite()) {
        histogram[((v - lo) * scale) as usize] += 1;
    }
    let total: u64 = histogram.iter().sum();
    let sum_all: f64 = histogram.iter().enumerate().map(|(i, &c)| i as f64 * c as f64).sum();
    let (mut weight_below, mut sum_below, mut best, mut best_variance) = (0u64, 0f64, 0usize, -1f64);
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
            best = i;
        }
    }
    // The threshold sits at the upper edge of the best "below" bin.
    Some(lo + (best as f32 + 1.0) / scale)
}

fn volume_scene(
    path: &Path,
    dims: [usize; 3],
    spacing: Vec3,
    data: Vec<f32>,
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
    let iso = match options.iso {
        Some(iso) => iso,
        None => otsu_threshold(&data).ok_or_else(|| LoadError::new(path, "the volume is constant: no isosurface"))?,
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
            format!("isovalue {iso} is outside the volume's values ({lowest} to {highest}]: no isosurface"),
        ));
    }
    let mut scene = Scene::new(
        path.file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default(),
    );
    // Volumes are usually stored slice by slice along the body axis: z up, seen from -y (the
    // face of both head volumes of the test data).
    scene.view = ViewHint::Framing {
        direction: Vec3::new(0.3, -1.0, 0.2),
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
    let size = match bits.as_str() {
        "8" => 1,
        "16" => 2,
        "32" => 4,
        "64" => 8,
        other => return Err(LoadError::new(path, format!("unsupported PIXSIZE {other}"))),
    };
    if body.len() < count * size {
        return Err(LoadError::new(path, format!("truncated: {count} voxels of {size} bytes need {} bytes after the header at byte {header_len}, found {}", count * size, body.len())));
    }
    let word = |i: usize| -> &[u8] { &body[i * size..(i + 1) * size] };
    let read = |i: usize| -> f32 {
        let mut b = word(i).to_vec();
        if big_endian {
            b.reverse();
        }
        match (kind, size) {
            ("float", 4) => f32::from_le_bytes([b[0], b[1], b[2], b[3]]),
            ("float", 8) => f64::from_le_bytes([b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]]) as f32,
            ("unsigned fixed", 1) => b[0] as f32,
            ("unsigned fixed", 2) => u16::from_le_bytes([b[0], b[1]]) as f32,
            ("signed fixed", 1) => b[0] as i8 as f32,
            ("signed fixed", 2) => i16::from_le_bytes([b[0], b[1]]) as f32,
            ("unsigned fixed", 4) => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f32,
            ("signed fixed", 4) => i32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f32,
            _ => f32::NAN,
        }
    };
    let supported = matches!(
        (kind, size),
        ("float", 4) | ("float", 8) | ("unsigned fixed", 1 | 2 | 4) | ("signed fixed", 1 | 2 | 4)
    );
    if !supported {
        return Err(LoadError::new(
            path,
            format!("unsupported INR voxel type '{kind}' of {bits} bits"),
        ));
    }
    let data: Vec<f32> = (0..count).map(read).collect();
    volume_scene(path, dims, spacing, data, options)
}

/// NIfTI-1 through the nifti crate (scaling slope/intercept applied by it).
pub(super) fn load_nifti(path: &Path, options: &VolumeOptions) -> Result<Scene, LoadError> {
    use nifti::{NiftiObject, NiftiVolume, RandomAccessNiftiVolume, ReaderOptions};
    let object = ReaderOptions::new()
        .read_file(path)
        .map_err(|e| LoadError::new(path, format!("NIfTI: {e}")))?;
    let header = object.header();
    let pixdim = header.pixdim;
    let volume = object.volume();
    let dim = volume.dim();
    if dim.len() < 3 || dim.iter().skip(3).any(|&d| d > 1) {
        return Err(LoadError::new(
            path,
            format!("only 3D scalar NIfTI volumes are supported, got dimensions {dim:?}"),
        ));
    }
    let dims = [dim[0] as usize, dim[1] as usize, dim[2] as usize];
    let spacing = Vec3::new(pixdim[1].abs(), pixdim[2].abs(), pixdim[3].abs());
    let spacing = if spacing.min_element() > 0.0 {
        spacing
    } else {
        Vec3::ONE
    };
    let mut data = Vec::with_capacity(dims[0] * dims[1] * dims[2]);
    for k in 0..dims[2] {
        for j in 0..dims[1] {
            for i in 0..dims[0] {
                let mut coords = vec![i as u16, j as u16, k as u16];
                coords.resize(dim.len(), 0);
                data.push(
                    volume
                        .get_f32(&coords)
                        .map_err(|e| LoadError::new(path, format!("NIfTI voxel: {e}")))?,
                );
            }
        }
    }
    volume_scene(path, dims, spacing, data, options)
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
    let text = std::fs::read_to_string(&sidecar).map_err(|e| {
        LoadError::new(
            path,
            format!(
                "a raw volume needs a sidecar header {} (dims, type, spacing): {e}",
                sidecar.display()
            ),
        )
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
    let size = match kind.as_str() {
        "uint8" | "int8" => 1,
        "uint16" | "int16" => 2,
        "uint32" | "int32" | "float32" => 4,
        "float64" => 8,
        other => return Err(LoadError::at_line(&sidecar, line, format!("unknown type '{other}'"))),
    };
    let count = dims[0] * dims[1] * dims[2];
    let start = offset as usize;
    let needed = count * size;
    if bytes.len() < start + needed {
        return Err(LoadError::new(
            path,
            format!(
                "truncated: {count} voxels of {size} bytes after offset {start} need {} bytes, file has {}",
                start + needed,
                bytes.len()
            ),
        ));
    }
    let body = &bytes[start..start + needed];
    let data: Vec<f32> = body
        .chunks_exact(size)
        .map(|chunk| {
            let mut b = [0u8; 8];
            b[..size].copy_from_slice(chunk);
            if big {
                b[..size].reverse();
            }
            match kind.as_str() {
                "uint8" => b[0] as f32,
                "int8" => b[0] as i8 as f32,
                "uint16" => u16::from_le_bytes([b[0], b[1]]) as f32,
                "int16" => i16::from_le_bytes([b[0], b[1]]) as f32,
                "uint32" => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f32,
                "int32" => i32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f32,
                "float32" => f32::from_le_bytes([b[0], b[1], b[2], b[3]]),
                _ => f64::from_le_bytes(b) as f32,
            }
        })
        .collect();
    volume_scene(path, dims, spacing, data, options)
}
