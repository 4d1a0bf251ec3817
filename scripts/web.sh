#!/usr/bin/env bash
# Builds vrsm's page (the viewer on WebGPU, crates/vrsm-web) and serves it on 127.0.0.1, or tests it in
# headless Chromium against the native renderer.
#
#   scripts/web.sh [--port N] [--out DIR] [--debug]   build, then serve (the address is printed; Ctrl-C stops)
#   scripts/web.sh --build-only [--out DIR]           build only
#   scripts/web.sh --test [--out DIR]                 build, then scripts/web-test.mjs: every GPU method's
#                                                     in-scatter in the page against `vrsm render`'s (PSNR),
#                                                     the UI drawn, no error in the page's console
#                                                     (VRSM_BIN: the native vrsm to compare with, else built)
#
# The toolchain, the first that is there:
#   1. rustup with the wasm32 target (`rustup target add wasm32-unknown-unknown`), the normal path;
#   2. Debian's rustc-web and cargo-web (/usr/bin/rustc, /usr/bin/cargo) with rust-web-src, which build the
#      standard library for wasm32 (`-Z build-std`), linked by wasm-ld (package lld).
# Also needed: wasm-bindgen-cli at the version of wasm-bindgen in Cargo.lock
# (`cargo install wasm-bindgen-cli --version X`), python3 to serve, and for --test Node.js with npm and a
# Chromium (`chromium`, or CHROMIUM=/path) with WebGPU; playwright-core is installed into .vrsm-cache.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"

port=8080
out="$root/target/web"
profile=web
mode=serve
while [ $# -gt 0 ]; do
  case "$1" in
    --port) port="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    --debug) profile=debug; shift ;;
    --build-only) mode=build; shift ;;
    --test) mode=test; shift ;;
    -h|--help) sed -n '2,19p' "$0"; exit 0 ;;
    *) echo "scripts/web.sh: unknown option $1 (see --help)" >&2; exit 2 ;;
  esac
done

missing() { echo "scripts/web.sh: $1" >&2; exit 3; }

target=wasm32-unknown-unknown
cargo_flags=(--target "$target" -p vrsm-web)
# The `web` profile (Cargo.toml): release, optimised for size.
[ "$profile" = web ] && cargo_flags+=(--profile web)
# Its own target folder: a `cargo test` running this script holds target/'s lock.
export CARGO_TARGET_DIR="$root/target/web-build"
# rustup's cargo before a system one (Debian's cargo-web installs /usr/bin/cargo).
[ -x "$HOME/.cargo/bin/cargo" ] && export PATH="$HOME/.cargo/bin:$PATH"
if command -v rustup >/dev/null 2>&1 && rustup target list --installed 2>/dev/null | grep -qx "$target"; then
  toolchain="rustup ($(rustc --version))"
  build() { cargo build "${cargo_flags[@]}"; }
elif [ -x /usr/bin/rustc ] && [ -x /usr/bin/cargo ] && [ -d /usr/lib/rustlib/src/rust/library ]; then
  command -v wasm-ld >/dev/null 2>&1 ||
    missing "Debian's Rust needs wasm-ld to link wasm32: apt-get install lld"
  toolchain="Debian's rustc-web ($(/usr/bin/rustc --version)), the standard library built here"
  # Its own target folder: the standard library it builds is not rustup's.
  export CARGO_TARGET_DIR="$root/target/web-build-std"
  build() {
    RUSTC=/usr/bin/rustc RUSTC_BOOTSTRAP=1 CARGO_TARGET_WASM32_UNKNOWN_UNKNOWN_LINKER=wasm-ld \
      /usr/bin/cargo build -Z build-std=std,panic_abort "${cargo_flags[@]}"
  }
else
  missing "no Rust toolchain for wasm32 here: run \`rustup target add $target\`, or on Debian \
\`apt-get install rustc-web cargo-web rust-web-src lld\`"
fi

wbg_version="$(awk '/^name = "wasm-bindgen"$/ { getline; gsub(/version = |"/, ""); print; exit }' Cargo.lock)"
[ -n "$wbg_version" ] || missing "Cargo.lock names no wasm-bindgen version"
command -v wasm-bindgen >/dev/null 2>&1 || [ ! -x "$HOME/.cargo/bin/wasm-bindgen" ] || export PATH="$HOME/.cargo/bin:$PATH"
command -v wasm-bindgen >/dev/null 2>&1 ||
  missing "wasm-bindgen is missing: cargo install wasm-bindgen-cli --version $wbg_version"
have="$(wasm-bindgen --version | awk '{print $2}')"
[ "$have" = "$wbg_version" ] ||
  missing "wasm-bindgen $have is not the $wbg_version of Cargo.lock: cargo install wasm-bindgen-cli --version $wbg_version"

echo "scripts/web.sh: building the page with $toolchain" >&2
build
wasm="$CARGO_TARGET_DIR/$target/$profile/vrsm_web.wasm"
# A new folder beside the old, swapped in whole, so that a failed build leaves no half-written page.
rm -rf "$out.partial"
mkdir -p "$out.partial"
wasm-bindgen --target web --no-typescript --out-dir "$out.partial" "$wasm"
cp crates/vrsm-web/index.html "$out.partial/"
rm -rf "$out"
mv "$out.partial" "$out"
size="$(stat -c %s "$out/vrsm_web_bg.wasm")"
gz="$(gzip -9 -c "$out/vrsm_web_bg.wasm" | wc -c)"
echo "scripts/web.sh: the page is in $out (wasm module $((size / 1024)) KiB, $((gz / 1024)) KiB gzipped)" >&2

case "$mode" in
  build) exit 0 ;;
  test)
    # The native renderer the page is compared with: VRSM_BIN, else built with the native toolchain.
    vrsm="${VRSM_BIN:-}"
    if [ -z "$vrsm" ]; then
      vrsm="$root/target/release/vrsm"
      (export CARGO_TARGET_DIR="$root/target"; cargo build --release -q -p vrsm-cli)
    fi
    command -v node >/dev/null 2>&1 || missing "the browser test needs Node.js and npm (apt-get install nodejs npm)"
    exec node scripts/web-test.mjs --page "$out" --vrsm "$vrsm" ;;
esac
command -v python3 >/dev/null 2>&1 || missing "python3 is needed to serve the page"
echo "scripts/web.sh: serving http://127.0.0.1:$port/ (Ctrl-C stops)" >&2
exec python3 -m http.server --bind 127.0.0.1 --directory "$out" "$port"
