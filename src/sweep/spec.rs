//! The sweep SPEC file (TOML, unknown keys rejected): the base scenario, fixed
//! overrides, the swept inputs with their distributions, the number of cases
//! and the seed, and an optional `[bisect]` search. The format is documented
//! in docs/sweep.md.
//!
//! Every value a spec gives to the scenario is checked against the scenario's
//! own schema when the spec is loaded, so a misspelt path or a value of the
//! wrong type is refused before any case runs.

use super::criterion::Criterion;
use super::fingerprint::{self, Fingerprint};
use super::outcome::metric_columns;
use super::tpath::{TomlPath, type_name};
use crate::error::{Error, Result};
use crate::rng::Rng;
use crate::scenario::Scenario;
use serde::Deserialize;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use toml::{Table, Value};

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SpecFile {
    #[serde(default)]
    name: Option<String>,
    #[serde(default)]
    description: String,
    scenario: PathBuf,
    #[serde(default)]
    cases: Option<u64>,
    #[serde(default)]
    seed: u64,
    #[serde(default)]
    output: Option<PathBuf>,
    #[serde(default)]
    set: Table,
    #[serde(default)]
    inputs: Vec<InputFile>,
    #[serde(default)]
    bisect: Option<BisectFile>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct InputFile {
    #[serde(default)]
    path: Option<String>,
    #[serde(default)]
    paths: Option<Vec<String>>,
    #[serde(default)]
    name: Option<String>,
    /// Two numbers; a list, so that another length is a named error.
    #[serde(default)]
    uniform: Option<Vec<f64>>,
    #[serde(default)]
    normal: Option<NormalFile>,
    #[serde(default)]
    choices: Option<Vec<Value>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct NormalFile {
    mean: f64,
    sd: f64,
    /// Two numbers; a list, so that another length is a named error.
    #[serde(default)]
    clamp: Option<Vec<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct BisectFile {
    #[serde(default)]
    path: Option<String>,
    #[serde(default)]
    paths: Option<Vec<String>>,
    #[serde(default)]
    name: Option<String>,
    /// Two numbers; a list, so that another length is a named error.
    interval: Vec<f64>,
    criterion: String,
    tolerance: f64,
}

/// How one input is drawn.
#[derive(Debug, Clone, PartialEq)]
pub enum Distribution {
    /// Uniform in \[lo, hi).
    Uniform {
        /// Lower end, included.
        lo: f64,
        /// Upper end, excluded.
        hi: f64,
    },
    /// mean + sd·z, z standard normal, then clamped to [lo, hi] if given.
    Normal {
        /// Mean of the normal draw (the input's unit).
        mean: f64,
        /// Standard deviation of the normal draw (the input's unit), ≥ 0.
        sd: f64,
        /// Optional `[lo, hi]` the draw is clamped to.
        clamp: Option<(f64, f64)>,
    },
    /// One of the values, each with probability 1/k.
    Choices(Vec<Value>),
}

impl Distribution {
    /// One draw from `rng`.
    pub fn sample(&self, rng: &mut Rng) -> Value {
        match self {
            Distribution::Uniform { lo, hi } => Value::Float(rng.range(*lo, *hi)),
            Distribution::Normal { mean, sd, clamp } => {
                let v = mean + sd * rng.normal();
                Value::Float(match clamp {
                    Some((lo, hi)) => v.clamp(*lo, *hi),
                    None => v,
                })
            }
            Distribution::Choices(c) => {
                let k = ((rng.uniform() * c.len() as f64) as usize).min(c.len() - 1);
                c[k].clone()
            }
        }
    }

    /// Values that stand for the distribution when the spec is checked: the
    /// extremes a draw can take — a uniform's two ends, a clamped normal's
    /// clamp (clamping lands draws on it), every choice — or, for a normal
    /// without a clamp (unbounded), its mean.
    fn representatives(&self) -> Vec<Value> {
        match self {
            Distribution::Uniform { lo, hi } => vec![Value::Float(*lo), Value::Float(*hi)],
            Distribution::Normal { mean, clamp, .. } => match clamp {
                Some((lo, hi)) => vec![Value::Float(*lo), Value::Float(*hi)],
                None => vec![Value::Float(*mean)],
            },
            Distribution::Choices(c) => c.clone(),
        }
    }

    /// For a distribution over an interval, a value strictly inside it and
    /// away from round numbers (its golden-section point): a field the
    /// scenario accepts only at some values (a duration must be a whole
    /// number of periods) passes at a uniform's two ends while almost every
    /// draw between them is refused. A normal without a clamp has no
    /// interval: a value its tail reaches that the scenario refuses fails
    /// that case alone (docs/sweep.md), so it is not tried.
    fn interior(&self) -> Option<f64> {
        match *self {
            Distribution::Uniform { lo, hi } if hi > lo => Some(golden_point(lo, hi)),
            Distribution::Normal {
                mean,
                sd,
                clamp: Some((lo, hi)),
            } if sd > 0.0 && hi > lo => Some((mean + GOLDEN_SECTION * sd).clamp(lo, hi)),
            _ => None,
        }
    }
}

/// (√5 − 1)/2: the fraction of an interval at which [`Distribution::interior`]
/// and the bisection's check try a value that no round number is near.
const GOLDEN_SECTION: f64 = 0.618_033_988_749_894_9;

/// The point a [`GOLDEN_SECTION`] of the way from `a` to `b`.
fn golden_point(a: f64, b: f64) -> f64 {
    a + GOLDEN_SECTION * (b - a)
}

/// The error of a value strictly inside the interval of `field` (an input
/// or the bisection) that the scenario refuses although both ends passed;
/// an error that is not the value's own (a `[set]` refused) is left as it is.
fn refused_inside(field: &str) -> impl Fn(Error) -> Error + '_ {
    move |mut e| {
        if e.field.starts_with(field) {
            e.fix = "the scenario accepts the interval's ends but not this value between them: the field takes only some values (a duration, whole numbers of plant.dt steps); give the values to try as choices = [ … ]".into();
        }
        e
    }
}

/// One swept input: a column of the CSV, the value written at every path.
#[derive(Debug, Clone)]
pub struct Input {
    /// The CSV column (default: the path, or the paths joined by `+`).
    pub name: String,
    /// Where the value goes (the same value at each: e.g. mass and inertia scale together).
    pub paths: Vec<TomlPath>,
    /// How the input's value is drawn for each case.
    pub distribution: Distribution,
}

/// The `[bisect]` search for a failure boundary.
#[derive(Debug, Clone)]
pub struct BisectSpec {
    /// The name of the bisected value in the report (default: its path or paths).
    pub name: String,
    /// Where the value goes in the scenario (the same value at each path).
    pub paths: Vec<TomlPath>,
    /// The criterion holds at `start` and fails at `end` (either may be the larger).
    pub start: f64,
    /// The other end of the interval, where the criterion fails.
    pub end: f64,
    /// What "holds" means for a run ([`Criterion`]).
    pub criterion: Criterion,
    /// Stop when the bracket of the boundary is this narrow (the value's unit).
    pub tolerance: f64,
}

/// A loaded and checked spec.
#[derive(Debug, Clone)]
pub struct SweepSpec {
    /// The spec file (for messages).
    pub file: PathBuf,
    /// Name of the sweep, for reports and the default CSV path.
    pub name: String,
    /// Free text: what the sweep asks.
    pub description: String,
    /// The base scenario file.
    pub scenario_file: PathBuf,
    /// The base scenario's TOML with `[set]` applied.
    pub base: Table,
    /// Number of cases (absent: a bisection-only spec).
    pub cases: Option<u64>,
    /// The sweep seed: case i draws from `Rng::derived(seed, i)`.
    pub seed: u64,
    /// The CSV (default `out/sweep/<name>.csv`).
    pub output: PathBuf,
    /// The swept inputs, in spec order (the order of the draws and the columns).
    pub inputs: Vec<Input>,
    /// The `[bisect]` search, if the spec has one.
    pub bisect: Option<BisectSpec>,
    /// What every case's result depends on besides its seed and inputs:
    /// `base` and the URDFs the cases can name (see [`fingerprint`]).
    pub fingerprint: Fingerprint,
}

/// The columns before the inputs, and the reserved names: the case's
/// number and seed, and the fingerprints of what it was run from.
pub const INDEX_COLUMNS: [&str; 4] = ["index", "scenario_seed", "scenario_hash", "urdf_hash"];
/// The columns after the metrics.
pub const STATUS_COLUMNS: [&str; 2] = ["status", "reason"];

/// One case: its index, its scenario seed and its input values (in spec order).
#[derive(Debug, Clone, PartialEq)]
pub struct Case {
    /// Case number, 0-based; its random stream is `Rng::derived(seed, index)`.
    pub index: u64,
    /// The seed the case's scenario runs with (its stream's first draw).
    pub scenario_seed: u64,
    /// The case's input values, in spec order.
    pub values: Vec<Value>,
}

/// A CSV cell for an input value: numbers in Rust's shortest round-trip form,
/// strings as they are, anything else as inline TOML.
pub fn cell(v: &Value) -> String {
    match v {
        Value::Float(x) => x.to_string(),
        Value::Integer(i) => i.to_string(),
        Value::String(s) => s.clone(),
        Value::Boolean(b) => b.to_string(),
        other => other.to_string(),
    }
}

/// Read a scenario from its TOML tree and check it.
pub fn scenario_from(table: &Table) -> Result<Scenario> {
    let sc: Scenario = Value::Table(table.clone())
        .try_into()
        .map_err(|e: toml::de::Error| {
            Error::new(
                "scenario",
                e.message().to_string(),
                "fix the key or value (the scenario's fields are listed in src/scenario.rs)",
            )
        })?;
    sc.validate()?;
    Ok(sc)
}

/// Read the scenario's structure only (types and keys; values unchecked).
fn schema_check(table: &Table) -> std::result::Result<(), String> {
    Value::Table(table.clone())
        .try_into::<Scenario>()
        .map(|_| ())
        .map_err(|e| e.message().to_string())
}

impl SweepSpec {
    /// The unit of max |τ| in this sweep's summary: its robot's
    /// (`report::torque_unit`: "N·m", or "N·m | N" with a prismatic
    /// joint), or "N·m | N" where the cases' robot may vary (an input sets
    /// plant.urdf) or cannot be read here.
    pub fn torque_unit(&self) -> &'static str {
        let varies = self
            .inputs
            .iter()
            .flat_map(|i| &i.paths)
            .any(|p| p.to_string().starts_with("plant.urdf"));
        let robot = scenario_from(&self.base)
            .ok()
            .filter(|_| !varies)
            .and_then(|sc| crate::model::Model::from_urdf(&sc.plant.urdf, sc.plant.tool.as_deref()).ok());
        robot.map_or("N·m | N", |m| crate::report::torque_unit(&m))
    }

    /// Read and check a spec file.
    pub fn load(path: &Path) -> Result<SweepSpec> {
        let text = crate::error::read_input_text(path).map_err(|e| {
            Error::unreadable(
                path,
                "sweep spec",
                &e,
                "pass an existing TOML file, e.g. sweeps/default_mass.toml",
            )
        })?;
        SweepSpec::parse(&text, path).map_err(|e| e.in_file(path))
    }

    /// Parse and check spec TOML; `file` names it (default name, messages).
    pub fn parse(text: &str, file: &Path) -> Result<SweepSpec> {
        crate::error::refuse_empty_toml(
            text,
            "sweep spec",
            "start from a copy of sweeps/default_mass.toml; the format is in docs/sweep.md",
        )?;
        let f: SpecFile = toml::from_str(text).map_err(|e| {
            let at = e
                .span()
                .map(|r| {
                    format!(
                        "line {}",
                        text[..r.start.min(text.len())].matches('\n').count() + 1
                    )
                })
                .unwrap_or_else(|| "sweep spec".into());
            Error::new(
                at,
                e.message().to_string(),
                "fix the key or value; the spec format is in docs/sweep.md",
            )
        })?;
        let name = match f.name {
            Some(n) => n,
            None => file
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "sweep".into()),
        };
        crate::scenario::check_output_name(&name, "name", "the sweep's default output out/sweep/<name>.csv")?;
        if let Some(n) = f.cases
            && !(1..=10_000_000).contains(&n)
        {
            return Err(Error::new(
                "cases",
                format!("{n} is outside 1 … 10⁷"),
                "e.g. cases = 200",
            ));
        }
        if f.cases.is_none() && f.bisect.is_none() {
            return Err(Error::new(
                "cases",
                "the spec has neither cases (a sweep) nor [bisect] (a boundary search)",
                "add e.g. cases = 200 and [[inputs]], or a [bisect] table",
            ));
        }
        if f.cases.is_none() && !f.inputs.is_empty() {
            return Err(Error::new(
                "cases",
                "[[inputs]] are given but no number of cases",
                "add e.g. cases = 200",
            ));
        }

        let scen = f.scenario.display().to_string();
        let base = effective_base(&f.scenario, &f.set)?;
        let inputs = parse_inputs(f.inputs, &base, &scen)?;
        if inputs.is_empty()
            && f.cases.is_some()
            && let Some(e) = refused_without_inputs(&base, &scen, None)
        {
            // Every case would run this scenario, and fail the same way.
            return Err(e);
        }
        let bisect = f.bisect.map(|b| parse_bisect(b, &base, &scen)).transpose()?;
        let fingerprint = Fingerprint::of(
            &base,
            &inputs
                .iter()
                .filter_map(|i| match &i.distribution {
                    Distribution::Choices(c) => Some((i.paths.clone(), c.clone())),
                    _ => None,
                })
                .collect::<Vec<_>>(),
        );
        let output = f
            .output
            .unwrap_or_else(|| Path::new("out").join("sweep").join(format!("{name}.csv")));
        Ok(SweepSpec {
            file: file.to_path_buf(),
            name,
            description: f.description,
            scenario_file: f.scenario,
            base,
            cases: f.cases,
            seed: f.seed,
            output,
            inputs,
            bisect,
            fingerprint,
        })
    }

    /// The inputs of case `index`: its stream is `Rng::derived(seed, index)`,
    /// whose first draw is the case's scenario seed and whose next draws are
    /// the inputs in spec order — the same whichever thread or shard runs it.
    pub fn case(&self, index: u64) -> Case {
        let mut rng = Rng::derived(self.seed, index);
        let scenario_seed = rng.next_u64();
        let values = self
            .inputs
            .iter()
            .map(|i| i.distribution.sample(&mut rng))
            .collect();
        Case {
            index,
            scenario_seed,
            values,
        }
    }

    /// The cells of the [`INDEX_COLUMNS`] and the inputs of a case: what a
    /// row says it was run from (written with its metrics, compared when a
    /// CSV is resumed or merged).
    pub fn identity_cells(&self, case: &Case) -> Vec<String> {
        let mut cells = vec![
            case.index.to_string(),
            case.scenario_seed.to_string(),
            fingerprint::hex(self.fingerprint.scenario),
            fingerprint::hex(self.fingerprint.urdf),
        ];
        cells.extend(case.values.iter().map(cell));
        cells
    }

    /// The scenario of a case (checked; an error is the case's failure).
    pub fn scenario(&self, case: &Case) -> Result<Scenario> {
        let mut t = self.base.clone();
        for (inp, v) in self.inputs.iter().zip(&case.values) {
            set_all(&mut t, &inp.paths, v).map_err(|p| Error::new(inp.name.clone(), p, ""))?;
        }
        let mut sc = scenario_from(&t)?;
        sc.seed = case.scenario_seed;
        Ok(sc)
    }

    /// The base scenario with `value` at the paths of `[bisect]` (the base's own seed).
    pub fn bisect_scenario(&self, b: &BisectSpec, value: f64) -> Result<Scenario> {
        let mut t = self.base.clone();
        set_all(&mut t, &b.paths, &Value::Float(value)).map_err(|p| Error::new(b.name.clone(), p, ""))?;
        scenario_from(&t)
    }

    /// The CSV header: index, scenario_seed, scenario_hash, urdf_hash, the
    /// inputs, the metrics, status, reason.
    pub fn header(&self) -> Vec<String> {
        INDEX_COLUMNS
            .iter()
            .map(|s| s.to_string())
            .chain(self.inputs.iter().map(|i| i.name.clone()))
            .chain(metric_columns())
            .chain(STATUS_COLUMNS.iter().map(|s| s.to_string()))
            .collect()
    }
}

