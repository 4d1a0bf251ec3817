#!/usr/bin/env node
// vrsm's browser test: the page that scripts/web.sh builds, in headless Chromium with WebGPU.
//
//   node scripts/web-test.mjs --page DIR --vrsm PATH [--size WxH] [--min-psnr DB] [--screenshot FILE]
//
// 1. Serves DIR on 127.0.0.1 (a port the system picks) and opens it in headless Chromium (CHROMIUM, else
//    `chromium` on PATH) with WebGPU (SwiftShader where there is no GPU).
// 2. Waits for the viewer's first frame and times it; reads back a frame the viewer shows (its own copy,
//    `request_capture`), writes it as a PNG and checks that the scene and the settings panel are drawn (not
//    blank, the panel's column unlike the scene's).
// 3. Picks scene files as a user does: scenes/spot.gltf is shown (the frame changes and is not blank), a
//    broken OBJ and a file of no known format get their errors named in the page.
//    Opens the page on another method (`?method=epipolar`), whose frame is drawn; on the canvas itself
//    (not offscreen), which must present its frames for 3 s without an error; and on an unknown method,
//    whose error the page shows.
// 4. For every GPU method, renders the paper scene's own view in the page (`render_inscatter`) and
//    natively (`vrsm render --renderer gpu --scene paper --aov inscatter`), and prints their PSNR on the
//    in-scatter (peak: the native image's largest value); fails below --min-psnr (40 dB) or where the page
//    cannot render it (a pass beyond the device's limits, say).
// 5. Fails on any uncaught error, console error or WebGPU validation message in the page.
// 6. Opens the page in a Chromium without WebGPU, which must say so in the page.
// playwright-core drives Chromium; it is installed into .vrsm-cache/playwright when missing (no browser
// download: the system's Chromium is used).
import { execFileSync } from "node:child_process";
import { createRequire } from "node:module";
import fs from "node:fs";
import http from "node:http";
import path from "node:path";
import zlib from "node:zlib";

const root = path.resolve(path.dirname(new URL(import.meta.url).pathname), "..");
const args = { size: "160x90", "min-psnr": "40" };
for (let i = 2; i < process.argv.length; i += 2) args[process.argv[i].replace(/^--/, "")] = process.argv[i + 1];
if (!args.page || !args.vrsm) {
  console.error("usage: node scripts/web-test.mjs --page DIR --vrsm PATH [--size WxH] [--min-psnr DB] [--screenshot FILE]");
  process.exit(2);
}
// The page's folder as an absolute path (the server's check below compares with one).
args.page = path.resolve(args.page);
const [width, height] = args.size.split("x").map(Number);
const minPsnr = Number(args["min-psnr"]);
const failures = [];
let failed = () => {};
const firstFailure = new Promise((ok) => { failed = ok; });
const fail = (what) => { failures.push(what); console.error(`FAIL ${what}`); failed(); };

// playwright-core, from .vrsm-cache (installed once).
const cache = path.join(root, ".vrsm-cache", "playwright");
if (!fs.existsSync(path.join(cache, "node_modules", "playwright-core", "package.json"))) {
  execFileSync("npm", ["install", "--no-audit", "--no-fund", "--prefix", cache, "playwright-core@1"], { stdio: "inherit" });
}
const { chromium } = createRequire(path.join(cache, "package.json"))("playwright-core");

const chromiumPath = process.env.CHROMIUM || (() => {
  for (const name of ["chromium", "chromium-browser", "google-chrome"]) {
    try { return execFileSync("sh", ["-c", `command -v ${name}`]).toString().trim(); } catch { /* next */ }
  }
  console.error("web-test: no Chromium here: apt-get install chromium, or set CHROMIUM=/path/to/chrome");
  process.exit(3);
})();

