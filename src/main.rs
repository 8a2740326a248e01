//! `tsm-testbed`: the command line. Parses arguments and calls the library.

use clap::{ArgGroup, Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;
use tsm_testbed::commands::{self, EXIT_BAD_INPUT, EXIT_FAILED_RUN, EXIT_OK, Outcome};
use tsm_testbed::scenario::PlantKind;
use tsm_testbed::sweep::SweepRequest;

#[derive(Parser)]
#[command(
    name = "tsm-testbed",
    version,
    about = "Finite-time task-space terminal-sliding-mode control (Galicki 2016) against a Rapier physics plant",
    long_about = "tsm-testbed puts Galicki's finite-time task-space controller (Automatica 67, 2016) against a plant \
it does not know exactly: a URDF robot simulated by the Rapier physics engine.\n\n\
Run the default scenario: tsm-testbed --urdf robots/scara.urdf\n\
Any other robot:        tsm-testbed --urdf robots/rrp.urdf (default conditions on a circle in its workspace)\n\
Another scenario:       tsm-testbed --scenario scenarios/paper.toml --plant analytic\n\
Inspect a robot:        tsm-testbed model --urdf robots/scara.urdf --q 0.3,0.7\n\
Compare the two plants: tsm-testbed compare --open-loop --urdf robots/scara.urdf\n\
Compare controllers:    tsm-testbed compare --controllers default,computed_torque,transpose_pd,sliding_mode --scenario scenarios/comparison.toml\n\
Finite time vs α = 1:   tsm-testbed finite-time --dt 0.00025\n\
Robustness suite:       tsm-testbed robustness\n\
Monte Carlo sweep:      tsm-testbed sweep sweeps/default_mass.toml\n\
Failure boundary:       tsm-testbed sweep --bisect sweeps/boundary_mass.toml\n\n\
Scenario fields, the controller (what follows the paper, what is reconstructed) and measured results: README.md",
    after_help = "Exit codes: 0 the command finished and every run it judged is ok; 2 bad input or usage (the error names \
the file, the field and the fix); 3 a run (`run`, `finite-time`) finished, its outputs are written, and its status is failed \
(summary.json says how), or a plant of `compare --open-loop` / `--free-motion` diverged (its row says which and when); 130 interrupted (Ctrl-C: unfinished output files are removed, a sweep says how to resume). compare --controllers / \
--plants, robustness and sweep report each run's status in their tables and exit 0 when they finish."
)]
#[command(args_conflicts_with_subcommands = true)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    /// With no subcommand: run a scenario (same flags as `run`).
    #[command(flatten)]
    run: RunArgs,
}

