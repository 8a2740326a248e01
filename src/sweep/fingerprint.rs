//! What a case's result depends on besides its own seed and drawn inputs:
//! the effective base scenario (the base scenario's TOML with `[set]`
//! applied, [`SweepSpec::base`](super::SweepSpec)) and the bytes of the URDF
//! files the cases can name. Each CSV row carries a 64-bit fingerprint of
//! each (`scenario_hash`, `urdf_hash`), so a CSV says by itself what it was
//! run from: `--resume` and `--merge` refuse rows of another base scenario,
//! `[set]` or URDF, which the row's seed and inputs alone cannot show.
//!
//! The hash is FNV-1a (64-bit) over a canonical serialization written here:
//! every value tagged with its TOML type, table keys sorted (whatever order
//! the `toml` crate keeps them in), strings length-prefixed, floats by their
//! bits. It depends only on the values, never on the TOML text's layout,
//! comments or key order, nor on the `toml` crate's formatting.
//! Not in it: the number of cases, the spec's name, description and output
//! (a sweep extended by raising `cases` and resuming keeps its rows).

use super::tpath::TomlPath;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use toml::{Table, Value};

/// The two fingerprints of a sweep, as written in its CSV's rows.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Fingerprint {
    /// Of the effective base scenario (base TOML with `[set]` applied).
    pub scenario: u64,
    /// Of the URDF files the cases can name (paths and bytes).
    pub urdf: u64,
    /// Those URDF files, in path order (for messages).
    pub urdf_files: Vec<PathBuf>,
}

impl Fingerprint {
    /// The fingerprint of a sweep's effective base scenario and of the URDF
    /// files its cases can name ([`urdfs`]).
    pub fn of(base: &Table, inputs: &[(Vec<TomlPath>, Vec<Value>)]) -> Fingerprint {
        let files = urdfs(base, inputs);
        Fingerprint {
            scenario: scenario_hash(base),
            urdf: urdf_hash(&files),
            urdf_files: files.into_iter().collect(),
        }
    }
}

/// The fingerprint as a CSV cell: 16 lower-case hex digits.
pub fn hex(h: u64) -> String {
    format!("{h:016x}")
}

/// FNV-1a, 64-bit (Fowler–Noll–Vo): a fixed, documented function, so a
/// fingerprint written on one machine is recomputed bit for bit on another.
struct Fnv1a(u64);

impl Fnv1a {
    const OFFSET: u64 = 0xcbf2_9ce4_8422_2325;
    const PRIME: u64 = 0x0000_0100_0000_01b3;

    fn new() -> Self {
        Fnv1a(Self::OFFSET)
    }

    fn bytes(&mut self, b: &[u8]) {
        for &x in b {
            self.0 ^= u64::from(x);
            self.0 = self.0.wrapping_mul(Self::PRIME);
        }
    }

    /// Length-prefixed, so that concatenations cannot collide ("ab"+"c" ≠ "a"+"bc").
    fn chunk(&mut self, b: &[u8]) {
        self.bytes(&(b.len() as u64).to_le_bytes());
        self.bytes(b);
    }

    fn value(&mut self, v: &Value) {
        match v {
            Value::String(s) => {
                self.bytes(b"s");
                self.chunk(s.as_bytes());
            }
            Value::Integer(i) => {
                self.bytes(b"i");
                self.bytes(&i.to_le_bytes());
            }
            Value::Float(x) => {
                self.bytes(b"f");
                self.bytes(&x.to_bits().to_le_bytes());
            }
            Value::Boolean(b) => self.bytes(if *b { b"T" } else { b"F" }),
            Value::Datetime(d) => {
                self.bytes(b"d");
                self.chunk(d.to_string().as_bytes());
            }
            Value::Array(a) => {
                self.bytes(b"a");
                self.bytes(&(a.len() as u64).to_le_bytes());
                for x in a {
                    self.value(x);
                }
            }
            Value::Table(t) => self.table(t),
        }
    }

    fn table(&mut self, t: &Table) {
        let mut keys: Vec<&String> = t.keys().collect();
        keys.sort();
        self.bytes(b"t");
        self.bytes(&(keys.len() as u64).to_le_bytes());
        for k in keys {
            self.chunk(k.as_bytes());
            self.value(&t[k]);
        }
    }
}