// A static server for the page.
const types = { ".html": "text/html", ".js": "text/javascript", ".wasm": "application/wasm" };
const server = http.createServer((req, res) => {
  const name = decodeURIComponent(new URL(req.url, "http://x").pathname).replace(/^\/+/, "") || "index.html";
  const file = path.join(args.page, path.normalize(name));
  if (!file.startsWith(path.resolve(args.page)) || !fs.existsSync(file)) { res.writeHead(404).end(); return; }
  res.writeHead(200, { "content-type": types[path.extname(file)] || "application/octet-stream" });
  fs.createReadStream(file).pipe(res);
});
await new Promise((ok) => server.listen(0, "127.0.0.1", ok));
const url = `http://127.0.0.1:${server.address().port}/`;

const browser = await chromium.launch({
  executablePath: chromiumPath,
  headless: true,
  args: ["--no-sandbox", "--enable-unsafe-webgpu", "--disable-gpu-sandbox", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--no-first-run", "--disable-quic"],
});
let status = 1;
try {
  const page = await browser.newPage({ viewport: { width: 960, height: 540 } });
  page.on("console", (m) => {
    const text = m.text();
    if (m.type() === "error" || /validation|uncaptured|GPU error/i.test(text)) fail(`page console: ${text}`);
    else if (text.startsWith("vrsm")) console.log(`page: ${text}`);
  });
  page.on("pageerror", (e) => fail(`uncaught in the page: ${e.message}`));

  // Per-pass GPU times, where the adapter has timestamps (the viewer says when the first come back).
  let timesBack = false;
  page.on("console", (m) => { timesBack ||= /^vrsm view: GPU times of \d+ passes came back/.test(m.text()); });
  const t0 = Date.now();
  const firstFrame = page.waitForEvent("console", { predicate: (m) => m.text().startsWith("vrsm view: first frame"), timeout: 120000 });
  // Offscreen: this headless Chromium cannot read back from a device that presented to a canvas.
  await page.goto(`${url}?offscreen`);
  // The first frame, or the first error (a panic never draws one).
  await Promise.race([firstFrame, firstFailure.then(() => { throw new Error("the page failed before its first frame"); })]);
  const firstFrameMs = Date.now() - t0;
  await page.waitForFunction(() => window.vrsm !== undefined);
  const adapter = await page.evaluate(() => window.vrsmAdapter);
  console.log(`adapter in the page: ${adapter} (WebGPU)`);
  console.log(`time to first frame: ${(firstFrameMs / 1000).toFixed(1)} s (navigation to the viewer's first frame)`);

  // The UI: a few frames later, the viewer's own copy of what it shows (a headless browser's screenshot
  // does not show a WebGPU canvas everywhere): the scene (left) and the panel (right, 300 px) are drawn.
  await page.waitForTimeout(1000);
  const image = await capture(page);
  const [w, h] = [image.width, image.height];
  const shot = args.screenshot || path.join(args.page, "screenshot.png");
  fs.writeFileSync(shot, encodePng(image));
  const scene = regionStats(image, 0, image.width - 300);
  const panel = regionStats(image, image.width - 300, image.width);
  console.log(`the page's frame, ${w}x${h}, in ${shot}: scene mean ${scene.mean.toFixed(1)} sd ${scene.sd.toFixed(1)}, panel mean ${panel.mean.toFixed(1)} sd ${panel.sd.toFixed(1)}`);
  if (!(scene.sd > 2 && scene.mean > 1)) fail("the scene view is blank in the page's frame");
  if (!(panel.sd > 5)) fail("the settings panel is not drawn (its column has no text or widgets)");
  if (!(Math.abs(panel.mean - scene.mean) > 1 || Math.abs(panel.sd - scene.sd) > 1)) fail("the panel's column looks like the scene's");

  const timestamps = await page.evaluate(() => window.vrsmTimestamps);
  console.log(`timestamp queries: ${timestamps ? "granted" : "not granted"}; per-pass GPU times shown: ${timesBack}`);
  if (timestamps && !timesBack) fail("the adapter has timestamp queries, but no pass times came back to the panel");

  // Scene files, as a user picks them: a glTF scene is shown, a bad file's error is named.
  const loaded = async (file, expect) => {
    const message = page.waitForEvent("console", { predicate: (m) => m.text().startsWith("vrsm view: ") && m.text().includes(file.name), timeout: 60000 });
    await page.setInputFiles("#vrsm-file", file);
    const text = (await message).text();
    if (!expect.test(text)) fail(`${file.name}: ${text}`);
  };
  const gltf = path.join(root, "scenes", "spot.gltf");
  await loaded({ name: "spot.gltf", mimeType: "model/gltf+json", buffer: fs.readFileSync(gltf) }, /loaded spot\.gltf: \d+ triangles/);
  await page.waitForTimeout(500);
  const shown = await capture(page);
  const litScene = regionStats(shown, 0, shown.width - 300);
  console.log(`the page's frame with spot.gltf: scene mean ${litScene.mean.toFixed(1)} sd ${litScene.sd.toFixed(1)}`);
  if (!(litScene.sd > 2 && litScene.mean > 1)) fail("spot.gltf: the scene view is blank");
  if (samePixels(shown, image)) fail("spot.gltf: the page still shows the paper scene");
  await loaded({ name: "broken.obj", mimeType: "text/plain", buffer: Buffer.from("v 0 0 0\nv 1 0 0\nf 1 2 7\n") }, /could not load broken\.obj: .*broken\.obj/);
  await loaded({ name: "notes.txt", mimeType: "text/plain", buffer: Buffer.from("hello") }, /could not load notes\.txt: .*unknown mesh format/);

  // The viewer on the method the address names: epipolar sampling, which binds the most storage buffers
  // (WebGPU's 8), draws its frames; an unknown name is an error in the page.
  const epipolar = await browser.newPage({ viewport: { width: 960, height: 540 } });
  epipolar.on("console", (m) => {
    if (m.type() === "error" || /validation|uncaptured|GPU error/i.test(m.text())) fail(`?method=epipolar console: ${m.text()}`);
  });
  epipolar.on("pageerror", (e) => fail(`?method=epipolar: uncaught in the page: ${e.message}`));
  const epipolarFrame = epipolar.waitForEvent("console", { predicate: (m) => m.text().startsWith("vrsm view: first frame"), timeout: 120000 });
  await epipolar.goto(`${url}?offscreen&method=epipolar`);
  const epipolarFirst = (await epipolarFrame).text();
  if (!epipolarFirst.includes("(epipolar)")) fail(`?method=epipolar: ${epipolarFirst}`);
  await epipolar.waitForTimeout(1000);
  const epipolarImage = await capture(epipolar);
  const epipolarScene = regionStats(epipolarImage, 0, epipolarImage.width - 300);
  console.log(`the page's frame with ?method=epipolar: scene mean ${epipolarScene.mean.toFixed(1)} sd ${epipolarScene.sd.toFixed(1)}`);
  if (!(epipolarScene.sd > 2 && epipolarScene.mean > 1)) fail("?method=epipolar: the scene view is blank");
  await epipolar.close();
  // The canvas, as a user's page presents to it: its first frame and a few seconds of frames without an
  // error. (Nothing is read back: this headless Chromium cannot map a buffer on a device that presented.)
  const presented = await browser.newPage({ viewport: { width: 960, height: 540 } });
  presented.on("console", (m) => {
    if (m.type() === "error" || /validation|uncaptured|GPU error/i.test(m.text())) fail(`the canvas page's console: ${m.text()}`);
  });
  presented.on("pageerror", (e) => fail(`the canvas page: uncaught: ${e.message}`));
  const presentedFrame = presented.waitForEvent("console", { predicate: (m) => m.text().startsWith("vrsm view: first frame"), timeout: 120000 });
  await presented.goto(url);
  await presentedFrame;
  await presented.waitForTimeout(3000);
  console.log("the canvas page presented its frames for 3 s without an error");
  await presented.close();
  const unknown = await browser.newPage();
  await unknown.goto(`${url}?method=nonsense`);
  const unknownText = await unknown.waitForFunction(() => {
    const e = document.getElementById("vrsm-error");
    return e && e.textContent.includes("nonsense") ? e.textContent : null;
  }, null, { timeout: 60000 }).then((h) => h.jsonValue(), () => null);
  console.log(`?method=nonsense says: ${unknownText}`);
  if (!unknownText || !/no GPU method is named "nonsense" \(methods: .*epipolar/.test(unknownText)) fail(`?method=nonsense: ${unknownText}`);
  await unknown.close();

  // Every GPU method against the native renderer.
  const methods = await page.evaluate(() => window.vrsm.gpu_methods());
  console.log(`\nin-scatter of the paper scene at ${width}x${height}, page against native (PSNR, peak = native maximum):`);
  for (const method of methods) {
    const native = path.join(args.page, `native-${method}.pfm`);
    try {
      execFileSync(args.vrsm, ["render", "--renderer", "gpu", "--scene", "paper", "--method", method, "--size", `${width}x${height}`,
                               "--aov", "inscatter", "--out", native], { stdio: "pipe" });
    } catch (e) {
      fail(`${method}: vrsm render failed: ${e.stderr}`);
      continue;
    }
    const reference = readPfm(native);
    let browserPixels;
    const t = Date.now();
    try {
      browserPixels = await page.evaluate(async ([m, w, h]) => Array.from(await window.vrsm.render_inscatter(m, w, h)), [method, width, height]);
    } catch (e) {
      const why = e.message.replace(/^page.evaluate: /, "").split("\n")[0];
      fail(`${method}: the page could not render it: ${why}`);
      continue;
    }
    const psnr = comparePsnr(browserPixels, reference, width, height);
    const verdict = psnr >= minPsnr ? "ok" : `below ${minPsnr} dB`;
    const seconds = ((Date.now() - t) / 1000).toFixed(1);
    console.log(`  ${method.padEnd(12)} ${psnr === Infinity ? "identical" : psnr.toFixed(1) + " dB"}  (${seconds} s in the page)  ${verdict}`);
    if (!(psnr >= minPsnr)) fail(`${method}: PSNR ${psnr.toFixed(1)} dB against the native image`);
  }
  // A browser without WebGPU: a message in the page, not a blank canvas.
  const plain = await chromium.launch({ executablePath: chromiumPath, headless: true,
    args: ["--no-sandbox", "--disable-webgpu", "--disable-background-networking", "--no-first-run"] });
  try {
    const bare = await plain.newPage();
    await bare.goto(url);
    const shown = await bare.waitForFunction(() => {
      const e = document.getElementById("vrsm-error");
      return getComputedStyle(e).display !== "none" && e.textContent;
    }, null, { timeout: 30000 }).then((h) => h.jsonValue());
    console.log(`\nwithout WebGPU the page says: ${shown}`);
    if (!/no WebGPU/.test(shown)) fail(`without WebGPU the page says: ${shown}`);
  } finally {
    await plain.close();
  }
  status = failures.length === 0 ? 0 : 1;
} catch (e) {
  fail(`${e.stack || e}`);
} finally {
  await browser.close();
  server.close();
}
console.log(failures.length === 0 ? "\nweb test: passed" : `\nweb test: ${failures.length} failure(s)`);
process.exit(status);

/// A PFM file (as `vrsm render` writes it: "PF", width height, a negative scale for little-endian, rows
/// bottom to top) as RGB floats, rows top to bottom.
function readPfm(file) {
  const data = fs.readFileSync(file);
  let at = 0;
  const token = () => {
    while (/\s/.test(String.fromCharCode(data[at]))) at++;
    const start = at;
    while (!/\s/.test(String.fromCharCode(data[at]))) at++;
    return data.subarray(start, at).toString();
  };
  const magic = token(), w = Number(token()), h = Number(token()), scale = Number(token());
  at++;
  if (magic !== "PF" || !(scale < 0)) throw new Error(`${file}: not a little-endian colour PFM`);
  const rgb = new Float32Array(w * h * 3);
  for (let y = 0; y < h; y++) {
    for (let i = 0; i < w * 3; i++) rgb[y * w * 3 + i] = data.readFloatLE(at + ((h - 1 - y) * w * 3 + i) * 4);
  }
  return { w, h, rgb };
}

function comparePsnr(rgba, reference, w, h) {
  if (reference.w !== w || reference.h !== h || rgba.length !== w * h * 4) {
    throw new Error(`sizes differ: page ${rgba.length / 4} pixels, native ${reference.w}x${reference.h}`);
  }
  let peak = 0, sum = 0;
  for (let p = 0; p < w * h; p++) {
    for (let c = 0; c < 3; c++) {
      const a = rgba[p * 4 + c], b = reference.rgb[p * 3 + c];
      if (!Number.isFinite(a)) return -Infinity;
      peak = Math.max(peak, b);
      sum += (a - b) * (a - b);
    }
  }
  const mse = sum / (w * h * 3);
  return mse === 0 ? Infinity : 10 * Math.log10((peak * peak) / mse);
}

/// A frame the viewer shows, read back in the page.
async function capture(page) {
  const [width, height, rgba] = await page.evaluate(async () => {
    window.vrsm.request_capture();
    for (;;) {
      const frame = window.vrsm.take_capture();
      if (frame) return [frame[0], frame[1], Array.from(frame[2])];
      await new Promise((ok) => setTimeout(ok, 50));
    }
  });
  return { width, height, rgba: Uint8Array.from(rgba) };
}

function samePixels(a, b) {
  return a.width === b.width && a.height === b.height && a.rgba.every((v, i) => v === b.rgba[i]);
}

/// RGBA8 rows as a PNG file.
function encodePng({ width, height, rgba }) {
  const chunk = (type, body) => {
    const head = Buffer.alloc(8);
    head.writeUInt32BE(body.length, 0);
    head.write(type, 4, "ascii");
    const crc = Buffer.alloc(4);
    crc.writeUInt32BE(zlib.crc32(Buffer.concat([head.subarray(4), body])), 0);
    return Buffer.concat([head, body, crc]);
  };
  const ihdr = Buffer.alloc(13);
  ihdr.writeUInt32BE(width, 0);
  ihdr.writeUInt32BE(height, 4);
  ihdr.set([8, 6, 0, 0, 0], 8);
  const raw = Buffer.alloc((width * 4 + 1) * height);
  for (let y = 0; y < height; y++) raw.set(rgba.subarray(y * width * 4, (y + 1) * width * 4), y * (width * 4 + 1) + 1);
  return Buffer.concat([Buffer.from([137, 80, 78, 71, 13, 10, 26, 10]), chunk("IHDR", ihdr),
                        chunk("IDAT", zlib.deflateSync(raw)), chunk("IEND", Buffer.alloc(0))]);
}

/// Mean and standard deviation of the luminance of the columns [x0, x1).
function regionStats(image, x0, x1) {
  let n = 0, sum = 0, sum2 = 0;
  for (let y = 0; y < image.height; y++) {
    for (let x = x0; x < x1; x++) {
      const i = (y * image.width + x) * 4;
      const l = 0.2126 * image.rgba[i] + 0.7152 * image.rgba[i + 1] + 0.0722 * image.rgba[i + 2];
      n++; sum += l; sum2 += l * l;
    }
  }
  const mean = sum / n;
  return { mean, sd: Math.sqrt(Math.max(0, sum2 / n - mean * mean)) };
}
