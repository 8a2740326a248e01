//! `cargo bench --bench step`: the per-step costs of the loop's parts and
//! their ratios, all measured in one run (issue 9's targets are ratios:
//! absolute times on these machines vary several-fold from one to the next).
//!
//! A plain harness (no benchmarking crate): each case's batch is calibrated
//! to about 0.1 s, then 21 rounds each time one batch of every case in turn
//! (`common::interleaved`); the median time per call is printed with the
//! spread (min–max), and each ratio is taken round by round, so a drift of
//! the shared machine's speed during the run cancels in it. Many short
//! rounds rather than a few long ones: a burst of another tenant's load
//! spoils a few rounds, which the median then ignores. The machine (CPU
//! model, cores, load average) is printed first, so an absolute figure is
//! never quoted without it.

use nalgebra::DVector;
use std::hint::black_box;
use std::path::Path;
use tsm_testbed::control::{ControlOutput, Measurement};
use tsm_testbed::geometry::ClearanceMonitor;
use tsm_testbed::model::dynamics::DynamicsData;
use tsm_testbed::plant::{AnalyticPlant, EnginePlant, JointState, Plant};
use tsm_testbed::scenario::{PlantKind, Scenario};
use tsm_testbed::sim::closed_loop::{self, RunLog, Setup};

/// (median, min, max) seconds per call.
type Timing = (f64, f64, f64);

mod common;

fn unit(s: f64) -> String {
    if s < 1e-3 {
        format!("{:.2} µs", s * 1e6)
    } else {
        format!("{:.2} ms", s * 1e3)
    }
}

/// The measured cases, in the order printed.
#[derive(Default)]
struct Results(Vec<(String, Timing)>);

impl Results {
    fn report(&mut self, name: &str, t: Timing) {
        let (median, lo, hi) = t;
        println!("{name:<52} {:>12}   ({} – {})", unit(median), unit(lo), unit(hi));
        self.0.push((name.to_string(), t));
    }
}

/// CPU model name, logical cores and load average, from /proc (Linux).
fn machine() -> String {
    let cpuinfo = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
    let model = cpuinfo
        .lines()
        .find(|l| l.starts_with("model name"))
        .and_then(|l| l.split(':').nth(1))
        .map(str::trim)
        .unwrap_or("unknown CPU");
    let cores = cpuinfo.lines().filter(|l| l.starts_with("processor")).count();
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    let load: Vec<&str> = load.split_whitespace().take(3).collect();
    format!("{model}, {cores} logical cores, load average {}", load.join(" "))
}

const CONTROLLER: &str = "controller step (finite-time law, default options)";
const ENGINE: &str = "plant step (Engine, 4 substeps)";
const BARE: &str = "bare Rapier step (same multibody, 4 substeps)";
const REPLAY: &str = "plant step (Engine, 4 substeps), the default run's torques";
const ANALYTIC4: &str = "plant step (Analytic, 4 substeps)";
const ANALYTIC1: &str = "plant step (Analytic, 1 substep)";
const LOOP_ENGINE: &str = "closed-loop step (Engine plant + controller)";
const LOOP_ANALYTIC: &str = "closed-loop step (Analytic plant + controller)";
const ALTERNATING: &str = "controller + plant step (Engine), alternating";
const BUSY: &str = "busy loop (arithmetic, no memory, ≈ a controller step)";
const BUSY_ALTERNATING: &str = "busy loop + plant step (Engine), alternating";
/// Iterations of the busy loop: about one controller step's time here; its
/// cost is measured, not assumed, so the exact length does not matter.
const BUSY_ITERATIONS: usize = 300;
const RNEA: &str = "one RNEA call (inverse dynamics, f64, into its workspace)";
/// One call: `before`, then a step of `plant` under τ alternating between
/// the two `taus`, back to `start` every [`RESET_EVERY`] calls (why: where
/// the cases are built in `main`).
fn alternating<'a>(
    mut plant: Box<dyn Plant>,
    start: JointState,
    taus: [DVector<f64>; 2],
    mut before: Box<dyn FnMut() + 'a>,
) -> Box<dyn FnMut() + 'a> {
    let mut i = 0;
    Box::new(move || {
        if i % RESET_EVERY == 0 {
            plant.set_state(&start);
        }
        before();
        plant.step(black_box(&taus[i % 2]), &[]);
        i += 1;
    })
}

/// Plant steps between two returns to the start state (1 s at 1 kHz).
const RESET_EVERY: usize = 1000;

