//! `tsm-testbed sweep SPEC.toml`: many runs of one scenario with inputs drawn
//! from distributions (a Monte-Carlo robustness study), and `--bisect`, the
//! search for the value of one input at which a criterion first fails.
//!
//! ```text
//!   SPEC ──▶ base scenario TOML + [set] ──▶ case i: Rng::derived(seed, i) ──▶ inputs set at their paths
//!                                                   │                          ──▶ Scenario ──▶ closed loop
//!                                                   ▼
//!      CSV row i (appended, flushed) ◀── metrics ◀──┘      (cases in parallel, rayon)
//!      all rows done ──▶ CSV rewritten in index order ──▶ percentiles, histograms, scatter plots
//! ```
//!
//! Determinism: case i's inputs and scenario seed depend only on (seed, i),
//! never on the thread or shard that runs it, and a run is deterministic, so
//! a finished CSV — rewritten in index order — is byte-identical for any
//! number of threads, shards or interruptions. Each row also carries the
//! fingerprints of what every case shares — the effective base scenario and
//! the URDF files ([`fingerprint`]) — so `--resume` and `--merge` refuse
//! rows run from another scenario, `[set]` or URDF. See docs/sweep.md.

pub mod bisect;
pub mod case;
pub mod criterion;
pub mod csvfile;
pub mod fingerprint;
pub mod outcome;
pub mod spec;
pub mod summary;
pub mod tpath;

use crate::error::{Error, Result};
use crate::report::progress::Progress;
use csvfile::SweepCsv;
use rayon::prelude::*;
pub use spec::SweepSpec;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};

/// What `tsm-testbed sweep` is asked to do (the binary parses its flags
/// into this; the library knows nothing of the command line).
#[derive(Clone, Debug, Default)]
pub struct SweepRequest {
    /// The sweep spec (TOML); see docs/sweep.md.
    pub spec: PathBuf,
    /// Complete an existing CSV: check its header against the spec, cut a torn
    /// last line, skip the cases already in it.
    pub resume: bool,
    /// Replace an existing CSV.
    pub force: bool,
    /// Run only the cases with index % N == I (written "I/N"); CSVs of all shards concatenate.
    pub shard: Option<String>,
    /// Worker threads (default: all cores; at most [`thread_limit`]).
    pub threads: Option<usize>,
    /// Stop after this many cases (the rest later with --resume).
    pub max_cases: Option<u64>,
    /// The CSV (default: the spec's output, or `out/sweep/<name>.csv`).
    pub out: Option<PathBuf>,
    /// Search the spec's `[bisect]` boundary instead of running its cases.
    pub bisect: bool,
    /// Run nothing: merge the finished CSVs of all shards (`--shard I/N`,
    /// I = 0…N−1) into the CSV and summary of a single-machine sweep (at the
    /// spec's output or --out), after checking they cover every case once.
    pub merge: Vec<PathBuf>,
    /// No progress bar.
    pub quiet: bool,
}

/// `--shard I/N`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// This shard's number I, 0 ≤ I < N.
    pub index: u64,
    /// Number of shards N, ≥ 1.
    pub count: u64,
}

impl Shard {
    /// The whole sweep as one shard (0/1).
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    /// Parse `"I/N"` (0 ≤ I < N); anything else is a named `--shard` error.
    pub fn parse(text: &str) -> Result<Shard> {
        let bad = || {
            Error::new(
                "--shard",
                format!("\"{text}\" is not I/N with 0 ≤ I < N"),
                "e.g. --shard 0/2 on one machine and --shard 1/2 on another",
            )
        };
        let (i, n) = text.split_once('/').ok_or_else(bad)?;
        let (index, count): (u64, u64) = (
            i.trim().parse().map_err(|_| bad())?,
            n.trim().parse().map_err(|_| bad())?,
        );
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }

    /// True when case `index` belongs to this shard (index mod N = I).
    pub fn owns(&self, index: u64) -> bool {
        index % self.count == self.index
    }
}