/// The effective base scenario: the base scenario file read with its own
/// checks (line numbers), then as a TOML tree with `[set]` applied, its
/// shape checked by the scenario's schema.
fn effective_base(scenario: &Path, set: &Table) -> Result<Table> {
    let scen = scenario.display().to_string();
    let scenario_text = crate::error::read_input_text(scenario).map_err(|e| {
        Error::new(
            "scenario",
            format!(
                "cannot read the base scenario {}: {e}{}",
                scenario.display(),
                crate::error::working_directory_note(scenario, &e)
            ),
            "give a scenario path relative to the working directory, e.g. scenario = \"scenarios/default.toml\"",
        )
    })?;
    Scenario::parse(&scenario_text).map_err(|e| e.in_file(scenario))?;
    let mut base: Table = scenario_text.parse().map_err(|e: toml::de::Error| {
        Error::new("scenario", e.message().to_string(), "fix the scenario's TOML").in_file(scenario)
    })?;
    let scenario_alone = base.clone();
    merge_set(&mut base, set, "").map_err(|(key, problem)| {
        Error::new(
            format!("set.{key}"),
            problem,
            format!("give a value that the base scenario {scen} accepts at that path"),
        )
    })?;
    schema_check(&base).map_err(|m| set_error(&scenario_alone, set, &scen, &m))?;
    if let Some((urdf, e)) = unloadable_urdf(&base, &BTreeSet::new()) {
        // Every case would fail on it, the same way.
        return Err(Error::new(
            "scenario",
            format!(
                "the base scenario {scen} (with [set] applied) names the URDF {}, which does not load: {}: {}",
                urdf.display(),
                e.field,
                e.problem
            ),
            format!(
                "correct plant.urdf or model.urdf in {scen} or in [set], or the URDF file itself (relative paths are read from the working directory)"
            ),
        ));
    }
    Ok(base)
}

