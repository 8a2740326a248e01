//! Output files that are either whole or absent: each is written to a hidden
//! `.NAME.PID.partial` beside its final path and renamed into place only once
//! complete, so a crash or an error never leaves a half-written file passing
//! for a whole one. The files of one output (a run's directory) are written
//! as an [`OutputSet`]: all partials first, then all renamed, so the
//! directory shows this output whole or the earlier one untouched.
//!
//! Two processes may write into one directory at once (two runs of one
//! scenario, started in two terminals): each names its hidden files with
//! its process id, `.NAME.PID.partial` and `.NAME.PID.previous`, so neither
//! writes into the other's, and a set's renames hold an exclusive lock on
//! each of its directories (`flock`, advisory: these processes take it), so
//! two sets do not interleave and the directory holds one whole output —
//! the last committed.
//!
//! One set can hold a whole command's output, not only one run's: `compare`
//! and `robustness` gather every run's set into theirs
//! ([`OutputSet::absorb`]) and commit once, beside their own tables, so an
//! error or an interrupt anywhere leaves every file and subdirectory as it
//! was. Directories a set had to create are removed again when it is not
//! committed, and so is a directory it was to remove ([`OutputSet::remove_dir_on_commit`])
//! kept until the commit.

use crate::error::{Error, Result};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// What an interrupt must undo: the partial files being written now, and
/// the directories created for them (in creation order, parents first),
/// not yet committed. An interrupt (Ctrl-C) ends the process without
/// unwinding, so no `Drop` runs: [`remove_partials`] does it.
struct Pending {
    partials: Vec<PathBuf>,
    dirs: Vec<PathBuf>,
}

static PARTIALS: Mutex<Pending> = Mutex::new(Pending {
    partials: Vec::new(),
    dirs: Vec::new(),
});

/// Set, under the [`PARTIALS`] lock, once any set has moved a file into
/// place: until then an interrupt can say that nothing of the command was
/// written.
static COMMITTED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Set, under the [`PARTIALS`] lock, by [`remove_partials`]: the process is
/// ending, and no partial file may be created after the list was emptied
/// (the main thread goes on writing until the handler's exit ends it).
static INTERRUPTED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

fn partials() -> std::sync::MutexGuard<'static, Pending> {
    // A panic while the lock was held leaves the list itself intact.
    PARTIALS.lock().unwrap_or_else(|e| e.into_inner())
}

/// Wait for the interrupt handler's exit, which ends the process.
fn park_forever() -> ! {
    loop {
        std::thread::park();
    }
}

/// Once the interrupt handler has cleaned up, wait for its exit: an error
/// the main thread meets then (a partial file the handler removed, read
/// back for the report page) is a consequence of the interrupt, and must
/// not end the process first with its own exit code (2 where 130 is due).
pub fn park_if_interrupted() {
    if INTERRUPTED.load(std::sync::atomic::Ordering::SeqCst) {
        park_forever();
    }
}

fn forget(partial: &Path) {
    partials().partials.retain(|p| p != partial);
}

/// Remove `dirs`, directories created for files that are not kept, deepest
/// first, each only if empty (`remove_dir`: a directory where another file
/// went meanwhile stays); they are no longer the interrupt's to remove.
fn remove_created(dirs: &[PathBuf]) {
    if dirs.is_empty() {
        return;
    }
    let mut list = partials();
    for d in dirs.iter().rev() {
        let _ = std::fs::remove_dir(d);
    }
    list.dirs.retain(|d| !dirs.contains(d));
}

/// Whether any output set has moved a file into place in this process (for
/// the interrupt handler: none means the command wrote nothing).
pub fn anything_committed() -> bool {
    COMMITTED.load(std::sync::atomic::Ordering::SeqCst)
}

/// Remove every partial file still being written, and then the directories
/// created for them that are empty now (for the interrupt handler,
/// `commands::on_interrupt`); returns how many partial files there were.
/// Files already moved into place are whole and stay.
pub fn remove_partials() -> usize {
    let mut list = partials();
    INTERRUPTED.store(true, std::sync::atomic::Ordering::SeqCst);
    for p in list.partials.iter() {
        let _ = std::fs::remove_file(p);
    }
    for d in list.dirs.iter().rev() {
        let _ = std::fs::remove_dir(d);
    }
    let n = list.partials.len();
    list.partials.clear();
    list.dirs.clear();
    n
}

