//! A one-line progress indicator on stderr for long runs (only when stderr is
//! a terminal, so logs and CI output stay clean).

use crate::error::Result;
use crate::sim::closed_loop::{LogRow, RowSink};
use std::io::{IsTerminal, Write};
use std::time::Instant;

/// The bar: label, fraction done, wall time and its estimate left, and —
/// for a closed-loop run — the simulated time and the current ‖e‖.
pub struct Progress {
    label: String,
    enabled: bool,
    start: Instant,
    last_percent: i64,
    /// Simulated time (s) and true ‖e‖ (m) of the last control instant seen.
    sim: Option<(f64, f64)>,
}

impl Progress {
    /// A bar labelled `label`, drawn only when `quiet` is false and stderr is a terminal.
    pub fn new(label: &str, quiet: bool) -> Progress {
        Progress {
            label: label.to_string(),
            enabled: !quiet && std::io::stderr().is_terminal(),
            start: Instant::now(),
            last_percent: -1,
            sim: None,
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
        // No estimate before the first work is done (it would read ~0.0 s).
        let eta = if fraction > 0.0 {
            format!(", ~{:.1} s left", elapsed * (1.0 - fraction) / fraction)
        } else {
            String::new()
        };
        let sim = self
            .sim
            .map_or(String::new(), |(t, e)| format!("  t = {t:.2} s, ‖e‖ = {e:.2e} m"));
        eprint!(
            "\r{} [{}{}] {:>3}%{sim}  {:.1} s{eta} ",
            self.label,
            "#".repeat(filled),
            "-".repeat(width - filled),
            pct,
            elapsed,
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

/// Feeds the bar from the loop's rows: the fraction of `duration` (s)
/// simulated, the simulated time and the current ‖e‖.
pub struct RunProgress<'a> {
    /// The bar to update.
    pub bar: &'a mut Progress,
    /// The run's simulated duration (s): the fraction done is t / duration.
    pub duration: f64,
}

impl RowSink for RunProgress<'_> {
    fn row(&mut self, r: &LogRow) -> Result<()> {
        self.bar.sim = Some((r.t, r.e.norm()));
        self.bar.update((r.t / self.duration).clamp(0.0, 1.0));
        Ok(())
    }
    fn reads_clearance(&self) -> bool {
        false
    }
}
