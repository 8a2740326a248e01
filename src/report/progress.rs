//! A one-line progress indicator on stderr for long runs (only when stderr is
//! a terminal, so logs and CI output stay clean).

use std::io::{IsTerminal, Write};
use std::time::Instant;

/// A progress bar with elapsed time and an estimate of the time left.
pub struct Progress {
    label: String,
    enabled: bool,
    start: Instant,
    last_percent: i64,
}

impl Progress {
    /// A bar labelled `label`, drawn only when `quiet` is false and stderr is a terminal.
    pub fn new(label: &str, quiet: bool) -> Progress {
        Progress {
            label: label.to_string(),
            enabled: !quiet && std::io::stderr().is_terminal(),
            start: Instant::now(),
            last_percent: -1,
        }
    }

    /// Show the fraction done (0…1).
    pub fn update(&mut self, fraction: f64) {
        let pct = (fraction * 100.0).floor() as i64;
        if !self.enabled || pct == self.last_percent {
            return;
        }
        self.last_percent = pct;
        let width = 30;
        let filled = ((fraction * width as f64).round() as usize).min(width);
        let elapsed = self.start.elapsed().as_secs_f64();
        let eta = if fraction > 0.0 {
            elapsed * (1.0 - fraction) / fraction
        } else {
            0.0
        };
        eprint!(
            "\r{} [{}{}] {:>3}%  {:.1} s, ~{:.1} s left ",
            self.label,
            "#".repeat(filled),
            "-".repeat(width - filled),
            pct,
            elapsed,
            eta
        );
        let _ = std::io::stderr().flush();
    }

    /// End the bar's line.
    pub fn finish(&mut self) {
        if self.enabled {
            eprintln!();
        }
    }
}