/// A file being written; becomes visible at its path on [`AtomicFile::commit`]
/// (alone) or [`OutputSet::commit`] (with the rest of its set).
pub struct AtomicFile {
    path: PathBuf,
    partial: PathBuf,
    writer: Option<BufWriter<File>>,
    /// The directories created for this file, parents first: removed again
    /// if it is not kept.
    created: Vec<PathBuf>,
}

/// Whether the directory `dir` holds nothing but files `ours` names a
/// run's own (its report, log, page and plots): one a user added files to
/// is theirs too, and stays.
fn only_run_files(dir: &Path, ours: &dyn Fn(&str) -> bool) -> bool {
    std::fs::read_dir(dir).is_ok_and(|entries| {
        entries
            .flatten()
            .all(|e| e.file_type().is_ok_and(|t| t.is_file()) && ours(&e.file_name().to_string_lossy()))
    })
}

/// The files by which a directory holds each command's outputs (all of
/// them present): a run's report, a comparison's, the open loop's table, a
/// suite's, finite time's. A sweep's files are named after its CSV instead
/// ([`sweep_csvs`]).
const COMMAND_MARKERS: [(&str, &[&str]); 5] = [
    ("run", &["summary.json", "log.csv"]),
    ("compare", &["comparison.md"]),
    ("compare --open-loop", &["open_loop.csv"]),
    ("robustness", &["robustness.md"]),
    ("finite-time", &["decades.md"]),
];

/// Whether `dir` holds a run's report (its `summary.json` beside its
/// `log.csv`, the run marker of [`refuse_other_commands_outputs`]).
pub fn holds_run_report(dir: &Path) -> bool {
    COMMAND_MARKERS[0].1.iter().all(|m| dir.join(m).is_file())
}

/// The names of the sweep CSVs in `dir`, sorted: the `.csv` files whose
/// header begins with a sweep's index columns. A sweep names its files
/// after its CSV (`<stem>.csv`, `<stem>_summary.md`, …), so no fixed name
/// marks its directory, and its CSV stands there from the first case on,
/// long before the summary beside it (a sweep stopped with `--max-cases`
/// has only the CSV): the header is what marks it.
fn sweep_csvs(dir: &Path) -> Vec<String> {
    use std::io::{BufRead, Read};
    let header = format!("{},", crate::sweep::spec::INDEX_COLUMNS.join(","));
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut names: Vec<String> = entries
        .flatten()
        .filter(|e| e.file_type().is_ok_and(|t| t.is_file()))
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".csv"))
        .filter(|n| {
            // The first line only, and no more of it than the header's start.
            let Ok(f) = File::open(dir.join(n)) else {
                return false;
            };
            let mut first = Vec::new();
            let read = std::io::BufReader::new(f)
                .take(header.len() as u64)
                .read_until(b'\n', &mut first);
            read.is_ok() && first == header.as_bytes()
        })
        .collect();
    names.sort();
    names
}

/// Refuse to write `command`'s outputs (run, compare, compare --open-loop,
/// robustness, finite-time or sweep) into
/// `dir` when it holds another command's: the two would stand mixed, and
/// neither directory describe one command (a comparison into a run's
/// directory left the run's summary.json beside the comparison's table, a
/// sweep into it its CSV and summary). Sweeps of other CSVs are the same
/// command: one directory holds many (out/sweep/ by default), each file
/// named after its own CSV.
pub fn refuse_other_commands_outputs(dir: &Path, command: &str) -> Result<()> {
    let fixed = COMMAND_MARKERS
        .iter()
        .find(|(other, markers)| *other != command && markers.iter().all(|m| dir.join(m).is_file()))
        .map(|(other, markers)| (*other, markers.join(", ")));
    let other = fixed.or_else(|| {
        let csvs = if command == "sweep" {
            Vec::new()
        } else {
            sweep_csvs(dir)
        };
        (!csvs.is_empty()).then(|| ("sweep", csvs.join(", ")))
    });
    let Some((other, files)) = other else {
        return Ok(());
    };
    // A sweep's --out (or its spec's output) is the CSV's path, not a directory.
    let fix = if command == "sweep" {
        "give the sweep's CSV a directory of its own (--out DIR/NAME.csv, or the spec's output), or remove that one first".to_string()
    } else {
        format!("give `{command}` a directory of its own (--out), or remove that one first")
    };
    let shown = if dir.as_os_str().is_empty() {
        Path::new(".")
    } else {
        dir
    };
    Err(Error::new(
        "output directory",
        format!("holds the outputs of `{other}` ({files}): `{command}`'s would stand mixed with them"),
        fix,
    )
    .in_file(shown))
}