/// The first URDF file `t` names (`plant.urdf`, `model.urdf`), other than
/// those in `checked`, that does not load as every run loads it (read,
/// parsed and checked as a chain), with its error (which names the file).
fn unloadable_urdf(t: &Table, checked: &BTreeSet<PathBuf>) -> Option<(PathBuf, Error)> {
    let mut named = BTreeSet::new();
    super::fingerprint::named_urdfs(t, &mut named);
    named
        .into_iter()
        .filter(|p| !checked.contains(p))
        .find_map(|p| crate::model::urdf::load_chain(&p).err().map(|e| (p, e)))
}

/// The `[[inputs]]`: each path, distribution and column checked, and the
/// values a draw can reach at its extremes tried on `base`.
fn parse_inputs(given: Vec<InputFile>, base: &Table, scen: &str) -> Result<Vec<Input>> {
    let mut inputs = Vec::with_capacity(given.len());
    let mut names: Vec<String> = INDEX_COLUMNS
        .iter()
        .chain(STATUS_COLUMNS.iter())
        .map(|s| s.to_string())
        .chain(metric_columns())
        .collect();
    for (k, inp) in given.into_iter().enumerate() {
        let field = format!("inputs[{k}]");
        let paths = parse_paths(&field, inp.path, inp.paths)?;
        refuse_overlaps(&field, &paths, &inputs)?;
        let distribution = distribution(&field, inp.uniform, inp.normal, inp.choices)?;
        let name = column_name(&field, inp.name, &paths, &names)?;
        for v in distribution.representatives() {
            check_fits(base, &paths, &v, &field, scen)?;
        }
        if let Some(v) = distribution.interior() {
            check_fits(base, &paths, &Value::Float(v), &field, scen).map_err(refused_inside(&field))?;
        }
        names.push(name.clone());
        inputs.push(Input {
            name,
            paths,
            distribution,
        });
    }
    check_inputs_set_up(&inputs, base, scen)?;
    Ok(inputs)
}

