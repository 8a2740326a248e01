//! Bad input at scale (issue 8 §7): seeded mutations of the shipped URDFs
//! (`robots/*.urdf`), scenarios (`scenarios/**/*.toml`) and sweep specs
//! (`sweeps/*.toml`) — elements and lines deleted, types changed, extreme and
//! non-finite numbers written, files truncated. Every case must end in the
//! project's named [`Error`] (a field, a problem and a fix) or in a correct
//! run; a panic is caught and reported with the case's seed and mutation,
//! and a case that takes longer than [`HANG_SECONDS`] is reported as a hang.
//!
//! A mutated URDF runs either its shipped scenario or the default conditions
//! on the path `tsm-testbed --urdf FILE` alone would choose (src/workspace.rs).
//! A case that parses and validates is run, with its duration clamped to
//! [`RUN_SECONDS`] and its bound samples to [`MAX_SAMPLES`], so the many cases
//! of `cargo test` take a few seconds: the mutations exercise the parsers,
//! the checks and the setup (model, IK of the path, bounds, plant, first
//! steps), not long runs.
//!
//! `cargo test --test fuzz_inputs -- --ignored` runs the long campaign
//! (`FUZZ_CASES`, default 40 000 cases; `FUZZ_SEED` picks another stream;
//! `FUZZ_FIRST=i FUZZ_CASES=1` replays case i with the panic's backtrace).

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tsm_testbed::Error;
use tsm_testbed::commands::run_scenario;
use tsm_testbed::model::{Model, urdf};
use tsm_testbed::rng::Rng;
use tsm_testbed::scenario::Scenario;
use tsm_testbed::sim::closed_loop;
use tsm_testbed::sweep::SweepSpec;

/// Simulated time of a case that runs (s): a few controller periods.
const RUN_SECONDS: f64 = 0.003;
/// Bound-estimate samples of a case that runs (the setup's cost is in them).
const MAX_SAMPLES: usize = 20;
/// The thread that runs the cases (its panics are caught and reported).
const WORKER: &str = "fuzz-worker";
/// A case that takes longer than this (wall clock) is a hang.
const HANG_SECONDS: u64 = 60;

/// Numbers and values a user might write by mistake, or on purpose to break things.
const EXTREME: &[&str] = &[
    "0",
    "-0.0",
    "-1",
    "1",
    "2",
    "1e308",
    "-1e308",
    "1e-308",
    "5e-324",
    "nan",
    "inf",
    "-inf",
    "1e20",
    "-1e20",
    "1e6",
    "0.0005",
    "99000",
    "9223372036854775807",
    "-9223372036854775808",
    "18446744073709551616",
    "\"abc\"",
    "\"\"",
    "true",
    "[]",
    "[1e308, -1e308]",
    "[nan, nan]",
    "[0.0, 0.0, 0.0]",
    "[1, 2, 3, 4]",
    "{}",
    "[[1]]",
    "\"finite_time\"",
    "\"computed_torque\"",
    "\"circle\"",
    "\"analytic\"",
];

/// Attribute values for URDF mutations.
const EXTREME_ATTR: &[&str] = &[
    "0",
    "-1",
    "1e300",
    "-1e300",
    "1e-300",
    "nan",
    "inf",
    "-inf",
    "",
    "abc",
    "1 2",
    "0 0 0",
    "1 nan 0",
    "1e300 1e300 1e300",
    "0 0 1e-300",
    "1e308",
    "-1e308",
    "5e-324",
    "1e308 -1e308 1e308",
    "fixed",
    "floating",
    "planar",
    "continuous",
    "prismatic",
    "revolute",
    "base_link",
    "tool",
    "link1",
    "missing_link",
];

/// One number of a multi-number attribute (`xyz`, `rpy`).
const EXTREME_NUMBER: &[&str] = &[
    "0", "-1", "1e300", "-1e300", "1e308", "-1e308", "1e-300", "5e-324", "nan", "inf", "-inf", "",
];