/// Refuse an output directory `dir` whose nearest existing ancestor is not
/// a directory (a file, or a device such as /dev/null, cannot hold the
/// outputs); `given_by` names where the path came from, for the fix
/// (`--out`, or a sweep spec's `output`).
pub fn refuse_non_directory(dir: &Path, given_by: &str) -> Result<()> {
    let Some(file) = dir.ancestors().find(|a| a.exists() && !a.is_dir()) else {
        return Ok(());
    };
    let (what, fix) = if file.is_file() {
        (
            "a file",
            format!("give a directory path for the outputs ({given_by}), or remove the file"),
        )
    } else {
        (
            "a device or a pipe",
            format!("give a directory path for the outputs ({given_by})"),
        )
    };
    Err(Error::new(
        "output directory",
        format!("{} is {what}, not a directory", file.display()),
        fix,
    )
    .in_file(dir))
}

impl AtomicFile {
    /// Start writing `path` (its directory is created if needed).
    pub fn create(path: &Path) -> Result<AtomicFile> {
        let dir = path
            .parent()
            .filter(|d| !d.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        refuse_non_directory(dir, "--out")?;
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let partial = dir.join(format!(".{name}.{}.partial", std::process::id()));
        // Created and listed under the lock, so an interrupt either removes
        // it or finds the process past creating any (a file created between
        // the handler's removal and its exit was left behind).
        // The directories too: an interrupt removes those it finds empty.
        let mut list = partials();
        if INTERRUPTED.load(std::sync::atomic::Ordering::SeqCst) {
            // The handler is ending the process: create nothing, and wait.
            drop(list);
            park_forever();
        }
        let mut created: Vec<PathBuf> = dir
            .ancestors()
            .take_while(|a| !a.as_os_str().is_empty() && !a.exists())
            .map(Path::to_path_buf)
            .collect();
        created.reverse();
        let made = std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, "output directory", e));
        list.dirs.extend(created.iter().cloned());
        let file =
            made.and_then(|()| File::create(&partial).map_err(|e| Error::io(&partial, "output file", e)));
        let file = match file {
            Ok(f) => f,
            Err(e) => {
                drop(list);
                remove_created(&created);
                return Err(e);
            }
        };
        list.partials.push(partial.clone());
        drop(list);
        Ok(AtomicFile {
            path: path.to_path_buf(),
            partial,
            writer: Some(BufWriter::new(file)),
            created,
        })
    }

    /// The writer (valid until `commit`).
    pub fn writer(&mut self) -> &mut BufWriter<File> {
        self.writer.as_mut().expect("not yet committed")
    }

    /// Flush and sync the partial file: its content is then on the device
    /// (a full disk shows here, not at the rename), still under its hidden
    /// name.
    fn close(mut self) -> Result<Written> {
        let w = self.writer.take().expect("close once");
        let written = Written {
            path: std::mem::take(&mut self.path),
            partial: std::mem::take(&mut self.partial),
            in_place: false,
            created: std::mem::take(&mut self.created),
        };
        let file = w
            .into_inner()
            .map_err(|e| Error::io(&written.partial, "output file", e.into_error()))?;
        file.sync_all()
            .map_err(|e| Error::io(&written.partial, "output file", e))?;
        Ok(written)
    }

    /// Flush, sync and move the file into place.
    pub fn commit(self) -> Result<()> {
        let mut set = OutputSet::new();
        set.add(self)?;
        set.commit()
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if self.writer.is_some() {
            // Not committed: remove the partial file rather than leave it behind.
            self.writer = None;
            let _ = std::fs::remove_file(&self.partial);
            forget(&self.partial);
            remove_created(&self.created);
        }
    }
}

