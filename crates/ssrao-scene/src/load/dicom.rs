//! DICOM volumes through dicom-rs: a series of slices (a directory, or one of its files: the
//! files beside it of the same series) or one multi-frame file. Slices are ordered by their
//! position along the slice normal, the spacing between them measured from those positions, the
//! pixels decoded with the modality LUT (CT in Hounsfield units; JPEG, JPEG-LS-free RLE and
//! deflate transfer syntaxes included), and the volume turned onto the patient's axes from
//! `ImageOrientationPatient` (DICOM's LPS, brought to RAS).

use super::volume::{volume_scene, VolumeOptions};
use super::LoadError;
use crate::Scene;
use dicom_dictionary_std::tags;
use dicom_object::file::ReadPreamble;
use dicom_object::{DefaultDicomObject, OpenFileOptions};
use dicom_pixeldata::PixelDecoder;
use glam::{DVec3, Vec3};
use std::path::{Path, PathBuf};

/// Refuses a DICOM file one of whose elements claims more bytes than the file holds after it:
/// dicom-rs zero-fills a value's claimed length before reading it, so a 1 KB file claiming
/// 4 GiB took 4 GB of memory and seconds. The elements are walked as dicom-rs reads them: the meta
/// group as explicit VR little endian, the data set in the transfer syntax it names (explicit or
/// implicit VR, little or big endian), into sequences and items, over the fragments of
/// encapsulated pixel data, an unknown VR as UN and an unknown item tag as an element of a 4-byte
/// length. A deflated data set is left to dicom-rs (it inflates what it reads). `mark` is the
/// offset of the `DICM` mark ([`dicom_mark`]); the meta group follows it.
fn check_element_lengths(path: &Path, bytes: &[u8], mark: usize) -> Result<(), LoadError> {
    const UNDEFINED: u32 = u32::MAX;
    let u16_at = |at: usize, big: bool| {
        bytes.get(at..at + 2).map(|b| {
            let b = [b[0], b[1]];
            if big {
                u16::from_be_bytes(b)
            } else {
                u16::from_le_bytes(b)
            }
        })
    };
    let u32_at = |at: usize, big: bool| {
        bytes.get(at..at + 4).map(|b| {
            let b = [b[0], b[1], b[2], b[3]];
            if big {
                u32::from_be_bytes(b)
            } else {
                u32::from_le_bytes(b)
            }
        })
    };
    let (mut at, mut implicit, mut in_fragments) = (mark + 4, false, false);
    // Where a sequence (or encapsulated pixel data) just entered began: its value must open
    // with an item or a delimiter.
    let mut item_due: Option<usize> = None;
    // The data set's byte order, and whether the walk is past the meta group.
    let (mut big_endian_syntax, mut in_meta) = (false, true);
    loop {
        // The meta group is little endian whatever the transfer syntax.
        in_meta = in_meta && u16_at(at, false) == Some(0x0002);
        let big = big_endian_syntax && !in_meta;
        let (Some(group), Some(element)) = (u16_at(at, big), u16_at(at + 2, big)) else {
            break;
        };
        let start = at;
        // A sequence's value is items (PS3.5 7.5; an undefined-length UN is one, 6.2.2):
        // dicom-rs reads anything else there as elements of its own guessing (a 575-byte fuzzed
        // file's string claimed 3 GB).
        if let Some(sequence) = item_due.take().filter(|_| group != 0xFFFE) {
            return Err(LoadError::new(
                path,
                format!(
                    "DICOM sequence at byte {sequence}: its value opens with ({group:04X},{element:04X}) at byte \
                     {start}, not an item (FFFE,E000)"
                ),
            ));
        }
        if group == 0x0000 {
            // The command group belongs to network messages, never to a file (PS3.10 7.1);
            // dicom-rs reads it apart from the data set around it, so the walk cannot follow
            // it (fuzzed files of a few hundred bytes made it reserve gigabytes).
            return Err(LoadError::new(
                path,
                format!(
                    "DICOM element (0000,{element:04X}) at byte {start}: command-group elements do not belong in a file"
                ),
            ));
        }
        if group == 0xFFFE {
            // Items and delimiters: a tag and a 4-byte length, no VR.
            let Some(length) = u32_at(at + 4, big) else {
                return Ok(());
            };
            at += 8;
            // Delimiters have a length of 0 (PS3.5 7.5); dicom-rs read one's nonzero length as a
            // value to fill (a 468-byte fuzzed file took 4.2 GB).
            if matches!(element, 0xE0DD | 0xE00D) && length != 0 {
                return Err(LoadError::new(
                    path,
                    format!(
                        "DICOM delimiter (FFFE,{element:04X}) at byte {start} has length {length}; a delimiter's is 0"
                    ),
                ));
            }
            match element {
                0xE0DD => in_fragments = false,
                0xE00D => {}
                // A fragment of encapsulated pixel data: bytes, skipped.
                0xE000 if in_fragments => {
                    // Fragments have defined lengths (PS3.5 A.4).
                    if length == UNDEFINED {
                        return Err(LoadError::new(
                            path,
                            format!("DICOM fragment at byte {start} of encapsulated pixel data has no length"),
                        ));
                    }
                    if length as usize > bytes.len() - at {
                        return Err(too_long(path, group, element, length, start, bytes.len()));
                    }
                    at += length as usize;
                }
                // An item of a sequence: its elements are walked in turn.
                0xE000 => {
                    if length != UNDEFINED && length as usize > bytes.len() - at {
                        return Err(too_long(path, group, element, length, start, bytes.len()));
                    }
                }
                // Any other tag of the item group: dicom-rs reads its claimed length as a value.
                _ => {
                    if length == UNDEFINED {
                        return Ok(());
                    }
                    if length as usize > bytes.len() - at {
                        return Err(too_long(path, group, element, length, start, bytes.len()));
                    }
                    at += length as usize;
                }
            }
            continue;
        }
        let (length, vr) = if group == 0x0002 || !implicit {
            let Some(vr) = bytes.get(at + 4..at + 6) else {
                return Ok(());
            };
            let vr = [vr[0], vr[1]];
            // The VRs of a 2-byte length; every other, an unknown one included, has a 4-byte
            // length after 2 reserved bytes, as dicom-rs reads it (an unknown VR as UN).
            let short = matches!(
                &vr,
                b"AE"
                    | b"AS"
                    | b"AT"
                    | b"CS"
                    | b"DA"
                    | b"DS"
                    | b"DT"
                    | b"FL"
                    | b"FD"
                    | b"IS"
                    | b"LO"
                    | b"LT"
                    | b"PN"
                    | b"SH"
                    | b"SL"
                    | b"SS"
                    | b"ST"
                    | b"TM"
                    | b"UI"
                    | b"UL"
                    | b"US"
            );
            let long = !short;
            let length = if long {
                u32_at(at + 8, big)
            } else {
                u16_at(at + 6, big).map(u32::from)
            };
            let Some(length) = length else { return Ok(()) };
            at += if long { 12 } else { 8 };
            (length, vr)
        } else {
            let Some(length) = u32_at(at + 4, big) else {
                return Ok(());
            };
            at += 8;
            (length, *b"  ")
        };
        // The value's VR: under implicit VR the dictionary's, as dicom-rs takes it.
        let value_vr = if implicit && group != 0x0002 {
            dictionary_vr(group, element)
        } else {
            vr
        };
        if length == UNDEFINED {
            // Only a sequence (or, implicitly, an unknown tag that may be one) and encapsulated
            // pixel data have an undefined length; dicom-rs reads one on any other value as a
            // claim of 4 GiB and reserves it (a 541-byte fuzzed file).
            // Encapsulated data is the pixel data's alone: dicom-rs reads an undefined-length
            // OB or OW of another tag otherwise (a 1.8 KB fuzzed file's (5FE0,0010) took 3.7 GB).
            let pixel_data = (group, element) == (0x7FE0, 0x0010);
            let allowed = match &value_vr {
                b"SQ" | b"UN" => true,
                b"OB" | b"OW" => pixel_data,
                _ => false,
            };
            if !allowed {
                return Err(LoadError::new(
                    path,
                    format!(
                        "DICOM element ({group:04X},{element:04X}) at byte {start}: a {} value of undefined length \
                         (only sequences and encapsulated pixel data (7FE0,0010) have one)",
                        String::from_utf8_lossy(&value_vr)
                    ),
                ));
            }
            // A sequence (walked into; an undefined-length UN is one, PS3.5 6.2.2, as dicom-rs
            // reads it: taken for fragments, its items ended the walk and a 2.6 KB fuzzed file's
            // element inside one claimed 3.8 GB), or encapsulated pixel data: fragments up to
            // the sequence delimiter.
            in_fragments = matches!(&vr, b"OB" | b"OW") && !(implicit && group != 0x0002);
            item_due = Some(start);
            continue;
        }
        if length as usize > bytes.len() - at {
            return Err(too_long(path, group, element, length, start, bytes.len()));
        }
        // dicom-rs reads a binary value as whole numbers of its size and consumes only those
        // bytes, so a length that is not a multiple of the size misaligns every element after it
        // (a 1.8 KB file then claimed 1.3 GB).
        let size = value_size(&value_vr);
        if !(length as usize).is_multiple_of(size) {
            return Err(LoadError::new(
                path,
                format!(
                    "DICOM element ({group:04X},{element:04X}) at byte {start}: a {} value of {length} bytes, not a \
                     multiple of its {size}-byte numbers",
                    String::from_utf8_lossy(&value_vr)
                ),
            ));
        }
        if (group, element) == (0x0002, 0x0010) {
            let syntax = String::from_utf8_lossy(&bytes[at..at + length as usize]);
            match syntax.trim_end_matches(['\0', ' ']) {
                "1.2.840.10008.1.2" => implicit = true,
                "1.2.840.10008.1.2.2" => big_endian_syntax = true,
                // A deflated data set is not walked.
                "1.2.840.10008.1.2.1.99" => return Ok(()),
                _ => {}
            }
        }
        if &vr != b"SQ" {
            at += length as usize;
        } else if length > 0 {
            item_due = Some(start);
        }
    }
    Ok(())
}

