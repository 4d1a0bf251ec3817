//! A small PNG plotter for `vrsm bench --plot`: line charts with axes, ticks and labels drawn with a
//! built-in 3×5 pixel font, so that no font files are needed.

use std::path::Path;

use anyhow::Result;

/// 3×5 glyphs, rows top to bottom, 3 bits per row (MSB = left).
fn glyph(c: char) -> [u8; 5] {
    match c.to_ascii_lowercase() {
        '0' => [7, 5, 5, 5, 7],
        '1' => [2, 6, 2, 2, 7],
        '2' => [7, 1, 7, 4, 7],
        '3' => [7, 1, 7, 1, 7],
        '4' => [5, 5, 7, 1, 1],
        '5' => [7, 4, 7, 1, 7],
        '6' => [7, 4, 7, 5, 7],
        '7' => [7, 1, 1, 1, 1],
        '8' => [7, 5, 7, 5, 7],
        '9' => [7, 5, 7, 1, 7],
        'a' => [2, 5, 7, 5, 5],
        'b' => [6, 5, 6, 5, 6],
        'c' => [7, 4, 4, 4, 7],
        'd' => [6, 5, 5, 5, 6],
        'e' => [7, 4, 6, 4, 7],
        'f' => [7, 4, 6, 4, 4],
        'g' => [7, 4, 5, 5, 7],
        'h' => [5, 5, 7, 5, 5],
        'i' => [7, 2, 2, 2, 7],
        'j' => [1, 1, 1, 5, 7],
        'k' => [5, 5, 6, 5, 5],
        'l' => [4, 4, 4, 4, 7],
        'm' => [5, 7, 7, 5, 5],
        'n' => [6, 5, 5, 5, 5],
        'o' => [7, 5, 5, 5, 7],
        'p' => [7, 5, 7, 4, 4],
        'q' => [7, 5, 5, 7, 1],
        'r' => [6, 5, 6, 5, 5],
        's' => [7, 4, 7, 1, 7],
        't' => [7, 2, 2, 2, 2],
        'u' => [5, 5, 5, 5, 7],
        'v' => [5, 5, 5, 5, 2],
        'w' => [5, 5, 7, 7, 5],
        'x' => [5, 5, 2, 5, 5],
        'y' => [5, 5, 2, 2, 2],
        'z' => [7, 1, 2, 4, 7],
        '.' => [0, 0, 0, 0, 2],
        '-' => [0, 0, 7, 0, 0],
        ':' => [0, 2, 0, 2, 0],
        '/' => [1, 1, 2, 4, 4],
        '(' => [2, 4, 4, 4, 2],
        ')' => [2, 1, 1, 1, 2],
        '%' => [5, 1, 2, 4, 5],
        '*' => [5, 2, 5, 0, 0],
        _ => [0; 5],
    }
}

pub struct Canvas {
    pub width: u32,
    pub height: u32,
    pixels: Vec<[u8; 3]>,
}

/// One data series of a chart.
pub struct Series<'a> {
    pub label: &'a str,
    pub color: [u8; 3],
    /// Joined in the order of x and marked with squares.
    pub points: Vec<(f64, f64)>,
    /// Drawn as small dots, not joined.
    pub dots: Vec<(f64, f64)>,
    /// Ringed in black (points of `points` or `dots` to single out).
    pub ringed: Vec<(f64, f64)>,
}

impl<'a> Series<'a> {
    /// A series of joined points only.
    pub fn line(label: &'a str, color: [u8; 3], points: Vec<(f64, f64)>) -> Self {
        Self { label, color, points, dots: Vec::new(), ringed: Vec::new() }
    }
}

/// How an axis maps its values.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scale {
    /// Linear, ticked at five even places.
    Linear,
    /// Logarithmic, ticked at the data's values (step counts).
    LogAtData,
    /// Logarithmic, ticked at 1, 2 and 5 times the powers of ten (times and errors spanning decades); values
    /// that are not positive are left out.
    LogDecades,
}

impl Scale {
    fn is_log(self) -> bool {
        self != Scale::Linear
    }

    fn map(self, v: f64) -> f64 {
        if self.is_log() {
            v.max(1e-300).log10()
        } else {
            v
        }
    }

    /// Whether `v` can be drawn on the axis.
    fn shows(self, v: f64) -> bool {
        v.is_finite() && (self != Scale::LogDecades || v > 0.0)
    }

    fn label(self, v: f64) -> String {
        match self {
            Scale::LogDecades => format_log_tick(v),
            _ => format_tick(v),
        }
    }