/// What `run` refuses only when it sets a scenario up — the robot against
/// the scenario (a task offset of the wrong length), the path by IK (out of
/// reach), the bounds (ρ < 1) — tried at the same values as the value
/// checks (each input's extremes, its interior point, every choice; the
/// others at the base's values): every case drawing such a value would be
/// refused one by one. A `[set]` (or base) refused at set-up whatever the
/// inputs is blamed on itself. A bisection is not tried here: its failing
/// end may well be a scenario that cannot be set up.
fn check_inputs_set_up(inputs: &[Input], base: &Table, scen: &str) -> Result<()> {
    use crate::sim::closed_loop::Setup;
    let mut base_refusal: Option<Option<Error>> = None;
    for (k, input) in inputs.iter().enumerate() {
        let values = input
            .distribution
            .representatives()
            .into_iter()
            .chain(input.distribution.interior().map(Value::Float));
        for v in values {
            let mut t = base.clone();
            set_all(&mut t, &input.paths, &v).map_err(|p| Error::new(input.name.clone(), p, ""))?;
            let Err(e) = scenario_from(&t).and_then(|sc| Setup::new(&sc).map(|_| ())) else {
                continue;
            };
            let set_inputs_field = inputs.iter().flat_map(|i| &i.paths).any(|p| {
                let p = p.to_string();
                p.starts_with(&e.field) || e.field.starts_with(&p)
            });
            let base_error = base_refusal.get_or_insert_with(|| {
                scenario_from(base)
                    .and_then(|sc| Setup::new(&sc).map(|_| ()))
                    .err()
            });
            if let Some(b) = base_error
                .as_ref()
                .filter(|b| b.field == e.field && !set_inputs_field)
            {
                return Err(Error::new(
                    "set",
                    format!(
                        "with [set] applied the base scenario {scen} is refused at set-up, whatever the inputs: {}: {}",
                        b.field, b.problem
                    ),
                    format!("change {} in [set] or in {scen}: {}", b.field, b.fix),
                ));
            }
            return Err(value_refused(
                format!("inputs[{k}].path \"{}\"", input.paths[0]),
                &v,
                " at set-up",
                &e,
            ));
        }
    }
    Ok(())
}

