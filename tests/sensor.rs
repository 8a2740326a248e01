//! The sensor (src/sim/sensor.rs): the ideal default passes the plant through
//! untouched; noise, encoder steps and both q̈ differentiators do what the
//! module's equations say, checked on known signals; noisy runs are
//! reproducible from the seed; bad `[sensor]` tables are refused.

use nalgebra::DVector;
use std::collections::VecDeque;
use std::path::Path;
use tsm_testbed::model::{BodyId, Inertia, Model};
use tsm_testbed::plant::{JointState, LinkForce, Plant};
use tsm_testbed::scenario::Scenario;
use tsm_testbed::sim::closed_loop;
use tsm_testbed::sim::sensor::{QddFilter, Sensor, SensorSpec, low_pass_beta, regression_slope};

/// A plant that plays back a given q̇(t) (q its integral is irrelevant here):
/// the sensor only reads state(), dt() and measured_qdd().
struct Scripted {
    h: f64,
    k: usize,
    qd: fn(f64) -> f64,
}

impl Scripted {
    fn qd_at(&self, k: usize) -> f64 {
        (self.qd)(k as f64 * self.h)
    }
}

impl Plant for Scripted {
    fn dof(&self) -> usize {
        1
    }
    fn set_state(&mut self, _: &JointState) {
        unimplemented!()
    }
    fn state(&self) -> JointState {
        JointState {
            q: DVector::from_element(1, 0.3),
            qd: DVector::from_element(1, self.qd_at(self.k)),
        }
    }
    fn step(&mut self, _: &DVector<f64>, _: &[LinkForce]) {
        self.k += 1;
    }
    fn dt(&self) -> f64 {
        self.h
    }
    fn measured_qdd(&self) -> DVector<f64> {
        let a = if self.k == 0 {
            0.0
        } else {
            (self.qd_at(self.k) - self.qd_at(self.k - 1)) / self.h
        };
        DVector::from_element(1, a)
    }
    fn set_body_inertia(&mut self, _: BodyId, _: &Inertia) {
        unimplemented!()
    }
    fn body_inertia(&self, _: BodyId) -> Inertia {
        unimplemented!()
    }
}

fn scara() -> Model {
    Model::from_urdf(Path::new("robots/scara.urdf"), None).unwrap()
}

/// q̈ as the sensor measures it from the scripted one-joint plant, one sample
/// per step. The sensor reads only the joint kinds from its model (for the
/// encoder, unused here), so the SCARA's serves.
fn measure_series(spec: &SensorSpec, qd: fn(f64) -> f64, h: f64, steps: usize) -> Vec<f64> {
    let mut plant = Scripted { h, k: 0, qd };
    let model = scara();
    let mut sensor = Sensor::new(spec, &model, 0);
    let mut out = Vec::with_capacity(steps);
    for _ in 0..steps {
        let s = plant.state();
        out.push(sensor.measure(&plant, &s).qdd[0]);
        plant.step(&DVector::zeros(1), &[]);
    }
    out
}

/// The low-pass filter of the difference, on q̇ = sin(ωt): after the start
/// transient (it decays as (1 − β)^k), y_k = Im{H(e^{jωh}) e^{jωkh}} with the
/// exact discrete transfer H(z) = (1 − z⁻¹)/h · β/(1 − (1 − β) z⁻¹).
#[test]
fn low_pass_matches_its_discrete_transfer_function_on_a_sine() {
    let h = 1e-3;
    let spec = SensorSpec {
        qdd_filter: QddFilter::LowPass,
        qdd_cutoff: Some(50.0),
        ..SensorSpec::default()
    };
    let w = 2.0 * std::f64::consts::PI * 3.0;
    let y = measure_series(&spec, |t| (2.0 * std::f64::consts::PI * 3.0 * t).sin(), h, 3000);
    let beta = low_pass_beta(h, 50.0);
    let (c, s) = ((w * h).cos(), (w * h).sin());
    // z⁻¹ = e^{−jωh} = c − j s.
    let fd = nalgebra::Complex::new((1.0 - c) / h, s / h);
    let lp =
        nalgebra::Complex::new(beta, 0.0) / nalgebra::Complex::new(1.0 - (1.0 - beta) * c, (1.0 - beta) * s);
    let hz = fd * lp;
    let mut worst: f64 = 0.0;
    for (k, yk) in y.iter().enumerate().skip(1000) {
        let want = (hz * nalgebra::Complex::new((w * h * k as f64).cos(), (w * h * k as f64).sin())).im;
        worst = worst.max((yk - want).abs());
    }
    // Transient left after 1000 steps: (1 − β)^1000 ≈ 1e-119; rounding only.
    assert!(worst < 1e-9 * w, "worst {worst:e}");
    // And it is a low pass: at 3 Hz it passes the derivative ω cos almost whole.
    assert!((hz.norm() / w - 1.0).abs() < 0.01, "|H| = {}", hz.norm());
}

