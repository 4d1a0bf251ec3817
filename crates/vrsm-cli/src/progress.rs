//! A progress bar that appears only on renders that take more than a moment, and only on a terminal.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// Delay before the bar is drawn.
const SHOW_AFTER: Duration = Duration::from_millis(1500);

pub struct Progress {
    bar: Option<ProgressBar>,
    start: Instant,
    shown: AtomicBool,
}

impl Progress {
    /// A bar over `total` units; `enabled = false` gives a silent one.
    pub fn new(label: &str, total: u64, enabled: bool) -> Self {
        let bar = enabled.then(|| {
            let bar = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::hidden());
            bar.set_style(
                ProgressStyle::with_template("{msg} [{bar:40}] {percent}% ({elapsed} elapsed, eta {eta})")
                    .expect("static template")
                    .progress_chars("=> "),
            );
            bar.set_message(label.to_string());
            bar
        });
        Self { bar, start: Instant::now(), shown: AtomicBool::new(false) }
    }

    pub fn inc(&self, n: u64) {
        let Some(bar) = &self.bar else { return };
        bar.inc(n);
        if !self.shown.load(Ordering::Relaxed)
            && self.start.elapsed() > SHOW_AFTER
            && !self.shown.swap(true, Ordering::Relaxed)
        {
            bar.set_draw_target(ProgressDrawTarget::stderr());
        }
    }

    pub fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}

/// The CPU renderer's progress on the terminal: a [`Progress`] bar per render, when `enabled`.
pub struct TerminalProgress {
    enabled: bool,
    bar: std::sync::Mutex<Option<Progress>>,
}

impl TerminalProgress {
    pub fn new(enabled: bool) -> Self {
        Self { enabled, bar: std::sync::Mutex::new(None) }
    }

    fn with(&self, f: impl FnOnce(&mut Option<Progress>)) {
        f(&mut self.bar.lock().unwrap_or_else(|p| p.into_inner()));
    }
}

impl vrsm::cpu::ProgressSink for TerminalProgress {
    fn start(&self, label: &str, total: u64) {
        let enabled = self.enabled;
        self.with(|bar| *bar = Some(Progress::new(label, total, enabled)));
    }

    fn advance(&self, n: u64) {
        self.with(|bar| {
            if let Some(b) = bar {
                b.inc(n)
            }
        });
    }

    fn finish(&self) {
        self.with(|bar| {
            if let Some(b) = bar.take() {
                b.finish()
            }
        });
    }
}