/// The most worker threads a sweep takes (`--threads`) on a machine of up
/// to this many cores; on a larger one, its number of cores
/// ([`thread_limit`]). A case is CPU-bound, so threads beyond the cores
/// gain nothing, and each thread of the pool costs its start and its
/// wake-ups: QA's `--threads 5000` made an 8-case sweep about 80× slower.
pub const MAX_THREADS: usize = 256;

/// The most `--threads` a sweep takes here: [`MAX_THREADS`], or the
/// machine's cores if there are more (`--threads $(nproc)` always works).
pub fn thread_limit() -> usize {
    MAX_THREADS.max(std::thread::available_parallelism().map_or(1, |n| n.get()))
}

/// `--threads N`: at least 1, at most [`thread_limit`].
fn check_threads(n: usize) -> Result<()> {
    let limit = thread_limit();
    if (1..=limit).contains(&n) {
        return Ok(());
    }
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let problem = if n == 0 {
        "must be ≥ 1".to_string()
    } else {
        format!(
            "{n} is more than {limit}, the most worker threads a sweep takes (threads beyond the cores only slow it down)"
        )
    };
    Err(Error::new(
        "--threads",
        problem,
        format!(
            "give 1 … {limit}: one per core is fastest, the default (this machine has {cores}: --threads {cores})"
        ),
    ))
}

/// How to run a sweep.
#[derive(Debug, Clone)]
pub struct SweepOptions {
    /// Complete an existing CSV: check its header against the spec, cut a torn
    /// last line, skip the cases already in it.
    pub resume: bool,
    /// Replace an existing CSV.
    pub force: bool,
    /// The cases this run takes ([`Shard::ALL`]: every case).
    pub shard: Shard,
    /// A pool of this many threads (1 … [`thread_limit`]; never more than
    /// the cases to run); None = the current rayon pool (all cores by default).
    pub threads: Option<usize>,
    /// Stop after this many cases (the rest later with `resume`).
    pub max_cases: Option<u64>,
    /// The CSV; None = the spec's (with `.shardIofN` before `.csv` when sharded).
    pub out: Option<PathBuf>,
    /// Print no progress bar.
    pub quiet: bool,
}

impl Default for SweepOptions {
    fn default() -> Self {
        SweepOptions {
            resume: false,
            force: false,
            shard: Shard::ALL,
            threads: None,
            max_cases: None,
            out: None,
            quiet: true,
        }
    }
}

/// What a sweep did.
#[derive(Debug, Clone)]
pub struct SweepReport {
    /// The CSV the cases were written to.
    pub csv: PathBuf,
    /// Cases run now.
    pub ran: u64,
    /// Cases of this shard in the CSV now, and in all.
    pub done: u64,
    /// Cases of this shard in all.
    pub total: u64,
    /// The summary files, when the sweep is complete.
    pub summary: Option<summary::SummaryFiles>,
    /// The printed report.
    pub text: String,
}

impl SweepReport {
    /// True when every case of this shard is in the CSV.
    pub fn complete(&self) -> bool {
        self.done == self.total
    }
}

/// The command that completes a sweep of the spec file `spec` that stopped
/// early (`--max-cases`, an interrupt): the same spec, shard (`I/N`), CSV
/// and threads, with `--resume`.
pub fn resume_command(
    spec: &Path,
    shard: Option<&str>,
    out: Option<&Path>,
    threads: Option<usize>,
) -> String {
    let mut cmd = format!("tsm-testbed sweep {} --resume", spec.display());
    if let Some(s) = shard {
        cmd += &format!(" --shard {s}");
    }
    if let Some(o) = out {
        cmd += &format!(" --out {}", o.display());
    }
    if let Some(t) = threads {
        cmd += &format!(" --threads {t}");
    }
    cmd
}