/// Run a scenario: closed loop on the plant, report in the output directory.
#[derive(clap::Args, Clone)]
struct RunArgs {
    /// Scenario file (TOML); default scenarios/default.toml, or with --urdf of
    /// another robot its default conditions on a circle in that robot's workspace.
    #[arg(long)]
    scenario: Option<PathBuf>,
    /// The plant's URDF (overrides plant.urdf; the controller uses it too unless model.urdf is set).
    #[arg(long)]
    urdf: Option<PathBuf>,
    /// The URDF link whose origin is the tool point (overrides plant.tool; needed
    /// when the robot's last moving joint carries several links, e.g. tool0 and a camera).
    #[arg(long)]
    tool: Option<String>,
    /// Plant: engine (Rapier multibody) or analytic (eq. 1 by RK4).
    #[arg(long, value_enum)]
    plant: Option<PlantArg>,
    /// Simulated time (s).
    #[arg(long, allow_hyphen_values = true)]
    duration: Option<f64>,
    /// Plant substeps per control period.
    #[arg(long, allow_hyphen_values = true)]
    substeps: Option<usize>,
    /// Seed of every random quantity.
    #[arg(long, allow_hyphen_values = true)]
    seed: Option<u64>,
    /// Output directory (default out/<scenario name>/).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Do not write SVG plots.
    #[arg(long)]
    no_plots: bool,
    /// No progress bar.
    #[arg(long, short)]
    quiet: bool,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scenario (the default when no subcommand is given).
    Run(RunArgs),
    /// Print the model at one state: task position p, Jacobian J, mass matrix M,
    /// bias h = H + G, inverse dynamics tau = ID(q, q̇, q̈) and F_model.
    Model {
        /// The robot's URDF file.
        #[arg(long)]
        urdf: PathBuf,
        /// Link whose origin is the tool point (default: the chain's last link).
        #[arg(long)]
        tool: Option<String>,
        /// Joint positions (rad | m), comma-separated, one per joint; default: all zeros.
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        q: Option<Vec<f64>>,
        /// Joint velocities (rad/s | m/s), one per joint; default: all zeros.
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        qd: Option<Vec<f64>>,
        /// Joint accelerations (rad/s² | m/s²), one per joint; default: all zeros.
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        qdd: Option<Vec<f64>>,
        /// One JSON object with exactly the keys p, J, M, h, tau, F (matrices as arrays of rows).
        #[arg(long)]
        json: bool,
    },
    /// Finite time shown, not claimed: the scenario once per α, the time the
    /// error envelope spends in each decade, and an overlay plot of log ‖e‖.
    FiniteTime {
        /// Scenario file; default scenarios/default.toml, or with --urdf of
        /// another robot its default conditions on a circle in that robot's
        /// workspace (as `run`).
        #[arg(long)]
        scenario: Option<PathBuf>,
        /// The plant's URDF (overrides plant.urdf; the controller uses it too
        /// unless model.urdf is set).
        #[arg(long)]
        urdf: Option<PathBuf>,
        /// The URDF link whose origin is the tool point (overrides plant.tool, as
        /// for `run`; needed when the last moving joint carries several links).
        #[arg(long)]
        tool: Option<String>,
        /// Values of α to run (α = 1 is the exponential baseline).
        #[arg(
            long,
            value_delimiter = ',',
            default_value = "0.9,1",
            allow_hyphen_values = true
        )]
        alphas: Vec<f64>,
        /// Plant (default analytic: no engine numerics in the way of the decades).
        #[arg(long, value_enum, default_value = "analytic")]
        plant: PlantArg,
        /// Controller period (s); default the scenario's. 0.00025 lowers the
        /// discrete-time floor so more decades are visible.
        #[arg(long, allow_hyphen_values = true)]
        dt: Option<f64>,
        /// Output directory.
        #[arg(long, default_value = "out/finite_time")]
        out: PathBuf,
        /// No progress bar
        #[arg(short, long)]
        quiet: bool,
    },
    /// Run every scenario of a directory and print (and write OUT/robustness.md)
    /// the markdown table: floor, T(1e-3/1e-4/1e-5), max |Δτ| per step, status.
    Robustness {
        /// Directory of scenario files (*.toml).
        #[arg(long, default_value = "scenarios/robustness")]
        dir: PathBuf,
        /// Output directory: one report per scenario, and robustness.md.
        #[arg(long, default_value = "out/robustness")]
        out: PathBuf,
        /// No progress lines.
        #[arg(long, short)]
        quiet: bool,
    },
    /// Compare the plants (open loop, free motion), or controllers on one
    /// scenario (--controllers), or one controller on both plants (--plants).
    #[command(group(ArgGroup::new("mode").required(true).multiple(true)
        .args(["open_loop", "free_motion", "controllers", "plants"])))]
    Compare {
        /// Open loop: both plants from the same state under the same torque sequence;
        /// prints max |Δq| per substep count and writes OUT/open_loop.csv.
        #[arg(long, conflicts_with_all = ["free_motion", "controllers", "plants"])]
        open_loop: bool,
        /// Free motion (zero torque): the energy drift of each plant.
        #[arg(long, conflicts_with_all = ["controllers", "plants"])]
        free_motion: bool,
        /// Closed loop: run these controller presets on the same scenario, side by side
        /// (scenario, default, paper, alpha1, computed_torque, transpose_pd, sliding_mode, pid_computed_torque, super_twisting);
        /// writes OUT/<preset>/ for each and OUT/comparison.md, comparison.csv, plots.
        #[arg(long, value_delimiter = ',')]
        controllers: Option<Vec<String>>,
        /// Closed loop: each controller (default: the scenario's own) on the analytic and
        /// on the engine plant, side by side.
        #[arg(long)]
        plants: bool,
        /// With --controllers: first grid-search each baseline's gains for the least error
        /// floor at peak |τ| ≤ 1.5 × the first finite-time preset's, print the search, and
        /// compare at the winners.
        #[arg(long, requires = "controllers", conflicts_with_all = ["plants", "open_loop", "free_motion"])]
        tune: bool,
        /// Scenario of --controllers / --plants; default scenarios/default.toml, or with
        /// --urdf of another robot its conditions on that robot's default circle (as `run`).
        #[arg(long, conflicts_with_all = ["open_loop", "free_motion"])]
        scenario: Option<PathBuf>,
        /// Do not write SVG plots (--controllers / --plants).
        #[arg(long, conflicts_with_all = ["open_loop", "free_motion"])]
        no_plots: bool,
        /// The robot's URDF file: the plant of both plants (open loop, free motion;
        /// default robots/scara.urdf), or of --controllers / --plants as `run --urdf`.
        #[arg(long)]
        urdf: Option<PathBuf>,
        /// The URDF link whose origin is the tool point (overrides plant.tool, as
        /// for `run`; needed when the last moving joint carries several links).
        #[arg(long, conflicts_with_all = ["open_loop", "free_motion"])]
        tool: Option<String>,
        /// Torque CSV with header t,tau1,…,taun (zero-order hold, first row at t = 0);
        /// default: a built-in multi-sine (open loop only: free motion is τ = 0).
        #[arg(long, conflicts_with_all = ["free_motion", "controllers", "plants"])]
        torque_csv: Option<PathBuf>,
        /// Step of both plants (s) (open loop, free motion; a closed-loop scenario has its own).
        #[arg(long, default_value_t = 1e-3, allow_hyphen_values = true, conflicts_with_all = ["controllers", "plants"])]
        dt: f64,
        /// Engine substeps per step; a list prints one row each (the CSV is for the last)
        /// (open loop, free motion).
        #[arg(
            long,
            value_delimiter = ',',
            default_value = "1,2,4,8,16",
            allow_hyphen_values = true,
            conflicts_with_all = ["controllers", "plants"]
        )]
        substeps: Vec<usize>,
        /// Simulated time (s); default 2 s open loop, 10 s free motion, the scenario's closed loop.
        #[arg(long, allow_hyphen_values = true)]
        duration: Option<f64>,
        /// Initial joint positions (default: half of each joint's upper limit, or the middle of a range that does not hold it) (open loop, free motion).
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true, conflicts_with_all = ["controllers", "plants"])]
        q0: Option<Vec<f64>>,
        /// Initial joint velocities (default 0 open loop; ±1.5 free motion).
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true, conflicts_with_all = ["controllers", "plants"])]
        qd0: Option<Vec<f64>>,
        /// Output directory (default out/compare for the open loop's
        /// open_loop.csv; out/compare-<scenario name> or
        /// out/compare-plants-<scenario name> closed loop). Free motion only
        /// prints its table and writes no file.
        #[arg(long)]
        out: Option<PathBuf>,
        /// No progress bar (--controllers / --plants, and the gain search of --tune).
        #[arg(long, short)]
        quiet: bool,
    },
    /// Run many cases of a scenario with inputs drawn from distributions, or
    /// bisect one input for a failure boundary (docs/sweep.md).
    #[command(
        override_usage = "tsm-testbed sweep [OPTIONS] <SPEC>\n       tsm-testbed sweep <SPEC> --bisect\n       tsm-testbed sweep <SPEC> --merge <SHARD_CSV>..."
    )]
    Sweep(SweepArgs),
}