/// A partial file written whole and synced, waiting for its set's commit;
/// dropped before it, it removes the partial (and the directories created
/// for it, until its set takes them over).
struct Written {
    path: PathBuf,
    partial: PathBuf,
    in_place: bool,
    created: Vec<PathBuf>,
}

impl Drop for Written {
    fn drop(&mut self) {
        if !self.in_place {
            let _ = std::fs::remove_file(&self.partial);
            forget(&self.partial);
            remove_created(&self.created);
        }
    }
}

/// Output files that become visible together or not at all, so that one
/// directory never holds some files of this command beside others of an
/// earlier one (a run's log.csv, summary.json, plots and report.html: one
/// run). Every file is written whole to its hidden partial first
/// ([`OutputSet::write`], [`OutputSet::add`]); [`OutputSet::commit`] then
/// only renames, which needs no space. Dropped without a commit (an error,
/// a full disk), the set removes its partials and the directory is as it
/// was (the directories it created removed); an interrupt removes them too
/// ([`remove_partials`]).
#[derive(Default)]
pub struct OutputSet {
    files: Vec<Written>,
    /// Files of an earlier command to remove on commit (e.g. the plots of
    /// an earlier run, when this one writes none).
    stale: Vec<PathBuf>,
    /// Directories of an earlier command to remove on commit (the run
    /// directory of a comparison row refused this time).
    stale_dirs: Vec<PathBuf>,
    /// The directories created for the set's files, parents first: removed
    /// (once empty) if the set is dropped without its commit.
    created: Vec<PathBuf>,
    /// (directory, command): checked again under the commit's lock that no
    /// other command's outputs stand there ([`refuse_other_commands_outputs`]),
    /// since two commands started at once into one new directory both pass
    /// the check made at their start.
    guards: Vec<(PathBuf, &'static str)>,
}

/// The hidden name an earlier file at `path` has while a commit replaces
/// it, so that a failed commit can put it back.
fn aside(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.{}.previous", std::process::id()))
}

impl OutputSet {
    /// An empty set.
    pub fn new() -> OutputSet {
        OutputSet::default()
    }

    /// Finish writing `file` (flush and sync its partial) and keep it for the commit.
    pub fn add(&mut self, file: AtomicFile) -> Result<()> {
        let mut written = file.close()?;
        // The set removes them, once all its partials are gone.
        self.created.append(&mut written.created);
        // Two files of one set at one path would share one partial.
        debug_assert!(
            self.files.iter().all(|w| w.path != written.path),
            "{} twice in one output set",
            written.path.display()
        );
        self.files.push(written);
        Ok(())
    }

    /// Write `contents` as the partial of `path`, kept for the commit.
    pub fn write(&mut self, path: &Path, contents: &[u8]) -> Result<()> {
        let mut f = AtomicFile::create(path)?;
        f.writer()
            .write_all(contents)
            .map_err(|e| Error::io(path, "output file", e))?;
        self.add(f)
    }

    /// Where the content `path` will have is now: its partial if this set
    /// wrote it, else `path` itself (for a file built from files of the
    /// same set, as report.html from log.csv and summary.json).
    pub fn current(&self, path: &Path) -> PathBuf {
        self.files
            .iter()
            .find(|w| w.path == path)
            .map_or_else(|| path.to_path_buf(), |w| w.partial.clone())
    }

    /// Remove `path` on commit (if it exists then), with the rest of the set.
    pub fn remove_on_commit(&mut self, path: &Path) {
        self.stale.push(path.to_path_buf());
    }

    /// Remove the directory `path` and all it holds on commit (if it exists
    /// then), with the rest of the set; until then it stays as it is.
    pub fn remove_dir_on_commit(&mut self, path: &Path) {
        self.stale_dirs.push(path.to_path_buf());
    }

