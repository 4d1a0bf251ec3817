//! Blocking read-back of GPU buffers and textures, for tests, statistics and the command line's images.

use std::cell::Cell;

use anyhow::Result;

thread_local! {
    /// Blocking read-backs this thread has made: a frame that stalls on one shows here.
    static BLOCKING_READBACKS: Cell<u64> = const { Cell::new(0) };
}

/// How many blocking read-backs (a map waited for) this thread has made so far; tests take the
/// difference over frames that must not stall (per thread, so that other tests' read-backs do not count).
pub fn blocking_readbacks() -> u64 {
    BLOCKING_READBACKS.with(Cell::get)
}

/// Reads the first `size` bytes of a buffer back (blocking).
pub fn read_buffer(device: &wgpu::Device, queue: &wgpu::Queue, source: &wgpu::Buffer, size: u64) -> Result<Vec<u8>> {
    read_buffer_at(device, queue, source, 0, size)
}

/// Reads `size` bytes of a buffer from `offset` on (both multiples of 4) back (blocking).
pub fn read_buffer_at(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    source: &wgpu::Buffer,
    offset: u64,
    size: u64,
) -> Result<Vec<u8>> {
    let staging = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("readback::staging"),
        size,
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    let mut encoder =
        device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("readback::encoder") });
    encoder.copy_buffer_to_buffer(source, offset, &staging, 0, size);
    queue.submit([encoder.finish()]);
    map_and_read(device, &staging, size)
}

fn map_and_read(device: &wgpu::Device, staging: &wgpu::Buffer, size: u64) -> Result<Vec<u8>> {
    BLOCKING_READBACKS.with(|n| n.set(n.get() + 1));
    let (tx, rx) = std::sync::mpsc::channel();
    staging.map_async(wgpu::MapMode::Read, 0..size, move |r| {
        let _ = tx.send(r);
    });
    device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| anyhow::anyhow!("GPU device lost or timed out while reading back: {e}"))?;
    rx.recv()
        .map_err(|_| anyhow::anyhow!("GPU read-back was cancelled"))?
        .map_err(|e| anyhow::anyhow!("GPU read-back failed: {e}"))?;
    let data = staging.get_mapped_range(0..size).map_err(|e| anyhow::anyhow!("GPU read-back failed: {e:?}"))?.to_vec();
    staging.unmap();
    Ok(data)
}

/// Reads a 2D Rgba32Float texture back as rows of `[f32; 4]`.
pub fn read_rgba32f(device: &wgpu::Device, queue: &wgpu::Queue, texture: &wgpu::Texture) -> Result<Vec<[f32; 4]>> {
    Ok(bytemuck::cast_slice(&read_texture(device, queue, texture, 16)?).to_vec())
}

/// Reads a 2D Rgba16Float texture back as rows of `[f32; 4]`.
pub fn read_rgba16f(device: &wgpu::Device, queue: &wgpu::Queue, texture: &wgpu::Texture) -> Result<Vec<[f32; 4]>> {
    let halves: Vec<u16> = bytemuck::cast_slice(&read_texture(device, queue, texture, 8)?).to_vec();
    Ok(halves.chunks_exact(4).map(|h| [0, 1, 2, 3].map(|c| f32_of_f16(h[c]))).collect())
}

/// The value of an IEEE half float's bits (subnormals, infinities and NaN included).
pub fn f32_of_f16(bits: u16) -> f32 {
    let sign = if bits & 0x8000 != 0 { -1.0 } else { 1.0 };
    let exponent = ((bits >> 10) & 0x1f) as i32;
    let mantissa = (bits & 0x3ff) as f32;
    sign * match exponent {
        0 => mantissa * (-24f32).exp2(),
        31 if mantissa == 0.0 => f32::INFINITY,
        31 => f32::NAN,
        e => (1.0 + mantissa / 1024.0) * ((e - 15) as f32).exp2(),
    }
}

/// Reads a 2D Rgba8 texture back as tightly packed RGBA bytes.
pub fn read_rgba8(device: &wgpu::Device, queue: &wgpu::Queue, texture: &wgpu::Texture) -> Result<Vec<u8>> {
    read_texture(device, queue, texture, 4)
}

/// Reads a 2D R32Float texture back, row-major.
pub fn read_r32f(device: &wgpu::Device, queue: &wgpu::Queue, texture: &wgpu::Texture) -> Result<Vec<f32>> {
    Ok(bytemuck::cast_slice(&read_texture(device, queue, texture, 4)?).to_vec())
}

/// Reads a 2D texture with `texel_bytes` per texel back as tightly packed rows.
fn read_texture(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    texture: &wgpu::Texture,
    texel_bytes: u64,
) -> Result<Vec<u8>> {
    let (w, h) = (texture.width(), texture.height());
    let row = (w as u64 * texel_bytes).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT as u64)
        * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT as u64;
    let size = row * h as u64;
    let staging = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("readback::texture_staging"),
        size,
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    let mut encoder =
        device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("readback::encoder") });
    encoder.copy_texture_to_buffer(
        texture.as_image_copy(),
        wgpu::TexelCopyBufferInfo {
            buffer: &staging,
            layout: wgpu::TexelCopyBufferLayout { offset: 0, bytes_per_row: Some(row as u32), rows_per_image: Some(h) },
        },
        wgpu::Extent3d { width: w, height: h, depth_or_array_layers: 1 },
    );
    queue.submit([encoder.finish()]);
    let bytes = map_and_read(device, &staging, size)?;
    let tight = w as usize * texel_bytes as usize;
    let mut out = Vec::with_capacity(tight * h as usize);
    for y in 0..h as usize {
        out.extend_from_slice(&bytes[y * row as usize..y * row as usize + tight]);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::f32_of_f16;

    /// Rounding to halves gives the nearest half of every tested value in the normal range (ties to even).
    #[test]
    fn values_round_to_the_nearest_half() {
        let halves: Vec<f32> = (0x0400u16..0x7c00).map(f32_of_f16).collect();
        let mut rng = crate::rng::SplitMix64::new(5);
        for _ in 0..20000 {
            let x = (rng.range(-14.0, 15.9)).exp2();
            let r = super::super::round_to_half(x);
            let k = halves.partition_point(|&h| h < x);
            let (below, above) = (halves[k.saturating_sub(1)], halves[k.min(halves.len() - 1)]);
            let nearest = if (x - below).abs() <= (above - x).abs() { below } else { above };
            assert!(r == nearest || (x - below).abs() == (above - x).abs(), "{x}: {r} not {nearest}");
            assert!(halves.binary_search_by(|h| h.total_cmp(&r)).is_ok(), "{x}: {r} is no half");
        }
        // Ties go to the even mantissa.
        assert_eq!(super::super::round_to_half(1.0 + 1.5 / 1024.0), 1.0 + 2.0 / 1024.0);
        assert_eq!(super::super::round_to_half(1.0 + 0.5 / 1024.0), 1.0);
    }

    #[test]
    fn half_floats_decode() {
        assert_eq!(f32_of_f16(0x3c00), 1.0);
        assert_eq!(f32_of_f16(0xc000), -2.0);
        assert_eq!(f32_of_f16(0x7bff), 65504.0);
        assert_eq!(f32_of_f16(0x0001), 2f32.powi(-24));
        assert_eq!(f32_of_f16(0x3555), 0.33325195);
        assert_eq!(f32_of_f16(0x7c00), f32::INFINITY);
        assert!(f32_of_f16(0x7e00).is_nan());
    }
}
