//! Textures of materials: cut-out masks ([`AlphaMask`]: the alpha of an OBJ material's `map_d`
//! or `map_Kd`, or of a glTF `MASK` material's base colour texture) and colour textures
//! ([`ColorTexture`]: `map_Kd`, the base colour texture).

use crate::{AlphaMask, ColorTexture};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Most distinct masks a scene keeps: the GPU holds them as the layers of one texture array,
/// which every device has at least 256 of. Materials beyond are drawn opaque, on the CPU too.
pub const MAX_MASKS: usize = 256;

/// Most distinct colour textures a scene keeps (4 MB each on the GPU); meshes of materials
/// beyond keep their material colour, on the CPU too.
pub const MAX_TEXTURES: usize = 64;

/// The alpha cutoff of OBJ materials (MTL has none) and glTF's default.
pub const DEFAULT_CUTOFF: f32 = 0.5;

/// The masks and colour textures of one file, made by [`TextureCache::prefetch`] (each image
/// decoded once however many materials use it) and then looked up per mesh.
#[derive(Default)]
pub(super) struct TextureCache {
    masks: HashMap<(PathBuf, bool), Option<Arc<AlphaMask>>>,
    masks_kept: usize,
    colors: HashMap<PathBuf, Option<Arc<ColorTexture>>>,
    colors_kept: usize,
}

/// Where an image comes from.
pub(super) enum ImageSource<'a> {
    /// A file a material names.
    File(PathBuf),
    /// Image `index` of a glTF file.
    Gltf(usize, gltf::image::Source<'a>),
}

/// A mask to make of an image.
#[derive(Clone, Copy, PartialEq)]
pub(super) enum MaskRule {
    /// [`TextureCache::mask_file`]'s: the alpha, or with `luminance` the grey level.
    File { luminance: bool },
    /// [`TextureCache::gltf_mask`]'s: the alpha times `factor`, cut at `cutoff`.
    Gltf { factor: f32, cutoff: f32 },
}

/// What to make of one image: its colour texture and masks.
pub(super) struct ImageJob<'a> {
    pub source: ImageSource<'a>,
    pub color: bool,
    pub masks: Vec<MaskRule>,
}

impl<'a> ImageJob<'a> {
    /// Adds `job` to `jobs`, merged with the job of the same image if there is one.
    pub(super) fn merge_into(self, jobs: &mut Vec<ImageJob<'a>>) {
        let same = |other: &ImageJob| match (&self.source, &other.source) {
            (ImageSource::File(a), ImageSource::File(b)) => a == b,
            (ImageSource::Gltf(a, _), ImageSource::Gltf(b, _)) => a == b,
            _ => false,
        };
        match jobs.iter_mut().find(|other| same(other)) {
            Some(other) => {
                other.color |= self.color;
                for rule in self.masks {
                    if !other.masks.contains(&rule) {
                        other.masks.push(rule);
                    }
                }
            }
            None => jobs.push(self),
        }
    }
}

/// The mask of `image` by `rule`.
fn mask_of(image: &image::DynamicImage, rule: MaskRule) -> Option<AlphaMask> {
    let by_alpha = |cutoff: f32, factor: f32| {
        let rgba = image.to_rgba8();
        AlphaMask::from_alpha(rgba.width(), rgba.height(), cutoff, |x, y| {
            rgba.get_pixel(x, y)[3] as f32 / 255.0 * factor
        })
    };
    match rule {
        MaskRule::File { .. } if image.color().has_alpha() => by_alpha(DEFAULT_CUTOFF, 1.0),
        MaskRule::File { luminance: true } => {
            let grey = image.to_luma8();
            AlphaMask::from_alpha(grey.width(), grey.height(), DEFAULT_CUTOFF, |x, y| {
                grey.get_pixel(x, y)[0] as f32 / 255.0
            })
        }
        MaskRule::File { luminance: false } => None,
        // Without an alpha channel, alpha is 1: cut only where the factor is below the cutoff.
        MaskRule::Gltf { factor, cutoff } => by_alpha(cutoff, factor),
    }
}

