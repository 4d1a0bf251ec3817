//! Image error metrics that need no C++: PSNR against a robust peak of the reference (and against its
//! true peak, under its own name), mean and maximum absolute error, and the relative errors `rel_mean` and
//! `rel_p99`. The true peak of an in-scatter image is the glow around the light, a few pixels hundreds of
//! times brighter than the shafts, so PSNR against it, and a percentile over the pixels above a fraction of
//! it, are decided by those few pixels. The robust peak and a floor relative to the mean are not
//! (docs/bench.md, "Error metrics"). (FLIP, which compiles NVIDIA's C++, lives in the `vrsm` command.)

use anyhow::{bail, Result};
use serde::Serialize;

use crate::image_io::Image;

/// Errors of a test image against a reference image (B).
#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
pub struct ImageErrors {
    /// `10 log10(peak² / MSE)` with `peak` the [`ROBUST_PEAK_QUANTILE`] quantile of the reference's
    /// per-pixel largest channel ([`robust_peak`]).
    pub psnr_db: f64,
    /// `10 log10(peak² / MSE)` with `peak` the largest channel value of the reference (decided by the
    /// glow at the light).
    pub psnr_peak_db: f64,
    /// Mean absolute error per channel.
    pub mae: f64,
    pub max_abs: f64,
    /// `mean |a − b| / mean b` over all pixels and channels.
    pub rel_mean: f64,
    /// The 99th percentile of the per-pixel relative error `Σ_c |a − b| / Σ_c b`, over the pixels whose
    /// reference (channel sum) is above [`REL_P99_FLOOR`] of its mean: the pixels that carry the image.
    pub rel_p99: f64,
}

/// Pixels darker than this fraction of the reference's mean (channel sum) are left out of `rel_p99`: their
/// relative error is large and means nothing, as they carry no visible light.
pub const REL_P99_FLOOR: f64 = 0.01;

/// The quantile of the reference's per-pixel largest channel taken as the peak of [`ImageErrors::psnr_db`]:
/// at 1080p it leaves out the brightest 2 074 pixels, about the size of the glow at the light.
pub const ROBUST_PEAK_QUANTILE: f64 = 0.999;

pub fn check_sizes(a: &Image, b: &Image) -> Result<()> {
    if (a.width, a.height) != (b.width, b.height) {
        bail!("images differ in size: {}x{} vs {}x{}", a.width, a.height, b.width, b.height);
    }
    Ok(())
}

/// PSNR of `test` against `reference` with the reference's [`robust_peak`]; `+∞` for identical images.
pub fn psnr(test: &Image, reference: &Image) -> Result<f64> {
    check_sizes(test, reference)?;
    Ok(psnr_with_peak(test, reference, robust_peak(reference)))
}

/// PSNR of `test` against `reference` with the reference's largest channel value as the peak.
pub fn psnr_peak(test: &Image, reference: &Image) -> Result<f64> {
    check_sizes(test, reference)?;
    let peak = reference.pixels.iter().map(|p| p.max_element() as f64).fold(0.0, f64::max);
    Ok(psnr_with_peak(test, reference, peak))
}

/// The [`ROBUST_PEAK_QUANTILE`] quantile of the per-pixel largest channel of `image`, or its largest
/// channel where that quantile is 0 (an image lit in fewer pixels than the quantile leaves out).
pub fn robust_peak(image: &Image) -> f64 {
    let mut values: Vec<f64> = image.pixels.iter().map(|p| p.max_element() as f64).collect();
    if values.is_empty() {
        return 0.0;
    }
    values.sort_by(f64::total_cmp);
    let rank = ((values.len() as f64 * ROBUST_PEAK_QUANTILE).ceil() as usize).clamp(1, values.len()) - 1;
    if values[rank] > 0.0 {
        values[rank]
    } else {
        values[values.len() - 1]
    }
}

fn psnr_with_peak(test: &Image, reference: &Image, peak: f64) -> f64 {
    let mse =
        test.pixels.iter().zip(&reference.pixels).map(|(a, b)| (*a - *b).as_dvec3().length_squared()).sum::<f64>()
            / (3 * test.pixels.len()) as f64;
    if mse == 0.0 {
        f64::INFINITY
    } else if peak == 0.0 {
        f64::NEG_INFINITY
    } else {
        10.0 * (peak * peak / mse).log10()
    }
}

/// `mean |a − b| / mean b`; 0 for identical images, `+∞` against an all-black reference.
pub fn rel_mean(test: &Image, reference: &Image) -> Result<f64> {
    check_sizes(test, reference)?;
    let (mut diff, mut sum) = (0.0f64, 0.0f64);
    for (a, b) in test.pixels.iter().zip(&reference.pixels) {
        diff += (*a - *b).abs().as_dvec3().element_sum();
        sum += b.as_dvec3().element_sum();
    }
    Ok(if diff == 0.0 {
        0.0
    } else if sum == 0.0 {
        f64::INFINITY
    } else {
        diff / sum
    })
}

