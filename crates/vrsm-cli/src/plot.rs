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
    pub points: Vec<(f64, f64)>,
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
    pub log_x: bool,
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
        let all: Vec<(f64, f64)> = series
            .iter()
            .flat_map(|s| s.points.iter().copied())
            .filter(|p| p.0.is_finite() && p.1.is_finite())
            .collect();
        if all.is_empty() {
            return;
        }
        let fx = |x: f64| if chart.log_x { x.max(1e-12).log2() } else { x };
        let (mut xmin, mut xmax) = all.iter().fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(fx(p.0)), b.max(fx(p.0))));
        let (mut ymin, mut ymax) = all.iter().fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(p.1), b.max(p.1)));
        if xmax - xmin < 1e-9 {
            xmin -= 1.0;
            xmax += 1.0;
        }
        if ymax - ymin < 1e-9 {
            ymin -= 1.0;
            ymax += 1.0;
        }
        let pad = 0.08 * (ymax - ymin);
        // Non-negative data (times, dB) keeps a non-negative axis.
        ymin = if ymin >= 0.0 { (ymin - pad).max(0.0) } else { ymin - pad };
        ymax += pad;
        let px = |x: f64| left as f64 + (fx(x) - xmin) / (xmax - xmin) * w as f64;
        let py = |y: f64| (top + h) as f64 - (y - ymin) / (ymax - ymin) * h as f64;
        for k in 0..=4 {
            let y = ymin + (ymax - ymin) * k as f64 / 4.0;
            let yy = py(y);
            self.line((left as f64, yy), ((left + w) as f64, yy), grey, 1);
            let label = format_tick(y);
            self.text(left - 8 - Canvas::text_width(&label), yy as i64 - 5, &label, black);
        }
        // Log axes tick at the data (step counts); linear axes at five even positions.
        let xs: Vec<f64> = if chart.log_x {
            let mut xs: Vec<f64> = all.iter().map(|p| p.0).collect();
            xs.sort_by(f64::total_cmp);
            xs.dedup();
            xs
        } else {
            (0..=4).map(|k| xmin + (xmax - xmin) * k as f64 / 4.0).collect()
        };
        for x in xs {
            let xx = px(x);
            self.line((xx, top as f64), (xx, (top + h) as f64), grey, 1);
            let label = format_tick(x);
            self.text(xx as i64 - Canvas::text_width(&label) / 2, top + h + 8, &label, black);
        }
        self.line((left as f64, top as f64), (left as f64, (top + h) as f64), black, 2);
        self.line((left as f64, (top + h) as f64), ((left + w) as f64, (top + h) as f64), black, 2);
        self.text(left, chart.y0 as i64 + 6, chart.title, black);
        self.text(left + w / 2 - Canvas::text_width(chart.x_label) / 2, top + h + 28, chart.x_label, black);
        self.text(chart.x0 as i64 + 4, chart.y0 as i64 + 26, chart.y_label, black);
        for (i, s) in series.iter().enumerate() {
            let mut data: Vec<(f64, f64)> =
                s.points.iter().copied().filter(|p| p.0.is_finite() && p.1.is_finite()).collect();
            data.sort_by(|a, b| a.0.total_cmp(&b.0));
            let pts: Vec<(f64, f64)> = data.iter().map(|&(x, y)| (px(x), py(y))).collect();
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chart_draws_series_and_labels() {
        let mut c = Canvas::new(400, 300);
        let chart =
            Chart { x0: 0, y0: 0, width: 400, height: 300, title: "t", x_label: "steps", y_label: "ms", log_x: true };
        c.chart(&chart, &[Series { label: "radial", color: [200, 0, 0], points: vec![(128.0, 2.0), (1024.0, 5.0)] }]);
        assert!(c.pixels.contains(&[200, 0, 0]), "series colour drawn");
        assert!(c.pixels.iter().filter(|p| **p == [30, 30, 30]).count() > 100, "axes and text drawn");
        assert_eq!(format_tick(1234.5), "1234");
        assert_eq!(format_tick(2.345), "2.35");
    }
}