/// `image` resampled to a [`ColorTexture`].
fn color_texture(image: &image::RgbImage) -> Option<ColorTexture> {
    if image.width() == 0 || image.height() == 0 {
        return None;
    }
    let size = ColorTexture::SIZE;
    // A triangle filter's support grows with the reduction: 59392 x 256 texels took seconds.
    // Box sampling first (linear in the texels) brings a side over twice the size down to it.
    let limit = 2 * size;
    let shrunk;
    let image = if image.width() > limit || image.height() > limit {
        shrunk = image::imageops::thumbnail(image, image.width().min(limit), image.height().min(limit));
        &shrunk
    } else {
        image
    };
    let resized = image::imageops::resize(image, size, size, image::imageops::FilterType::Triangle);
    Some(ColorTexture {
        size,
        texels: resized.pixels().map(|p| [p[0], p[1], p[2], 255]).collect(),
    })
}

impl TextureCache {
    /// The colour texture [`TextureCache::prefetch`] made of the image file at `path` (`None`
    /// where it is missing or not an image, or [`MAX_TEXTURES`] were kept).
    pub(super) fn color_file(&self, path: &Path) -> Option<Arc<ColorTexture>> {
        self.colors.get(path).cloned().flatten()
    }

    /// The colour texture made of glTF image `index`.
    pub(super) fn gltf_color(&self, index: usize) -> Option<Arc<ColorTexture>> {
        self.colors.get(&gltf_color_key(index)).cloned().flatten()
    }

    /// The mask made of the image file at `path` by [`MaskRule::File`] (`None` also where it
    /// has no texel below the cutoff, or [`MAX_MASKS`] were kept).
    pub(super) fn mask_file(&self, path: &Path, luminance: bool) -> Option<Arc<AlphaMask>> {
        self.masks.get(&(path.to_path_buf(), luminance)).cloned().flatten()
    }

    /// The mask made of glTF image `index` by [`MaskRule::Gltf`].
    pub(super) fn gltf_mask(&self, index: usize, factor: f32, cutoff: f32) -> Option<Arc<AlphaMask>> {
        self.masks.get(&gltf_mask_key(index, factor, cutoff)).cloned().flatten()
    }

    /// Makes what `jobs` ask for, the images decoded and resampled in parallel (a scene's
    /// textures are most of its loading time), and keeps it in the order of `jobs` (the order
    /// the loader meets the materials in), so the caps fall on the same materials every time.
    /// `buffers` and `base` are a glTF file's, for its images.
    pub(super) fn prefetch(&mut self, jobs: Vec<ImageJob>, buffers: &[gltf::buffer::Data], base: &Path) {
        use rayon::prelude::*;
        type Made = (Option<Option<ColorTexture>>, Vec<Option<AlphaMask>>);
        let made: Vec<Made> = jobs
            .par_iter()
            .map(|job| {
                let image = match &job.source {
                    ImageSource::File(path) => decode_file(path),
                    ImageSource::Gltf(_, source) => gltf::image::Data::from_source(source.clone(), Some(base), buffers)
                        .ok()
                        .and_then(|data| gltf_image(&data)),
                };
                let color = job
                    .color
                    .then(|| image.as_ref().and_then(|image| color_texture(&image.to_rgb8())));
                let masks = job
                    .masks
                    .iter()
                    .map(|&rule| image.as_ref().and_then(|image| mask_of(image, rule)))
                    .collect();
                (color, masks)
            })
            .collect();
        for (job, (color, masks)) in jobs.iter().zip(made) {
            if let Some(texture) = color {
                let key = match &job.source {
                    ImageSource::File(path) => path.clone(),
                    ImageSource::Gltf(index, _) => gltf_color_key(*index),
                };
                if !self.colors.contains_key(&key) {
                    let texture = texture.filter(|_| self.colors_kept < MAX_TEXTURES).map(Arc::new);
                    self.colors_kept += usize::from(texture.is_some());
                    self.colors.insert(key, texture);
                }
            }
            for (&rule, mask) in job.masks.iter().zip(masks) {
                let key = match (&job.source, rule) {
                    (ImageSource::File(path), MaskRule::File { luminance }) => (path.clone(), luminance),
                    (ImageSource::Gltf(index, _), MaskRule::Gltf { factor, cutoff }) => {
                        gltf_mask_key(*index, factor, cutoff)
                    }
                    _ => continue,
                };
                if !self.masks.contains_key(&key) {
                    let mask = mask.filter(|_| self.masks_kept < MAX_MASKS).map(Arc::new);
                    self.masks_kept += usize::from(mask.is_some());
                    self.masks.insert(key, mask);
                }
            }
        }
    }
}

/// The image file at `path`, decoded (its format from its content); `None` where it is missing
/// or not an image ssrao reads.
fn decode_file(path: &Path) -> Option<image::DynamicImage> {
    image::ImageReader::open(path)
        .ok()?
        .with_guessed_format()
        .ok()?
        .decode()
        .ok()
}