/// The `[bisect]` search: its path(s), interval, tolerance and criterion
/// checked, and both ends of the interval tried on `base`.
fn parse_bisect(b: BisectFile, base: &Table, scen: &str) -> Result<BisectSpec> {
    let paths = parse_paths("bisect", b.path, b.paths)?;
    let name = column_name("bisect", b.name, &paths, &[])?;
    let (start, end) = two_numbers(
        "bisect.interval",
        &b.interval,
        "give the two ends, interval = [start, end], with the criterion holding at start and failing at end, e.g. interval = [1.0, 0.2] (a bisection searches one interval; to try several values, sweep them with choices = [ … ])",
    )?;
    if !(start.is_finite() && end.is_finite() && start != end) {
        return Err(Error::new(
            "bisect.interval",
            format!("[{start}, {end}] is not an interval of two different finite numbers"),
            "give [start, end] with the criterion holding at start and failing at end, e.g. [1.0, 4.0] (or [1.0, 0.1] to search downwards)",
        ));
    }
    if !(b.tolerance.is_finite() && b.tolerance > 0.0) {
        return Err(Error::new(
            "bisect.tolerance",
            format!("{} is not > 0", b.tolerance),
            "give the width at which to stop, e.g. tolerance = 0.01",
        ));
    }
    // Between the two ends, f64 resolves no finer than a few ulps of the
    // larger: a smaller tolerance would never stop the search (it would end
    // at two adjacent floats), and one as wide as the interval tries nothing.
    let width = (end - start).abs();
    let finest = 4.0 * f64::EPSILON * start.abs().max(end.abs());
    if b.tolerance < finest || b.tolerance >= width {
        return Err(Error::new(
            "bisect.tolerance",
            format!(
                "{} is {} (the interval [{start}, {end}] is {} wide; f64 resolves ≈ {} there)",
                crate::report::number(b.tolerance),
                if b.tolerance >= width {
                    "not smaller than the interval: no value between the ends would be tried"
                } else {
                    "finer than f64 resolves between the ends"
                },
                crate::report::number(width),
                crate::report::number(finest)
            ),
            format!(
                "give a width between {} and {}, e.g. tolerance = {}",
                crate::report::number(finest),
                crate::report::number(width),
                crate::report::number(width / 100.0)
            ),
        ));
    }
    let criterion = Criterion::parse(&b.criterion).map_err(|p| {
        Error::new(
            "bisect.criterion",
            p,
            format!(
                "write METRIC OP NUMBER or status == ok; metrics: {}",
                metric_columns().join(", ")
            ),
        )
    })?;
    refuse_integer_fields(base, &paths, start)?;
    for v in [start, end] {
        check_fits(base, &paths, &Value::Float(v), "bisect", scen)?;
    }
    // The search runs at midpoints: the field must accept values between the ends.
    check_fits(
        base,
        &paths,
        &Value::Float(golden_point(start, end)),
        "bisect",
        scen,
    )
    .map_err(refused_inside("bisect"))?;
    Ok(BisectSpec {
        name,
        paths,
        start,
        end,
        criterion,
        tolerance: b.tolerance,
    })
}

fn set_all(t: &mut Table, paths: &[TomlPath], v: &Value) -> std::result::Result<(), String> {
    for p in paths {
        p.set(t, v.clone())?;
    }
    Ok(())
}

