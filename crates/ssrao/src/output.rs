//! Image output. Every file is written to a temporary sibling and renamed into place only when
//! all outputs of a command succeeded, so a failed run leaves no partial file behind.

use std::fs;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

/// Set when a command writes its JSON to standard output: the human-readable report then goes
/// to standard error, so that `ssrao eval --json - | jq` reads JSON only.
static REPORT_ON_STDERR: AtomicBool = AtomicBool::new(false);

/// Set by `-v`: the commands print their full report (scene, camera, parameters, timings), not
/// only the files they write.
static VERBOSE: AtomicBool = AtomicBool::new(false);

/// Sends the [`report!`] and [`say!`] lines to standard error from now on (where `json` is `-`).
pub fn reserve_stdout_for(json: Option<&Path>) {
    if json.is_some_and(|path| path.as_os_str() == "-") {
        REPORT_ON_STDERR.store(true, Ordering::Relaxed);
    }
}

/// Turns the full report of [`report!`] on (`-v`) or off (the default).
pub fn set_verbose(verbose: bool) {
    VERBOSE.store(verbose, Ordering::Relaxed);
}

/// Whether `-v` was given.
pub fn verbose() -> bool {
    VERBOSE.load(Ordering::Relaxed)
}

/// Writes one line of the report: to standard output, or to standard error while standard
/// output carries JSON ([`reserve_stdout_for`]). A closed pipe (`ssrao render | head -1`) or
/// full disk loses the line, never the command's work, so the error is dropped where
/// `println!` would panic.
pub fn report_line(line: std::fmt::Arguments) {
    use std::io::Write as _;
    let _ = if REPORT_ON_STDERR.load(Ordering::Relaxed) {
        writeln!(std::io::stderr().lock(), "{line}")
    } else {
        writeln!(std::io::stdout().lock(), "{line}")
    };
}

/// A line of the full report, printed with `-v` only ([`report_line`]).
macro_rules! report {
    ($($arg:tt)*) => {
        if $crate::output::verbose() {
            $crate::output::report_line(format_args!($($arg)*))
        }
    };
}
pub(crate) use report;

/// A line printed whatever the verbosity: the files a command writes ([`report_line`]).
macro_rules! say {
    ($($arg:tt)*) => {
        $crate::output::report_line(format_args!($($arg)*))
    };
}
pub(crate) use say;

/// The line for a file a command wrote: a line of its own in the quiet default, indented under
/// the report with `-v`.
pub fn wrote(path: &Path) {
    let indent = if verbose() { "  " } else { "" };
    report_line(format_args!("{indent}wrote {}", path.display()));
}

/// A notice on standard error printed with `-v` only: what the command chose for itself (a
/// backend, a reduced resolution) that does not change what it was asked for. Warnings about
/// the input or the result use `eprintln!` and are always printed.
macro_rules! notice {
    ($($arg:tt)*) => {
        if $crate::output::verbose() {
            eprintln!($($arg)*)
        }
    };
}
pub(crate) use notice;

/// Why an image could not be written.
#[derive(Debug, thiserror::Error)]
pub enum WriteError {
    /// Creating or writing the file failed.
    #[error("cannot write {path}: {source}")]
    Io {
        /// Target path.
        path: PathBuf,
        /// Cause.
        source: std::io::Error,
    },
    /// The encoder failed.
    #[error("cannot encode {path}: {message}")]
    Encode {
        /// Target path.
        path: PathBuf,
        /// Cause.
        message: String,
    },
    /// The output path names something that is not a regular file, which renaming the new file
    /// over it would replace.
    #[error("will not write {path}: it is {kind}, not a regular file (ssrao writes regular files and new paths)")]
    NotRegular {
        /// Target path.
        path: PathBuf,
        /// What is there ("a symbolic link", "a directory", "a device", ...).
        kind: &'static str,
    },
    /// The output path names one of the command's inputs.
    #[error("will not write {path}: it is the input {input}")]
    IsInput {
        /// Target path.
        path: PathBuf,
        /// The input it names.
        input: PathBuf,
    },
    /// Two outputs of one command have the same path.
    #[error("will not write {path} twice: two outputs of this command have that name")]
    Twice {
        /// Target path.
        path: PathBuf,
    },
}