    /// Tick values over the mapped range `[lo, hi]`, with `data` the values drawn.
    fn ticks(self, lo: f64, hi: f64, data: &[f64]) -> Vec<f64> {
        match self {
            Scale::Linear => (0..=4).map(|k| lo + (hi - lo) * k as f64 / 4.0).collect(),
            Scale::LogAtData => {
                let mut v = data.to_vec();
                v.sort_by(f64::total_cmp);
                v.dedup();
                v
            }
            Scale::LogDecades => {
                let decades = lo.floor() as i32..=hi.ceil() as i32;
                let within = |v: &f64| (lo - 1e-9..=hi + 1e-9).contains(&v.log10());
                let all: Vec<f64> =
                    (decades.clone()).flat_map(|k| [1.0, 2.0, 5.0].map(|m| m * 10f64.powi(k))).filter(within).collect();
                let ones: Vec<f64> = decades.map(|k| 10f64.powi(k)).filter(within).collect();
                match (all.len(), ones.len()) {
                    (n, _) if (2..=10).contains(&n) => all,
                    (_, n) if n >= 2 => ones,
                    _ => vec![10f64.powf(lo), 10f64.powf(hi)],
                }
            }
        }
    }
}

/// A chart's placement and axes.
pub struct Chart<'a> {
    pub x0: u32,
    pub y0: u32,
    pub width: u32,
    pub height: u32,
    pub title: &'a str,
    pub x_label: &'a str,
    pub y_label: &'a str,
    pub x_scale: Scale,
    pub y_scale: Scale,
}

const SCALE: i64 = 2;

impl Canvas {
    pub fn new(width: u32, height: u32) -> Self {
        Self { width, height, pixels: vec![[255, 255, 255]; (width * height) as usize] }
    }

    fn set(&mut self, x: i64, y: i64, c: [u8; 3]) {
        if x >= 0 && y >= 0 && (x as u32) < self.width && (y as u32) < self.height {
            self.pixels[(y as u32 * self.width + x as u32) as usize] = c;
        }
    }

    pub fn rect(&mut self, x: i64, y: i64, w: i64, h: i64, c: [u8; 3]) {
        for yy in y..y + h {
            for xx in x..x + w {
                self.set(xx, yy, c);
            }
        }
    }

    pub fn line(&mut self, (x0, y0): (f64, f64), (x1, y1): (f64, f64), c: [u8; 3], thick: i64) {
        let n = ((x1 - x0).abs().max((y1 - y0).abs()) as usize).max(1);
        for i in 0..=n {
            let t = i as f64 / n as f64;
            let (x, y) = (x0 + (x1 - x0) * t, y0 + (y1 - y0) * t);
            self.rect(x as i64 - thick / 2, y as i64 - thick / 2, thick, thick, c);
        }
    }

    pub fn text(&mut self, x: i64, y: i64, s: &str, c: [u8; 3]) {
        for (i, ch) in s.chars().enumerate() {
            let g = glyph(ch);
            for (row, bits) in g.iter().enumerate() {
                for col in 0..3 {
                    if bits & (4 >> col) != 0 {
                        self.rect(x + (i as i64 * 4 + col) * SCALE, y + row as i64 * SCALE, SCALE, SCALE, c);
                    }
                }
            }
        }
    }

    pub fn text_width(s: &str) -> i64 {
        s.chars().count() as i64 * 4 * SCALE
    }