/// How many pair distances the clearance monitor computes over the default
/// run's path when no sink reads each instant's clearance (the closed-loop
/// cases below, sweeps, comparisons), against the instants it watches: the
/// count behind the loop's clearance cost (`src/geometry.rs`, "Skipping far
/// pairs"). The path is the default run's own, recorded once.
fn clearance_queries(sc: &Scenario, setup: &Setup, log: &RunLog) {
    let model = &setup.plant_model;
    let pairs = setup.scene.pair_count();
    let mut monitor = ClearanceMonitor::new(setup.scene.clone(), sc.plant.dt, model.dof());
    for row in &log.rows {
        monitor.observe_limits(model, row.t, row.q.as_slice());
    }
    let during = monitor.distances_computed();
    monitor.settle(model);
    println!(
        "clearance over the default run's path: {} pair distances computed ({during} during the run, {} at its end) for {} instants × {pairs} pair(s)",
        monitor.distances_computed(),
        monitor.distances_computed() - during,
        log.rows.len()
    );
}

/// Interleaved rounds of every case (`common::interleaved`).
const ROUNDS: usize = 21;

fn main() {
    // `cargo bench -- FILTER` runs only cases whose name contains FILTER.
    let filter = std::env::args()
        .skip(1)
        .find(|a| !a.starts_with('-'))
        .unwrap_or_default();
    let sc = Scenario::load(Path::new("scenarios/default.toml")).unwrap();
    let setup = Setup::new(&sc).unwrap();
    let (dt, substeps) = (sc.plant.dt, sc.plant.substeps);
    println!("machine: {}", machine());
    println!(
        "tsm-testbed benchmarks (default scenario: SCARA, {} Hz, {substeps} substeps); median per call (min – max of {ROUNDS} interleaved rounds)",
        (1.0 / dt).round()
    );
    let wanted = |name: &str| filter.is_empty() || name.contains(&filter);
    // The default run, recorded once when something reads it: its path for
    // the clearance count, its applied torques for the plant case that
    // replays them.
    let log = (filter.is_empty() || wanted(REPLAY))
        .then(|| closed_loop::record(&sc).expect("the default run runs").2);
    if let Some(log) = log.as_ref().filter(|_| filter.is_empty()) {
        clearance_queries(&sc, &setup, log);
    }
    let mut res = Results::default();
    let tau = DVector::from_vec(vec![0.01, -0.01]);

    // Every case is a closure; all are timed in interleaved rounds
    // (`common::interleaved`), so the ratios below are taken round by round.
    let mut names: Vec<String> = Vec::new();
    let mut per_call: Vec<f64> = Vec::new(); // calls per sample unit (steps per run)
    let mut cases: Vec<Box<dyn FnMut() + '_>> = Vec::new();

    // One update of the default law per call, at a fixed moving measurement.
    let controller_step = || {
        let mut ctrl = setup.controller().unwrap();
        let m = Measurement {
            q: setup.initial.q.clone(),
            qd: DVector::from_vec(vec![0.3, -0.2]),
            qdd: DVector::from_vec(vec![0.5, 0.1]),
        };
        let r = sc.trajectory.at(0.0);
        let mut out = ControlOutput::zeros(setup.controller_model.dof(), setup.controller_model.task_dim());
        let mut t = 0.0;
        move || {
            t += 1e-3;
            ctrl.update_into(t, &m, &r, &mut out);
            black_box(&out);
        }
    };
    if wanted(CONTROLLER) {
        names.push(CONTROLLER.into());
        per_call.push(1.0);
        cases.push(Box::new(controller_step()));
    }
    // The engine plant and the bare Rapier world step the same multibody from
    // the same moving start and go back to it every `RESET_EVERY` calls (1 s
    // simulated): held long enough, any constant τ drives the arm onto its
    // joint stops, whose constraints Rapier then solves every substep, while
    // the bare world coasts. τ alternates between two values, as a
    // controller's changes every step, so the plant applies new loads each
    // step as it does in the loop (a constant τ would let it skip them).
    let start = JointState {
        q: setup.initial.q.clone(),
        qd: DVector::from_vec(vec![0.3, -0.2]),
    };
    let taus = [tau.clone(), DVector::from_vec(vec![0.011, -0.009])];
    // A fresh engine plant, stepped by `alternating` with nothing, the
    // controller or the busy loop before each step.
    let engine = || setup.plant(PlantKind::Engine).unwrap();
    if wanted(ENGINE) {
        names.push(ENGINE.into());
        per_call.push(1.0);
        cases.push(alternating(
            engine(),
            start.clone(),
            taus.clone(),
            Box::new(|| {}),
        ));
    }
    if let Some(log) = log.as_ref().filter(|_| wanted(REPLAY)) {
        // The engine plant driven through the default run's own applied
        // torques, from its initial state: the same motion, bit for bit, as
        // the plant inside the closed loop (no disturbances, no payload), so
        // closed loop / this is what the loop adds to its own plant's work.
        // The case above, by contrast, keeps the arm near its start.
        let torques: Vec<DVector<f64>> = log.rows.iter().map(|r| r.tau.clone()).collect();
        let mut plant = engine();
        let start = setup.initial.clone();
        let steps = torques.len() - 1; // the last row's torque is never applied
        let mut i = 0;
        names.push(REPLAY.into());
        per_call.push(1.0);
        cases.push(Box::new(move || {
            if i % steps == 0 {
                plant.set_state(&start);
            }
            plant.step(black_box(&torques[i % steps]), &[]);
            i += 1;
        }));
    }
    if wanted(ALTERNATING) {
        // The controller and the engine plant called in turn, as the loop
        // calls them, with nothing else: what this costs beyond the two
        // timed alone is their interference (each evicts the other's
        // working set), printed below.
        names.push(ALTERNATING.into());
        per_call.push(1.0);
        cases.push(alternating(
            engine(),
            start.clone(),
            taus.clone(),
            Box::new(controller_step()),
        ));
    }
    // The control case of the one above: code that touches no memory and
    // has one predictable branch, for about as long as a controller step,
    // called in turn with the same plant. What it costs beyond the two
    // alone is what merely alternating costs; the rest of the controller's
    // figure is its working set (code and data) evicting Rapier's.
    let busy = || {
        let mut x = 1.0f64;
        for _ in 0..BUSY_ITERATIONS {
            x = black_box(x * (1.0 + 1e-9) + 1e-12);
        }
        black_box(x);
    };
    if wanted(BUSY) {
        names.push(BUSY.into());
        per_call.push(1.0);
        cases.push(Box::new(busy));
    }
    if wanted(BUSY_ALTERNATING) {
        names.push(BUSY_ALTERNATING.into());
        per_call.push(1.0);
        cases.push(alternating(engine(), start.clone(), taus.clone(), Box::new(busy)));
    }
    if wanted(BARE) {
        // The engine plant's own world (built by `EnginePlant::new`, so the
        // same multibody and integration parameters), stepped with nothing
        // of ours around it.
        let mut plant = EnginePlant::new(&setup.plant_model, dt, substeps).unwrap();
        let start = start.clone();
        let mut i = 0;
        names.push(BARE.into());
        per_call.push(1.0);
        cases.push(Box::new(move || {
            if i % RESET_EVERY == 0 {
                plant.set_state(&start);
            }
            plant.step_world_only();
            i += 1;
        }));
    }
    for (name, n) in [(ANALYTIC4, 4), (ANALYTIC1, 1)] {
        if wanted(name) {
            let mut plant = AnalyticPlant::new(setup.plant_model.clone(), dt, n);
            plant.set_state(&setup.initial);
            let tau = tau.clone();
            names.push(name.into());
            per_call.push(1.0);
            cases.push(Box::new(move || plant.step(black_box(&tau), &[])));
        }
    }
    // A closed-loop step is the default run's cost per control period:
    // (time of the whole 6 s run − time of building its plant and
    // controller) / 6000 steps, round by round. Everything the run does
    // once (the engine's first-step buffers, the clearance monitor's
    // end-of-run distances, the summary) is charged to it, spread over its
    // steps. Not the marginal cost (6 s run − the run cut to 1 s) / 5000,
    // which this bench took before: the cut run's clearance monitor settles
    // hundreds of deferred pair distances at its end that the whole run
    // never computes (848 against 37), which made that difference
    // ≈ 0.1 µs per step too small.
    let run_steps = (sc.duration / dt).round();
    for (kind, name) in [
        (PlantKind::Engine, LOOP_ENGINE),
        (PlantKind::Analytic, LOOP_ANALYTIC),
    ] {
        if wanted(name) {
            let mut sc_kind = sc.clone();
            sc_kind.plant.kind = kind;
            let s = Setup::new(&sc_kind).unwrap();
            let build = Setup::new(&sc_kind).unwrap();
            names.push(format!("{name} [whole run]"));
            per_call.push(1.0);
            cases.push(Box::new(move || {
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
            }));
            names.push(format!("{name} [build]"));
            per_call.push(1.0);
            cases.push(Box::new(move || {
                black_box(build.plant(kind).unwrap());
                black_box(build.controller().unwrap());
            }));
        }
    }
    if wanted("setup") {
        let sc = sc.clone();
        names.push("setup (URDF, IK of the path, bound estimation)".into());
        per_call.push(1.0);
        cases.push(Box::new(move || {
            black_box(Setup::new(&sc).unwrap());
        }));
    }
    if wanted(RNEA) {
        let model = setup.controller_model.clone();
        let q = setup.initial.q.as_slice().to_vec();
        let (qd, qdd) = ([0.3, -0.2], [0.5, 0.1]);
        // Into a preallocated workspace, as the plants and the law call it.
        let mut data = DynamicsData::<f64>::new(model.dof());
        names.push(RNEA.into());
        per_call.push(1.0);
        cases.push(Box::new(move || {
            model.rnea_into(&mut data, black_box(&q), &qd, &qdd);
            black_box(&data.tau);
        }));
    }
    let samples: Vec<Vec<f64>> = common::interleaved(&mut cases, ROUNDS, 0.1)
        .into_iter()
        .zip(&per_call)
        .map(|(v, d)| v.into_iter().map(|x| x / d).collect())
        .collect();
    // The closed-loop steps from their two runs (see above), then every case in order.
    let mut derived: Vec<(String, Vec<f64>)> = Vec::new();
    for (name, v) in names.iter().zip(&samples) {
        if let Some(base) = name.strip_suffix(" [whole run]") {
            let build = &samples[names
                .iter()
                .position(|n| n == &format!("{base} [build]"))
                .expect("the build is timed too")];
            let step: Vec<f64> = v.iter().zip(build).map(|(r, b)| (r - b) / run_steps).collect();
            let kind = if base == LOOP_ENGINE { "Engine" } else { "Analytic" };
            derived.push((base.to_string(), step));
            derived.push((
                format!("whole default run, {} s simulated ({kind})", sc.duration),
                v.clone(),
            ));
        } else if !name.ends_with(" [build]") {
            derived.push((name.clone(), v.clone()));
        }
    }
    for (name, v) in &derived {
        res.report(name, common::spread(v));
    }
    let of = |name: &str| derived.iter().find(|(n, _)| n == name).map(|(_, v)| v);

    // The ratios of issue 9's targets, round by round (median, min – max).
    println!("\nratios (median of the {ROUNDS} rounds' ratios, min – max):");
    let ratio = |label: &str, num: &str, den: &str, target: &str| {
        if let (Some(a), Some(b)) = (of(num), of(den)) {
            let r: Vec<f64> = a.iter().zip(b).map(|(x, y)| x / y).collect();
            let (med, lo, hi) = common::spread(&r);
            println!("  {label:<52} {med:>7.3}   ({lo:.3} – {hi:.3})   {target}");
        }
    };
    ratio(
        "controller / closed-loop (Engine)",
        CONTROLLER,
        LOOP_ENGINE,
        "(target ≤ 0.10)",
    );
    ratio(
        "closed-loop (Engine) / plant (Engine)",
        LOOP_ENGINE,
        ENGINE,
        "(target ≤ 1.15)",
    );
    ratio("plant (Engine) / bare Rapier", ENGINE, BARE, "(target ≤ 1.10)");
    ratio(
        "closed-loop (Engine) / plant on the run's torques",
        LOOP_ENGINE,
        REPLAY,
        "(the same motion)",
    );
    ratio(
        "plant on the run's torques / plant (Engine)",
        REPLAY,
        ENGINE,
        "(what the motion costs)",
    );
    // Round by round: (alternating − the two alone) / plant.
    let interference = |label: &str, both: &str, other: &str, note: &str| {
        if let (Some(both), Some(c), Some(p)) = (of(both), of(other), of(ENGINE)) {
            let r: Vec<f64> = (0..both.len()).map(|k| (both[k] - c[k] - p[k]) / p[k]).collect();
            let (med, lo, hi) = common::spread(&r);
            println!("  {label:<52} {med:>7.3}   ({lo:.3} – {hi:.3})   {note}");
        }
    };
    interference(
        "(controller + plant, alternating − both alone) / plant",
        ALTERNATING,
        CONTROLLER,
        "(their interference)",
    );
    interference(
        "(busy loop + plant, alternating − both alone) / plant",
        BUSY_ALTERNATING,
        BUSY,
        "(alternating alone)",
    );
    ratio("plant (Analytic, 1 substep) / bare Rapier", ANALYTIC1, BARE, "");
    ratio(
        "plant (Analytic, 1 substep) / plant (Engine)",
        ANALYTIC1,
        ENGINE,
        "",
    );
    ratio(
        "closed-loop (Analytic) / plant (Analytic, 4)",
        LOOP_ANALYTIC,
        ANALYTIC4,
        "",
    );
    println!("\nas multiples of one RNEA call:");
    for name in [
        CONTROLLER,
        ENGINE,
        BARE,
        ANALYTIC4,
        ANALYTIC1,
        LOOP_ENGINE,
        LOOP_ANALYTIC,
    ] {
        ratio(name, name, RNEA, "");
    }
}
