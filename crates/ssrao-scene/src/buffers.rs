//! Images of depth and normals that another renderer, a depth camera or Python wrote, as `ssrao
//! ao` reads them: OpenEXR (channels by name), NumPy `.npy` (any integer or float dtype, C or
//! Fortran order, `(height, width[, channels])` or PyTorch's `(channels, height, width)`), PFM
//! and PNG. Every reader refuses, before allocating, what the file cannot hold: sizes past
//! [`MAX_BUFFER_SIDE`], shapes whose product overflows or exceeds the data, special files.

use crate::load::LoadError;
use std::io::Cursor;
use std::path::Path;

/// A decoded image, row 0 at the top.
#[derive(Clone, Debug, PartialEq)]
pub struct Channels {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// One row-major plane per channel asked for, in that order.
    pub planes: Vec<Vec<f32>>,
    /// Whether it came from a float file (EXR, NumPy, PFM: values as stored) rather than PNG
    /// (0..1).
    pub float: bool,
    /// For an integer image (PNG), the stored value that reads as 1 (255 or 65535).
    pub integer_max: f32,
}

fn has_extension(path: &Path, extension: &str) -> bool {
    path.extension().is_some_and(|e| e.eq_ignore_ascii_case(extension))
}

/// A float image read from a `.npy` or `.pfm` file: its size and its channels, each a plane of
/// `width * height` values, row 0 at the top.
struct FloatPlanes {
    width: usize,
    height: usize,
    planes: Vec<Vec<f32>>,
}

/// Refuses an NPY file whose header claims more bytes than the file holds: npyz allocates the
/// claimed length (up to 4 GiB in a version 2 file) before reading it.
fn check_npy_header_length(bytes: &[u8]) -> Result<(), String> {
    let (Some(&major), true) = (bytes.get(6), bytes.starts_with(b"\x93NUMPY")) else {
        return Ok(()); // npyz names what is wrong with the magic or the version
    };
    let (start, length) = match major {
        1 => (10, bytes.get(8..10).map(|b| u16::from_le_bytes([b[0], b[1]]) as usize)),
        _ => (
            12,
            bytes
                .get(8..12)
                .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize),
        ),
    };
    match length {
        Some(length) if length > bytes.len().saturating_sub(start) => Err(format!(
            "not a NumPy .npy file: its header claims {length} bytes and the file holds {}",
            bytes.len()
        )),
        Some(length) => {
            // npyz parses the header's Python literal recursively: thousands of nested brackets
            // took seconds (and deeper ones would overflow the stack). A real header nests two.
            let mut depth = 0usize;
            for &byte in &bytes[start..start + length] {
                match byte {
                    b'(' | b'[' | b'{' => depth += 1,
                    b')' | b']' | b'}' => depth = depth.saturating_sub(1),
                    _ => {}
                }
                if depth > MAX_NPY_NESTING {
                    return Err(format!(
                        "not a NumPy .npy file: its header nests brackets more than {MAX_NPY_NESTING} deep"
                    ));
                }
            }
            Ok(())
        }
        None => Ok(()),
    }
}

/// The deepest nesting of brackets an NPY header may have (`{'shape': (1, 2)}` has 2).
const MAX_NPY_NESTING: usize = 8;