/// The VR the standard dictionary gives a tag (UN for one it does not know), as dicom-rs reads an
/// implicit-VR element.
fn dictionary_vr(group: u16, element: u16) -> [u8; 2] {
    use dicom_core::dictionary::{DataDictionary, DataDictionaryEntry};
    dicom_dictionary_std::StandardDataDictionary
        .by_tag(dicom_core::Tag(group, element))
        .map_or(*b"UN", |entry| entry.vr().relaxed().to_bytes())
}

/// The size of one number of a binary VR (1 for text and bytes).
fn value_size(vr: &[u8; 2]) -> usize {
    match vr {
        b"SS" | b"US" | b"OW" => 2,
        b"AT" | b"FL" | b"OF" | b"SL" | b"UL" | b"OL" => 4,
        b"FD" | b"OD" | b"SV" | b"UV" | b"OV" => 8,
        _ => 1,
    }
}

/// The refusal of an element that claims more bytes than its file holds.
fn too_long(path: &Path, group: u16, element: u16, length: u32, offset: usize, size: usize) -> LoadError {
    LoadError::new(
        path,
        format!(
            "DICOM element ({group:04X},{element:04X}) at byte {offset} claims {length} bytes; the file holds {size}"
        ),
    )
}

/// Whether `bytes` start like a DICOM file (the `DICM` mark after the 128-byte preamble).
pub(super) fn is_dicom(bytes: &[u8]) -> bool {
    bytes.get(128..132) == Some(b"DICM")
}

