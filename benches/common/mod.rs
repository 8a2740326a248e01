//! The timing loop the benches share (each bench includes this file with
//! `mod common;`).

use std::time::Instant;

/// (median, min, max) seconds per call of `f`: a batch calibrated to about
/// 0.3 s, then 7 timed batches.
pub fn time_per_call(mut f: impl FnMut()) -> (f64, f64, f64) {
    let mut batch = 1usize;
    loop {
        let t0 = Instant::now();
        for _ in 0..batch {
            f();
        }
        if t0.elapsed().as_secs_f64() > 0.05 {
            break;
        }
        batch *= 4;
    }
    batch = (batch as f64 * 0.3 / 0.05).ceil() as usize;
    let mut samples: Vec<f64> = (0..7)
        .map(|_| {
            let t0 = Instant::now();
            for _ in 0..batch {
                f();
            }
            t0.elapsed().as_secs_f64() / batch as f64
        })
        .collect();
    samples.sort_by(f64::total_cmp);
    (samples[3], samples[0], samples[6])
}