/// A decoded glTF image as the image crate's, whatever its channels.
fn gltf_image(image: &gltf::image::Data) -> Option<image::DynamicImage> {
    use gltf::image::Format;
    use image::{DynamicImage, ImageBuffer};
    let (width, height, bytes) = (image.width, image.height, &image.pixels);
    let wide = || -> Vec<u16> {
        bytes
            .chunks_exact(2)
            .map(|b| u16::from_le_bytes([b[0], b[1]]))
            .collect()
    };
    let float = || -> Vec<f32> {
        bytes
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect()
    };
    Some(match image.format {
        Format::R8 => DynamicImage::ImageLuma8(ImageBuffer::from_raw(width, height, bytes.to_vec())?),
        Format::R8G8 => DynamicImage::ImageLumaA8(ImageBuffer::from_raw(width, height, bytes.to_vec())?),
        Format::R8G8B8 => DynamicImage::ImageRgb8(ImageBuffer::from_raw(width, height, bytes.to_vec())?),
        Format::R8G8B8A8 => DynamicImage::ImageRgba8(ImageBuffer::from_raw(width, height, bytes.to_vec())?),
        Format::R16 => DynamicImage::ImageLuma16(ImageBuffer::from_raw(width, height, wide())?),
        Format::R16G16 => DynamicImage::ImageLumaA16(ImageBuffer::from_raw(width, height, wide())?),
        Format::R16G16B16 => DynamicImage::ImageRgb16(ImageBuffer::from_raw(width, height, wide())?),
        Format::R16G16B16A16 => DynamicImage::ImageRgba16(ImageBuffer::from_raw(width, height, wide())?),
        Format::R32G32B32FLOAT => DynamicImage::ImageRgb32F(ImageBuffer::from_raw(width, height, float())?),
        Format::R32G32B32A32FLOAT => DynamicImage::ImageRgba32F(ImageBuffer::from_raw(width, height, float())?),
    })
}

fn gltf_color_key(index: usize) -> PathBuf {
    PathBuf::from(format!("#gltf-image-{index}"))
}

fn gltf_mask_key(index: usize, factor: f32, cutoff: f32) -> (PathBuf, bool) {
    (PathBuf::from(format!("#gltf-image-{index}-{factor}-{cutoff}")), false)
}

/// The file a material of `referrer` names, relative to its folder, where `references` allows
/// it (an error where it does not): Windows separators as some exporters write them, and the last
/// word where the line starts with options (`map_d -clamp on leaf.png`). `None` where no such
/// file exists.
pub(super) fn texture_path(
    referrer: &Path,
    name: &str,
    references: crate::load::References,
) -> Result<Option<PathBuf>, String> {
    let name = name.trim().replace('\\', "/");
    let last = name.split_whitespace().last().unwrap_or("");
    for candidate in [name.as_str(), last] {
        if candidate.is_empty() {
            continue;
        }
        let file = crate::load::referenced_file(referrer, Path::new(candidate), references)?;
        if file.is_file() {
            return Ok(Some(file));
        }
    }
    Ok(None)
}

#[cfg(test)]
mod tests {
    use super::color_texture;
    use crate::ColorTexture;

    /// A texture far wider than the colour texture (the fuzzer's was 59392 x 256, which a
    /// triangle filter took seconds over) is box-sampled first: the horizontal ramp it holds comes
    /// out where it was, column by column, and the vertical one too.
    #[test]
    fn a_very_wide_texture_keeps_its_ramps() {
        let (width, height) = (9000u32, 40u32);
        let image = image::RgbImage::from_fn(width, height, |x, y| {
            image::Rgb([(x * 255 / (width - 1)) as u8, (y * 255 / (height - 1)) as u8, 0])
        });
        let texture = color_texture(&image).unwrap();
        let size = ColorTexture::SIZE as usize;
        for column in [0, size / 4, size / 2, size - 1] {
            let expected = (column as f32 + 0.5) / size as f32 * 255.0;
            let red = texture.texels[size / 2 * size + column][0] as f32;
            assert!((red - expected).abs() < 4.0, "column {column}: {red} vs {expected}");
        }
        for row in [size / 4, size / 2, 3 * size / 4] {
            let expected = (row as f32 + 0.5) / size as f32 * 255.0;
            let green = texture.texels[row * size + size / 2][1] as f32;
            assert!((green - expected).abs() < 8.0, "row {row}: {green} vs {expected}");
        }
    }
}
