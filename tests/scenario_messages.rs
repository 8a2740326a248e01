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

