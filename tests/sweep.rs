//! `tsm-testbed sweep`: interrupted and resumed sweeps give the same CSV as
//! uninterrupted ones, shards concatenate, results do not depend on the
//! number of threads, bad specs are refused with named fixes, and bisection
//! brackets its boundary. Every case here is a 2.1 s analytic-plant run of a
//! scenario written inline (long enough to converge: a shorter run is
//! "no convergence", a failed status), so the whole file runs in seconds.

use std::path::{Path, PathBuf};
use tsm_testbed::sweep::case::run_scenario;
use tsm_testbed::sweep::{self, Shard, SweepOptions, SweepSpec, bisect};

const SCENARIO: &str = r#"
name = "tiny"
duration = 2.1
seed = 5
[plant]
urdf = "robots/scara.urdf"
kind = "analytic"
substeps = 1
[model.scale]
mass = 1.3
inertia = 1.3
[trajectory]
kind = "circle"
center = [0.35, 0.25]
radius = 0.1
period = 4.0
[initial]
task_offset = [0.03, -0.02]
q_seed = [0.0, 1.5]
[controller]
kind = "finite_time"
poles = 8
[bounds]
samples = 50
"#;

/// A fresh temp directory holding the tiny scenario.
fn workdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("tsm-sweep-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    std::fs::write(d.join("tiny.toml"), SCENARIO).unwrap();
    d
}

/// A spec over the tiny scenario in `dir`, with `body` after the header lines.
fn spec(dir: &Path, body: &str) -> Result<SweepSpec, tsm_testbed::Error> {
    let text = format!(
        "scenario = \"{}\"\noutput = \"{}\"\n{body}",
        dir.join("tiny.toml").display(),
        dir.join("out.csv").display()
    );
    let path = dir.join("spec.toml");
    std::fs::write(&path, &text).unwrap();
    SweepSpec::load(&path)
}

const INPUTS: &str = r#"
cases = 8
seed = 42
[[inputs]]
name = "mass_inertia_scale"
paths = ["model.scale.mass", "model.scale.inertia"]
uniform = [0.7, 1.3]
[[inputs]]
path = "initial.task_offset[0]"
normal = { mean = 0.02, sd = 0.01, clamp = [0.0, 0.04] }
[[inputs]]
path = "controller.f_hat"
choices = ["model_based", "model_free"]
"#;

fn opts(threads: usize) -> SweepOptions {
    SweepOptions {
        threads: Some(threads),
        ..SweepOptions::default()
    }
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap()
}

