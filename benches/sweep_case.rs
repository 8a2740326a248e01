//! Where a sweep case's time goes, and a sweep's throughput:
//! `cargo bench --bench sweep_case` (release profile). Prints medians of a
//! few repetitions; a timing benchmark, not a test.

use std::path::Path;
use std::time::Instant;
use tsm_testbed::control::bounds;
use tsm_testbed::scenario::Scenario;
use tsm_testbed::sim::closed_loop::{self, Setup};
use tsm_testbed::sweep::{self, SweepOptions, SweepSpec};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn time<T>(reps: usize, mut f: impl FnMut() -> T) -> f64 {
    median(
        (0..reps)
            .map(|_| {
                let t = Instant::now();
                std::hint::black_box(f());
                t.elapsed().as_secs_f64()
            })
            .collect(),
    )
}

fn main() {
    let sc = Scenario::load(Path::new("scenarios/default.toml")).expect("default scenario");
    let steps = (sc.duration / sc.plant.dt).round();
    let setup = time(5, || Setup::new(&sc).expect("sets up"));
    // Parts of the set-up: the numerical α check of the nominal chain
    // (DESIGN §4; 8 s at 1e-4 s by RK4), timed uncached: `Setup::new` calls
    // it through a per-process memo (`FiniteTimeGains::check_chain_memo`),
    // so after a process's first case it costs a case nothing; and the
    // bound estimation (DESIGN §3), part of every set-up.
    let gains = sc.gains().expect("gains");
    let chain = time(5, || gains.check_chain(0.05, 8.0));
    let s0 = Setup::new(&sc).expect("sets up");
    let mut pts = s0.path_joints.clone();
    pts.push(s0.initial.q.clone());
    let region = bounds::JointRegion::around(&pts, sc.bounds.margin);
    let kind = sc.finite_time_config().expect("config").m_hat;
    let estimate = time(5, || {
        bounds::estimate(
            &s0.controller_model,
            &region,
            sc.bounds.samples,
            sc.bounds.safety,
            kind,
        )
    });
    let whole = time(5, || closed_loop::simulate(&sc).expect("runs"));
    let mut analytic = sc.clone();
    analytic.plant.kind = tsm_testbed::scenario::PlantKind::Analytic;
    let whole_analytic = time(5, || closed_loop::simulate(&analytic).expect("runs"));
    println!(
        "default scenario ({steps} steps of {} s, {} substeps):",
        sc.plant.dt, sc.plant.substeps
    );
    println!(
        "  Setup::new (IK of the path, bound estimation, α check)  {:8.1} ms   (α check memoized after its first call)",
        1e3 * setup
    );
    println!(
        "    of which the bound estimation ({} samples)          {:8.1} ms",
        sc.bounds.samples,
        1e3 * estimate
    );
    println!(
        "  the α check of the nominal chain, uncached            {:8.1} ms   (once per process and gains, not per case)",
        1e3 * chain
    );
    println!(
        "  whole run, engine plant                                {:8.1} ms  ({:.1} µs per step after set-up)",
        1e3 * whole,
        1e6 * (whole - setup) / steps
    );
    println!(
        "  whole run, analytic plant                              {:8.1} ms",
        1e3 * whole_analytic
    );

    let spec = SweepSpec::load(Path::new("sweeps/default_mass.toml")).expect("spec");
    let out = std::env::temp_dir().join(format!("tsm-bench-sweep-{}.csv", std::process::id()));
    let cases = 20;
    let mut spec20 = spec.clone();
    spec20.cases = Some(cases);
    for threads in [1, 2] {
        let o = SweepOptions {
            force: true,
            threads: Some(threads),
            out: Some(out.clone()),
            ..SweepOptions::default()
        };
        let t = time(3, || sweep::run(&spec20, &o).expect("sweep"));
        println!(
            "  sweep of {cases} default_mass cases on {threads} thread(s)          {:8.2} s  ({:.0} ms per case)",
            t,
            1e3 * t / cases as f64
        );
    }
    for suffix in [
        "",
        "_summary.md",
        "_histograms.svg",
        "_scatter.svg",
        "_report.html",
    ] {
        let stem = out.file_stem().unwrap().to_string_lossy().into_owned();
        let p = if suffix.is_empty() {
            out.clone()
        } else {
            out.with_file_name(format!("{stem}{suffix}"))
        };
        let _ = std::fs::remove_file(p);
    }
}