    /// Remove, on commit, the run directories of `dir` that an earlier
    /// table of the same command listed (`listed`: the row names of its
    /// comparison.csv or robustness.md, each a subdirectory's name) and
    /// this command does not write (`kept`), if each still holds a run's
    /// report (`summary.json` beside `log.csv`): the directory then
    /// describes this command's runs only, where a comparison of fewer
    /// presets (a suite of fewer scenarios) left the others' beside its
    /// table. Nothing the earlier table did not list is touched.
    /// `run_file` says whether a file name is one a run writes: a listed
    /// directory holding anything else (a user's notes) stays.
    pub fn remove_earlier_runs_on_commit(
        &mut self,
        dir: &Path,
        listed: &[String],
        kept: &[PathBuf],
        run_file: &dyn Fn(&str) -> bool,
    ) {
        for name in listed {
            // A row name is one path component (a preset's or a scenario
            // file's stem); anything else is no directory of the table's.
            if name.is_empty() || name.contains(['/', '\\']) || name == "." || name == ".." {
                continue;
            }
            let sub = dir.join(name);
            let a_run = holds_run_report(&sub);
            let real_dir = std::fs::symlink_metadata(&sub).is_ok_and(|m| m.is_dir());
            if real_dir && a_run && only_run_files(&sub, run_file) && !kept.contains(&sub) {
                self.remove_dir_on_commit(&sub);
            }
        }
    }

    /// Refuse the commit if, under its lock, `dir` holds another command's
    /// outputs than `command`'s (see the field `guards`).
    pub fn refuse_others_at_commit(&mut self, dir: &Path, command: &'static str) {
        self.guards.push((dir.to_path_buf(), command));
    }

    /// Take over every file and removal of `other`, to be committed with
    /// this set's: the outputs of several runs and the files about them go
    /// in together (a comparison), or none of them.
    pub fn absorb(&mut self, mut other: OutputSet) {
        self.files.append(&mut other.files);
        self.stale.append(&mut other.stale);
        self.stale_dirs.append(&mut other.stale_dirs);
        self.created.append(&mut other.created);
        self.guards.append(&mut other.guards);
    }

    /// Move every file of the set into place and remove the stale ones, or,
    /// if any step fails, put every earlier file back and remove the
    /// partials: all or nothing. Holds the partials' lock throughout, so
    /// an interrupt waits for the renames to end rather than see half of
    /// them.
    pub fn commit(mut self) -> Result<()> {
        let result = {
            let _locks = self.lock_directories();
            let mut list = partials();
            if INTERRUPTED.load(std::sync::atomic::Ordering::SeqCst) {
                // The handler removed the partials and is ending the
                // process: rename nothing (and report no error of it).
                drop(list);
                park_forever();
            }
            let result = self
                .guards
                .iter()
                .try_for_each(|(dir, command)| refuse_other_commands_outputs(dir, command))
                .and_then(|()| self.rename_all());
            if result.is_ok() {
                list.partials
                    .retain(|p| !self.files.iter().any(|w| &w.partial == p));
                list.dirs.retain(|d| !self.created.contains(d));
                self.created.clear();
                COMMITTED.store(true, std::sync::atomic::Ordering::SeqCst);
            }
            result
        };
        // On failure the set's drop (after the lock is released) removes
        // the partials and the directories created for them.
        result
    }

    /// An exclusive lock on each directory the set writes into, in path
    /// order (so two sets never wait on each other crosswise), held while
    /// the returned handles live. Best effort: a directory that cannot be
    /// opened or locked (a file system without `flock`) is committed
    /// unlocked, as before the lock existed.
    fn lock_directories(&self) -> Vec<File> {
        let dirs: std::collections::BTreeSet<&Path> = self
            .files
            .iter()
            .map(|w| w.path.as_path())
            .chain(self.stale.iter().map(PathBuf::as_path))
            .chain(self.stale_dirs.iter().map(PathBuf::as_path))
            .filter_map(Path::parent)
            .map(|d| {
                if d.as_os_str().is_empty() {
                    Path::new(".")
                } else {
                    d
                }
            })
            .collect();
        dirs.into_iter()
            .filter_map(|d| {
                let handle = File::open(d).ok()?;
                handle.lock().ok()?;
                Some(handle)
            })
            .collect()
    }

