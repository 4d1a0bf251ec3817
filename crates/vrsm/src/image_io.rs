//! Linear RGB images: PNG (tone-mapped sRGB), EXR and PFM (linear float) output written atomically
//! (temporary file, then rename), and EXR/PFM input for `vrsm compare`.

use std::fs::File;
use std::io::{BufWriter, Read, Write};
use std::path::{Path, PathBuf};

use anyhow::{anyhow, bail, Context, Result};
use exr::prelude::WritableImage;
use glam::Vec3;

#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    pub width: u32,
    pub height: u32,
    /// Row-major, top row first.
    pub pixels: Vec<Vec3>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    Png,
    Exr,
    Pfm,
}

impl Format {
    pub fn from_path(path: &Path) -> Result<Format> {
        let ext = path.extension().and_then(|e| e.to_str()).unwrap_or_default().to_ascii_lowercase();
        match ext.as_str() {
            "png" => Ok(Format::Png),
            "exr" => Ok(Format::Exr),
            "pfm" => Ok(Format::Pfm),
            _ => bail!("{}: unsupported image format '{ext}' (use .png, .exr or .pfm)", path.display()),
        }
    }
}

impl Image {
    pub fn new(width: u32, height: u32, pixels: Vec<Vec3>) -> Self {
        debug_assert_eq!(pixels.len(), width as usize * height as usize);
        Self { width, height, pixels }
    }

    pub fn get(&self, x: u32, y: u32) -> Vec3 {
        self.pixels[(y * self.width + x) as usize]
    }

    /// 8-bit RGB of an image whose values are already display-encoded in [0, 1] (debug views, plots).
    pub fn display_rgb8(&self) -> Vec<u8> {
        self.pixels.iter().flat_map(|p| p.to_array()).map(|x| (x.clamp(0.0, 1.0) * 255.0 + 0.5) as u8).collect()
    }

    /// An image from tightly packed 8-bit RGBA (alpha dropped), values in [0, 1].
    pub fn from_rgba8(width: u32, height: u32, bytes: &[u8]) -> Self {
        let pixels = bytes.chunks_exact(4).map(|c| Vec3::new(c[0] as f32, c[1] as f32, c[2] as f32) / 255.0).collect();
        Self::new(width, height, pixels)
    }

    /// 8-bit sRGB after exposure (in stops) and the ACES filmic curve (Narkowicz's fit).
    pub fn to_srgb8(&self, exposure: f32) -> Vec<u8> {
        let scale = exposure.exp2();
        self.pixels
            .iter()
            .flat_map(|p| (*p * scale).to_array())
            .map(|x| (encode_srgb(aces_filmic(x)) * 255.0 + 0.5) as u8)
            .collect()
    }
}

/// Tightly packed RGB bytes as RGBA with opaque alpha.
pub fn rgb8_to_rgba8(rgb: &[u8]) -> Vec<u8> {
    rgb.chunks_exact(3).flat_map(|c| [c[0], c[1], c[2], 255]).collect()
}

/// ACES filmic tone curve fit (K. Narkowicz, 2015): `x (2.51 x + 0.03) / (x (2.43 x + 0.59) + 0.14)`.
/// WGSL twin: `aces_filmic` in shared.wgsl.
pub fn aces_filmic(x: f32) -> f32 {
    let x = x.max(0.0);
    (x * (2.51 * x + 0.03) / (x * (2.43 * x + 0.59) + 0.14)).clamp(0.0, 1.0)
}

/// The sRGB transfer function.
/// WGSL twin: `encode_srgb` in shared.wgsl.
pub fn encode_srgb(x: f32) -> f32 {
    if x <= 0.003_130_8 {
        12.92 * x
    } else {
        1.055 * x.powf(1.0 / 2.4) - 0.055
    }
}

/// An output path checked before any work is done: the format is known and a temporary file beside the
/// target has been created (so the directory is writable). Dropping it without [`OutputFile::commit`]
/// removes the temporary file, so a failed run leaves nothing behind.
pub struct OutputFile {
    target: PathBuf,
    temp: PathBuf,
    format: Format,
    committed: bool,
}

impl OutputFile {
    pub fn create(target: &Path) -> Result<Self> {
        let format = Format::from_path(target)?;
        let dir = match target.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        if target.is_dir() {
            bail!("{}: is a directory", target.display());
        }
        let name = target.file_name().ok_or_else(|| anyhow!("{}: not a file path", target.display()))?;
        let temp = dir.join(format!(".{}.{}.partial", name.to_string_lossy(), std::process::id()));
        File::create(&temp).with_context(|| format!("cannot write output {}", target.display()))?;
        Ok(Self { target: target.to_path_buf(), temp, format, committed: false })
    }