/// The offset of the `DICM` mark that dicom-rs reads a file from: after the 128-byte preamble,
/// or at the start of a stream written without one.
fn dicom_mark(bytes: &[u8]) -> Option<usize> {
    if is_dicom(bytes) {
        Some(128)
    } else {
        bytes.starts_with(b"DICM").then_some(0)
    }
}

/// A DICOM file read once and parsed from those bytes, after [`check_element_lengths`] has
/// walked the same bytes: the check and the parse cannot see different files.
fn open_checked(file: &Path) -> Result<DefaultDicomObject, LoadError> {
    let bytes = super::read_regular(file)?;
    let mark =
        dicom_mark(&bytes).ok_or_else(|| LoadError::new(file, "not a DICOM file: no DICM mark at byte 128 (or 0)"))?;
    check_element_lengths(file, &bytes, mark)?;
    OpenFileOptions::new()
        .read_preamble(ReadPreamble::Never)
        .from_reader(&bytes[mark..])
        .map_err(|e| LoadError::new(file, format!("DICOM: {e}")))
}

/// One image of a series, as the volume needs it.
struct Slice {
    path: PathBuf,
    object: DefaultDicomObject,
    series: String,
    /// Position along the slice normal.
    depth: f64,
}

fn text(object: &DefaultDicomObject, tag: dicom_object::Tag) -> Option<String> {
    object
        .element_opt(tag)
        .ok()
        .flatten()
        .and_then(|e| e.to_str().ok().map(|s| s.trim().to_string()))
}

fn integer(object: &DefaultDicomObject, tag: dicom_object::Tag) -> Option<usize> {
    object
        .element_opt(tag)
        .ok()
        .flatten()
        .and_then(|e| e.to_int::<u32>().ok())
        .map(|n| n as usize)
}

fn numbers(object: &DefaultDicomObject, tag: dicom_object::Tag) -> Option<Vec<f64>> {
    object
        .element_opt(tag)
        .ok()
        .flatten()
        .and_then(|e| e.to_multi_float64().ok())
        .filter(|v| v.iter().all(|x| x.is_finite()))
}

/// The row and column directions of an image (`ImageOrientationPatient`), in LPS.
fn orientation(object: &DefaultDicomObject) -> Option<(DVec3, DVec3)> {
    let v = numbers(object, tags::IMAGE_ORIENTATION_PATIENT)?;
    let [x0, y0, z0, x1, y1, z1] = v.get(..6)? else {
        return None;
    };
    let (row, column) = (DVec3::new(*x0, *y0, *z0), DVec3::new(*x1, *y1, *z1));
    (row.length() > 0.5 && column.length() > 0.5).then(|| (row.normalize(), column.normalize()))
}

