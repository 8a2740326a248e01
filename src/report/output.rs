//! Output files that are either whole or absent: each is written to a hidden
//! `.NAME.partial` beside its final path and renamed into place only once
//! complete, so a crash or an error never leaves a half-written file passing
//! for a whole one.

use crate::error::{Error, Result};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// The partial files being written now, so that an interrupt (Ctrl-C, which
/// ends the process without unwinding, so no `Drop` runs) can remove them:
/// [`remove_partials`].
static PARTIALS: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

fn partials() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    // A panic while the lock was held leaves the list itself intact.
    PARTIALS.lock().unwrap_or_else(|e| e.into_inner())
}

fn forget(partial: &Path) {
    partials().retain(|p| p != partial);
}

/// Remove every partial file still being written (for the interrupt
/// handler, `commands::on_interrupt`); returns how many there were. Files
/// already moved into place are whole and stay.
pub fn remove_partials() -> usize {
    let mut list = partials();
    for p in list.iter() {
        let _ = std::fs::remove_file(p);
    }
    let n = list.len();
    list.clear();
    n
}

/// A file being written; becomes visible at its path on [`AtomicFile::commit`].
pub struct AtomicFile {
    path: PathBuf,
    partial: PathBuf,
    writer: Option<BufWriter<File>>,
}

impl AtomicFile {
    /// Start writing `path` (its directory is created if needed).
    pub fn create(path: &Path) -> Result<AtomicFile> {
        let dir = path
            .parent()
            .filter(|d| !d.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        if let Some(file) = dir.ancestors().find(|a| a.is_file()) {
            return Err(Error::new(
                "output directory",
                format!("{} is a file, not a directory", file.display()),
                "give a directory path for the outputs (--out), or remove the file",
            )
            .in_file(dir));
        }
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, "output directory", e))?;
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let partial = dir.join(format!(".{name}.partial"));
        let file = File::create(&partial).map_err(|e| Error::io(&partial, "output file", e))?;
        partials().push(partial.clone());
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

    /// Flush, sync and move the file into place.
    pub fn commit(mut self) -> Result<()> {
        let w = self.writer.take().expect("commit once");
        let file = w
            .into_inner()
            .map_err(|e| Error::io(&self.partial, "output file", e.into_error()))?;
        file.sync_all()
            .map_err(|e| Error::io(&self.partial, "output file", e))?;
        let moved =
            std::fs::rename(&self.partial, &self.path).map_err(|e| Error::io(&self.path, "output file", e));
        if moved.is_err() {
            // Not moved into place: do not leave the partial file behind.
            let _ = std::fs::remove_file(&self.partial);
        }
        forget(&self.partial);
        moved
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

/// Write `contents` to `path` atomically.
pub fn write_file(path: &Path, contents: &[u8]) -> Result<()> {
    let mut f = AtomicFile::create(path)?;
    f.writer()
        .write_all(contents)
        .map_err(|e| Error::io(path, "output file", e))?;
    f.commit()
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
}
