//! The `fibersph` command line (README, "Commands"). A thin layer over the library: argument
//! parsing, logging, the progress bar and exit codes (0 success, 1 bad input or I/O error or
//! failed validation, 2 command-line usage error, 3 diverged simulation, 130 interrupted by
//! Ctrl-C or SIGTERM after writing a checkpoint).

mod cmd;

use clap::{Parser, Subcommand};
use std::path::PathBuf;

#[derive(Parser)]
#[command(
    name = "fibersph",
    version,
    about = "SPH–EBG simulation of flexible fibers in viscous channel flow"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a case (a TOML file or a built-in case name; default: the built-in `demo`).
    Run {
        case: Option<String>,
        /// Output directory (default runs/<case>-<UTC timestamp>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Override a case key, e.g. --set time.t_end=0.2 (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Worker threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
    },
    /// Continue a run from the newest valid checkpoint in its directory; with --set, with
    /// keys changed from there on (a longer time.t_end, a scheme's switch), with --out into a
    /// new directory (a branch; DIR is left as it is).
    Resume {
        dir: PathBuf,
        /// Change a case key from the checkpoint's time on, e.g. --set time.t_end=6
        /// (repeatable; recorded in run.json). Keys that build other particles are refused.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Continue into this new directory (DIR's files copied there first).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Worker threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
    },
    /// List the built-in cases, or print one as TOML (`cases show NAME`).
    Cases {
        #[command(subcommand)]
        action: Option<CasesAction>,
    },
    /// Validate a case and print derived quantities without running it.
    Check {
        case: String,
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
    /// Throughput on the reference workload, in particle updates per second.
    Bench {
        /// Timed steps per measurement.
        #[arg(long, default_value_t = 2000)]
        steps: u64,
        /// Thread counts to measure (repeatable; default 1 and 2).
        #[arg(long)]
        threads: Vec<usize>,
        /// Repetitions of each measurement (the median is reported).
        #[arg(long, default_value_t = 1)]
        repeat: usize,
        /// Overrides on the workload, e.g. --set cohesion.enabled=false.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Measure this case (built-in name or TOML file) instead of the reference workload.
        #[arg(long)]
        case: Option<String>,
        /// Start from the latest checkpoint of this run directory (a developed flow) instead
        /// of a case at rest.
        #[arg(long, value_name = "RUN_DIR", conflicts_with_all = ["case", "set"])]
        from: Option<PathBuf>,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Post-process a run directory: smoothed drag (Eqs. 26-27), power-law fits, drag
    /// coefficient, bending modes, shedding onset; writes figures/ and summary.json.
    Analyze {
        /// The run directory (finished, interrupted or still running).
        dir: PathBuf,
        /// h^t of Eq. (26) [s].
        #[arg(long, default_value_t = 0.01)]
        smoothing_length: f64,
        /// Leave velocities below this out of the fits [m/s].
        #[arg(long, default_value_t = 0.2)]
        u_min: f64,
        /// Breakpoint of the piecewise fit [m/s] (default: the largest jump of C_D along the rising u_mean).
        #[arg(long)]
        u_break: Option<f64>,
        /// Converted thickness of Eq. (28) [m] (default 2.1e-6 rigid, 1.6e-6 flexible).
        #[arg(long)]
        thickness: Option<f64>,
    },
    /// The paper's study: its four cases in turn (resumable), then the figure set and
    /// paper_comparison.md.
    Paper {
        /// dx = 2 mm and t_end = 1.2 s: a check in minutes instead of the paper's resolution.
        #[arg(long)]
        quick: bool,
        /// Output directory (one folder per case, figures/, paper_comparison.md).
        #[arg(long)]
        out: Option<PathBuf>,
        /// End time of every case [s] (default: the cases' own 4 s, or 1.2 s with --quick).
        #[arg(long)]
        t_end: Option<f64>,
        /// Only (re)write the figures and the table from the runs already there.
        #[arg(long)]
        figures_only: bool,
        /// Run nothing: write the record of the study in --out into this folder (per case
        /// case.toml, run.json, summary.json, series.csv thinned to 10 ms, ends.csv with the
        /// fiber ends at every row (for the modes), fiber.csv at the mode changes; the figures
        /// and the table), small enough to keep in a repository.
        /// `--figures-only --out RECORD` writes its figures and table again.
        #[arg(long, value_name = "DIR", conflicts_with = "figures_only")]
        record: Option<PathBuf>,
        /// Overrides for every case, after the study's own (e.g. `--set time.cfl=0.4`: fewer
        /// steps, see docs/performance.md). Finished cases are kept as they are.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Cases run at the same time, each on threads/jobs worker threads: more throughput
        /// than all threads on one case (a 36,000-particle case uses many cores poorly).
        #[arg(long, default_value_t = 1)]
        jobs: usize,
        /// Worker threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
    },
    /// A parameter sweep: every combination of the spec's axes over a base case, each case
    /// validated before any runs, then run into DIR/<index>-<values>/ (finished cases kept,
    /// interrupted ones resumed, a diverged one reported and the rest run), and DIR/sweep.csv.
    Sweep {
        /// The spec (TOML): `base = "demo"`, `[set]` overrides for every case, `[axes]` the
        /// grid (lists of values, or `{ from, to, count, scale = "linear" | "log" }`).
        spec: PathBuf,
        /// Output directory (default runs/<the spec's file stem>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Cases run at the same time, each on threads/jobs worker threads.
        #[arg(long, default_value_t = 1)]
        jobs: usize,
        /// Worker threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// Run only the case of this index (a task of a cluster job array); sweep.csv is
        /// left to `--collect`.
        #[arg(long, value_name = "INDEX", conflicts_with_all = ["collect", "emit"])]
        only: Option<usize>,
        /// Run nothing: build sweep.csv from the case directories as they are.
        #[arg(long, conflicts_with = "emit")]
        collect: bool,
        /// Run nothing: write DIR/sweep.sbatch, a Slurm job array of one task per case
        /// (each `fibersph sweep SPEC --only $SLURM_ARRAY_TASK_ID`, resumable when requeued).
        #[arg(long, value_parser = ["slurm"])]
        emit: Option<String>,
        /// The Slurm partition of the job array (`--emit slurm`).
        #[arg(long, requires = "emit")]
        partition: Option<String>,
        /// The time limit of each task, HH:MM:SS (`--emit slurm`).
        #[arg(long, requires = "emit")]
        time: Option<String>,
    },
    /// Run a validation case and compare it with its reference.
    Validate {
        #[command(subcommand)]
        which: cmd::validate::ValidateCase,
    },
}

#[derive(Subcommand)]
enum CasesAction {
    /// Print a built-in case as TOML, with every key documented.
    Show { name: String },
    /// Every case key with its unit, default, allowed range and meaning.
    Keys {
        /// As the Markdown of docs/case-keys.md.
        #[arg(long)]
        markdown: bool,
    },
}

fn main() {
    cmd::progress::init_logging();
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run {
            case,
            out,
            set,
            threads,
        } => cmd::run(case, out, set, threads),
        Command::Resume {
            dir,
            set,
            out,
            threads,
        } => cmd::resume(dir, set, out, threads),
        Command::Cases { action } => cmd::cases(action),
        Command::Check { case, set } => cmd::check(case, set),
        Command::Bench {
            steps,
            threads,
            repeat,
            set,
            case,
            from,
            json,
        } => cmd::bench(steps, threads, repeat, set, case, from, json),
        Command::Validate { which } => cmd::validate::validate(which),
        Command::Sweep {
            spec,
            out,
            jobs,
            threads,
            only,
            collect,
            emit,
            partition,
            time,
        } => {
            let what = if collect {
                cmd::sweep::What::Collect
            } else if emit.is_some() {
                cmd::sweep::What::Slurm { partition, time }
            } else {
                cmd::sweep::What::Run { only }
            };
            cmd::sweep::sweep(&spec, out, jobs, threads, what)
        }
        Command::Paper {
            quick,
            out,
            t_end,
            figures_only,
            record,
            set,
            jobs,
            threads,
        } => cmd::paper(quick, out, t_end, figures_only, record, set, jobs, threads),
        Command::Analyze {
            dir,
            smoothing_length,
            u_min,
            u_break,
            thickness,
        } => cmd::analyze(&dir, smoothing_length, u_min, u_break, thickness),
    };
    match result {
        Ok(code) => std::process::exit(code),
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::exit(1);
        }
    }
}