/// A DICOM directory, or the series of one DICOM file.
pub(super) fn load_dicom(path: &Path, options: &VolumeOptions) -> Result<Scene, LoadError> {
    let (directory, chosen) = if path.is_dir() {
        (path.to_path_buf(), None)
    } else {
        let object = open_checked(path)?;
        let frames = integer(&object, tags::NUMBER_OF_FRAMES).unwrap_or(1) as u32;
        if frames > 1 {
            return multi_frame(path, &object, frames, options);
        }
        let series = text(&object, tags::SERIES_INSTANCE_UID).unwrap_or_default();
        (path.parent().unwrap_or(Path::new(".")).to_path_buf(), Some(series))
    };
    let mut files: Vec<PathBuf> = std::fs::read_dir(&directory)
        .map_err(|e| LoadError::new(&directory, format!("cannot list the directory: {e}")))?
        .filter_map(|entry| entry.ok().map(|e| e.path()))
        .filter(|file| file.is_file() && has_dicom_mark(file))
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(LoadError::new(
            path,
            "no DICOM files (with the DICM mark) in the directory",
        ));
    }
    let mut slices = Vec::with_capacity(files.len());
    for file in files {
        let object = open_checked(&file)?;
        if object.element_opt(tags::PIXEL_DATA).ok().flatten().is_none() {
            continue;
        }
        let series = text(&object, tags::SERIES_INSTANCE_UID).unwrap_or_default();
        let depth = match (orientation(&object), numbers(&object, tags::IMAGE_POSITION_PATIENT)) {
            (Some((row, column)), Some(p)) if p.len() >= 3 => row.cross(column).dot(DVec3::new(p[0], p[1], p[2])),
            _ => integer(&object, tags::INSTANCE_NUMBER).unwrap_or(0) as f64,
        };
        slices.push(Slice {
            path: file,
            object,
            series,
            depth,
        });
    }
    // The file's series, or the directory's largest.
    let series = match chosen {
        Some(series) => series,
        None => {
            let mut counts: Vec<(usize, String)> = Vec::new();
            for slice in &slices {
                match counts.iter_mut().find(|(_, s)| *s == slice.series) {
                    Some(entry) => entry.0 += 1,
                    None => counts.push((1, slice.series.clone())),
                }
            }
            counts
                .into_iter()
                .max_by_key(|(n, _)| *n)
                .map(|(_, s)| s)
                .unwrap_or_default()
        }
    };
    slices.retain(|s| s.series == series);
    if slices.len() < 2 {
        return Err(LoadError::new(
            path,
            "the DICOM series has one image: a volume needs at least two slices",
        ));
    }
    slices.sort_by(|a, b| a.depth.total_cmp(&b.depth));
    let first = &slices[0].object;
    let (rows, columns) = image_size(first);
    let mut data = Vec::with_capacity(rows * columns * slices.len());
    for slice in &slices {
        let values = decode(&slice.path, &slice.object)?;
        if values.len() != rows * columns {
            return Err(LoadError::new(
                &slice.path,
                format!(
                    "{} pixels where the series' first image has {columns} x {rows}",
                    values.len()
                ),
            ));
        }
        data.extend(values);
    }
    // Between slices: the median step of their positions (robust to a missing slice).
    let mut steps: Vec<f64> = slices.windows(2).map(|w| w[1].depth - w[0].depth).collect();
    steps.sort_by(f64::total_cmp);
    let step = steps[steps.len() / 2];
    let slice_spacing = if step > 1e-6 {
        step
    } else {
        nominal_slice_spacing(first)
    };
    dicom_scene(path, first, [columns, rows, slices.len()], slice_spacing, data, options)
}

/// One file holding every slice as a frame, spaced by `SpacingBetweenSlices` (else the slice
/// thickness) along the normal of its orientation.
fn multi_frame(
    path: &Path,
    object: &DefaultDicomObject,
    frames: u32,
    options: &VolumeOptions,
) -> Result<Scene, LoadError> {
    let data = decode(path, object)?;
    let (rows, columns) = image_size(object);
    if data.len() != rows * columns * frames as usize {
        return Err(LoadError::new(
            path,
            "the DICOM pixel data does not match rows x columns x frames",
        ));
    }
    let dims = [columns, rows, frames as usize];
    dicom_scene(path, object, dims, nominal_slice_spacing(object), data, options)
}

/// The volume of `data` (`dims`), spaced and oriented as `object` (its first image) says.
fn dicom_scene(
    path: &Path,
    object: &DefaultDicomObject,
    dims: [usize; 3],
    slice_spacing: f64,
    data: Vec<f32>,
    options: &VolumeOptions,
) -> Result<Scene, LoadError> {
    let directions = orientation(object).map(|(row, column)| anatomy(row, column));
    volume_scene(
        path,
        dims,
        pixel_spacing(object, slice_spacing),
        data,
        directions,
        options,
    )
}