    pub fn target(&self) -> &Path {
        &self.target
    }

    /// Writes an image whose values are already display-encoded in [0, 1] as 8-bit PNG (no tone mapping).
    pub fn commit_srgb8(mut self, image: &Image) -> Result<()> {
        if self.format != Format::Png {
            bail!("{}: plots are written as .png", self.target.display());
        }
        let bytes = image.display_rgb8();
        let buffer =
            image::RgbImage::from_raw(image.width, image.height, bytes).expect("buffer size matches the image");
        let written = (|| -> Result<()> {
            let mut out = BufWriter::new(File::create(&self.temp)?);
            buffer.write_to(&mut out, image::ImageFormat::Png)?;
            out.flush()?;
            Ok(())
        })();
        written.with_context(|| format!("cannot write output {}", self.target.display()))?;
        std::fs::rename(&self.temp, &self.target)
            .with_context(|| format!("cannot write output {}", self.target.display()))?;
        self.committed = true;
        Ok(())
    }

    /// Writes the image to the temporary file, then renames it over the target.
    pub fn commit(mut self, image: &Image, exposure: f32) -> Result<()> {
        if image.pixels.iter().any(|p| !p.is_finite()) {
            bail!("refusing to write {}: the image contains non-finite values", self.target.display());
        }
        let written = match self.format {
            Format::Png => write_png(&self.temp, image, exposure),
            Format::Exr => write_exr(&self.temp, image),
            Format::Pfm => write_pfm(&self.temp, image),
        };
        written.with_context(|| format!("cannot write output {}", self.target.display()))?;
        std::fs::rename(&self.temp, &self.target)
            .with_context(|| format!("cannot write output {}", self.target.display()))?;
        self.committed = true;
        Ok(())
    }
}

impl Drop for OutputFile {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_file(&self.temp);
        }
    }
}

fn write_png(path: &Path, image: &Image, exposure: f32) -> Result<()> {
    let buffer = image::RgbImage::from_raw(image.width, image.height, image.to_srgb8(exposure))
        .expect("buffer size matches the image");
    let mut out = BufWriter::new(File::create(path)?);
    buffer.write_to(&mut out, image::ImageFormat::Png)?;
    out.flush()?;
    Ok(())
}

fn write_exr(path: &Path, image: &Image) -> Result<()> {
    let w = image.width as usize;
    let file = BufWriter::new(File::create(path)?);
    let channels = exr::prelude::SpecificChannels::rgb(|pos: exr::prelude::Vec2<usize>| {
        let p = image.pixels[pos.y() * w + pos.x()];
        (p.x, p.y, p.z)
    });
    let layer = exr::prelude::Layer::new(
        (image.width as usize, image.height as usize),
        exr::prelude::LayerAttributes::default(),
        exr::prelude::Encoding::SMALL_LOSSLESS,
        channels,
    );
    exr::prelude::Image::from_layer(layer)
        .write()
        .to_buffered(file)
        .map_err(|e| anyhow!("EXR encoding failed: {e}"))?;
    Ok(())
}

fn write_pfm(path: &Path, image: &Image) -> Result<()> {
    let mut out = BufWriter::new(File::create(path)?);
    write!(out, "PF\n{} {}\n-1.0\n", image.width, image.height)?;
    // PFM stores rows bottom to top.
    for y in (0..image.height).rev() {
        for x in 0..image.width {
            for c in image.get(x, y).to_array() {
                out.write_all(&c.to_le_bytes())?;
            }
        }
    }
    out.flush()?;
    Ok(())
}

/// Reads a linear image (EXR or PFM).
pub fn read_linear(path: &Path) -> Result<Image> {
    match Format::from_path(path)? {
        Format::Exr => read_exr(path),
        Format::Pfm => read_pfm(path),
        Format::Png => bail!("{}: PNG is tone-mapped, not linear; compare EXR or PFM renders", path.display()),
    }
}

