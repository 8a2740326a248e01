//! The `tsm-testbed` binary as a user meets it: the model command against the
//! closed form, bad input with clear errors (never a panic), whole outputs,
//! and bit-identical reruns.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_tsm-testbed"))
}

fn run(args: &[&str]) -> Output {
    bin().args(args).output().expect("binary runs")
}

/// A short `compare --controllers PRESETS` of the default scenario into `out`, no plots.
fn compare_quick(out: &str, presets: &str) -> Output {
    run(&[
        "compare",
        "-q",
        "--no-plots",
        "--duration",
        "0.3",
        "--controllers",
        presets,
        "--out",
        out,
    ])
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("tsm-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A failed command: exit code 2, a message naming `parts`, and no panic.
fn assert_user_error(o: &Output, parts: &[&str]) {
    let e = stderr(o);
    assert_eq!(o.status.code(), Some(2), "stderr: {e}");
    assert!(!e.contains("panicked"), "{e}");
    for p in parts {
        assert!(e.contains(p), "error {e:?} should mention {p:?}");
    }
}

/// A run that finished with a failed status: exit code 3, the table (with
/// the status naming `parts`) on stdout, no panic.
fn assert_failed_run(o: &Output, parts: &[&str]) {
    let out = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(3), "stdout: {out}\nstderr: {}", stderr(o));
    assert!(!stderr(o).contains("panicked"));
    let status = out
        .lines()
        .find(|l| l.trim_start().starts_with("status "))
        .unwrap_or_else(|| panic!("no status line in {out}"));
    for p in parts {
        assert!(status.contains(p), "status {status:?} should mention {p:?}");
    }
}

#[test]
fn model_json_has_exactly_the_keys_and_matches_the_closed_form() {
    let o = run(&[
        "model",
        "--urdf",
        "robots/scara.urdf",
        "--q",
        "0.3,0.7",
        "--qd",
        "0.5,-1",
        "--qdd",
        "1,2",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let mut keys: Vec<&str> = v.as_object().unwrap().keys().map(String::as_str).collect();
    keys.sort();
    assert_eq!(keys, ["F", "J", "M", "h", "p", "tau"]);
    // DESIGN §1 closed form at q2 = 0.7.
    let m = &v["M"];
    assert!((m[0][0].as_f64().unwrap() - 0.73856).abs() < 5e-6);
    assert!((m[0][1].as_f64().unwrap() - 0.15678).abs() < 5e-6);
    assert!((m[1][1].as_f64().unwrap() - 0.065).abs() < 1e-12);
    // H = [−h(2 q̇1 q̇2 + q̇2²), h q̇1²], h = m2 l1 lc2 sin q2.
    let h = 2.0 * 0.4 * 0.15 * 0.7f64.sin();
    let (qd1, qd2) = (0.5, -1.0);
    assert!((v["h"][0].as_f64().unwrap() - (-h * (2.0 * qd1 * qd2 + qd2 * qd2))).abs() < 1e-12);
    assert!((v["h"][1].as_f64().unwrap() - h * 0.25).abs() < 1e-12);
    let (c1, c12) = (0.3f64.cos(), 1.0f64.cos());
    assert!((v["p"][0].as_f64().unwrap() - (0.4 * c1 + 0.3 * c12)).abs() < 1e-12);
}

#[test]
fn model_rejects_a_wrong_joint_vector() {
    assert_user_error(
        &run(&["model", "--urdf", "robots/scara.urdf", "--q", "0.3"]),
        &["--q", "2 joints"],
    );
    assert_user_error(
        &run(&["model", "--urdf", "robots/missing.urdf"]),
        &["robots/missing.urdf", "cannot read"],
    );
}

/// QA: `model --q 9,9` printed the model at a configuration beyond the
/// SCARA's stops (±2.8, ±2.6 rad in its URDF) without a word. It is still
/// evaluated there, with a note naming each joint beyond its limits.
#[test]
fn model_notes_a_configuration_beyond_the_limits() {
    let o = run(&["model", "--urdf", "robots/scara.urdf", "--q", "9,0.5"]);
    assert!(o.status.success());
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("M   ="), "the model is printed: {text}");
    let notes: Vec<&str> = text.lines().filter(|l| l.starts_with("note:")).collect();
    assert_eq!(notes.len(), 1, "{text}");
    assert!(
        notes[0].contains("joint \"shoulder\" at 9, beyond its URDF limits [-2.8, 2.8]"),
        "{}",
        notes[0]
    );
    let at_limit = run(&["model", "--urdf", "robots/scara.urdf", "--q", "2.8,-2.6"]);
    assert!(!String::from_utf8_lossy(&at_limit.stdout).contains("note:"));
}

/// QA: `model --qd 1e308,1e308 --json` printed `"h": [null,null]` (NaN in
/// the text) and exit 0. Finite inputs whose result overflows are refused,
/// naming the input that overflowed, in both modes; `--help` says what a
/// missing --q is.
#[test]
fn model_refuses_a_result_that_is_not_finite() {
    let model = |extra: &[&str]| {
        let mut args = vec!["model", "--urdf", "robots/scara.urdf", "--q", "0.3,0.7"];
        args.extend_from_slice(extra);
        run(&args)
    };
    for (extra, flag) in [
        (&["--qd", "1e308,1e308", "--json"][..], "--qd"),
        (&["--qd", "1e308,1e308"][..], "--qd"),
        (&["--qdd", "1e308,1e308", "--json"][..], "--qdd"),
    ] {
        let o = model(extra);
        assert_user_error(&o, &[flag, "too large", "not finite", "fix:"]);
        let out = String::from_utf8_lossy(&o.stdout);
        assert!(!out.contains("null") && !out.contains("NaN"), "{extra:?}: {out}");
    }
    // Large but representable: printed.
    let o = model(&["--qd", "1e100,1e100", "--json"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let help = String::from_utf8_lossy(&run(&["model", "--help"]).stdout).into_owned();
    assert!(help.contains("default: all zeros"), "{help}");
}

/// A robot whose tool point (its last link's origin) lies on its last
/// joint's axis: `model` still prints it, with a note that no closed loop
/// runs on it and why; `run` refuses it, naming the URDF and the joint.
#[test]
fn a_tool_on_the_last_axis_is_printed_with_a_note_and_refused_by_run() {
    let text = std::fs::read_to_string("robots/scara.urdf").unwrap().replace(
        "<child link=\"tool\"/>\n    <origin xyz=\"0.3 0 0\"",
        "<child link=\"tool\"/>\n    <origin xyz=\"0 0 0\"",
    );
    assert!(
        text.contains("<origin xyz=\"0 0 0\""),
        "the tool mount moved in robots/scara.urdf"
    );
    let dir = tmp("tool_on_axis");
    let urdf = dir.join("on_axis.urdf");
    std::fs::write(&urdf, &text).unwrap();
    let urdf = urdf.to_str().unwrap();
    let o = run(&["model", "--urdf", urdf]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("note: no closed loop runs on this robot"), "{out}");
    assert!(out.contains("joint \"elbow\" never moves it"), "{out}");
    assert_user_error(
        &run(&["--urdf", urdf, "-q", "--out", dir.join("out").to_str().unwrap()]),
        &["on_axis.urdf", "tool link", "\"elbow\" never moves it", "fix:"],
    );
}

/// Run from another directory, the shipped relative paths are missing: the
/// error says they are read from the working directory, names it, and says
/// to run from the project's root, for the default scenario and for a
/// scenario's own URDF path alike.
#[test]
fn relative_paths_missing_from_another_directory_name_the_working_directory() {
    let dir = tmp("elsewhere");
    let here = |args: &[&str]| bin().current_dir(&dir).args(args).output().expect("binary runs");
    let where_ = dir.canonicalize().unwrap().display().to_string();
    assert_user_error(
        &here(&["--urdf", "robots/scara.urdf", "-q"]),
        &[
            // The default scenario's text is built in: the missing file
            // is the URDF.
            "robots/scara.urdf: URDF file",
            "working directory",
            &where_,
            "project's root",
        ],
    );
    let scenario =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/generalization/vertical_circle_1x.toml");
    assert_user_error(
        &here(&["--scenario", scenario.to_str().unwrap(), "-q"]),
        &[
            // The scenario's field, in its file (it was the URDF's own
            // "URDF file" error, with the fix to pass --urdf robots/scara.urdf).
            "vertical_circle_1x.toml: plant.urdf: robots/vertical_2r.urdf",
            "working directory",
            &where_,
            "correct plant.urdf",
            "project's root",
        ],
    );
    // robustness --dir and a sweep spec's base scenario name it too.
    assert_user_error(
        &here(&["robustness", "--dir", "scenarios/robustness", "-q"]),
        &["--dir", "working directory", &where_],
    );
    let spec = dir.join("s.toml");
    std::fs::write(&spec, "scenario = \"scenarios/default.toml\"\ncases = 2\n").unwrap();
    assert_user_error(
        &here(&["sweep", spec.to_str().unwrap(), "-q"]),
        &[
            "base scenario scenarios/default.toml",
            "working directory",
            &where_,
        ],
    );
}

fn write_scenario(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// The default scenario with one line replaced (or appended).
fn variant(replace: &str, with: &str) -> String {
    let base = std::fs::read_to_string("scenarios/default.toml").unwrap();
    assert!(
        replace.is_empty() || base.contains(replace),
        "default.toml has no {replace:?}"
    );
    if replace.is_empty() {
        format!("{base}\n{with}\n")
    } else {
        base.replacen(replace, with, 1)
    }
}

#[test]
fn bad_scenarios_get_clear_errors() {
    let dir = tmp("bad");
    let cases: Vec<(&str, String, Vec<&str>)> = vec![
        (
            "unknown_key.toml",
            variant("poles = 8 ", "alpah = 0.8\npoles = 8 "),
            vec!["unknown field `alpah`", "unknown_key.toml"],
        ),
        (
            "negative_time.toml",
            variant("duration = 6.0", "duration = -1.0"),
            vec!["duration", "positive"],
        ),
        (
            "nan.toml",
            variant("radius = 0.1", "radius = nan"),
            vec!["trajectory.radius"],
        ),
        (
            "alpha.toml",
            variant("poles = 8 ", "alpha = 1.5\npoles = 8 "),
            vec!["controller.alpha", "(0, 1]"],
        ),
        (
            "alpha_small.toml",
            variant("poles = 8 ", "alpha = 0.6\npoles = 8 "),
            vec!["controller.alpha", "does not converge"],
        ),
        (
            "fractional_periods.toml",
            variant("substeps = 4", "dt = 0.0007\nsubsteps = 4"),
            vec![
                "duration",
                "not a whole number of steps of plant.dt = 0.0007 s",
                "8571.4286 steps",
                "e.g. 5.9997 s",
            ],
        ),
        (
            "shorter_than_a_period.toml",
            variant("duration = 6.0", "duration = 0.0004"),
            vec!["duration", "shorter than one step of plant.dt = 0.001 s"],
        ),
        (
            "overflowing_period.toml",
            variant("period = 4.0", "period = 1e-300"),
            vec!["trajectory", "desired motion is not finite", "p̈_d at t = 0 s"],
        ),
        (
            "overflowing_poles.toml",
            variant("poles = 8 ", "poles = 1e300 "),
            vec!["controller.poles / k1, k2, k3", "not all finite"],
        ),
        (
            "blank_name.toml",
            variant("name = \"default\"", "name = \"  \""),
            vec!["name", "one path component"],
        ),
        (
            "outside.toml",
            variant("radius = 0.1", "radius = 0.5"),
            vec!["trajectory", "leaves the workspace", "t = "],
        ),
        (
            "hurwitz.toml",
            variant("poles = 8 ", "k1 = 100\nk2 = 1\nk3 = 1 "),
            vec!["Hurwitz"],
        ),
        (
            "unknown_controller.toml",
            variant("kind = \"finite_time\"", "kind = \"magic\""),
            vec![
                "[controller]",
                "kind = \"magic\"",
                "unknown variant `magic`",
                "finite_time",
            ],
        ),
        (
            "no_plant.toml",
            variant("urdf = \"robots/scara.urdf\"", "urdf = \"robots/nope.urdf\""),
            vec!["robots/nope.urdf", "cannot read"],
        ),
        (
            "bad_scale.toml",
            variant("mass = 1.3", "mass = -1.3"),
            vec!["model.scale.mass"],
        ),
        // A required table left out: named as a table, with keys to write.
        (
            "no_initial.toml",
            variant("[initial]", "[unused]")
                .replacen("task_offset = [0.03, -0.02]", "", 1)
                .replacen("q_seed = [0.0, 1.5]", "", 1)
                .replacen("[unused]", "", 1),
            vec!["[initial]", "has no [initial] table", "task_offset = [0.0, 0.0]"],
        ),
        (
            "empty.toml",
            "# nothing yet\n\n".to_string(),
            vec!["empty.toml", "the file is empty", "scenarios/default.toml"],
        ),
        // A name is a path component of out/<name>/: "../../x" would write
        // (and delete old plots) outside out/.
        (
            "traversal.toml",
            variant("name = \"default\"", "name = \"../../evil\""),
            vec!["name", "../../evil", "one path component"],
        ),
        (
            "empty_name.toml",
            variant("name = \"default\"", "name = \"\""),
            vec!["name", "one path component"],
        ),
        // φ = 1e20 + ω t is 1e20: the path would stand still.
        (
            "huge_phase.toml",
            variant("period = 4.0", "period = 4.0\nphase = 1e20"),
            vec!["trajectory.phase", "within one turn"],
        ),
        // μ = 0 is M̂ = 0; and the default M̂ (damped task inertia) reads no μ.
        (
            "mu_zero.toml",
            variant("margin = 0.1", "margin = 0.1\nmu = 0.0"),
            vec!["bounds.mu", "> 0"],
        ),
        (
            "mu_unused.toml",
            variant("margin = 0.1", "margin = 0.1\nmu = 5.0"),
            vec!["bounds.mu", "does not use μ", "scaled_identity"],
        ),
        // serde's words ("expected struct ParameterScales", "expected a
        // sequence") in TOML's, with the TOML fix; a bad key of a
        // [[disturbances]] entry on its own line, not the entry's header.
        (
            "scale_value.toml",
            variant("[model.scale]", "[model]\nscale = 1.3\n#")
                .replacen("mass = 1.3\n", "", 1)
                .replacen("inertia = 1.3\n", "", 1),
            vec!["expected a table of keys", "write [model.scale]"],
        ),
        (
            "single_brackets.toml",
            variant("", "[disturbances]\nkind = \"drag\"\ncoefficient = 1.0"),
            vec![
                "[disturbances] is a list of tables",
                "[[disturbances]] (double brackets)",
            ],
        ),
        (
            "entry_key.toml",
            variant(
                "",
                "[[disturbances]]\nkind = \"drag\"\ncoefficient = 1.0\ncoeficient = 2",
            ),
            vec!["disturbances[0].coeficient", "(`coeficient = 2`)"],
        ),
        (
            "seed_beyond_limits.toml",
            variant("q_seed = [0.0, 1.5]", "q_seed = [100.0, -100.0]"),
            vec!["initial.q_seed", "shoulder", "outside its URDF limits"],
        ),
        // A required top-level key left out: where it goes.
        (
            "no_duration.toml",
            variant("duration = 6.0", ""),
            vec!["duration", "does not set duration", "before the first [table]"],
        ),
    ];
    for (name, text, parts) in cases {
        let p = write_scenario(&dir, name, &text);
        let out = dir.join(format!("{name}.out"));
        let o = run(&[
            "--scenario",
            p.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "-q",
        ]);
        assert_user_error(&o, &parts);
        assert!(!out.exists(), "{name}: a refused run must write nothing");
    }
    // An empty output.dir, without the --out that would override it.
    let p = write_scenario(
        &dir,
        "empty_output_dir.toml",
        &variant("", "[output]\ndir = \"\""),
    );
    let o = run(&["--scenario", p.to_str().unwrap(), "-q"]);
    assert_user_error(&o, &["output.dir", "working directory"]);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Near the stretched singularity the μ I choice has ρ ≥ 1 over the region:
/// the run is refused with the reason, not started.
#[test]
fn rho_at_least_one_is_refused() {
    let dir = tmp("rho");
    let text = variant("poles = 8 ", "m_hat = \"scaled_identity\"\npoles = 8 ")
        .replacen("center = [0.35, 0.25]", "center = [0.45, 0.3]", 1)
        .replacen(
            "margin = 0.1",
            "margin = 0.1\nregion_lower = [-1.0, 0.0]\nregion_upper = [1.0, 2.0]",
            1,
        );
    let p = write_scenario(&dir, "rho.toml", &text);
    assert_user_error(
        &run(&[
            "--scenario",
            p.to_str().unwrap(),
            "-q",
            "--out",
            dir.join("o").to_str().unwrap(),
        ]),
        &[
            "bounds.region_lower/region_upper",
            "ρ",
            "≥ 1",
            "λ = 0",
            "where J loses rank",
        ],
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A diverging loop is stopped with its time and cause; the outputs written
/// are whole and say "failed", and the command exits 3 (a failed run, not
/// bad input), the table on stdout. Ideal actuators: drives saturating at the
/// URDF effort keep this arm's state finite.
#[test]
fn diverging_run_is_reported_as_failed() {
    let dir = tmp("div");
    let text = variant("poles = 8 ", "preset = \"paper\"\nalpha = 0.95\npoles = 400 ").replacen(
        "[plant]\n",
        "[plant]\nactuator_limits = false\n",
        1,
    );
    let p = write_scenario(&dir, "div.toml", &text);
    let out = dir.join("o");
    let o = run(&[
        "--scenario",
        p.to_str().unwrap(),
        "-q",
        "--out",
        out.to_str().unwrap(),
        "--duration",
        "1",
        "--no-plots",
    ]);
    assert_failed_run(&o, &["diverged at t = ", "non-finite"]);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "failed");
    let kinds: Vec<&str> = summary["failures"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["kind"].as_str().unwrap())
        .collect();
    assert!(kinds.contains(&"diverged"), "{kinds:?}");
    // In the order they happened.
    let times: Vec<f64> = summary["failures"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|f| f["t"].as_f64())
        .collect();
    assert!(times.windows(2).all(|w| w[0] <= w[1]), "{times:?}");
    assert!(
        std::fs::read_dir(&out).unwrap().all(|e| !e
            .unwrap()
            .file_name()
            .to_string_lossy()
            .ends_with(".partial"))
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Same scenario and seed → bit-identical log.csv and summary.json.
#[test]
fn runs_are_bit_identical() {
    let dir = tmp("det");
    let mut files = Vec::new();
    for k in 0..2 {
        let out = dir.join(format!("run{k}"));
        let o = run(&[
            "--urdf",
            "robots/scara.urdf",
            "--duration",
            "1",
            "-q",
            "--no-plots",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        files.push((
            std::fs::read(out.join("log.csv")).unwrap(),
            std::fs::read(out.join("summary.json")).unwrap(),
        ));
    }
    assert!(files[0].0.len() > 1000);
    assert!(files[0] == files[1], "two runs of the same scenario differ");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn default_run_writes_every_output() {
    let dir = tmp("outputs");
    let o = run(&[
        "--urdf",
        "robots/scara.urdf",
        "--duration",
        "2.5",
        "-q",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    for f in [
        "log.csv",
        "summary.json",
        "path.svg",
        "error.svg",
        "torques.svg",
        "sliding.svg",
        "dashboard.svg",
    ] {
        assert!(dir.join(f).exists(), "missing {f}");
    }
    let log = std::fs::read_to_string(dir.join("log.csv")).unwrap();
    let header = log.lines().next().unwrap();
    assert_eq!(
        header,
        "t,q1,q2,qd1,qd2,qdd1,qdd2,p1,p2,pd1,pd2,e1,e2,s1,s2,tau1,tau2,gamma,\
         q_meas1,q_meas2,qd_meas1,qd_meas2,qdd_meas1,qdd_meas2,alpha0,alpha1,d_norm,tau_cmd1,tau_cmd2,clearance"
    );
    assert_eq!(log.lines().count(), 1 + 2501);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "ok");
    for k in ["1e-3", "1e-4", "1e-5"] {
        assert!(summary["metrics"]["convergence_time"][k].is_number(), "{k}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Every subcommand's --help works (clap checks each command's structure
/// only when it is used, so a broken one would panic for its users alone).
#[test]
fn every_subcommand_has_working_help() {
    for sub in ["run", "model", "finite-time", "compare", "robustness", "sweep"] {
        let o = run(&[sub, "--help"]);
        assert!(o.status.success(), "{sub} --help: {}", stderr(&o));
    }
}

#[test]
fn help_teaches_the_main_commands() {
    let o = run(&["--help"]);
    let h = String::from_utf8_lossy(&o.stdout);
    for part in [
        "--urdf",
        "--scenario",
        "model",
        "compare",
        "finite-time",
        "robustness",
        "sweep",
    ] {
        assert!(h.contains(part), "--help should mention {part}");
    }
}

/// Start the binary with `args`, wait (at most 60 s) until `ready` holds,
/// send it SIGINT, and return its output (stderr captured).
fn interrupt_when(args: &[&str], ready: impl Fn() -> bool) -> std::process::Output {
    signal_when("-INT", args, ready)
}

/// [`interrupt_when`] with the signal `signal` (`-INT`, `-TERM`).
fn signal_when(signal: &str, args: &[&str], ready: impl Fn() -> bool) -> std::process::Output {
    let child = std::process::Command::new(env!("CARGO_BIN_EXE_tsm-testbed"))
        .args(args)
        .stderr(std::process::Stdio::piped())
        .stdout(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let start = std::time::Instant::now();
    while !ready() {
        assert!(start.elapsed().as_secs() < 60, "not ready after 60 s: {args:?}");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let kill = std::process::Command::new("kill")
        .args([signal, &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    child.wait_with_output().unwrap()
}

/// Ctrl-C during a sweep stops it with exit code 130 and prints the command
/// that continues it (the same spec and CSV, with --resume); the finished
/// cases are in the CSV.
#[test]
fn interrupted_sweep_prints_the_resume_command() {
    let dir = tmp("sigint");
    let csv = dir.join("cases.csv");
    let csv_arg = csv.to_str().unwrap();
    // Once the first case is finished: a header and one row.
    let out = interrupt_when(
        &[
            "sweep",
            "sweeps/default_mass.toml",
            "-q",
            "--threads",
            "1",
            "--out",
            csv_arg,
        ],
        || std::fs::read_to_string(&csv).map_or(0, |t| t.lines().count()) >= 2,
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{err}");
    let want = format!(
        "tsm-testbed sweep sweeps/default_mass.toml --resume --out {} --threads 1",
        csv.display()
    );
    assert!(err.contains(&want), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `finite-time --urdf` runs that robot, as `run --urdf` does: without
/// --scenario, its default conditions on a circle in its own workspace (it
/// was refused as an unknown argument).
#[test]
fn finite_time_runs_the_urdf_it_is_given() {
    let out = tmp("finite-time-urdf");
    let o = run(&[
        "finite-time",
        "--urdf",
        "robots/rrp.urdf",
        "--alphas",
        "1",
        "--out",
        out.to_str().unwrap(),
    ]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "stderr: {}", stderr(&o));
    assert!(text.contains("robot \"rrp\""), "{text}");
    let svg = std::fs::read_to_string(out.join("finite_time.svg")).unwrap();
    assert!(
        svg.contains("default_rrp"),
        "the figure's title names the rrp's scenario"
    );
    std::fs::remove_dir_all(&out).unwrap();
}

/// `compare --controllers` takes `-q` as `run` and `robustness` do (it was
/// "unexpected argument '-q'"; the progress bar it silences shows only on a
/// terminal).
#[test]
fn compare_takes_quiet() {
    let out = tmp("compare-quiet");
    let o = run(&[
        "compare",
        "--controllers",
        "computed_torque",
        "--duration",
        "0.3",
        "--no-plots",
        "-q",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!stderr(&o).contains("unexpected argument"), "{}", stderr(&o));
    assert!(out.join("comparison.md").exists(), "stderr: {}", stderr(&o));
    std::fs::remove_dir_all(&out).unwrap();
}

/// A failed α run of `finite-time` is failed in every output: the exit
/// code, the terminal, decades.md (its status table) and report.html —
/// not only on the terminal (decades.md had only the decades, none of
/// which a run that diverges at once crosses).
#[test]
fn finite_time_reports_a_failed_run_in_every_output() {
    let dir = tmp("finite-time-failed");
    // A 10⁵ N push on the tool: the arm leaves the path at once.
    let text = variant(
        "",
        "[[disturbances]]\nkind = \"constant_force\"\nlink = \"tool\"\nforce = [1e5, 0.0, 0.0]",
    )
    .replacen("duration = 6.0", "duration = 0.5", 1);
    let sc = write_scenario(&dir, "pushed.toml", &text);
    let out = dir.join("out");
    let o = run(&[
        "finite-time",
        "--scenario",
        sc.to_str().unwrap(),
        "--alphas",
        "0.9",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(3), "stderr: {}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("FAILED"));
    let md = std::fs::read_to_string(out.join("decades.md")).unwrap();
    assert!(md.contains("| 0.9 | failed: "), "decades.md: {md}");
    assert!(!md.contains("| ok |"), "decades.md: {md}");
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("<td>failed: "), "report.html has the failed status");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A bad value given to `finite-time` by a flag is that flag's error, not
/// the scenario file's (it was reported as `scenarios/default.toml:
/// controller.alpha`, a field the file does not set), and it is refused
/// before any α runs: nothing is written.
#[test]
fn finite_time_names_the_flag_that_gave_the_bad_value() {
    let out = tmp("finite-time-bad-alpha");
    let o = run(&["finite-time", "--alphas", "0.9,2", "--out", out.to_str().unwrap()]);
    assert_user_error(&o, &["--alphas", "α = 2", "outside (0, 1]"]);
    assert!(!stderr(&o).contains("default.toml"), "{}", stderr(&o));
    assert!(!out.join("decades.md").exists(), "no α ran");
    let o = run(&[
        "finite-time",
        "--alphas",
        "0.9,nan",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_user_error(&o, &["--alphas", "α = NaN"]);
    assert!(!stderr(&o).contains("default.toml"), "{}", stderr(&o));
    // QA: a repeated α ran the same law twice (compare refuses a repeated
    // name); 1 and 1.0 are one α.
    let o = run(&[
        "finite-time",
        "--alphas",
        "0.9,1,1.0",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_user_error(
        &o,
        &["--alphas", "α = 1 is given more than once", "give each α once"],
    );
    assert!(!out.join("decades.md").exists(), "no α ran");
    // A --dt that does not divide the duration: the fix is a --dt that does
    // (it offered a duration of 5.9997 s, which the scenario's dt refuses),
    // and the --dt it offers is accepted.
    let o = run(&[
        "finite-time",
        "--dt",
        "0.0007",
        "--alphas",
        "1",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_user_error(&o, &["--dt:", "give a --dt that divides duration = 6 s"]);
    let e = stderr(&o);
    let offered = e.split("e.g. --dt ").nth(1).unwrap().trim();
    let o = run(&[
        "finite-time",
        "--dt",
        offered,
        "--alphas",
        "1",
        "-q",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.code() != Some(2), "--dt {offered}: {}", stderr(&o));
    // QA: a --dt too fine for 10⁸ steps was offered back as the fix.
    let o = run(&[
        "finite-time",
        "--dt",
        "1e-9",
        "--alphas",
        "1",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_user_error(&o, &["--dt:", "more than 10⁸ steps", "(at --dt 1e-9)"]);
    let e = stderr(&o);
    let offered: f64 = e.split("e.g. --dt ").nth(1).unwrap().trim().parse().unwrap();
    assert!(
        offered > 1e-9 && 6.0 / offered <= 1e8 * (1.0 + 1e-9),
        "offered --dt {offered}: {e}"
    );
    std::fs::remove_dir_all(&out).unwrap();
}

/// `compare` prints the scenario's notes as `run` does (and keeps them in
/// comparison.md): cut to 1 s, the payload of `payload_change` (from 1.5 s)
/// never acts.
#[test]
fn compare_prints_the_scenarios_notes() {
    let out = tmp("compare-notes");
    let o = run(&[
        "compare",
        "--controllers",
        "default",
        "--scenario",
        "scenarios/robustness/payload_change.toml",
        "--duration",
        "1",
        "--no-plots",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "stderr: {}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("note: disturbances[0] (payload_ramp)") && text.contains("never acts"),
        "{text}"
    );
    let md = std::fs::read_to_string(out.join("comparison.md")).unwrap();
    assert!(md.contains("never acts"), "{md}");
    std::fs::remove_dir_all(&out).unwrap();
}

/// A `[plant] tool` the URDF lacks, or one fixed to the base, is the
/// scenario's error: it names the scenario file and `plant.tool`, not the URDF.
#[test]
fn a_bad_plant_tool_names_the_scenario_field() {
    let dir = tmp("bad_tool");
    let text = std::fs::read_to_string("scenarios/default.toml").unwrap();
    assert!(text.contains("\n[plant]\n"), "default.toml has no [plant] table");
    for (tool, problem) in [
        ("base_link", "fixed to the base"),
        ("no_such_link", "has no link \"no_such_link\""),
    ] {
        let sc = write_scenario(
            &dir,
            &format!("{tool}.toml"),
            &text.replace("\n[plant]\n", &format!("\n[plant]\ntool = \"{tool}\"\n")),
        );
        assert_user_error(
            &run(&[
                "--scenario",
                sc.to_str().unwrap(),
                "-q",
                "--out",
                dir.join("out").to_str().unwrap(),
            ]),
            &[&format!("{tool}.toml: plant.tool"), problem, "fix:"],
        );
    }
}

/// QA: `--urdf /dev/zero` (or a scenario, a sweep spec) read without end,
/// filling the memory. An input is read up to 64 MiB and refused beyond,
/// naming the file.
#[test]
fn an_endless_input_is_refused_not_read_forever() {
    if !Path::new("/dev/zero").exists() {
        return;
    }
    for (args, what) in [
        (&["--urdf", "/dev/zero", "-q"][..], "URDF file"),
        (&["--scenario", "/dev/zero", "-q"][..], "scenario file"),
        (&["sweep", "/dev/zero", "-q"][..], "sweep spec"),
    ] {
        assert_user_error(&run(args), &["/dev/zero", what, "longer than 64 MiB"]);
    }
    // A sweep's own CSVs (a shard to merge, a CSV to resume) are regular files.
    let out = tmp("endless_merge").join("merged.csv");
    let o = run(&[
        "sweep",
        "sweeps/default_mass.toml",
        "--merge",
        "/dev/zero",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_user_error(&o, &["/dev/zero", "shard CSV", "not a regular file"]);
}

/// QA: a signal while the plots and the report were being written left a
/// hidden `.NAME.PID.partial` behind in about one run in ten: the handler
/// removed the partials it knew of, and the main thread created the next
/// before the handler's exit. Creating a partial and interrupting are now
/// ordered by one lock. Signalled as soon as a plot's partial appears, the
/// moment of the race, runs leave no partial file; an interrupted run also
/// removes the output directory it created (nothing of it was written).
#[test]
fn a_signal_while_the_report_is_written_leaves_no_partial_file() {
    let dir = tmp("sigint_plots");
    for round in 0..8 {
        let out = dir.join(format!("r{round}"));
        let child = bin()
            .args(["--urdf", "robots/scara.urdf", "--duration", "0.3", "-q", "--out"])
            .arg(&out)
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        let start = std::time::Instant::now();
        let plot_partial = || {
            std::fs::read_dir(&out).is_ok_and(|d| {
                d.flatten().any(|e| {
                    let n = e.file_name().to_string_lossy().into_owned();
                    n.ends_with(".partial") && n.contains(".svg.")
                })
            })
        };
        while !plot_partial() && start.elapsed().as_secs() < 60 {
            std::thread::sleep(std::time::Duration::from_micros(200));
        }
        let _ = std::process::Command::new("kill")
            .args(["-INT", &child.id().to_string()])
            .status();
        let o = child.wait_with_output().unwrap();
        assert!(
            matches!(o.status.code(), Some(0 | 3 | 130)),
            "round {round}: {:?}",
            o.status
        );
        if !out.exists() {
            // Interrupted before its commit: gone, as it was before the run.
            assert_eq!(o.status.code(), Some(130), "round {round}");
            continue;
        }
        let left: Vec<String> = std::fs::read_dir(&out)
            .unwrap()
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| n.ends_with(".partial") || n.ends_with(".previous"))
            .collect();
        assert!(left.is_empty(), "round {round}: left {left:?}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The partial of `dir/log.csv` being streamed by some process
/// (`.log.csv.PID.partial`), if one is there and holds data.
fn log_partial_with_data(dir: &Path) -> bool {
    std::fs::read_dir(dir).unwrap().any(|e| {
        let e = e.unwrap();
        let name = e.file_name().to_string_lossy().into_owned();
        name.starts_with(".log.csv.") && name.ends_with(".partial") && e.metadata().is_ok_and(|m| m.len() > 0)
    })
}

/// Ctrl-C during a run stops it with exit code 130 and leaves no
/// half-written file: the log being streamed (`.log.csv.PID.partial`) is
/// removed, and the message says so.
#[test]
fn interrupted_run_leaves_no_partial_file() {
    let dir = tmp("sigint_run");
    // An earlier run's outputs, which the interrupted run must leave as they are.
    let earlier = run(&[
        "--urdf",
        "robots/scara.urdf",
        "--duration",
        "0.05",
        "-q",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(earlier.status.code(), Some(3), "{}", stderr(&earlier));
    let before = snapshot(&dir);
    // Once the log is being written.
    let out = interrupt_when(
        &[
            "--urdf",
            "robots/scara.urdf",
            "--duration",
            "600",
            "-q",
            "--out",
            dir.to_str().unwrap(),
        ],
        || log_partial_with_data(&dir),
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{err}");
    assert!(
        err.contains("interrupted: 1 unfinished output file removed"),
        "{err}"
    );
    // No partial file, and the earlier run's set whole: no file of the
    // interrupted run beside the earlier ones.
    assert_eq!(snapshot(&dir), before);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// QA: two runs started at once into one directory wrote the same hidden
/// `.log.csv.partial` (one truncating the other's) and the second rename
/// failed with exit code 2. Now each process has its own partials and the
/// renames of a set are locked per directory: both runs finish, and the
/// directory holds one run whole — its log.csv as long as its summary.json
/// says, every row complete — and no hidden file.
#[test]
fn two_runs_into_one_directory_leave_one_whole_run() {
    let dir = tmp("two_at_once");
    let spawn = |duration: &str| {
        bin()
            .args([
                "--urdf",
                "robots/scara.urdf",
                "--duration",
                duration,
                "-q",
                "--no-plots",
                "--out",
            ])
            .arg(&dir)
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap()
    };
    for _ in 0..3 {
        let (a, b) = (spawn("0.4"), spawn("0.5"));
        for child in [a, b] {
            let o = child.wait_with_output().unwrap();
            // 0 or 3 (a run this short may fail its verdict), never an error.
            assert!(matches!(o.status.code(), Some(0 | 3)), "{}", stderr(&o));
        }
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
        let log = std::fs::read_to_string(dir.join("log.csv")).unwrap();
        let mut lines = log.lines();
        let columns = lines.next().unwrap().split(',').count();
        let rows: Vec<&str> = lines.collect();
        assert!(
            rows.iter().all(|r| r.split(',').count() == columns),
            "a torn or mixed row"
        );
        let last_t: f64 = rows.last().unwrap().split(',').next().unwrap().parse().unwrap();
        let duration = summary["duration"]
            .as_f64()
            .expect("summary.json has the duration");
        assert!(
            (last_t - duration).abs() < 1e-9,
            "log.csv ends at {last_t} s, summary.json says {duration} s"
        );
        let hidden: Vec<String> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.starts_with('.'))
            .collect();
        assert!(hidden.is_empty(), "{hidden:?}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Every entry of `dir` (hidden ones too), sorted: its name and its bytes
/// (None for a directory).
fn snapshot(dir: &Path) -> Vec<(String, Option<Vec<u8>>)> {
    let mut entries: Vec<(String, Option<Vec<u8>>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            let bytes = e
                .file_type()
                .unwrap()
                .is_file()
                .then(|| std::fs::read(e.path()).unwrap());
            (e.file_name().to_string_lossy().into_owned(), bytes)
        })
        .collect();
    entries.sort();
    entries
}

/// A run's outputs move into place together or not at all: when the last
/// file of the set (report.html) cannot be put in place (a directory stands
/// there), the run fails with exit code 2, saying the earlier outputs are
/// untouched, and the directory is byte for byte what it was — the earlier
/// run's log.csv, summary.json and plots, no partial file, no file of this
/// run. Without plots the same: the earlier plots are removed only when the
/// new set goes in.
#[test]
fn a_run_whose_last_output_cannot_be_written_leaves_the_directory_as_it_was() {
    let dir = tmp("set");
    let out = dir.join("out");
    let first = run(&[
        "--urdf",
        "robots/scara.urdf",
        "--duration",
        "0.05",
        "-q",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(first.status.code(), Some(3), "{}", stderr(&first));
    let duration = |d: &Path| -> f64 {
        let s: serde_json::Value =
            serde_json::from_slice(&std::fs::read(d.join("summary.json")).unwrap()).unwrap();
        s["duration"].as_f64().unwrap()
    };
    assert_eq!(duration(&out), 0.05);
    std::fs::remove_file(out.join("report.html")).unwrap();
    std::fs::create_dir(out.join("report.html")).unwrap();
    std::fs::write(out.join("report.html").join("keep"), b"not ours").unwrap();
    let before = snapshot(&out);
    assert!(before.iter().any(|(n, _)| n == "dashboard.svg"), "{before:?}");
    for plots in [&[][..], &["--no-plots"][..]] {
        let mut args = vec![
            "--urdf",
            "robots/scara.urdf",
            "--duration",
            "0.15",
            "-q",
            "--out",
            out.to_str().unwrap(),
        ];
        args.extend(plots);
        let second = run(&args);
        assert_user_error(&second, &["report.html", "is a directory", "untouched"]);
        assert_eq!(snapshot(&out), before, "{plots:?}");
        assert_eq!(duration(&out), 0.05);
    }
    // Once the way is clear, the same run writes its whole set.
    std::fs::remove_dir_all(out.join("report.html")).unwrap();
    let third = run(&[
        "--urdf",
        "robots/scara.urdf",
        "--duration",
        "0.15",
        "-q",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(third.status.code(), Some(3), "{}", stderr(&third));
    assert_eq!(duration(&out), 0.15);
    let names: Vec<String> = snapshot(&out).into_iter().map(|(n, _)| n).collect();
    let mut expected = vec!["log.csv", "report.html", "summary.json"];
    expected.extend(tsm_testbed::report::run_plots::PLOT_FILES);
    expected.sort();
    assert_eq!(names, expected);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Every file and directory under `dir`, by path relative to it, each
/// file with its bytes (a directory: None), sorted: two trees compare equal
/// only if they hold the same entries with the same contents.
fn tree(dir: &Path) -> Vec<(String, Option<Vec<u8>>)> {
    fn walk(root: &Path, dir: &Path, out: &mut Vec<(String, Option<Vec<u8>>)>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let e = e.unwrap();
            let path = e.path();
            let name = path.strip_prefix(root).unwrap().to_string_lossy().into_owned();
            if e.file_type().unwrap().is_dir() {
                out.push((name, None));
                walk(root, &path, out);
            } else {
                out.push((name, Some(std::fs::read(&path).unwrap())));
            }
        }
    }
    let mut out = Vec::new();
    walk(dir, dir, &mut out);
    out.sort();
    out
}

/// `dir` holds exactly the tree `before` ([`tree`]), byte for byte; else
/// the failure names the entries that differ (not their bytes).
fn assert_tree_unchanged(dir: &Path, before: &[(String, Option<Vec<u8>>)]) {
    let after = tree(dir);
    let differ: Vec<&String> = before
        .iter()
        .filter(|e| !after.contains(e))
        .chain(after.iter().filter(|e| !before.contains(e)))
        .map(|(name, _)| name)
        .collect();
    assert!(differ.is_empty(), "changed, added or removed: {differ:?}");
}

/// `dir/summary.json`'s duration.
fn summary_duration(dir: &Path) -> f64 {
    let s: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("summary.json")).unwrap()).unwrap();
    s["duration"].as_f64().unwrap()
}

/// QA: a comparison whose own table could not be put in place (a directory
/// stands at comparison.md) had already replaced its runs' directories:
/// `scenario/summary.json` said one scenario, comparison.csv beside it
/// another. Now the runs' reports and the comparison's files are one set:
/// the failed comparison (exit 2) says nothing of it was written, and the
/// directory is byte for byte what it was — no run replaced, no directory
/// of a new row, no partial file. Once the way is clear, the comparison
/// writes all of it.
#[test]
fn a_compare_whose_table_cannot_be_written_leaves_the_directory_as_it_was() {
    let dir = tmp("compare_set");
    let out = dir.join("out");
    let compare = |scenario: &str, controllers: &str| {
        run(&[
            "compare",
            "--controllers",
            controllers,
            "--scenario",
            scenario,
            "--duration",
            "0.3",
            "-q",
            "--out",
            out.to_str().unwrap(),
        ])
    };
    let first = compare("scenarios/default.toml", "scenario,computed_torque");
    assert_eq!(first.status.code(), Some(0), "{}", stderr(&first));
    std::fs::remove_file(out.join("comparison.md")).unwrap();
    std::fs::create_dir(out.join("comparison.md")).unwrap();
    let before = tree(&out);
    let second = compare("scenarios/paper.toml", "scenario,computed_torque,transpose_pd");
    assert_user_error(
        &second,
        &[
            "comparison.md",
            "is a directory",
            "nothing of this comparison was written",
        ],
    );
    assert_tree_unchanged(&out, &before);
    // The way clear, every file is the new comparison's.
    std::fs::remove_dir(out.join("comparison.md")).unwrap();
    let third = compare("scenarios/paper.toml", "scenario,computed_torque,transpose_pd");
    assert_eq!(third.status.code(), Some(0), "{}", stderr(&third));
    let md = std::fs::read_to_string(out.join("comparison.md")).unwrap();
    assert!(md.contains("transpose_pd"), "{md}");
    for label in ["scenario", "computed_torque", "transpose_pd"] {
        let s: serde_json::Value =
            serde_json::from_slice(&std::fs::read(out.join(label).join("summary.json")).unwrap()).unwrap();
        assert_eq!(s["scenario"], "paper", "{label}");
    }
    let hidden: Vec<String> = tree(&out)
        .into_iter()
        .map(|(n, _)| n)
        .filter(|n| n.ends_with(".partial") || n.ends_with(".previous"))
        .collect();
    assert!(hidden.is_empty(), "{hidden:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// SIGTERM during a comparison, once its first run is finished and the
/// second running: exit 130, the message says nothing was written, and the
/// directory is byte for byte the earlier comparison's (its first run's
/// directory was already replaced, beside the earlier table).
#[test]
fn an_interrupted_compare_leaves_the_directory_as_it_was() {
    let dir = tmp("compare_sigterm");
    let out = dir.join("out");
    let args = |duration: &'static str| {
        vec![
            "compare".to_string(),
            "--controllers".into(),
            "scenario,computed_torque".into(),
            "--no-plots".into(),
            "--duration".into(),
            duration.into(),
            "-q".into(),
            "--out".into(),
            out.to_str().unwrap().into(),
        ]
    };
    let first_args = args("0.2");
    let first = run(&first_args.iter().map(String::as_str).collect::<Vec<_>>());
    assert_eq!(first.status.code(), Some(0), "{}", stderr(&first));
    let before = tree(&out);
    // The first run (scenario) is done once the second's log is streaming.
    let second = out.join("computed_torque");
    let long_args = args("120");
    let o = signal_when(
        "-TERM",
        &long_args.iter().map(String::as_str).collect::<Vec<_>>(),
        || second.is_dir() && log_partial_with_data(&second),
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(130), "{err}");
    assert!(err.contains("nothing of this command was written"), "{err}");
    assert_tree_unchanged(&out, &before);
    assert_eq!(summary_duration(&out.join("scenario")), 0.2);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A suite of `scenarios`, (file name, duration in s) of the default
/// scenario, written into a fresh `dir/NAME`.
fn suite(dir: &Path, name: &str, scenarios: &[(&str, &str)]) -> PathBuf {
    let s = dir.join(name);
    let _ = std::fs::remove_dir_all(&s);
    std::fs::create_dir_all(&s).unwrap();
    for (file, duration) in scenarios {
        write_scenario(
            &s,
            file,
            &variant("duration = 6.0", &format!("duration = {duration}")),
        );
    }
    s
}

/// QA: a robustness suite whose last report could not be put in place (a
/// directory at `b/report.html`) had already replaced `a/`, beside the
/// earlier robustness.md. Now the suite is one set: exit 2, a note that
/// nothing was written, and the directory byte for byte as it was — `a/`
/// the earlier run's, no directory for the new scenario `c`.
#[test]
fn a_robustness_suite_whose_report_cannot_be_written_leaves_the_directory_as_it_was() {
    let dir = tmp("robustness_set");
    let out = dir.join("out");
    let robustness = |suite: &Path| {
        run(&[
            "robustness",
            "--dir",
            suite.to_str().unwrap(),
            "-q",
            "--out",
            out.to_str().unwrap(),
        ])
    };
    let earlier = suite(&dir, "s1", &[("a.toml", "0.2"), ("b.toml", "0.2")]);
    let first = robustness(&earlier);
    assert_eq!(first.status.code(), Some(0), "{}", stderr(&first));
    std::fs::remove_file(out.join("b").join("report.html")).unwrap();
    std::fs::create_dir(out.join("b").join("report.html")).unwrap();
    let before = tree(&out);
    let later = suite(
        &dir,
        "s2",
        &[("a.toml", "0.3"), ("b.toml", "0.3"), ("c.toml", "0.3")],
    );
    let second = robustness(&later);
    assert_user_error(
        &second,
        &[
            "report.html",
            "is a directory",
            "nothing of this robustness suite was written",
        ],
    );
    assert_tree_unchanged(&out, &before);
    assert_eq!(summary_duration(&out.join("a")), 0.2);
    // The way clear, every file is the new suite's.
    std::fs::remove_dir(out.join("b").join("report.html")).unwrap();
    let third = robustness(&later);
    assert_eq!(third.status.code(), Some(0), "{}", stderr(&third));
    for s in ["a", "b", "c"] {
        assert_eq!(summary_duration(&out.join(s)), 0.3, "{s}");
    }
    let md = std::fs::read_to_string(out.join("robustness.md")).unwrap();
    assert!(md.contains("| c |"), "{md}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// SIGTERM during a robustness suite, once its first scenario is finished
/// and a new one (no directory of it before) running: exit 130, nothing
/// written, the directory byte for byte as it was.
#[test]
fn an_interrupted_robustness_suite_leaves_the_directory_as_it_was() {
    let dir = tmp("robustness_sigterm");
    let out = dir.join("out");
    let earlier = suite(&dir, "s1", &[("a.toml", "0.2")]);
    let first = run(&[
        "robustness",
        "--dir",
        earlier.to_str().unwrap(),
        "-q",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(first.status.code(), Some(0), "{}", stderr(&first));
    let before = tree(&out);
    let later = suite(&dir, "s2", &[("a.toml", "0.3"), ("c.toml", "600.0")]);
    let c = out.join("c");
    let o = signal_when(
        "-TERM",
        &[
            "robustness",
            "--dir",
            later.to_str().unwrap(),
            "-q",
            "--out",
            out.to_str().unwrap(),
        ],
        || c.is_dir() && log_partial_with_data(&c),
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(130), "{err}");
    assert!(err.contains("nothing of this command was written"), "{err}");
    assert_tree_unchanged(&out, &before);
    assert_eq!(summary_duration(&out.join("a")), 0.2);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A run that ends before a metric's window starts (2 s for the error floor,
/// 0.5 s for |Δτ|) says so in the table, rather than "NaN m" or "0.0000 N·m".
#[test]
fn a_run_shorter_than_the_metric_windows_says_so() {
    let dir = tmp("short");
    let out = dir.join("o");
    let o = run(&[
        "--duration",
        "0.3",
        "--out",
        out.to_str().unwrap(),
        "-q",
        "--no-plots",
    ]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    for (label, why) in [
        ("max ‖e‖ after 2 s", "none: the run ends at 0.3 s, before 2 s"),
        ("RMS ‖e‖ after 2 s", "none: the run ends at 0.3 s, before 2 s"),
        (
            "max |Δτ| per step after 0.5 s",
            "none: the run ends at 0.3 s, before 0.5 s",
        ),
    ] {
        let l = text
            .lines()
            .find(|l| l.contains(label))
            .unwrap_or_else(|| panic!("no {label} in {text}"));
        assert!(l.contains(why), "{l}");
    }
    assert!(!text.contains("NaN"), "{text}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `sweep --merge`: the spec goes before the shards (`sweep SPEC --merge
/// A B`, as docs/cluster.md writes it) or after them (as the usage line of
/// clap's multi-value --merge reads); both merge to the same bytes, and
/// without a spec the error says where it goes.
#[test]
fn sweep_merge_takes_its_spec_before_or_after_the_shards() {
    let dir = tmp("merge");
    let spec = dir.join("tiny.toml");
    let csv = dir.join("tiny.csv");
    std::fs::write(
        &spec,
        format!(
            "name = \"tiny\"\nscenario = \"scenarios/default.toml\"\ncases = 2\nseed = 1\noutput = \"{}\"\n[set]\nduration = 0.05\n[[inputs]]\npath = \"model.scale.mass\"\nuniform = [0.9, 1.1]\n",
            csv.display()
        ),
    )
    .unwrap();
    let spec_s = spec.to_str().unwrap();
    for shard in ["0/2", "1/2"] {
        let o = run(&["sweep", spec_s, "--shard", shard, "-q"]);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    }
    let shards: Vec<String> = (0..2)
        .map(|i| dir.join(format!("tiny.shard{i}of2.csv")).display().to_string())
        .collect();
    let merged = |args: &[&str]| {
        let _ = std::fs::remove_file(&csv);
        let o = run(args);
        assert_eq!(o.status.code(), Some(0), "{args:?}: {}", stderr(&o));
        std::fs::read(&csv).unwrap()
    };
    let before = merged(&["sweep", spec_s, "--merge", &shards[0], &shards[1]]);
    let after = merged(&["sweep", "--merge", &shards[0], &shards[1], spec_s]);
    assert_eq!(before, after);
    let o = run(&["sweep", "--merge", &shards[0], &shards[1]]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("the sweep spec is missing"), "{}", stderr(&o));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// QA: `sweep --threads 5000` spent 28.6 s on 8 cases (0.37 s on the
/// default) starting and waking idle threads, 100000 ran past a minute.
/// Beyond the documented bound (`sweep --help`) it is refused by name,
/// with the fix, and nothing is written.
#[test]
fn sweep_refuses_more_threads_than_it_takes() {
    let dir = tmp("threads");
    let csv = dir.join("x.csv");
    let limit = tsm_testbed::sweep::thread_limit();
    let too_many = (limit + 1).to_string();
    let o = run(&[
        "sweep",
        "sweeps/default_mass.toml",
        "--threads",
        &too_many,
        "--out",
        csv.to_str().unwrap(),
    ]);
    assert_user_error(
        &o,
        &[
            "--threads",
            &format!("{too_many} is more than {limit}"),
            "fix: give 1 …",
        ],
    );
    assert!(!csv.exists());
    let help = run(&["sweep", "--help"]);
    let help = String::from_utf8_lossy(&help.stdout);
    let bound = format!("at most {}", tsm_testbed::sweep::MAX_THREADS);
    assert!(help.contains(&bound), "sweep --help should say {bound:?}: {help}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A run refused at set-up writes nothing; when its output directory holds
/// an earlier run's outputs (an ok summary.json among them) the error says
/// so, so the old status is not read as this scenario's. Without a summary
/// there, no note.
#[test]
fn a_refused_run_says_the_directory_holds_an_earlier_run() {
    let dir = tmp("stale");
    let out = dir.join("out");
    let ok = write_scenario(&dir, "ok.toml", &variant("duration = 6.0", "duration = 0.05"));
    let refused = write_scenario(&dir, "outside.toml", &variant("radius = 0.1", "radius = 0.5"));
    let first = run(&[
        "run",
        "-q",
        "--no-plots",
        "--scenario",
        ok.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    // 50 ms is too short to judge (status failed, exit 3): its outputs are whole all the same.
    assert_eq!(first.status.code(), Some(3), "{}", stderr(&first));
    let before = std::fs::read(out.join("summary.json")).unwrap();
    let second = run(&[
        "run",
        "-q",
        "--scenario",
        refused.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_user_error(
        &second,
        &[
            "leaves the workspace",
            "still holds the outputs of an earlier run",
        ],
    );
    assert_eq!(
        std::fs::read(out.join("summary.json")).unwrap(),
        before,
        "nothing written"
    );
    let fresh = dir.join("fresh");
    let third = run(&[
        "run",
        "-q",
        "--scenario",
        refused.to_str().unwrap(),
        "--out",
        fresh.to_str().unwrap(),
    ]);
    assert_user_error(&third, &["leaves the workspace"]);
    assert!(!stderr(&third).contains("earlier run"), "{}", stderr(&third));
}

/// The plant's URDF is read once: from a pipe (`--urdf <(xacro …)`, here
/// /dev/stdin) the second read of the same file used to find it empty
/// ("the file is empty").
#[test]
fn a_urdf_that_can_be_read_once_runs() {
    let dir = tmp("pipe");
    let sc = write_scenario(&dir, "short.toml", &variant("duration = 6.0", "duration = 0.05"));
    let o = bin()
        .args([
            "run",
            "-q",
            "--no-plots",
            "--scenario",
            sc.to_str().unwrap(),
            "--urdf",
            "/dev/stdin",
        ])
        .args(["--out", dir.join("o").to_str().unwrap()])
        .stdin(std::fs::File::open("robots/scara.urdf").unwrap())
        .output()
        .unwrap();
    // 50 ms: a whole run, too short to judge (exit 3), not a refusal (exit 2).
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// A plant whose state goes NaN in `compare --open-loop` / `--free-motion`
/// is a diverged run (exit 3, its row names the plant and the time), never
/// agreement: NaN drops out of a max, and the table printed 0 (or the max
/// before the NaN), exit 0. open_loop.csv stops at the last finite sample.
/// The same command from a gentle start stays finite and exits 0.
#[test]
fn compare_plants_report_a_diverged_plant() {
    let dir = tmp("open-loop-nan");
    let out = dir.to_str().unwrap();
    let base = ["compare", "--duration", "0.02", "--substeps", "2"];
    // Only the open loop writes a file (free motion refuses --out).
    let open = ["--out", out, "--open-loop"];
    let o = run(&[&base[..], &open, &["--qd0", "1e4,0"]].concat());
    let text = stdout(&o);
    assert_eq!(o.status.code(), Some(3), "{text}{}", stderr(&o));
    let row = text
        .lines()
        .find(|l| l.trim_start().starts_with("2 "))
        .unwrap_or_else(|| panic!("no row in {text}"));
    assert!(row.contains("analytic plant diverged at t = "), "{row}");
    assert!(!text.contains("NaN") && !row.contains("e0"), "{text}");
    let t_div: f64 = row
        .split("t = ")
        .nth(1)
        .unwrap()
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    let csv = std::fs::read_to_string(dir.join("open_loop.csv")).unwrap();
    let rows: Vec<Vec<f64>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert!(rows.iter().flatten().all(|v| v.is_finite()), "{csv}");
    let last_t = rows.last().unwrap()[0];
    assert!(
        (t_div - 1e-3 - last_t).abs() < 1e-9,
        "CSV ends at {last_t}, divergence at {t_div}"
    );
    // A huge torque table: the row was the max before the NaN (1.3e3).
    let torque = dir.join("tau.csv");
    std::fs::write(&torque, "t,tau1,tau2\n0,1e6,0\n").unwrap();
    let o = run(&[&base[..], &open, &["--torque-csv", torque.to_str().unwrap()]].concat());
    assert_eq!(o.status.code(), Some(3), "{}", stdout(&o));
    assert!(stdout(&o).contains("analytic plant diverged"), "{}", stdout(&o));
    let o = run(&[&base[..], &["--free-motion", "--qd0", "1e4,0"]].concat());
    let text = stdout(&o);
    assert_eq!(o.status.code(), Some(3), "{text}{}", stderr(&o));
    let analytic = text
        .lines()
        .find(|l| l.trim_start().starts_with("analytic"))
        .unwrap();
    assert!(
        analytic.contains("diverged at t = ") && !text.contains("NaN"),
        "{text}"
    );
    for mode in [&open[..], &["--free-motion"]] {
        let o = run(&[&base[..], mode, &["--qd0", "1,0"]].concat());
        assert_eq!(o.status.code(), Some(0), "{}{}", stdout(&o), stderr(&o));
        assert!(!stdout(&o).contains("diverged"), "{}", stdout(&o));
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `compare --tune` ranks gains by max ‖e‖ after 2 s: on a run that ends by
/// then every row had "–" and the first was the winner. Refused up front,
/// naming the flag (or the scenario's field) that set the duration.
#[test]
fn tune_refuses_a_run_too_short_for_its_criterion() {
    let dir = tmp("tune-short");
    let args = [
        "compare",
        "-q",
        "--controllers",
        "default,computed_torque",
        "--tune",
        "--no-plots",
    ];
    let o = run(&[&args[..], &["--duration", "1", "--out", dir.to_str().unwrap()]].concat());
    assert_user_error(&o, &["--duration", "after 2 s", "longer than 2 s"]);
    assert!(!dir.join("comparison.md").exists());
    let short = write_scenario(&dir, "short.toml", &variant("duration = 6.0", "duration = 2.0"));
    let o = run(&[&args[..], &["--scenario", short.to_str().unwrap()]].concat());
    assert_user_error(&o, &["short.toml", "duration", "after 2 s"]);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The plant comparisons refuse what they would not do: a substep count
/// beyond the bound `run` has (they hung), a duration shorter than one step
/// (they printed zeros, exit 0), a start at rest (or with K(0) beyond f64)
/// for the drift relative to K(0) (it printed NaN), and flags the mode ignores.
#[test]
fn compare_plants_refuse_what_they_would_not_do() {
    let cases: [(&[&str], &[&str]); 12] = [
        // One step each, so that the code before (no bound) finished, not hung.
        (
            &["--open-loop", "--substeps", "4,1001", "--duration", "0.001"],
            &["--substeps", "1…1000"],
        ),
        // QA: a repeated count printed its row twice (--alphas refuses a repeat).
        (
            &["--open-loop", "--substeps", "4,4", "--duration", "0.001"],
            &["--substeps", "4 is listed more than once"],
        ),
        (
            &["--free-motion", "--substeps", "1,2,1", "--duration", "0.001"],
            &["--substeps", "1 is listed more than once"],
        ),
        (
            &["--free-motion", "--substeps", "2000", "--duration", "0.001"],
            &["--substeps", "1…1000"],
        ),
        (
            &["--free-motion", "--duration", "0.0004"],
            &["--duration", "--dt", "one step"],
        ),
        (
            &["--open-loop", "--dt", "10", "--duration", "0.2"],
            &["--duration", "--dt", "one step"],
        ),
        (&["--free-motion", "--qd0", "0,0"], &["--qd0", "rest"]),
        (&["--free-motion", "--qd0", "1e200,0"], &["--qd0", "K(0) = inf"]),
        (
            &["--free-motion", "--torque-csv", "tau.csv"],
            &["--free-motion", "--torque-csv"],
        ),
        (&["--open-loop", "--tune"], &["--open-loop", "--tune"]),
        // QA: --no-plots (closed loop only) was taken without a word.
        (&["--open-loop", "--no-plots"], &["--open-loop", "--no-plots"]),
        // QA: free motion writes no file, and took --out without a word.
        (
            &["--free-motion", "--out", "free-motion-out"],
            &["--out", "--free-motion writes no file", "--open-loop"],
        ),
    ];
    let dir = tmp("compare-refused");
    for (args, parts) in cases {
        // Free motion takes no --out: its cases give their own.
        let out: &[&str] = match args[0] {
            "--free-motion" => &[],
            _ => &["--out", dir.to_str().unwrap()],
        };
        let o = run(&[&["compare"][..], out, args].concat());
        assert_user_error(&o, parts);
        assert!(!dir.join("open_loop.csv").exists(), "{args:?}");
    }
    // QA: a start beyond the URDF limits ran without a word (`model --q`
    // says so): both plants run there, without stops, but no arm does.
    for mode in ["--free-motion", "--open-loop"] {
        let mut args = vec!["compare", mode, "--q0", "10,0", "--duration", "0.01"];
        if mode == "--open-loop" {
            args.extend(["--out", dir.to_str().unwrap()]);
        }
        let o = run(&args);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        assert!(
            stdout(&o)
                .contains("note: --q0 puts joint \"shoulder\" at 10, beyond its URDF limits [-2.8, 2.8]"),
            "{mode}: {}",
            stdout(&o)
        );
    }
    // The bound is the scenario's: `run` refuses the same count.
    let o = run(&["run", "--substeps", "1001", "--out", dir.to_str().unwrap()]);
    assert_user_error(&o, &["--substeps", "1…1000"]);
    assert!(
        !stderr(&o).contains("default.toml"),
        "the flag's value, not the file's: {}",
        stderr(&o)
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// SIGTERM ends a run even when nothing reads its stderr (a parent that
/// died, a closed pipe): the handler's message used to panic on the closed
/// stream, ending the handler's thread before its exit, and the process
/// ignored the signal.
#[test]
fn a_signal_ends_a_run_whose_stderr_is_closed() {
    let dir = tmp("closed-stderr");
    let sc = write_scenario(&dir, "long.toml", &variant("duration = 6.0", "duration = 600.0"));
    let out = dir.join("o");
    let mut child = bin()
        .args([
            "run",
            "-q",
            "--no-plots",
            "--scenario",
            sc.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stderr.take()); // nobody reads it: the pipe is closed
    // Running once its log is being written.
    let start = std::time::Instant::now();
    while !std::fs::read_dir(&out).is_ok_and(|d| d.count() > 0) {
        assert!(start.elapsed().as_secs() < 60, "the run did not start");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let kill = std::process::Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let start = std::time::Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if start.elapsed().as_secs() >= 20 {
            child.kill().unwrap();
            panic!("SIGTERM ignored: still running 20 s after it");
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    };
    assert_eq!(status.code(), Some(130));
}

/// A stated disturbance bound that overflows (a constant force of 1e300 N)
/// made the torque non-finite at t = 0 and the status said only "the
/// controller's torque became non-finite"; it now says why: γ and the α1
/// behind it.
#[test]
fn an_overflowing_disturbance_bound_is_named_in_the_status() {
    let dir = tmp("overflow");
    let text = variant("duration = 6.0", "duration = 0.01")
        + "\n[[disturbances]]\nkind = \"constant_force\"\nforce = [1e300, 0, 0]\n";
    let sc = write_scenario(&dir, "big.toml", &text);
    let o = run(&[
        "run",
        "-q",
        "--no-plots",
        "--scenario",
        sc.to_str().unwrap(),
        "--out",
        dir.join("o").to_str().unwrap(),
    ]);
    assert_failed_run(&o, &["non-finite torque", "switching gain γ", "α1"]);
}

/// A suite with several refused files names every one of them in one error
/// (it stopped at the first), and runs none.
#[test]
fn robustness_names_every_refused_file_at_once() {
    let dir = tmp("suite");
    let suite = dir.join("suite");
    std::fs::create_dir_all(&suite).unwrap();
    write_scenario(&suite, "a_far.toml", &variant("radius = 0.1", "radius = 0.5"));
    write_scenario(&suite, "b_ok.toml", &variant("duration = 6.0", "duration = 0.01"));
    write_scenario(
        &suite,
        "c_negative.toml",
        &variant("duration = 6.0", "duration = -1.0"),
    );
    let out = dir.join("out");
    let o = run(&[
        "robustness",
        "-q",
        "--dir",
        suite.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_user_error(
        &o,
        &[
            "2 of the 3 scenarios",
            "a_far.toml",
            "leaves the workspace",
            "c_negative.toml",
            "duration",
        ],
    );
    assert!(
        !out.join("robustness.md").exists() && !out.join("b_ok").exists(),
        "nothing run"
    );
}

/// `run --tool` names the tool link of a robot whose last joint carries
/// several links (tool0 and a camera): the default conditions of `--urdf`
/// then run on it, which the refusal's fix now says.
#[test]
fn run_tool_picks_the_tool_link_for_the_default_conditions() {
    let dir = tmp("tool-flag");
    let urdf = std::fs::read_to_string("robots/scara.urdf")
        .unwrap()
        .replace(
            "</robot>",
            "  <joint name=\"cam\" type=\"fixed\"><parent link=\"link2\"/><child link=\"camera\"/><origin xyz=\"0.1 0.05 0\"/></joint>\n  <link name=\"camera\"/>\n</robot>",
        )
        .replace("name=\"scara\"", "name=\"scara_cam\"");
    let path = dir.join("cam.urdf");
    std::fs::write(&path, urdf).unwrap();
    let out = dir.join("o");
    let refused = run(&[
        "run",
        "-q",
        "--no-plots",
        "--urdf",
        path.to_str().unwrap(),
        "--duration",
        "0.05",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_user_error(&refused, &["--tool tool (run, model, compare, finite-time)"]);
    let o = run(&[
        "run",
        "-q",
        "--no-plots",
        "--urdf",
        path.to_str().unwrap(),
        "--tool",
        "tool",
        "--duration",
        "0.05",
        "--out",
        out.to_str().unwrap(),
    ]);
    // 50 ms is too short to judge (exit 3), but the run ran on its circle.
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("default conditions on a circle"));
}

/// The tool link, named where it is needed: a plant URDF with two links on
/// its last joint (tool and camera) needs `--tool` or `[plant] tool`; a
/// controller URDF that calls the tool `tool0` takes `[model] tool`; the
/// flag's errors are the flag's, and compare and finite-time take it too.
#[test]
fn the_tool_link_is_named_by_flag_plant_tool_or_model_tool() {
    let dir = tmp("tool-names");
    let scara = std::fs::read_to_string("robots/scara.urdf").unwrap();
    let two = scara.replace(
        "  <link name=\"tool\"/>\n</robot>",
        "  <link name=\"tool\"/>\n  <joint name=\"camera_mount\" type=\"fixed\">\n    <parent link=\"link2\"/>\n    <child link=\"camera\"/>\n    <origin xyz=\"0.2 0 0.05\" rpy=\"0 0 0\"/>\n  </joint>\n  <link name=\"camera\"/>\n</robot>",
    );
    assert_ne!(two, scara, "scara.urdf ends with the tool link");
    let vendor = scara
        .replace("<child link=\"tool\"/>", "<child link=\"tool0\"/>")
        .replace("<link name=\"tool\"/>", "<link name=\"tool0\"/>");
    let (two_path, vendor_path) = (dir.join("two.urdf"), dir.join("vendor.urdf"));
    std::fs::write(&two_path, two).unwrap();
    std::fs::write(&vendor_path, vendor).unwrap();
    let scenario = |model_tool: &str| {
        let text = std::fs::read_to_string("scenarios/default.toml")
            .unwrap()
            .replacen("duration = 6.0", "duration = 0.05", 1)
            .replacen(
                "urdf = \"robots/scara.urdf\"",
                &format!("urdf = \"{}\"\ntool = \"tool\"", two_path.display()),
                1,
            )
            .replacen(
                "[model.scale]",
                &format!(
                    "[model]\nurdf = \"{}\"\n{model_tool}\n[model.scale]",
                    vendor_path.display()
                ),
                1,
            );
        let p = dir.join(format!("s{}.toml", model_tool.len()));
        std::fs::write(&p, text).unwrap();
        p
    };
    let out = dir.join("out");
    let out = out.to_str().unwrap();
    // The plant's "tool" is not the model URDF's: the fix is [model] tool.
    let without = scenario("");
    let o = run(&["-q", "--scenario", without.to_str().unwrap(), "--out", out]);
    assert_user_error(&o, &["plant.tool", "no link \"tool\"", "[model] tool", "tool0"]);
    // With it, the run sets up (0.05 s is too short to judge: exit 3).
    let with = scenario("tool = \"tool0\"");
    let o = run(&["-q", "--scenario", with.to_str().unwrap(), "--out", out]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    // The run names its tool link (two links were candidates).
    let summary = std::fs::read_to_string(dir.join("out/summary.json")).unwrap();
    assert!(summary.contains("\"tool_link\": \"tool\""), "{summary}");
    assert!(String::from_utf8_lossy(&o.stdout).contains("tool link \"tool\""));
    // A [model] tool before the last joint is named as such, with the fix
    // for [model] tool (it was "cannot move its tool in the plant's task
    // coordinates (x, y): its own are x, y").
    let before = scenario("tool = \"link1\"");
    let o = run(&["-q", "--scenario", before.to_str().unwrap(), "--out", out]);
    assert_user_error(&o, &["model.tool", "before joint \"elbow\"", "as [model] tool"]);
    // A bad --tool is the flag's error, with a fix that names the flag.
    let o = run(&[
        "-q",
        "--scenario",
        with.to_str().unwrap(),
        "--tool",
        "link1",
        "--out",
        out,
    ]);
    assert_user_error(&o, &["--tool:", "as --tool"]);
    assert!(!stderr(&o).contains(".toml"), "{}", stderr(&o));
    // compare and finite-time take --tool for a URDF's default conditions.
    let urdf = two_path.to_str().unwrap();
    // Each command its own directory (a run's refuses a comparison).
    let (cmp_out, ft_out) = (format!("{out}_compare"), format!("{out}_finite_time"));
    let (cmp_out, ft_out) = (cmp_out.as_str(), ft_out.as_str());
    let compare_plants = |tool: &[&str]| {
        let mut args = vec!["compare", "--plants", "--urdf", urdf];
        args.extend_from_slice(tool);
        args.extend_from_slice(&["--duration", "0.05", "-q", "--no-plots", "--out", cmp_out]);
        run(&args)
    };
    assert_user_error(&compare_plants(&[]), &["ambiguous", "--tool tool"]);
    let o = compare_plants(&["--tool", "tool"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    // A --tool the robot lacks refuses the comparison as the flag's error
    // (every row said "refused at setup: plant.tool", exit 0).
    assert_user_error(
        &compare_plants(&["--tool", "nosuch"]),
        &["--tool:", "no link \"nosuch\""],
    );
    let o = run(&[
        "finite-time",
        "--urdf",
        urdf,
        "--tool",
        "camera",
        "--alphas",
        "1",
        "-q",
        "--out",
        ft_out,
    ]);
    assert!(o.status.code() != Some(2), "{}", stderr(&o));
    // [model] tool without model.urdf names nothing.
    let lone = std::fs::read_to_string("scenarios/default.toml")
        .unwrap()
        .replacen("[model.scale]", "[model]\ntool = \"tool\"\n[model.scale]", 1);
    let lone_path = dir.join("lone.toml");
    std::fs::write(&lone_path, lone).unwrap();
    let o = run(&["-q", "--scenario", lone_path.to_str().unwrap(), "--out", out]);
    assert_user_error(&o, &["model.tool", "model.urdf"]);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// An error in a table whose header carries a comment (`[controller]  # …`,
/// as in default.toml) names the key's own line, not the header's.
#[test]
fn errors_name_the_keys_line_under_a_commented_header() {
    let dir = tmp("commented-header");
    for (bad, needle) in [
        ("kp = 36.0", "unknown field `kp`"),
        ("compensate_kinematics = \"yes\"", "expected a boolean"),
    ] {
        let text = variant("poles = 8 ", &format!("{bad}\npoles = 8 "));
        assert!(
            text.lines()
                .any(|l| l.starts_with("[controller]") && l.contains('#')),
            "default.toml's [controller] header has a comment"
        );
        let line = text.lines().position(|l| l == bad).unwrap() + 1;
        let path = write_scenario(&dir, "s.toml", &text);
        let o = run(&[
            "-q",
            "--scenario",
            path.to_str().unwrap(),
            "--out",
            dir.join("o").to_str().unwrap(),
        ]);
        assert_user_error(&o, &[needle, &format!("line {line} "), bad]);
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `finite-time` prints each run's warnings as `run` does, and decades.md
/// lists them (it showed none: near_singular's box that its path leaves).
#[test]
fn finite_time_prints_the_runs_warnings() {
    let out = tmp("finite-time-warnings");
    let o = run(&[
        "finite-time",
        "--scenario",
        "scenarios/robustness/near_singular.toml",
        "--alphas",
        "1",
        "-q",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.code() != Some(2), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("WARNING: the desired path (first at t = "),
        "{text}"
    );
    let md = std::fs::read_to_string(out.join("decades.md")).unwrap();
    assert!(md.contains("* α = 1: the desired path (first at t = "), "{md}");
    std::fs::remove_dir_all(&out).unwrap();
}

/// QA: `--duration` did not override a scenario duration that is no whole
/// number of the file's steps: the file was refused on load, before the
/// flags, with a fix ("e.g. 0.9999 s") that the flag could not apply. The
/// flags now override first, and the values are checked after them.
#[test]
fn duration_flag_overrides_a_file_duration_that_does_not_fit_its_steps() {
    let dir = tmp("duration-override");
    let text = std::fs::read_to_string("scenarios/default.toml")
        .unwrap()
        .replacen("duration = 6.0", "duration = 1.0", 1)
        .replacen("[plant]\n", "[plant]\ndt = 0.0003\n", 1);
    let file = dir.join("odd.toml");
    std::fs::write(&file, text).unwrap();
    let (f, out) = (file.to_str().unwrap(), dir.join("out"));
    // Alone, the file's duration is its own error (1 s is 3333.33 steps).
    let o = run(&[
        "--scenario",
        f,
        "--plant",
        "analytic",
        "-q",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_user_error(&o, &[f, "duration", "not a whole number of steps", "0.9999"]);
    // With the duration the fix offers as the flag, the run runs.
    let o = run(&[
        "--scenario",
        f,
        "--plant",
        "analytic",
        "--duration",
        "0.9999",
        "-q",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(matches!(o.status.code(), Some(0 | 3)), "{}", stderr(&o));
    let json = std::fs::read_to_string(out.join("summary.json")).unwrap();
    assert!(json.contains("\"duration\": 0.9999"), "{json}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A scenario or sweep spec saved as UTF-16 (or a binary file given in its
/// place) exists: its fix says how to make it text, not "pass an existing
/// TOML file" (what the URDF's got first, and these kept).
#[test]
fn a_toml_input_that_is_not_utf8_says_so() {
    let dir = tmp("utf16-toml");
    let file = dir.join("u16.toml");
    std::fs::write(&file, b"\xff\xfen\x00a\x00m\x00e\x00").unwrap();
    let f = file.to_str().unwrap();
    for (args, what) in [
        (vec!["--scenario", f, "-q"], "scenario file"),
        (vec!["sweep", f, "-q"], "sweep spec"),
    ] {
        let o = run(&args);
        assert_user_error(&o, &[f, what, "UTF-16", "save it as UTF-8 text"]);
        assert!(!stderr(&o).contains("pass an existing"), "{}", stderr(&o));
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// QA: `--urdf` of one's own robot from outside the project's root
/// failed on `scenarios/default.toml` (a file the user never named), and
/// the fix it offered (`--scenario` that file) ran the SCARA's circle, not
/// the robot's. The default's text is built in: the robot gets its own
/// default conditions from any directory.
#[test]
fn own_robot_default_conditions_run_from_any_directory() {
    let dir = tmp("elsewhere-urdf");
    let urdf = Path::new(env!("CARGO_MANIFEST_DIR")).join("robots/rrp.urdf");
    std::fs::copy(&urdf, dir.join("arm.urdf")).unwrap();
    let o = bin()
        .current_dir(&dir)
        .args([
            "--urdf",
            "arm.urdf",
            "-q",
            "--duration",
            "0.5",
            "--no-plots",
            "--out",
            "o",
        ])
        .output()
        .unwrap();
    let text = stdout(&o);
    assert!(
        matches!(o.status.code(), Some(0 | 3))
            && text.contains("default conditions on a circle in robot \"rrp\""),
        "{text}{}",
        stderr(&o)
    );
    assert!(dir.join("o/summary.json").is_file());
    // QA: a robot saved there as robots/scara.urdf ran the SCARA's circle
    // (the built-in text names that path): outside the root any --urdf
    // gets its own.
    std::fs::create_dir_all(dir.join("robots")).unwrap();
    std::fs::copy(&urdf, dir.join("robots/scara.urdf")).unwrap();
    let o = bin()
        .current_dir(&dir)
        .args([
            "--urdf",
            "robots/scara.urdf",
            "-q",
            "--duration",
            "0.5",
            "--no-plots",
            "--out",
            "o2",
        ])
        .output()
        .unwrap();
    assert!(
        stdout(&o).contains("default conditions on a circle in robot \"rrp\""),
        "{}{}",
        stdout(&o),
        stderr(&o)
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// QA: a `compare` of fewer presets (a suite of fewer scenarios) into the
/// directory of an earlier one left the others' run directories beside a
/// table that does not list them, and a `compare` into a run's directory
/// left the run's summary.json beside the comparison. The earlier
/// command's runs go with the commit; another command's directory is
/// refused, untouched; run directories beside no earlier table (`--out`
/// a directory of runs) are not this command's, and stay.
#[test]
fn a_commands_directory_holds_its_own_runs_only() {
    let dir = tmp("own-runs");
    let d = dir.to_str().unwrap();
    let compare = compare_quick;
    let cmp = format!("{d}/cmp");
    assert_eq!(
        compare(&cmp, "default,sliding_mode,computed_torque")
            .status
            .code(),
        Some(0)
    );
    // A run directory the user added a file to is theirs too, and stays.
    std::fs::write(format!("{cmp}/sliding_mode/notes.txt"), "mine").unwrap();
    let o = compare(&cmp, "default,transpose_pd");
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let mut subdirs: Vec<String> = std::fs::read_dir(&cmp)
        .unwrap()
        .flatten()
        .filter(|e| e.path().is_dir())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    subdirs.sort();
    assert_eq!(subdirs, ["default", "sliding_mode", "transpose_pd"]);
    assert!(Path::new(&cmp).join("sliding_mode/notes.txt").is_file());
    // Into a run's directory: refused, and the run's files stay as they were.
    let run_dir = format!("{d}/run");
    // (0.3 s is too short for the law to be judged ok: a failed run, exit 3.)
    let o = run(&["-q", "--no-plots", "--duration", "0.3", "--out", &run_dir]);
    assert!(matches!(o.status.code(), Some(0 | 3)), "{}", stderr(&o));
    let before = std::fs::read(format!("{run_dir}/summary.json")).unwrap();
    let o = compare(&run_dir, "default");
    assert_user_error(&o, &[&run_dir, "holds the outputs of `run`", "--out"]);
    assert_eq!(std::fs::read(format!("{run_dir}/summary.json")).unwrap(), before);
    assert!(!Path::new(&run_dir).join("comparison.md").exists());
    // A directory of runs (no earlier comparison in it): its runs stay.
    let runs = format!("{d}/runs");
    let o = run(&[
        "-q",
        "--no-plots",
        "--duration",
        "0.3",
        "--out",
        &format!("{runs}/mine"),
    ]);
    assert!(matches!(o.status.code(), Some(0 | 3)), "{}", stderr(&o));
    // Twice: the second finds the first's table, which lists no `mine`
    // (QA: the first version removed every run directory the rerun did not
    // write, a user's own among them).
    for _ in 0..2 {
        assert_eq!(compare(&runs, "default").status.code(), Some(0));
        assert!(Path::new(&runs).join("mine/summary.json").is_file());
    }
    // A preset's directory that holds another command's outputs is refused
    // as --out is, untouched (QA: a finite time's report.html was replaced).
    let ft = format!("{d}/cmp/paper");
    let o = run(&["finite-time", "-q", "--alphas", "1", "--out", &ft]);
    assert!(matches!(o.status.code(), Some(0 | 3)), "{}", stderr(&o));
    let page = std::fs::read(format!("{ft}/report.html")).unwrap();
    let o = compare(&cmp, "default,paper");
    assert_user_error(&o, &[&ft, "holds the outputs of `finite-time`"]);
    assert_eq!(std::fs::read(format!("{ft}/report.html")).unwrap(), page);
    assert!(!Path::new(&ft).join("summary.json").exists());
    // A suite of fewer scenarios.
    let (two, one) = (dir.join("two"), dir.join("one"));
    for (d, names) in [(&two, &["a.toml", "b.toml"][..]), (&one, &["a.toml"][..])] {
        std::fs::create_dir_all(d).unwrap();
        for n in names {
            write_scenario(d, n, &variant("duration = 6.0", "duration = 0.3"));
        }
    }
    let suite = format!("{d}/suite");
    for src in [&two, &one] {
        let o = run(&[
            "robustness",
            "-q",
            "--dir",
            src.to_str().unwrap(),
            "--out",
            &suite,
        ]);
        assert!(matches!(o.status.code(), Some(0 | 3)), "{}", stderr(&o));
    }
    assert!(Path::new(&suite).join("a/summary.json").is_file());
    assert!(
        !Path::new(&suite).join("b").exists(),
        "b is not in the suite that wrote the table"
    );
    // A run of the user's beside the suite's, which no table lists, stays.
    let o = run(&[
        "-q",
        "--no-plots",
        "--duration",
        "0.3",
        "--out",
        &format!("{suite}/mine"),
    ]);
    assert!(matches!(o.status.code(), Some(0 | 3)), "{}", stderr(&o));
    let o = run(&[
        "robustness",
        "-q",
        "--dir",
        one.to_str().unwrap(),
        "--out",
        &suite,
    ]);
    assert!(matches!(o.status.code(), Some(0 | 3)), "{}", stderr(&o));
    assert!(Path::new(&suite).join("mine/summary.json").is_file());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// QA: a row refused at set-up removed whatever stood at OUT/<label> (a
/// user's directory of notes), and `--no-plots` removed a user's
/// error.svg or path.svg from a directory where no comparison or run had
/// been. Only what an earlier comparison (run) of that directory wrote,
/// and its table listed, goes.
#[test]
fn nothing_a_command_did_not_write_is_removed() {
    let dir = tmp("not-ours");
    let d = dir.to_str().unwrap();
    // The scenario's own law refused (ρ ≥ 1), computed torque running.
    let bad = variant("mass = 1.3", "mass = 4.0")
        .replacen("inertia = 1.3", "inertia = 4.0", 1)
        .replacen("safety = 1.4", "safety = 5.0", 1);
    let bad = write_scenario(&dir, "bad.toml", &bad);
    let out = format!("{d}/cmp");
    std::fs::create_dir_all(format!("{out}/scenario")).unwrap();
    std::fs::write(format!("{out}/scenario/notes.txt"), "mine").unwrap();
    std::fs::write(format!("{out}/error.svg"), "my figure").unwrap();
    let o = run(&[
        "compare",
        "-q",
        "--no-plots",
        "--duration",
        "0.3",
        "--controllers",
        "scenario,computed_torque",
        "--scenario",
        bad.to_str().unwrap(),
        "--out",
        &out,
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let csv = std::fs::read_to_string(format!("{out}/comparison.csv")).unwrap();
    assert!(csv.contains("scenario,engine,refused"), "{csv}");
    assert_eq!(
        std::fs::read_to_string(format!("{out}/scenario/notes.txt")).unwrap(),
        "mine"
    );
    assert_eq!(
        std::fs::read_to_string(format!("{out}/error.svg")).unwrap(),
        "my figure"
    );
    // A run without plots into a directory of no run keeps a user's path.svg.
    let r = format!("{d}/run");
    std::fs::create_dir_all(&r).unwrap();
    std::fs::write(format!("{r}/path.svg"), "my path").unwrap();
    let o = run(&["-q", "--no-plots", "--duration", "0.3", "--out", &r]);
    assert!(matches!(o.status.code(), Some(0 | 3)), "{}", stderr(&o));
    assert_eq!(
        std::fs::read_to_string(format!("{r}/path.svg")).unwrap(),
        "my path"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `compare --open-loop` keeps to directories of its own, as every other
/// command does: into a run's directory (or a table's) it is refused before
/// any work, nothing written; a run into its directory is refused in turn;
/// into its own earlier directory it writes again. (QA: open_loop.csv was
/// written beside a run's summary.json, a comparison.md, a robustness.md
/// and a decades.md.)
#[test]
fn open_loop_comparison_is_refused_into_another_commands_directory_and_back() {
    let dir = tmp("open_loop_dirs");
    let d = dir.to_str().unwrap();
    let run_dir = format!("{d}/run");
    let o = run(&["-q", "--no-plots", "--duration", "0.3", "--out", &run_dir]);
    assert!(matches!(o.status.code(), Some(0 | 3)), "{}", stderr(&o));
    let open_loop = |out: &str| {
        run(&[
            "compare",
            "--open-loop",
            "--urdf",
            "robots/scara.urdf",
            "--duration",
            "0.2",
            "--out",
            out,
        ])
    };
    let o = open_loop(&run_dir);
    assert_user_error(&o, &[&run_dir, "holds the outputs of `run`", "--out"]);
    assert!(!Path::new(&run_dir).join("open_loop.csv").exists());

    let ol = format!("{d}/open_loop");
    for _ in 0..2 {
        let o = open_loop(&ol);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        assert!(Path::new(&ol).join("open_loop.csv").is_file());
    }
    let o = run(&["-q", "--no-plots", "--duration", "0.3", "--out", &ol]);
    assert_user_error(&o, &[&ol, "holds the outputs of `compare --open-loop`"]);
    assert!(!Path::new(&ol).join("summary.json").exists());
}

/// QA: `sweep --out RUN_DIR/s.csv` exited 0 and wrote its CSV and summary
/// (s_summary.md, s_histograms.svg, s_scatter.svg, s_report.html) beside a
/// run's summary.json — and the same into a comparison's directory, one of
/// its run directories and finite time's — where every other command
/// refuses another's directory. A sweep (and `--merge`) is refused there
/// now, nothing written; in turn a sweep's directory, known by its CSV from
/// the first case on, is refused to the other commands; another sweep's CSV
/// beside it is no obstacle.
#[test]
fn a_sweep_keeps_to_directories_of_its_own() {
    let dir = tmp("sweep_dirs");
    let d = dir.to_str().unwrap();
    let scenario = write_scenario(&dir, "r.toml", &variant("duration = 6.0", "duration = 0.3"));
    let spec = dir.join("sw.toml");
    std::fs::write(
        &spec,
        format!(
            "name = \"sw\"\nscenario = \"{}\"\ncases = 2\n[set]\nduration = 0.05\n[[inputs]]\npath = \"model.scale.mass\"\nuniform = [1.0, 1.2]\n",
            scenario.display()
        ),
    )
    .unwrap();
    let spec_s = spec.to_str().unwrap();
    let sweep = |csv: &str, more: &[&str]| {
        let mut args = vec!["sweep", spec_s, "-q", "--out", csv];
        args.extend_from_slice(more);
        run(&args)
    };
    // A run and a comparison into `out`, as a user would start them.
    let run_into = |out: &str| {
        run(&[
            "-q",
            "--no-plots",
            "--scenario",
            scenario.to_str().unwrap(),
            "--out",
            out,
        ])
    };
    let compare_into = |out: &str| compare_quick(out, "default");
    // The files of the sweep whose CSV is csv_dir/stem.csv that exist.
    let sweep_files = |csv_dir: &str, stem: &str| -> Vec<String> {
        [
            ".csv",
            "_summary.md",
            "_histograms.svg",
            "_scatter.svg",
            "_report.html",
        ]
        .iter()
        .map(|suffix| format!("{csv_dir}/{stem}{suffix}"))
        .filter(|p| Path::new(p).exists())
        .collect()
    };

    // Another command's directory: refused, untouched, nothing of the sweep's there.
    let run_dir = format!("{d}/run");
    let o = run_into(&run_dir);
    assert!(matches!(o.status.code(), Some(0 | 3)), "{}", stderr(&o));
    let cmp = format!("{d}/cmp");
    let o = compare_into(&cmp);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let ft = format!("{d}/ft");
    let o = run(&["finite-time", "-q", "--alphas", "1", "--out", &ft]);
    assert!(matches!(o.status.code(), Some(0 | 3)), "{}", stderr(&o));
    let cmp_run = format!("{cmp}/default");
    for (other_dir, other, marker) in [
        (&run_dir, "run", "summary.json"),
        (&cmp, "compare", "comparison.md"),
        (&cmp_run, "run", "summary.json"),
        (&ft, "finite-time", "decades.md"),
    ] {
        let before = std::fs::read(format!("{other_dir}/{marker}")).unwrap();
        for force in [&[][..], &["--force"][..]] {
            let o = sweep(&format!("{other_dir}/s.csv"), force);
            assert_user_error(
                &o,
                &[
                    other_dir,
                    &format!("holds the outputs of `{other}`"),
                    marker,
                    "a directory of its own (--out",
                ],
            );
            assert_eq!(sweep_files(other_dir, "s"), Vec::<String>::new(), "{other_dir}");
        }
        assert_eq!(std::fs::read(format!("{other_dir}/{marker}")).unwrap(), before);
    }

    // A sweep's own directory: a second sweep's CSV beside the first is
    // fine; the other commands are refused there, the sweep's files untouched.
    let sw = format!("{d}/sw");
    for stem in ["s", "t"] {
        let o = sweep(&format!("{sw}/{stem}.csv"), &[]);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        assert_eq!(
            sweep_files(&sw, stem).len(),
            5,
            "{stem}: {:?}",
            sweep_files(&sw, stem)
        );
    }
    let csv_before = std::fs::read(format!("{sw}/s.csv")).unwrap();
    let o = run_into(&sw);
    assert_user_error(
        &o,
        &[&sw, "holds the outputs of `sweep`", "s.csv", "t.csv", "--out"],
    );
    let o = compare_into(&sw);
    assert_user_error(&o, &[&sw, "holds the outputs of `sweep`", "--out"]);
    for f in ["summary.json", "log.csv", "comparison.md", "default"] {
        assert!(!Path::new(&sw).join(f).exists(), "{f} beside the sweep's files");
    }
    assert_eq!(std::fs::read(format!("{sw}/s.csv")).unwrap(), csv_before);

    // A sweep stopped early has only its CSV, and that marks its directory.
    let partial = format!("{d}/partial");
    let o = sweep(&format!("{partial}/p.csv"), &["--max-cases", "1"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_eq!(sweep_files(&partial, "p"), [format!("{partial}/p.csv")]);
    let o = run(&[
        "-q",
        "--no-plots",
        "--scenario",
        scenario.to_str().unwrap(),
        "--out",
        &partial,
    ]);
    assert_user_error(&o, &[&partial, "holds the outputs of `sweep`", "p.csv"]);

    // `--merge` writes a CSV and a summary too: refused into a run's directory.
    let shards = format!("{d}/shards");
    for shard in ["0/2", "1/2"] {
        let i = &shard[..1];
        let o = sweep(&format!("{shards}/sw.shard{i}of2.csv"), &["--shard", shard]);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    }
    let (a, b) = (
        format!("{shards}/sw.shard0of2.csv"),
        format!("{shards}/sw.shard1of2.csv"),
    );
    let merge = |csv: &str| run(&["sweep", spec_s, "--merge", &a, &b, "--out", csv]);
    let o = merge(&format!("{run_dir}/m.csv"));
    assert_user_error(&o, &[&run_dir, "holds the outputs of `run`"]);
    assert_eq!(sweep_files(&run_dir, "m"), Vec::<String>::new());
    // (Beside its shards, a sweep's CSVs, the merge is at home.)
    let o = merge(&format!("{shards}/m.csv"));
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A run into one of the run directories a comparison's (suite's) table
/// lists is refused, the table's run untouched: the table would describe a
/// run no longer there. A run directory the table does not list, beside
/// it, is the user's, and takes a run. (QA: `run --out cmp/default`
/// replaced the comparison's run under its comparison.md.)
#[test]
fn a_run_into_a_run_directory_a_table_lists_is_refused() {
    let dir = tmp("table_run_dirs");
    let d = dir.to_str().unwrap();
    let cmp = format!("{d}/cmp");
    let o = run(&[
        "compare",
        "--controllers",
        "default",
        "--duration",
        "0.3",
        "-q",
        "--no-plots",
        "--out",
        &cmp,
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let listed = format!("{cmp}/default");
    let before = std::fs::read(format!("{listed}/summary.json")).unwrap();
    let o = run(&["-q", "--no-plots", "--duration", "0.2", "--out", &listed]);
    assert_user_error(&o, &[&listed, "comparison.csv lists it", "--out"]);
    assert_eq!(std::fs::read(format!("{listed}/summary.json")).unwrap(), before);
    // Through a symlink to it, too (QA: the link wrote into the run).
    #[cfg(unix)]
    {
        let link = format!("{d}/link");
        std::os::unix::fs::symlink(&listed, &link).unwrap();
        let o = run(&["-q", "--no-plots", "--duration", "0.2", "--out", &link]);
        assert_user_error(&o, &["comparison.csv lists it"]);
        assert_eq!(std::fs::read(format!("{listed}/summary.json")).unwrap(), before);
    }
    let mine = format!("{cmp}/mine");
    let o = run(&["-q", "--no-plots", "--duration", "0.2", "--out", &mine]);
    assert!(matches!(o.status.code(), Some(0 | 3)), "{}", stderr(&o));

    let suite_src = dir.join("suite_src");
    std::fs::create_dir_all(&suite_src).unwrap();
    let text = std::fs::read_to_string("scenarios/default.toml")
        .unwrap()
        .replace("duration = 6.0", "duration = 0.3");
    std::fs::write(suite_src.join("a.toml"), text).unwrap();
    let suite = format!("{d}/suite");
    let o = run(&[
        "robustness",
        "-q",
        "--dir",
        suite_src.to_str().unwrap(),
        "--out",
        &suite,
    ]);
    assert!(matches!(o.status.code(), Some(0 | 3)), "{}", stderr(&o));
    let listed = format!("{suite}/a");
    let o = run(&["-q", "--no-plots", "--duration", "0.2", "--out", &listed]);
    assert_user_error(&o, &[&listed, "robustness.md lists it"]);
}

/// `compare --plants` (which refuses `--tune`) does not tell the user to
/// add `--tune`: a baseline's gains line names `compare --controllers …
/// --tune`, the command that takes it.
#[test]
fn the_tuned_gains_hint_names_the_command_that_takes_tune() {
    let out = tmp("tune_hint");
    let o = run(&[
        "compare",
        "--plants",
        "--controllers",
        "computed_torque",
        "--duration",
        "0.3",
        "-q",
        "--no-plots",
        "--out",
        out.to_str().unwrap(),
    ]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(matches!(o.status.code(), Some(0 | 3)), "{}", stderr(&o));
    assert!(text.contains("`compare --controllers … --tune`"), "{text}");
    let o = run(&[
        "compare",
        "--plants",
        "--controllers",
        "computed_torque",
        "--tune",
    ]);
    assert_eq!(o.status.code(), Some(2), "--plants still refuses --tune");
}
