//! Supersampled frames (`ssrao render --supersample N`): a frame rendered `N` times larger on
//! each side and reduced to the output size, for antialiased figures.

use crate::{AoImage, GBuffer};
use rayon::prelude::*;

/// The mean of each `factor` x `factor` block of a row-major image with `channels` floats per
/// pixel and `width` pixels per row; the width and height must be multiples of `factor`.
/// Averaging linear values is what a box-filtered camera sensor records.
pub fn box_downsample(data: &[f32], channels: usize, width: usize, factor: usize) -> Vec<f32> {
    let (factor, channels) = (factor.max(1), channels.max(1));
    let height = data.len() / (channels * width.max(1));
    debug_assert!(width.is_multiple_of(factor) && height.is_multiple_of(factor));
    let (out_width, out_height) = (width / factor, height / factor);
    let weight = 1.0 / (factor * factor) as f32;
    let mut out = vec![0.0f32; out_width * out_height * channels];
    out.par_chunks_mut((out_width * channels).max(1))
        .enumerate()
        .for_each(|(y, row)| {
            for fine_y in y * factor..(y + 1) * factor {
                let fine_row = &data[fine_y * width * channels..(fine_y + 1) * width * channels];
                for (x, pixel) in row.chunks_exact_mut(channels).enumerate() {
                    let block = &fine_row[x * factor * channels..(x + 1) * factor * channels];
                    for sample in block.chunks_exact(channels) {
                        for (sum, value) in pixel.iter_mut().zip(sample) {
                            *sum += value;
                        }
                    }
                }
            }
            row.iter_mut().for_each(|v| *v *= weight);
        });
    out
}

impl AoImage {
    /// [`box_downsample`] of the image.
    pub fn box_downsample(&self, factor: u32) -> AoImage {
        AoImage {
            width: self.width / factor.max(1),
            height: self.height / factor.max(1),
            data: box_downsample(&self.data, 1, self.width as usize, factor as usize),
        }
    }
}

impl GBuffer {
    /// One sample per `factor` x `factor` block: the one nearest the block's centre (its centre
    /// for odd factors, whose ray is the coarse pixel's). Depths, positions and normals do not
    /// average meaningfully across a silhouette, so the data passes of a supersampled frame take
    /// a sample instead.
    pub fn subsample(&self, factor: u32) -> GBuffer {
        let factor = factor.max(1);
        let (width, height) = (self.width / factor, self.height / factor);
        let centre = factor / 2;
        let indices: Vec<usize> = (0..height)
            .flat_map(|y| (0..width).map(move |x| self.index(x * factor + centre, y * factor + centre)))
            .collect();
        GBuffer {
            width,
            height,
            depth: indices.iter().map(|&i| self.depth[i]).collect(),
            position: self.position.as_ref().map(|p| indices.iter().map(|&i| p[i]).collect()),
            normal: indices.iter().map(|&i| self.normal[i]).collect(),
            albedo: indices.iter().map(|&i| self.albedo[i]).collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_downsample_averages_each_block() {
        // 4 x 2 image, two channels, factor 2: two output pixels.
        let data: Vec<f32> = (0..16).map(|v| v as f32).collect();
        let out = box_downsample(&data, 2, 4, 2);
        // Block 0: pixels (0,0) (1,0) (0,1) (1,1) = channel 0 values 0, 2, 8, 10.
        assert_eq!(out, vec![5.0, 6.0, 9.0, 10.0]);
        let ao = AoImage {
            width: 3,
            height: 3,
            data: vec![1.0, 1.0, 1.0, 1.0, 0.1, 1.0, 1.0, 1.0, 1.0],
        };
        let one = ao.box_downsample(3);
        assert_eq!((one.width, one.height), (1, 1));
        assert!((one.data[0] - 0.9).abs() < 1e-6);
    }

    #[test]
    fn subsample_takes_the_block_centres() {
        let mut gb = GBuffer::new(6, 3);
        for (i, d) in gb.depth.iter_mut().enumerate() {
            *d = i as f32;
        }
        let coarse = gb.subsample(3);
        assert_eq!((coarse.width, coarse.height), (2, 1));
        // Centres (1, 1) and (4, 1): indices 7 and 10.
        assert_eq!(coarse.depth, vec![7.0, 10.0]);
        assert_eq!(coarse.position.as_ref().map(Vec::len), Some(2));
    }
}
