//! What the binary says of a scenario file it refuses: the field by its
//! whole path at its own line, and a fix that is accepted when applied
//! (each case a user's report: a wrong line, a doubled path, a rule not
//! stated, a fix that did something else, a number printed in 301 digits).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The user's base scenario, its output in `out`.
fn base(out: &Path) -> String {
    format!(
        r#"name = "X"
duration = 1.0
seed = 3
[plant]
urdf = "{urdf}"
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
[output]
dir = "{out}"
"#,
        urdf = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("robots/scara.urdf")
            .display(),
        out = out.display()
    )
}

/// A fresh directory for test `name`.
fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("tsm-msgs-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Run scenario `text` from directory `dir` (written there as `file`).
fn run_in(dir: &Path, file: &str, text: &str) -> Output {
    let p = dir.join(file);
    std::fs::write(&p, text).unwrap();
    Command::new(env!("CARGO_BIN_EXE_tsm-testbed"))
        .current_dir(dir)
        .args(["--scenario", p.to_str().unwrap(), "-q"])
        .output()
        .expect("binary runs")
}

/// The error of a refused scenario, which names the file.
fn refused(dir: &Path, file: &str, text: &str) -> String {
    let o = run_in(dir, file, text);
    let e = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(2), "{file} should be refused: {e}");
    assert!(e.contains(file) && !e.contains("panicked"), "{e}");
    e
}

