//! The timing loop the benches share (each bench includes this file with
//! `mod common;`).

use std::time::Instant;

/// (median, min, max) seconds per call of `f`: a batch calibrated to about
/// 0.3 s, then 7 timed batches.
#[allow(dead_code)] // not every bench that includes this file uses it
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

/// Seconds per call of every case, in rounds: each case's batch is
/// calibrated once to about `target` s, then each round times one batch of
/// every case in turn. A drift of the machine's speed (another process, a
/// frequency change) then hits all cases of a round alike, and a ratio of
/// two cases taken round by round cancels it, where the ratio of two
/// medians measured minutes apart does not. Returns `samples[case][round]`.
#[allow(dead_code)] // not every bench that includes this file uses it
pub fn interleaved(cases: &mut [Box<dyn FnMut() + '_>], rounds: usize, target: f64) -> Vec<Vec<f64>> {
    let batches: Vec<usize> = cases
        .iter_mut()
        .map(|f| {
            let mut batch = 1usize;
            loop {
                let t0 = Instant::now();
                for _ in 0..batch {
                    f();
                }
                let spent = t0.elapsed().as_secs_f64();
                if spent > target / 4.0 {
                    break ((batch as f64 * target / spent).ceil() as usize).max(1);
                }
                batch *= 4;
            }
        })
        .collect();
    let mut samples = vec![Vec::with_capacity(rounds); cases.len()];
    for _ in 0..rounds {
        for (k, f) in cases.iter_mut().enumerate() {
            let t0 = Instant::now();
            for _ in 0..batches[k] {
                f();
            }
            samples[k].push(t0.elapsed().as_secs_f64() / batches[k] as f64);
        }
    }
    samples
}

/// (median, min, max) of `v`.
#[allow(dead_code)]
pub fn spread(v: &[f64]) -> (f64, f64, f64) {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    (s[s.len() / 2], s[0], s[s.len() - 1])
}
