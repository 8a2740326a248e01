//! Dotted paths into a scenario's TOML tree — `model.scale.mass`,
//! `initial.task_offset[0]`, `disturbances[0].amplitude` — and setting a
//! value at one, so a sweep can vary any scenario field without knowing the
//! [`Scenario`](crate::scenario::Scenario) struct.
//!
//! Rules, chosen so a typo cannot pass silently:
//! * A missing **table** on the way (or a missing last key) is created:
//!   `model.scale.mass` works on a scenario without `[model.scale]`, and
//!   `controller.boundary_layer` on one without that option. What is created
//!   is then read by the scenario's own schema, which rejects unknown keys,
//!   so `model.scale.mas` is refused when the spec is loaded.
//! * **Arrays are never created or grown**: `[k]` must name an existing
//!   element (`disturbances[0]` needs a first disturbance in the scenario or
//!   in the spec's `[set]`).
//! * A value replacing an existing one must have its TOML type (integers and
//!   floats count as one numeric type); the scenario's schema then checks the
//!   field's own type (e.g. an integer count given a float).

use toml::{Table, Value};

/// One step of a path.
#[derive(Debug, Clone, PartialEq, Eq)]
enum Step {
    Key(String),
    Index(usize),
}

/// A parsed dotted path.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TomlPath {
    text: String,
    steps: Vec<Step>,
}

impl std::fmt::Display for TomlPath {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.text)
    }
}

/// The TOML type of a value, for messages.
pub fn type_name(v: &Value) -> &'static str {
    match v {
        Value::String(_) => "a string",
        Value::Integer(_) => "an integer",
        Value::Float(_) => "a float",
        Value::Boolean(_) => "a boolean",
        Value::Datetime(_) => "a datetime",
        Value::Array(_) => "an array",
        Value::Table(_) => "a table",
    }
}

fn same_kind(a: &Value, b: &Value) -> bool {
    let numeric = |v: &Value| matches!(v, Value::Integer(_) | Value::Float(_));
    std::mem::discriminant(a) == std::mem::discriminant(b) || (numeric(a) && numeric(b))
}

impl TomlPath {
    /// Parse `key(.key | [index])*`; keys are TOML bare keys (A–Z, a–z, 0–9, `_`, `-`).
    pub fn parse(text: &str) -> Result<TomlPath, String> {
        let mut steps = Vec::new();
        let b = text.as_bytes();
        let mut i = 0;
        let bare = |c: u8| c.is_ascii_alphanumeric() || c == b'_' || c == b'-';
        loop {
            // A key.
            let start = i;
            while i < b.len() && bare(b[i]) {
                i += 1;
            }
            if i == start {
                return Err(if i < b.len() {
                    format!("unexpected '{}' at character {}", b[i] as char, i + 1)
                } else {
                    "a key is missing (the path is empty or ends with '.')".into()
                });
            }
            steps.push(Step::Key(text[start..i].to_string()));
            // Any number of [index].
            while i < b.len() && b[i] == b'[' {
                let close = text[i..]
                    .find(']')
                    .map(|k| k + i)
                    .ok_or_else(|| format!("'[' at character {} is not closed", i + 1))?;
                let idx = &text[i + 1..close];
                let k: usize = idx
                    .parse()
                    .map_err(|_| format!("\"[{idx}]\" is not an array index (a number ≥ 0)"))?;
                steps.push(Step::Index(k));
                i = close + 1;
            }
            match b.get(i) {
                None => break,
                Some(b'.') => i += 1,
                Some(&c) => return Err(format!("unexpected '{}' at character {}", c as char, i + 1)),
            }
        }
        Ok(TomlPath {
            text: text.to_string(),
            steps,
        })
    }

    /// The path as written.
    pub fn as_str(&self) -> &str {
        &self.text
    }

    /// True when one path is the other or lies inside it
    /// (`model.scale` and `model.scale.mass`): setting both, the later
    /// overwrites (part of) the earlier's value.
    pub fn overlaps(&self, other: &TomlPath) -> bool {
        let n = self.steps.len().min(other.steps.len());
        self.steps[..n] == other.steps[..n]
    }

    /// The first key (e.g. `seed` for the path `seed`).
    pub fn first_key(&self) -> &str {
        match &self.steps[0] {
            Step::Key(k) => k,
            Step::Index(_) => unreachable!("a path starts with a key"),
        }
    }

    /// Set `value` at this path in `root` (see the module rules).
    pub fn set(&self, root: &mut Table, value: Value) -> Result<(), String> {
        let mut here = PlaceMut::Table(root);
        let last = self.steps.len() - 1;
        for (k, step) in self.steps.iter().enumerate() {
            let so_far = self.prefix(k + 1);
            let next_is_index = matches!(self.steps.get(k + 1), Some(Step::Index(_)));
            let slot: &mut Value = match (here, step) {
                (PlaceMut::Table(t), Step::Key(key)) => {
                    if k == last {
                        return match t.get_mut(key) {
                            Some(old) => replace(old, value, &so_far),
                            None => {
                                t.insert(key.clone(), value);
                                Ok(())
                            }
                        };
                    }
                    if !t.contains_key(key) {
                        if next_is_index {
                            return Err(format!(
                                "{so_far} is not in the scenario, and arrays are not created: add it to the scenario or to the spec's [set]"
                            ));
                        }
                        t.insert(key.clone(), Value::Table(Table::new()));
                    }
                    t.get_mut(key).expect("present")
                }
                (PlaceMut::Array(a), Step::Index(i)) => {
                    let len = a.len();
                    let Some(slot) = a.get_mut(*i) else {
                        return Err(format!(
                            "{so_far}: index {i} is out of range ({} has {len} element{})",
                            self.prefix(k),
                            if len == 1 { "" } else { "s" }
                        ));
                    };
                    if k == last {
                        return replace(slot, value, &so_far);
                    }
                    slot
                }
                (PlaceMut::Other(v), Step::Key(_)) => {
                    return Err(format!("{} is {}, not a table", self.prefix(k), type_name(v)));
                }
                (PlaceMut::Other(v), Step::Index(_)) => {
                    return Err(format!("{} is {}, not an array", self.prefix(k), type_name(v)));
                }
                (PlaceMut::Table(_), Step::Index(_)) => {
                    return Err(format!("{} is a table, not an array", self.prefix(k)));
                }
                (PlaceMut::Array(_), Step::Key(_)) => {
                    return Err(format!("{} is an array, not a table", self.prefix(k)));
                }
            };
            here = match slot {
                Value::Table(t) => PlaceMut::Table(t),
                Value::Array(a) => PlaceMut::Array(a),
                other => PlaceMut::Other(other),
            };
        }
        unreachable!("the last step returns")
    }