/// `path` or `paths`, exactly one, each a valid path other than `seed`.
fn parse_paths(field: &str, path: Option<String>, paths: Option<Vec<String>>) -> Result<Vec<TomlPath>> {
    let texts = match (path, paths) {
        (Some(p), None) => vec![p],
        (None, Some(ps)) if !ps.is_empty() => ps,
        _ => {
            return Err(Error::new(
                field,
                "needs exactly one of path (a string) and paths (a non-empty list)",
                "e.g. path = \"model.scale.mass\", or paths = [\"model.scale.mass\", \"model.scale.inertia\"]",
            ));
        }
    };
    texts
        .iter()
        .map(|t| {
            let p = TomlPath::parse(t).map_err(|problem| {
                Error::new(
                    format!("{field}.path \"{t}\""),
                    problem,
                    "write a dotted path into the scenario, e.g. \"initial.task_offset[0]\"",
                )
            })?;
            if p.first_key() == "seed" {
                return Err(Error::new(
                    format!("{field}.path \"{t}\""),
                    "the scenario seed is not an input: the sweep sets it for each case from (seed, index)",
                    "vary the sweep's own seed instead",
                ));
            }
            Ok(p)
        })
        .collect()
}

fn distribution(
    field: &str,
    uniform: Option<Vec<f64>>,
    normal: Option<NormalFile>,
    choices: Option<Vec<Value>>,
) -> Result<Distribution> {
    let given =
        usize::from(uniform.is_some()) + usize::from(normal.is_some()) + usize::from(choices.is_some());
    if given != 1 {
        return Err(Error::new(
            field,
            format!("gives {given} distributions"),
            "give exactly one of uniform = [lo, hi], normal = { mean = …, sd = …, clamp = [lo, hi] }, choices = [ … ]",
        ));
    }
    if let Some(u) = uniform {
        let (lo, hi) = two_numbers(
            &format!("{field}.uniform"),
            &u,
            "give the two bounds, uniform = [lo, hi] (for a few fixed values, use choices = [ … ] instead)",
        )?;
        check_bounds(field, "uniform", lo, hi)?;
        return Ok(Distribution::Uniform { lo, hi });
    }
    if let Some(n) = normal {
        if !(n.mean.is_finite() && n.sd.is_finite() && n.sd >= 0.0) {
            return Err(Error::new(
                format!("{field}.normal"),
                format!("mean {} and sd {} must be finite, sd ≥ 0", n.mean, n.sd),
                "e.g. normal = { mean = 1.0, sd = 0.1 }",
            ));
        }
        let clamp = n
            .clamp
            .map(|c| {
                two_numbers(
                    &format!("{field}.normal.clamp"),
                    &c,
                    "give the two bounds, clamp = [lo, hi]",
                )
            })
            .transpose()?;
        if let Some((lo, hi)) = clamp {
            check_bounds(field, "normal.clamp", lo, hi)?;
        }
        return Ok(Distribution::Normal {
            mean: n.mean,
            sd: n.sd,
            clamp,
        });
    }
    let c = choices.expect("one is given");
    if c.is_empty() {
        return Err(Error::new(
            format!("{field}.choices"),
            "is empty",
            "list at least one value",
        ));
    }
    if let Some(bad) = c.iter().find(|v| matches!(v, Value::Float(x) if !x.is_finite())) {
        return Err(Error::new(
            format!("{field}.choices"),
            format!("{bad} is not finite"),
            "list finite numbers",
        ));
    }
    Ok(Distribution::Choices(c))
}

/// The bounds `[lo, hi]` of `{field}.{key}` (`uniform`, `normal.clamp`):
/// finite numbers (their own error: no reordering makes `[0.7, inf]` or
/// `[NaN, 1]` right), then the smaller first.
fn check_bounds(field: &str, key: &str, lo: f64, hi: f64) -> Result<()> {
    let at = format!("{field}.{key}");
    let last = key.rsplit('.').next().unwrap_or(key);
    if !(lo.is_finite() && hi.is_finite()) {
        let which = match (lo.is_finite(), hi.is_finite()) {
            (false, true) => format!("the lower bound {lo} is not a finite number"),
            (true, false) => format!("the upper bound {hi} is not a finite number"),
            _ => format!("neither {lo} nor {hi} is a finite number"),
        };
        return Err(Error::new(
            at,
            format!("[{lo}, {hi}]: {which}"),
            format!(
                "bounds must be finite numbers: give the smallest and the largest value the input may take, {last} = [lo, hi]"
            ),
        ));
    }
    if lo > hi {
        return Err(Error::new(
            at,
            format!("[{lo}, {hi}] is not an interval lo ≤ hi"),
            format!("write the smaller bound first: {last} = [{hi}, {lo}]"),
        ));
    }
    Ok(())
}

/// A field of two numbers (`uniform`, `clamp`, `interval`): exactly two
/// values, else a named error (a third value would otherwise be ignored).
fn two_numbers(field: &str, values: &[f64], fix: &str) -> Result<(f64, f64)> {
    match values {
        [a, b] => Ok((*a, *b)),
        _ => {
            let shown: Vec<String> = values.iter().map(f64::to_string).collect();
            Err(Error::new(
                field,
                format!(
                    "[{}] gives {} value{}; it takes exactly two",
                    shown.join(", "),
                    values.len(),
                    if values.len() == 1 { "" } else { "s" }
                ),
                fix,
            ))
        }
    }
}