/// An image's rows and columns.
fn image_size(object: &DefaultDicomObject) -> (usize, usize) {
    (
        integer(object, tags::ROWS).unwrap_or(0),
        integer(object, tags::COLUMNS).unwrap_or(0),
    )
}

/// The slice spacing the header states: `SpacingBetweenSlices`, else `SliceThickness`, else 1.
fn nominal_slice_spacing(object: &DefaultDicomObject) -> f64 {
    numbers(object, tags::SPACING_BETWEEN_SLICES)
        .or_else(|| numbers(object, tags::SLICE_THICKNESS))
        .and_then(|v| v.first().copied())
        .filter(|&s| s > 0.0)
        .unwrap_or(1.0)
}

/// Column spacing, row spacing (`PixelSpacing` lists the row spacing first) and `slice`.
fn pixel_spacing(object: &DefaultDicomObject, slice: f64) -> Vec3 {
    let spacing = numbers(object, tags::PIXEL_SPACING)
        .filter(|v| v.len() >= 2 && v[0] > 0.0 && v[1] > 0.0)
        .unwrap_or_else(|| vec![1.0, 1.0]);
    Vec3::new(spacing[1] as f32, spacing[0] as f32, slice as f32)
}

/// The voxel axes (columns along the row direction, rows along the column direction, slices
/// along the normal) in the patient's RAS.
fn anatomy(row: DVec3, column: DVec3) -> [Vec3; 3] {
    let to_ras = |d: DVec3| Vec3::new(-d.x as f32, -d.y as f32, d.z as f32);
    [to_ras(row), to_ras(column), to_ras(row.cross(column))]
}

/// The pixels of one image (all its frames) with the modality LUT applied.
fn decode(path: &Path, object: &DefaultDicomObject) -> Result<Vec<f32>, LoadError> {
    let pixels = object
        .decode_pixel_data()
        .map_err(|e| LoadError::new(path, format!("DICOM pixel data: {e}")))?;
    if pixels.samples_per_pixel() != 1 {
        return Err(LoadError::new(
            path,
            "DICOM colour images are not volumes (one sample per pixel is read)",
        ));
    }
    pixels
        .to_vec::<f32>()
        .map_err(|e| LoadError::new(path, format!("DICOM pixel data: {e}")))
}

/// Whether `file` carries the DICOM mark (read from its first 132 bytes).
fn has_dicom_mark(file: &Path) -> bool {
    use std::io::Read;
    let mut head = Vec::with_capacity(132);
    std::fs::File::open(file)
        .and_then(|f| f.take(132).read_to_end(&mut head))
        .is_ok_and(|_| dicom_mark(&head).is_some())
}

#[cfg(test)]
mod tests {
    use super::{check_element_lengths, open_checked};
    use std::path::Path;

    /// A preamble, the mark, a transfer syntax and then `elements`.
    fn dicom(syntax: &str, elements: &[u8]) -> Vec<u8> {
        let mut bytes = vec![0u8; 128];
        bytes.extend(b"DICM");
        let mut uid = syntax.as_bytes().to_vec();
        if uid.len() % 2 == 1 {
            uid.push(0);
        }
        bytes.extend([0x02, 0x00, 0x10, 0x00, b'U', b'I']);
        bytes.extend((uid.len() as u16).to_le_bytes());
        bytes.extend(uid);
        bytes.extend(elements);
        bytes
    }

    /// Found by the `dicom` fuzz target's 20-second runs in the test command: implicit-VR data
    /// sets of command-group elements (0000,xxxx), one with an undefined length; dicom-rs
    /// reserved gigabytes for a value. The command group is refused where it starts, and an
    /// undefined length on a plain value anywhere.
    #[test]
    fn an_undefined_length_on_a_plain_value_is_refused() {
        let input = include_bytes!("../../../../tests/data/dicom/fuzz-undefined-length.bin");
        let bytes = &input[input.iter().position(|&b| b == 0).unwrap() + 1..];
        let error = check_element_lengths(Path::new("u.dcm"), bytes, 128)
            .unwrap_err()
            .to_string();
        assert!(
            error.contains("u.dcm") && error.contains("(0000,0000) at byte 292: command-group elements"),
            "{error}"
        );
        // Rows (0028,0010), a US, of undefined length in an implicit-VR data set.
        let mut rows = vec![0x28, 0x00, 0x10, 0x00];
        rows.extend(u32::MAX.to_le_bytes());
        rows.extend([0u8; 8]);
        let error = check_element_lengths(Path::new("r.dcm"), &dicom("1.2.840.10008.1.2", &rows), 128)
            .unwrap_err()
            .to_string();
        assert!(
            error.contains("(0028,0010)") && error.contains("a US value of undefined length"),
            "{error}"
        );
    }

