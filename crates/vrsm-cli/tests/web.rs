//! The page in a real browser: `scripts/web.sh --test` builds vrsm's page for wasm32, opens it in headless
//! Chromium (WebGPU on SwiftShader where there is no GPU) and compares every GPU method's in-scatter with
//! this build's `vrsm render` of the same view. Outside CI it skips where the web toolchain is missing
//! (the script exits 3 naming what is missing); CI installs it (`.ci/run`).

use std::path::Path;
use std::process::Command;

use vrsm::{Choice, Method};

#[test]
fn the_page_renders_every_method_as_the_native_renderer_does() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let page = tempfile::tempdir().unwrap();
    let out = Command::new("bash")
        .arg(root.join("scripts/web.sh"))
        .args(["--test", "--out"])
        .arg(page.path().join("page"))
        .env("VRSM_BIN", env!("CARGO_BIN_EXE_vrsm"))
        .output()
        .expect("bash runs scripts/web.sh");
    let (stdout, stderr) = (String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    if out.status.code() == Some(3) {
        assert!(std::env::var_os("CI").is_none(), "CI must install the web toolchain: {stderr}");
        eprintln!("skipping: {}", stderr.trim());
        return;
    }
    println!("{stdout}");
    assert!(out.status.success(), "scripts/web.sh --test failed:\n{stdout}\n{stderr}");
    assert!(stdout.contains("web test: passed"), "{stdout}");
    assert!(stdout.contains("time to first frame:"), "{stdout}");
    for method in Method::gpu_methods() {
        let line = stdout.lines().find(|l| l.split_whitespace().next() == Some(method.name()));
        let line = line.unwrap_or_else(|| panic!("no comparison for {} in:\n{stdout}", method.name()));
        assert!(line.trim_end().ends_with("ok"), "{line}");
    }
}