/// The regression differentiator is exact on a linear q̇ (constant q̈) and,
/// on a quadratic q̇ = a + b t + c t², gives the derivative at the window's
/// centre, (N − 1) h / 2 back: b + 2c (t − (N − 1) h/2).
#[test]
fn regression_slope_is_exact_on_polynomials() {
    let h = 1e-3;
    for n in [2usize, 5, 10] {
        let mut window = VecDeque::new();
        for k in 0..n {
            let t = k as f64 * h;
            window.push_back(DVector::from_element(1, 0.3 - 2.0 * t + 40.0 * t * t));
        }
        let slope = regression_slope(&window, h)[0];
        let t_last = (n - 1) as f64 * h;
        let want = -2.0 + 80.0 * (t_last - 0.5 * (n - 1) as f64 * h);
        assert!((slope - want).abs() < 1e-9, "N = {n}: {slope} vs {want}");
    }
    // Through the sensor, on q̇ = 1.5 − 7 t: every estimate after the first is −7.
    let spec = SensorSpec {
        qdd_filter: QddFilter::Regression,
        qdd_window: Some(8),
        ..SensorSpec::default()
    };
    let y = measure_series(&spec, |t| 1.5 - 7.0 * t, h, 50);
    assert_eq!(y[0], 0.0);
    assert!(y[1..].iter().all(|v| (v + 7.0).abs() < 1e-9), "{y:?}");
}

/// The noise the differentiators leave on q̈, against the module's formulas
/// (SensorSpec::qdd_noise_std), from 20 000 samples of pure velocity noise:
/// the sample standard deviation has a relative standard error of
/// 1/√(2 · 20 000) ≈ 0.5 % for white samples (more for the correlated
/// filter outputs); asserted within 5 %.
#[test]
fn differentiator_noise_matches_its_formula() {
    let h = 1e-3;
    for (filter, cutoff, window) in [
        (QddFilter::None, None, None),
        (QddFilter::LowPass, Some(50.0), None),
        (QddFilter::Regression, None, Some(10)),
    ] {
        let spec = SensorSpec {
            qd_noise: 1e-3,
            qdd_filter: filter,
            qdd_cutoff: cutoff,
            qdd_window: window,
            ..SensorSpec::default()
        };
        spec.validate(h).unwrap();
        let y = measure_series(&spec, |_| 0.2, h, 20_100);
        let tail = &y[100..];
        let mean = tail.iter().sum::<f64>() / tail.len() as f64;
        let sd = (tail.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / tail.len() as f64).sqrt();
        let want = spec.qdd_noise_std(h);
        assert!((sd / want - 1.0).abs() < 0.05, "{filter:?}: σ {sd} vs {want}");
    }
}

/// Gaussian noise of the stated σ; the encoder puts q on its grid, within
/// half a count (revolute: 2π/counts; prismatic: 1/counts per metre).
#[test]
fn noise_and_encoder_steps_are_as_stated() {
    let model = Model::from_urdf(Path::new("robots/rrp.urdf"), None).unwrap();
    let mut plant = tsm_testbed::plant::AnalyticPlant::new(model.clone(), 1e-3, 1);
    let s = JointState {
        q: DVector::from_column_slice(&[0.4123456, -0.7654321, -0.1234567]),
        qd: DVector::from_column_slice(&[0.1, -0.2, 0.05]),
    };
    plant.set_state(&s);
    let enc = SensorSpec {
        counts_per_revolution: Some(4096.0),
        counts_per_metre: Some(1e4),
        ..SensorSpec::default()
    };
    let m = Sensor::new(&enc, &model, 3).measure(&plant, &s);
    let steps = [
        std::f64::consts::TAU / 4096.0,
        std::f64::consts::TAU / 4096.0,
        1e-4,
    ];
    for (i, step) in steps.iter().enumerate() {
        let counts = m.q[i] / step;
        assert!(
            (counts - counts.round()).abs() < 1e-6,
            "joint {i}: {counts} counts"
        );
        assert!((m.q[i] - s.q[i]).abs() <= 0.5 * step + 1e-15);
    }
    assert_eq!(m.qd, s.qd, "the encoder does not touch q̇");

    let noisy = SensorSpec {
        q_noise: 1e-4,
        qd_noise: 2e-3,
        ..SensorSpec::default()
    };
    let mut sensor = Sensor::new(&noisy, &model, 3);
    let (mut sq, mut sqd, count) = (0.0, 0.0, 5000);
    for _ in 0..count {
        let m = sensor.measure(&plant, &s);
        sq += (&m.q - &s.q).norm_squared();
        sqd += (&m.qd - &s.qd).norm_squared();
    }
    let n = (3 * count) as f64;
    // 15 000 samples: relative standard error of σ ≈ 0.6 %; within 3 %.
    assert!(((sq / n).sqrt() / 1e-4 - 1.0).abs() < 0.03);
    assert!(((sqd / n).sqrt() / 2e-3 - 1.0).abs() < 0.03);
}