/// The shipped inputs, read once.
struct Corpus {
    urdfs: Vec<(PathBuf, String)>,
    scenarios: Vec<(PathBuf, String)>,
    sweeps: Vec<(PathBuf, String)>,
}

fn files(dir: &Path, ext: &str, out: &mut Vec<(PathBuf, String)>) {
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            files(&p, ext, out);
        } else if p.extension().is_some_and(|e| e == ext) {
            let text = std::fs::read_to_string(&p).unwrap();
            out.push((p, text));
        }
    }
}

impl Corpus {
    fn load() -> Corpus {
        let (mut urdfs, mut scenarios, mut sweeps) = (Vec::new(), Vec::new(), Vec::new());
        files(Path::new("robots"), "urdf", &mut urdfs);
        files(Path::new("scenarios"), "toml", &mut scenarios);
        files(Path::new("sweeps"), "toml", &mut sweeps);
        assert!(!urdfs.is_empty() && !scenarios.is_empty() && !sweeps.is_empty());
        Corpus {
            urdfs,
            scenarios,
            sweeps,
        }
    }
}

/// A random item (`items` must not be empty).
fn pick<'a, T>(rng: &mut Rng, items: &'a [T]) -> &'a T {
    &items[below(rng, items.len())]
}

fn below(rng: &mut Rng, n: usize) -> usize {
    (rng.next_u64() % n.max(1) as u64) as usize
}

/// Cut `text` at a random character boundary.
fn truncate(rng: &mut Rng, text: &str) -> (String, String) {
    if text.is_empty() {
        return (String::new(), "empty".into());
    }
    let mut at = below(rng, text.len());
    while !text.is_char_boundary(at) {
        at -= 1;
    }
    (text[..at].to_string(), format!("truncated at byte {at}"))
}

/// One mutation of TOML text (scenario or sweep spec), and what it did.
fn mutate_toml(rng: &mut Rng, text: &str) -> (String, String) {
    let lines: Vec<&str> = text.lines().collect();
    // Lines that hold a value (`key = value`), and table headers.
    let assignments: Vec<usize> = (0..lines.len())
        .filter(|&i| {
            let l = lines[i].trim_start();
            !l.starts_with('#') && l.contains('=')
        })
        .collect();
    let headers: Vec<usize> = (0..lines.len())
        .filter(|&i| lines[i].trim_start().starts_with('['))
        .collect();
    let join = |v: Vec<String>| v.join("\n") + "\n";
    match below(rng, 8) {
        0 => truncate(rng, text),
        1 if !assignments.is_empty() => {
            let i = *pick(rng, &assignments);
            let mut v: Vec<String> = lines.iter().map(|s| s.to_string()).collect();
            let removed = v.remove(i);
            (join(v), format!("deleted line {}: `{removed}`", i + 1))
        }
        2 if !headers.is_empty() => {
            // Delete a table with everything up to the next header.
            let h = below(rng, headers.len());
            let (from, to) = (headers[h], headers.get(h + 1).copied().unwrap_or(lines.len()));
            let v: Vec<String> = lines
                .iter()
                .enumerate()
                .filter(|(i, _)| *i < from || *i >= to)
                .map(|(_, s)| s.to_string())
                .collect();
            (join(v), format!("deleted table `{}`", lines[from].trim()))
        }
        3 if !assignments.is_empty() => {
            // An array element replaced by an extreme number.
            let i = *pick(rng, &assignments);
            let line = lines[i];
            let numbers: Vec<(usize, usize)> = number_spans(line);
            if numbers.is_empty() {
                return truncate(rng, text);
            }
            let (a, b) = *pick(rng, &numbers);
            let new = *pick(rng, &EXTREME[..20]);
            let mut v: Vec<String> = lines.iter().map(|s| s.to_string()).collect();
            v[i] = format!("{}{new}{}", &line[..a], &line[b..]);
            let what = format!("line {}: `{}` → `{}`", i + 1, line.trim(), v[i].trim());
            (join(v), what)
        }
        4 if !lines.is_empty() => {
            let i = below(rng, lines.len());
            let mut v: Vec<String> = lines.iter().map(|s| s.to_string()).collect();
            v.insert(i, lines[i].to_string());
            (
                join(v),
                format!("duplicated line {}: `{}`", i + 1, lines[i].trim()),
            )
        }
        _ if !assignments.is_empty() => {
            // A value replaced (type changed, extreme, non-finite).
            let i = *pick(rng, &assignments);
            let line = lines[i];
            let eq = line.find('=').expect("assignment");
            let new = *pick(rng, EXTREME);
            let mut v: Vec<String> = lines.iter().map(|s| s.to_string()).collect();
            v[i] = format!("{}= {new}", &line[..eq]);
            let what = format!("line {}: `{}` → `{}`", i + 1, line.trim(), v[i].trim());
            (join(v), what)
        }
        _ => truncate(rng, text),
    }
}