fn read_exr(path: &Path) -> Result<Image> {
    let origin = path.display().to_string();
    if !path.is_file() {
        bail!("cannot read image {origin}: no such file");
    }
    let image = exr::prelude::read_first_rgba_layer_from_file(
        path,
        |resolution, _| {
            (resolution.width(), resolution.height(), vec![Vec3::ZERO; resolution.width() * resolution.height()])
        },
        |(w, _, pixels), pos, (r, g, b, _a): (f32, f32, f32, f32)| pixels[pos.y() * *w + pos.x()] = Vec3::new(r, g, b),
    )
    .map_err(|e| anyhow!("cannot read image {origin}: {e}"))?;
    let (w, h, pixels) = image.layer_data.channel_data.pixels;
    Ok(Image::new(w as u32, h as u32, pixels))
}

fn read_pfm(path: &Path) -> Result<Image> {
    let origin = path.display().to_string();
    let mut bytes = Vec::new();
    File::open(path)
        .and_then(|mut f| f.read_to_end(&mut bytes))
        .with_context(|| format!("cannot read image {origin}"))?;
    let bad = |why: &str| anyhow!("{origin}: malformed PFM: {why}");
    // Header: three whitespace-separated tokens, then a single whitespace byte.
    let mut tokens = Vec::new();
    let mut pos = 0;
    while tokens.len() < 4 && pos < bytes.len() {
        while pos < bytes.len() && bytes[pos].is_ascii_whitespace() {
            pos += 1;
        }
        let start = pos;
        while pos < bytes.len() && !bytes[pos].is_ascii_whitespace() {
            pos += 1;
        }
        tokens.push(String::from_utf8_lossy(&bytes[start..pos]).into_owned());
        if tokens.len() == 4 {
            break;
        }
    }
    if tokens.len() < 4 {
        return Err(bad("truncated header"));
    }
    let channels = match tokens[0].as_str() {
        "PF" => 3,
        "Pf" => 1,
        _ => return Err(bad("missing PF/Pf signature")),
    };
    let width: u32 = tokens[1].parse().map_err(|_| bad("invalid width"))?;
    let height: u32 = tokens[2].parse().map_err(|_| bad("invalid height"))?;
    let scale: f32 = tokens[3].parse().map_err(|_| bad("invalid scale"))?;
    crate::scene::validate_image_size(width, height).map_err(|e| bad(&e.to_string()))?;
    let data = &bytes[(pos + 1).min(bytes.len())..];
    let count = width as usize * height as usize * channels;
    if data.len() < count * 4 {
        return Err(bad("truncated pixel data"));
    }
    let little = scale < 0.0;
    let value = |i: usize| {
        let b = [data[4 * i], data[4 * i + 1], data[4 * i + 2], data[4 * i + 3]];
        if little {
            f32::from_le_bytes(b)
        } else {
            f32::from_be_bytes(b)
        }
    };
    let mut pixels = vec![Vec3::ZERO; width as usize * height as usize];
    for y in 0..height as usize {
        let src_row = height as usize - 1 - y;
        for x in 0..width as usize {
            let i = (src_row * width as usize + x) * channels;
            pixels[y * width as usize + x] =
                if channels == 3 { Vec3::new(value(i), value(i + 1), value(i + 2)) } else { Vec3::splat(value(i)) };
        }
    }
    Ok(Image::new(width, height, pixels))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Image {
        Image::new(3, 2, (0..6).map(|i| Vec3::new(i as f32, 0.5 * i as f32, 1e3 + i as f32)).collect())
    }

    #[test]
    fn float_formats_round_trip() {
        let dir = tempfile::tempdir().unwrap();
        for name in ["a.exr", "a.pfm"] {
            let path = dir.path().join(name);
            OutputFile::create(&path).unwrap().commit(&sample(), 0.0).unwrap();
            assert_eq!(read_linear(&path).unwrap(), sample(), "{name}");
        }
        let png = dir.path().join("a.png");
        OutputFile::create(&png).unwrap().commit(&sample(), 0.0).unwrap();
        assert!(read_linear(&png).is_err());
        // No temporary files are left behind.
        let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(names.len(), 3, "{names:?}");
    }

    #[test]
    fn failed_output_leaves_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("nan.exr");
        let mut bad = sample();
        bad.pixels[2].x = f32::NAN;
        assert!(OutputFile::create(&path).unwrap().commit(&bad, 0.0).is_err());
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
        assert!(OutputFile::create(&dir.path().join("x.bmp")).is_err());
        assert!(OutputFile::create(&dir.path().join("missing/x.png")).is_err());
    }

    #[test]
    fn tone_curve_is_monotone_and_bounded() {
        let mut last = 0.0;
        for i in 0..1000 {
            let v = encode_srgb(aces_filmic(i as f32 * 0.02));
            assert!(v >= last && v <= 1.0);
            last = v;
        }
    }
}
