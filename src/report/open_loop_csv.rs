//! `OUT/open_loop.csv` of `compare --open-loop`: both plants' joint states
//! at every step of the last substep count.

use super::output::CsvOut;
use crate::error::Result;
use crate::model::numbered;
use crate::sim::open_loop::OpenLoopResult;
use std::path::Path;

/// Write `DIR/open_loop.csv`: t, engine_q*, engine_qd*, analytic_q*, analytic_qd*.
pub fn write_csv(res: &OpenLoopResult, n: usize, path: &Path) -> Result<()> {
    let mut header = vec!["t".to_string()];
    for side in ["engine", "analytic"] {
        header.extend(numbered(&format!("{side}_q"), n));
        header.extend(numbered(&format!("{side}_qd"), n));
    }
    let mut csv = CsvOut::create(path, &header)?;
    let mut row = Vec::with_capacity(header.len());
    for k in 0..res.t.len() {
        row.clear();
        row.push(res.t[k]);
        for s in [&res.engine[k], &res.analytic[k]] {
            row.extend(s.q.iter());
            row.extend(s.qd.iter());
        }
        csv.row(&row)?;
    }
    csv.commit()
}
