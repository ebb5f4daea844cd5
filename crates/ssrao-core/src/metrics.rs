//! Error metrics between two AO images over covered pixels.

use crate::kernel::AoImage;

/// Error of an estimate against a reference.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ErrorMetrics {
    /// Mean absolute error.
    pub mae: f64,
    /// Root-mean-square error.
    pub rmse: f64,
    /// Mean signed error `estimate - reference` (negative: the estimate is too dark).
    pub bias: f64,
    /// Mean structural similarity (7x7 windows centred on covered pixels).
    pub ssim: f64,
    /// Number of pixels compared.
    pub pixels: usize,
}

/// Compares `estimate` with `reference` over pixels where `mask` is true.
///
/// # Panics
/// If the three inputs differ in size (a programming error, not an input error).
pub fn compare(estimate: &AoImage, reference: &AoImage, mask: &[bool]) -> ErrorMetrics {
    assert_eq!(estimate.data.len(), reference.data.len());
    assert_eq!(estimate.data.len(), mask.len());
    let (mut abs, mut sq, mut signed, mut n) = (0.0f64, 0.0f64, 0.0f64, 0usize);
    for ((&e, &r), &m) in estimate.data.iter().zip(&reference.data).zip(mask) {
        if m {
            let d = e as f64 - r as f64;
            abs += d.abs();
            sq += d * d;
            signed += d;
            n += 1;
        }
    }
    if n == 0 {
        return ErrorMetrics {
            ssim: 1.0,
            ..Default::default()
        };
    }
    let nf = n as f64;
    ErrorMetrics {
        mae: abs / nf,
        rmse: (sq / nf).sqrt(),
        bias: signed / nf,
        ssim: ssim(estimate, reference, mask),
        pixels: n,
    }
}

/// Mean SSIM (Wang et al. 2004, C1 = (0.01)^2, C2 = (0.03)^2 for a dynamic range of 1) over 7x7
/// windows of covered pixels, each window centred on a covered pixel.
pub fn ssim(a: &AoImage, b: &AoImage, mask: &[bool]) -> f64 {
    const C1: f64 = 0.0001;
    const C2: f64 = 0.0009;
    let (w, h) = (a.width as i64, a.height as i64);
    let (mut total, mut count) = (0.0f64, 0usize);
    for y in 0..h {
        for x in 0..w {
            if !mask[(y * w + x) as usize] {
                continue;
            }
            let (mut sa, mut sb, mut saa, mut sbb, mut sab, mut k) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0f64);
            for qy in (y - 3).max(0)..=(y + 3).min(h - 1) {
                for qx in (x - 3).max(0)..=(x + 3).min(w - 1) {
                    let q = (qy * w + qx) as usize;
                    if !mask[q] {
                        continue;
                    }
                    let (va, vb) = (a.data[q] as f64, b.data[q] as f64);
                    sa += va;
                    sb += vb;
                    saa += va * va;
                    sbb += vb * vb;
                    sab += va * vb;
                    k += 1.0;
                }
            }
            let (ma, mb) = (sa / k, sb / k);
            let va = (saa / k - ma * ma).max(0.0);
            let vb = (sbb / k - mb * mb).max(0.0);
            let cov = sab / k - ma * mb;
            total += ((2.0 * ma * mb + C1) * (2.0 * cov + C2)) / ((ma * ma + mb * mb + C1) * (va + vb + C2));
            count += 1;
        }
    }
    if count == 0 {
        1.0
    } else {
        total / count as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identical_images_are_perfect_and_offsets_are_measured() {
        let a = AoImage {
            width: 8,
            height: 8,
            data: (0..64).map(|i| (i as f32) / 64.0).collect(),
        };
        let mask = vec![true; 64];
        let m = compare(&a, &a, &mask);
        assert_eq!((m.mae, m.rmse, m.bias), (0.0, 0.0, 0.0));
        assert!((m.ssim - 1.0).abs() < 1e-12);
        let mut b = a.clone();
        b.data.iter_mut().for_each(|v| *v += 0.1);
        let m = compare(&b, &a, &mask);
        assert!((m.mae - 0.1).abs() < 1e-6 && (m.bias - 0.1).abs() < 1e-6 && (m.rmse - 0.1).abs() < 1e-6);
        assert!(m.ssim < 1.0);
    }
}
