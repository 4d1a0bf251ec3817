//! Read-back of GPU buffers and textures, for tests, statistics and the command line's images: blocking on
//! native targets, awaited in a page ([`read_texture_async`]), where nothing may block.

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
    pollster::block_on(map_and_read_async(device, staging, size))
}

/// Maps `staging` and copies its first `size` bytes out. On native targets the device is waited for, so
/// the map is done when this is first polled; in a browser the map completes in the page's event loop.
async fn map_and_read_async(device: &wgpu::Device, staging: &wgpu::Buffer, size: u64) -> Result<Vec<u8>> {
    let mapped = MapDone::default();
    let done = mapped.clone();
    staging.map_async(wgpu::MapMode::Read, 0..size, move |r| done.finish(r));
    // A no-op on WebGPU, where waiting is not allowed.
    device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| anyhow::anyhow!("GPU device lost or timed out while reading back: {e}"))?;
    mapped.await.map_err(|e| anyhow::anyhow!("GPU read-back failed: {e}"))?;
    let data = staging.get_mapped_range(0..size).map_err(|e| anyhow::anyhow!("GPU read-back failed: {e:?}"))?.to_vec();
    staging.unmap();
    Ok(data)
}

type MapResult = Result<(), wgpu::BufferAsyncError>;

/// A future for one `map_async` callback: ready once the callback has run.
#[derive(Clone, Default)]
struct MapDone(std::sync::Arc<std::sync::Mutex<(Option<MapResult>, Option<std::task::Waker>)>>);

impl MapDone {
    fn finish(&self, result: MapResult) {
        let mut slot = self.0.lock().unwrap_or_else(|p| p.into_inner());
        slot.0 = Some(result);
        if let Some(waker) = slot.1.take() {
            waker.wake();
        }
    }
}

impl std::future::Future for MapDone {
    type Output = MapResult;

    fn poll(self: std::pin::Pin<&mut Self>, cx: &mut std::task::Context<'_>) -> std::task::Poll<MapResult> {
        let mut slot = self.0.lock().unwrap_or_else(|p| p.into_inner());
        match slot.0.take() {
            Some(result) => std::task::Poll::Ready(result),
            None => {
                slot.1 = Some(cx.waker().clone());
                std::task::Poll::Pending
            }
        }
    }
}

/// Reads a 2D Rgba32Float texture back as rows of `[f32; 4]`.
pub fn read_rgba32f(device: &wgpu::Device, queue: &wgpu::Queue, texture: &wgpu::Texture) -> Result<Vec<[f32; 4]>> {
    Ok(bytemuck::cast_slice(&read_texture(device, queue, texture, 16)?).to_vec())
}

/// Reads a 2D Rgba16Float texture back as rows of `[f32; 4]`.
pub fn read_rgba16f(device: &wgpu::Device, queue: &wgpu::Queue, texture: &wgpu::Texture) -> Result<Vec<[f32; 4]>> {
    Ok(rgba16f_texels(&read_texture(device, queue, texture, 8)?))
}

/// Rgba16Float texels (as read back) widened to `[f32; 4]`.
pub(crate) fn rgba16f_texels(bytes: &[u8]) -> Vec<[f32; 4]> {
    let halves: Vec<u16> = bytemuck::cast_slice(bytes).to_vec();
    halves.chunks_exact(4).map(|h| [0, 1, 2, 3].map(|c| half::f16::from_bits(h[c]).to_f32())).collect()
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
    BLOCKING_READBACKS.with(|n| n.set(n.get() + 1));
    pollster::block_on(read_texture_async(device, queue, texture, texel_bytes))
}

/// A 2D texture read back as tightly packed rows without blocking: what a page awaits (`texel_bytes` 16
/// for Rgba32Float, 8 for Rgba16Float, 4 for Rgba8 and R32Float).
pub async fn read_texture_async(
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
    let bytes = map_and_read_async(device, &staging, size).await?;
    let tight = w as usize * texel_bytes as usize;
    let mut out = Vec::with_capacity(tight * h as usize);
    for y in 0..h as usize {
        out.extend_from_slice(&bytes[y * row as usize..y * row as usize + tight]);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    /// Rounding to halves gives the value of the half nearest to `x` (ties to even, as the `half` crate's
    /// conversion rounds) over the halves' normal range.
    #[test]
    fn values_round_to_the_nearest_half() {
        let mut rng = crate::rng::SplitMix64::new(5);
        for _ in 0..20000 {
            let x = rng.range(-14.0, 15.9).exp2() * if rng.next_f32() < 0.5 { -1.0 } else { 1.0 };
            assert_eq!(super::super::round_to_half(x), half::f16::from_f32(x).to_f32(), "{x}");
        }
        // Ties go to the even mantissa.
        assert_eq!(super::super::round_to_half(1.0 + 1.5 / 1024.0), 1.0 + 2.0 / 1024.0);
        assert_eq!(super::super::round_to_half(1.0 + 0.5 / 1024.0), 1.0);
    }
}