/// Each path is set by one input only: two inputs (or one input's `paths`)
/// at one path, or at a path inside another, would have the later value
/// overwrite the earlier, and the earlier's column would not be what the
/// case ran with.
fn refuse_overlaps(field: &str, paths: &[TomlPath], earlier: &[Input]) -> Result<()> {
    for (k, p) in paths.iter().enumerate() {
        let before = earlier
            .iter()
            .enumerate()
            .flat_map(|(j, i)| i.paths.iter().map(move |q| (format!("inputs[{j}]"), q)))
            .chain(paths[..k].iter().map(|q| (field.to_string(), q)));
        for (owner, q) in before {
            if p.overlaps(q) {
                let how = if p == q {
                    format!("{owner} sets this path too")
                } else {
                    format!("it overlaps \"{q}\" of {owner} (one lies inside the other)")
                };
                return Err(Error::new(
                    format!("{field}.path \"{p}\""),
                    format!(
                        "{how}: the later value would overwrite the earlier, whose column would then not be what the case ran with"
                    ),
                    "sweep each path in one input only: remove one of the two (for one value at several paths, list them once in one input's paths = [ … ])",
                ));
            }
        }
    }
    Ok(())
}

/// The CSV column of an input: given or derived, CSV-safe and unique.
fn column_name(field: &str, name: Option<String>, paths: &[TomlPath], taken: &[String]) -> Result<String> {
    let name = name.unwrap_or_else(|| paths.iter().map(|p| p.as_str()).collect::<Vec<_>>().join("+"));
    if name.is_empty() || name.contains([',', '"', '\n', '\r']) {
        return Err(Error::new(
            format!("{field}.name"),
            format!("\"{name}\" cannot be a CSV column name"),
            "use a non-empty name without commas, quotes or line breaks",
        ));
    }
    if taken.contains(&name) {
        return Err(Error::new(
            format!("{field}.name"),
            format!("the column \"{name}\" is already taken"),
            "give this input its own name = \"…\"",
        ));
    }
    Ok(name)
}

/// The value, set at the paths of the base, must give a scenario of the
/// right shape whose values the scenario accepts (`Scenario::validate`):
/// a uniform over [-1, 0.5] for a mass scale is the spec's error, not one
/// failed case after another.
fn check_fits(base: &Table, paths: &[TomlPath], v: &Value, field: &str, scen: &str) -> Result<()> {
    for p in paths {
        let mut t = base.clone();
        let at = format!("{field}.path \"{p}\"");
        p.set(&mut t, v.clone()).map_err(|problem| {
            Error::new(
                at.clone(),
                format!("{problem} (base scenario {scen})"),
                "check the path against the scenario's fields, or add the missing array element in [set]",
            )
        })?;
        schema_check(&t).map_err(|m| {
            let fix = if integer_field(base, p, v) {
                "this field takes integers: give the whole numbers to try as choices = [ … ] (a uniform or a normal draws real numbers, and a choice such as 2.5 is none)"
            } else {
                "check the path's spelling against the scenario's fields and the value's type"
            };
            Error::new(
                at.clone(),
                format!(
                    "setting it to {} ({}) does not give a valid scenario from {scen}: {m}",
                    cell(v),
                    type_name(v)
                ),
                fix,
            )
        })?;
        // A URDF the value names (a choice for `plant.urdf`, or a whole
        // `plant` table) must load: every case drawing it would fail. The
        // base's own URDFs were checked with the base.
        let mut base_urdfs = BTreeSet::new();
        super::fingerprint::named_urdfs(base, &mut base_urdfs);
        if let Some((urdf, e)) = unloadable_urdf(&t, &base_urdfs) {
            let shown = urdf.display().to_string();
            let value = if cell(v) == shown {
                "the value".to_string()
            } else {
                format!("at {}, the value", cell(v))
            };
            return Err(Error::new(
                at,
                format!(
                    "{value} names the URDF {shown}, which does not load: {}: {}",
                    e.field, e.problem
                ),
                "give only values whose URDF files exist and load (relative paths are read from the working directory, as by the runs): correct the file or its path, or remove this value",
            ));
        }
        // The shape was checked above, so this is the values' check.
        let sc: Scenario = Value::Table(t).try_into().expect("schema_check passed");
        if let Err(e) = sc.validate() {
            if let Some(set_error) = refused_without_inputs(base, scen, Some(&e.field)) {
                return Err(set_error);
            }
            return Err(value_refused(at, v, "", &e));
        }
    }
    Ok(())
}

/// The spec's error at `at` (an input's or the bisection's path) for a value
/// `v` the scenario refuses with `e` (`stage`: "" for its value checks,
/// " at set-up" for what setting it up refuses).
fn value_refused(at: String, v: &Value, stage: &str, e: &Error) -> Error {
    Error::new(
        at,
        format!(
            "at {} the scenario is refused{stage}: {}: {}",
            cell(v),
            e.field,
            e.problem
        ),
        format!(
            "keep the input's values (a uniform's ends, a normal's clamp, every choice) inside what the scenario accepts: {}",
            e.fix
        ),
    )
}

