//! The sweep's CSV: one row per case, appended and flushed as each case
//! finishes (so an interrupted sweep loses only the cases still running),
//! re-read to resume, and rewritten in index order once complete.
//!
//! Each record is one line (reasons are flattened to one line), so a torn
//! write can only be a last line without its newline; resuming drops it.

use crate::error::{Error, Result};
use crate::report::output::AtomicFile;
use std::collections::BTreeMap;
use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};

/// Checks a row read back (its index and cells) against the spec: Err(why not).
pub type RowCheck<'a> = dyn Fn(u64, &[String]) -> std::result::Result<(), RowProblem> + 'a;

/// Why a row read back is refused, and what to do about it.
#[derive(Debug, Clone)]
pub struct RowProblem {
    /// What is wrong with the row.
    pub problem: String,
    /// None: the row alone is bad (remove it and the case runs again);
    /// Some(fix): the CSV is another run's, and this is what to do.
    pub fix: Option<String>,
}

impl RowProblem {
    /// A problem of the whole file (another run's), with its fix.
    pub fn of_file(problem: String, fix: &str) -> RowProblem {
        RowProblem {
            problem,
            fix: Some(fix.to_string()),
        }
    }
}

impl From<String> for RowProblem {
    /// A problem of this row alone.
    fn from(problem: String) -> RowProblem {
        RowProblem { problem, fix: None }
    }
}

/// An open sweep CSV.
pub struct SweepCsv {
    path: PathBuf,
    header: Vec<String>,
    /// The rows present, by case index, as written (without the newline).
    rows: BTreeMap<u64, String>,
    file: File,
}

/// One CSV line for `cells` (quoted where needed), without the newline.
pub fn line(cells: &[String]) -> String {
    let mut w = csv::WriterBuilder::new()
        .terminator(csv::Terminator::Any(b'\n'))
        .from_writer(Vec::new());
    w.write_record(cells).expect("writing to memory");
    let mut s = String::from_utf8(w.into_inner().expect("writing to memory")).expect("cells are UTF-8");
    s.pop();
    s
}

/// Parse one CSV line into its cells.
pub fn parse_line(text: &str) -> std::result::Result<Vec<String>, String> {
    let mut r = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .from_reader(text.as_bytes());
    let mut rec = csv::StringRecord::new();
    match r.read_record(&mut rec) {
        Ok(true) => Ok(rec.iter().map(String::from).collect()),
        Ok(false) => Ok(Vec::new()),
        Err(e) => Err(e.to_string()),
    }
}

