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

use crate::error::{Error, Result};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// The partial files being written now, so that an interrupt (Ctrl-C, which
/// ends the process without unwinding, so no `Drop` runs) can remove them:
/// [`remove_partials`].
static PARTIALS: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// Set, under the [`PARTIALS`] lock, by [`remove_partials`]: the process is
/// ending, and no partial file may be created after the list was emptied
/// (the main thread goes on writing until the handler's exit ends it).
static INTERRUPTED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

fn partials() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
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
    partials().retain(|p| p != partial);
}

/// Remove every partial file still being written (for the interrupt
/// handler, `commands::on_interrupt`); returns how many there were. Files
/// already moved into place are whole and stay.
pub fn remove_partials() -> usize {
    let mut list = partials();
    INTERRUPTED.store(true, std::sync::atomic::Ordering::SeqCst);
    for p in list.iter() {
        let _ = std::fs::remove_file(p);
    }
    let n = list.len();
    list.clear();
    n
}

/// A file being written; becomes visible at its path on [`AtomicFile::commit`]
/// (alone) or [`OutputSet::commit`] (with the rest of its set).
pub struct AtomicFile {
    path: PathBuf,
    partial: PathBuf,
    writer: Option<BufWriter<File>>,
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
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, "output directory", e))?;
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let partial = dir.join(format!(".{name}.{}.partial", std::process::id()));
        // Created and listed under the lock, so an interrupt either removes
        // it or finds the process past creating any (a file created between
        // the handler's removal and its exit was left behind).
        let mut list = partials();
        if INTERRUPTED.load(std::sync::atomic::Ordering::SeqCst) {
            // The handler is ending the process: create nothing, and wait.
            drop(list);
            park_forever();
        }
        let file = File::create(&partial).map_err(|e| Error::io(&partial, "output file", e))?;
        list.push(partial.clone());
        drop(list);
        Ok(AtomicFile {
            path: path.to_path_buf(),
            partial,
            writer: Some(BufWriter::new(file)),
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
        }
    }
}

/// A partial file written whole and synced, waiting for its set's commit;
/// dropped before it, it removes the partial.
struct Written {
    path: PathBuf,
    partial: PathBuf,
    in_place: bool,
}

impl Drop for Written {
    fn drop(&mut self) {
        if !self.in_place {
            let _ = std::fs::remove_file(&self.partial);
            forget(&self.partial);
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
/// was; an interrupt removes them too ([`remove_partials`]).
#[derive(Default)]
pub struct OutputSet {
    files: Vec<Written>,
    /// Files of an earlier command to remove on commit (e.g. the plots of
    /// an earlier run, when this one writes none).
    stale: Vec<PathBuf>,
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
        let written = file.close()?;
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
            let result = self.rename_all();
            if result.is_ok() {
                list.retain(|p| !self.files.iter().any(|w| &w.partial == p));
            }
            result
        };
        // On failure the files' drops (after the lock is released) remove the partials.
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
        if let ([w], []) = (&mut self.files[..], &self.stale[..]) {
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
            let _ = std::fs::remove_file(aside(path));
        }
        Ok(())
    }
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
        assert_eq!(
            std::fs::read_dir(&dir).unwrap().count(),
            0,
            "no partial file left"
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
}