/// The CSV path for `o`.
fn csv_path(spec: &SweepSpec, o: &SweepOptions) -> PathBuf {
    if let Some(p) = &o.out {
        return p.clone();
    }
    if o.shard == Shard::ALL {
        return spec.output.clone();
    }
    let stem = spec
        .output
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| spec.name.clone());
    spec.output
        .with_file_name(format!("{stem}.shard{}of{}.csv", o.shard.index, o.shard.count))
}

/// Run (or complete) the cases of a spec; see the module docs.
pub fn run(spec: &SweepSpec, o: &SweepOptions) -> Result<SweepReport> {
    let Some(cases) = spec.cases else {
        return Err(Error::new(
            "cases",
            "this spec has no cases, only a [bisect] search",
            "run it with --bisect, or add cases = N and [[inputs]]",
        )
        .in_file(&spec.file));
    };
    if let Some(n) = o.threads {
        check_threads(n)?;
    }
    let path = csv_path(spec, o);
    refuse_outputs_that_are_inputs(spec, &path, o.out.is_some(), &[])?;
    let header = spec.header();
    let mut notes = Vec::new();
    refuse_non_file_output(&path)?;
    crate::report::output::refuse_other_commands_outputs(output_dir(&path), "sweep")?;
    let csv = if path.exists() && o.resume {
        let check = row_check(
            spec,
            cases,
            o.shard,
            "write to another --out, or start over with --force (one CSV holds the cases of one base scenario, [set] and URDF)",
        );
        let (csv, note) = SweepCsv::resume(&path, &header, &check)?;
        notes.extend(note);
        csv
    } else if path.exists() && !o.force {
        return Err(Error::new(
            "sweep CSV",
            "exists already",
            "pass --resume to complete it, --force to start over, or --out for another file",
        )
        .in_file(&path));
    } else {
        if o.resume {
            notes.push(format!(
                "nothing to resume at {}: starting the sweep",
                path.display()
            ));
        }
        SweepCsv::create(&path, &header)?
    };

    let owned: Vec<u64> = (0..cases).filter(|&i| o.shard.owns(i)).collect();
    let total = owned.len() as u64;
    let mut pending: Vec<u64> = owned.into_iter().filter(|&i| !csv.contains(i)).collect();
    if let Some(m) = o.max_cases {
        pending.truncate(m.min(pending.len() as u64) as usize);
    }
    // No more threads than cases to run: the others would only idle.
    let pool = o.threads.map(|n| n.min(pending.len().max(1)));
    let threads = pool.unwrap_or_else(rayon::current_num_threads);
    let mut bar = Progress::new(
        &format!(
            "sweep {}: {} case{} on {threads} thread{}",
            spec.name,
            pending.len(),
            if pending.len() == 1 { "" } else { "s" },
            if threads == 1 { "" } else { "s" }
        ),
        o.quiet,
    );
    bar.update(0.0);
    struct Sink {
        csv: SweepCsv,
        bar: Progress,
        ran: u64,
        error: Option<Error>,
    }
    let sink = Mutex::new(Sink {
        csv,
        bar,
        ran: 0,
        error: None,
    });
    let stop = AtomicBool::new(false);
    let n_pending = pending.len() as f64;
    let work = || {
        pending.par_iter().with_max_len(1).for_each(|&i| {
            if stop.load(Ordering::Relaxed) {
                return;
            }
            let cells = case::run_case(spec, i);
            let mut s = sink.lock().unwrap_or_else(|p| p.into_inner());
            if let Err(e) = s.csv.append(i, &cells) {
                s.error.get_or_insert(e);
                stop.store(true, Ordering::Relaxed);
                return;
            }
            s.ran += 1;
            let f = s.ran as f64 / n_pending;
            s.bar.update(f);
        })
    };
    match pool {
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .map_err(|e| Error::new("--threads", e.to_string(), "use fewer threads"))?
            .install(work),
        None => work(),
    }
    let Sink {
        csv,
        mut bar,
        ran,
        error,
    } = sink.into_inner().unwrap_or_else(|p| p.into_inner());
    bar.finish();
    if let Some(e) = error {
        return Err(e);
    }
    let done = csv.len() as u64;
    let mut text = String::new();
    for n in &notes {
        text += &format!("note: {n}\n");
    }
    let shard_note = if o.shard == Shard::ALL {
        String::new()
    } else {
        format!(" (shard {}/{})", o.shard.index, o.shard.count)
    };
    if done < total {
        let shard = (o.shard != Shard::ALL).then(|| format!("{}/{}", o.shard.index, o.shard.count));
        text += &format!(
            "sweep {}{shard_note}: ran {ran} case{}; {done} of {total} are in {} — complete it with\n  {}\n",
            spec.name,
            if ran == 1 { "" } else { "s" },
            path.display(),
            resume_command(&spec.file, shard.as_deref(), o.out.as_deref(), o.threads)
        );
        return Ok(SweepReport {
            csv: path,
            ran,
            done,
            total,
            summary: None,
            text,
        });
    }
    // Complete: the rows in index order, then the summary from them.
    csv.rewrite_sorted()?;
    let rows = csv.records();
    let (table, files) = summary::write(spec, &path, &rows)?;
    text += &format!(
        "sweep {}{shard_note}: ran {ran} case{} now; {} complete (rows in index order)\n\n{table}\n",
        spec.name,
        if ran == 1 { "" } else { "s" },
        path.display()
    );
    text += &wrote_line(&files);
    Ok(SweepReport {
        csv: path,
        ran,
        done,
        total,
        summary: Some(files),
        text,
    })
}