impl SweepCsv {
    /// Start a new CSV holding only the header (replacing any file at `path`).
    pub fn create(path: &Path, header: &[String]) -> Result<SweepCsv> {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            crate::report::output::refuse_non_directory(dir, "the spec's output, or --out")?;
            std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, "output directory", e))?;
        }
        let mut file = File::create(path).map_err(|e| Error::io(path, "sweep CSV", e))?;
        writeln!(file, "{}", line(header)).map_err(|e| Error::io(path, "sweep CSV", e))?;
        Ok(SweepCsv {
            path: path.to_path_buf(),
            header: header.to_vec(),
            rows: BTreeMap::new(),
            file,
        })
    }

    /// Open an existing CSV to complete it. Its header must be `header`;
    /// a torn last line (no newline) is cut off — the returned note says so;
    /// lines repeating the header (concatenated shards) are skipped; every
    /// row must parse, have a unique index, and pass `check(index, cells)`.
    pub fn resume(path: &Path, header: &[String], check: &RowCheck) -> Result<(SweepCsv, Option<String>)> {
        let bytes = read_csv_file(path, "sweep CSV")?;
        let mut text = String::from_utf8(bytes).map_err(|_| {
            Error::new(
                "sweep CSV",
                "is not UTF-8 text",
                "give the CSV this sweep wrote, or remove it and start again",
            )
            .in_file(path)
        })?;
        // A torn last line (no newline) is cut, but only once the rest has
        // passed every check: a refused resume leaves the file as it was.
        let keep = if text.ends_with('\n') {
            text.len()
        } else {
            text.rfind('\n').map_or(0, |k| k + 1)
        };
        let torn = text.len() - keep;
        if keep == 0 && torn > 0 && !line(header).starts_with(&text) {
            // No whole line, and not the start of this sweep's header: some
            // other file, which a resume must not replace.
            return Err(Error::new(
                "sweep CSV",
                "holds no whole line, and its text is not the start of this sweep's header",
                "give the CSV this sweep wrote, or another --out (or --force to replace the file)",
            )
            .in_file(path));
        }
        text.truncate(keep);
        let rows = if text.is_empty() {
            None
        } else {
            Some(parse_rows(path, &text, header, check)?)
        };
        let note = (torn > 0).then(|| format!("cut a torn last line ({torn} bytes) from {}", path.display()));
        if torn > 0 {
            let f = OpenOptions::new()
                .write(true)
                .open(path)
                .map_err(|e| Error::io(path, "sweep CSV", e))?;
            f.set_len(keep as u64)
                .map_err(|e| Error::io(path, "sweep CSV (cutting a torn last line)", e))?;
        }
        let Some(rows) = rows else {
            // Nothing whole was written, not even the header.
            let csv = SweepCsv::create(path, header)?;
            return Ok((csv, note));
        };
        let file = OpenOptions::new()
            .append(true)
            .open(path)
            .map_err(|e| Error::io(path, "sweep CSV", e))?;
        Ok((
            SweepCsv {
                path: path.to_path_buf(),
                header: header.to_vec(),
                rows,
                file,
            },
            note,
        ))
    }

    /// The CSV file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// True when case `index` already has a row in the CSV.
    pub fn contains(&self, index: u64) -> bool {
        self.rows.contains_key(&index)
    }

    /// Number of case rows in the CSV.
    pub fn len(&self) -> usize {
        self.rows.len()
    }

    /// True when the CSV has no case row yet.
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    /// Append a case's row and hand it to the OS at once (one write per row,
    /// so a killed process leaves whole rows and at most one torn line).
    pub fn append(&mut self, index: u64, cells: &[String]) -> Result<()> {
        debug_assert_eq!(cells.len(), self.header.len());
        let l = line(cells);
        let mut bytes = l.clone().into_bytes();
        bytes.push(b'\n');
        self.file
            .write_all(&bytes)
            .and_then(|_| self.file.flush())
            .map_err(|e| Error::io(&self.path, "sweep CSV row", e))?;
        self.rows.insert(index, l);
        Ok(())
    }

    /// Rewrite the file with its rows in index order, atomically (a crash
    /// leaves the unsorted file, never a partial one).
    pub fn rewrite_sorted(&self) -> Result<()> {
        write_sorted(&self.path, &self.header, &self.rows)
    }

    /// The rows' cells, in index order.
    pub fn records(&self) -> Vec<Vec<String>> {
        records(&self.rows)
    }
}

/// The rows of a whole CSV `text` (read from `path`) by case index, as
/// written: the header must be `header`, lines repeating the header
/// (concatenated shards) are skipped, and every row must parse, have a
/// unique index and pass `check(index, cells)`.
fn parse_rows(path: &Path, text: &str, header: &[String], check: &RowCheck) -> Result<BTreeMap<u64, String>> {
    let mut lines = text.lines().enumerate();
    let (_, first) = lines.next().expect("non-empty");
    let found = parse_line(first).map_err(|p| Error::new("line 1 (header)", p, "").in_file(path))?;
    if found != header
        && found
            .iter()
            .map(|c| c.trim())
            .eq(header.iter().map(|h| h.as_str()))
    {
        return Err(Error::new(
            "line 1 (header)",
            "the header's cells have spaces around them (an editor's?): the sweep writes none",
            "remove the spaces, or start over with --force",
        )
        .in_file(path));
    }
    if found != header {
        let ours = found.first().is_some_and(|c| c == "index") && found.iter().any(|h| h == "status");
        let why = if !ours {
            "the file is not a sweep CSV (its first line is no sweep header)"
        } else if header.iter().any(|h| h == "scenario_hash") && !found.iter().any(|h| h == "scenario_hash") {
            "the CSV has no scenario_hash column (an earlier tsm-testbed wrote it, without recording the scenario it ran)"
        } else {
            "the spec's inputs changed since the CSV was written"
        };
        return Err(Error::new(
            "header",
            format!(
                "the CSV's columns do not match the spec's:\n    CSV:  {}\n    spec: {}",
                found.join(","),
                header.join(",")
            ),
            format!("{why}: write to another --out, or start over with --force"),
        )
        .in_file(path));
    }
    let mut rows = BTreeMap::new();
    for (k, l) in lines {
        let at = format!("line {}", k + 1);
        // A repeated header (concatenated shards) or a blank line (an
        // editor's, at the end; spaces only) holds no case.
        if l == first || l.trim().is_empty() {
            continue;
        }
        let cells = parse_line(l).map_err(|p| {
            Error::new(
                at.clone(),
                p,
                "the CSV is damaged: remove the line to re-run that case",
            )
            .in_file(path)
        })?;
        // The sweep writes every row as `line` writes its cells: a line
        // that reads back otherwise (an unclosed quote that swallowed the
        // line's end, quotes where none are needed) was not written by it.
        if line(&cells) != l {
            let why = if l.matches('"').count() % 2 == 1 {
                "a quoted cell is not closed"
            } else if cells.iter().any(|c| c.trim() != c) {
                "a cell has spaces around it (an editor's?), which the sweep never writes"
            } else {
                "its quoting is not the sweep's"
            };
            return Err(Error::new(
                at,
                format!("the row is not as the sweep writes it: {why}"),
                "the CSV is damaged: remove the line to re-run that case",
            )
            .in_file(path));
        }
        if cells.len() != header.len() {
            return Err(Error::new(
                at,
                format!("{} cells, the header has {}", cells.len(), header.len()),
                "the CSV is damaged: remove the line to re-run that case",
            )
            .in_file(path));
        }
        // The index as the sweep writes it ("7", not "07" or "+7").
        let index = cells[0]
            .parse::<u64>()
            .ok()
            .filter(|i| i.to_string() == cells[0])
            .ok_or_else(|| {
                Error::new(
                    at.clone(),
                    format!(
                        "\"{}\" is not a case index (the sweep writes 0, 1, 2, …)",
                        cells[0]
                    ),
                    "the CSV is damaged: remove the line to re-run that case",
                )
                .in_file(path)
            })?;
        check(index, &cells).map_err(|p| {
            let fix = p.fix.unwrap_or_else(|| {
                "remove the line to re-run that case; if the CSV is from another spec or shard, write to another --out or start over with --force".into()
            });
            Error::new(at.clone(), p.problem, fix).in_file(path)
        })?;
        if rows.insert(index, l.to_string()).is_some() {
            return Err(Error::new(
                at,
                format!("case {index} appears twice"),
                "remove one of the two rows (shards' CSVs must not overlap)",
            )
            .in_file(path));
        }
    }
    Ok(rows)
}

