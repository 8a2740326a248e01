//! report.html in a real browser: headless Chromium loads the page a run
//! wrote and the test reads the DOM it drew. Three things must hold: the page
//! marks `<body data-ready="1">` once drawn (and reports no script error), the
//! replay is `#arm` with an `<input id="scrub" type="range">`, and moving the
//! scrub (the page's `#t=SECONDS` fragment sets it and fires its `input`
//! event) changes the drawn pose. Chromium's console must show no error.
//!
//! Where no Chromium is installed the test says so loudly on stderr and
//! returns without checking (`.ci/run` installs it, so CI always checks).

use std::path::{Path, PathBuf};
use std::process::Command;

/// The first Chromium-like browser on PATH.
fn browser() -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    for dir in std::env::split_paths(&path) {
        for name in [
            "chromium",
            "chromium-browser",
            "google-chrome",
            "google-chrome-stable",
        ] {
            let p = dir.join(name);
            if p.is_file() {
                return Some(p);
            }
        }
    }
    None
}

/// Run the browser headless on `url` with `extra` flags; (stdout, stderr).
fn headless(browser: &Path, profile: &Path, extra: &[&str], url: &str) -> (String, String) {
    let out = Command::new(browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--no-first-run",
            "--enable-logging=stderr",
            "--v=0",
            "--virtual-time-budget=3000",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .args(extra)
        .arg(url)
        .output()
        .expect("the browser starts");
    (
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// The `points` attribute of the element with id `id` in a dumped DOM.
fn points_of(dom: &str, id: &str) -> String {
    let at = dom
        .find(&format!("id=\"{id}\""))
        .unwrap_or_else(|| panic!("no element #{id} in the DOM"));
    let tag_end = at + dom[at..].find('>').expect("tag ends");
    let tag = &dom[at..tag_end];
    let p = tag.find("points=\"").expect("a points attribute") + 8;
    tag[p..p + tag[p..].find('"').expect("attribute ends")].to_string()
}

/// The `<body …>` tag of a dumped DOM (where the page marks itself ready
/// or records a script error).
fn body_tag(dom: &str) -> &str {
    let at = dom.find("<body").expect("a body");
    &dom[at..at + dom[at..].find('>').expect("tag end")]
}

/// Console messages the page logged at error level (Chromium writes them to
/// stderr as `…:CONSOLE(line)] "message"` with the level in the prefix).
fn console_errors(stderr: &str) -> Vec<&str> {
    stderr
        .lines()
        .filter(|l| l.contains("CONSOLE") && (l.contains("ERROR") || l.contains("Uncaught")))
        .collect()
}

/// A run of the testbed with `args` into a fresh directory `name` under the
/// test's temporary directory: (the browser, that directory, report.html as
/// a file:// URL). None, said loudly on stderr, where no Chromium is installed.
fn report_of(test: &str, name: &str, args: &[&str]) -> Option<(PathBuf, PathBuf, String)> {
    let Some(browser) = browser() else {
        eprintln!(
            "\n*** SKIPPED {test}: no Chromium on PATH \
             (install Debian's `chromium` package; .ci/run does) — report.html was NOT checked in a browser ***\n"
        );
        return None;
    };
    let tmp = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&tmp);
    let out = tmp.join("run");
    let run = Command::new(env!("CARGO_BIN_EXE_tsm-testbed"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(args)
        .args(["-q", "--no-plots", "--out"])
        .arg(&out)
        .output()
        .expect("the testbed runs");
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let page = out.join("report.html");
    let url = format!(
        "file://{}",
        page.canonicalize().expect("report.html written").display()
    );
    Some((browser, tmp, url))
}

#[test]
fn report_html_draws_and_the_scrub_moves_the_arm() {
    let Some((browser, tmp, url)) = report_of(
        "report_html_draws_and_the_scrub_moves_the_arm",
        "report_browser",
        &["--scenario", "scenarios/default.toml", "--duration", "2"],
    ) else {
        return;
    };
    let size = std::fs::metadata(tmp.join("run/report.html"))
        .expect("report.html")
        .len();
    assert!(size < 5 << 20, "report.html is {size} bytes, over 5 MB");
    let profile = tmp.join("profile");

    let (early, err_early) = headless(&browser, &profile, &["--dump-dom"], &format!("{url}#t=0.2"));
    let (late, err_late) = headless(&browser, &profile, &["--dump-dom"], &format!("{url}#t=1.6"));
    for (dom, err) in [(&early, &err_early), (&late, &err_late)] {
        let body = body_tag(dom);
        assert!(
            body.contains("data-ready=\"1\""),
            "the page never marked itself ready: {body}\n{err}"
        );
        assert!(
            !body.contains("data-errors"),
            "the page reported a script error: {body}"
        );
        assert!(dom.contains("id=\"arm\""), "no #arm element");
        let scrub = dom.find("id=\"scrub\"").expect("a #scrub control");
        let tag_start = dom[..scrub].rfind('<').expect("tag start");
        let tag = &dom[tag_start..tag_start + dom[tag_start..].find('>').expect("tag end")];
        assert!(
            tag.starts_with("<input") && tag.contains("type=\"range\""),
            "#scrub is not a range input: {tag}"
        );
        let errors = console_errors(err);
        assert!(errors.is_empty(), "console errors: {errors:?}");
    }
    let (pose_early, pose_late) = (points_of(&early, "arm-links"), points_of(&late, "arm-links"));
    assert!(!pose_early.is_empty(), "the arm was not drawn");
    assert_ne!(
        pose_early, pose_late,
        "moving the scrub from 0.2 s to 1.6 s did not change the drawn pose"
    );

    // The screenshot the README shows (docs/report.png is a copy of this file).
    let shot = tmp.join("report.png");
    let (_, err_shot) = headless(
        &browser,
        &profile,
        &[
            "--window-size=1300,1500",
            &format!("--screenshot={}", shot.display()),
        ],
        &format!("{url}#t=1.6"),
    );
    assert!(shot.is_file(), "no screenshot written:\n{err_shot}");
    eprintln!("report screenshot: {}", shot.display());
}

/// The replay of a 2-D task draws the task plane: for the vertical-plane arm
/// (task x, z) the main view is labelled x-z and the desired circle of one
/// full turn is drawn as a circle there (its pixel box square to 10 %, at
/// equal aspect), not flattened to a line as a top view would show it.
#[test]
fn report_html_draws_the_task_plane_of_a_vertical_arm() {
    // The default conditions keep default.toml's circle period (4 s): one turn.
    let Some((browser, tmp, url)) = report_of(
        "report_html_draws_the_task_plane_of_a_vertical_arm",
        "report_browser_vertical",
        &["--urdf", "robots/vertical_2r.urdf", "--duration", "4"],
    ) else {
        return;
    };
    let (dom, err) = headless(
        &browser,
        &tmp.join("profile"),
        &["--dump-dom"],
        &format!("{url}#t=1"),
    );
    let body = body_tag(&dom);
    assert!(
        body.contains("data-ready=\"1\""),
        "the page never marked itself ready: {body}\n{err}"
    );
    assert!(
        !body.contains("data-errors"),
        "the page reported a script error: {body}"
    );
    assert!(
        dom.contains("x-z view (x right, z up)"),
        "the main view is not labelled x-z"
    );
    let desired: Vec<(f64, f64)> = points_of(&dom, "path-desired")
        .split_whitespace()
        .map(|p| {
            let (x, y) = p.split_once(',').expect("x,y");
            (x.parse().unwrap(), y.parse().unwrap())
        })
        .collect();
    assert!(
        desired.len() > 100,
        "the desired path has {} points",
        desired.len()
    );
    let span = |f: fn(&(f64, f64)) -> f64| {
        let v: Vec<f64> = desired.iter().map(f).collect();
        v.iter().cloned().fold(f64::NEG_INFINITY, f64::max) - v.iter().cloned().fold(f64::INFINITY, f64::min)
    };
    let (w, h) = (span(|p| p.0), span(|p| p.1));
    assert!(
        w > 20.0 && (w / h - 1.0).abs() < 0.1,
        "the circle is drawn {w} × {h} px"
    );
}