/// The directory of the sweep's CSV at `csv`, where its summary files go
/// too ("." for a bare file name).
pub fn output_dir(csv: &Path) -> &Path {
    csv.parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."))
}

/// The sweep's CSV path must be a file or nothing yet: a directory there,
/// or a device such as /dev/full, is not a CSV to resume or replace.
fn refuse_non_file_output(path: &Path) -> Result<()> {
    let Ok(meta) = std::fs::metadata(path) else {
        return Ok(());
    };
    if meta.is_file() {
        return Ok(());
    }
    let what = if meta.is_dir() {
        "a directory"
    } else {
        "not a regular file (a device or a pipe)"
    };
    let example = if meta.is_dir() {
        path.join("sweep.csv")
    } else {
        PathBuf::from("out/sweep/sweep.csv")
    };
    Err(Error::new(
        "--out",
        format!("{} is {what}", path.display()),
        format!(
            "give the path of the CSV file to write, e.g. --out {}",
            example.display()
        ),
    ))
}

/// A sweep's outputs — the CSV at `csv` and the summary files beside it —
/// are never a file the sweep reads: its spec, its base scenario or a URDF
/// its cases can name (`--force` replaced them with a CSV). Paths are
/// compared canonicalized (`./spec.toml`, `a/../spec.toml` and a symlink
/// are the spec too); an output that does not exist yet replaces nothing.
/// `from_flag`: the CSV path was given with `--out`, else it is the spec's
/// `output`. Checked before anything is written.
fn refuse_outputs_that_are_inputs(
    spec: &SweepSpec,
    csv: &Path,
    from_flag: bool,
    shards: &[PathBuf],
) -> Result<()> {
    let summary = summary::SummaryFiles::beside(csv, !spec.inputs.is_empty());
    let outputs =
        std::iter::once(("CSV", csv)).chain(summary.paths().into_iter().map(|p| ("summary file", p)));
    let inputs = [
        ("the sweep spec", spec.file.as_path()),
        ("the sweep's base scenario", spec.scenario_file.as_path()),
    ]
    .into_iter()
    .chain(
        spec.fingerprint
            .urdf_files
            .iter()
            .map(|u| ("a URDF file the sweep's cases read", u.as_path())),
    )
    .chain(shards.iter().map(|p| ("a shard CSV being merged", p.as_path())));
    let inputs: Vec<(&str, &Path, PathBuf)> = inputs
        .filter_map(|(what, p)| p.canonicalize().ok().map(|c| (what, p, c)))
        .collect();
    for (kind, out) in outputs {
        let Ok(out_canonical) = out.canonicalize() else {
            continue;
        };
        let Some((what, input, _)) = inputs.iter().find(|(_, _, c)| *c == out_canonical) else {
            continue;
        };
        let (field, fix) = if from_flag {
            (
                "--out",
                format!(
                    "give --out a CSV path of its own, e.g. --out out/sweep/{}.csv (the summary files are written beside it)",
                    spec.name
                ),
            )
        } else {
            (
                "output",
                format!(
                    "give the spec an output path of its own, e.g. output = \"out/sweep/{}.csv\" (the summary files are written beside it)",
                    spec.name
                ),
            )
        };
        let error = Error::new(
            field,
            format!(
                "the sweep's {kind} would be written to {}, which is {what} ({}): it would replace a file the sweep reads",
                out.display(),
                input.display()
            ),
            fix,
        );
        return Err(if from_flag {
            error
        } else {
            error.in_file(&spec.file)
        });
    }
    Ok(())
}

