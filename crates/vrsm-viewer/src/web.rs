//! The viewer in a browser page: the page's canvas as its window, the browser's console for its log, and
//! the page's error element for what ends it. The page (`crates/vrsm-web`, `scripts/web.sh`) provides a
//! `<canvas id="vrsm-canvas">` and a `<div id="vrsm-error">`.

use anyhow::{anyhow, Result};
use wasm_bindgen::JsCast;
use winit::event_loop::EventLoop;
use winit::platform::web::{EventLoopExtWebSys, WindowAttributesExtWebSys};
use winit::window::WindowAttributes;

use crate::{ViewOptions, Viewer, ViewerEvent};

/// The id of the page's canvas.
pub const CANVAS_ID: &str = "vrsm-canvas";
/// The id of the page's element that shows an error.
pub const ERROR_ID: &str = "vrsm-error";

/// Starts the viewer in the page's canvas and returns: the browser runs its event loop.
pub fn start(opts: ViewOptions) -> Result<()> {
    let event_loop = EventLoop::with_user_event().build().map_err(|e| anyhow!("cannot start the event loop: {e}"))?;
    let viewer = Viewer::new(opts, &event_loop);
    PROXY.with(|p| *p.borrow_mut() = Some(event_loop.create_proxy()));
    event_loop.spawn_app(viewer);
    Ok(())
}

thread_local! {
    /// The running viewer's event loop, for the files the page hands it.
    static PROXY: std::cell::RefCell<Option<winit::event_loop::EventLoopProxy<ViewerEvent>>> =
        const { std::cell::RefCell::new(None) };
}

/// Shows the scene file `name` (its bytes, from a drop or a file picker) in the running viewer, with the
/// same loaders and errors as natively ([`vrsm::scene::SceneDesc::scene_from_bytes`]); an error is named in
/// the panel. Fails only where no viewer runs.
pub fn load_file(name: &str, data: &[u8]) -> Result<()> {
    let scene = vrsm::scene::SceneDesc::scene_from_bytes(name, data);
    let event = ViewerEvent::SceneFile { name: name.to_string(), scene };
    let sent = PROXY.with(|p| p.borrow().as_ref().map(|p| p.send_event(event).is_ok()));
    match sent {
        Some(true) => Ok(()),
        _ => Err(anyhow!("no viewer is running in this page")),
    }
}

/// `attrs` on the page's canvas, which the page's style sizes.
pub(crate) fn window_attributes(attrs: WindowAttributes) -> Result<WindowAttributes> {
    let canvas = document()?
        .get_element_by_id(CANVAS_ID)
        .ok_or_else(|| anyhow!("the page has no <canvas id=\"{CANVAS_ID}\">"))?
        .dyn_into::<web_sys::HtmlCanvasElement>()
        .map_err(|_| anyhow!("#{CANVAS_ID} is not a canvas"))?;
    Ok(attrs.with_canvas(Some(canvas)).with_prevent_default(true))
}

fn document() -> Result<web_sys::Document> {
    web_sys::window().and_then(|w| w.document()).ok_or_else(|| anyhow!("not in a page"))
}

/// The adapter as the page describes it (`window.vrsmAdapter`: vendor and architecture, which WebGPU gives
/// where its adapter's description is empty).
pub(crate) fn page_adapter() -> Option<String> {
    let window = web_sys::window()?;
    js_sys::Reflect::get(&window, &"vrsmAdapter".into()).ok()?.as_string().filter(|s| !s.is_empty())
}

/// A line in the browser's console.
pub fn log(line: &str) {
    web_sys::console::log_1(&line.into());
}

/// Shows `text` in the page's error element (and the console), over the canvas.
pub fn show_error(text: &str) {
    web_sys::console::error_1(&text.into());
    if let Some(element) = document().ok().and_then(|d| d.get_element_by_id(ERROR_ID)) {
        element.set_text_content(Some(text));
        let _ = element.set_attribute("style", "display: block");
    }
}