/// The error of a `[set]` whose values the scenario refuses (its value
/// checks, `Scenario::validate`) whatever the inputs: the effective base
/// scenario itself is refused — at `field` when given (the field an input's
/// value was refused at; else an input's own value is to blame). The base
/// file passed those checks alone, so it is the `[set]`.
fn refused_without_inputs(base: &Table, scen: &str, field: Option<&str>) -> Option<Error> {
    let e = scenario_from(base).err()?;
    if field.is_some_and(|f| f != e.field) {
        return None;
    }
    Some(Error::new(
        "set",
        format!(
            "with [set] applied the base scenario {scen} is refused, whatever the inputs: {}: {}",
            e.field, e.problem
        ),
        format!("change {} in [set]: {}", e.field, e.fix),
    ))
}

/// A bisection tries real numbers (every midpoint): a path whose field the
/// scenario reads as an integer (`bounds.samples`) cannot be bisected. Told
/// apart from a misspelt path or a wrong type by the scenario taking the
/// value as an integer where it refuses it as a float.
fn refuse_integer_fields(base: &Table, paths: &[TomlPath], start: f64) -> Result<()> {
    for p in paths {
        if integer_field(base, p, &Value::Float(start)) {
            return Err(Error::new(
                format!("bisect.path \"{p}\""),
                "this field takes integers, and a bisection searches real numbers (it tries the midpoints of its bracket)",
                format!(
                    "bisect a field that takes real numbers; to try integer values of {p}, sweep them instead: cases = N and an [[inputs]] with path = \"{p}\" and choices = [ … ] (the integers)"
                ),
            ));
        }
    }
    Ok(())
}

/// True when `v` is a float the scenario refuses at `p` and takes as an
/// integer (rounded): the field is an integer one (`bounds.samples`).
fn integer_field(base: &Table, p: &TomlPath, v: &Value) -> bool {
    let Value::Float(x) = v else { return false };
    let fits = |v: Value| {
        let mut t = base.clone();
        p.set(&mut t, v).is_ok() && schema_check(&t).is_ok()
    };
    !fits(Value::Float(*x)) && fits(Value::Integer(x.round() as i64))
}

/// The entries of `[set]` one by one, as [`merge_set`] applies them: each
/// entry's name (`controller.eta`, `plant.dt`) and a `[set]` holding only it.
fn set_entries(base: &Table, set: &Table, prefix: &str) -> Vec<(String, Table)> {
    let mut out = Vec::new();
    for (key, value) in set {
        let full = if prefix.is_empty() {
            key.clone()
        } else {
            format!("{prefix}.{key}")
        };
        let alone = |v: Value| Table::from_iter([(key.clone(), v)]);
        match (value, base.get(key)) {
            (Value::Table(sub), Some(Value::Table(bt))) => out.extend(
                set_entries(bt, sub, &full)
                    .into_iter()
                    .map(|(name, one)| (name, alone(Value::Table(one)))),
            ),
            _ => out.push((full, alone(value.clone()))),
        }
    }
    out
}

/// The error of a `[set]` whose result the scenario's schema refuses
/// (`message`): the schema's message names no key, so the entry is found
/// by applying each alone to the base scenario; named `set.<entry>` when
/// one is refused alone, else the whole `[set]`.
fn set_error(base: &Table, set: &Table, scen: &str, message: &str) -> Error {
    let refused_alone = set_entries(base, set, "").into_iter().find(|(_, one)| {
        let mut t = base.clone();
        merge_set(&mut t, one, "").is_ok() && schema_check(&t).is_err()
    });
    match refused_alone {
        Some((name, _)) => {
            let expected = message.split_once("expected ").map(|(_, e)| e);
            let fix = if message.starts_with("unknown field") {
                format!(
                    "correct the key's spelling, or remove {name} from [set]{}",
                    expected
                        .map(|e| format!(" (the keys there: {e})"))
                        .unwrap_or_default()
                )
            } else {
                format!(
                    "give {name} a value of the type the scenario takes there{}",
                    expected.map(|e| format!(" ({e})")).unwrap_or_default()
                )
            };
            Error::new(
                format!("set.{name}"),
                format!("with this entry the base scenario {scen} is not a valid scenario: {message}"),
                fix,
            )
        }
        None => Error::new(
            "set",
            format!("the base scenario {scen} with [set] applied is not a valid scenario: {message}"),
            "check the keys and types in [set] against the scenario's fields",
        ),
    }
}

/// Apply `[set]`: nested tables merge into the base's tables; a key that is a
/// dotted path (quoted in the spec) is set at that path; anything else replaces.
fn merge_set(base: &mut Table, set: &Table, prefix: &str) -> std::result::Result<(), (String, String)> {
    for (key, value) in set {
        let full = if prefix.is_empty() {
            key.clone()
        } else {
            format!("{prefix}.{key}")
        };
        if let (Value::Table(sub), Some(Value::Table(bt))) = (value, base.get_mut(key)) {
            merge_set(bt, sub, &full)?;
            continue;
        }
        let path = TomlPath::parse(key).map_err(|p| (full.clone(), p))?;
        path.set(base, value.clone()).map_err(|p| (full.clone(), p))?;
    }
    Ok(())
}