    /// The text of the first `n` steps.
    fn prefix(&self, n: usize) -> String {
        let mut s = String::new();
        for st in &self.steps[..n] {
            match st {
                Step::Key(k) => {
                    if !s.is_empty() {
                        s.push('.');
                    }
                    s.push_str(k);
                }
                Step::Index(i) => s.push_str(&format!("[{i}]")),
            }
        }
        s
    }
}

/// Where the walk is.
enum PlaceMut<'a> {
    Table(&'a mut Table),
    Array(&'a mut Vec<Value>),
    Other(&'a mut Value),
}

fn replace(old: &mut Value, value: Value, path: &str) -> Result<(), String> {
    if !same_kind(old, &value) {
        return Err(format!(
            "{path} holds {} in the scenario; {} cannot replace it",
            type_name(old),
            type_name(&value)
        ));
    }
    *old = value;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_overlap_when_one_is_inside_the_other() {
        let p = |t: &str| TomlPath::parse(t).unwrap();
        assert!(p("model.scale.mass").overlaps(&p("model.scale.mass")));
        assert!(p("model.scale").overlaps(&p("model.scale.mass")));
        assert!(p("initial.task_offset[0]").overlaps(&p("initial.task_offset")));
        assert!(!p("model.scale.mass").overlaps(&p("model.scale.inertia")));
        assert!(!p("initial.task_offset[0]").overlaps(&p("initial.task_offset[1]")));
        assert!(!p("model.scale.mass").overlaps(&p("model.scale.mass_x")));
    }

    fn table(s: &str) -> Table {
        s.parse().unwrap()
    }

    #[test]
    fn parses_keys_and_indices() {
        let p = TomlPath::parse("disturbances[0].amplitude").unwrap();
        assert_eq!(
            p.steps,
            [
                Step::Key("disturbances".into()),
                Step::Index(0),
                Step::Key("amplitude".into())
            ]
        );
        assert_eq!(p.prefix(2), "disturbances[0]");
        assert!(TomlPath::parse("a[1][2].b-c_d").is_ok());
        for bad in [
            "", "a.", ".a", "a..b", "a[", "a[x]", "a[-1]", "a b", "a]", "[0]", "a[0]b",
        ] {
            assert!(TomlPath::parse(bad).is_err(), "{bad:?} accepted");
        }
    }

    #[test]
    fn sets_existing_and_creates_tables() {
        let mut t =
            table("duration = 6\n[initial]\ntask_offset = [0.03, -0.02]\n[[d]]\nkind = \"x\"\na = 1.0\n");
        TomlPath::parse("duration")
            .unwrap()
            .set(&mut t, Value::Float(2.5))
            .unwrap();
        TomlPath::parse("initial.task_offset[1]")
            .unwrap()
            .set(&mut t, Value::Float(0.5))
            .unwrap();
        TomlPath::parse("d[0].a")
            .unwrap()
            .set(&mut t, Value::Float(3.0))
            .unwrap();
        TomlPath::parse("model.scale.mass")
            .unwrap()
            .set(&mut t, Value::Float(1.1))
            .unwrap();
        let want = table(
            "duration = 2.5\n[initial]\ntask_offset = [0.03, 0.5]\n[[d]]\nkind = \"x\"\na = 3.0\n[model.scale]\nmass = 1.1\n",
        );
        assert_eq!(t, want);
    }

    #[test]
    fn refuses_what_it_must_not_create_or_retype() {
        let mut t = table("duration = 6\nname = \"n\"\n[initial]\ntask_offset = [0.03, -0.02]\n");
        let err = |p: &str, v: Value, t: &mut Table| TomlPath::parse(p).unwrap().set(t, v).unwrap_err();
        assert!(err("initial.task_offset[2]", Value::Float(1.0), &mut t).contains("out of range"));
        assert!(
            err("disturbances[0].amplitude", Value::Float(1.0), &mut t).contains("arrays are not created")
        );
        assert!(err("duration.x", Value::Float(1.0), &mut t).contains("not a table"));
        assert!(err("initial[0]", Value::Float(1.0), &mut t).contains("not an array"));
        assert!(err("initial.task_offset.x", Value::Float(1.0), &mut t).contains("an array, not a table"));
        let e = err("name", Value::Float(1.0), &mut t);
        assert!(
            e.contains("holds a string") && e.contains("a float cannot"),
            "{e}"
        );
        // Integers and floats are one numeric type here (the schema decides further).
        TomlPath::parse("duration")
            .unwrap()
            .set(&mut t, Value::Integer(3))
            .unwrap();
    }
}