/// `--plant`: the command line's names of the plant kinds (clap stays in
/// the binary; the library's [`PlantKind`] knows nothing of it).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum PlantArg {
    /// Rapier multibody (the "true" plant).
    Engine,
    /// Eq. (1) with the plant's model, RK4.
    Analytic,
}

impl From<PlantArg> for PlantKind {
    fn from(p: PlantArg) -> PlantKind {
        match p {
            PlantArg::Engine => PlantKind::Engine,
            PlantArg::Analytic => PlantKind::Analytic,
        }
    }
}

/// The flags of `tsm-testbed sweep` (parsed into the library's `SweepRequest`).
#[derive(clap::Args, Clone, Debug)]
struct SweepArgs {
    /// The sweep spec (TOML); see docs/sweep.md. With --merge it may also
    /// come last, after the shards' CSVs.
    #[arg(required_unless_present = "merge")]
    spec: Option<PathBuf>,
    /// Complete an existing CSV: check its header against the spec, cut a torn
    /// last line, skip the cases already in it.
    #[arg(long, conflicts_with = "force")]
    resume: bool,
    /// Replace an existing CSV.
    #[arg(long)]
    force: bool,
    /// Run only the cases with index % N == I (written "I/N"); CSVs of all shards concatenate.
    #[arg(long, value_name = "I/N")]
    shard: Option<String>,
    /// Worker threads (default: all cores); at most 256, or the number of
    /// cores if more, and never more than the cases to run.
    #[arg(long)]
    threads: Option<usize>,
    /// Stop after this many cases (the rest later with --resume).
    #[arg(long)]
    max_cases: Option<u64>,
    /// The CSV (default: the spec's output, or `out/sweep/<name>.csv`).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Search the spec's `[bisect]` boundary instead of running its cases.
    #[arg(long, conflicts_with_all = ["resume", "force", "shard", "threads", "max_cases", "out", "merge"])]
    bisect: bool,
    /// Run nothing: merge the finished CSVs of all shards (`--shard I/N`,
    /// I = 0…N−1) into the CSV and summary of a single-machine sweep (at the
    /// spec's output or --out), after checking they cover every case once.
    #[arg(long, value_name = "SHARD_CSV", num_args = 1.., conflicts_with_all = ["resume", "shard", "threads", "max_cases"])]
    merge: Vec<PathBuf>,
    /// No progress bar.
    #[arg(long, short)]
    quiet: bool,
}