/// The bytes of the CSV a sweep wrote at `path` (the `what` of the error):
/// a regular file, since a sweep writes and appends to nothing else — a
/// device such as /dev/zero would be read without end.
fn read_csv_file(path: &Path, what: &str) -> Result<Vec<u8>> {
    let meta = std::fs::metadata(path).map_err(|e| Error::io(path, what, e))?;
    if !meta.is_file() {
        return Err(Error::new(
            what,
            "is not a regular file (a directory, a device or a pipe)",
            "give the CSV file a sweep wrote",
        )
        .in_file(path));
    }
    std::fs::read(path).map_err(|e| Error::io(path, what, e))
}

/// The rows of a finished shard CSV at `path`, read-only (see
/// [`SweepCsv::resume`] for the checks); a torn last line is refused, since
/// that shard is not finished.
pub fn read_rows(path: &Path, header: &[String], check: &RowCheck) -> Result<BTreeMap<u64, String>> {
    let bytes = read_csv_file(path, "shard CSV")?;
    let text = String::from_utf8(bytes).map_err(|_| {
        Error::new(
            "shard CSV",
            "is not UTF-8 text",
            "give the CSVs that `sweep --shard I/N` wrote",
        )
        .in_file(path)
    })?;
    if text.is_empty() || !text.ends_with('\n') {
        return Err(Error::new(
            "shard CSV",
            "is empty or does not end with a newline: its last line may be torn (a shard cut off while writing a row), which a merge cannot tell from a whole one",
            "complete it with `sweep SPEC --shard I/N --resume --out` this file, then merge again",
        )
        .in_file(path));
    }
    parse_rows(path, &text, header, check)
}

/// Write `header` and `rows` (lines as written, in index order) to `path`,
/// atomically (a crash leaves the old file, never a partial one).
pub fn write_sorted(path: &Path, header: &[String], rows: &BTreeMap<u64, String>) -> Result<()> {
    let mut f = AtomicFile::create(path)?;
    let w = f.writer();
    let mut write = |s: &str| {
        w.write_all(s.as_bytes())
            .and_then(|_| w.write_all(b"\n"))
            .map_err(|e| Error::io(path, "sweep CSV", e))
    };
    write(&line(header))?;
    for l in rows.values() {
        write(l)?;
    }
    f.commit()
}

/// The cells of `rows`, in index order.
pub fn records(rows: &BTreeMap<u64, String>) -> Vec<Vec<String>> {
    rows.values()
        .map(|l| parse_line(l).expect("rows were written or checked by this module"))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_round_trip_with_quoting() {
        let cells: Vec<String> = ["1", "0.25", "", "failed", "a, \"b\" c"]
            .map(String::from)
            .to_vec();
        let l = line(&cells);
        assert_eq!(l, "1,0.25,,failed,\"a, \"\"b\"\" c\"");
        assert_eq!(parse_line(&l).unwrap(), cells);
    }
}
