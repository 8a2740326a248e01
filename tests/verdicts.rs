//! Issue 8, "Verdicts you can trust", reproduced through the binary: one
//! status everywhere (run, summary.json, compare, sweep, exit code), no
//! floor for a failed run, one run per output directory, negative numbers on
//! the command line, and errors that blame the right thing. Each test is
//! named after what it caught.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_tsm-testbed"))
        .args(args)
        .output()
        .expect("binary runs")
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("tsm-verdicts-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// Bad input: exit 2, a message naming every one of `parts`, none of `not`.
fn assert_refused(o: &Output, parts: &[&str], not: &[&str]) {
    let e = stderr(o);
    assert_eq!(o.status.code(), Some(2), "stderr: {e}\nstdout: {}", stdout(o));
    assert!(!e.contains("panicked"), "{e}");
    for p in parts {
        assert!(e.contains(p), "error {e:?} should mention {p:?}");
    }
    for p in not {
        assert!(!e.contains(p), "error {e:?} should not mention {p:?}");
    }
}

/// The default scenario with `from` replaced by `to`, written to `dir/name`.
fn default_with(dir: &Path, name: &str, edits: &[(&str, &str)]) -> PathBuf {
    let mut text = std::fs::read_to_string("scenarios/default.toml").unwrap();
    for (from, to) in edits {
        assert!(text.contains(from), "{from}");
        text = text.replacen(from, to, 1);
    }
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// understated_bound.toml run alone loses sliding: the run exits 3 (not 0),
/// its summary.json and its table say failed, and `compare --plants` on the
/// same scenario reports the failure for both plants (it said "no").
#[test]
fn understated_bound_fails_alone_and_in_compare() {
    let dir = tmp("understated");
    let o = run(&[
        "--scenario",
        "scenarios/robustness/understated_bound.toml",
        "-q",
        "--no-plots",
        "--duration",
        "1",
        "--out",
        dir.join("alone").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(3), "{}{}", stdout(&o), stderr(&o));
    assert!(
        stdout(&o).contains("failed: sliding lost at t = "),
        "{}",
        stdout(&o)
    );
    let alone = json(&dir.join("alone/summary.json"));
    assert_eq!(alone["status"], "failed");
    assert_eq!(alone["failures"][0]["kind"], "sliding_lost");

    let o = run(&[
        "compare",
        "--plants",
        "--controllers",
        "scenario",
        "--scenario",
        "scenarios/robustness/understated_bound.toml",
        "--duration",
        "1",
        "--no-plots",
        "--out",
        dir.join("cmp").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = std::fs::read_to_string(dir.join("cmp/comparison.csv")).unwrap();
    let mut rdr = csv::Reader::from_reader(csv.as_bytes());
    let rows: Vec<csv::StringRecord> = rdr.records().map(|r| r.unwrap()).collect();
    assert_eq!(rows.len(), 2, "{csv}");
    for r in &rows {
        assert_eq!(&r[2], "failed", "{csv}");
        assert!(r[3].starts_with("sliding lost at t = "), "{csv}");
        // The same verdict as the run's own summary.json.
        let own = json(&dir.join("cmp").join(&r[0]).join("summary.json"));
        assert_eq!(own["status"], "failed");
        assert_eq!(own["reason"].as_str(), Some(&r[3]));
    }
    let md = std::fs::read_to_string(dir.join("cmp/comparison.md")).unwrap();
    assert!(!md.contains("| no |"), "{md}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// singular_near.toml (the μ I law) loses sliding at 1.882 s run alone;
/// `compare` on it reported no failure.
#[test]
fn singular_near_failure_shows_in_compare() {
    let dir = tmp("singular");
    let o = run(&[
        "compare",
        "--controllers",
        "scenario",
        "--scenario",
        "scenarios/singular_near.toml",
        "--duration",
        "2.5",
        "--no-plots",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = std::fs::read_to_string(dir.join("comparison.csv")).unwrap();
    let mut rdr = csv::Reader::from_reader(csv.as_bytes());
    let row = rdr.records().next().unwrap().unwrap();
    assert_eq!(
        (&row[0], &row[1], &row[2]),
        ("scenario", "engine", "failed"),
        "{csv}"
    );
    assert!(row[3].starts_with("sliding lost at t = 1.88"), "{csv}");
    let own = json(&dir.join("scenario/summary.json"));
    assert_eq!(own["status"], "failed");
    assert!(own["error_floor"].is_null());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The issue's sweep case 2 (controller mass scale 0.0114, model-free,
/// 2.5 s) was written `ok` while the same scenario run alone failed: the
/// CSV now says failed with the run's own reason, and the summary counts it
/// apart from the ok cases (no percentiles from it).
#[test]
fn a_failed_sweep_case_is_failed_in_the_csv_and_never_pooled() {
    let dir = tmp("sweep");
    let scenario = default_with(
        &dir,
        "light.toml",
        &[
            ("duration = 6.0", "duration = 2.5"),
            ("mass = 1.3", "mass = 0.0114"),
            ("poles = 8 ", "f_hat = \"model_free\"\npoles = 8 "),
        ],
    );
    let spec = dir.join("spec.toml");
    std::fs::write(
        &spec,
        format!(
            "scenario = \"{}\"\noutput = \"{}\"\ncases = 1\nseed = 1\n[[inputs]]\npath = \"controller.eta\"\nchoices = [0.05]\n",
            scenario.display(),
            dir.join("out.csv").display()
        ),
    )
    .unwrap();
    let o = run(&["sweep", spec.to_str().unwrap(), "--quiet"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = std::fs::read_to_string(dir.join("out.csv")).unwrap();
    let mut rdr = csv::Reader::from_reader(csv.as_bytes());
    let header = rdr.headers().unwrap().clone();
    let row = rdr.records().next().unwrap().unwrap();
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    assert_eq!(&row[col("status")], "failed", "{csv}");

    let alone = dir.join("alone");
    let o = run(&[
        "--scenario",
        scenario.to_str().unwrap(),
        "-q",
        "--no-plots",
        "--out",
        alone.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(3), "{}", stdout(&o));
    let own = json(&alone.join("summary.json"));
    assert_eq!(own["status"], "failed");
    assert_eq!(own["reason"].as_str(), Some(&row[col("reason")]));
    let summary = std::fs::read_to_string(dir.join("out_summary.md")).unwrap();
    assert!(summary.contains("0 ok, 1 failed"), "{summary}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `finite-time` printed "floor …: 0.00e0 m" under two FAILED runs; a failed
/// run has no floor, and the command exits 3.
#[test]
fn finite_time_failed_runs_report_no_floor() {
    let dir = tmp("ft");
    let o = run(&["finite-time", "--dt", "0.1", "--out", dir.to_str().unwrap()]);
    let out = stdout(&o);
    assert_eq!(o.status.code(), Some(3), "{out}{}", stderr(&o));
    assert_eq!(out.matches("FAILED").count(), 2, "{out}");
    assert!(!out.contains("floor (max"), "{out}");
    assert_eq!(out.matches("floor: none").count(), 2, "{out}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// An engine run with plots, then an analytic run without plots into the
/// same directory, left the first run's SVGs beside the second's summary.
#[test]
fn an_output_directory_describes_one_run() {
    let dir = tmp("onerun");
    let out = dir.join("o");
    let base = ["-q", "--duration", "0.2", "--out", out.to_str().unwrap()];
    let o = run(&base);
    assert!(o.status.code().is_some() && !stderr(&o).contains("panicked"));
    assert!(out.join("error.svg").exists() && out.join("dashboard.svg").exists());
    let mut second = base.to_vec();
    second.extend(["--plant", "analytic", "--no-plots"]);
    run(&second);
    assert_eq!(json(&out.join("summary.json"))["plant"], "analytic");
    let svgs: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".svg"))
        .collect();
    assert!(svgs.is_empty(), "stale plots {svgs:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Negative numbers were "unexpected argument '-5'": they are values now,
/// and an invalid one gets the flag's own error.
#[test]
fn negative_numbers_on_the_command_line() {
    let o = run(&["model", "--urdf", "robots/scara.urdf", "--q", "-0.5,1", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    // p = (0.4 cos q1 + 0.3 cos(q1 + q2), …) of the SCARA (DESIGN §1).
    let want = 0.4 * (-0.5f64).cos() + 0.3 * (0.5f64).cos();
    assert!((v["p"][0].as_f64().unwrap() - want).abs() < 1e-12, "{v}");
    for (args, flag) in [
        (&["--duration", "-5"][..], "--duration"),
        (&["--seed", "-1"][..], "--seed"),
        (&["--substeps", "-1"][..], "--substeps"),
        (&["finite-time", "--dt", "-1"][..], "--dt"),
    ] {
        let o = run(args);
        assert_refused(&o, &[flag], &["unexpected argument"]);
    }
}

/// A run that cannot be written is refused before it starts, not after.
#[test]
fn an_unwritable_output_is_refused_before_the_run() {
    let dir = tmp("unwritable");
    let file = dir.join("a_file");
    std::fs::write(&file, "x").unwrap();
    let start = std::time::Instant::now();
    let o = run(&[
        "-q",
        "--duration",
        "60",
        "--out",
        file.join("sub").to_str().unwrap(),
    ]);
    assert_refused(&o, &["output directory"], &[]);
    // Refused at the start: a 60 s run was not simulated first (it takes
    // seconds; the refusal, milliseconds). Not a timing assertion on the
    // code's speed: the bound is 100× what setup needs.
    assert!(start.elapsed().as_secs_f64() < 30.0);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Errors that blamed the wrong thing.
#[test]
fn errors_blame_the_right_thing() {
    let dir = tmp("blame");
    // URDF mass 1e300 was reported as the scenario's bounds.rho; it is
    // now refused as the URDF is loaded, above the mass bound.
    let urdf = std::fs::read_to_string("robots/scara.urdf").unwrap().replacen(
        "<mass value=\"3\"/>",
        "<mass value=\"1e300\"/>",
        1,
    );
    let heavy = dir.join("heavy.urdf");
    std::fs::write(&heavy, urdf).unwrap();
    let o = run(&[
        "--urdf",
        heavy.to_str().unwrap(),
        "-q",
        "--out",
        dir.join("o").to_str().unwrap(),
    ]);
    assert_refused(&o, &["heavy.urdf", "<mass value>", "1e300 kg"], &["bounds"]);
    // Principal moments of 1e200 kg·m² were "bounds: the controller
    // model's mass matrix is not positive definite".
    let urdf = std::fs::read_to_string("robots/scara.urdf").unwrap().replacen(
        r#"<inertia ixx="0.005" ixy="0" ixz="0" iyy="0.05" iyz="0" izz="0.05"/>"#,
        r#"<inertia ixx="1e200" ixy="0" ixz="0" iyy="1e200" iyz="0" izz="1e200"/>"#,
        1,
    );
    let spinning = dir.join("spinning.urdf");
    std::fs::write(&spinning, urdf).unwrap();
    let o = run(&[
        "--urdf",
        spinning.to_str().unwrap(),
        "-q",
        "--out",
        dir.join("o").to_str().unwrap(),
    ]);
    assert_refused(&o, &["spinning.urdf", "<inertia>", "1e200 kg·m²"], &["bounds"]);
    // poles = 1e6 was blamed on α.
    let p = default_with(&dir, "poles.toml", &[("poles = 8", "poles = 1e6")]);
    let o = run(&["--scenario", p.to_str().unwrap(), "-q"]);
    assert_refused(&o, &["controller.poles", "1/h = 1000"], &["controller.alpha"]);
    // duration = 0.0005 was diagnosed as a disturbance bound too large (half
    // a period is now refused as not a whole number of periods; five periods
    // are a run too short to judge).
    let p = default_with(&dir, "short.toml", &[("duration = 6.0", "duration = 0.005")]);
    let o = run(&[
        "--scenario",
        p.to_str().unwrap(),
        "-q",
        "--no-plots",
        "--out",
        dir.join("s").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(3));
    let out = stdout(&o);
    assert!(out.contains("too short to judge; lengthen duration"), "{out}");
    assert!(!out.contains("disturbance bound"), "{out}");
    // peak = [1,0,0] said "invalid type: sequence" without the field.
    let text = std::fs::read_to_string("scenarios/robustness/everything.toml")
        .unwrap()
        .replacen("peak = 5.0", "peak = [1,0,0]", 1);
    let p = dir.join("peak.toml");
    std::fs::write(&p, text).unwrap();
    let o = run(&["--scenario", p.to_str().unwrap(), "-q"]);
    assert_refused(&o, &["disturbances[5].peak", "invalid type: sequence"], &[]);
    // sweep --out <existing dir> suggested --resume.
    let o = run(&[
        "sweep",
        "sweeps/default_mass.toml",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_refused(&o, &["--out", "is a directory", "sweep.csv"], &["--resume"]);
    // A device was "exists already: pass --resume …, --force …" (sweep),
    // and "/dev/null: File exists (os error 17)" as a run's directory.
    if Path::new("/dev/full").exists() {
        for args in [
            &["sweep", "sweeps/default_mass.toml", "--out", "/dev/full"][..],
            &[
                "sweep",
                "sweeps/default_mass.toml",
                "--merge",
                "x.csv",
                "--out",
                "/dev/full",
            ][..],
        ] {
            assert_refused(
                &run(args),
                &["--out", "/dev/full is not a regular file"],
                &["--resume", "--force"],
            );
        }
        let o = run(&["--urdf", "robots/scara.urdf", "-q", "--out", "/dev/full"]);
        assert_refused(
            &o,
            &["/dev/full is a device or a pipe, not a directory"],
            &["remove the file"],
        );
    }
    // An unreachable start printed 0.44999999999999996-style coordinates.
    let p = default_with(
        &dir,
        "far.toml",
        &[("task_offset = [", "task_offset = [0.5, 0.0] # ")],
    );
    let o = run(&["--scenario", p.to_str().unwrap(), "-q"]);
    assert_refused(
        &o,
        &["initial.task_offset", "out of reach"],
        &["0000000", "9999999"],
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Text: "T(‖e‖ < 1e-3 )", a Rust enum name ("ModelBased") in the table,
/// the value column off by one on the F̂/M̂ lines, "1 joints".
#[test]
fn terminal_text_is_clean_and_aligned() {
    let dir = tmp("text");
    let o = run(&[
        "-q",
        "--plant",
        "analytic",
        "--duration",
        "0.1",
        "--no-plots",
        "--out",
        dir.to_str().unwrap(),
    ]);
    let out = stdout(&o);
    assert!(!out.contains(" )") && !out.contains("ModelBased"), "{out}");
    // Every "  label   value" line has its value in the same terminal column
    // (characters, less combining marks such as the hat of F̂).
    let column = |s: &str| s.chars().filter(|c| !('\u{300}'..='\u{36f}').contains(c)).count();
    let starts: Vec<usize> = out
        .lines()
        .filter(|l| l.starts_with("  ") && l.contains("   ") && !l.starts_with("   "))
        .map(|l| {
            let label_end = l[2..].find("  ").unwrap() + 2;
            let value = label_end + l[label_end..].len() - l[label_end..].trim_start().len();
            column(&l[..value])
        })
        .collect();
    assert!(starts.len() >= 20, "{out}");
    assert!(starts.iter().all(|&s| s == starts[0]), "{starts:?}\n{out}");
    // A one-joint robot is "1 joint".
    let urdf = dir.join("one.urdf");
    std::fs::write(
        &urdf,
        r#"<robot name="one"><link name="base"/>
  <joint name="j" type="revolute"><parent link="base"/><child link="l"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <link name="l"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
</robot>"#,
    )
    .unwrap();
    let o = run(&["model", "--urdf", urdf.to_str().unwrap(), "--q", "0.1"]);
    assert_refused(&o, &["the robot has 1 joint,"], &["1 joints"]);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A comparison.md row broke when a failure reason contained `|` (as
/// "|τ| = … exceeds its URDF effort limit" does): cells are escaped, so
/// every row has the header's number of columns.
#[test]
fn comparison_rows_survive_a_pipe_in_the_reason() {
    let dir = tmp("pipe");
    let p = default_with(
        &dir,
        "coarse.toml",
        &[("substeps = 4 ", "dt = 0.1\nsubsteps = 4 ")],
    );
    let o = run(&[
        "compare",
        "--controllers",
        "scenario",
        "--scenario",
        p.to_str().unwrap(),
        "--duration",
        "1",
        "--no-plots",
        "--out",
        dir.join("o").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let md = std::fs::read_to_string(dir.join("o/comparison.md")).unwrap();
    let table: Vec<&str> = md.lines().filter(|l| l.starts_with('|')).collect();
    // Column separators: '|' not escaped by a backslash.
    let seps = |l: &str| {
        let b = l.as_bytes();
        (0..b.len())
            .filter(|&i| b[i] == b'|' && (i == 0 || b[i - 1] != b'\\'))
            .count()
    };
    assert!(table.len() >= 3, "{md}");
    assert!(
        table[2].contains("\\|τ\\|"),
        "the reason has a pipe: {}",
        table[2]
    );
    assert!(table.iter().all(|l| seps(l) == seps(table[0])), "{md}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The exit codes are documented where a user looks first.
#[test]
fn help_documents_the_exit_codes() {
    let o = run(&["--help"]);
    let text = stdout(&o);
    assert!(o.status.success());
    for p in ["Exit codes", "0 the command finished", "2 bad input", "3 a run"] {
        assert!(text.contains(p), "--help should say {p:?}: {text}");
    }
    let readme = std::fs::read_to_string("README.md").unwrap();
    assert!(readme.contains("| 3 | a run finished with status failed"));
}