/// What stands at `path` when it is not a regular file (`None`: a regular file, or nothing).
fn not_regular(path: &Path) -> Option<&'static str> {
    let file_type = fs::symlink_metadata(path).ok()?.file_type();
    if file_type.is_file() {
        return None;
    }
    if file_type.is_symlink() {
        return Some("a symbolic link");
    }
    if file_type.is_dir() {
        return Some("a directory");
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if file_type.is_fifo() {
            return Some("a FIFO");
        }
        if file_type.is_socket() {
            return Some("a socket");
        }
        if file_type.is_block_device() || file_type.is_char_device() {
            return Some("a device");
        }
    }
    Some("not a regular file")
}

/// Checks, before a command does any work, that writing `outputs` destroys nothing but earlier
/// outputs: no output names an input (by any spelling or hard link), none is a symbolic link,
/// device, FIFO or directory, and no two are the same path. `-` (standard output) is skipped.
pub fn check_outputs(outputs: &[&Path], inputs: &[&Path]) -> Result<(), WriteError> {
    let outputs: Vec<&Path> = outputs.iter().copied().filter(|path| path.as_os_str() != "-").collect();
    for (i, &path) in outputs.iter().enumerate() {
        if let Some(kind) = not_regular(path) {
            return Err(WriteError::NotRegular {
                path: path.to_path_buf(),
                kind,
            });
        }
        if let Some(&input) = inputs
            .iter()
            .find(|input| same_file::is_same_file(path, input).unwrap_or(false))
        {
            return Err(WriteError::IsInput {
                path: path.to_path_buf(),
                input: input.to_path_buf(),
            });
        }
        let spelled = std::path::absolute(path).ok();
        let twice = outputs[..i]
            .iter()
            .any(|earlier| *earlier == path || (spelled.is_some() && std::path::absolute(earlier).ok() == spelled));
        if twice {
            return Err(WriteError::Twice {
                path: path.to_path_buf(),
            });
        }
    }
    Ok(())
}

/// Pixel data of one output image.
pub enum ImageData {
    /// One channel in [0, 1] (written as 8-bit grey, or a float EXR channel "Y").
    Grey(Vec<f32>),
    /// Linear RGB (8-bit output is sRGB-encoded; EXR keeps linear floats).
    Rgb(Vec<[f32; 3]>),
    /// Already display-ready RGB in [0, 1] (no transfer function applied), e.g. normals.
    DisplayRgb(Vec<[f32; 3]>),
    /// Linear RGB and straight (not premultiplied) alpha: 8-bit output is sRGB-encoded with the
    /// alpha as it is; EXR stores the colour premultiplied, as OpenEXR expects.
    Rgba(Vec<[f32; 4]>),
}

/// One image to write.
pub struct OutputImage {
    /// Final path.
    pub path: PathBuf,
    /// Width.
    pub width: u32,
    /// Height.
    pub height: u32,
    /// Data.
    pub data: ImageData,
}

/// The file format of the images a command writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FileFormat {
    /// 8-bit PNG: pictures (sRGB colour, depth and normals as grey and colour).
    Png,
    /// 32-bit float OpenEXR: the buffers themselves.
    Exr,
    /// NumPy `.npy` float32 arrays, `(height, width)` or `(height, width, channels)`, row 0 at the
    /// top: the buffers themselves, for Python.
    Npy,
}