/// A NumPy array of an image: `(height, width)`, `(height, width, channels)` or, where the last
/// axis is too long to be channels, `(channels, height, width)` (PyTorch's order); any integer
/// or float dtype (f16 too), C or Fortran order. Values are taken as they are (a uint16 depth in
/// millimetres is linear depth in millimetres).
fn read_npy(bytes: &[u8]) -> Result<FloatPlanes, String> {
    use npyz::{DType, TypeChar};
    // npyz multiplies the shape's lengths unchecked (a panic in a debug build, a wrapped product
    // in a release one, which the check below catches).
    check_npy_header_length(bytes)?;
    let file = crate::load::without_panics("npyz", || npyz::NpyFile::new(bytes))?
        .map_err(|e| format!("not a NumPy .npy file: {e}"))?;
    let shape: Vec<usize> = file.shape().iter().map(|&d| d as usize).collect();
    let fortran = file.order() == npyz::Order::Fortran;
    let DType::Plain(type_str) = file.dtype() else {
        return Err("the array has a structured dtype; expected numbers".into());
    };
    let (kind, size) = (type_str.type_char(), type_str.size_field());
    // The shape's product, checked against the data the file holds (a shape whose product wraps
    // in 64 bits once read a few values and indexed past them).
    let elements = shape.iter().try_fold(1usize, |n, &d| n.checked_mul(d));
    if elements
        .and_then(|n| n.checked_mul(size.max(1) as usize))
        .is_none_or(|needed| needed > bytes.len())
    {
        return Err(format!(
            "the array's shape {shape:?} needs more data than the file's {} bytes",
            bytes.len()
        ));
    }
    let values: Vec<f32> = match (kind, size) {
        (TypeChar::Float, 2) => file
            .into_vec::<npyz::half::f16>()
            .map(|v| v.into_iter().map(f32::from).collect()),
        (TypeChar::Float, 4) => file.into_vec::<f32>(),
        (TypeChar::Float, 8) => file
            .into_vec::<f64>()
            .map(|v| v.into_iter().map(|x| x as f32).collect()),
        (TypeChar::Uint, 1) => file.into_vec::<u8>().map(|v| v.into_iter().map(f32::from).collect()),
        (TypeChar::Uint, 2) => file.into_vec::<u16>().map(|v| v.into_iter().map(f32::from).collect()),
        (TypeChar::Uint, 4) => file
            .into_vec::<u32>()
            .map(|v| v.into_iter().map(|x| x as f32).collect()),
        (TypeChar::Int, 2) => file.into_vec::<i16>().map(|v| v.into_iter().map(f32::from).collect()),
        (TypeChar::Int, 4) => file
            .into_vec::<i32>()
            .map(|v| v.into_iter().map(|x| x as f32).collect()),
        _ => return Err(format!("unsupported dtype {type_str} (integers and floats are read)")),
    }
    .map_err(|e| format!("truncated or corrupt array data: {e}"))?;
    if Some(values.len()) != elements {
        return Err(format!(
            "the array holds {} values, not the {shape:?} of its shape",
            values.len()
        ));
    }
    // (height, width, channels) as axis lengths, and which axis each is.
    let (height, width, channels, axes) = match shape[..] {
        [h, w] => (h, w, 1, [0, 1, 2]),
        [h, w, c] if c <= 4 => (h, w, c, [0, 1, 2]),
        [c, h, w] if c <= 4 => (h, w, c, [1, 2, 0]),
        _ => {
            return Err(format!(
                "array of shape {shape:?}: expected (height, width), (height, width, channels) or \
                    (channels, height, width)"
            ))
        }
    };
    // Element strides of the stored axes (C order: the last fastest), then of y, x and channel.
    let lengths = [shape[0], shape[1], shape.get(2).copied().unwrap_or(1)];
    let mut strides = [0usize; 3];
    let mut stride = 1;
    for axis in if fortran { [0, 1, 2] } else { [2, 1, 0] } {
        strides[axis] = stride;
        stride *= lengths[axis];
    }
    let [y_stride, x_stride, c_stride] = axes.map(|axis| strides[axis]);
    let at = |y: usize, x: usize, c: usize| values[y * y_stride + x * x_stride + c * c_stride];
    let planes = (0..channels)
        .map(|c| {
            (0..height)
                .flat_map(|y| (0..width).map(move |x| (y, x)))
                .map(|(y, x)| at(y, x, c))
                .collect()
        })
        .collect();
    Ok(FloatPlanes { width, height, planes })
}

/// A Portable Float Map (`PF` colour, `Pf` grey; as PBRT and Mitsuba write): rows stored bottom
/// to top, byte order from the sign of the scale (negative: little-endian).
fn read_pfm(bytes: &[u8]) -> Result<FloatPlanes, String> {
    // Three whitespace-separated tokens after the magic, then one whitespace byte, then data.
    let mut tokens = Vec::new();
    let mut at = 0;
    while tokens.len() < 4 {
        while at < bytes.len() && bytes[at].is_ascii_whitespace() {
            at += 1;
        }
        let start = at;
        while at < bytes.len() && !bytes[at].is_ascii_whitespace() {
            at += 1;
        }
        if start == at {
            return Err("the PFM header ends early".into());
        }
        tokens.push(String::from_utf8_lossy(&bytes[start..at]).into_owned());
    }
    let data = &bytes[(at + 1).min(bytes.len())..];
    let channels = match tokens[0].as_str() {
        "PF" => 3,
        "Pf" => 1,
        other => return Err(format!("not a PFM file (magic '{other}', expected PF or Pf)")),
    };
    let number = |t: &str| t.parse::<usize>().ok().filter(|&n| n > 0 && n <= 1 << 16);
    let (Some(width), Some(height)) = (number(&tokens[1]), number(&tokens[2])) else {
        return Err(format!("bad PFM size '{} {}'", tokens[1], tokens[2]));
    };
    let scale: f32 = tokens[3]
        .parse()
        .ok()
        .filter(|s: &f32| s.is_finite() && *s != 0.0)
        .ok_or_else(|| format!("bad PFM scale '{}'", tokens[3]))?;
    let count = width * height * channels;
    if data.len() < count * 4 {
        return Err(format!(
            "truncated: {count} floats need {} bytes, found {}",
            count * 4,
            data.len()
        ));
    }
    let value = |i: usize| {
        let b = [data[4 * i], data[4 * i + 1], data[4 * i + 2], data[4 * i + 3]];
        if scale < 0.0 {
            f32::from_le_bytes(b)
        } else {
            f32::from_be_bytes(b)
        }
    };
    let planes = (0..channels)
        .map(|c| {
            (0..height)
                .flat_map(|y| (0..width).map(move |x| ((height - 1 - y) * width + x) * channels + c))
                .map(value)
                .collect()
        })
        .collect();
    Ok(FloatPlanes { width, height, planes })
}