fn scenario(extra: &str, seconds: f64) -> Scenario {
    let text = std::fs::read_to_string("scenarios/default.toml")
        .unwrap()
        .replace("duration = 6.0", &format!("duration = {seconds}"));
    Scenario::parse(&format!("{text}\n{extra}\n")).unwrap()
}

/// With the default (ideal) sensor the controller sees the plant exactly.
#[test]
fn ideal_sensor_passes_the_plant_through() {
    let (_, _, log) = closed_loop::record(&scenario("", 0.3)).unwrap();
    for r in &log.rows {
        assert_eq!(r.q_meas, r.q);
        assert_eq!(r.qd_meas, r.qd);
        assert_eq!(r.qdd_meas, r.qdd);
    }
}

const NOISY: &str = "[sensor]\nq_noise = 1e-5\nqd_noise = 1e-3\ncounts_per_revolution = 131072\nqdd_filter = \"low_pass\"\nqdd_cutoff = 50\n\n[[disturbances]]\nkind = \"random_force\"\namplitude = 2.0\nmax_frequency = 2.0";

/// A noisy run (sensor noise, encoder, a random force) is a function of its
/// seed: the same seed gives bit-identical log rows, another seed different
/// ones — in the measurements and, through the loop, in the true state.
#[test]
fn noisy_runs_are_reproducible_from_the_seed() {
    let mut sc = scenario(NOISY, 0.5);
    let (_, run, a) = closed_loop::record(&sc).unwrap();
    let b = closed_loop::record(&sc).unwrap().2;
    assert!(run.status.divergence().is_none(), "{}", run.status.text());
    assert_eq!(a.rows, b.rows);
    sc.seed += 1;
    let c = closed_loop::record(&sc).unwrap().2;
    assert_eq!(a.rows.len(), c.rows.len());
    let last = a.rows.len() - 1;
    // (q_meas may coincide: its noise, σ = 1e-5 rad, is below the encoder's count of 4.8e-5 rad.)
    assert_ne!(a.rows[1].qd_meas, c.rows[1].qd_meas);
    assert_ne!(a.rows[last].q, c.rows[last].q);
    // The true and the measured values really differ in a noisy run.
    assert!(
        a.rows
            .iter()
            .skip(1)
            .all(|r| r.q_meas != r.q && r.qd_meas != r.qd)
    );
}

fn sensor_err(table: &str) -> tsm_testbed::Error {
    let text = std::fs::read_to_string("scenarios/default.toml").unwrap();
    Scenario::parse(&format!("{text}\n[sensor]\n{table}\n")).expect_err("must be refused")
}