impl FileFormat {
    /// The format of `path`: a `.png`, `.exr` or `.npy` name, or `--exr`; a name without an
    /// extension is PNG (EXR with `--exr`). Any other name, or `--exr` with a `.png` or `.npy`
    /// name, is refused with the reason, so that no file holds a format its name denies (a PNG
    /// named `figure.jpg` once was).
    pub fn of(path: &Path, exr: bool) -> Result<FileFormat, String> {
        let extension = path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase());
        let named = match extension.as_deref() {
            None => None,
            Some("png") => Some(FileFormat::Png),
            Some("exr") => Some(FileFormat::Exr),
            Some("npy") => Some(FileFormat::Npy),
            Some(other) => {
                return Err(format!(
                    "{}: ssrao writes .png (pictures), .exr and .npy (float buffers), not .{other}",
                    path.display()
                ))
            }
        };
        match (named, exr) {
            (Some(FileFormat::Exr), _) | (None, true) => Ok(FileFormat::Exr),
            (Some(format), true) => Err(format!(
                "{}: --exr writes OpenEXR, which a .{} name would deny (name it .exr)",
                path.display(),
                format.extension()
            )),
            (Some(format), false) => Ok(format),
            (None, false) => Ok(FileFormat::Png),
        }
    }

    /// Whether files of this format hold float data (linear depth, signed normals) rather than
    /// pictures of it.
    pub fn is_float(self) -> bool {
        self != FileFormat::Png
    }

    /// The file name extension.
    pub fn extension(self) -> &'static str {
        match self {
            FileFormat::Png => "png",
            FileFormat::Exr => "exr",
            FileFormat::Npy => "npy",
        }
    }
}

/// Writes `image` as a float32 `.npy` array to `tmp`: one channel as `(height, width)`, colour
/// as `(height, width, 3)`, colour and straight alpha as `(height, width, 4)`.
fn encode_npy(image: &OutputImage, tmp: &Path) -> Result<(), WriteError> {
    use npyz::WriterBuilder;
    let (h, w) = (image.height as u64, image.width as u64);
    let (shape, values): (Vec<u64>, Vec<f32>) = match &image.data {
        ImageData::Grey(v) => (vec![h, w], v.clone()),
        ImageData::Rgb(v) | ImageData::DisplayRgb(v) => (vec![h, w, 3], v.iter().flatten().copied().collect()),
        ImageData::Rgba(v) => (vec![h, w, 4], v.iter().flatten().copied().collect()),
    };
    let io = |source: std::io::Error| WriteError::Io {
        path: image.path.clone(),
        source,
    };
    let file = std::io::BufWriter::new(fs::File::create(tmp).map_err(io)?);
    let mut writer = npyz::WriteOptions::new()
        .default_dtype()
        .shape(&shape)
        .writer(file)
        .begin_nd()
        .map_err(io)?;
    writer.extend(values).map_err(io)?;
    writer.finish().map_err(io)
}

fn temp_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.tmp-{}", std::process::id()))
}

use rayon::prelude::*;

fn to_u8(v: f32) -> u8 {
    (v.clamp(0.0, 1.0) * 255.0 + 0.5) as u8
}