/// The check of a row read back from a CSV of `spec` (its `cases` cases,
/// `shard` of them): the index is one of the shard's; the row was run from
/// the spec's effective base scenario and URDFs (its fingerprints, refused
/// with `other_run_fix`: the whole CSV is then another run's); the seed and
/// inputs are what the spec draws for it; the metrics are numbers and the
/// status is one the sweep writes. Used by `--resume` and by `--merge`.
fn row_check<'a>(
    spec: &'a SweepSpec,
    cases: u64,
    shard: Shard,
    other_run_fix: &'a str,
) -> impl Fn(u64, &[String]) -> std::result::Result<(), csvfile::RowProblem> + 'a {
    move |index: u64, cells: &[String]| -> std::result::Result<(), csvfile::RowProblem> {
        if index >= cases {
            return Err(format!("case {index} is beyond the spec's {cases} cases").into());
        }
        if !shard.owns(index) {
            return Err(format!("case {index} is not in shard {}/{}", shard.index, shard.count).into());
        }
        let case = spec.case(index);
        let want = spec.identity_cells(&case);
        let (scenario_hash, urdf_hash) = (&want[2], &want[3]);
        if &cells[2] != scenario_hash {
            return Err(csvfile::RowProblem::of_file(
                format!(
                    "case {index} was run from another effective scenario (scenario_hash {} in the CSV, {scenario_hash} for {} now): the base scenario {} or [set] changed since the CSV was written",
                    cells[2],
                    spec.file.display(),
                    spec.scenario_file.display()
                ),
                other_run_fix,
            ));
        }
        if &cells[3] != urdf_hash {
            let files: Vec<String> = spec
                .fingerprint
                .urdf_files
                .iter()
                .map(|p| match std::fs::metadata(p) {
                    Ok(_) => p.display().to_string(),
                    // A relative path read from another working directory, say.
                    Err(e) => format!("{} (unreadable here: {e})", p.display()),
                })
                .collect();
            return Err(csvfile::RowProblem::of_file(
                format!(
                    "case {index} was run with other URDF files (urdf_hash {} in the CSV, {urdf_hash} for {} now): the URDF changed since the CSV was written",
                    cells[3],
                    files.join(", ")
                ),
                other_run_fix,
            ));
        }
        if cells[..want.len()] != want[..] {
            let drawn = |c: &[String]| {
                let mut d = vec![c[1].clone()];
                d.extend_from_slice(&c[spec::INDEX_COLUMNS.len()..want.len()]);
                d.join(",")
            };
            return Err(format!(
                "case {index}'s seed and inputs ({}) are not what the spec draws for it ({}): the seed or the distributions changed",
                drawn(cells),
                drawn(&want)
            )
            .into());
        }
        // The metrics and the status must read back as this sweep wrote them.
        let metrics = outcome::metric_columns();
        for (name, cell) in metrics.iter().zip(&cells[want.len()..]) {
            if !(cell.is_empty() || cell.parse::<f64>().is_ok_and(f64::is_finite)) {
                return Err(format!(
                    "case {index}: {name} = \"{cell}\" is not a finite number (the sweep writes numbers, or nothing for none): the CSV is corrupt"
                )
                .into());
            }
        }
        let status = &cells[want.len() + metrics.len()];
        if status != "ok" && status != "failed" {
            return Err(format!(
                "case {index}: status = \"{status}\" is neither ok nor failed: the CSV is corrupt"
            )
            .into());
        }
        // A failed case carries its reason, an ok one none (`outcome`).
        let reason = &cells[want.len() + metrics.len() + 1];
        if (status == "failed") == reason.is_empty() {
            let what = if reason.is_empty() {
                "is failed without a reason"
            } else if reason.trim().is_empty() {
                "is ok but its reason cell holds spaces (an editor's, after the line?)"
            } else {
                "is ok but has a reason"
            };
            return Err(format!(
                "case {index} {what} (the sweep writes a reason exactly for a failed case): the CSV is corrupt"
            )
            .into());
        }
        Ok(())
    }
}