/// A copy of a frame the viewer showed: what the page's own screenshot test reads (a headless browser's
/// screenshot does not show a WebGPU canvas on every platform).
pub struct CapturedFrame {
    pub width: u32,
    pub height: u32,
    /// RGBA8 rows, top to bottom, as shown (sRGB-encoded).
    pub rgba: Vec<u8>,
}

enum Capture {
    Idle,
    Requested,
    Copying,
    Done(Result<CapturedFrame, String>),
}

thread_local! {
    static CAPTURE: std::cell::RefCell<Capture> = const { std::cell::RefCell::new(Capture::Idle) };
}

/// Asks the viewer to copy the next frame it paints ([`take_capture`] returns it once read back).
pub fn request_capture() {
    CAPTURE.with(|c| {
        let mut c = c.borrow_mut();
        if !matches!(*c, Capture::Copying) {
            *c = Capture::Requested;
        }
    });
}

/// The frame [`request_capture`] asked for, once it has been read back.
pub fn take_capture() -> Option<Result<CapturedFrame, String>> {
    CAPTURE.with(|c| {
        let mut c = c.borrow_mut();
        match std::mem::replace(&mut *c, Capture::Idle) {
            Capture::Done(frame) => Some(frame),
            other => {
                *c = other;
                None
            }
        }
    })
}

/// A frame's copy on its way back, in a texture of its own (the canvas's expires with the frame).
pub(crate) struct PendingCapture {
    ctx: &'static vrsm::gpu::GpuContext,
    copy: wgpu::Texture,
    bgra: bool,
}

/// When a capture is asked for, records a copy of `texture` (the frame, before it is presented).
pub(crate) fn capture_if_requested(
    ctx: &'static vrsm::gpu::GpuContext,
    encoder: &mut wgpu::CommandEncoder,
    texture: &wgpu::Texture,
) -> Option<PendingCapture> {
    let requested = CAPTURE.with(|c| matches!(*c.borrow(), Capture::Requested));
    if !requested {
        return None;
    }
    let set = |state| CAPTURE.with(|c| *c.borrow_mut() = state);
    if !texture.usage().contains(wgpu::TextureUsages::COPY_SRC) {
        set(Capture::Done(Err("this browser's canvas cannot be copied (no COPY_SRC)".into())));
        return None;
    }
    let bgra = match texture.format() {
        wgpu::TextureFormat::Bgra8Unorm | wgpu::TextureFormat::Bgra8UnormSrgb => true,
        wgpu::TextureFormat::Rgba8Unorm | wgpu::TextureFormat::Rgba8UnormSrgb => false,
        other => {
            set(Capture::Done(Err(format!("the canvas's format {other:?} is not 8-bit RGBA or BGRA"))));
            return None;
        }
    };
    let copy = ctx.device.create_texture(&wgpu::TextureDescriptor {
        label: Some("viewer::capture"),
        size: texture.size(),
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: texture.format(),
        usage: wgpu::TextureUsages::COPY_DST | wgpu::TextureUsages::COPY_SRC,
        view_formats: &[],
    });
    encoder.copy_texture_to_texture(texture.as_image_copy(), copy.as_image_copy(), texture.size());
    set(Capture::Copying);
    Some(PendingCapture { ctx, copy, bgra })
}

impl PendingCapture {
    /// After the frame's submission: reads the copy back; [`take_capture`] has it when the browser is done.
    pub(crate) fn finish(self) {
        wasm_bindgen_futures::spawn_local(async move {
            let (device, queue) = (&self.ctx.device, &self.ctx.queue);
            let read = vrsm::gpu::read_texture_async(device, queue, &self.copy, 4).await;
            let frame = read.map_err(|e| format!("the frame's copy could not be read: {e:#}")).map(|mut rgba| {
                if self.bgra {
                    rgba.chunks_exact_mut(4).for_each(|texel| texel.swap(0, 2));
                }
                CapturedFrame { width: self.copy.width(), height: self.copy.height(), rgba }
            });
            CAPTURE.with(|c| *c.borrow_mut() = Capture::Done(frame));
        });
    }
}