fn encode(image: &OutputImage, format: FileFormat, tmp: &Path) -> Result<(), WriteError> {
    let encode_err = |message: String| WriteError::Encode {
        path: image.path.clone(),
        message,
    };
    let (w, h) = (image.width as usize, image.height as usize);
    if format == FileFormat::Npy {
        encode_npy(image, tmp)
    } else if format == FileFormat::Exr {
        use exr::prelude::*;
        let result = match &image.data {
            ImageData::Grey(v) => {
                let channel = AnyChannel::new("Y", FlatSamples::F32(v.clone()));
                let layer = Layer::new(
                    (w, h),
                    LayerAttributes::default(),
                    Encoding::FAST_LOSSLESS,
                    AnyChannels::sort(SmallVec::from_vec(vec![channel])),
                );
                Image::from_layer(layer).write().to_file(tmp)
            }
            ImageData::Rgb(v) | ImageData::DisplayRgb(v) => write_rgb_file(tmp, w, h, |x, y| {
                let c = v[y * w + x];
                (c[0], c[1], c[2])
            }),
            ImageData::Rgba(v) => write_rgba_file(tmp, w, h, |x, y| {
                let c = v[y * w + x];
                (c[0] * c[3], c[1] * c[3], c[2] * c[3], c[3])
            }),
        };
        result.map_err(|e| match e {
            exr::error::Error::Io(source) => WriteError::Io {
                path: image.path.clone(),
                source,
            },
            other => encode_err(other.to_string()),
        })
    } else {
        let buffer = match &image.data {
            ImageData::Grey(v) => image::DynamicImage::ImageLuma8(
                image::GrayImage::from_raw(image.width, image.height, v.iter().map(|&x| to_u8(x)).collect())
                    .ok_or_else(|| encode_err("pixel count does not match the size".into()))?,
            ),
            ImageData::Rgb(v) => image::DynamicImage::ImageRgb8(
                image::RgbImage::from_raw(
                    image.width,
                    image.height,
                    // In parallel: the transfer function's `powf` is most of the encoding time.
                    v.par_iter()
                        .flat_map_iter(|c| c.map(|x| to_u8(ssrao_core::shading::linear_to_srgb(x))))
                        .collect(),
                )
                .ok_or_else(|| encode_err("pixel count does not match the size".into()))?,
            ),
            ImageData::DisplayRgb(v) => image::DynamicImage::ImageRgb8(
                image::RgbImage::from_raw(image.width, image.height, v.iter().flat_map(|c| c.map(to_u8)).collect())
                    .ok_or_else(|| encode_err("pixel count does not match the size".into()))?,
            ),
            ImageData::Rgba(v) => image::DynamicImage::ImageRgba8(
                image::RgbaImage::from_raw(
                    image.width,
                    image.height,
                    v.par_iter()
                        .flat_map_iter(|&[r, g, b, a]| {
                            [r, g, b]
                                .map(|x| to_u8(ssrao_core::shading::linear_to_srgb(x)))
                                .into_iter()
                                .chain([to_u8(a)])
                        })
                        .collect(),
                )
                .ok_or_else(|| encode_err("pixel count does not match the size".into()))?,
            ),
        };
        let file = fs::File::create(tmp).map_err(|source| WriteError::Io {
            path: image.path.clone(),
            source,
        })?;
        let mut writer = std::io::BufWriter::new(file);
        buffer
            .write_to(&mut writer, image::ImageFormat::Png)
            .map_err(|e| match e {
                image::ImageError::IoError(source) => WriteError::Io {
                    path: image.path.clone(),
                    source,
                },
                other => encode_err(other.to_string()),
            })?;
        use std::io::Write;
        writer.flush().map_err(|source| WriteError::Io {
            path: image.path.clone(),
            source,
        })
    }
}

/// Writes all images or none: each goes to a temporary sibling first; only when every one
/// succeeded are they renamed into place, and if a rename fails, the files renamed before it are
/// removed and the files they replaced put back. The targets are checked by [`check_outputs`]
/// first (no input, link, device or directory is replaced).
pub fn write_all(images: &[OutputImage], format: FileFormat) -> Result<(), WriteError> {
    let paths: Vec<&Path> = images.iter().map(|image| image.path.as_path()).collect();
    check_outputs(&paths, &[])?;
    let mut encoded: Vec<PathBuf> = Vec::new();
    let remove_all = |files: &[PathBuf]| {
        for file in files {
            let _ = fs::remove_file(file);
        }
    };
    for image in images {
        let tmp = temp_path(&image.path);
        if let Err(e) = encode(image, format, &tmp) {
            let _ = fs::remove_file(&tmp);
            remove_all(&encoded);
            return Err(e);
        }
        encoded.push(tmp);
    }
    let targets: Vec<PathBuf> = images.iter().map(|image| image.path.clone()).collect();
    put_in_place(&encoded, &targets)
}

