//! MetaImage volumes (ITK's format, written by ITK, SimpleITK, 3D Slicer, MeVisLab): `Key = Value`
//! header lines ending with `ElementDataFile`, whose value is `LOCAL` (the voxels follow in the
//! same file, `.mha`) or the name of the voxel file (`.mhd` beside a `.raw` or `.zraw`).
//! Uncompressed or zlib-compressed (`CompressedData = True`); a multi-channel image shows its
//! first channel, a 4D image its first volume. `TransformMatrix` orients it (patient RAS).
//!
//! ITK's MetaIO is C++ and no Rust crate reads the format, which is a short text header, so it is
//! read here.

use super::volume::{read_data_file, spatial_voxels, volume_scene, VolumeOptions, VoxelType};
use super::LoadError;
use crate::Scene;
use glam::Vec3;
use std::collections::HashMap;
use std::io::Read;
use std::path::Path;

/// A header value and the 1-based line it is on.
struct Entry {
    line: usize,
    value: String,
}

/// Reads `.mha` (voxels in the file) and `.mhd` (voxels in the file it names) volumes.
pub(super) fn load_metaimage(
    path: &Path,
    bytes: &[u8],
    options: &VolumeOptions,
    references: super::References,
) -> Result<Scene, LoadError> {
    let mut entries: HashMap<String, Entry> = HashMap::new();
    let mut offset = 0;
    let mut line_number = 0;
    // Header lines up to and including `ElementDataFile`; the voxels may follow it directly.
    let data_start = loop {
        let Some(length) = bytes[offset..].iter().position(|&b| b == b'\n') else {
            return Err(LoadError::new(
                path,
                "the MetaImage header has no 'ElementDataFile = ...' line",
            ));
        };
        line_number += 1;
        let line = std::str::from_utf8(&bytes[offset..offset + length])
            .map_err(|_| LoadError::at_line(path, line_number, "the MetaImage header is not text"))?
            .trim();
        offset += length + 1;
        if line.is_empty() || line.starts_with('%') || line.starts_with('#') {
            continue;
        }
        let (key, value) = line
            .split_once('=')
            .ok_or_else(|| LoadError::at_line(path, line_number, format!("expected 'Key = Value', found '{line}'")))?;
        let key = key.trim().to_ascii_lowercase();
        let last = key == "elementdatafile";
        entries.insert(
            key,
            Entry {
                line: line_number,
                value: value.trim().to_string(),
            },
        );
        if last {
            break offset;
        }
        if line_number > 1000 {
            return Err(LoadError::new(
                path,
                "not a MetaImage header (no ElementDataFile in 1000 lines)",
            ));
        }
    };
    let get = |key: &str| entries.get(key);
    let flag = |keys: &[&str]| -> Result<bool, LoadError> {
        match keys.iter().find_map(|k| get(k)) {
            None => Ok(false),
            Some(e) => match e.value.to_ascii_lowercase().as_str() {
                "true" | "1" | "yes" => Ok(true),
                "false" | "0" | "no" => Ok(false),
                _ => Err(LoadError::at_line(
                    path,
                    e.line,
                    format!("'{}': expected True or False", e.value),
                )),
            },
        }
    };
    let numbers = |key: &str, count: usize| -> Result<Option<Vec<f64>>, LoadError> {
        let Some(entry) = get(key) else {
            return Ok(None);
        };
        let values: Option<Vec<f64>> = entry
            .value
            .split_whitespace()
            .map(|t| t.parse::<f64>().ok().filter(|v| v.is_finite()))
            .collect();
        match values {
            Some(v) if v.len() >= count => Ok(Some(v)),
            _ => Err(LoadError::at_line(
                path,
                entry.line,
                format!("'{}': expected {count} numbers", entry.value),
            )),
        }
    };

    if let Some(object) = get("objecttype").filter(|e| !e.value.eq_ignore_ascii_case("image")) {
        return Err(LoadError::at_line(
            path,
            object.line,
            format!("ObjectType '{}': only images are read", object.value),
        ));
    }
    let dimensions_entry = get("ndims").ok_or_else(|| LoadError::new(path, "the MetaImage header has no NDims"))?;
    let dimensions = dimensions_entry
        .value
        .parse::<usize>()
        .ok()
        .filter(|d| (3..=4).contains(d))
        .ok_or_else(|| {
            LoadError::at_line(
                path,
                dimensions_entry.line,
                format!("NDims = {}: a volume needs 3 (or 4, a series)", dimensions_entry.value),
            )
        })?;
    let sizes =
        numbers("dimsize", dimensions)?.ok_or_else(|| LoadError::new(path, "the MetaImage header has no DimSize"))?;
    if sizes
        .iter()
        .take(dimensions)
        .any(|&s| s < 1.0 || s.fract() != 0.0 || s > 65536.0)
    {
        return Err(LoadError::new(path, format!("bad DimSize {sizes:?}")));
    }
    let channels = match numbers("elementnumberofchannels", 1)? {
        Some(c) if c[0] >= 1.0 && c[0].fract() == 0.0 && c[0] <= 64.0 => c[0] as usize,
        Some(c) => return Err(LoadError::new(path, format!("bad ElementNumberOfChannels {}", c[0]))),
        None => 1,
    };
    // Channels are interleaved: the fastest axis of the stored array.
    let mut array_sizes = vec![channels];
    array_sizes.extend(sizes.iter().take(dimensions).map(|&s| s as usize));
    let spacing = numbers("elementspacing", 3)?
        .or(numbers("elementsize", 3)?)
        .map(|s| Vec3::new(s[0].abs() as f32, s[1].abs() as f32, s[2].abs() as f32))
        .unwrap_or(Vec3::ONE);

    let type_entry =
        get("elementtype").ok_or_else(|| LoadError::new(path, "the MetaImage header has no ElementType"))?;
    let voxel = match type_entry.value.to_ascii_uppercase().as_str() {
        "MET_CHAR" => VoxelType::I8,
        "MET_UCHAR" => VoxelType::U8,
        "MET_SHORT" => VoxelType::I16,
        "MET_USHORT" => VoxelType::U16,
        // MetaIO's LONG is 4 bytes, whatever the platform's long.
        "MET_INT" | "MET_LONG" => VoxelType::I32,
        "MET_UINT" | "MET_ULONG" => VoxelType::U32,
        "MET_LONG_LONG" => VoxelType::I64,
        "MET_ULONG_LONG" => VoxelType::U64,
        "MET_FLOAT" => VoxelType::F32,
        "MET_DOUBLE" => VoxelType::F64,
        other => {
            return Err(LoadError::at_line(
                path,
                type_entry.line,
                format!("unsupported ElementType {other} (scalar integer and float types are read)"),
            ))
        }
    };
    if get("binarydata").is_some() && !flag(&["binarydata"])? {
        return Err(LoadError::new(
            path,
            "ASCII MetaImage voxels (BinaryData = False) are not read",
        ));
    }
    let big_endian = flag(&["binarydatabyteordermsb", "elementbyteordermsb"])?;
    let compressed = flag(&["compresseddata"])?;

    let data_entry = &entries["elementdatafile"];
    let external;
    let (data_path, stored) = if data_entry.value.eq_ignore_ascii_case("local") {
        (path.to_path_buf(), &bytes[data_start..])
    } else {
        let (data_path, read) =
            read_data_file(path, "ElementDataFile", &data_entry.value, data_entry.line, references)?;
        external = read;
        (data_path, &external[..])
    };
    let count = super::volume::voxel_count(path, &array_sizes, options)?;
    let needed = count.saturating_mul(voxel.size());
    let inflated;
    let body: &[u8] = if compressed {
        // Inflation stops at the size the header declares: a zlib bomb inflates no further.
        let mut out = Vec::with_capacity(needed.min(stored.len().saturating_mul(4)));
        flate2::read::ZlibDecoder::new(stored)
            .take(needed as u64)
            .read_to_end(&mut out)
            .map_err(|e| LoadError::new(&data_path, format!("corrupt zlib voxel data: {e}")))?;
        inflated = out;
        &inflated
    } else {
        stored
    };
    // HeaderSize skips bytes of an external file; -1: the voxels are its last bytes.
    let start = match numbers("headersize", 1)?.map(|h| h[0]) {
        Some(-1.0) => body.len().saturating_sub(needed),
        Some(h) if h >= 0.0 && h.fract() == 0.0 && !compressed => h as usize,
        Some(0.0) => 0,
        Some(h) => return Err(LoadError::new(path, format!("bad HeaderSize {h}"))),
        None => 0,
    };
    let data = voxel.decode_at(&data_path, body, start, count, big_endian)?;
    let dims = [array_sizes[1], array_sizes[2], array_sizes[3]];
    let voxels = if array_sizes.len() == 4 && channels == 1 {
        data
    } else {
        spatial_voxels(&data, &array_sizes, [1, 2, 3])
    };
    // ITK's physical space is the patient's LPS; `TransformMatrix` (or `Orientation`, its older
    // name) lists each voxel axis's direction in turn. Brought to RAS.
    let matrix = match numbers("transformmatrix", dimensions * dimensions)? {
        Some(m) => Some(m),
        None => numbers("orientation", dimensions * dimensions)?,
    };
    let anatomy = matrix.map(|m| {
        [0, 1, 2].map(|axis| {
            let column = &m[axis * dimensions..];
            Vec3::new(-column[0] as f32, -column[1] as f32, column[2] as f32)
        })
    });
    volume_scene(path, dims, spacing, voxels, anatomy, options)
}