    /// Found by the `dicom` fuzz target's hour-long runs: under implicit VR an unknown tag of
    /// undefined length holding another element, not an item (3 GB); an explicit UN of undefined
    /// length, a sequence, once taken for fragments (3.8 GB).
    #[test]
    fn sequences_are_walked_as_dicom_rs_reads_them() {
        for (input, expected) in [
            (
                &include_bytes!("../../../../tests/data/dicom/fuzz-sequence-without-item.bin")[..],
                "opens with (FFFF,FFFF) at byte 560, not an item",
            ),
            (
                &include_bytes!("../../../../tests/data/dicom/fuzz-un-sequence.bin")[..],
                "(FA00,F401) at byte 1210 claims 195841 bytes",
            ),
        ] {
            let bytes = &input[input.iter().position(|&b| b == 0).unwrap() + 1..];
            let error = check_element_lengths(Path::new("s.dcm"), bytes, 128)
                .unwrap_err()
                .to_string();
            assert!(error.contains(expected), "{error}");
        }
    }

    /// Found by the `dicom` fuzz target: an OB of undefined length on (5FE0,0010), not the pixel
    /// data, which dicom-rs did not read as fragments (3.7 GB resident).
    #[test]
    fn encapsulated_data_outside_the_pixel_data_is_refused() {
        let input = include_bytes!("../../../../tests/data/dicom/fuzz-undefined-ob.bin");
        let bytes = &input[input.iter().position(|&b| b == 0).unwrap() + 1..];
        let error = check_element_lengths(Path::new("o.dcm"), bytes, 128)
            .unwrap_err()
            .to_string();
        assert!(
            error.contains("o.dcm")
                && error.contains("(5FE0,0010)")
                && error.contains("a OB value of undefined length"),
            "{error}"
        );
    }

    /// Found by the `dicom` fuzz target's hour-long run: encapsulated pixel data closed by a
    /// sequence delimiter of length 0xFF000000, which dicom-rs filled (4.2 GB resident, 21 s).
    #[test]
    fn a_delimiter_with_a_length_is_refused() {
        let input = include_bytes!("../../../../tests/data/dicom/fuzz-delimiter-length.bin");
        let bytes = &input[input.iter().position(|&b| b == 0).unwrap() + 1..];
        let error = check_element_lengths(Path::new("d.dcm"), bytes, 128)
            .unwrap_err()
            .to_string();
        assert!(
            error.contains("d.dcm") && error.contains("delimiter (FFFE,E0DD)") && error.contains("length 4278190080"),
            "{error}"
        );
        // An item delimiter's length alike; of length 0, as the standard has it, both pass.
        let mut item = vec![0x08, 0x00, 0x15, 0x11, b'S', b'Q', 0, 0, 0xFF, 0xFF, 0xFF, 0xFF];
        item.extend([0xFE, 0xFF, 0x00, 0xE0, 0xFF, 0xFF, 0xFF, 0xFF]);
        let closed = |item_end: u32| {
            let mut bytes = item.clone();
            bytes.extend([0xFE, 0xFF, 0x0D, 0xE0]);
            bytes.extend(item_end.to_le_bytes());
            bytes.extend([0xFE, 0xFF, 0xDD, 0xE0, 0, 0, 0, 0]);
            dicom("1.2.840.10008.1.2.1", &bytes)
        };
        assert!(check_element_lengths(Path::new("i.dcm"), &closed(16), 128)
            .unwrap_err()
            .to_string()
            .contains("(FFFE,E00D)"));
        assert!(check_element_lengths(Path::new("i.dcm"), &closed(0), 128).is_ok());
    }