/// `sweep SPEC --merge SHARD_CSV…`: the finished shards' CSVs of `spec`
/// (from `--shard I/N` on any machines) into the CSV and summary a
/// single-machine sweep writes — byte-identical, since each row is the line
/// its shard wrote and the rows are written in index order by the same code.
///
/// Every row is checked as `--resume` checks it (the header, and each case's
/// seed and inputs are what this spec draws, so a shard of another spec or
/// seed is refused); a case in two shards, or in none, is refused with its
/// index and the files. Nothing is written unless all of that holds; an
/// existing output is replaced only with `force`.
pub fn merge(spec: &SweepSpec, shards: &[PathBuf], out: Option<&Path>, force: bool) -> Result<SweepReport> {
    let Some(cases) = spec.cases else {
        return Err(Error::new(
            "cases",
            "this spec has no cases, only a [bisect] search",
            "merge the shards of a spec with cases = N",
        )
        .in_file(&spec.file));
    };
    let path = out.map_or_else(|| spec.output.clone(), Path::to_path_buf);
    refuse_outputs_that_are_inputs(spec, &path, out.is_some(), shards)?;
    refuse_non_file_output(&path)?;
    crate::report::output::refuse_other_commands_outputs(output_dir(&path), "sweep")?;
    if path.exists() && !force {
        return Err(Error::new(
            "sweep CSV",
            "exists already",
            "pass --force to replace it, or --out for another file",
        )
        .in_file(&path));
    }
    let header = spec.header();
    let check = row_check(
        spec,
        cases,
        Shard::ALL,
        "merge only shards run from this spec as it is now, or run that shard again (`sweep SPEC --shard I/N --force`)",
    );
    let mut rows = std::collections::BTreeMap::new();
    let mut source: std::collections::BTreeMap<u64, &Path> = std::collections::BTreeMap::new();
    for shard in shards {
        for (index, line) in csvfile::read_rows(shard, &header, &check)? {
            if let Some(first) = source.get(&index) {
                return Err(Error::new(
                    "--merge",
                    format!(
                        "case {index} is in {} and again in {}",
                        first.display(),
                        shard.display()
                    ),
                    "give each shard's CSV once; shards of one sweep must use the same N and different I",
                ));
            }
            source.insert(index, shard);
            rows.insert(index, line);
        }
    }
    if let Some(missing) = (0..cases).find(|i| !rows.contains_key(i)) {
        let names: Vec<String> = shards.iter().map(|p| p.display().to_string()).collect();
        return Err(Error::new(
            "--merge",
            format!(
                "case {missing} of the spec's {cases} is in none of {} ({} cases in all)",
                names.join(", "),
                rows.len()
            ),
            "give every shard's CSV (I = 0…N−1), each finished (`sweep SPEC --shard I/N --resume`)",
        ));
    }
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, "output directory", e))?;
    }
    csvfile::write_sorted(&path, &header, &rows)?;
    let records = csvfile::records(&rows);
    let (table, files) = summary::write(spec, &path, &records)?;
    let mut text = format!(
        "sweep {}: merged {} shard{} ({cases} cases) into {} (rows in index order)\n\n{table}\n",
        spec.name,
        shards.len(),
        if shards.len() == 1 { "" } else { "s" },
        path.display()
    );
    text += &wrote_line(&files);
    Ok(SweepReport {
        csv: path,
        ran: 0,
        done: cases,
        total: cases,
        summary: Some(files),
        text,
    })
}