    fn rename_all(&mut self) -> Result<()> {
        if let ([w], [], []) = (&mut self.files[..], &self.stale[..], &self.stale_dirs[..]) {
            // One file: a rename replaces the earlier one atomically, with
            // nothing to undo (and no moment without a file at the path).
            std::fs::rename(&w.partial, &w.path).map_err(|e| Error::io(&w.path, "output file", e))?;
            w.in_place = true;
            return Ok(());
        }
        // 1. Move each earlier file this set replaces or removes aside (a
        // process killed outright in steps 1–2, which no handler sees, can
        // leave it as a hidden `.NAME.PID.previous`).
        let mut moved_aside: Vec<PathBuf> = Vec::new();
        let mut moved_in = 0;
        let outcome = (|| {
            for path in self.files.iter().map(|w| &w.path).chain(&self.stale) {
                let Ok(meta) = std::fs::symlink_metadata(path) else {
                    continue;
                };
                if meta.is_dir() {
                    if self.stale.contains(path) {
                        continue; // not a file this command wrote
                    }
                    return Err(Error::io(
                        path,
                        "output file",
                        std::io::Error::from(std::io::ErrorKind::IsADirectory),
                    ));
                }
                if moved_aside.contains(path) {
                    continue;
                }
                std::fs::rename(path, aside(path)).map_err(|e| Error::io(path, "output file", e))?;
                moved_aside.push(path.clone());
            }
            // A stale directory goes aside whole (one rename), and is
            // removed with its contents only once the set is in.
            for path in &self.stale_dirs {
                if std::fs::symlink_metadata(path).is_err() || moved_aside.contains(path) {
                    continue;
                }
                std::fs::rename(path, aside(path)).map_err(|e| Error::io(path, "output directory", e))?;
                moved_aside.push(path.clone());
            }
            // 2. Move the new files into place.
            for w in &self.files {
                std::fs::rename(&w.partial, &w.path).map_err(|e| Error::io(&w.path, "output file", e))?;
                moved_in += 1;
            }
            Ok(())
        })();
        if outcome.is_err() {
            // Undo: the new files back to their partials, the earlier ones back in place.
            for w in &self.files[..moved_in] {
                let _ = std::fs::rename(&w.path, &w.partial);
            }
            for path in &moved_aside {
                let _ = std::fs::rename(aside(path), path);
            }
            return outcome;
        }
        // 3. Done: the earlier files go.
        for w in &mut self.files {
            w.in_place = true;
        }
        for path in &moved_aside {
            let old = aside(path);
            if std::fs::symlink_metadata(&old).is_ok_and(|m| m.is_dir()) {
                let _ = std::fs::remove_dir_all(&old);
            } else {
                let _ = std::fs::remove_file(&old);
            }
        }
        Ok(())
    }
}

impl Drop for OutputSet {
    fn drop(&mut self) {
        // Not committed (or committed: then `created` is empty): the
        // partials first, so that the directories made for them are empty.
        self.files.clear();
        remove_created(&std::mem::take(&mut self.created));
    }
}

/// `e`, with a note when the output directory `dir` still holds the outputs
/// of an earlier `what` (a file of `markers` is there): a command whose
/// outputs could not all be written, or that was refused, leaves nothing of
/// its own (its [`OutputSet`] is not committed), and the files left there —
/// `holds` — are not this command's.
pub fn earlier_outputs_noted(mut e: Error, dir: &Path, what: &str, markers: &[&str], holds: &str) -> Error {
    if markers.iter().any(|m| dir.join(m).is_file()) {
        let note = format!(
            "note: nothing of this {what} was written; {}/ still holds the outputs of an earlier {what}, untouched and consistent among themselves ({holds}), not this {what}'s",
            dir.display()
        );
        e.fix = if e.fix.is_empty() {
            note
        } else {
            format!("{}\n  {note}", e.fix)
        };
    }
    e
}

/// Write `contents` to `path` atomically.
pub fn write_file(path: &Path, contents: &[u8]) -> Result<()> {
    let mut set = OutputSet::new();
    set.write(path, contents)?;
    set.commit()
}

/// A CSV file written atomically: header first, then rows of numbers.
pub struct CsvOut {
    file: AtomicFile,
    path: PathBuf,
    columns: usize,
}

impl CsvOut {
    /// Start the CSV at `path` (as a hidden partial file) with its header row.
    pub fn create(path: &Path, header: &[String]) -> Result<CsvOut> {
        let mut file = AtomicFile::create(path)?;
        writeln!(file.writer(), "{}", header.join(",")).map_err(|e| Error::io(path, "CSV header", e))?;
        Ok(CsvOut {
            file,
            path: path.to_path_buf(),
            columns: header.len(),
        })
    }