    /// Draws a line chart of `series` into `chart`'s rectangle.
    pub fn chart(&mut self, chart: &Chart, series: &[Series]) {
        let black = [30, 30, 30];
        let grey = [220, 220, 220];
        let (left, top) = (chart.x0 as i64 + 70, chart.y0 as i64 + 48);
        let (w, h) = (chart.width as i64 - 90, chart.height as i64 - 98);
        let (sx, sy) = (chart.x_scale, chart.y_scale);
        let shown = |p: &(f64, f64)| sx.shows(p.0) && sy.shows(p.1);
        let all: Vec<(f64, f64)> =
            series.iter().flat_map(|s| s.points.iter().chain(&s.dots).copied()).filter(shown).collect();
        if all.is_empty() {
            return;
        }
        let (mut xmin, mut xmax) =
            all.iter().fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(sx.map(p.0)), b.max(sx.map(p.0))));
        let (mut ymin, mut ymax) =
            all.iter().fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(sy.map(p.1)), b.max(sy.map(p.1))));
        if xmax - xmin < 1e-9 {
            xmin -= 1.0;
            xmax += 1.0;
        }
        if ymax - ymin < 1e-9 {
            ymin -= 1.0;
            ymax += 1.0;
        }
        if sx == Scale::LogDecades {
            let pad = 0.04 * (xmax - xmin);
            (xmin, xmax) = (xmin - pad, xmax + pad);
        }
        let pad = 0.08 * (ymax - ymin);
        // Non-negative data (times, dB) keeps a non-negative linear axis.
        ymin = if ymin >= 0.0 && !sy.is_log() { (ymin - pad).max(0.0) } else { ymin - pad };
        ymax += pad;
        let px = |x: f64| left as f64 + (sx.map(x) - xmin) / (xmax - xmin) * w as f64;
        let py = |y: f64| (top + h) as f64 - (sy.map(y) - ymin) / (ymax - ymin) * h as f64;
        let ys: Vec<f64> = match sy {
            // Linear ticks are values already.
            Scale::Linear => sy.ticks(ymin, ymax, &[]),
            _ => sy.ticks(ymin, ymax, &all.iter().map(|p| p.1).collect::<Vec<_>>()),
        };
        for y in ys {
            let yy = py(y);
            self.line((left as f64, yy), ((left + w) as f64, yy), grey, 1);
            let label = sy.label(y);
            self.text(left - 8 - Canvas::text_width(&label), yy as i64 - 5, &label, black);
        }
        let xs: Vec<f64> = match sx {
            Scale::Linear => sx.ticks(xmin, xmax, &[]),
            _ => sx.ticks(xmin, xmax, &all.iter().map(|p| p.0).collect::<Vec<_>>()),
        };
        for x in xs {
            let xx = px(x);
            self.line((xx, top as f64), (xx, (top + h) as f64), grey, 1);
            let label = sx.label(x);
            self.text(xx as i64 - Canvas::text_width(&label) / 2, top + h + 8, &label, black);
        }
        self.line((left as f64, top as f64), (left as f64, (top + h) as f64), black, 2);
        self.line((left as f64, (top + h) as f64), ((left + w) as f64, (top + h) as f64), black, 2);
        self.text(left, chart.y0 as i64 + 6, chart.title, black);
        self.text(left + w / 2 - Canvas::text_width(chart.x_label) / 2, top + h + 28, chart.x_label, black);
        self.text(chart.x0 as i64 + 4, chart.y0 as i64 + 26, chart.y_label, black);
        let to_px = |v: &[(f64, f64)]| -> Vec<(f64, f64)> {
            let mut data: Vec<(f64, f64)> = v.iter().copied().filter(shown).collect();
            data.sort_by(|a, b| a.0.total_cmp(&b.0));
            data.iter().map(|&(x, y)| (px(x), py(y))).collect()
        };
        for (i, s) in series.iter().enumerate() {
            for p in to_px(&s.ringed) {
                self.rect(p.0 as i64 - 7, p.1 as i64 - 7, 15, 15, black);
                self.rect(p.0 as i64 - 5, p.1 as i64 - 5, 11, 11, [255, 255, 255]);
            }
            for p in to_px(&s.dots) {
                self.rect(p.0 as i64 - 2, p.1 as i64 - 2, 5, 5, s.color);
            }
            let pts = to_px(&s.points);
            for pair in pts.windows(2) {
                self.line(pair[0], pair[1], s.color, 3);
            }
            for p in &pts {
                self.rect(p.0 as i64 - 4, p.1 as i64 - 4, 9, 9, s.color);
            }
            let ly = top + 6 + i as i64 * 16;
            self.rect(left + w - 150, ly, 12, 10, s.color);
            self.text(left + w - 132, ly, s.label, black);
        }
    }

    /// Writes the canvas as PNG (temporary file, then rename).
    pub fn save(&self, path: &Path) -> Result<()> {
        let bytes: Vec<u8> = self.pixels.iter().flatten().copied().collect();
        let image = vrsm::image_io::Image::new(
            self.width,
            self.height,
            bytes.chunks(3).map(|c| glam::Vec3::new(c[0] as f32, c[1] as f32, c[2] as f32) / 255.0).collect(),
        );
        vrsm::image_io::OutputFile::create(path)?.commit_srgb8(&image)
    }
}

/// A short tick label.
pub fn format_tick(v: f64) -> String {
    let a = v.abs();
    if a >= 100.0 || v == 0.0 {
        format!("{v:.0}")
    } else if a >= 10.0 {
        format!("{v:.1}")
    } else {
        format!("{v:.2}")
    }
}

/// A tick label of a logarithmic axis: a short decimal from 0.01 to 10⁵, else a power of ten (`2e-3`).
pub fn format_log_tick(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 || (1e-2..1e5).contains(&a) {
        let s = format!("{v:.2}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        return s.to_string();
    }
    let e = a.log10().floor() as i32;
    let m = v / 10f64.powi(e);
    format!("{}e{e}", format_log_tick(m))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chart_draws_series_and_labels() {
        let mut c = Canvas::new(400, 300);
        let chart = Chart {
            x0: 0,
            y0: 0,
            width: 400,
            height: 300,
            title: "t",
            x_label: "steps",
            y_label: "ms",
            x_scale: Scale::LogAtData,
            y_scale: Scale::Linear,
        };
        c.chart(&chart, &[Series::line("radial", [200, 0, 0], vec![(128.0, 2.0), (1024.0, 5.0)])]);
        assert!(c.pixels.contains(&[200, 0, 0]), "series colour drawn");
        assert!(c.pixels.iter().filter(|p| **p == [30, 30, 30]).count() > 100, "axes and text drawn");
        assert_eq!(format_tick(1234.5), "1234");
        assert_eq!(format_tick(2.345), "2.35");
    }
}