/// Renames each of `files` onto its target, all or none: a target that exists is first moved
/// aside, and put back if a later rename fails.
fn put_in_place(files: &[PathBuf], targets: &[PathBuf]) -> Result<(), WriteError> {
    // (target, what it replaced: the moved-aside copy, if there was one)
    let mut placed: Vec<(&PathBuf, Option<PathBuf>)> = Vec::new();
    let undo = |placed: &[(&PathBuf, Option<PathBuf>)]| {
        for (target, aside) in placed.iter().rev() {
            let _ = fs::remove_file(target);
            if let Some(aside) = aside {
                let _ = fs::rename(aside, target);
            }
        }
    };
    for (i, (file, target)) in files.iter().zip(targets).enumerate() {
        let aside = target.exists().then(|| aside_path(target));
        let result = match &aside {
            Some(aside) => fs::rename(target, aside).and_then(|()| {
                fs::rename(file, target).inspect_err(|_| {
                    let _ = fs::rename(aside, target);
                })
            }),
            None => fs::rename(file, target),
        };
        if let Err(source) = result {
            undo(&placed);
            for file in &files[i..] {
                let _ = fs::remove_file(file);
            }
            return Err(WriteError::Io {
                path: target.clone(),
                source,
            });
        }
        placed.push((target, aside));
    }
    for (_, aside) in placed {
        if let Some(aside) = aside {
            let _ = fs::remove_file(aside);
        }
    }
    Ok(())
}

/// Where an existing target waits while the new files are put in place.
fn aside_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.old-{}", std::process::id()))
}

/// Writes `value` as pretty JSON to `path`, or to standard output when `path` is `-`. A file is
/// written to a temporary sibling and renamed, like the images, so a failure leaves nothing.
pub fn write_json(path: &Path, value: &serde_json::Value) -> Result<(), WriteError> {
    let text = serde_json::to_string_pretty(value).unwrap_or_default() + "\n";
    if path.as_os_str() == "-" {
        use std::io::Write as _;
        // A reader that stops early (`| head`) ends the output, not the command's work.
        let _ = std::io::stdout().lock().write_all(text.as_bytes());
        return Ok(());
    }
    write_bytes(path, text.as_bytes())?;
    report!("  wrote {}", path.display());
    Ok(())
}

/// Writes `bytes` to `path` whole or not at all: to a temporary sibling, then renamed into place
/// (the target checked by [`check_outputs`] first).
pub fn write_bytes(path: &Path, bytes: &[u8]) -> Result<(), WriteError> {
    check_outputs(&[path], &[])?;
    let tmp = temp_path(path);
    if let Err(source) = fs::write(&tmp, bytes).and_then(|()| fs::rename(&tmp, path)) {
        let _ = fs::remove_file(&tmp);
        return Err(WriteError::Io {
            path: path.to_path_buf(),
            source,
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_failed_rename_puts_back_what_the_earlier_ones_replaced() {
        let dir = tempfile::tempdir().unwrap();
        let path = |name: &str| dir.path().join(name);
        fs::write(path("a.png"), b"old a").unwrap();
        fs::write(path("new-a"), b"new a").unwrap();
        fs::write(path("new-b"), b"new b").unwrap();
        fs::write(path("new-c"), b"new c").unwrap();
        // The second target's folder does not exist, so its rename fails after the first's.
        let targets = [path("a.png"), path("missing/b.png"), path("c.png")];
        let error = put_in_place(&[path("new-a"), path("new-b"), path("new-c")], &targets).unwrap_err();
        assert!(error.to_string().contains("b.png"), "{error}");
        assert_eq!(fs::read(path("a.png")).unwrap(), b"old a");
        let mut left: Vec<String> = fs::read_dir(dir.path())
            .unwrap()
            .map(|entry| entry.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        left.sort();
        assert_eq!(left, ["a.png"], "only the old file is left");
    }

    #[test]
    fn renames_replace_every_target_when_all_succeed() {
        let dir = tempfile::tempdir().unwrap();
        let path = |name: &str| dir.path().join(name);
        fs::write(path("a.png"), b"old a").unwrap();
        fs::write(path("new-a"), b"new a").unwrap();
        fs::write(path("new-b"), b"new b").unwrap();
        put_in_place(&[path("new-a"), path("new-b")], &[path("a.png"), path("b.png")]).unwrap();
        assert_eq!(fs::read(path("a.png")).unwrap(), b"new a");
        assert_eq!(fs::read(path("b.png")).unwrap(), b"new b");
        assert_eq!(
            fs::read_dir(dir.path()).unwrap().count(),
            2,
            "no file set aside is left"
        );
    }
}