/// Byte spans of the numbers in `line` after its `=` (outside comments and strings).
fn number_spans(line: &str) -> Vec<(usize, usize)> {
    let Some(eq) = line.find('=') else {
        return Vec::new();
    };
    let end = line.find('#').unwrap_or(line.len());
    let bytes = line.as_bytes();
    let mut out = Vec::new();
    let mut i = eq + 1;
    let mut in_str = false;
    while i < end {
        let c = bytes[i];
        if c == b'"' {
            in_str = !in_str;
        }
        if !in_str && (c.is_ascii_digit() || c == b'-' || c == b'.') {
            let start = i;
            while i < end && (bytes[i].is_ascii_alphanumeric() || b"+-._".contains(&bytes[i])) {
                i += 1;
            }
            out.push((start, i));
        } else {
            i += 1;
        }
    }
    out
}

/// One mutation of URDF text, and what it did.
fn mutate_urdf(rng: &mut Rng, text: &str) -> (String, String) {
    match below(rng, 6) {
        0 => truncate(rng, text),
        1 | 2 => {
            // Delete an element (self-closing or with its closing tag).
            let starts: Vec<usize> = text
                .match_indices('<')
                .map(|(i, _)| i)
                .filter(|&i| text[i + 1..].starts_with(|c: char| c.is_ascii_alphabetic()))
                .collect();
            if starts.is_empty() {
                return truncate(rng, text);
            }
            let start = *pick(rng, &starts);
            let tag: String = text[start + 1..]
                .chars()
                .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
                .collect();
            let Some(k) = text[start..].find('>') else {
                return truncate(rng, text);
            };
            let open_end = start + k;
            let end = if text[..open_end].ends_with('/') {
                open_end + 1
            } else {
                match text[open_end..].find(&format!("</{tag}>")) {
                    Some(k) => open_end + k + tag.len() + 3,
                    None => open_end + 1,
                }
            };
            let out = format!("{}{}", &text[..start], &text[end..]);
            (out, format!("deleted <{tag}> at byte {start}"))
        }
        3 => {
            // Duplicate an element.
            let starts: Vec<usize> = text.match_indices("<joint ").map(|(i, _)| i).collect();
            let Some(&start) = starts.get(below(rng, starts.len())) else {
                return truncate(rng, text);
            };
            let end = match text[start..].find("</joint>") {
                Some(k) => start + k + "</joint>".len(),
                None => return truncate(rng, text),
            };
            let out = format!("{}{}", &text[..end], &text[start..]);
            (out, format!("duplicated the <joint> at byte {start}"))
        }
        _ => {
            // An attribute value replaced, whole or one number of it.
            let attrs: Vec<usize> = text.match_indices("=\"").map(|(i, _)| i + 2).collect();
            if attrs.is_empty() {
                return truncate(rng, text);
            }
            let a = *pick(rng, &attrs);
            let Some(k) = text[a..].find('"') else {
                return truncate(rng, text);
            };
            let b = a + k;
            let old = &text[a..b];
            let new = if rng.uniform() < 0.5 || old.split_whitespace().count() < 2 {
                pick(rng, EXTREME_ATTR).to_string()
            } else {
                let mut parts: Vec<String> = old.split_whitespace().map(String::from).collect();
                let k = below(rng, parts.len());
                parts[k] = pick(rng, EXTREME_NUMBER).to_string();
                parts.join(" ")
            };
            let out = format!("{}{new}{}", &text[..a], &text[b..]);
            (out, format!("attribute at byte {a}: \"{old}\" → \"{new}\""))
        }
    }
}

