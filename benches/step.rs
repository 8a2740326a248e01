//! `cargo bench`: controller step, plant steps and closed-loop step times.
//!
//! A plain harness (no benchmarking crate): each case is run in batches until
//! about 0.3 s has passed per sample, 7 samples; the median time per call is
//! printed with the spread (min–max). Numbers in the README come from here.

use nalgebra::DVector;
use std::hint::black_box;
use std::path::Path;
use std::time::Instant;
use tsm_testbed::control::Measurement;
use tsm_testbed::scenario::{PlantKind, Scenario};
use tsm_testbed::sim::closed_loop::{self, Setup};

fn time_per_call(mut f: impl FnMut()) -> (f64, f64, f64) {
    // Calibrate a batch size of ~0.3 s.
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

fn report(name: &str, (median, lo, hi): (f64, f64, f64)) {
    let unit = |s: f64| {
        if s < 1e-3 {
            format!("{:.2} µs", s * 1e6)
        } else {
            format!("{:.2} ms", s * 1e3)
        }
    };
    println!("{name:<48} {:>12}   ({} – {})", unit(median), unit(lo), unit(hi));
}

fn main() {
    // `cargo bench -- FILTER` runs only cases whose name contains FILTER.
    let filter = std::env::args()
        .skip(1)
        .find(|a| !a.starts_with('-'))
        .unwrap_or_default();
    let sc = Scenario::load(Path::new("scenarios/default.toml")).unwrap();
    let setup = Setup::new(&sc).unwrap();
    println!(
        "tsm-testbed benchmarks (default scenario: SCARA, 1 kHz, 4 substeps); median per call (min – max of 7)"
    );
    let wanted = |name: &str| filter.is_empty() || name.contains(&filter);

    if wanted("controller step") {
        let mut ctrl = setup.controller().unwrap();
        let m = Measurement {
            q: setup.initial.q.clone(),
            qd: DVector::from_vec(vec![0.3, -0.2]),
            qdd: DVector::from_vec(vec![0.5, 0.1]),
        };
        let r = sc.trajectory.at(0.0);
        let mut t = 0.0;
        report(
            "controller step (finite-time law, default options)",
            time_per_call(|| {
                t += 1e-3;
                black_box(ctrl.update(t, &m, &r));
            }),
        );
    }
    for kind in [PlantKind::Engine, PlantKind::Analytic] {
        let name = format!("plant step ({kind:?}, 4 substeps)");
        if wanted(&name) {
            let mut plant = setup.plant(kind).unwrap();
            let tau = DVector::from_vec(vec![0.01, -0.01]);
            report(&name, time_per_call(|| plant.step(black_box(&tau), &[])));
        }
    }
    for kind in [PlantKind::Engine, PlantKind::Analytic] {
        let name = format!("closed-loop step ({kind:?} plant + controller)");
        if wanted(&name) {
            // Whole 6 s default run divided by its 6000 steps: includes sensor, reference, log.
            let mut sc_kind = sc.clone();
            sc_kind.plant.kind = kind;
            let s = Setup::new(&sc_kind).unwrap();
            let (med, lo, hi) = time_per_call(|| {
                let mut plant = s.plant(kind).unwrap();
                let mut ctrl = s.controller().unwrap();
                black_box(closed_loop::run(
                    &s,
                    plant.as_mut(),
                    ctrl.as_mut(),
                    kind,
                    &mut closed_loop::Discard,
                    &mut |_| {},
                ))
                .expect("runs");
            });
            let steps = (sc.duration / sc.plant.dt).round();
            report(&name, (med / steps, lo / steps, hi / steps));
            report(
                &format!("whole default run, 6 s simulated ({kind:?})"),
                (med, lo, hi),
            );
        }
    }
    if wanted("setup") {
        report(
            "setup (URDF, IK of the path, bound estimation)",
            time_per_call(|| {
                black_box(Setup::new(&sc).unwrap());
            }),
        );
    }
}
