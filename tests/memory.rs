//! Memory does not grow with the duration (issue: a 300 s run held 235 MB,
//! `duration = 99000` aborted on a 38 GB allocation): the loop keeps no
//! rows, log.csv is streamed, the plot traces are bounded. Measured with a
//! counting global allocator (this test binary only): the peak of live heap
//! bytes during a run, above what was live before it.

use std::alloc::{GlobalAlloc, Layout, System};
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};
use tsm_testbed::report::run_report::run_into;
use tsm_testbed::scenario::Scenario;
use tsm_testbed::sim::closed_loop::{self, Setup};

struct Counting;

static LIVE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let p = unsafe { System.alloc(layout) };
        if !p.is_null() {
            let now = LIVE.fetch_add(layout.size(), Ordering::SeqCst) + layout.size();
            PEAK.fetch_max(now, Ordering::SeqCst);
        }
        p
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) };
        LIVE.fetch_sub(layout.size(), Ordering::SeqCst);
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

/// The counters are global: one test at a time (each takes this first).
static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn alone() -> std::sync::MutexGuard<'static, ()> {
    ONE_AT_A_TIME.lock().unwrap_or_else(|p| p.into_inner())
}

/// Peak live heap bytes while `f` runs, above those live when it starts.
fn peak_during(f: impl FnOnce()) -> usize {
    let base = LIVE.load(Ordering::SeqCst);
    PEAK.store(base, Ordering::SeqCst);
    f();
    PEAK.load(Ordering::SeqCst).saturating_sub(base)
}

fn default_for(seconds: f64) -> Setup {
    let mut sc = Scenario::load(Path::new("scenarios/default.toml")).unwrap();
    sc.duration = seconds;
    Setup::new(&sc).unwrap()
}

/// The default run (engine plant) with its whole report — log.csv of every
/// step, summary.json, the five plots — at 10 s and at 120 s: the peak heap
/// differs by less than the plot traces' bound, far below the 120 s log's
/// size (≈ 58 MB) and the ≈ 100 MB its rows took in memory before.
#[test]
fn peak_memory_is_flat_from_10_s_to_120_s() {
    let _alone = alone();
    let dir = std::env::temp_dir().join(format!("tsm-memory-{}", std::process::id()));
    let mut peaks = Vec::new();
    for seconds in [10.0, 120.0] {
        let setup = default_for(seconds);
        let peak = peak_during(|| {
            let (run, _, _) = run_into(&dir, &setup, true, &mut |_| {}).unwrap();
            assert!(run.status.is_ok(), "{}", run.status.text());
        });
        peaks.push(peak);
    }
    let log_bytes = std::fs::metadata(dir.join("log.csv")).unwrap().len() as usize;
    std::fs::remove_dir_all(&dir).unwrap();
    let (p10, p120) = (peaks[0], peaks[1]);
    eprintln!("peak heap during the run: {p10} B at 10 s, {p120} B at 120 s (log.csv {log_bytes} B)");
    // Traces: ≤ 4 × 4096 points of 16 bytes, for 6 series (2 path, ‖e‖, 2 τ, ‖s‖).
    let trace_bound = 6 * 4 * 4096 * 16;
    assert!(
        p120 <= p10 + trace_bound,
        "peak heap {p10} B at 10 s, {p120} B at 120 s"
    );
    assert!(p120 < log_bytes / 10, "peak {p120} B vs a {log_bytes} B log");
    assert!(p120 < 16 << 20, "peak {p120} B");
}

/// A run that writes nothing (sweeps, gain searches): the peak heap does not
/// depend on the duration at all, beyond a few kilobytes.
#[test]
fn a_run_without_outputs_holds_no_rows() {
    let _alone = alone();
    let short = default_for(5.0);
    let long = default_for(60.0);
    let p_short = peak_during(|| {
        closed_loop::run_setup(&short, &mut closed_loop::Discard, &mut |_| {}).unwrap();
    });
    let p_long = peak_during(|| {
        closed_loop::run_setup(&long, &mut closed_loop::Discard, &mut |_| {}).unwrap();
    });
    eprintln!("peak heap during the run, no outputs: {p_short} B at 5 s, {p_long} B at 60 s");
    assert!(
        p_long <= p_short + 16 * 1024,
        "peak heap {p_short} B at 5 s, {p_long} B at 60 s"
    );
}
