//! TIFF stacks (microscopy z-stacks: ImageJ hyperstacks and OME-TIFF, as Fiji, tifffile and
//! microscope software write them) through the tiff crate: each page a slice. Of a hyperstack
//! with channels or time points, the first channel at the first time point is shown. Voxel
//! spacing from OME's `PhysicalSizeX/Y/Z`, else ImageJ's resolution tags and `spacing=`, else 1
//! (a plain multi-page file's resolution tags are dots per inch).

use super::volume::{volume_scene, VolumeOptions};
use super::LoadError;
use crate::Scene;
use glam::Vec3;
use std::path::Path;
use tiff::decoder::{Decoder, DecodingResult};
use tiff::tags::Tag;

/// Whether `bytes` start like a TIFF file (either byte order, classic or BigTIFF).
pub(super) fn is_tiff(bytes: &[u8]) -> bool {
    matches!(bytes.get(..4), Some(b"II*\0" | b"MM\0*" | b"II+\0" | b"MM\0+"))
}

/// The value of `key=` on a line of an ImageJ description.
fn imagej_value(description: &str, key: &str) -> Option<f64> {
    description
        .lines()
        .find_map(|line| line.strip_prefix(key)?.strip_prefix('=')?.trim().parse().ok())
}

/// The value of the XML attribute `name="..."` in an OME description.
fn ome_attribute<'a>(description: &'a str, name: &str) -> Option<&'a str> {
    let start = description.find(&format!(" {name}=\""))? + name.len() + 3;
    let end = description[start..].find('"')? + start;
    Some(&description[start..end])
}

/// The pages of channel 0 at time 0, in slice order, for a stack of `pages` pages described
/// by `description`.
fn slice_pages(description: &str, pages: usize) -> Vec<usize> {
    let count = |value: Option<f64>| value.filter(|v| *v >= 1.0).map(|v| v as usize);
    // Page z * stride for z below `size`, up to the last page the file holds: a description that
    // claims 1e12 slices walks only the file's pages.
    let every = |size: usize, stride: usize| -> Vec<usize> {
        (0..size)
            .map_while(|z| z.checked_mul(stride).filter(|&page| page < pages))
            .collect()
    };
    if description.contains("<OME") {
        let size = |axis: &str| {
            count(ome_attribute(description, &format!("Size{axis}")).and_then(|v| v.parse().ok())).unwrap_or(1)
        };
        let order = ome_attribute(description, "DimensionOrder").unwrap_or("XYZCT");
        // Strides of Z, C and T in page order, the letters after XY from fastest to slowest.
        let mut stride = 1usize;
        let (mut z_stride, mut z_size) = (1, pages);
        for axis in order.chars().skip(2) {
            let size = size(&axis.to_string());
            if axis == 'Z' {
                (z_stride, z_size) = (stride, size);
            }
            stride = stride.saturating_mul(size);
        }
        return every(z_size, z_stride);
    }
    if description.starts_with("ImageJ=") {
        // ImageJ stores hyperstacks channel fastest, then slices, then frames.
        let channels = count(imagej_value(description, "channels")).unwrap_or(1);
        let slices = count(imagej_value(description, "slices")).unwrap_or(pages / channels.max(1));
        return every(slices, channels);
    }
    (0..pages).collect()
}