/// The largest side of a buffer read (as the frames `ssrao render` makes).
pub const MAX_BUFFER_SIDE: usize = 16384;

/// Reads one channel per entry of `preferred` from `path`: in EXR files the channel with one of
/// the entry's names (a single entry falls back to the first channel), in NumPy and PFM files
/// the first channels in order, in PNG files the first one or three colour channels. Only a
/// regular file is read (a FIFO would block, a device such as /dev/zero never end).
pub fn read_channels(path: &Path, preferred: &[&[&str]]) -> Result<Channels, LoadError> {
    let bytes = crate::load::read_regular(path)?;
    decode_channels(path, &bytes, preferred)
}

/// The bytes an EXR chunk takes at least: its offset table entry (8) and its own header (a
/// scan line's y and size, 8; tiles and parts take more).
const EXR_MIN_CHUNK_BYTES: u64 = 16;

/// Refuses an EXR whose headers claim more chunks than the rest of the file can hold. The exr
/// crate allocates the whole image from the data window before it reads a chunk, so without this
/// an 854-byte file claiming 16384 rows made it allocate and zero gigabytes (a fuzzing finding).
/// The chunk count follows from the data window and the compression's rows per chunk, so the
/// image a file may claim grows with its size; what compression itself achieves is left to the
/// memory budget. `headers_end` is where the header reader stopped, at most one byte (a peek)
/// past the headers.
fn check_exr_chunk_table(bytes: &[u8], headers_end: u64, headers: &[exr::meta::header::Header]) -> Result<(), String> {
    let chunks: u64 = headers.iter().map(|header| header.chunk_count as u64).sum();
    let remaining = (bytes.len() as u64).saturating_sub(headers_end.saturating_sub(1));
    let needed = chunks.saturating_mul(EXR_MIN_CHUNK_BYTES);
    if needed > remaining {
        return Err(format!(
            "its headers claim {chunks} chunks of pixels, which take at least {needed} bytes, \
             but only {remaining} bytes follow them: the file is cut short or its data window is wrong"
        ));
    }
    Ok(())
}

/// The tile side any EXR may use whatever its image's size: sides up to the image's own are
/// always allowed, and small images keep the common 64- to 1024-pixel tiles.
const EXR_MAX_SMALL_TILE_SIDE: usize = 1024;

/// Refuses an EXR tile larger than both its image and [`EXR_MAX_SMALL_TILE_SIDE`]. The exr crate
/// allocates a whole tile's pixels before it reads one, so a 611-byte file of 24x16 pixels whose
/// tiles claimed 64x2,097,216 made it reserve 1.5 GB (a fuzzing finding). A tile beyond the
/// image holds nothing the image needs, so no real file is refused.
fn check_exr_tiles(headers: &[exr::meta::header::Header]) -> Result<(), String> {
    for header in headers {
        if let exr::meta::BlockDescription::Tiles(tiles) = &header.blocks {
            let (tile, image) = (tiles.tile_size, header.layer_size);
            let most = (
                image.width().max(EXR_MAX_SMALL_TILE_SIDE),
                image.height().max(EXR_MAX_SMALL_TILE_SIDE),
            );
            if tile.width() > most.0 || tile.height() > most.1 {
                return Err(format!(
                    "its tiles of {}x{} pixels are larger than its image of {}x{}: \
                     the tile description is wrong",
                    tile.width(),
                    tile.height(),
                    image.width(),
                    image.height()
                ));
            }
        }
    }
    Ok(())
}

