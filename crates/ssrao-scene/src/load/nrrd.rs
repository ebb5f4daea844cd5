//! NRRD volumes (Teem's format, written by 3D Slicer, ITK, pynrrd): a text header of
//! `field: value` lines, then the voxels after a blank line (`.nrrd`), or in a file the header
//! names (`.nhdr` with `data file:`). Encodings raw, gzip and ascii; any dimension with three
//! spatial axes (the others, a vector's components or a series' time, are read at index 0). In
//! an anatomical `space:` the `space directions` orient the volume (patient RAS).
//!
//! No NRRD crate on crates.io is both maintained and complete (encodings, detached data), and the
//! format is a short text header, so it is read here.

use super::volume::{read_data_file, spatial_voxels, volume_scene, VolumeOptions, VoxelType};
use super::LoadError;
use crate::Scene;
use glam::Vec3;
use std::collections::HashMap;
use std::io::Read;
use std::path::Path;

/// How the voxels are written.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Encoding {
    Raw,
    Gzip,
    Ascii,
}

/// A header field: its value and the 1-based line it is on.
struct Field {
    line: usize,
    value: String,
}

/// Reads `.nrrd` (attached data) and `.nhdr` (detached data) volumes.
pub(super) fn load_nrrd(
    path: &Path,
    bytes: &[u8],
    options: &VolumeOptions,
    references: super::References,
) -> Result<Scene, LoadError> {
    if !bytes.starts_with(b"NRRD000") {
        return Err(LoadError::at_line(path, 1, "not an NRRD file (no NRRD000x magic)"));
    }
    // The header ends at the first empty line; a detached header may end with the file.
    let (header_end, data_start) = match bytes.windows(2).position(|w| w == b"\n\n") {
        Some(i) => (i, i + 2),
        None => match bytes.windows(4).position(|w| w == b"\r\n\r\n") {
            Some(i) => (i, i + 4),
            None => (bytes.len(), bytes.len()),
        },
    };
    let header =
        std::str::from_utf8(&bytes[..header_end]).map_err(|_| LoadError::new(path, "the NRRD header is not text"))?;
    let mut fields: HashMap<String, Field> = HashMap::new();
    for (index, line) in header.lines().enumerate().skip(1) {
        let line = line.trim_end_matches('\r');
        // Comments, and `key:=value` pairs (free-form metadata).
        if line.starts_with('#') || line.trim().is_empty() || line.contains(":=") {
            continue;
        }
        // The format writes `field: value`; a field left empty (`content:`) is accepted too.
        let (key, value) = line
            .split_once(':')
            .ok_or_else(|| LoadError::at_line(path, index + 1, format!("expected 'field: value', found '{line}'")))?;
        fields.insert(
            key.trim().to_ascii_lowercase(),
            Field {
                line: index + 1,
                value: value.trim().to_string(),
            },
        );
    }
    let get = |names: &[&str]| names.iter().find_map(|n| fields.get(*n));
    let require = |name: &str| {
        fields
            .get(name)
            .ok_or_else(|| LoadError::new(path, format!("the NRRD header has no '{name}:' field")))
    };

    let type_field = require("type")?;
    let voxel = voxel_type(&type_field.value).ok_or_else(|| {
        LoadError::at_line(
            path,
            type_field.line,
            format!(
                "unsupported NRRD type '{}' (scalar integer and float types are read)",
                type_field.value
            ),
        )
    })?;
    let dimension_field = require("dimension")?;
    let dimension: usize = dimension_field
        .value
        .parse()
        .ok()
        .filter(|d| (1..=16).contains(d))
        .ok_or_else(|| {
            LoadError::at_line(
                path,
                dimension_field.line,
                format!("bad dimension '{}'", dimension_field.value),
            )
        })?;
    let sizes_field = require("sizes")?;
    let sizes: Vec<usize> = sizes_field
        .value
        .split_whitespace()
        .map(|t| t.parse::<usize>().ok().filter(|&s| (1..=65536).contains(&s)))
        .collect::<Option<_>>()
        .filter(|s: &Vec<usize>| s.len() == dimension)
        .ok_or_else(|| {
            LoadError::at_line(
                path,
                sizes_field.line,
                format!("sizes '{}' must be {dimension} positive integers", sizes_field.value),
            )
        })?;

    let directions = get(&["space directions"])
        .map(|f| space_directions(path, f, dimension))
        .transpose()?;
    let kinds: Option<Vec<String>> =
        get(&["kinds"]).map(|f| f.value.split_whitespace().map(str::to_ascii_lowercase).collect());
    // `spacings: 1 1 1 nan`: an axis without a spacing is not spatial.
    let spaced: Option<Vec<bool>> = get(&["spacings"]).map(|f| {
        f.value
            .split_whitespace()
            .map(|t| t.parse::<f32>().is_ok_and(f32::is_finite))
            .collect()
    });
    let spatial = spatial_axes(path, &sizes, directions.as_deref(), kinds.as_deref(), spaced.as_deref())?;
    let spacing_of = |axis: usize| -> f32 {
        if let Some(Some(direction)) = directions.as_ref().map(|d| d[axis]) {
            return direction.length();
        }
        get(&["spacings"])
            .and_then(|f| f.value.split_whitespace().nth(axis).and_then(|t| t.parse::<f32>().ok()))
            .filter(|s| s.is_finite() && *s != 0.0)
            .map(f32::abs)
            .unwrap_or(1.0)
    };
    let spacing = Vec3::new(spacing_of(spatial[0]), spacing_of(spatial[1]), spacing_of(spatial[2]));

    let encoding_field = require("encoding")?;
    let encoding = match encoding_field.value.to_ascii_lowercase().as_str() {
        "raw" => Encoding::Raw,
        "gzip" | "gz" => Encoding::Gzip,
        "ascii" | "text" | "txt" => Encoding::Ascii,
        other => {
            return Err(LoadError::at_line(
                path,
                encoding_field.line,
                format!("unsupported NRRD encoding '{other}' (raw, gzip and ascii are read)"),
            ))
        }
    };
    let big_endian = match get(&["endian"]).map(|f| (f.line, f.value.to_ascii_lowercase())) {
        None => false,
        Some((_, v)) if v == "little" => false,
        Some((_, v)) if v == "big" => true,
        Some((line, v)) => {
            return Err(LoadError::at_line(
                path,
                line,
                format!("endian '{v}': expected little or big"),
            ))
        }
    };
    let skip = |names: &[&str]| -> Result<i64, LoadError> {
        get(names)
            .map(|f| {
                f.value
                    .parse::<i64>()
                    .ok()
                    .filter(|&v| v >= -1)
                    .ok_or_else(|| LoadError::at_line(path, f.line, format!("bad skip '{}'", f.value)))
            })
            .unwrap_or(Ok(0))
    };
    let (line_skip, byte_skip) = (
        skip(&["line skip", "lineskip"])?.max(0) as usize,
        skip(&["byte skip", "byteskip"])?,
    );

    let detached;
    let (data_path, mut stored) = match get(&["data file", "datafile"]) {
        Some(field) => {
            let (data_path, read) = read_data_file(path, "data file", &field.value, field.line, references)?;
            detached = read;
            (data_path, &detached[..])
        }
        None => (path.to_path_buf(), &bytes[data_start..]),
    };
    for _ in 0..line_skip {
        let newline = stored.iter().position(|&b| b == b'\n').ok_or_else(|| {
            LoadError::new(
                &data_path,
                format!("the data holds fewer than {line_skip} lines to skip"),
            )
        })?;
        stored = &stored[newline + 1..];
    }

    let count = super::volume::voxel_count(path, &sizes, options)?;
    let needed = count.saturating_mul(voxel.size());
    let inflated;
    let data = match encoding {
        Encoding::Ascii => {
            let text = String::from_utf8_lossy(stored);
            let values = text
                .split(|c: char| c.is_whitespace() || c == ',')
                .filter(|t| !t.is_empty())
                .take(count)
                .map(|t| {
                    t.parse::<f64>()
                        .map(|v| v as f32)
                        .map_err(|_| LoadError::new(&data_path, format!("ascii voxel '{t}' is not a number")))
                })
                .collect::<Result<Vec<f32>, _>>()?;
            if values.len() < count {
                return Err(LoadError::new(
                    &data_path,
                    format!("truncated: {count} voxels expected, found {}", values.len()),
                ));
            }
            values
        }
        Encoding::Raw | Encoding::Gzip => {
            let body: &[u8] = if encoding == Encoding::Gzip {
                // Inflation stops at the size the header declares: a gzip bomb inflates no further.
                let declared = needed.saturating_add(byte_skip.max(0) as usize);
                let mut out = Vec::with_capacity(declared.min(stored.len().saturating_mul(4)));
                flate2::read::MultiGzDecoder::new(stored)
                    .take(declared as u64)
                    .read_to_end(&mut out)
                    .map_err(|e| LoadError::new(&data_path, format!("corrupt gzip voxel data: {e}")))?;
                inflated = out;
                &inflated
            } else {
                stored
            };
            // A byte skip of -1 (raw only): the voxels are the last bytes of the file.
            let start = if byte_skip == -1 {
                if encoding != Encoding::Raw {
                    return Err(LoadError::new(path, "byte skip -1 is only allowed with raw encoding"));
                }
                body.len().saturating_sub(needed)
            } else {
                byte_skip as usize
            };
            voxel.decode_at(&data_path, body, start, count, big_endian)?
        }
    };
    let dims = spatial.map(|axis| sizes[axis]);
    let voxels = if dimension == 3 {
        data
    } else {
        spatial_voxels(&data, &sizes, spatial)
    };
    // In an anatomical space the directions say where the patient's axes are; they are brought
    // to RAS. Other spaces (scanner-xyz, 3D-right-handed) name no anatomy.
    let to_ras = get(&["space"]).and_then(|f| match f.value.to_ascii_lowercase().as_str() {
        "left-posterior-superior" | "lps" => Some(Vec3::new(-1.0, -1.0, 1.0)),
        "left-anterior-superior" | "las" => Some(Vec3::new(-1.0, 1.0, 1.0)),
        "right-anterior-superior" | "ras" => Some(Vec3::ONE),
        _ => None,
    });
    let anatomy = match (to_ras, &directions) {
        (Some(flip), Some(directions)) => spatial
            .iter()
            .map(|&axis| directions[axis].map(|d| d * flip))
            .collect::<Option<Vec<Vec3>>>()
            .map(|d| [d[0], d[1], d[2]]),
        _ => None,
    };
    volume_scene(path, dims, spacing, voxels, anatomy, options)
}

