//! One error type for everything a user writes (URDF, scenario, flags) and for
//! runs that fail. Every message names the file, the field and the fix, in the
//! manner of MuJoCo's model compiler ("inertia must satisfy A + B >= C; use
//! 'balanceinertia' to fix").

use std::fmt;
use std::path::{Path, PathBuf};

/// " (a relative path is read from the working directory, DIR)" where
/// `path` is relative and was not found, else "": a stranger running from
/// another directory sees why a shipped path is missing.
pub fn working_directory_note(path: &Path, err: &std::io::Error) -> String {
    if err.kind() == std::io::ErrorKind::NotFound && path.is_relative() {
        let cwd = std::env::current_dir().map_or_else(|_| "?".into(), |d| d.display().to_string());
        format!(" (a relative path is read from the working directory, {cwd})")
    } else {
        String::new()
    }
}

/// A user-facing error: where it is, what is wrong, and how to fix it.
#[derive(Debug, Clone, PartialEq)]
pub struct Error {
    /// The file the problem is in (URDF, scenario, CSV, output), if any.
    pub file: Option<PathBuf>,
    /// The element or field, e.g. `link "arm1" <inertial><mass>`.
    pub field: String,
    /// What is wrong.
    pub problem: String,
    /// What the user can do about it.
    pub fix: String,
}

/// The crate's result: every fallible step returns a named, fixable [`Error`].
pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    /// An error about `field` (a flag, a scenario key, a URDF element): what
    /// is wrong (`problem`) and what to do (`fix`); no file until [`Error::in_file`].
    pub fn new(field: impl Into<String>, problem: impl Into<String>, fix: impl Into<String>) -> Self {
        Error {
            file: None,
            field: field.into(),
            problem: problem.into(),
            fix: fix.into(),
        }
    }

    /// Attach the file the error belongs to (keeps an already attached one).
    pub fn in_file(mut self, file: impl AsRef<Path>) -> Self {
        if self.file.is_none() {
            self.file = Some(file.as_ref().to_path_buf());
        }
        self
    }

    /// `file` could not be read as the `what` (e.g. "URDF file"); `fix`
    /// says what to pass instead. A relative path that does not exist is
    /// read from the working directory, which the message names: a stranger
    /// running from another directory sees why a shipped path is missing.
    pub fn unreadable(file: impl AsRef<Path>, what: &str, err: &std::io::Error, fix: &str) -> Self {
        let file = file.as_ref();
        // The file exists but is not UTF-8 text (`read_input_text`): UTF-16,
        // as some Windows editors save, or a binary file given in its place.
        let not_text;
        let fix = if err.kind() == std::io::ErrorKind::InvalidData {
            // The conversion to suggest is the one from what the bytes look
            // like: UTF-16 (a byte-order mark or NUL bytes), or else a
            // legacy 8-bit encoding (a byte above 0x7F that is not UTF-8,
            // as Latin-1 writes `§` or `é`).
            let from = if err.to_string().contains("UTF-16") {
                "UTF-16"
            } else {
                "ISO-8859-1"
            };
            not_text = format!(
                "save it as UTF-8 text (e.g. `iconv -f {from} -t UTF-8 in > out`, with -f the encoding it was written in), or pass the {what} rather than a binary file"
            );
            &not_text
        } else {
            fix
        };
        let note = working_directory_note(file, err);
        let (problem, fix) = if !note.is_empty() {
            (
                format!("cannot read it: {err}{note}"),
                format!(
                    "{fix}; relative paths, on the command line and in scenario files, are read from the working directory, so run from the one they are relative to (the project's root for the shipped scenarios, robots and sweeps) or give absolute paths"
                ),
            )
        } else {
            (format!("cannot read it: {err}"), fix.to_string())
        };
        Error::new(what, problem, fix).in_file(file)
    }

    /// An I/O failure on `file` while doing `what`.
    pub fn io(file: impl AsRef<Path>, what: &str, err: std::io::Error) -> Self {
        use std::io::ErrorKind as K;
        let fix = match err.kind() {
            K::StorageFull | K::QuotaExceeded => {
                "free space on that device, or write elsewhere (--out); the files being written were removed and nothing they would have replaced was touched (a run's outputs move into place all together or not at all)"
            }
            K::PermissionDenied | K::ReadOnlyFilesystem => {
                "make the path writable, or write elsewhere (--out)"
            }
            K::IsADirectory => {
                "a directory stands where this file goes: remove or rename it, or write elsewhere (--out)"
            }
            K::NotFound => "check that the path exists",
            _ => "check that the path exists and is readable/writable",
        };
        Error::new(what, err.to_string(), fix).in_file(file)
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(file) = &self.file {
            write!(f, "{}: ", file.display())?;
        }
        write!(f, "{}: {}", self.field, self.problem)?;
        if !self.fix.is_empty() {
            write!(f, "\n  fix: {}", self.fix)?;
        }
        Ok(())
    }
}

impl std::error::Error for Error {}

/// Largest text input read (URDF, scenario, sweep spec): no such file comes
/// near it, and a read of /dev/zero or a runaway pipe stops here instead of
/// filling the memory.
pub const MAX_TEXT_INPUT_BYTES: u64 = 64 << 20;

/// Largest mesh file read (STL): 256 MiB, about five million triangles.
pub const MAX_MESH_BYTES: u64 = 256 << 20;

