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

/// QA: a bad value had no "did you mean" and, in the third
/// `[[disturbances]]` entry, no index (`disturbances.kind`); a variant key
/// of a one-key table (`m_hat = { … }`, `switching = { … }`) had none
/// either; an obstacle's unknown shape had no line. Each names its path,
/// its line and the nearest valid value, and the fix is accepted.
#[test]
fn an_unknown_value_is_named_with_the_nearest_valid_one() {
    let dir = tmp("variant");
    let out = dir.join("o");
    let b = base(&out);
    let drag = "[[disturbances]]\nkind = \"drag\"\ncoefficient = 1.0\n";
    let sphere = "[[obstacles]]\nshape = \"sphere\"\nradius = 0.01\nposition = [1, 1, 0]\n";
    let with_line = |line: &str| b.replace("poles = 8\n", &format!("poles = 8\n{line}\n"));
    let cases = [
        (
            format!(
                "{b}{drag}{drag}{}",
                drag.replace("\"drag\"", "\"viscous_fricton\"")
            ),
            "kind = \"viscous_fricton\"",
            "disturbances[2].kind",
            ("viscous_fricton", "viscous_friction"),
            "write kind = \"viscous_friction\"",
        ),
        (
            with_line("m_hat = { damped_task_inertai = { eps_d = 0.01 } }"),
            "m_hat = { damped_task_inertai = { eps_d = 0.01 } }",
            "controller.m_hat",
            ("damped_task_inertai", "damped_task_inertia"),
            "rename damped_task_inertai to damped_task_inertia",
        ),
        (
            with_line("switching = { implicit_averagd = 4 }"),
            "switching = { implicit_averagd = 4 }",
            "controller.switching",
            ("implicit_averagd", "implicit_averaged"),
            "rename implicit_averagd to implicit_averaged",
        ),
        (
            format!("{b}{sphere}{}", sphere.replace("\"sphere\"", "\"spher\"")),
            "shape = \"spher\"",
            "obstacles[1].shape",
            ("spher", "sphere"),
            "write shape = \"sphere\"",
        ),
    ];
    for (text, bad, path, (typo, meant), fix) in cases {
        let e = refused(&dir, "variant.toml", &text);
        assert!(
            e.contains(&format!("{path}: unknown "))
                && e.contains(&format!("line {} ", line_of(&text, bad)))
                && (e.contains(&format!("did you mean `{meant}`?"))
                    || e.contains(&format!("did you mean \"{meant}\"?")))
                && e.contains(fix),
            "{path}: {e}"
        );
        accepted(
            &dir,
            "variant.toml",
            &text.replace(bad, &bad.replace(typo, meant)),
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// QA: `switching = { implicit_averaged = 4, extra = 1 }` read "invalid
/// value: map, expected map with a single key" and never named `extra`.
/// The extra key is named, with the rule and the variants, and its
/// removal is accepted.
#[test]
fn a_one_key_table_with_more_keys_names_the_extra_ones() {
    let dir = tmp("onekey");
    let b = base(&dir.join("o"));
    let bad = "switching = { implicit_averaged = 4, extra = 1 }";
    let text = b.replace("poles = 8\n", &format!("poles = 8\n{bad}\n"));
    let e = refused(&dir, "onekey.toml", &text);
    assert!(
        e.contains("controller.switching: switching takes exactly one key")
            && e.contains("`extra` too many")
            && e.contains(&format!("line {} ", line_of(&text, bad)))
            && e.contains("remove extra")
            && e.contains("`implicit_averaged`")
            && !e.contains("expected map with a single key"),
        "{e}"
    );
    accepted(
        &dir,
        "onekey.toml",
        &text.replace(bad, "switching = { implicit_averaged = 4 }"),
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// QA: a key or table given twice read "duplicate key" at the right line
/// with no path and "fix the key or value". It is named by its path (a
/// `[[disturbances]]` entry by its index), with both lines, and removing
/// the second is accepted.
#[test]
fn a_duplicate_key_or_table_is_named_with_both_lines() {
    let dir = tmp("dup");
    let b = base(&dir.join("o"));
    let drag = "[[disturbances]]\nkind = \"drag\"\ncoefficient = 1.0\n";
    let cases = [
        (
            format!("{b}[controller]\nkind = \"finite_time\"\n"),
            "[controller]",
            "[controller]\nkind = \"finite_time\"\n",
            "controller: duplicate table",
        ),
        (
            b.replace("poles = 8\n", "poles = 8\npoles = 9\n"),
            "poles = 8",
            "poles = 9\n",
            "controller.poles: duplicate key",
        ),
        (
            format!("{b}{drag}{drag}coefficient = 2.0\n"),
            "coefficient = 1.0",
            "coefficient = 2.0\n",
            "disturbances[1].coefficient: duplicate key",
        ),
    ];
    for (text, first, second, named) in cases {
        let e = refused(&dir, "dup.toml", &text);
        // The first: `first`'s last line before the second's.
        let lines: Vec<&str> = text.lines().collect();
        let l2 = lines
            .iter()
            .rposition(|l| *l == second.lines().next().unwrap())
            .unwrap()
            + 1;
        let l1 = lines[..l2 - 1].iter().rposition(|l| *l == first).unwrap() + 1;
        assert!(
            e.contains(named)
                && e.contains(&format!("given at line {l1} and again at line {l2}"))
                && e.contains(&format!("remove one of the two (line {l1} or line {l2})")),
            "{named}: {e}"
        );
        let at = text.rfind(second).unwrap();
        accepted(
            &dir,
            "dup.toml",
            &format!("{}{}", &text[..at], &text[at + second.len()..]),
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// QA: a table made by a dotted key (`plant.kind = …`) or as an array of
/// tables (`[[disturbances]]`) and then given a `[header]` read "duplicate
/// table" at the header's line alone. The error names the earlier line and
/// how it made the table, and the fix it gives is accepted.
#[test]
fn a_table_made_twice_in_two_ways_names_both_lines() {
    let dir = tmp("dup_ways");
    let b = base(&dir.join("o"));
    let line = |text: &str, l: &str| text.lines().position(|x| x == l).unwrap() + 1;
    let drag = "kind = \"drag\"\ncoefficient = 1.0\n";
    let cases = [
        (
            b.replacen("seed = 3\n", "seed = 3\nplant.kind = \"engine\"\n", 1),
            "plant.kind = \"engine\"",
            "[plant]",
            vec![
                "plant: duplicate table",
                "the dotted key plant.kind",
                "move it under [plant] as kind = …",
            ],
            b.replacen("[plant]\n", "[plant]\nkind = \"engine\"\n", 1),
        ),
        (
            format!("{b}[model]\nscale.mass = 1.3\n[model.scale]\ninertia = 1.3\n"),
            "scale.mass = 1.3",
            "[model.scale]",
            vec![
                "model.scale: duplicate table",
                "the dotted key scale.mass",
                "as mass = …",
            ],
            format!("{b}[model.scale]\nmass = 1.3\ninertia = 1.3\n"),
        ),
        (
            format!("{b}[[disturbances]]\n{drag}[disturbances]\n{drag}"),
            "[[disturbances]]",
            "[disturbances]",
            vec![
                "disturbances: duplicate table",
                "the array-of-tables header [[disturbances]]",
                "write every entry as [[disturbances]]",
            ],
            format!("{b}[[disturbances]]\n{drag}[[disturbances]]\n{drag}"),
        ),
        (
            b.replacen("seed = 3\n", "seed = 3\nplant = { kind = \"engine\" }\n", 1),
            "plant = { kind = \"engine\" }",
            "[plant]",
            vec![
                "plant: duplicate table",
                "the inline table plant = { … }",
                "write its keys under [plant]",
            ],
            b.replacen("[plant]\n", "[plant]\nkind = \"engine\"\n", 1),
        ),
    ];
    for (text, first, second, parts, fixed) in cases {
        let e = refused(&dir, "dup.toml", &text);
        let (l1, l2) = (line(&text, first), line(&text, second));
        assert!(e.contains(&format!("is made at line {l1} by ")), "{first}: {e}");
        assert!(e.contains(&format!("and again at line {l2}")), "{first}: {e}");
        for part in parts {
            assert!(e.contains(part), "{first}: no {part:?} in {e}");
        }
        accepted(&dir, "dup.toml", &fixed);
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// QA: `model = { … }` and then a `[model.scale]` header gave the TOML
/// parser's "cannot extend value of type inline table" with "fix the key
/// or value" and the header's line alone: the error names the inline
/// table's line, and its fix is accepted.
#[test]
fn a_header_inside_an_inline_table_names_the_inline_table() {
    let dir = tmp("inline_parent");
    let b = base(&dir.join("o"));
    let inline = "model = { scale = { mass = 1.3 } }";
    let text =
        b.replacen("seed = 3\n", &format!("seed = 3\n{inline}\n"), 1) + "[model.scale]\ninertia = 1.3\n";
    let e = refused(&dir, "inline.toml", &text);
    let line = |l: &str| text.lines().position(|x| x == l).unwrap() + 1;
    for part in [
        "model.scale: ".to_string(),
        format!(
            "adds to the inline table model = {{ … }} at line {}",
            line(inline)
        ),
        format!("line {}", line("[model.scale]")),
        "write model's keys under a [model] header".to_string(),
    ] {
        assert!(e.contains(&part), "no {part:?} in {e}");
    }
    // The fix's second way: [model.scale]'s keys inside the inline table.
    accepted(
        &dir,
        "inline.toml",
        &b.replacen(
            "seed = 3\n",
            "seed = 3\nmodel = { scale = { mass = 1.3, inertia = 1.3 } }\n",
            1,
        ),
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