/// The voxel type of an NRRD `type:` value (every spelling the format allows).
fn voxel_type(name: &str) -> Option<VoxelType> {
    let name = name.to_ascii_lowercase();
    Some(match name.as_str() {
        "signed char" | "int8" | "int8_t" => VoxelType::I8,
        "uchar" | "unsigned char" | "uint8" | "uint8_t" => VoxelType::U8,
        "short" | "short int" | "signed short" | "signed short int" | "int16" | "int16_t" => VoxelType::I16,
        "ushort" | "unsigned short" | "unsigned short int" | "uint16" | "uint16_t" => VoxelType::U16,
        "int" | "signed int" | "int32" | "int32_t" => VoxelType::I32,
        "uint" | "unsigned int" | "uint32" | "uint32_t" => VoxelType::U32,
        "longlong"
        | "long long"
        | "long long int"
        | "signed long long"
        | "signed long long int"
        | "int64"
        | "int64_t" => VoxelType::I64,
        "ulonglong" | "unsigned long long" | "unsigned long long int" | "uint64" | "uint64_t" => VoxelType::U64,
        "float" => VoxelType::F32,
        "double" => VoxelType::F64,
        _ => return None,
    })
}

/// `space directions:` per axis: a vector `(x,y,z)`, or `None` for `none` (a non-spatial axis).
fn space_directions(path: &Path, field: &Field, dimension: usize) -> Result<Vec<Option<Vec3>>, LoadError> {
    let bad = || {
        LoadError::at_line(
            path,
            field.line,
            format!(
                "space directions '{}': expected {dimension} vectors '(x,y,z)' or 'none'",
                field.value
            ),
        )
    };
    let directions: Vec<Option<Vec3>> = field
        .value
        .split_whitespace()
        .map(|token| {
            if token.eq_ignore_ascii_case("none") {
                return Ok(None);
            }
            let inner = token
                .strip_prefix('(')
                .and_then(|t| t.strip_suffix(')'))
                .ok_or_else(bad)?;
            let components: Vec<f32> = inner
                .split(',')
                .map(|c| c.trim().parse::<f32>())
                .collect::<Result<_, _>>()
                .map_err(|_| bad())?;
            // A 2D space's vectors have two components; only 3D spaces make a volume.
            match components[..] {
                [x, y, z] if x.is_finite() && y.is_finite() && z.is_finite() => Ok(Some(Vec3::new(x, y, z))),
                [x, y, z] if x.is_nan() && y.is_nan() && z.is_nan() => Ok(None),
                _ => Err(bad()),
            }
        })
        .collect::<Result<_, _>>()?;
    if directions.len() != dimension {
        return Err(bad());
    }
    Ok(directions)
}