/// The fingerprint of an effective scenario TOML tree.
pub fn scenario_hash(base: &Table) -> u64 {
    let mut h = Fnv1a::new();
    h.table(base);
    h.0
}

/// The fingerprint of the URDF files at `paths` (relative to the working
/// directory, as the runs read them): each path and its bytes, in path
/// order. An unreadable file enters as such (its cases fail with the read
/// error), so a file that appears or changes later changes the fingerprint.
pub fn urdf_hash(paths: &BTreeSet<PathBuf>) -> u64 {
    let mut h = Fnv1a::new();
    for p in paths {
        h.chunk(p.as_os_str().as_encoded_bytes());
        match crate::error::read_input(p, crate::error::MAX_TEXT_INPUT_BYTES) {
            Ok(bytes) => {
                h.bytes(b"+");
                h.chunk(&bytes);
            }
            Err(e) => {
                h.bytes(b"-");
                h.chunk(format!("{:?}", e.kind()).as_bytes());
            }
        }
    }
    h.0
}

/// The URDF files a scenario tree names: `plant.urdf` and `model.urdf`.
pub(super) fn named_urdfs(t: &Table, into: &mut BTreeSet<PathBuf>) {
    for table in ["plant", "model"] {
        if let Some(Value::String(p)) = t.get(table).and_then(|v| v.get("urdf")) {
            into.insert(Path::new(p).to_path_buf());
        }
    }
}

/// The URDF files the cases of a sweep can name: the base's, and those a
/// swept input's choices put there (e.g. `choices` for `plant.urdf`, or for
/// a whole `plant` table). Drawn numbers (uniform, normal) name no file.
pub fn urdfs(base: &Table, inputs: &[(Vec<TomlPath>, Vec<Value>)]) -> BTreeSet<PathBuf> {
    let mut files = BTreeSet::new();
    named_urdfs(base, &mut files);
    for (paths, choices) in inputs {
        for v in choices {
            let mut t = base.clone();
            if paths.iter().all(|p| p.set(&mut t, v.clone()).is_ok()) {
                named_urdfs(&t, &mut files);
            }
        }
    }
    files
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The published FNV-1a 64 test vectors (Fowler, Noll, Vo).
    #[test]
    fn fnv1a_matches_the_reference_vectors() {
        for (input, want) in [
            ("", 0xcbf2_9ce4_8422_2325_u64),
            ("a", 0xaf63_dc4c_8601_ec8c),
            ("foobar", 0x8594_4171_f739_67e8),
        ] {
            let mut h = Fnv1a::new();
            h.bytes(input.as_bytes());
            assert_eq!(h.0, want, "{input:?}");
        }
    }

    /// Equal trees hash equal whatever their text's key order and layout;
    /// any changed value, key or type changes the hash.
    #[test]
    fn the_scenario_hash_depends_on_the_values_only() {
        let a: Table = "duration = 2.5\n[plant]\nurdf = \"r.urdf\"\ndt = 0.001\n"
            .parse()
            .unwrap();
        let b: Table = "plant = { dt = 1e-3, urdf = \"r.urdf\" } # the same values\nduration = 2.5\n"
            .parse()
            .unwrap();
        assert_eq!(scenario_hash(&a), scenario_hash(&b));
        let h = scenario_hash(&a);
        for changed in [
            "duration = 2.5000000000000004\n[plant]\nurdf = \"r.urdf\"\ndt = 0.001\n",
            "duration = 2.5\n[plant]\nurdf = \"s.urdf\"\ndt = 0.001\n",
            "duration = 2.5\n[plant]\nurdf = \"r.urdf\"\ndt = 0.001\nkind = \"analytic\"\n",
            "duration = 2.5\n[plant]\nurdf = \"r.urdf\"\nDT = 0.001\n",
            "duration = \"2.5\"\n[plant]\nurdf = \"r.urdf\"\ndt = 0.001\n",
        ] {
            assert_ne!(scenario_hash(&changed.parse().unwrap()), h, "{changed}");
        }
    }
}