fn accepted(dir: &Path, file: &str, text: &str) {
    let o = run_in(dir, file, text);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{file} should run: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// The 1-based line of `text` that is `line`.
fn line_of(text: &str, line: &str) -> usize {
    text.lines().position(|l| l == line).unwrap() + 1
}

/// QA: a typo in the second `[[disturbances]]` entry was reported at the
/// first entry's header, without the entry's index, and a nested
/// `m_hat = { damped_task_inertia = { epsd = … } }` at `[controller]`. Both
/// now name the whole path at the key's own line (as `[[obstacles]]` did
/// already, now with its index), and the suggested name is accepted.
#[test]
fn a_typo_is_named_by_its_path_at_its_own_line() {
    let dir = tmp("typo");
    let out = dir.join("o");
    let drag = "[[disturbances]]\nkind = \"drag\"\ncoefficient = 1.0\n";
    let sphere = "[[obstacles]]\nshape = \"sphere\"\nradius = 0.01\nposition = [1, 1, 0]\n";
    let cases = [
        (
            format!(
                "{}{drag}{}",
                base(&out),
                drag.replace("coefficient", "coeficient")
            ),
            "coeficient = 1.0",
            "disturbances[1].coeficient",
            ("coeficient", "coefficient"),
        ),
        (
            base(&out).replace(
                "poles = 8\n",
                "poles = 8\nm_hat = { damped_task_inertia = { epsd = 0.01 } }\n",
            ),
            "m_hat = { damped_task_inertia = { epsd = 0.01 } }",
            "controller.m_hat.damped_task_inertia.epsd",
            ("epsd", "eps_d"),
        ),
        (
            format!("{}{sphere}{}", base(&out), sphere.replace("position", "positon")),
            "positon = [1, 1, 0]",
            "obstacles[1].positon",
            ("positon", "position"),
        ),
    ];
    for (text, bad, path, (typo, meant)) in cases {
        let e = refused(&dir, "typo.toml", &text);
        let line = line_of(&text, bad);
        assert!(
            e.contains(&format!("{path}: unknown field `{typo}`"))
                && e.contains(&format!("line {line} "))
                && e.contains(&format!("rename {typo} to {meant}")),
            "{path} at line {line}: {e}"
        );
        accepted(&dir, "typo.toml", &text.replace(typo, meant));
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// QA: a misspelt table read "inital.inital: unknown field `inital`" with no
/// suggestion. It is named once, as a table, with the nearest name and the
/// header to write (which is accepted); a name near none lists the names.
#[test]
fn a_misspelt_table_is_named_once_with_the_nearest_name() {
    let dir = tmp("table");
    let out = dir.join("o");
    let b = base(&out);
    let cases = [
        (
            b.replace("[initial]", "[inital]"),
            "inital",
            "initial",
            "[inital]",
            "[initial]",
        ),
        (
            format!("{b}[model.scal]\nmass = 1.1\n"),
            "model.scal",
            "scale",
            "[model.scal]",
            "[model.scale]",
        ),
        (
            format!("{b}[plant.actuatr]\nanti_windup_time = 0.001\n"),
            "plant.actuatr",
            "actuator",
            "[plant.actuatr]",
            "[plant.actuator]",
        ),
        (
            format!("{b}[[disturbance]]\nkind = \"drag\"\ncoefficient = 1.0\n"),
            "disturbance",
            "disturbances",
            "[[disturbance]]",
            "[[disturbances]]",
        ),
    ];
    for (text, path, meant, header, fixed) in cases {
        let e = refused(&dir, "table.toml", &text);
        let name = path.rsplit('.').next().unwrap();
        assert!(
            e.contains(&format!("{path}: unknown table `{name}`"))
                && e.contains(&format!("line {} ", line_of(&text, header)))
                && e.contains(&format!("did you mean `{meant}`?"))
                && e.contains(&format!("write {fixed} for {header}"))
                && !e.contains(&format!("{path}.{name}")),
            "{e}"
        );
        accepted(&dir, "table.toml", &text.replace(header, fixed));
    }
    let e = refused(&dir, "far.toml", &format!("{b}[zzzzzz]\nx = 1\n"));
    assert!(
        e.contains("unknown table `zzzzzz` at the top level")
            && e.contains("`initial`, `controller`")
            && !e.contains("did you mean"),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// QA: a name over 200 bytes was refused for its characters, all of them
/// allowed. The length rule is stated, and 200 bytes are accepted.
#[test]
fn a_long_name_is_refused_for_its_length() {
    let dir = tmp("name");
    let b = base(&dir.join("o"));
    let e = refused(
        &dir,
        "long.toml",
        &b.replace("\"X\"", &format!("\"{}\"", "a".repeat(210))),
    );
    assert!(
        e.contains("210 bytes long") && e.contains("at most 200 bytes") && !e.contains("use letters, digits"),
        "{e}"
    );
    accepted(
        &dir,
        "long.toml",
        &b.replace("\"X\"", &format!("\"{}\"", "a".repeat(200))),
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// QA: the fix for `implicit_averaged = 0` said "1 = the raw one-step
/// estimate", but 1 is a least length (the law averages over
/// max(N, (1 + ρ)/(1 − ρ)) periods); the raw estimate is its own option.
#[test]
fn implicit_averaged_fix_names_the_one_step_option() {
    let dir = tmp("avg");
    let b = base(&dir.join("o"));
    let e = refused(
        &dir,
        "avg.toml",
        &b.replace(
            "poles = 8\n",
            "poles = 8\nswitching = { implicit_averaged = 0 }\n",
        ),
    );
    assert!(
        e.contains("switching = \"implicit_one_step\"")
            && e.contains("max(N, (1 + ρ)/(1 − ρ))")
            && !e.contains("1 = the raw"),
        "{e}"
    );
    accepted(
        &dir,
        "avg.toml",
        &b.replace("poles = 8\n", "poles = 8\nswitching = \"implicit_one_step\"\n"),
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// QA: `output.dir = ""` was refused because outputs "would be written into
/// the working directory", which `dir = "."` does, accepted. The empty path
/// is refused as a likely mistake, and "." (the fix) writes there.
#[test]
fn an_empty_output_dir_is_refused_as_a_mistake_and_dot_works() {
    let dir = tmp("dot");
    let b = base(&dir.join("o"));
    let line = format!("dir = \"{}\"", dir.join("o").display());
    let e = refused(&dir, "empty.toml", &b.replace(&line, "dir = \"\""));
    assert!(
        e.contains("likely mistake")
            && e.contains("write dir = \".\" for the working directory")
            && !e.contains("would be written"),
        "{e}"
    );
    accepted(&dir, "empty.toml", &b.replace(&line, "dir = \".\""));
    assert!(dir.join("summary.json").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// QA: `mass = 1e300`, `safety = 1e300` and gains of 1e300 were printed in
/// hundreds of digits. No number in these messages has more than 12 digits.
#[test]
fn huge_values_are_printed_compactly() {
    let dir = tmp("huge");
    let b = base(&dir.join("o"));
    for (file, text, says) in [
        (
            "mass.toml",
            format!("{b}[model.scale]\nmass = 1e300\n"),
            "scale factor 1e300",
        ),
        (
            "safety.toml",
            format!("{b}[bounds]\nsafety = 1e300\n"),
            "ρ = 9.928e299",
        ),
        (
            "gains.toml",
            b.replace("poles = 8", "k1 = 1e300\nk2 = 1e300\nk3 = 1e300"),
            "k3 = 1e300",
        ),
        // A later round: the path's point, the step count, the margin.
        (
            "radius.toml",
            b.replace("radius = 0.1", "radius = 1e300"),
            "(1e300",
        ),
        (
            "dt.toml",
            b.replace("[plant]\n", "[plant]\ndt = 1e-300\n"),
            "plant.dt = 1e-300 s",
        ),
        (
            "margin.toml",
            format!("{b}[bounds]\nmargin = 1e300\n"),
            "1e300 is not in [0,",
        ),
    ] {
        let e = refused(&dir, file, &text);
        let longest = e
            .split(|c: char| !c.is_ascii_digit())
            .map(str::len)
            .max()
            .unwrap();
        assert!(longest <= 12 && e.contains(says), "{file}: {e}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