    /// Found by the `dicom` fuzz target: a 1 KB file whose element claimed 4 GiB, which dicom-rs
    /// zero-filled before reading (4 GB of memory, seconds).
    #[test]
    fn an_element_longer_than_the_file_is_refused() {
        let explicit = "1.2.840.10008.1.2.1";
        // Pixel data (OB) claiming 4 GiB - 16 bytes.
        let mut pixels = vec![0xE0, 0x7F, 0x10, 0x00, b'O', b'B', 0, 0];
        pixels.extend(0xFFFF_FFF0u32.to_le_bytes());
        pixels.extend([0u8; 16]);
        let error = check_element_lengths(Path::new("bomb.dcm"), &dicom(explicit, &pixels), 128).unwrap_err();
        assert!(
            error.to_string().contains("bomb.dcm")
                && error
                    .to_string()
                    .contains("(7FE0,0010) at byte 160 claims 4294967280 bytes"),
            "{error}"
        );
        // An unknown VR (the fuzzer's file: bytes of 0xC0) has a 4-byte length, as UN.
        let mut unknown = vec![0xC0; 8];
        unknown.extend(0xC0C0_C0C0u32.to_le_bytes());
        assert!(check_element_lengths(Path::new("u.dcm"), &dicom(explicit, &unknown), 128).is_err());
        // Implicit VR: the same claim, read as a 4-byte length after the tag.
        let mut implicit = vec![0x10, 0x00, 0x10, 0x00];
        implicit.extend(0x7FFF_0000u32.to_le_bytes());
        assert!(check_element_lengths(Path::new("i.dcm"), &dicom("1.2.840.10008.1.2", &implicit), 128).is_err());
        // A sequence of undefined length holding an item that claims too much.
        let mut sequence = vec![0x08, 0x00, 0x15, 0x11, b'S', b'Q', 0, 0, 0xFF, 0xFF, 0xFF, 0xFF];
        sequence.extend([0xFE, 0xFF, 0x00, 0xE0]);
        sequence.extend(0x1000_0000u32.to_le_bytes());
        assert!(check_element_lengths(Path::new("s.dcm"), &dicom(explicit, &sequence), 128).is_err());
        // Found by the fuzz target's short run: an item-group tag that is neither an item nor
        // a delimiter, (FFFE,FFFF), whose 4-byte length dicom-rs allocated (3.9 GB).
        let mut odd_item = vec![0xFE, 0xFF, 0xFF, 0xFF];
        odd_item.extend(0xF7FF_FFFFu32.to_le_bytes());
        let error = check_element_lengths(Path::new("o.dcm"), &dicom(explicit, &odd_item), 128).unwrap_err();
        assert!(error.to_string().contains("(FFFE,FFFF)"), "{error}");
        // Explicit VR big endian: the data set's tags and lengths read in its byte order.
        let mut big = vec![0x00, 0x10, 0x00, 0x10, b'O', b'B', 0, 0];
        big.extend(0x7FFF_0000u32.to_be_bytes());
        let error = check_element_lengths(Path::new("b.dcm"), &dicom("1.2.840.10008.1.2.2", &big), 128).unwrap_err();
        assert!(
            error.to_string().contains("(0010,0010)") && error.to_string().contains("2147418112"),
            "{error}"
        );
        let mut big_name = vec![0x00, 0x10, 0x00, 0x10, b'P', b'N', 0, 4];
        big_name.extend(b"Doe^");
        check_element_lengths(Path::new("b.dcm"), &dicom("1.2.840.10008.1.2.2", &big_name), 128).unwrap();
        // Found by the fuzz target: an FD of 2 bytes, of which dicom-rs consumed none, read the
        // rest of the file two bytes off (a 1.3 GB claim from inside a string).
        let mut short_double = vec![0x28, 0x00, 0x02, 0x00, b'F', b'D', 2, 0, 1, 0];
        short_double.extend([0x28, 0x00, 0x04, 0x00, b'C', b'S', 2, 0, b'M', b'O']);
        let error = check_element_lengths(Path::new("f.dcm"), &dicom(explicit, &short_double), 128).unwrap_err();
        assert!(
            error
                .to_string()
                .contains("(0028,0002) at byte 160: a FD value of 2 bytes"),
            "{error}"
        );
        // Implicit VR: Rows (0028,0010) is US in the dictionary.
        let mut odd_rows = vec![0x28, 0x00, 0x10, 0x00, 3, 0, 0, 0, 1, 2, 3];
        odd_rows.extend([0x28, 0x00, 0x11, 0x00, 2, 0, 0, 0, 1, 0]);
        let error = check_element_lengths(Path::new("r.dcm"), &dicom("1.2.840.10008.1.2", &odd_rows), 128).unwrap_err();
        assert!(error.to_string().contains("a US value of 3 bytes"), "{error}");
        check_element_lengths(Path::new("r.dcm"), &dicom("1.2.840.10008.1.2", &odd_rows[11..]), 128).unwrap();
        // Found by the hour-long run: an explicit UN of undefined length is a sequence, its item
        // of undefined length holds elements to walk (here one claiming 3.8 GB).
        let mut un_sequence = vec![0xE0, 0x2A, 0x10, 0x00, b'U', b'N', 0, 0, 0xFF, 0xFF, 0xFF, 0xFF];
        un_sequence.extend([0xFE, 0xFF, 0x00, 0xE0, 0xFF, 0xFF, 0xFF, 0xFF]);
        un_sequence.extend([0x10, 0x00, 0x20, 0x00, b'O', b'B', 0, 0]);
        un_sequence.extend(0xE500_0000u32.to_le_bytes());
        un_sequence.extend([0; 8]);
        let error = check_element_lengths(Path::new("u.dcm"), &dicom(explicit, &un_sequence), 128).unwrap_err();
        assert!(
            error.to_string().contains("(0010,0020)") && error.to_string().contains("claims"),
            "{error}"
        );
        // A fragment of pixel data without a length.
        let mut open_fragment = vec![0xE0, 0x7F, 0x10, 0x00, b'O', b'B', 0, 0, 0xFF, 0xFF, 0xFF, 0xFF];
        open_fragment.extend([0xFE, 0xFF, 0x00, 0xE0, 0xFF, 0xFF, 0xFF, 0xFF, 0, 0, 0, 0]);
        let error = check_element_lengths(Path::new("f.dcm"), &dicom(explicit, &open_fragment), 128).unwrap_err();
        assert!(error.to_string().contains("has no length"), "{error}");
        // Found by the hour-long run: under implicit VR, an unknown tag of undefined length
        // (taken as a sequence) holding not an item but another element; dicom-rs read on into a
        // string of 3 GB. A 575-byte file.
        let mut not_item = vec![0xFF, 0x63, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF];
        not_item.extend([0xFF, 0xFF, 0xFF, 0xFF, 0x10, 0, 0, 0]);
        not_item.extend([0; 16]);
        let error = check_element_lengths(Path::new("n.dcm"), &dicom("1.2.840.10008.1.2", &not_item), 128).unwrap_err();
        assert!(
            error.to_string().contains("opens with (FFFF,FFFF)") && error.to_string().contains("not an item"),
            "{error}"
        );
        // Explicit VR: a defined-length sequence whose value is an element, not an item.
        let mut sequence_of_element = vec![0x08, 0x00, 0x15, 0x11, b'S', b'Q', 0, 0, 12, 0, 0, 0];
        sequence_of_element.extend([0x10, 0x00, 0x10, 0x00, b'P', b'N', 4, 0, b'D', b'o', b'e', b'^']);
        assert!(check_element_lengths(Path::new("q.dcm"), &dicom(explicit, &sequence_of_element), 128).is_err());
        // What a well-formed file holds passes: a short string, a sequence with an item and its
        // delimiters, encapsulated pixel data with an offset table and a fragment.
        let mut good = vec![0x10, 0x00, 0x10, 0x00, b'P', b'N', 4, 0];
        good.extend(b"Doe^");
        good.extend(&sequence[..12]);
        good.extend([0xFE, 0xFF, 0x00, 0xE0, 0xFF, 0xFF, 0xFF, 0xFF]);
        good.extend([0x08, 0x00, 0x50, 0x11, b'U', b'I', 2, 0, b'1', 0]);
        good.extend([0xFE, 0xFF, 0x0D, 0xE0, 0, 0, 0, 0, 0xFE, 0xFF, 0xDD, 0xE0, 0, 0, 0, 0]);
        good.extend([0xE0, 0x7F, 0x10, 0x00, b'O', b'B', 0, 0, 0xFF, 0xFF, 0xFF, 0xFF]);
        good.extend([0xFE, 0xFF, 0x00, 0xE0, 0, 0, 0, 0]);
        good.extend([0xFE, 0xFF, 0x00, 0xE0, 4, 0, 0, 0, 1, 2, 3, 4]);
        good.extend([0xFE, 0xFF, 0xDD, 0xE0, 0, 0, 0, 0]);
        check_element_lengths(Path::new("good.dcm"), &dicom(explicit, &good), 128).unwrap();
    }