/// [`read_channels`] of a file's contents already in memory; `path` names the file in errors and
/// gives its format by extension (`.exr`, `.npy`, `.pfm`; any other is an image the `image`
/// crate reads, by extension or else by its contents).
pub fn decode_channels(path: &Path, bytes: &[u8], preferred: &[&[&str]]) -> Result<Channels, LoadError> {
    let fail = |message: String| LoadError::new(path, message);
    if has_extension(path, "npy") || has_extension(path, "pfm") {
        let image = if has_extension(path, "npy") {
            read_npy(bytes)
        } else {
            read_pfm(bytes)
        }
        .map_err(fail)?;
        let planes = (0..preferred.len())
            .map(|k| {
                image.planes.get(k).cloned().ok_or_else(|| {
                    fail(format!(
                        "holds {} channels; {} are needed",
                        image.planes.len(),
                        preferred.len()
                    ))
                })
            })
            .collect::<Result<_, _>>()?;
        return Ok(Channels {
            width: image.width as u32,
            height: image.height as u32,
            planes,
            float: true,
            integer_max: 1.0,
        });
    }
    if has_extension(path, "exr") {
        // The exr crate allocates what the header claims: its size is checked first.
        let mut header_reader = Cursor::new(bytes);
        let meta =
            exr::meta::MetaData::read_from_buffered(&mut header_reader, false).map_err(|e| fail(e.to_string()))?;
        if let Some(header) = meta.headers.first() {
            let size = header.layer_size;
            if size.width().max(size.height()) > MAX_BUFFER_SIDE {
                return Err(fail(format!(
                    "an image of {}x{} pixels: buffers are read up to {MAX_BUFFER_SIDE} pixels a side",
                    size.width(),
                    size.height()
                )));
            }
            // Every channel is decoded (then copied to f32): a file of many channels at the
            // largest side would take more than the machine has.
            let channels = header.channels.list.len() as u64;
            let needed = size.area() as u64 * channels * 8;
            let budget = crate::load::default_memory_budget();
            if needed > budget {
                return Err(fail(format!(
                    "an image of {}x{} pixels and {channels} channels would need {:.1} GiB to decode, \
                     more than the {:.1} GiB allowed",
                    size.width(),
                    size.height(),
                    needed as f64 / (1u64 << 30) as f64,
                    budget as f64 / (1u64 << 30) as f64
                )));
            }
        }
        check_exr_tiles(&meta.headers).map_err(fail)?;
        check_exr_chunk_table(bytes, header_reader.position(), &meta.headers).map_err(fail)?;
        use exr::prelude::{ReadChannels as _, ReadLayers as _};
        let image = exr::prelude::read()
            .no_deep_data()
            .largest_resolution_level()
            .all_channels()
            .first_valid_layer()
            .all_attributes()
            .from_buffered(Cursor::new(bytes))
            .map_err(|e| fail(e.to_string()))?;
        let layer = &image.layer_data;
        let (width, height) = (layer.size.width(), layer.size.height());
        let channels = &layer.channel_data.list;
        // Exact names first, then names ending in `.candidate` (multi-pass files such as
        // Blender's: `ViewLayer.Depth.Z`), candidates in the order given.
        let lower: Vec<String> = channels
            .iter()
            .map(|c| c.name.to_string().to_ascii_lowercase())
            .collect();
        let mut planes = Vec::new();
        for names in preferred {
            let names: Vec<String> = names.iter().map(|n| n.to_ascii_lowercase()).collect();
            let position = |matches: &dyn Fn(&str, &str) -> bool| {
                names
                    .iter()
                    .find_map(|name| lower.iter().position(|channel| matches(channel, name)))
            };
            let found = position(&|channel, name| channel == name)
                .or_else(|| position(&|channel, name| channel.ends_with(&format!(".{name}"))))
                .or(if preferred.len() == 1 { Some(0) } else { None })
                .and_then(|index| channels.get(index));
            let channel = found.ok_or_else(|| {
                fail(format!(
                    "no channel named {} (channels: {})",
                    names.join(" or "),
                    channels
                        .iter()
                        .map(|c| c.name.to_string())
                        .collect::<Vec<_>>()
                        .join(", ")
                ))
            })?;
            planes.push(channel.sample_data.values_as_f32().collect());
        }
        return Ok(Channels {
            width: width as u32,
            height: height as u32,
            planes,
            float: true,
            integer_max: 1.0,
        });
    }
    // Grey images expand to three equal channels; one channel asked for is the first.
    let reader = match image::ImageFormat::from_path(path) {
        Ok(format) => image::ImageReader::with_format(Cursor::new(bytes), format),
        Err(_) => image::ImageReader::new(Cursor::new(bytes))
            .with_guessed_format()
            .map_err(|e| fail(e.to_string()))?,
    };
    let image = reader.decode().map_err(|e| fail(e.to_string()))?;
    let integer_max = match image.color().bytes_per_pixel() / image.color().channel_count() {
        1 => 255.0,
        2 => 65535.0,
        _ => 1.0,
    };
    let image = image.to_rgb32f();
    let planes = (0..preferred.len())
        .map(|k| image.pixels().map(|p| p.0[k]).collect())
        .collect();
    Ok(Channels {
        width: image.width(),
        height: image.height(),
        planes,
        float: false,
        integer_max,
    })
}