/// How the cases ended: named error, run without failure, run with its failure reported.
static NAMED_ERRORS: AtomicU64 = AtomicU64::new(0);
static RUNS_OK: AtomicU64 = AtomicU64::new(0);
static RUNS_FAILED: AtomicU64 = AtomicU64::new(0);

/// A named error: it says where, what and how to fix it.
fn check_error(e: &Error) -> Result<(), String> {
    NAMED_ERRORS.fetch_add(1, Ordering::Relaxed);
    if e.field.trim().is_empty() || e.problem.trim().is_empty() || e.fix.trim().is_empty() {
        return Err(format!("an error without field, problem or fix: {e:?}"));
    }
    Ok(())
}

/// Run a scenario that passed its checks, made short; a correct run either
/// reports its failure or has a finite log of every step.
fn run_short(mut sc: Scenario) -> Result<(), String> {
    sc.duration = sc.duration.min(RUN_SECONDS);
    sc.bounds.samples = sc.bounds.samples.min(MAX_SAMPLES);
    if let Err(e) = sc.validate() {
        return check_error(&e);
    }
    match closed_loop::record(&sc) {
        Err(e) => check_error(&e),
        Ok((_, run, log)) => {
            // The loop stopped early: it diverged, or a plant without stops
            // ended the run at a crossing; either is a reported failure.
            let stopped = run.status.divergence().is_some() || run.stops.iter().any(|c| c.run_stopped);
            if stopped {
                RUNS_FAILED.fetch_add(1, Ordering::Relaxed);
            } else {
                RUNS_OK.fetch_add(1, Ordering::Relaxed);
                let steps = (sc.duration / sc.plant.dt).round() as usize;
                if log.rows.len() != steps + 1 {
                    return Err(format!("{} log rows for {steps} steps", log.rows.len()));
                }
                if log
                    .rows
                    .iter()
                    .any(|r| !r.e.iter().chain(r.tau.iter()).all(|v| v.is_finite()))
                {
                    return Err("a run without failure logged a non-finite error or torque".into());
                }
            }
            Ok(())
        }
    }
}