    /// Found by the `dicom` fuzz target: a file written without the preamble (the mark at byte
    /// 0, which dicom-rs reads) escaped the walk, and a meta-group string claiming 2.4 GB was
    /// allocated by dicom-rs while reading the meta group.
    #[test]
    fn a_file_without_preamble_is_walked_too() {
        let mut stream = b"DICM".to_vec();
        stream.extend([0x02, 0x00, 0x00, 0x00, b'U', b'L', 4, 0]);
        stream.extend(100u32.to_le_bytes());
        // Media storage SOP class UID with an unknown VR: a 4-byte length, 0x9000_0000.
        stream.extend([0x02, 0x00, 0x02, 0x00, b'Z', b'Z', 0, 0]);
        stream.extend(0x9000_0000u32.to_le_bytes());
        stream.extend(b"1.2.3");
        let folder = tempfile::tempdir().unwrap();
        let file = folder.path().join("stream.dcm");
        std::fs::write(&file, &stream).unwrap();
        let error = open_checked(&file).unwrap_err().to_string();
        assert!(
            error.contains("stream.dcm") && error.contains("(0002,0002) at byte 16 claims 2415919104 bytes"),
            "{error}"
        );
        // Without any mark the file is refused by name.
        std::fs::write(&file, b"not dicom at all").unwrap();
        let error = open_checked(&file).unwrap_err().to_string();
        assert!(error.contains("no DICM mark"), "{error}");
    }
}