    /// One row; numbers are written in Rust's shortest round-trip form, so a
    /// CSV read back gives the same bits.
    pub fn row(&mut self, values: &[f64]) -> Result<()> {
        debug_assert_eq!(values.len(), self.columns);
        let w = self.file.writer();
        let mut line = String::with_capacity(values.len() * 12);
        for (i, v) in values.iter().enumerate() {
            if i > 0 {
                line.push(',');
            }
            line.push_str(&v.to_string());
        }
        line.push('\n');
        w.write_all(line.as_bytes())
            .map_err(|e| Error::io(&self.path, "CSV row", e))
    }

    /// Rename the finished CSV into place; until then no file exists at `path`.
    pub fn commit(self) -> Result<()> {
        self.file.commit()
    }

    /// Finish the CSV and keep it in `set`, to be moved into place with the rest.
    pub fn finish_into(self, set: &mut OutputSet) -> Result<()> {
        set.add(self.file)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uncommitted_file_leaves_nothing_behind() {
        let dir = std::env::temp_dir().join(format!("tsm-atomic-{}", std::process::id()));
        let path = dir.join("x.csv");
        {
            let mut c = CsvOut::create(&path, &["a".into(), "b".into()]).unwrap();
            c.row(&[1.0, 2.0]).unwrap();
            // dropped without commit, as when a run fails part way
        }
        assert!(!path.exists());
        assert!(
            !dir.exists(),
            "no partial file left, nor the directory created for it"
        );
        let mut c = CsvOut::create(&path, &["a".into(), "b".into()]).unwrap();
        c.row(&[1.0, 0.1]).unwrap();
        c.commit().unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "a,b\n1,0.1\n");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    fn listing(dir: &Path) -> Vec<(String, String)> {
        let mut v: Vec<(String, String)> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| {
                let e = e.unwrap();
                let text = std::fs::read_to_string(e.path()).unwrap();
                (e.file_name().to_string_lossy().into_owned(), text)
            })
            .collect();
        v.sort();
        v
    }