#[test]
fn interrupted_resumed_and_sharded_sweeps_equal_one_uninterrupted_run() {
    let dir = workdir("resume");
    let s = spec(&dir, INPUTS).unwrap();
    let whole = sweep::run(&s, &opts(2)).unwrap();
    assert!(whole.complete() && whole.ran == 8);
    let reference = read(&whole.csv);
    assert_eq!(reference.lines().count(), 9, "{reference}");
    // Index order after completion; every case ran.
    let idx: Vec<&str> = reference
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap())
        .collect();
    assert_eq!(idx, ["0", "1", "2", "3", "4", "5", "6", "7"]);
    assert!(
        reference.lines().skip(1).all(|l| l.contains(",ok,")),
        "{reference}"
    );
    for f in [
        "out_summary.md",
        "out_histograms.svg",
        "out_scatter.svg",
        "out_report.html",
    ] {
        assert!(dir.join(f).exists(), "{f} missing");
    }

    // Killed after 3 cases, with a row torn in the middle of its write.
    let part = SweepOptions {
        force: true,
        max_cases: Some(3),
        ..opts(1)
    };
    let r = sweep::run(&s, &part).unwrap();
    assert!(!r.complete() && r.done == 3);
    let row7 = reference.lines().nth(8).unwrap();
    let mut torn = read(&r.csv);
    torn.push_str(&row7[..row7.len() / 2]);
    std::fs::write(&r.csv, &torn).unwrap();
    let resumed = sweep::run(
        &s,
        &SweepOptions {
            resume: true,
            ..opts(2)
        },
    )
    .unwrap();
    assert!(resumed.complete());
    assert_eq!(
        resumed.ran, 5,
        "the torn case is run again, the whole ones are not"
    );
    assert!(resumed.text.contains("torn last line"), "{}", resumed.text);
    assert_eq!(read(&resumed.csv), reference);
    // Resuming a complete sweep runs nothing and changes nothing.
    let again = sweep::run(
        &s,
        &SweepOptions {
            resume: true,
            ..opts(2)
        },
    )
    .unwrap();
    assert_eq!((again.ran, read(&again.csv)), (0, reference.clone()));

    // Two shards, concatenated as they come (header twice), then completed.
    let mut cat = String::new();
    for i in 0..2 {
        let o = SweepOptions {
            shard: Shard { index: i, count: 2 },
            out: Some(dir.join(format!("shard{i}.csv"))),
            ..opts(1)
        };
        let r = sweep::run(&s, &o).unwrap();
        assert!(r.complete() && r.total == 4);
        cat += &read(&r.csv);
    }
    let merged = dir.join("merged.csv");
    std::fs::write(&merged, cat).unwrap();
    let m = sweep::run(
        &s,
        &SweepOptions {
            resume: true,
            out: Some(merged.clone()),
            ..opts(1)
        },
    )
    .unwrap();
    assert_eq!(m.ran, 0);
    assert_eq!(read(&merged), reference);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_same_sweep_gives_identical_csvs_with_one_and_two_threads() {
    let dir = workdir("threads");
    let s = spec(&dir, INPUTS).unwrap();
    let mut csvs = Vec::new();
    for threads in [1, 2, 1, 2] {
        // The caller's own pool: the sweep runs in whatever pool it is called from.
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let o = SweepOptions {
            force: true,
            threads: None,
            ..SweepOptions::default()
        };
        let r = pool.install(|| sweep::run(&s, &o)).unwrap();
        csvs.push(read(&r.csv));
    }
    assert!(csvs.iter().all(|c| *c == csvs[0]), "{csvs:#?}");
    // The inputs do vary, and so do the results.
    let rows: Vec<&str> = csvs[0].lines().skip(1).collect();
    assert!(rows.iter().any(|r| r.contains("model_free")) && rows.iter().any(|r| r.contains("model_based")));
    let tau = csvs[0]
        .lines()
        .next()
        .unwrap()
        .split(',')
        .position(|h| h == "max_abs_tau")
        .unwrap();
    assert_ne!(
        rows[0].split(',').nth(tau),
        rows[1].split(',').nth(tau),
        "max |τ| differs"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn resume_refuses_a_csv_of_another_spec() {
    let dir = workdir("mismatch");
    let s = spec(&dir, INPUTS).unwrap();
    sweep::run(
        &s,
        &SweepOptions {
            max_cases: Some(2),
            ..opts(1)
        },
    )
    .unwrap();
    let resume = SweepOptions {
        resume: true,
        ..opts(1)
    };
    // Without --resume an existing CSV is left alone.
    let e = sweep::run(&s, &opts(1)).unwrap_err();
    assert!(e.to_string().contains("--resume"), "{e}");
    // Another seed: the same columns, other inputs.
    let other = spec(&dir, &INPUTS.replace("seed = 42", "seed = 43")).unwrap();
    let e = sweep::run(&other, &resume).unwrap_err().to_string();
    assert!(
        e.contains("not what the spec draws") && e.contains("out.csv"),
        "{e}"
    );
    // Another input: other columns.
    let fewer = spec(
        &dir,
        INPUTS.split("[[inputs]]\npath = \"controller").next().unwrap(),
    )
    .unwrap();
    let e = sweep::run(&fewer, &resume).unwrap_err().to_string();
    assert!(e.contains("header") && e.contains("do not match"), "{e}");
    // A shard that does not own the rows.
    let e = sweep::run(
        &s,
        &SweepOptions {
            shard: Shard { index: 1, count: 2 },
            out: Some(dir.join("out.csv")),
            ..resume
        },
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("not in shard 1/2"), "{e}");
    // A refused resume leaves the file as it was: the torn-line cut waited
    // for every check (a refused resume of a torn CSV cut its last line).
    let csv = dir.join("out.csv");
    let mut torn = std::fs::read_to_string(&csv).unwrap();
    torn.push_str("2,123,0.9");
    std::fs::write(&csv, &torn).unwrap();
    let e = sweep::run(&other, &resume).unwrap_err().to_string();
    assert!(e.contains("not what the spec draws"), "{e}");
    assert_eq!(
        std::fs::read_to_string(&csv).unwrap(),
        torn,
        "refused: the file is unchanged"
    );
    // A file that is not a sweep CSV is said to be none, and left alone —
    // also one line without a newline, which the cut would have emptied
    // and the sweep then replaced.
    for text in ["notes line 1\nline 2 without newline", "one line without newline"] {
        std::fs::write(&csv, text).unwrap();
        let e = sweep::run(&s, &resume).unwrap_err().to_string();
        assert!(
            e.contains("not a sweep CSV") || e.contains("holds no whole line"),
            "{e}"
        );
        assert_eq!(std::fs::read_to_string(&csv).unwrap(), text);
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// QA: `--resume` and `--merge` took rows run from another base scenario or
/// another `[set]` (same header, seed and inputs, other results). Each row
/// carries the fingerprints of the effective scenario and of the URDF bytes;
/// a changed base scenario, `[set]` or URDF is refused, naming the file, what
/// changed and the fix, while raising `cases` (not in the fingerprint)
/// still extends the sweep.
#[test]
fn resume_and_merge_refuse_rows_of_another_scenario_set_or_urdf() {
    let dir = workdir("fingerprint");
    let robot = dir.join("robot.urdf");
    std::fs::copy("robots/scara.urdf", &robot).unwrap();
    let tiny = dir.join("tiny.toml");
    let scenario = SCENARIO.replace("robots/scara.urdf", &robot.display().to_string());
    std::fs::write(&tiny, &scenario).unwrap();
    let body = INPUTS.replace("cases = 8", "cases = 2");
    let s = spec(&dir, &body).unwrap();
    let partial = SweepOptions {
        max_cases: Some(1),
        ..opts(1)
    };
    sweep::run(&s, &partial).unwrap();
    let written = read(&dir.join("out.csv"));
    let resume = SweepOptions {
        resume: true,
        ..opts(1)
    };
    let refused = |s: &SweepSpec, wanted: &[&str]| {
        let e = sweep::run(s, &resume).unwrap_err().to_string();
        for w in wanted.iter().chain(&["out.csv", "--out", "--force"]) {
            assert!(e.contains(w), "{e:?} lacks {w:?}");
        }
        assert_eq!(
            read(&dir.join("out.csv")),
            written,
            "a refused resume leaves the CSV"
        );
    };
    let scenario_changed = ["scenario_hash", "the base scenario", "[set] changed"];
    // Another [set].
    let set = spec(&dir, &format!("{body}[set]\nduration = 2.2\n")).unwrap();
    refused(&set, &scenario_changed);
    // Another base scenario (its file edited; the spec unchanged).
    std::fs::write(&tiny, scenario.replace("poles = 8", "poles = 9")).unwrap();
    refused(&spec(&dir, &body).unwrap(), &scenario_changed);
    std::fs::write(&tiny, &scenario).unwrap();
    // Another URDF: the same path, other bytes.
    let urdf = read(&robot);
    std::fs::write(&robot, format!("{urdf}<!-- edited -->\n")).unwrap();
    refused(
        &spec(&dir, &body).unwrap(),
        &["urdf_hash", "URDF changed", "robot.urdf"],
    );
    std::fs::write(&robot, &urdf).unwrap();
    // As it was, with more cases: the sweep is extended.
    let more = spec(&dir, &body.replace("cases = 2", "cases = 3")).unwrap();
    let r = sweep::run(&more, &resume).unwrap();
    assert!(r.complete() && r.ran == 2, "{}", r.text);

    // --merge: the shards of `s`, merged under the [set] of another spec.
    let shards: Vec<PathBuf> = (0..2)
        .map(|i| {
            let o = SweepOptions {
                shard: Shard { index: i, count: 2 },
                out: Some(dir.join(format!("shard{i}.csv"))),
                ..opts(1)
            };
            sweep::run(&s, &o).unwrap().csv
        })
        .collect();
    let out = dir.join("merged.csv");
    let e = sweep::merge(&set, &shards, Some(&out), false)
        .unwrap_err()
        .to_string();
    for w in scenario_changed.iter().chain(&["shard0.csv", "--shard"]) {
        assert!(e.contains(w), "{e:?} lacks {w:?}");
    }
    assert!(!out.exists(), "nothing is written when the merge is refused");
    sweep::merge(&s, &shards, Some(&out), false).unwrap();

    // URDFs a choice can name are fingerprinted too.
    let robot2 = dir.join("robot2.urdf");
    std::fs::copy(&robot, &robot2).unwrap();
    let choose = format!(
        "cases = 2\n[[inputs]]\npath = \"plant.urdf\"\nchoices = [\"{}\", \"{}\"]\n",
        robot.display(),
        robot2.display()
    );
    let before = spec(&dir, &choose).unwrap().fingerprint;
    assert_eq!(before.urdf_files, [robot.clone(), robot2.clone()]);
    std::fs::write(&robot2, format!("{urdf}<!-- edited -->\n")).unwrap();
    let after = spec(&dir, &choose).unwrap().fingerprint;
    assert_ne!(before.urdf, after.urdf);
    assert_eq!(before.scenario, after.scenario);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// QA: a case's reason dropped the path of the file its error came from
/// ("URDF file: cannot read it: No such file or directory"). A URDF gone
/// between the spec's load and the case is named in the row.
#[test]
fn a_cases_file_error_names_the_file_in_its_reason() {
    let dir = workdir("reason");
    let robot = dir.join("robot.urdf");
    std::fs::copy("robots/scara.urdf", &robot).unwrap();
    let body = format!(
        "cases = 1\n[[inputs]]\npath = \"plant.urdf\"\nchoices = [\"{}\"]\n",
        robot.display()
    );
    let s = spec(&dir, &body).unwrap();
    std::fs::remove_file(&robot).unwrap();
    let r = sweep::run(&s, &opts(1)).unwrap();
    let row = read(&r.csv).lines().nth(1).unwrap().to_string();
    assert!(row.contains(",failed,"), "{row}");
    let reason = row.split(",failed,").nth(1).unwrap();
    assert!(
        reason.contains(&robot.display().to_string()) && reason.contains("cannot read it"),
        "{reason}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// QA: `sweep SPEC --force --out SPEC` replaced the spec with the CSV, and
/// `--out` at the base scenario replaced the scenario. No output of a sweep
/// or a merge may be a file it reads — the spec, the base scenario, a URDF
/// — however the path is spelt; nothing is written.
#[test]
fn a_sweep_never_writes_over_its_own_inputs() {
    let dir = workdir("inputs");
    let robot = dir.join("robot.urdf");
    std::fs::copy("robots/scara.urdf", &robot).unwrap();
    let body = format!(
        "cases = 1\n[[inputs]]\npath = \"plant.urdf\"\nchoices = [\"{}\"]\n",
        robot.display()
    );
    let s = spec(&dir, &body).unwrap();
    std::fs::create_dir_all(dir.join("sub")).unwrap();
    let files = ["spec.toml", "tiny.toml", "robot.urdf"].map(|f| (dir.join(f), read(&dir.join(f))));
    for (file, what) in [
        ("spec.toml", "the sweep spec"),
        ("sub/../tiny.toml", "base scenario"),
        ("robot.urdf", "a URDF file"),
    ] {
        let out = dir.join(file);
        let o = SweepOptions {
            force: true,
            out: Some(out.clone()),
            ..opts(1)
        };
        let ran = sweep::run(&s, &o).unwrap_err().to_string();
        let merged = sweep::merge(&s, &[], Some(&out), true).unwrap_err().to_string();
        for e in [ran, merged] {
            for w in ["--out", what, file, "fix: give --out a CSV path of its own"] {
                assert!(e.contains(w), "{e:?} lacks {w:?}");
            }
        }
    }
    // The spec's own `output`, at its base scenario.
    let own = dir.join("own.toml");
    let tiny = dir.join("tiny.toml");
    std::fs::write(
        &own,
        format!("scenario = \"{0}\"\noutput = \"{0}\"\n{body}", tiny.display()),
    )
    .unwrap();
    let force = SweepOptions {
        force: true,
        ..opts(1)
    };
    let e = sweep::run(&SweepSpec::load(&own).unwrap(), &force)
        .unwrap_err()
        .to_string();
    for w in [
        "own.toml: output:",
        "base scenario",
        "fix: give the spec an output path of its own",
    ] {
        assert!(e.contains(w), "{e:?} lacks {w:?}");
    }
    for (file, text) in &files {
        assert_eq!(&read(file), text, "{} was written", file.display());
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// QA: every sweep wrote its page to `report.html` beside its CSV, so two
/// sweeps (or shards, or a merge) in one directory — by default out/sweep/ —
/// overwrote each other's. The page is `<csv stem>_report.html`, like the
/// summary, and each shows its own sweep's summary.
#[test]
fn two_sweeps_in_one_directory_keep_their_own_report_pages() {
    let dir = workdir("pages");
    let one = spec(&dir, &INPUTS.replace("cases = 8", "cases = 1")).unwrap();
    let two = spec(
        &dir,
        &INPUTS
            .replace("cases = 8", "cases = 2")
            .replace("seed = 42", "seed = 7"),
    )
    .unwrap();
    for (s, stem) in [(&one, "a"), (&two, "b")] {
        let o = SweepOptions {
            out: Some(dir.join(format!("{stem}.csv"))),
            ..opts(1)
        };
        let r = sweep::run(s, &o).unwrap();
        let files = r.summary.expect("complete");
        assert_eq!(files.report, dir.join(format!("{stem}_report.html")));
        assert!(r.text.contains(&format!("{stem}_report.html")), "{}", r.text);
    }
    for (stem, cases) in [("a", 1), ("b", 2)] {
        let page = read(&dir.join(format!("{stem}_report.html")));
        assert!(page.contains(&format!("{cases} cases of")), "{stem}: {page}");
        assert!(page.contains(&format!("{stem}_histograms.svg")), "{stem}");
    }
    assert!(!dir.join("report.html").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_specs_are_refused_with_the_field_and_the_fix() {
    let dir = workdir("bad");
    let cases = "cases = 4\n";
    let input = |body: &str| format!("{cases}[[inputs]]\n{body}\n");
    let bad: Vec<(String, &[&str])> = vec![
        (format!("{cases}casez = 3\n"), &["unknown field `casez`", "line"]),
        (input("path = \"duration\"\nunifrom = [1, 2]"), &["unknown field `unifrom`"]),
        (
            input("path = \"model.scale.mass\"\nuniform = [1.3, 0.7]"),
            &["inputs[0].uniform", "lo ≤ hi", "uniform = [0.7, 1.3]"],
        ),
        // QA: non-finite bounds got "write the smaller bound first:
        // uniform = [0.7, inf]" (and [NaN, 1] got "uniform = [1, 1]").
        (
            input("path = \"model.scale.mass\"\nuniform = [0.7, inf]"),
            &["inputs[0].uniform", "upper bound inf is not a finite number", "bounds must be finite numbers"],
        ),
        (
            input("path = \"model.scale.mass\"\nuniform = [nan, 1.0]"),
            &["inputs[0].uniform", "lower bound NaN", "bounds must be finite numbers"],
        ),
        (
            input("path = \"model.scale.mass\"\nnormal = { mean = 1, sd = 0.1, clamp = [-inf, 1.3] }"),
            &["inputs[0].normal.clamp", "lower bound -inf", "bounds must be finite numbers"],
        ),
        (
            input("path = \"model.scale.mass\"\nnormal = { mean = 1, sd = 0.1, clamp = [1.3, 0.7] }"),
            &["inputs[0].normal.clamp", "clamp = [0.7, 1.3]"],
        ),
        (
            input("path = \"model.scale.mas\"\nuniform = [0.7, 1.3]"),
            &["inputs[0].path \"model.scale.mas\"", "unknown field `mas`", "tiny.toml"],
        ),
        (
            input("path = \"initial.task_offset[2]\"\nuniform = [0, 1]"),
            &["\"initial.task_offset[2]\"", "out of range"],
        ),
        (
            input("path = \"disturbances[0].amplitude\"\nuniform = [0, 1]"),
            &["arrays are not created", "[set]"],
        ),
        (
            input("path = \"model.scale.mass\"\nchoices = [\"heavy\"]"),
            &["inputs[0].path \"model.scale.mass\"", "a string"],
        ),
        (
            input("path = \"controller.kind\"\nuniform = [0, 1]"),
            &["controller.kind", "holds a string", "a float"],
        ),
        (
            input("path = \"bounds.samples\"\nuniform = [50, 60]"),
            &["bounds.samples", "invalid type", "takes integers", "choices = ["],
        ),
        // QA: the fix said "a uniform or a normal draws real numbers" to a choices list.
        (
            input("path = \"bounds.samples\"\nchoices = [100, 200.5]"),
            &["bounds.samples", "takes integers", "whole numbers", "a choice such as 2.5 is none"],
        ),
        (input("path = \"model..mass\"\nuniform = [0, 1]"), &["inputs[0].path", "unexpected '.'"]),
        (input("path = \"seed\"\nuniform = [0, 1]"), &["scenario seed is not an input"]),
        // A value the scenario refuses at a reachable extreme: a uniform's
        // end, a normal's clamp, a choice (the type alone would pass).
        (
            input("path = \"model.scale.mass\"\nuniform = [-1.0, 0.5]"),
            &["inputs[0].path \"model.scale.mass\"", "at -1 the scenario is refused", "scale factor -1"],
        ),
        (
            input("path = \"duration\"\nnormal = { mean = 1, sd = 1, clamp = [-1, 2] }"),
            &["at -1 the scenario is refused", "duration"],
        ),
        // QA: values `run` refuses only at set-up (the robot, the path by
        // IK) passed the load, and every case drawing one was refused.
        (
            format!("{cases}[set]\n\"initial.task_offset\" = [0.01, 0.0, 0.0]\n[[inputs]]\npath = \"controller.eta\"\nuniform = [0.01, 0.1]\n"),
            &["set", "refused at set-up, whatever the inputs", "initial.task_offset", "the task has 2", "change initial.task_offset in [set]"],
        ),
        (
            input("path = \"initial.task_offset\"\nchoices = [[0.0, 0.0], [0.01, 0.0, 0.0]]"),
            &["inputs[0].path \"initial.task_offset\"", "at [0.01, 0.0, 0.0] the scenario is refused at set-up", "the task has 2"],
        ),
        (
            input("path = \"trajectory\"\nchoices = [{ kind = \"hold\", point = [5.0, 5.0] }]"),
            &["inputs[0].path \"trajectory\"", "refused at set-up", "out of reach"],
        ),
        // QA: a uniform duration passed at its two whole ends, and every
        // case between them was refused, one failed row after another.
        (
            input("path = \"duration\"\nuniform = [1.0, 2.0]"),
            &["inputs[0].path \"duration\"", "at 1.618", "not a whole number of steps", "choices = ["],
        ),
        (
            input("path = \"duration\"\nnormal = { mean = 1, sd = 0.1, clamp = [0.5, 1.5] }"),
            &["inputs[0].path \"duration\"", "at 1.0618", "accepts the interval's ends but not this value"],
        ),
        (
            input("path = \"controller.alpha\"\nchoices = [0.9, 1.5]"),
            &["at 1.5 the scenario is refused", "controller.alpha"],
        ),
        (
            input("path = \"duration\"\nuniform = [1, 2]\nchoices = [1]"),
            &["gives 2 distributions"],
        ),
        (
            input("path = \"duration\"\nnormal = { mean = 1, sd = -1 }"),
            &["inputs[0].normal", "sd ≥ 0"],
        ),
        // QA: the same path in two inputs was refused only for the column
        // name ("give this input its own name"), and a new name made the
        // second input overwrite the first.
        (
            input("path = \"model.scale.mass\"\nuniform = [0.7, 1.3]\n[[inputs]]\nname = \"m2\"\npath = \"model.scale.mass\"\nuniform = [0.9, 1.1]"),
            &["inputs[1].path \"model.scale.mass\"", "inputs[0] sets this path too", "overwrite", "one input only"],
        ),
        (
            input("path = \"initial.task_offset[0]\"\nuniform = [0, 0.01]\n[[inputs]]\npath = \"initial\"\nchoices = [{ task_offset = [0.0, 0.0] }]"),
            &["inputs[1].path \"initial\"", "overlaps \"initial.task_offset[0]\" of inputs[0]"],
        ),
        (
            input("paths = [\"model.scale.mass\", \"model.scale.mass\"]\nuniform = [0.7, 1.3]"),
            &["inputs[0].path \"model.scale.mass\"", "inputs[0] sets this path too"],
        ),
        (
            input("name = \"status\"\npath = \"duration\"\nuniform = [1, 2]"),
            &["\"status\" is already taken"],
        ),
        ("cases = 0\n".into(), &["cases", "outside"]),
        ("seed = 1\n".into(), &["neither cases", "[bisect]"]),
        (format!("{cases}[set]\nduration = \"long\"\n"), &["set.duration", "holds a float"]),
        // A [set] value the scenario refuses was blamed on the first input
        // ("inputs[0].path \"model.scale.mass\": at 0.7 … duration: -1 …").
        (
            format!("{cases}[set]\nduration = -1.0\n[[inputs]]\npath = \"model.scale.mass\"\nuniform = [0.7, 1.3]\n"),
            &["set: with [set] applied", "whatever the inputs", "duration: -1 is not a positive number", "change duration in [set]"],
        ),
        (
            format!("{cases}[set]\nduration = -1.0\n"),
            &["set: with [set] applied", "duration: -1 is not a positive number"],
        ),
        // QA: a key the base scenario does not have, given a table: the
        // schema's "invalid type: map, expected f64" named no field.
        (
            format!("{cases}[set]\nduration = 2.1\n\"controller.eta\" = {{ x = 1 }}\n"),
            &["set.controller.eta", "invalid type: map", "(f64)"],
        ),
        (
            format!("{cases}[set.controller]\neta = {{ x = 1 }}\n"),
            &["set.controller.eta", "invalid type: map"],
        ),
        (
            format!("{cases}[set]\nfoo = 1\n"),
            &["set.foo", "unknown field `foo`", "correct the key's spelling, or remove foo from [set]"],
        ),
        (
            "[bisect]\npath = \"duration\"\ninterval = [1, 2]\ncriterion = \"max_err <= 1\"\ntolerance = 0.1\n".into(),
            &["bisect.criterion", "\"max_err\" is not a metric", "max_error_after_2s"],
        ),
        (
            "[bisect]\npath = \"duration\"\ninterval = [1, 1]\ncriterion = \"status == ok\"\ntolerance = 0.1\n".into(),
            &["bisect.interval"],
        ),
        // QA: an integer field was "setting it to 400 (a float) … check the path's spelling".
        (
            "[bisect]\npath = \"bounds.samples\"\ninterval = [400, 10]\ncriterion = \"status == ok\"\ntolerance = 1\n".into(),
            &["bisect.path \"bounds.samples\"", "takes integers", "searches real numbers", "choices = ["],
        ),
        (
            "[bisect]\npath = \"duration\"\ninterval = [1, 2]\ncriterion = \"status == ok\"\ntolerance = 0.1\n".into(),
            &["bisect.path \"duration\"", "at 1.618", "not a whole number of steps", "choices = ["],
        ),
        // QA: a tolerance below f64's resolution between the ends ran 56
        // probes to adjacent floats and claimed "8.882e-16 ≤ tolerance 0.000…1"
        // (a 300-digit decimal); one as wide as the interval tried nothing.
        (
            "[bisect]\npath = \"model.scale.mass\"\ninterval = [1, 20]\ncriterion = \"status == ok\"\ntolerance = 1e-300\n".into(),
            &["bisect.tolerance", "1e-300 is finer than f64 resolves between the ends", "give a width between"],
        ),
        (
            "[bisect]\npath = \"model.scale.mass\"\ninterval = [1, 20]\ncriterion = \"status == ok\"\ntolerance = 1e300\n".into(),
            &["bisect.tolerance", "1e300 is not smaller than the interval", "tolerance = 0.19"],
        ),
        // QA: a third value was ignored (`[f64; 2]` took the first two).
        (
            "[bisect]\npath = \"duration\"\ninterval = [1.0, 0.5, 0.2]\ncriterion = \"status == ok\"\ntolerance = 0.1\n".into(),
            &["bisect.interval", "[1, 0.5, 0.2] gives 3 values", "exactly two", "interval = [start, end]"],
        ),
        (
            input("path = \"model.scale.mass\"\nuniform = [0.7, 1.3, 2.0]"),
            &["inputs[0].uniform", "gives 3 values", "uniform = [lo, hi]", "choices"],
        ),
        (
            input("path = \"model.scale.mass\"\nuniform = [0.7]"),
            &["inputs[0].uniform", "[0.7] gives 1 value;", "uniform = [lo, hi]"],
        ),
        (
            input("path = \"model.scale.mass\"\nnormal = { mean = 1, sd = 0.1, clamp = [0.7, 1.3, 2] }"),
            &["inputs[0].normal.clamp", "gives 3 values", "clamp = [lo, hi]"],
        ),
        // QA: a missing URDF among the choices passed the load; its cases
        // failed one by one, their reason without the path.
        (
            input("path = \"plant.urdf\"\nchoices = [\"robots/scara.urdf\", \"/nonexistent/nope.urdf\"]"),
            &["inputs[0].path \"plant.urdf\"", "the URDF /nonexistent/nope.urdf, which does not load", "cannot read it"],
        ),
        (
            input("path = \"model.urdf\"\nchoices = [\"Cargo.toml\"]"),
            &["inputs[0].path \"model.urdf\"", "the URDF Cargo.toml, which does not load", "no <robot> element"],
        ),
        (
            format!("{cases}[set]\n\"plant.urdf\" = \"/nonexistent/nope.urdf\"\n"),
            &["with [set] applied", "names the URDF /nonexistent/nope.urdf", "cannot read it"],
        ),
    ];
    for (body, wanted) in &bad {
        let e = spec(&dir, body).expect_err(body).to_string();
        assert!(e.contains("spec.toml"), "no file named for {body:?}: {e}");
        assert!(e.contains("fix:"), "no fix for {body:?}: {e}");
        for w in *wanted {
            assert!(e.contains(w), "{body:?}: {e:?} lacks {w:?}");
        }
    }
    // A file with nothing in it yet.
    let empty = dir.join("empty.toml");
    std::fs::write(&empty, "# to do\n\n").unwrap();
    let e = SweepSpec::load(&empty).expect_err("empty").to_string();
    for w in [
        "empty.toml",
        "the file is empty",
        "fix:",
        "sweeps/default_mass.toml",
    ] {
        assert!(e.contains(w), "{e:?} lacks {w:?}");
    }
    // What may be created: an absent table and an absent optional key.
    spec(
        &dir,
        &input("path = \"model.scale.com\"\nuniform = [0.9, 1.1]\n[[inputs]]\npath = \"bounds.rho\"\nuniform = [0.3, 0.5]"),
    )
    .unwrap();
    // A [set] value the inputs replace is not the spec's error.
    spec(
        &dir,
        &format!("{cases}[set]\nduration = -1.0\n[[inputs]]\npath = \"duration\"\nchoices = [2.0, 2.2]\n"),
    )
    .unwrap();
    // Flags.
    assert!(Shard::parse("2/2").unwrap_err().to_string().contains("--shard"));
    assert_eq!(Shard::parse("1/3").unwrap(), Shard { index: 1, count: 3 });
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bisection_brackets_the_boundary_within_the_tolerance() {
    let dir = workdir("bisect");
    // max |τ| grows as the start moves down (−y) from the path: search
    // downwards for where it passes a level set between its values at the ends.
    let body = |level: f64| {
        format!(
            "[bisect]\npath = \"initial.task_offset[1]\"\ninterval = [0.0, -0.05]\ncriterion = \"max_abs_tau <= {level}\"\ntolerance = 0.002\n"
        )
    };
    let probe = spec(&dir, &body(1.0)).unwrap();
    let b = probe.bisect.clone().unwrap();
    let tau = |x: f64| {
        run_scenario(probe.bisect_scenario(&b, x))
            .metric("max_abs_tau")
            .unwrap()
    };
    let (t0, t1) = (tau(0.0), tau(-0.05));
    assert!(t1 > t0, "{t0} {t1}");
    let level = 0.5 * (t0 + t1);
    let s = spec(&dir, &body(level)).unwrap();
    let b = s.bisect.clone().unwrap();
    let r = bisect::search(&s, &b, true).unwrap();
    assert!(
        r.fails_at < r.holds_at && r.holds_at - r.fails_at <= 0.002,
        "{r:?}"
    );
    assert!(tau(r.holds_at) <= level && tau(r.fails_at) > level);
    // Two ends, then ⌈log2(0.05 / 0.002)⌉ = 5 halvings.
    assert_eq!(r.probes.len(), 7);
    let text = bisect::report(&s, &b, &r);
    assert!(text.contains("boundary ≈") && text.contains("7 runs"), "{text}");
    // No boundary inside: a clear error, not a guess.
    let s = spec(&dir, &body(1e6)).unwrap();
    let e = bisect::search(&s, s.bisect.as_ref().unwrap(), true)
        .unwrap_err()
        .to_string();
    assert!(e.contains("still holds at the end"), "{e}");
    // A criterion on a metric measured from 2 s on, over runs of 1.5 s:
    // refused before any run, with the duration as the fix (it said the
    // start fails and to move the interval, which no value could mend).
    let short = format!(
        "[set]\nduration = 1.5\n{}",
        body(1.0).replace("max_abs_tau <= 1", "max_error_after_2s <= 2e-5")
    );
    let s = spec(&dir, &short).unwrap();
    let e = bisect::search(&s, s.bisect.as_ref().unwrap(), true).unwrap_err();
    assert_eq!(e.field, "bisect.criterion");
    assert!(e.problem.contains("undefined in every run"), "{e}");
    assert!(e.fix.contains("duration"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// QA: a spec with only `[bisect]`, run without `--bisect`, silently
/// ignored `--out` (and every other flag of a sweep's cases), while
/// `--bisect --out` was refused. Both refuse now, naming the flag.
#[test]
fn a_bisect_search_refuses_the_flags_of_a_sweeps_cases() {
    let dir = workdir("bisect_flags");
    let body = "[bisect]\npath = \"model.scale.mass\"\ninterval = [1.0, 0.2]\ncriterion = \"status == ok\"\ntolerance = 0.05\n";
    spec(&dir, body).unwrap();
    let out = dir.join("b.csv");
    for bisect in [false, true] {
        for (flag, request) in [
            (
                "--out",
                sweep::SweepRequest {
                    out: Some(out.clone()),
                    ..Default::default()
                },
            ),
            (
                "--resume",
                sweep::SweepRequest {
                    resume: true,
                    ..Default::default()
                },
            ),
            (
                "--shard",
                sweep::SweepRequest {
                    shard: Some("0/2".into()),
                    ..Default::default()
                },
            ),
        ] {
            let request = sweep::SweepRequest {
                spec: dir.join("spec.toml"),
                bisect,
                quiet: true,
                ..request
            };
            let e = sweep::command(&request).unwrap_err().to_string();
            for w in [flag, "writes no file", "does not apply", "fix:"] {
                assert!(e.contains(w), "bisect {bisect}, {flag}: {e:?} lacks {w:?}");
            }
        }
    }
    assert!(!out.exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Every shipped spec, and every shipped scenario, loads: a renamed field or
/// disturbance kind cannot leave an example behind.
#[test]
fn every_shipped_spec_and_scenario_loads() {
    for entry in std::fs::read_dir("sweeps").unwrap() {
        let p = entry.unwrap().path();
        if p.extension().is_some_and(|e| e == "toml") {
            SweepSpec::load(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        }
    }
    for dir in ["scenarios", "scenarios/robustness"] {
        for entry in std::fs::read_dir(dir).unwrap() {
            let p = entry.unwrap().path();
            if p.extension().is_some_and(|e| e == "toml") {
                tsm_testbed::scenario::Scenario::load(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            }
        }
    }
}

/// Issue 8: `--resume` kept metric cells `abc` or `NaN` of a partial CSV. A
/// cell that does not read back as the sweep wrote it is a corrupt file:
/// refused, naming the line.
#[test]
fn resume_refuses_unparsable_metric_cells_naming_the_line() {
    let dir = workdir("corrupt");
    let s = spec(&dir, &INPUTS.replace("cases = 8", "cases = 2")).unwrap();
    let whole = sweep::run(&s, &opts(1)).unwrap();
    let good = read(&whole.csv);
    let header: Vec<&str> = good.lines().next().unwrap().split(',').collect();
    let col = header.iter().position(|h| *h == "max_abs_tau").unwrap();
    for bad in ["abc", "NaN", "inf"] {
        // Line 3 (case 1) corrupted, then the sweep resumed.
        let mut lines: Vec<String> = good.lines().map(String::from).collect();
        let mut cells: Vec<String> = lines[2].split(',').map(String::from).collect();
        cells[col] = bad.into();
        lines[2] = cells.join(",");
        std::fs::write(&whole.csv, lines.join("\n") + "\n").unwrap();
        let resumed = SweepOptions {
            resume: true,
            ..opts(1)
        };
        let e = sweep::run(&s, &resumed).unwrap_err().to_string();
        assert!(
            e.contains("line 3") && e.contains(&format!("max_abs_tau = \"{bad}\"")) && e.contains("corrupt"),
            "{e}"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn merged_shards_equal_a_single_machine_sweep_byte_for_byte() {
    let dir = workdir("merge");
    let s = spec(&dir, &INPUTS.replace("cases = 8", "cases = 5")).unwrap();
    let single = dir.join("single");
    let whole = sweep::run(
        &s,
        &SweepOptions {
            out: Some(single.join("out.csv")),
            ..opts(2)
        },
    )
    .unwrap();
    assert!(whole.complete());
    // Three shards (uneven: 2, 2, 1 cases), each on its own "machine".
    let shards: Vec<PathBuf> = (0..3)
        .map(|i| {
            let o = SweepOptions {
                shard: Shard { index: i, count: 3 },
                out: Some(dir.join(format!("shard{i}.csv"))),
                ..opts(1)
            };
            let r = sweep::run(&s, &o).unwrap();
            assert!(r.complete());
            r.csv
        })
        .collect();
    let merged = dir.join("merged");
    // Given in any order.
    let order = [shards[2].clone(), shards[0].clone(), shards[1].clone()];
    let m = sweep::merge(&s, &order, Some(&merged.join("out.csv")), false).unwrap();
    assert!(m.complete() && m.ran == 0, "{}", m.text);
    for f in [
        "out.csv",
        "out_summary.md",
        "out_histograms.svg",
        "out_scatter.svg",
        "out_report.html",
    ] {
        assert_eq!(
            std::fs::read(merged.join(f)).unwrap(),
            std::fs::read(single.join(f)).unwrap(),
            "{f} differs from the single-machine sweep's"
        );
    }
    // An existing output is kept without --force.
    let e = sweep::merge(&s, &order, Some(&merged.join("out.csv")), false)
        .unwrap_err()
        .to_string();
    assert!(e.contains("exists already") && e.contains("--force"), "{e}");
    // QA: an output that is one of the shards replaced it, --force or not.
    let shard0 = std::fs::read(&shards[0]).unwrap();
    for force in [false, true] {
        let e = sweep::merge(&s, &order, Some(&shards[0]), force)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("a shard CSV being merged") && e.contains("would replace a file the sweep reads"),
            "{e}"
        );
    }
    assert_eq!(
        std::fs::read(&shards[0]).unwrap(),
        shard0,
        "the shard is untouched"
    );

    // A gap: shard 1 missing; case 1 is the first case in none of the files.
    let out = dir.join("gap.csv");
    let e = sweep::merge(&s, &[shards[0].clone(), shards[2].clone()], Some(&out), false)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("case 1 ") && e.contains("shard0.csv") && e.contains("shard2.csv"),
        "{e}"
    );
    // A duplicate: shard 0 twice, the second file named.
    let e = sweep::merge(
        &s,
        &[shards[0].clone(), shards[1].clone(), shards[0].clone()],
        Some(&out),
        false,
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("case 0 ") && e.contains("again in") && e.contains("shard0.csv"),
        "{e}"
    );
    // A shard of another spec (another seed draws other inputs): refused, file named.
    let other = spec(
        &dir,
        &INPUTS
            .replace("cases = 8", "cases = 5")
            .replace("seed = 42", "seed = 43"),
    )
    .unwrap();
    let e = sweep::merge(&other, &shards, Some(&out), false)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("not what the spec draws") && e.contains("shard0.csv"),
        "{e}"
    );
    assert!(!out.exists(), "nothing is written when the merge is refused");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The `min_clearance` column is each case's minimum clearance: a sweep of
/// a sphere's height above the tiny scenario's circle writes, per case, the
/// minimum that the run computing every instant's distance (`record`, not
/// the sweep's skipping sink) finds for that case's drawn height, bit for bit.
#[test]
fn the_min_clearance_column_is_each_cases_minimum_clearance() {
    let dir = workdir("clearance");
    let scenario = dir.join("tiny.toml");
    let mut text = read(&scenario);
    text += "[[obstacles]]\nshape = \"sphere\"\nradius = 0.02\nposition = [0.35, 0.25, 0.58]\n";
    std::fs::write(&scenario, &text).unwrap();
    let s = spec(
        &dir,
        "cases = 3\nseed = 9\n[[inputs]]\npath = \"obstacles[0].position[2]\"\nuniform = [0.555, 0.6]\n",
    )
    .unwrap();
    let r = sweep::run(&s, &opts(2)).unwrap();
    let csv = read(&r.csv);
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (height, clearance) = (col("obstacles[0].position[2]"), col("min_clearance"));
    let base = tsm_testbed::scenario::Scenario::load(&scenario).unwrap();
    let mut seen = Vec::new();
    for row in csv.lines().skip(1) {
        let cells: Vec<&str> = row.split(',').collect();
        let z: f64 = cells[height].parse().unwrap();
        let mut sc = base.clone();
        sc.obstacles[0].position[2] = z;
        let (_, run, _) = tsm_testbed::sim::closed_loop::record(&sc).unwrap();
        let exact = run.min_clearance.expect("pairs are watched").distance;
        assert_eq!(cells[clearance].parse::<f64>().unwrap(), exact, "{row}");
        seen.push(exact);
    }
    // The drawn heights move the minimum.
    assert!(seen.windows(2).any(|w| w[0] != w[1]), "{seen:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The summary's unit of max |τ| is the robot's: N·m for the SCARA (all
/// revolute), "N·m | N" for the RRP (a prismatic quill), where it said N·m
/// for every robot; a sweep that varies plant.urdf says "N·m | N".
#[test]
fn the_summarys_torque_unit_is_the_robots() {
    let dir = workdir("torque_unit");
    let scara = SweepSpec::load(Path::new("sweeps/default_mass.toml")).unwrap();
    assert_eq!(scara.torque_unit(), "N·m");
    // A two-case spec over `scenario` with one `input` table.
    let unit_of = |scenario: &str, input: &str| {
        let path = dir.join("unit_spec.toml");
        let text = format!(
            "scenario = \"{scenario}\"\noutput = \"{}\"\ncases = 2\n[[inputs]]\n{input}\n",
            dir.join("unit.csv").display()
        );
        std::fs::write(&path, text).unwrap();
        SweepSpec::load(&path).unwrap().torque_unit()
    };
    assert_eq!(
        unit_of(
            "scenarios/rrp.toml",
            "path = \"model.scale.mass\"\nuniform = [0.9, 1.1]"
        ),
        "N·m | N"
    );
    assert_eq!(
        unit_of(
            "scenarios/default.toml",
            "path = \"plant.urdf\"\nchoices = [\"robots/scara.urdf\", \"robots/scara_payload.urdf\"]"
        ),
        "N·m | N"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// QA: `--resume` and `--merge` took rows the sweep never writes: an
/// unclosed quote (the merged CSV then read back as fewer records), an
/// index written "01" (refused as "not what the spec draws", with the
/// same values printed twice), a failed case without its reason and an ok
/// case with one.
#[test]
fn resume_and_merge_refuse_rows_the_sweep_never_writes() {
    let dir = workdir("unwritten");
    let s = spec(&dir, &INPUTS.replace("cases = 8", "cases = 2")).unwrap();
    let whole = sweep::run(&s, &opts(1)).unwrap();
    let good = read(&whole.csv);
    let lines: Vec<String> = good.lines().map(String::from).collect();
    let cells = tsm_testbed::sweep::csvfile::parse_line(&lines[2]).unwrap();
    let n = cells.len();
    let (status, reason) = (n - 2, n - 1);
    let with = |edit: &dyn Fn(&mut Vec<String>)| {
        let mut c = cells.clone();
        edit(&mut c);
        tsm_testbed::sweep::csvfile::line(&c)
    };
    let flipped = if cells[status] == "ok" {
        with(&|c| c[status] = "failed".into())
    } else {
        with(&|c| c[status] = "ok".into())
    };
    let flip_why = if cells[status] == "ok" {
        "is failed without a reason"
    } else {
        "is ok but has a reason"
    };
    let unclosed = {
        let mut c = cells.clone();
        c[status] = "failed".into();
        c[reason] = String::new();
        tsm_testbed::sweep::csvfile::line(&c) + "\"unterminated"
    };
    let cases: [(String, &str); 5] = [
        (unclosed, "a quoted cell is not closed"),
        (format!("0{}", lines[2]), "\"01\" is not a case index"),
        (format!("+{}", lines[2]), "\"+1\" is not a case index"),
        (flipped, flip_why),
        (
            with(&|c| {
                if c[status] == "ok" {
                    c[reason] = "a reason".into()
                } else {
                    c[reason] = String::new()
                }
            }),
            if cells[status] == "ok" {
                "is ok but has a reason"
            } else {
                "is failed without a reason"
            },
        ),
    ];
    for (bad, why) in &cases {
        let text = format!("{}\n{}\n{bad}\n", lines[0], lines[1]);
        std::fs::write(&whole.csv, &text).unwrap();
        let resumed = SweepOptions {
            resume: true,
            ..opts(1)
        };
        let e = sweep::run(&s, &resumed).unwrap_err().to_string();
        assert!(e.contains("line 3") && e.contains(why), "{bad}: {e}");
        assert_eq!(
            read(&whole.csv),
            text,
            "a refused resume leaves the CSV as it was"
        );
        let out = dir.join("merged.csv");
        let e = sweep::merge(&s, std::slice::from_ref(&whole.csv), Some(&out), false)
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 3") && e.contains(why), "{bad}: {e}");
        assert!(!out.exists());
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// QA: a sweep stopped by `--max-cases` said "complete it with --resume",
/// and `--resume` alone then ran every case of the spec into the spec's
/// CSV: the hint is now the whole command, shard and CSV included.
#[test]
fn a_sweep_stopped_early_names_the_whole_command_that_completes_it() {
    let dir = workdir("early");
    let s = spec(&dir, &INPUTS.replace("cases = 8", "cases = 4")).unwrap();
    let out = dir.join("part.csv");
    let o = SweepOptions {
        shard: Shard { index: 1, count: 2 },
        max_cases: Some(1),
        out: Some(out.clone()),
        ..opts(1)
    };
    let r = sweep::run(&s, &o).unwrap();
    assert!(!r.complete());
    let want = format!(
        "tsm-testbed sweep {} --resume --shard 1/2 --out {} --threads 1",
        s.file.display(),
        out.display()
    );
    assert!(r.text.contains(&want), "{}", r.text);
    // That command's options complete the shard: its two cases, no others.
    let r = sweep::run(
        &s,
        &SweepOptions {
            resume: true,
            max_cases: None,
            ..o
        },
    )
    .unwrap();
    assert!(r.complete() && r.ran == 1 && r.done == 2, "{}", r.text);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// QA: an unclamped normal on `controller.alpha` (mean 0.9, sd 0.2) was
/// refused at load, "the scenario accepts the interval's ends but not this
/// value between them", at mean + 0.618 sd = 1.024 — a normal without a
/// clamp has no ends. As docs/sweep.md says, a value only its tail reaches
/// fails that case alone, with the scenario's own message as the reason.
#[test]
fn an_unclamped_normal_is_not_refused_for_a_value_its_tail_reaches() {
    let dir = workdir("tail");
    let s = spec(
        &dir,
        "cases = 40\nseed = 3\n[[inputs]]\npath = \"controller.alpha\"\nnormal = { mean = 0.9, sd = 0.2 }\n",
    )
    .unwrap();
    let beyond = (0..40)
        .map(|i| s.case(i))
        .find(|c| matches!(c.values[0], toml::Value::Float(a) if a > 1.0))
        .expect("40 draws of N(0.9, 0.2²) reach beyond 1");
    let outcome = run_scenario(s.scenario(&beyond));
    let reason = outcome.failure.expect("α > 1 is refused");
    assert!(reason.contains("alpha"), "{reason}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// QA: a sweep CSV under a regular file failed with the OS's "File exists
/// (os error 17)" and a fix to check the path's permissions; it names the
/// file in the way, as `run --out` does, and where the path came from.
#[test]
fn a_sweep_csv_under_a_file_names_the_file_in_the_way() {
    let dir = workdir("under-file");
    let s = spec(&dir, &INPUTS.replace("cases = 8", "cases = 1")).unwrap();
    let blocker = dir.join("afile");
    std::fs::write(&blocker, "").unwrap();
    let o = SweepOptions {
        out: Some(blocker.join("sub").join("x.csv")),
        ..opts(1)
    };
    let e = sweep::run(&s, &o).unwrap_err().to_string();
    assert!(
        e.contains(&format!("{} is a file, not a directory", blocker.display()))
            && e.contains("the spec's output, or --out"),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// QA: an editor's touches were refused with a wrong diagnosis: a blank
/// line at the end ("its quoting is not the sweep's"), spaces after a row's
/// cells (the same), spaces after the header's (the CSV and spec headers
/// printed alike, and "the spec's inputs changed"). A blank line holds no
/// case and is skipped; spaces are named as spaces.
#[test]
fn resume_and_merge_read_an_editors_touches_as_what_they_are() {
    let dir = workdir("editor");
    let s = spec(&dir, &INPUTS.replace("cases = 8", "cases = 2")).unwrap();
    let whole = sweep::run(&s, &opts(1)).unwrap();
    let good = read(&whole.csv);
    let resumed = SweepOptions {
        resume: true,
        ..opts(1)
    };
    let merged = dir.join("merged.csv");
    // A blank line at the end: the resume finds both cases there, and the
    // merge writes the CSV the sweep wrote.
    std::fs::write(&whole.csv, format!("{good}\n")).unwrap();
    let r = sweep::run(&s, &resumed).unwrap();
    assert!(r.complete() && r.ran == 0, "{}", r.text);
    assert_eq!(read(&whole.csv), good, "rewritten as the sweep writes it");
    // And a line of spaces only (QA: "1 cells, the header has 15 … re-run
    // that case", for a line that holds none).
    std::fs::write(&whole.csv, format!("{good}  \n")).unwrap();
    sweep::merge(&s, std::slice::from_ref(&whole.csv), Some(&merged), false).unwrap();
    assert_eq!(read(&merged), good);
    // Spaces after a row's cells, and after the header's.
    let lines: Vec<&str> = good.lines().collect();
    for (bad, why) in [
        (
            format!("{}\n{}\n{} \n", lines[0], lines[1], lines[2]),
            "line 3: case 1 is ok but its reason cell holds spaces",
        ),
        (
            format!("{} \n{}\n{}\n", lines[0], lines[1], lines[2]),
            "the header's cells have spaces around them",
        ),
    ] {
        std::fs::write(&whole.csv, &bad).unwrap();
        let e = sweep::run(&s, &resumed).unwrap_err().to_string();
        assert!(e.contains(why), "{e}");
        assert!(!e.contains("inputs changed"), "{e}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A spec's `name` is held to a scenario's rule by the same check: one
/// longer than 200 bytes is refused for its length (it was told to "use
/// letters, digits, '_' and '-'", which it did), a separator for being more
/// than one path component, and the fix for the characters lists what is
/// allowed ('.' and inner spaces were accepted but not offered).
#[test]
fn a_spec_name_is_refused_for_its_length_or_its_characters_with_the_scenarios_rule() {
    let dir = workdir("spec_name");
    let long = "a".repeat(201);
    let e = spec(&dir, &format!("name = \"{long}\"\n{INPUTS}")).expect_err("too long");
    assert_eq!(e.field, "name", "{e}");
    assert!(
        e.problem.contains("201 bytes long") && e.problem.contains("at most 200 bytes"),
        "{e}"
    );
    assert!(e.fix.contains("shorten name"), "{e}");
    let e = spec(&dir, &format!("name = \"a/b\"\n{INPUTS}")).expect_err("a separator");
    assert!(e.problem.contains("one path component"), "{e}");
    assert!(e.fix.contains("'.'"), "{e}");
    spec(&dir, &format!("name = \"{}\"\n{INPUTS}", "a".repeat(200))).expect("200 bytes is the bound");
    spec(&dir, &format!("name = \"my sweep.v2\"\n{INPUTS}")).expect("what the fix offers");
}