impl SweepArgs {
    /// The spec, once [`SweepArgs::settle_spec`] has run.
    fn spec(&self) -> &PathBuf {
        self.spec.as_ref().expect("settled in main")
    }

    /// `sweep --merge A.csv B.csv SPEC.toml`: clap gives every path after
    /// --merge to it, the spec too; take the spec back from its end (a
    /// `.toml` file), or say the spec is missing.
    fn settle_spec(&mut self) -> Result<(), clap::Error> {
        if self.spec.is_some() {
            return Ok(());
        }
        match self.merge.last() {
            Some(p) if p.extension().is_some_and(|e| e == "toml") => {
                self.spec = self.merge.pop();
                Ok(())
            }
            _ => Err(<Cli as clap::CommandFactory>::command()
                .find_subcommand_mut("sweep")
                .expect("the sweep subcommand")
                .error(
                clap::error::ErrorKind::MissingRequiredArgument,
                "the sweep spec is missing: tsm-testbed sweep SPEC --merge SHARD_CSV… (e.g. sweeps/default_mass.toml --merge out/sweep/default_mass.shard0of2.csv out/sweep/default_mass.shard1of2.csv)",
            )),
        }
    }
}

impl From<SweepArgs> for SweepRequest {
    fn from(a: SweepArgs) -> SweepRequest {
        SweepRequest {
            spec: a.spec.expect("settled in main"),
            resume: a.resume,
            force: a.force,
            shard: a.shard,
            threads: a.threads,
            max_cases: a.max_cases,
            out: a.out,
            bisect: a.bisect,
            merge: a.merge,
            quiet: a.quiet,
        }
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let mut command = cli.command.unwrap_or(Command::Run(cli.run));
    if let Command::Sweep(a) = &mut command
        && let Err(e) = a.settle_spec()
    {
        e.exit();
    }
    match &command {
        // A merge runs no case: there is nothing to resume, only files to remove.
        Command::Sweep(a) if !a.bisect && a.merge.is_empty() => commands::on_interrupt(Some(
            tsm_testbed::sweep::resume_command(a.spec(), a.shard.as_deref(), a.out.as_deref(), a.threads),
        )),
        _ => commands::on_interrupt(None),
    }
    let result = match command {
        Command::Run(a) => {
            let o = commands::RunOverrides {
                urdf: a.urdf,
                tool: a.tool,
                plant: a.plant.map(PlantKind::from),
                duration: a.duration,
                out: a.out,
                seed: a.seed,
                substeps: a.substeps,
                no_plots: a.no_plots,
            };
            commands::run(a.scenario.as_deref(), &o, a.quiet)
        }
        Command::Model {
            urdf,
            tool,
            q,
            qd,
            qdd,
            json,
        } => commands::model(
            &urdf,
            tool.as_deref(),
            q.as_deref(),
            qd.as_deref(),
            qdd.as_deref(),
            json,
        )
        .map(Outcome::report),
        Command::FiniteTime {
            scenario,
            urdf,
            tool,
            alphas,
            plant,
            dt,
            out,
            quiet,
        } => commands::finite_time(
            commands::ScenarioChoice {
                scenario: scenario.as_deref(),
                urdf: urdf.as_deref(),
                tool: tool.as_deref(),
            },
            &alphas,
            plant.into(),
            dt,
            &out,
            quiet,
        ),
        Command::Compare {
            controllers,
            plants,
            tune,
            scenario,
            urdf,
            tool,
            no_plots,
            duration,
            out,
            quiet,
            ..
        } if controllers.is_some() || plants => commands::compare_controllers(&commands::CompareOptions {
            scenario,
            urdf,
            tool,
            controllers,
            plants,
            tune,
            out,
            duration,
            no_plots,
            quiet,
        })
        .map(Outcome::report),
        Command::Robustness { dir, out, quiet } => {
            tsm_testbed::report::robustness::run_dir(&dir, &out, &mut |r| {
                if !quiet {
                    eprintln!("  {:<24} {}", r.scenario, r.status.label());
                }
            })
            .map(|(_, table)| {
                Outcome::report(format!(
                    "{table}\nwrote {}, {} and each scenario's run in {}/<scenario>/\n",
                    out.join("robustness.md").display(),
                    out.join("report.html").display(),
                    out.display()
                ))
            })
        }
        Command::Compare {
            open_loop,
            urdf,
            torque_csv,
            dt,
            substeps,
            duration,
            q0,
            qd0,
            out,
            ..
        } => {
            let out_given = out.is_some();
            let o = commands::OpenLoopOptions {
                urdf: urdf.unwrap_or_else(|| PathBuf::from("robots/scara.urdf")),
                torque_csv,
                dt,
                substeps,
                duration: duration.unwrap_or(if open_loop { 2.0 } else { 10.0 }),
                out: out.unwrap_or_else(|| PathBuf::from("out/compare")),
                q0,
                qd0,
            };
            if open_loop {
                commands::compare_open_loop(&o)
            } else if out_given {
                // Free motion prints its table and writes no file.
                Err(tsm_testbed::Error::new(
                    "--out",
                    "--free-motion writes no file: it prints the energy drift",
                    "drop --out (redirect the output to keep it), or use --open-loop, which writes OUT/open_loop.csv",
                ))
            } else {
                commands::compare_free_motion(&o)
            }
        }
        Command::Sweep(a) => tsm_testbed::sweep::command(&SweepRequest::from(a)).map(Outcome::report),
    };
    match result {
        Ok(Outcome { text, failed }) => {
            print!("{text}");
            if !text.ends_with('\n') {
                println!();
            }
            ExitCode::from(if failed { EXIT_FAILED_RUN } else { EXIT_OK })
        }
        Err(e) => {
            tsm_testbed::report::output::park_if_interrupted();
            eprintln!("error: {e}");
            ExitCode::from(EXIT_BAD_INPUT)
        }
    }
}