    /// A set whose second rename fails (its partial vanished) after the
    /// first file went into place puts the earlier files back, stale ones
    /// included, and leaves no partial or set-aside file; a set that
    /// commits replaces, adds and removes all at once.
    #[test]
    fn a_set_goes_in_whole_or_not_at_all() {
        let dir = std::env::temp_dir().join(format!("tsm-set-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        for (name, text) in [("a", "old a"), ("b", "old b"), ("stale", "old stale")] {
            std::fs::write(dir.join(name), text).unwrap();
        }
        let before = listing(&dir);
        let mut set = OutputSet::new();
        set.write(&dir.join("a"), b"new a").unwrap();
        set.write(&dir.join("b"), b"new b").unwrap();
        set.write(&dir.join("c"), b"new c").unwrap();
        set.remove_on_commit(&dir.join("stale"));
        assert_eq!(
            std::fs::read_to_string(set.current(&dir.join("b"))).unwrap(),
            "new b",
            "the set's own content is readable before the commit"
        );
        std::fs::remove_file(set.current(&dir.join("b"))).unwrap();
        assert!(set.commit().is_err());
        assert_eq!(listing(&dir), before, "no partial or set-aside file either");

        let mut set = OutputSet::new();
        set.write(&dir.join("a"), b"new a").unwrap();
        set.write(&dir.join("c"), b"new c").unwrap();
        set.remove_on_commit(&dir.join("stale"));
        set.commit().unwrap();
        let after: Vec<(String, String)> = [("a", "new a"), ("b", "old b"), ("c", "new c")]
            .iter()
            .map(|(n, t)| (n.to_string(), t.to_string()))
            .collect();
        assert_eq!(listing(&dir), after);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// Every entry under `dir` by relative path, a file with its text.
    fn tree(dir: &Path) -> Vec<(String, Option<String>)> {
        let mut v = Vec::new();
        let mut todo = vec![dir.to_path_buf()];
        while let Some(d) = todo.pop() {
            for e in std::fs::read_dir(&d).unwrap() {
                let p = e.unwrap().path();
                let name = p.strip_prefix(dir).unwrap().to_string_lossy().into_owned();
                if p.is_dir() {
                    v.push((name, None));
                    todo.push(p);
                } else {
                    v.push((name, Some(std::fs::read_to_string(&p).unwrap())));
                }
            }
        }
        v.sort();
        v
    }

    /// QA: two commands started at once into one new directory both passed
    /// the check made at their start and both committed, a comparison's
    /// table beside a run's report. The later commit, under the lock, finds
    /// the earlier one's outputs and is refused; the directory keeps the
    /// earlier command's alone.
    #[test]
    fn the_later_of_two_commands_into_one_directory_is_refused_at_commit() {
        let dir = std::env::temp_dir().join(format!("tsm-set-race-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let mut run = OutputSet::new();
        run.refuse_others_at_commit(&dir, "run");
        run.write(&dir.join("summary.json"), b"{}").unwrap();
        run.write(&dir.join("log.csv"), b"t\n").unwrap();
        let mut compare = OutputSet::new();
        compare.refuse_others_at_commit(&dir, "compare");
        compare.write(&dir.join("comparison.md"), b"| a |").unwrap();
        run.commit().unwrap();
        let e = compare.commit().unwrap_err().to_string();
        assert!(e.contains("holds the outputs of `run`"), "{e}");
        let after = tree(&dir);
        assert!(!dir.join("comparison.md").exists(), "{after:?}");
        assert!(dir.join("summary.json").is_file() && dir.join("log.csv").is_file());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// One set holding two runs' directories (as `compare` gathers them,
    /// [`OutputSet::absorb`]): a failed commit leaves the tree as it was —
    /// the directory to remove whole, no new directory, no hidden file —
    /// and so does a set dropped before its commit; a commit replaces,
    /// adds and removes all of it.
    #[test]
    fn a_set_of_directories_goes_in_whole_or_not_at_all() {
        let dir = std::env::temp_dir().join(format!("tsm-set-dirs-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(dir.join("a")).unwrap();
        std::fs::create_dir_all(dir.join("refused")).unwrap();
        std::fs::write(dir.join("a/x"), "old a").unwrap();
        std::fs::write(dir.join("refused/x"), "old refused").unwrap();
        std::fs::write(dir.join("table"), "old table").unwrap();
        let before = tree(&dir);
        let build = || {
            let mut run_a = OutputSet::new();
            run_a.write(&dir.join("a/x"), b"new a").unwrap();
            let mut run_b = OutputSet::new();
            run_b.write(&dir.join("new/deeper/x"), b"new b").unwrap();
            let mut set = OutputSet::new();
            set.absorb(run_a);
            set.absorb(run_b);
            set.remove_dir_on_commit(&dir.join("refused"));
            set.write(&dir.join("table"), b"new table").unwrap();
            set
        };
        drop(build());
        assert_eq!(tree(&dir), before, "dropped before its commit");
        let set = build();
        std::fs::remove_file(set.current(&dir.join("table"))).unwrap();
        assert!(set.commit().is_err());
        assert_eq!(tree(&dir), before, "a failed commit");
        build().commit().unwrap();
        let after: Vec<(String, Option<String>)> = [
            ("a", None),
            ("a/x", Some("new a")),
            ("new", None),
            ("new/deeper", None),
            ("new/deeper/x", Some("new b")),
            ("table", Some("new table")),
        ]
        .iter()
        .map(|(n, t)| (n.to_string(), t.map(str::to_string)))
        .collect();
        assert_eq!(tree(&dir), after);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
