//! Image comparison for `vrsm compare` and the bench: the library's error metrics plus FLIP (NVIDIA's
//! perceptual metric, compiled from C++, which is why it lives in the command and not in the library).

use anyhow::Result;
use serde::Serialize;

use vrsm::image_io::Image;
use vrsm::metrics::{check_sizes, image_errors};

#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
pub struct Comparison {
    /// `10 log10(peak² / MSE)` with `peak` the reference's (B's) robust peak ([`vrsm::metrics::psnr`]).
    pub psnr_db: f64,
    /// `10 log10(peak² / MSE)` with `peak` the largest channel value of the reference (the glow's).
    pub psnr_peak_db: f64,
    pub mae: f64,
    pub max_abs: f64,
    /// Mean FLIP error of the two images as vrsm's PNG output would display them (see [`flip_mean`]).
    pub flip_mean: f64,
    /// `mean |a − b| / mean b` ([`vrsm::metrics::rel_mean`]).
    pub rel_mean: f64,
    /// The 99th percentile of per-pixel relative error over the pixels above 1 % of the reference's mean
    /// ([`vrsm::metrics::rel_p99`]).
    pub rel_p99: f64,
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
    let e = image_errors(a, b)?;
    Ok(Comparison {
        psnr_db: e.psnr_db,
        psnr_peak_db: e.psnr_peak_db,
        mae: e.mae,
        max_abs: e.max_abs,
        flip_mean: flip_mean(a, b, exposure)?,
        rel_mean: e.rel_mean,
        rel_p99: e.rel_p99,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    #[test]
    fn flip_of_known_images() {
        let b = Image::new(4, 4, vec![Vec3::splat(1.0); 16]);
        let mut a = b.clone();
        a.pixels[0] = Vec3::new(0.0, 1.0, 1.0);
        let c = compare(&a, &b, 0.0).unwrap();
        assert!(c.flip_mean > 0.0 && c.flip_mean < 1.0);
        assert!((c.mae - 1.0 / 48.0).abs() < 1e-12);
        assert_eq!(compare(&b, &b, 0.0).unwrap().flip_mean, 0.0);
        assert!(compare(&a, &Image::new(2, 2, vec![Vec3::ZERO; 4]), 0.0).is_err());
    }
}
