//! vrsm in a browser page (`scripts/web.sh` builds and serves it). On start the page shows the viewer
//! ([`vrsm_viewer::web::start`]) on the paper scene in its canvas, with the method the address names
//! (`?method=epipolar`; radial by default), or with `?offscreen` in a texture that the test reads through
//! [`request_capture`] and [`take_capture`]. For the browser test it exports
//! [`render_inscatter`], one method's in-scatter of a fixed view, which `scripts/web-test.mjs` compares
//! with the native renderer's image of the same view.
//!
//! Only the wasm32 build has any content: natively this crate is empty (the workspace's default members
//! leave it out).
#![cfg(target_arch = "wasm32")]

use std::cell::OnceCell;
use std::rc::Rc;

use wasm_bindgen::prelude::*;

use vrsm::gpu::{AdapterRequest, FrameClock, GpuContext, GpuSceneRenderer};
use vrsm::{Choice, Method, RenderSettings};

/// The viewer's first view: the paper scene, sized by the page's canvas once it is shown.
#[wasm_bindgen(start)]
pub fn start() {
    std::panic::set_hook(Box::new(|info| {
        // The JavaScript stack names the wasm functions on the way.
        let error = js_sys::Error::new("");
        let stack = js_sys::Reflect::get(&error, &"stack".into()).ok().and_then(|s| s.as_string()).unwrap_or_default();
        vrsm_viewer::web::show_error(&format!("vrsm panicked: {info}\n{stack}"));
    }));
    let query = web_sys::window().and_then(|w| w.location().search().ok()).unwrap_or_default();
    let method = match query_value(&query, "method").map(|name| gpu_method(&name)) {
        None => Method::Radial,
        Some(Ok(method)) => method,
        Some(Err(e)) => return vrsm_viewer::web::show_error(&format!("?method: {e:#}")),
    };
    let scene = vrsm::scene::builtin::paper();
    let settings =
        RenderSettings { method, ..RenderSettings::default() }.with_view_spokes(&scene).with_view_froxels(&scene);
    let opts = vrsm_viewer::ViewOptions {
        scene,
        settings,
        exposure: 0.0,
        frames: None,
        screenshot: None,
        adapter: AdapterRequest::default(),
        // `?offscreen`: for the browser test (see `ViewOptions::offscreen`).
        offscreen: query.trim_start_matches('?').split('&').any(|p| p == "offscreen"),
    };
    if let Err(e) = vrsm_viewer::web::start(opts) {
        vrsm_viewer::web::show_error(&format!("{e:#}"));
    }
}

thread_local! {
    /// The device the test renders on, opened once (the viewer has its own).
    static TEST_GPU: OnceCell<Rc<GpuContext>> = const { OnceCell::new() };
}

/// The in-scatter of the paper scene's own view at `width`×`height` with `method` (its command-line name)
/// and the default settings, as RGBA rows top to bottom: what `vrsm render --scene paper --method METHOD
/// --size WxH --aov inscatter` computes natively. Rejects with the error's text.
#[wasm_bindgen]
pub async fn render_inscatter(method: String, width: u32, height: u32) -> Result<js_sys::Float32Array, JsValue> {
    let pixels = inscatter(&method, width, height).await.map_err(|e| JsValue::from_str(&format!("{e:#}")))?;
    Ok(js_sys::Float32Array::from(pixels.as_flattened()))
}

/// Shows the scene file `name` (a glTF, GLB, OBJ or PLY file's bytes, dropped on the page or picked) in the
/// viewer; its error, if it has one, is named in the viewer's panel and the console.
#[wasm_bindgen]
pub fn load_file(name: String, data: Vec<u8>) -> Result<(), JsValue> {
    vrsm_viewer::web::load_file(&name, &data).map_err(|e| JsValue::from_str(&format!("{e:#}")))
}

/// Asks the viewer for a copy of the next frame it shows; [`take_capture`] returns it.
#[wasm_bindgen]
pub fn request_capture() {
    vrsm_viewer::web::request_capture();
}

/// The frame [`request_capture`] asked for, as `[width, height, rgba]` (RGBA8 rows top to bottom), once it is
/// back; `undefined` before. Throws the error's text if it could not be copied.
#[wasm_bindgen]
pub fn take_capture() -> Result<Option<js_sys::Array>, JsValue> {
    match vrsm_viewer::web::take_capture() {
        None => Ok(None),
        Some(Err(e)) => Err(JsValue::from_str(&e)),
        Some(Ok(frame)) => Ok(Some(js_sys::Array::of3(
            &frame.width.into(),
            &frame.height.into(),
            &js_sys::Uint8Array::from(frame.rgba.as_slice()),
        ))),
    }
}

/// The command-line names of the methods the GPU renderer runs, which the test compares one by one.
#[wasm_bindgen]
pub fn gpu_methods() -> Vec<String> {
    Method::gpu_methods().map(|m| m.name().to_string()).collect()
}

async fn test_gpu() -> anyhow::Result<Rc<GpuContext>> {
    if let Some(ctx) = TEST_GPU.with(|c| c.get().cloned()) {
        return Ok(ctx);
    }
    let ctx = Rc::new(GpuContext::open_async(&AdapterRequest::default()).await?);
    Ok(TEST_GPU.with(|c| c.get_or_init(|| ctx).clone()))
}

/// The value of `key` in the address's query (`?a=1&key=value`), if it has one.
fn query_value(query: &str, key: &str) -> Option<String> {
    query.trim_start_matches('?').split('&').find_map(|p| p.strip_prefix(key)?.strip_prefix('=')).map(str::to_string)
}

/// The GPU method of command-line name `name`, or an error naming the ones there are.
fn gpu_method(name: &str) -> anyhow::Result<Method> {
    Method::gpu_methods().find(|m| m.name() == name).ok_or_else(|| {
        let names: Vec<&str> = Method::gpu_methods().map(|m| m.name()).collect();
        anyhow::anyhow!("no GPU method is named {name:?} (methods: {})", names.join(", "))
    })
}

async fn inscatter(method: &str, width: u32, height: u32) -> anyhow::Result<Vec<[f32; 4]>> {
    let method = gpu_method(method)?;
    let mut scene = vrsm::scene::builtin::paper();
    scene.camera.width = width;
    scene.camera.height = height;
    let settings =
        RenderSettings { method, ..RenderSettings::default() }.with_view_spokes(&scene).with_view_froxels(&scene);
    let ctx = test_gpu().await?;
    let mut renderer = GpuSceneRenderer::new(&ctx, &scene, &settings, 0.0)?;
    renderer.frame_with(FrameClock::Display)?;
    renderer.inscatter_async().await
}