/// The bytes of the input file `path`, at most `limit` of them: a longer
/// one is an error (of kind `FileTooLarge`) that says so, not an endless
/// read (a device such as /dev/zero never ends). Pipes and process
/// substitutions are read like files.
pub fn read_input(path: &Path, limit: u64) -> std::io::Result<Vec<u8>> {
    use std::io::Read;
    let mut bytes = Vec::new();
    std::fs::File::open(path)?
        .take(limit + 1)
        .read_to_end(&mut bytes)?;
    if bytes.len() as u64 > limit {
        return Err(std::io::Error::new(
            std::io::ErrorKind::FileTooLarge,
            format!(
                "it is longer than {} MiB, more than any such input (a device such as /dev/zero never ends)",
                limit >> 20
            ),
        ));
    }
    Ok(bytes)
}

/// [`read_input`] as UTF-8 text, at most [`MAX_TEXT_INPUT_BYTES`]. Bytes
/// that are not UTF-8, or a NUL (valid UTF-8, but in no text input: UTF-16
/// without a byte-order mark has one in every ASCII character), are an
/// error of kind `InvalidData` that says what the file looks like.
pub fn read_input_text(path: &Path) -> std::io::Result<String> {
    let bytes = read_input(path, MAX_TEXT_INPUT_BYTES)?;
    let not_text = |what: String| std::io::Error::new(std::io::ErrorKind::InvalidData, what);
    // UTF-16's byte-order marks: FF FE (little-endian), FE FF (big-endian).
    if bytes.starts_with(&[0xFF, 0xFE]) || bytes.starts_with(&[0xFE, 0xFF]) {
        return Err(not_text(
            "it is UTF-16 text (it begins with a UTF-16 byte-order mark), not UTF-8".to_string(),
        ));
    }
    if let Some(at) = bytes.iter().position(|&b| b == 0) {
        return Err(not_text(format!(
            "it is not UTF-8 text: byte {at} is NUL, as in UTF-16 text or a binary file"
        )));
    }
    String::from_utf8(bytes).map_err(|e| {
        not_text(format!(
            "it is not UTF-8 text: byte {} is not UTF-8",
            e.utf8_error().valid_up_to()
        ))
    })
}

/// "1 joint", "2 joints": a count with its noun, for messages.
pub fn count(n: usize, noun: &str) -> String {
    if n == 1 {
        format!("1 {noun}")
    } else {
        format!("{n} {noun}s")
    }
}

/// Refuse a TOML text with nothing in it but blank lines and comments, as
/// `what` with `fix`: serde would otherwise name its first required key as
/// missing, which reads as if the rest of the file were there.
pub fn refuse_empty_toml(text: &str, what: &str, fix: &str) -> Result<()> {
    let blank = |l: &str| l.trim().is_empty() || l.trim_start().starts_with('#');
    if text.lines().all(blank) {
        return Err(Error::new(
            what,
            "the file is empty (nothing but blank lines and comments)",
            fix,
        ));
    }
    Ok(())
}

/// The name in `names` nearest to `word`, if it is within 2 edits (a typo:
/// `lowr` → `lower`, `axsi` → `axis`, `inital` → `initial`), first on a tie:
/// the "did you mean" of a URDF element's or a scenario key's error.
pub(crate) fn suggestion<'a>(word: &str, names: &[&'a str]) -> Option<&'a str> {
    names
        .iter()
        .map(|n| (edit_distance(word, n), *n))
        .filter(|(d, _)| *d <= 2)
        .min_by_key(|(d, _)| *d)
        .map(|(_, n)| n)
}

/// The optimal-string-alignment distance between `a` (case folded) and `b`:
/// insertions, deletions, substitutions and swaps of two adjacent
/// characters cost 1 each (`ryp` → `rpy` is one swap, not two
/// substitutions), by the dynamic programme d[i][j] = min(d[i−1][j] + 1,
/// d[i][j−1] + 1, d[i−1][j−1] + [a_i ≠ b_j], d[i−2][j−2] + 1 for a swap).
fn edit_distance(a: &str, b: &str) -> usize {
    let a: Vec<char> = a.to_lowercase().chars().collect();
    let b: Vec<char> = b.chars().collect();
    // d[i][j]: the distance between a's first i and b's first j characters.
    let mut d: Vec<Vec<usize>> = (0..=a.len())
        .map(|i| {
            (0..=b.len())
                .map(|j| {
                    if i == 0 {
                        j
                    } else if j == 0 {
                        i
                    } else {
                        0
                    }
                })
                .collect()
        })
        .collect();
    for i in 1..=a.len() {
        for j in 1..=b.len() {
            let mut v = (d[i - 1][j] + 1)
                .min(d[i][j - 1] + 1)
                .min(d[i - 1][j - 1] + usize::from(a[i - 1] != b[j - 1]));
            if i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1] {
                v = v.min(d[i - 2][j - 2] + 1);
            }
            d[i][j] = v;
        }
    }
    d[a.len()][b.len()]
}

#[cfg(test)]
mod tests {
    use super::edit_distance;

    #[test]
    fn edit_distance_counts_single_character_edits() {
        assert_eq!(edit_distance("lowr", "lower"), 1);
        assert_eq!(edit_distance("axsi", "axis"), 1);
        assert_eq!(edit_distance("ryp", "rpy"), 1);
        assert_eq!(edit_distance("xpy", "xyz"), 2);
        assert_eq!(edit_distance("rpy", "rpy"), 0);
        assert_eq!(edit_distance("", "xyz"), 3);
        assert_eq!(edit_distance("Upper", "upper"), 0);
    }
}