#[cfg(test)]
mod tests {
    use super::decode_channels;
    use std::path::Path;

    /// Found by the `buffers` fuzz target: a version 2 NPY header length of 2 GiB was allocated
    /// before it was read, and a header of thousands of nested brackets took seconds to parse.
    #[test]
    fn an_npy_header_longer_than_the_file_is_refused() {
        let mut npy = b"\x93NUMPY\x02\x00".to_vec();
        npy.extend(0x7fff_fffcu32.to_le_bytes());
        npy.extend(b"{'descr': '<f4', 'fortran_order': False, 'shape': (1, 1), }\n");
        let error = decode_channels(Path::new("depth.npy"), &npy, &[&["depth"]])
            .unwrap_err()
            .to_string();
        assert!(
            error.contains("depth.npy") && error.contains("header claims 2147483644 bytes"),
            "{error}"
        );
        let header = format!("{}\n", "(".repeat(5000));
        let mut nested = b"\x93NUMPY\x01\x00".to_vec();
        nested.extend((header.len() as u16).to_le_bytes());
        nested.extend(header.as_bytes());
        let error = decode_channels(Path::new("deep.npy"), &nested, &[&["depth"]])
            .unwrap_err()
            .to_string();
        assert!(
            error.contains("deep.npy") && error.contains("nests brackets"),
            "{error}"
        );
    }

    /// An uncompressed 4x4 depth EXR, written by the exr crate.
    fn small_exr() -> Vec<u8> {
        use exr::prelude::*;
        let channel = AnyChannel::new("Z", FlatSamples::F32(vec![2.0; 16]));
        let layer = Layer::new(
            (4, 4),
            LayerAttributes::default(),
            Encoding::UNCOMPRESSED,
            AnyChannels::sort(SmallVec::from_vec(vec![channel])),
        );
        let mut bytes = std::io::Cursor::new(Vec::new());
        Image::from_layer(layer).write().to_buffered(&mut bytes).unwrap();
        bytes.into_inner()
    }

    /// Found by the `buffers` fuzz target: an 854-byte EXR whose data window claimed thousands
    /// of rows made the exr crate allocate and zero the whole image (1.7 GB) before it found
    /// the pixels missing. The same file with its window widened is refused from its size.
    #[test]
    fn an_exr_claiming_more_chunks_than_it_holds_is_refused() {
        let bytes = small_exr();
        let read = decode_channels(Path::new("depth.exr"), &bytes, &[&["z"]]).unwrap();
        assert_eq!((read.width, read.height), (4, 4));
        assert_eq!(read.planes[0], vec![2.0; 16]);

        let window = b"dataWindow\0box2i\0";
        let at = bytes.windows(window.len()).position(|w| w == window).unwrap() + window.len() + 4;
        let mut widened = bytes.clone();
        // xMax, yMax of the box: 4000 x 12000 pixels, 12000 one-row chunks.
        widened[at + 8..at + 12].copy_from_slice(&3999i32.to_le_bytes());
        widened[at + 12..at + 16].copy_from_slice(&11999i32.to_le_bytes());
        let error = decode_channels(Path::new("depth.exr"), &widened, &[&["z"]])
            .unwrap_err()
            .to_string();
        assert!(
            error.contains("depth.exr") && error.contains("claim 12000 chunks"),
            "{error}"
        );
    }

    /// A fuzzed tiled EXR of 24x16 pixels whose tiles claimed 64x2,097,216 pixels: the exr
    /// crate reserved 1.5 GB for one tile before reading it.
    #[test]
    fn an_exr_whose_tiles_exceed_its_image_is_refused() {
        let bytes = include_bytes!("../../../tests/data/buffers/fuzz-tile-size.exr");
        let error = decode_channels(Path::new("tiles.exr"), bytes, &[&["R"]])
            .unwrap_err()
            .to_string();
        assert!(
            error.contains("tiles.exr") && error.contains("tiles of 64x2097216 pixels") && error.contains("24x16"),
            "{error}"
        );
    }
}