/// `tsm-testbed sweep`: the command, from its flags.
pub fn command(a: &SweepRequest) -> Result<String> {
    let spec = SweepSpec::load(&a.spec)?;
    if a.bisect || spec.cases.is_none() {
        refuse_case_flags(a, &spec)?;
        let Some(b) = &spec.bisect else {
            return Err(Error::new(
                "bisect",
                "--bisect needs a [bisect] table in the spec",
                "add [bisect] with path, interval, criterion and tolerance (docs/sweep.md)",
            )
            .in_file(&a.spec));
        };
        let r = bisect::search(&spec, b, a.quiet)?;
        return Ok(bisect::report(&spec, b, &r));
    }
    if !a.merge.is_empty() {
        return Ok(merge(&spec, &a.merge, a.out.as_deref(), a.force)?.text);
    }
    let o = SweepOptions {
        resume: a.resume,
        force: a.force,
        shard: a
            .shard
            .as_deref()
            .map(Shard::parse)
            .transpose()?
            .unwrap_or(Shard::ALL),
        threads: a.threads,
        max_cases: a.max_cases,
        out: a.out.clone(),
        quiet: a.quiet,
    };
    Ok(run(&spec, &o)?.text)
}

/// A `[bisect]` search — asked for with `--bisect`, or the only thing a
/// spec without `cases` does — runs no cases and writes no file, so the
/// flags of a sweep's cases and CSV are refused (the command line refuses
/// them with `--bisect` too), never silently ignored.
fn refuse_case_flags(a: &SweepRequest, spec: &SweepSpec) -> Result<()> {
    let given = [
        ("--out", a.out.is_some()),
        ("--resume", a.resume),
        ("--force", a.force),
        ("--shard", a.shard.is_some()),
        ("--threads", a.threads.is_some()),
        ("--max-cases", a.max_cases.is_some()),
        ("--merge", !a.merge.is_empty()),
    ];
    let Some((flag, _)) = given.iter().find(|(_, on)| *on) else {
        return Ok(());
    };
    let why = if a.bisect {
        "with --bisect the sweep runs its [bisect] search".to_string()
    } else {
        format!(
            "{} has no cases = N, so the sweep runs its [bisect] search",
            spec.file.display()
        )
    };
    Err(Error::new(
        *flag,
        format!(
            "{why}, which runs no cases and writes no file (it prints its runs and the bracket): {flag} does not apply"
        ),
        format!(
            "drop {flag} (to keep the report, redirect it: > FILE); to run cases, give the spec cases = N and [[inputs]]"
        ),
    ))
}

/// "wrote SUMMARY.md, HISTOGRAMS.svg[, SCATTER.svg], REPORT.html" for the command's text.
fn wrote_line(files: &summary::SummaryFiles) -> String {
    format!(
        "wrote {}, {}{}, {}\n",
        files.markdown.display(),
        files.histograms.display(),
        files
            .scatter
            .as_ref()
            .map(|p| format!(", {}", p.display()))
            .unwrap_or_default(),
        files.report.display()
    )
}
