//! Plots of a closed-loop run (placeholder until the SVG writer lands).

use crate::error::Result;
use crate::sim::closed_loop::{RunLog, Setup};
use std::path::Path;

pub fn write_plots(_dir: &Path, _setup: &Setup, _log: &RunLog) -> Result<()> {
    Ok(())
}