/// Where mutated URDFs are written for runs (the scenario names a file).
fn scratch() -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("fuzz-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// One case: pick an input, mutate it 1–3 times, check it the way the
/// program would. Returns a description of the case.
fn case(
    corpus: &Corpus,
    rng: &mut Rng,
    dir: &Path,
    index: u64,
    describe: &Mutex<String>,
) -> Result<(), String> {
    let rounds = 1 + below(rng, 3);
    match below(rng, 10) {
        // URDF: parse, build the model, then run the scenario of that robot on it.
        0..=3 => {
            let (path, text) = pick(rng, &corpus.urdfs);
            let mut t = text.clone();
            let mut what = Vec::new();
            for _ in 0..rounds {
                let (m, w) = mutate_urdf(rng, &t);
                t = m;
                what.push(w);
            }
            *describe.lock().unwrap() = format!("URDF {}: {}", path.display(), what.join("; "));
            let chain = match urdf::parse_chain(&t) {
                Err(e) => return check_error(&e),
                Ok(c) => c,
            };
            if let Err(e) = Model::new(chain, None) {
                return check_error(&e);
            }
            let file = dir.join(format!("case{}.urdf", index % 64));
            std::fs::write(&file, &t).unwrap();
            // Half the cases run the shipped scenario of the robot, half the
            // default conditions on the path `--urdf` alone would choose.
            let mut sc = if rng.uniform() < 0.5 {
                match run_scenario(None, Some(&file)) {
                    Err(e) => return check_error(&e),
                    Ok((sc, _)) => sc,
                }
            } else {
                let scenario = if path.ends_with("rrp.urdf") {
                    "scenarios/rrp.toml"
                } else {
                    "scenarios/default.toml"
                };
                Scenario::load(Path::new(scenario)).unwrap()
            };
            sc.plant.urdf = file;
            sc.plant.kind = if rng.uniform() < 0.5 {
                tsm_testbed::scenario::PlantKind::Engine
            } else {
                tsm_testbed::scenario::PlantKind::Analytic
            };
            run_short(sc)
        }
        // Scenario: parse and check, then a short run.
        4..=7 => {
            let (path, text) = pick(rng, &corpus.scenarios);
            let mut t = text.clone();
            let mut what = Vec::new();
            for _ in 0..rounds {
                let (m, w) = mutate_toml(rng, &t);
                t = m;
                what.push(w);
            }
            *describe.lock().unwrap() = format!("scenario {}: {}", path.display(), what.join("; "));
            match Scenario::parse(&t) {
                Err(e) => check_error(&e),
                Ok(sc) => run_short(sc),
            }
        }
        // Sweep spec: parse and check, then the first case (or the bisection's ends).
        _ => {
            let (path, text) = pick(rng, &corpus.sweeps);
            let mut t = text.clone();
            let mut what = Vec::new();
            for _ in 0..rounds {
                let (m, w) = mutate_toml(rng, &t);
                t = m;
                what.push(w);
            }
            *describe.lock().unwrap() = format!("sweep spec {}: {}", path.display(), what.join("; "));
            let spec = match SweepSpec::parse(&t, path) {
                Err(e) => return check_error(&e),
                Ok(s) => s,
            };
            let scenarios: Vec<Result<Scenario, Error>> = match (&spec.bisect, spec.cases) {
                (Some(b), _) => vec![spec.bisect_scenario(b, b.start), spec.bisect_scenario(b, b.end)],
                (None, _) => vec![spec.scenario(&spec.case(index % 7))],
            };
            for sc in scenarios {
                match sc {
                    Err(e) => check_error(&e)?,
                    Ok(sc) => run_short(sc)?,
                }
            }
            Ok(())
        }
    }
}

/// Run `cases` cases of the stream `seed` on a worker thread; collect every
/// panic and unnamed error, and stop at a hang.
fn campaign(seed: u64, cases: std::ops::Range<u64>) {
    let count = cases.end - cases.start;
    let corpus = Arc::new(Corpus::load());
    let done = Arc::new(AtomicU64::new(0));
    let current = Arc::new(Mutex::new(String::new()));
    let failures = Arc::new(Mutex::new(Vec::<String>::new()));
    // Panics are caught and reported below; keep the default hook's output
    // out, unless a single case is being looked at.
    // Only the worker's: the other tests of this file report their panics.
    if count > 1 {
        let default = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if std::thread::current().name() != Some(WORKER) {
                default(info);
            }
        }));
    }
    let worker = {
        let (corpus, done, current, failures) =
            (corpus.clone(), done.clone(), current.clone(), failures.clone());
        std::thread::Builder::new()
            .name(WORKER.into())
            .spawn(move || {
                let dir = scratch();
                for i in cases {
                    let mut rng = Rng::derived(seed, i);
                    let outcome =
                        catch_unwind(AssertUnwindSafe(|| case(&corpus, &mut rng, &dir, i, &current)));
                    let verdict = match outcome {
                        Ok(Ok(())) => None,
                        Ok(Err(why)) => Some(why),
                        Err(payload) => Some(format!(
                            "PANIC: {}",
                            payload
                                .downcast_ref::<String>()
                                .cloned()
                                .or_else(|| payload.downcast_ref::<&str>().map(|s| s.to_string()))
                                .unwrap_or_default()
                        )),
                    };
                    if let Some(why) = verdict {
                        failures.lock().unwrap().push(format!(
                            "case {i} (seed {seed}): {}\n    {why}",
                            current.lock().unwrap()
                        ));
                    }
                    done.store(i + 1, Ordering::SeqCst);
                }
                let _ = std::fs::remove_dir_all(&dir);
            })
            .unwrap()
    };
    // Watchdog: a case that does not finish in HANG_SECONDS is a hang.
    let (mut last, mut since) = (0, Instant::now());
    while !worker.is_finished() {
        std::thread::sleep(Duration::from_millis(20));
        let d = done.load(Ordering::SeqCst);
        if d != last {
            (last, since) = (d, Instant::now());
        } else if since.elapsed() > Duration::from_secs(HANG_SECONDS) {
            panic!("case {d} (seed {seed}) hangs: {}", current.lock().unwrap());
        }
    }
    worker.join().expect("the worker catches every panic");
    let failures = failures.lock().unwrap();
    eprintln!(
        "{count} cases (seed {seed}): {} named errors, {} runs ok, {} runs with their failure reported (errors inside a case's runs counted each)",
        NAMED_ERRORS.load(Ordering::Relaxed),
        RUNS_OK.load(Ordering::Relaxed),
        RUNS_FAILED.load(Ordering::Relaxed)
    );
    assert!(
        failures.is_empty(),
        "{} of {count} cases gave a panic or an unnamed error:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

/// 2,000 cases of the fixed stream: part of every `cargo test`.
#[test]
fn mutated_inputs_give_named_errors_or_correct_runs() {
    campaign(8, 0..2_000);
}

/// The long campaign: `cargo test --test fuzz_inputs -- --ignored`
/// (`FUZZ_CASES=N`, `FUZZ_SEED=S`, `FUZZ_FIRST=i` to change its size, stream and start).
#[test]
#[ignore]
fn mutated_inputs_long_campaign() {
    let env = |k: &str, d: u64| std::env::var(k).ok().and_then(|v| v.parse().ok()).unwrap_or(d);
    let first = env("FUZZ_FIRST", 0);
    campaign(env("FUZZ_SEED", 2016), first..first + env("FUZZ_CASES", 40_000));
}

// Regressions: each input the campaigns above found panicking, reduced to one case.

/// A shipped scenario with `edit` applied to its TOML text.
fn edited(path: &str, from: &str, to: &str) -> String {
    let text = std::fs::read_to_string(path).unwrap();
    assert!(text.contains(from), "{path} has no `{from}`");
    text.replacen(from, to, 1)
}

fn refused(text: &str, field: &str) {
    let e = Scenario::parse(text).expect_err("must be refused");
    assert!(e.field.contains(field), "{e} should name {field}");
    check_error(&e).unwrap();
}

/// `samples = 9223372036854775807` passed the checks (a case of the
/// campaign clamps samples to keep it fast, so this one is checked apart):
/// the estimate would have filled memory before the first step.
#[test]
fn regression_bound_samples_beyond_memory_are_refused() {
    refused(
        &edited(
            "scenarios/default.toml",
            "samples = 400",
            "samples = 9223372036854775807",
        ),
        "bounds.samples",
    );
}

/// `<origin xyz="0 0 1e300">` overflowed the kinematics and the bound
/// estimate's Cholesky of M panicked ("M > 0").
#[test]
fn regression_urdf_origin_of_1e300_m_is_refused() {
    let text = std::fs::read_to_string("robots/scara.urdf").unwrap();
    let bad = text.replacen("xyz=\"0.4 0 0\"", "xyz=\"0.4 0 1e300\"", 1);
    assert_ne!(bad, text);
    let e = urdf::parse_chain(&bad).expect_err("must be refused");
    assert!(
        e.field.contains("<origin>") && e.problem.contains("1.000e300"),
        "{e}"
    );
}

/// A prismatic `<limit upper="1e300">` let the quill (and the default path's
/// held height) go to 1e300 m; the bound estimate's Cholesky panicked.
#[test]
fn regression_urdf_prismatic_stroke_of_1e300_m_is_refused() {
    let text = std::fs::read_to_string("robots/rrp.urdf").unwrap();
    let bad = text.replacen("upper=\"0.05\"", "upper=\"1e300\"", 1);
    assert_ne!(bad, text);
    let e = urdf::parse_chain(&bad).expect_err("must be refused");
    assert!(e.field.contains("\"quill\" <limit>"), "{e}");
    check_error(&e).unwrap();
}

/// `<axis xyz="1e300 1e300 1e300">` overflowed the axis' norm to inf and
/// normalised it to 0: the joint moved nothing and M lost its rank (the
/// bound estimate's Cholesky panicked). The axis keeps its direction.
#[test]
fn regression_urdf_axis_of_1e300_keeps_its_direction() {
    let text = std::fs::read_to_string("robots/rrp.urdf").unwrap();
    let quill = text.find("<joint name=\"quill\"").unwrap();
    let at = quill + text[quill..].find("<axis xyz=\"0 0 1\"/>").unwrap();
    let bad = format!(
        "{}<axis xyz=\"1e300 1e300 1e300\"/>{}",
        &text[..at],
        &text[at + "<axis xyz=\"0 0 1\"/>".len()..]
    );
    let chain = urdf::parse_chain(&bad).unwrap();
    let axis = chain.links[2].joint.axis;
    let third = 1.0 / 3f64.sqrt();
    assert!(
        (axis.into_inner() - nalgebra::Vector3::new(third, third, third)).norm() < 1e-15,
        "{axis:?}"
    );
}

/// `model.scale.mass = 5e-324` (a bisection interval's end) made M = 0 and
/// `1e308` made it infinite; both panicked in the bound estimate.
#[test]
fn regression_model_scale_that_under_or_overflows_is_refused() {
    for v in ["5e-324", "1e308"] {
        refused(
            &edited("scenarios/default.toml", "mass = 1.3", &format!("mass = {v}")),
            "model.scale.mass",
        );
    }
}

/// `bounds.margin = 1e308` made the region's width infinite and its samples
/// NaN; `region_upper = [nan, nan]` passed the `lower ≤ upper` check. Both
/// panicked in the bound estimate.
#[test]
fn regression_bound_region_that_is_not_finite_is_refused() {
    refused(
        &edited("scenarios/default.toml", "margin = 0.1", "margin = 1e308"),
        "bounds.margin",
    );
    refused(
        &edited(
            "scenarios/singular_parked.toml",
            "region_upper = [0.1, 1.9]",
            "region_upper = [nan, nan]",
        ),
        "bounds.region_upper",
    );
}

/// A measurement at which the damped task inertia does not exist (here
/// `eps_d = 0` at the singular start of `singular_parked`, issue 8 §2; the
/// campaign found it with `eta = 9e18` and `q_noise = 1e308`) panicked at
/// the Cholesky in M̂. Now the run fails with the reason, at t = 0.
#[test]
fn regression_damped_task_inertia_at_singular_start_fails_the_run() {
    let text = edited(
        "scenarios/singular_parked.toml",
        "preset = \"paper\"",
        "preset = \"paper\"\nm_hat = { damped_task_inertia = { eps_d = 0.0 } }",
    );
    let mut sc = Scenario::parse(&text).unwrap();
    sc.duration = RUN_SECONDS;
    // Refused at set-up, with the field and the fix (J is singular at the start).
    let e = closed_loop::simulate(&sc).err().expect("refused");
    check_error(&e).unwrap();
    assert!(e.to_string().contains("eps_d"), "{e}");
}