/// Bad `[sensor]` tables are refused, naming the key and the fix.
#[test]
fn bad_sensor_tables_are_clear_errors() {
    let cases: &[(&str, &str, &str)] = &[
        ("q_noise = -1e-5", "sensor.q_noise", "≥ 0"),
        ("qd_noise = inf", "sensor.qd_noise", "≥ 0"),
        ("counts_per_revolution = 0", "sensor.counts_per_revolution", "≥ 1"),
        ("counts_per_metre = nan", "sensor.counts_per_metre", "≥ 1"),
        (
            "qdd_filter = \"low_pass\"",
            "sensor.qdd_cutoff",
            "needs a cut-off",
        ),
        (
            "qdd_filter = \"low_pass\"\nqdd_cutoff = 600",
            "sensor.qdd_cutoff",
            "Nyquist",
        ),
        (
            "qdd_filter = \"regression\"",
            "sensor.qdd_window",
            "needs a window",
        ),
        (
            "qdd_filter = \"regression\"\nqdd_window = 1",
            "sensor.qdd_window",
            "2…1000",
        ),
        ("qdd_window = 8", "sensor.qdd_window", "only used with"),
        (
            "qdd_filter = \"regression\"\nqdd_window = 8\nqdd_cutoff = 50",
            "sensor.qdd_cutoff",
            "only used with",
        ),
    ];
    for (table, field, problem) in cases {
        let e = sensor_err(table);
        assert_eq!(e.field, *field, "{table}: {e}");
        assert!(e.problem.contains(problem), "{table}: {e}");
        assert!(!e.fix.is_empty());
    }
    let e = sensor_err("q_nosie = 1e-5");
    // The line named is the key's own, not the table's header.
    assert!(
        e.field == "sensor.q_nosie" && e.problem.contains("(`q_nosie = 1e-5`)"),
        "{e}"
    );
    let e = sensor_err("qdd_filter = \"kalman\"");
    assert!(e.problem.contains("kalman"), "{e}");
}

/// The chatter warning (report::run_report::chatter_warning): a noisy q̇
/// differenced into q̈ unfiltered (σ_q̈ = √2 σ_q̇/h = 1.4 rad/s² here) makes
/// the torque jump back and forth by more than 5 % of its peak, and the
/// warning names that cause and the fix; low-passed, the same noise stays
/// below it, as does the ideal sensor. A sharp pulse (10 N for 0.05 s)
/// makes the torque step by more than 5 % too, but smoothly, in one
/// direction for many steps: not chattering, and not warned about.
#[test]
fn a_chattering_torque_is_warned_with_its_cause() {
    use tsm_testbed::report::run_report::{CHATTER_WARNING, chatter_warning};
    let warned = |extra: &str| {
        let mut sc = scenario(extra, 1.5);
        sc.plant.kind = tsm_testbed::scenario::PlantKind::Analytic;
        let (setup, run) = closed_loop::simulate(&sc).unwrap();
        let m = &run.metrics;
        let reversal = m.max_dtau_reversal_after_0_5s / m.max_abs_tau;
        (m.dtau_ratio, reversal, chatter_warning(&setup, &run))
    };
    let (_, reversal, w) = warned("[sensor]\nqd_noise = 1e-3");
    assert!(reversal > CHATTER_WARNING, "{reversal}");
    let w = w.expect("warned");
    assert!(w.contains(&format!("{:.1} %", 100.0 * reversal)), "{w}");
    assert!(w.contains("qdd_filter = \"low_pass\""), "{w}");
    let (_, reversal, w) = warned("[sensor]\nqd_noise = 1e-3\nqdd_filter = \"low_pass\"\nqdd_cutoff = 20");
    assert!(reversal < CHATTER_WARNING && w.is_none(), "{reversal} {w:?}");
    let (_, reversal, w) = warned("");
    assert!(reversal < CHATTER_WARNING && w.is_none(), "{reversal} {w:?}");
    let pulse = "[[disturbances]]\nkind = \"pulse_force\"\npeak = 10.0\nstart = 1.0\nduration = 0.05\ndirection = [1, 0, 0]";
    let (step, reversal, w) = warned(pulse);
    assert!(
        step > CHATTER_WARNING,
        "the pulse's torque step {step} is not above the threshold"
    );
    assert!(
        reversal < 0.1 * CHATTER_WARNING && w.is_none(),
        "{reversal} {w:?}"
    );
}

/// An encoder resolution for a joint kind the robot lacks quantized nothing
/// while the summary named the encoder: `counts_per_metre` on the all-
/// revolute SCARA is refused at set-up, naming the key and the robot.
#[test]
fn an_encoder_for_a_joint_kind_the_robot_lacks_is_refused() {
    let text = std::fs::read_to_string("scenarios/default.toml").unwrap();
    let sc = Scenario::parse(&format!("{text}\n[sensor]\ncounts_per_metre = 1e5\n")).unwrap();
    let e = tsm_testbed::sim::closed_loop::Setup::new(&sc)
        .err()
        .expect("refused")
        .to_string();
    assert!(
        e.contains("sensor.counts_per_metre") && e.contains("has no prismatic joint"),
        "{e}"
    );
    // The revolute resolution on the same robot stays accepted.
    let sc = Scenario::parse(&format!("{text}\n[sensor]\ncounts_per_revolution = 131072\n")).unwrap();
    assert!(tsm_testbed::sim::closed_loop::Setup::new(&sc).is_ok());
}