/// The 99th percentile of the per-pixel relative error over the pixels that carry the reference (see
/// [`ImageErrors::rel_p99`]); 0 when no pixel is bright enough.
pub fn rel_p99(test: &Image, reference: &Image) -> Result<f64> {
    check_sizes(test, reference)?;
    let n = reference.pixels.len().max(1) as f64;
    let mean = reference.pixels.iter().map(|p| p.as_dvec3().element_sum()).sum::<f64>() / n;
    let floor = REL_P99_FLOOR * mean;
    let mut errors: Vec<f64> = test
        .pixels
        .iter()
        .zip(&reference.pixels)
        .filter_map(|(a, b)| {
            let sum = b.as_dvec3().element_sum();
            (sum > floor && sum > 0.0).then(|| (*a - *b).abs().as_dvec3().element_sum() / sum)
        })
        .collect();
    if errors.is_empty() {
        return Ok(0.0);
    }
    errors.sort_by(f64::total_cmp);
    let rank = ((errors.len() as f64 * 0.99).ceil() as usize).clamp(1, errors.len()) - 1;
    Ok(errors[rank])
}

/// All of [`ImageErrors`] of `a` (test) against `b` (reference).
pub fn image_errors(a: &Image, b: &Image) -> Result<ImageErrors> {
    check_sizes(a, b)?;
    if a.pixels.iter().chain(&b.pixels).any(|p| !p.is_finite()) {
        bail!("an image contains non-finite values");
    }
    let diffs = a.pixels.iter().zip(&b.pixels).flat_map(|(x, y)| (*x - *y).abs().to_array());
    let (sum, max) = diffs.fold((0.0f64, 0.0f64), |(s, m), d| (s + d as f64, m.max(d as f64)));
    Ok(ImageErrors {
        psnr_db: psnr(a, b)?,
        psnr_peak_db: psnr_peak(a, b)?,
        mae: sum / (3 * a.pixels.len()) as f64,
        max_abs: max,
        rel_mean: rel_mean(a, b)?,
        rel_p99: rel_p99(a, b)?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    #[test]
    fn metrics_of_known_images() {
        let b = Image::new(4, 4, vec![Vec3::splat(1.0); 16]);
        let mut a = b.clone();
        assert_eq!(psnr(&a, &b).unwrap(), f64::INFINITY);
        a.pixels[0] = Vec3::new(0.0, 1.0, 1.0); // one channel off by 1: MSE = 1/48
        let c = image_errors(&a, &b).unwrap();
        assert!((c.psnr_db - 10.0 * 48f64.log10()).abs() < 1e-9);
        assert!((c.psnr_peak_db - 10.0 * 48f64.log10()).abs() < 1e-9);
        assert!((c.mae - 1.0 / 48.0).abs() < 1e-12);
        assert_eq!(c.max_abs, 1.0);
        assert!((c.rel_mean - 1.0 / 48.0).abs() < 1e-12);
        // One pixel of 16 is off by a third; the 99th percentile is that pixel.
        assert!((c.rel_p99 - 1.0 / 3.0).abs() < 1e-12);
        assert_eq!(image_errors(&b, &b).unwrap().rel_p99, 0.0);
        assert!(image_errors(&a, &Image::new(2, 2, vec![Vec3::ZERO; 4])).is_err());
    }

    #[test]
    fn a_glow_decides_neither_psnr_nor_rel_p99() {
        // 10 000 pixels at 1 with one glow pixel at 1e4: the true peak is the glow, the robust one is not.
        let mut b = Image::new(100, 100, vec![Vec3::splat(1.0); 10_000]);
        b.pixels[0] = Vec3::splat(1e4);
        assert_eq!(robust_peak(&b), 1.0);
        let mut a = b.clone();
        for p in a.pixels.iter_mut().skip(1).step_by(2) {
            *p = Vec3::splat(1.01); // 1 % too bright in half the pixels: MSE = 0.5e-4
        }
        let e = image_errors(&a, &b).unwrap();
        assert!((e.psnr_db - 10.0 * (1.0 / 0.5e-4f64).log10()).abs() < 1e-3, "{}", e.psnr_db);
        assert!((e.psnr_peak_db - e.psnr_db - 80.0).abs() < 1e-6, "{}", e.psnr_peak_db);
        // The mean channel sum is 6, so the floor (0.06) keeps every pixel, and their 99th percentile is 1 %;
        // a floor at 1 % of the peak (300) would have kept the glow alone, which is exact.
        assert!((e.rel_p99 - 0.01).abs() < 1e-6, "{}", e.rel_p99);
    }

    #[test]
    fn rel_p99_ignores_pixels_below_the_floor() {
        // A dark pixel with a large relative error does not count; the bright ones are exact.
        let mut b = Image::new(10, 10, vec![Vec3::splat(1.0); 100]);
        b.pixels[0] = Vec3::splat(1e-3);
        let mut a = b.clone();
        a.pixels[0] = Vec3::splat(1e-2);
        assert_eq!(rel_p99(&a, &b).unwrap(), 0.0);
        assert!(rel_mean(&a, &b).unwrap() > 0.0);
    }
}