/// Reads a TIFF stack as a volume.
pub(super) fn load_tiff(path: &Path, bytes: &[u8], options: &VolumeOptions) -> Result<Scene, LoadError> {
    let fail = |e: tiff::TiffError| LoadError::new(path, format!("TIFF: {e}"));
    let mut decoder = Decoder::new(std::io::Cursor::new(bytes)).map_err(fail)?;
    let description = decoder.get_tag_ascii_string(Tag::ImageDescription).unwrap_or_default();
    let (width, height) = decoder.dimensions().map_err(fail)?;
    // Pixels per unit, stored as a rational.
    let resolution = |decoder: &mut Decoder<_>, tag| {
        use tiff::decoder::ifd::Value;
        let value = match decoder.find_tag(tag).ok().flatten()? {
            Value::Rational(n, d) if d > 0 => n as f64 / d as f64,
            Value::Float(v) => v as f64,
            Value::Double(v) => v,
            _ => return None,
        };
        (value.is_finite() && value > 0.0).then_some(value)
    };
    let (x_resolution, y_resolution) = (
        resolution(&mut decoder, Tag::XResolution),
        resolution(&mut decoder, Tag::YResolution),
    );
    let mut pages: Vec<Vec<f32>> = Vec::new();
    loop {
        let (w, h) = decoder.dimensions().map_err(fail)?;
        if (w, h) != (width, height) {
            return Err(LoadError::new(
                path,
                format!(
                    "TIFF page {} is {w} x {h}, the first {width} x {height}: not a stack",
                    pages.len() + 1
                ),
            ));
        }
        let samples = match decoder.colortype().map_err(fail)? {
            tiff::ColorType::Gray(_) => 1,
            tiff::ColorType::GrayA(_) => 2,
            tiff::ColorType::RGB(_) => 3,
            tiff::ColorType::RGBA(_) => 4,
            other => return Err(LoadError::new(path, format!("TIFF colour type {other:?} is not read"))),
        };
        let values = to_f32(decoder.read_image().map_err(fail)?);
        let pixels = (width * height) as usize;
        if values.len() < pixels * samples {
            return Err(LoadError::new(
                path,
                format!("TIFF page {} is truncated", pages.len() + 1),
            ));
        }
        // Colour (or grey and alpha) to its first sample's intensity: microscopy colour stacks
        // hold one channel per colour, and the first is the one a single-channel view shows.
        pages.push(values.iter().step_by(samples).take(pixels).copied().collect());
        if !decoder.more_images() {
            break;
        }
        decoder.next_image().map_err(fail)?;
    }
    let slices = slice_pages(&description, pages.len());
    if slices.len() < 2 {
        return Err(LoadError::new(
            path,
            "the TIFF file holds one image: a volume needs a stack of slices",
        ));
    }
    let data: Vec<f32> = slices.iter().flat_map(|&p| pages[p].iter().copied()).collect();
    let ome = |axis: &str| {
        ome_attribute(&description, &format!("PhysicalSize{axis}"))
            .and_then(|v| v.parse::<f64>().ok())
            .filter(|v| v.is_finite() && *v > 0.0)
    };
    // ImageJ keeps pixels per its unit in the resolution tags; other writers keep dots per inch
    // there (72 or 300 for a plain multi-page file), which is no voxel size.
    let imagej = description.starts_with("ImageJ=");
    let per_unit = |resolution: Option<f64>| resolution.filter(|_| imagej).map(|r| 1.0 / r);
    let spacing = Vec3::new(
        ome("X").or(per_unit(x_resolution)).unwrap_or(1.0) as f32,
        ome("Y").or(per_unit(y_resolution)).unwrap_or(1.0) as f32,
        ome("Z")
            .or(imagej_value(&description, "spacing"))
            .filter(|s| *s > 0.0)
            .unwrap_or(1.0) as f32,
    );
    volume_scene(
        path,
        [width as usize, height as usize, slices.len()],
        spacing,
        data,
        None,
        options,
    )
}

fn to_f32(result: DecodingResult) -> Vec<f32> {
    match result {
        DecodingResult::U8(v) => v.into_iter().map(f32::from).collect(),
        DecodingResult::U16(v) => v.into_iter().map(f32::from).collect(),
        DecodingResult::U32(v) => v.into_iter().map(|x| x as f32).collect(),
        DecodingResult::U64(v) => v.into_iter().map(|x| x as f32).collect(),
        DecodingResult::F16(v) => v.into_iter().map(f32::from).collect(),
        DecodingResult::F32(v) => v,
        DecodingResult::F64(v) => v.into_iter().map(|x| x as f32).collect(),
        DecodingResult::I8(v) => v.into_iter().map(f32::from).collect(),
        DecodingResult::I16(v) => v.into_iter().map(f32::from).collect(),
        DecodingResult::I32(v) => v.into_iter().map(|x| x as f32).collect(),
        DecodingResult::I64(v) => v.into_iter().map(|x| x as f32).collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::slice_pages;

    #[test]
    fn a_description_that_claims_more_slices_than_pages_walks_the_pages_only() {
        // Once 1e12 iterations: a hang.
        assert_eq!(
            slice_pages("ImageJ=1.54f\nimages=4\nslices=1000000000000\n", 4),
            [0, 1, 2, 3]
        );
        assert_eq!(
            slice_pages("ImageJ=1.54f\nchannels=2\nslices=1000000000000\n", 5),
            [0, 2, 4]
        );
        let ome = |order: &str| {
            format!(
                r#"<OME><Image><Pixels DimensionOrder="{order}" SizeZ="1000000000000" SizeC="3" SizeT="1000000000000"/></Image></OME>"#
            )
        };
        assert_eq!(slice_pages(&ome("XYZCT"), 3), [0, 1, 2]);
        assert_eq!(slice_pages(&ome("XYCZT"), 7), [0, 3, 6]);
        assert_eq!(slice_pages(&ome("XYTCZ"), 7), [0]);
    }
}
