//! Image comparison: PSNR against the peak of the reference, mean and max absolute error, and FLIP.

use anyhow::{bail, Result};
use serde::Serialize;

use crate::image_io::Image;

#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
pub struct Comparison {
    /// `10 log10(peak² / MSE)` with `peak` the largest channel value of the reference (B).
    pub psnr_db: f64,
    pub mae: f64,
    pub max_abs: f64,
    /// Mean FLIP error of the two images as vrsm's PNG output would display them (see [`flip_mean`]).
    pub flip_mean: f64,
}

fn check_sizes(a: &Image, b: &Image) -> Result<()> {
    if (a.width, a.height) != (b.width, b.height) {
        bail!("images differ in size: {}x{} vs {}x{}", a.width, a.height, b.width, b.height);
    }
    Ok(())
}

/// PSNR of `test` against `reference` with the reference's peak; `+∞` for identical images.
pub fn psnr(test: &Image, reference: &Image) -> Result<f64> {
    check_sizes(test, reference)?;
    let peak = reference.pixels.iter().map(|p| p.max_element() as f64).fold(0.0, f64::max);
    let mse =
        test.pixels.iter().zip(&reference.pixels).map(|(a, b)| (*a - *b).as_dvec3().length_squared()).sum::<f64>()
            / (3 * test.pixels.len()) as f64;
    Ok(if mse == 0.0 {
        f64::INFINITY
    } else if peak == 0.0 {
        f64::NEG_INFINITY
    } else {
        10.0 * (peak * peak / mse).log10()
    })
}

/// Mean FLIP error of the images tone-mapped at `exposure` exactly like PNG output (LDR FLIP on sRGB).
pub fn flip_mean(test: &Image, reference: &Image, exposure: f32) -> Result<f64> {
    check_sizes(test, reference)?;
    let to_flip = |img: &Image| nv_flip::FlipImageRgb8::with_data(img.width, img.height, &img.to_srgb8(exposure));
    let map = nv_flip::flip(to_flip(reference), to_flip(test), nv_flip::DEFAULT_PIXELS_PER_DEGREE);
    Ok(nv_flip::FlipPool::from_image(&map).mean() as f64)
}

/// All metrics of `a` (test) against `b` (reference).
pub fn compare(a: &Image, b: &Image, exposure: f32) -> Result<Comparison> {
    check_sizes(a, b)?;
    if a.pixels.iter().chain(&b.pixels).any(|p| !p.is_finite()) {
        bail!("an image contains non-finite values");
    }
    let diffs = a.pixels.iter().zip(&b.pixels).flat_map(|(x, y)| (*x - *y).abs().to_array());
    let (sum, max) = diffs.fold((0.0f64, 0.0f64), |(s, m), d| (s + d as f64, m.max(d as f64)));
    Ok(Comparison {
        psnr_db: psnr(a, b)?,
        mae: sum / (3 * a.pixels.len()) as f64,
        max_abs: max,
        flip_mean: flip_mean(a, b, exposure)?,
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
        let c = compare(&a, &b, 0.0).unwrap();
        assert!((c.psnr_db - 10.0 * 48f64.log10()).abs() < 1e-9);
        assert!((c.mae - 1.0 / 48.0).abs() < 1e-12);
        assert_eq!(c.max_abs, 1.0);
        assert!(c.flip_mean > 0.0 && c.flip_mean < 1.0);
        assert_eq!(compare(&b, &b, 0.0).unwrap().flip_mean, 0.0);
        assert!(compare(&a, &Image::new(2, 2, vec![Vec3::ZERO; 4]), 0.0).is_err());
    }
}