/// The three spatial axes (fastest first): those with a space direction; else those whose kind
/// is `domain` or `space`; else those with a finite spacing; else, in a 4D array, all but a short
/// leading axis (a vector's components, as NRRD stores them fastest) or else the last (a time
/// series).
fn spatial_axes(
    path: &Path,
    sizes: &[usize],
    directions: Option<&[Option<Vec3>]>,
    kinds: Option<&[String]>,
    spaced: Option<&[bool]>,
) -> Result<[usize; 3], LoadError> {
    let axes: Vec<usize> = if let Some(directions) = directions {
        (0..sizes.len()).filter(|&a| directions[a].is_some()).collect()
    } else if let Some(kinds) = kinds.filter(|k| k.len() == sizes.len()) {
        (0..sizes.len())
            .filter(|&a| matches!(kinds[a].as_str(), "domain" | "space"))
            .collect()
    } else if let Some(spaced) = spaced.filter(|s| s.len() == sizes.len()) {
        (0..sizes.len()).filter(|&a| spaced[a]).collect()
    } else {
        match sizes.len() {
            3 => vec![0, 1, 2],
            4 if sizes[0] <= 4 => vec![1, 2, 3],
            4 => vec![0, 1, 2],
            _ => Vec::new(),
        }
    };
    match axes[..] {
        [a, b, c] => Ok([a, b, c]),
        _ => Err(LoadError::new(
            path,
            format!(
                "a volume needs three spatial axes; this NRRD has sizes {sizes:?} with {} spatial",
                axes.len()
            ),
        )),
    }
}
