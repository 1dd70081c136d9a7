//! The `fibersph` command line (README, "Commands"). A thin layer over the library: argument
//! parsing, logging, the progress bar and exit codes (0 success, 1 bad input or I/O error or
//! failed validation, 2 command-line usage error, 3 diverged simulation, 130 interrupted by
//! Ctrl-C or SIGTERM after writing a checkpoint).

use anyhow::{bail, Context, Result};
use clap::{Parser, Subcommand};
use fibersph::case::{self, LoadedCase};
use fibersph::output::runinfo;
use fibersph::pool::on_pool;
use fibersph::run::{self, Progress, RunConfig};
use fibersph::{bench, study, validate, Error};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::sync::{Mutex, OnceLock};
use std::time::Instant;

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
    /// Continue a run from the newest valid checkpoint in its directory.
    Resume {
        dir: PathBuf,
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
        /// Breakpoint of the piecewise fit [m/s] (default: the largest jump of C_D).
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
    /// Run a validation case and compare it with its reference.
    Validate {
        #[command(subcommand)]
        which: ValidateCase,
    },
}

#[derive(Subcommand)]
enum CasesAction {
    /// Print a built-in case as TOML, with every key documented.
    Show { name: String },
}

#[derive(Subcommand)]
enum ValidateCase {
    /// Transient Poiseuille flow (Morris et al. 1997) against the series solution.
    Poiseuille {
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        #[arg(long)]
        threads: Option<usize>,
        /// Allowed L2 error of the binned profile at every time, as a fraction of the steady
        /// centreline velocity [default: per time, 0.001 / 0.001 / 0.0025 / 0.005 / 0.008:
        /// about three times what the built-in case reaches, so a 3 % viscosity error fails]
        #[arg(long)]
        tolerance: Option<f64>,
    },
    /// The paper's channel without a fiber, started from rest by the Eq. (2) ramp, against
    /// the exact laminar start-up solution: the wall force every 0.05 s, the velocity profile,
    /// u_max/u_mean and the transverse agitation near the walls and in the core; a table and
    /// `channel.json` in the run directory. Exit 1 outside the tolerances. At dx = 1 mm
    /// (the default) about 15–20 minutes on 2 cores; `--set domain.dx=2e-3` about 2 minutes.
    Channel {
        /// Overrides, after the validation's own (time.t_end=1.5, output.vtk_every=0,
        /// output.profile_bins = H/dx).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// The run directory (a finished run of the same case is kept, an interrupted one
        /// resumed).
        #[arg(long, default_value = "runs/validate-channel")]
        out: PathBuf,
        /// Compare an existing run directory (a channel case without a fiber) instead of
        /// running.
        #[arg(long, conflicts_with_all = ["set", "out"])]
        from: Option<PathBuf>,
        /// Allowed relative error of the wall force [-].
        #[arg(long, default_value_t = 0.05)]
        tolerance: f64,
        /// The wall force is held to the tolerance from this time on [s] (default 0.3 s at
        /// dx <= 1 mm, 0.5 s at coarser dx).
        #[arg(long)]
        check_from: Option<f64>,
        /// Allowed RMS error of the profile over the bulk speed [-] (at t = 0.5 and 1.0 s).
        #[arg(long, default_value_t = 0.03)]
        profile_tolerance: f64,
        #[arg(long)]
        threads: Option<usize>,
    },
    /// A rigid plate across the channel (the 3.3 cm fiber of the paper held rigid, the porous
    /// layer off) in the first milliseconds of the start-up, against its potential-flow added
    /// mass: the mean drag over 2–10 ms (two acoustic periods of the channel) against
    /// ρ J dU/dt, J = −(2H²/π) ln cos(πL/2H); a table and `added_mass.json` in the run
    /// directory. Exit 1 outside the tolerance. About 3 minutes at dx = 1 mm on 2 cores.
    AddedMass {
        /// Overrides, after the validation's own (fiber.0.constraint=rigid,
        /// porous.enabled=false, time.t_end=0.012, output.sample_every=2e-4,
        /// output.vtk_every=0).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// The built-in case (or TOML file) the plate is taken from.
        #[arg(long, default_value = "paper-flex-3.3")]
        case: String,
        /// The run directory (a finished run of the same case is kept).
        #[arg(long, default_value = "runs/validate-added-mass")]
        out: PathBuf,
        /// Compare an existing run directory instead of running.
        #[arg(long, conflicts_with_all = ["set", "out", "case"])]
        from: Option<PathBuf>,
        /// Allowed relative error of the drag [-] (a particle spacing more or less of plate
        /// changes J by 6 % at dx = 1 mm).
        #[arg(long, default_value_t = 0.1)]
        tolerance: f64,
        #[arg(long)]
        threads: Option<usize>,
    },
    /// dt = "auto" against a smaller acoustic number and the paper's fixed dt on a coupled
    /// case (by default the 3.3 cm fiber, dx = 2 mm, 0.2 m channel, to t = 0.5 s), beside the
    /// run-to-run scatter (the fiber moved by 1e-9 m). About 8 minutes on 2 cores.
    Timestep {
        /// The case (name or TOML file).
        #[arg(long, default_value = "paper-flex-3.3")]
        case: String,
        /// Overrides, after the study's own (domain.dx=2e-3, domain.length=0.2,
        /// time.t_end=0.5, output.vtk_every=0).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// The fixed time step compared [s] (the paper's).
        #[arg(long, default_value_t = 1e-6)]
        dt: f64,
        /// Where the runs go (finished runs of the same case are kept and reused).
        #[arg(long, default_value = "runs/validate-timestep")]
        out: PathBuf,
        /// Window of the drag means [s].
        #[arg(long, default_value_t = 0.1)]
        window: f64,
        /// Allowed relative difference of u_mean and of the mean drag [-] (the coupling
        /// issue's 1 %).
        #[arg(long, default_value_t = 0.01)]
        tolerance: f64,
        #[arg(long)]
        threads: Option<usize>,
    },
    /// One case at several particle spacings (by default the 3.3 cm fiber at dx = 2, 10/7 and
    /// 1 mm to t = 1.5 s; the channel takes dx = 10/k mm): u_mean at the paper's caption times,
    /// the fiber drag and wall force at u_mean = 0.5 / 1.0 / 1.5 m/s, the U-shape exponent,
    /// with the observed order of convergence and the Richardson-extrapolated value beside the
    /// paper's; `resolution.md` and `resolution.json` in the output directory. Hours at
    /// dx = 1 mm: finished runs are kept and interrupted ones resumed.
    Resolution {
        /// The case (name or TOML file).
        #[arg(long, default_value = "paper-flex-3.3")]
        case: String,
        /// The particle spacings [m], comma-separated.
        #[arg(long, value_delimiter = ',', default_values_t = [2e-3, 1e-2 / 7.0, 1e-3])]
        dx: Vec<f64>,
        /// End time of every run [s].
        #[arg(long, default_value_t = 1.5)]
        t_end: f64,
        /// Overrides, after the study's own (domain.dx, time.t_end, output.vtk_every=0).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Where the runs go, one directory per spacing (dx-<µm>um).
        #[arg(long, default_value = "runs/validate-resolution")]
        out: PathBuf,
        #[arg(long)]
        threads: Option<usize>,
    },
    /// Finished (or stopped) runs against a reference run, as the time-step study compares
    /// them: u_mean at every multiple of the window, the drag averaged over the window before
    /// it, and the distance of the first fiber end over the fiber length.
    Compare {
        /// The reference run directory (its case.toml gives the fiber length).
        reference: PathBuf,
        /// The run directories compared with it.
        #[arg(required = true)]
        runs: Vec<PathBuf>,
        /// Window of the drag means and spacing of the marks [s].
        #[arg(long, default_value_t = 0.1)]
        window: f64,
    },
}

/// The progress bar, when one is shown, so that log lines print above it.
static BAR: OnceLock<Mutex<Option<ProgressBar>>> = OnceLock::new();

struct LogWriter(Vec<u8>);

impl std::io::Write for LogWriter {
    fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
        self.0.extend_from_slice(b);
        Ok(b.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

impl Drop for LogWriter {
    fn drop(&mut self) {
        let text = String::from_utf8_lossy(&self.0);
        let text = text.trim_end_matches('\n');
        let guard = BAR.get().and_then(|m| m.lock().ok());
        match guard.as_ref().and_then(|g| g.as_ref()) {
            Some(bar) if !bar.is_hidden() => bar.println(text),
            _ => eprintln!("{text}"),
        }
    }
}

fn init_logging() {
    let filter = tracing_subscriber::EnvFilter::try_from_env("FIBERSPH_LOG")
        // The SVG renderer of the PNG figures logs every glyph it cannot place: errors only.
        .unwrap_or_else(|_| {
            tracing_subscriber::EnvFilter::new("info,usvg=error,resvg=error,tiny_skia=error")
        });
    tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_target(false)
        .with_ansi(std::io::stderr().is_terminal())
        .with_writer(|| LogWriter(Vec::new()))
        .init();
}

fn set_threads(threads: Option<usize>) -> Result<usize> {
    if let Some(n) = threads {
        if n == 0 {
            bail!("--threads must be at least 1");
        }
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
            .context("setting up the thread pool")?;
    }
    Ok(rayon::current_num_threads())
}

fn load(spec: &str, set: &[String]) -> Result<LoadedCase> {
    Ok(case::load(spec, set)?)
}

fn new_bar() -> ProgressBar {
    let bar = if std::io::stderr().is_terminal() {
        ProgressBar::with_draw_target(Some(1000), ProgressDrawTarget::stderr())
    } else {
        ProgressBar::hidden()
    };
    bar.set_style(
        ProgressStyle::with_template("{bar:30.cyan/blue} {percent:>3}% {msg} ETA {eta}")
            .expect("valid template"),
    );
    *BAR.get_or_init(|| Mutex::new(None))
        .lock()
        .expect("bar lock") = Some(bar.clone());
    bar
}

/// The wall time left, from the simulated time `done` [s] that took `elapsed` [s] of wall time
/// and the simulated time `left` [s] (as if the rate held): "left ~1h05m".
fn remaining(elapsed: f64, done: f64, left: f64) -> String {
    if !(done > 0.0 && elapsed > 1.0 && left > 0.0) {
        return String::new();
    }
    let s = (elapsed * left / done).round() as u64;
    if s >= 3600 {
        format!("left ~{}h{:02}m", s / 3600, s % 3600 / 60)
    } else {
        format!("left ~{}m{:02}s", s / 60, s % 60)
    }
}

/// Progress reporting: a bar on a terminal, otherwise one log line per output interval.
struct Reporter {
    bar: ProgressBar,
    start: Instant,
    last_draw: Instant,
    /// Step and time of the first report (a resumed run starts mid-way).
    first: Option<(u64, f64)>,
    /// Prefix of the log lines (cases running side by side log, with their names).
    label: String,
}

impl Reporter {
    fn new() -> Self {
        Self {
            bar: new_bar(),
            start: Instant::now(),
            last_draw: Instant::now(),
            first: None,
            label: String::new(),
        }
    }

    /// Log lines only, each starting with `name`.
    fn labelled(name: &str) -> Self {
        Self {
            bar: ProgressBar::hidden(),
            start: Instant::now(),
            last_draw: Instant::now(),
            first: None,
            label: format!("{name}: "),
        }
    }

    fn update(&mut self, p: &Progress) {
        let (step0, t0) = *self.first.get_or_insert_with(|| {
            self.start = Instant::now();
            (p.step, p.t)
        });
        let elapsed = self.start.elapsed().as_secs_f64();
        let sps = p.step.saturating_sub(step0) as f64 / elapsed.max(1e-9);
        if self.bar.is_hidden() {
            if let Some(s) = &p.sample {
                tracing::info!(
                    "{}t = {:.5} s  step {}  dt = {:.3e} s ({})  u_mean = {:.4e} m/s  {:.0} steps/s  {}",
                    self.label,
                    s.t,
                    p.step,
                    p.dt,
                    p.dt_limit.name(),
                    s.u_mean,
                    sps,
                    remaining(elapsed, p.t - t0, p.t_end - p.t)
                );
            }
            return;
        }
        if self.last_draw.elapsed().as_millis() < 100 {
            return;
        }
        self.last_draw = Instant::now();
        self.bar
            .set_position(((p.t / p.t_end) * 1000.0).clamp(0.0, 1000.0) as u64);
        self.bar.set_message(format!(
            "t = {:.5}/{} s  dt = {:.2e} s ({})  {:.0} steps/s",
            p.t,
            p.t_end,
            p.dt,
            p.dt_limit.name(),
            sps
        ));
    }

    fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

fn cmd_run(
    spec: Option<String>,
    out: Option<PathBuf>,
    set: Vec<String>,
    threads: Option<usize>,
) -> Result<i32> {
    let spec = spec.unwrap_or_else(|| "demo".to_string());
    let loaded = load(&spec, &set)?;
    let threads = set_threads(threads)?;
    let case = loaded.case;
    let name = if case.name.is_empty() {
        "case".to_string()
    } else {
        case.name.clone()
    };
    let out_dir = out.unwrap_or_else(|| {
        let stamp = runinfo::now_utc().replace(['-', ':'], "");
        PathBuf::from("runs").join(format!("{name}-{stamp}"))
    });
    tracing::info!(
        "running {} with {} thread(s) into {}",
        loaded.source_name,
        threads,
        out_dir.display()
    );
    let mut rep = Reporter::new();
    let cfg = RunConfig {
        out_dir: out_dir.clone(),
        threads,
        interrupt: Some(interrupt_flag()),
    };
    let result = on_pool(|| run::run(&case, &cfg, &mut |p| rep.update(p)));
    rep.finish();
    report(result, &out_dir)
}

/// The flag a first Ctrl-C or SIGTERM sets (the run then checkpoints and stops); a second one
/// exits at once with code 130.
fn interrupt_flag() -> Arc<AtomicBool> {
    let flag = Arc::new(AtomicBool::new(false));
    let f = flag.clone();
    let installed = ctrlc::set_handler(move || {
        if f.swap(true, Ordering::SeqCst) {
            std::process::exit(130);
        }
    });
    if let Err(e) = installed {
        tracing::warn!("cannot install the Ctrl-C handler: {e}");
    }
    flag
}

fn cmd_resume(dir: PathBuf, threads: Option<usize>) -> Result<i32> {
    let threads = set_threads(threads)?;
    let mut rep = Reporter::new();
    let cfg = RunConfig {
        out_dir: dir.clone(),
        threads,
        interrupt: Some(interrupt_flag()),
    };
    let result = on_pool(|| run::resume(&cfg, &mut |p| rep.update(p)));
    rep.finish();
    report(result, &dir)
}

fn report(result: Result<run::RunReport, Error>, out_dir: &Path) -> Result<i32> {
    match result {
        Ok(r) => {
            tracing::info!(
                "finished: {} steps in {:.1} s ({:.3e} particle updates/s)",
                r.steps,
                r.wall_s,
                r.particle_updates_per_s
            );
            // The short summary on stdout.
            let s = &r.last;
            println!("finished at t = {:.5} s after {} steps", r.t, r.steps);
            println!("  u_mean          {:.5e} m/s", s.u_mean);
            if let Some(d) = &s.drag {
                println!(
                    "  drag_x          {:.5e} N/m (pressure {:.5e}, viscous {:.5e}; mean over the last sample interval)",
                    d.x, d.pressure_x, d.viscous_x
                );
            }
            if let Some(f) = &s.fiber {
                println!(
                    "  fiber ends      ({:.5e}, {:.5e}) m and ({:.5e}, {:.5e}) m; profile length {:.5e} m",
                    f.end1[0], f.end1[1], f.end2[0], f.end2[1], f.profile_length
                );
            }
            println!("  outputs         {}", r.out_dir.display());
            Ok(0)
        }
        Err(e @ Error::Interrupted { .. }) => {
            eprintln!("{e}");
            Ok(130)
        }
        Err(Error::Diverged(d)) => {
            eprintln!("error: {d}");
            eprintln!(
                "what was written is valid: open {}/blowup_{}.vtp (the particles around particle {}) or the last snapshot in {}/vtk/fluid.pvd; rows up to the divergence are in {}/series.csv",
                out_dir.display(),
                d.step,
                d.particle,
                out_dir.display(),
                out_dir.display()
            );
            Ok(3)
        }
        Err(e) => Err(e.into()),
    }
}

fn cmd_cases(action: Option<CasesAction>) -> Result<i32> {
    match action {
        None => {
            for (name, desc, _) in case::BUILTIN {
                println!("{name:<14} {desc}");
            }
        }
        Some(CasesAction::Show { name }) => match case::builtin(&name) {
            Some(text) => print!("{text}"),
            None => bail!(case::CaseError::Unknown(name)),
        },
    }
    Ok(0)
}

fn cmd_check(spec: String, set: Vec<String>) -> Result<i32> {
    let loaded = load(&spec, &set)?;
    let c = &loaded.case;
    let d = c.derived();
    println!("{}: valid", loaded.source_name);
    println!("  particles        {} fluid + {} wall", d.n_fluid, d.n_wall);
    println!(
        "  dx, h            {:.4e} m, {:.4e} m (support {:.4e} m)",
        c.domain.dx,
        d.h,
        2.0 * d.h
    );
    println!("  particle mass    {:.4e} kg per m of depth", d.mass);
    println!("  nu               {:.4e} m^2/s", d.nu);
    println!(
        "  velocity scale   {:.4e} m/s (min of free acceleration and laminar centreline)",
        d.u_ref
    );
    println!("  Re = U H / nu    {:.4e}", d.reynolds);
    println!("  Mach = U / c     {:.4e}", d.mach);
    println!(
        "  dt limits        acoustic {:.4e} s, viscous {:.4e} s, force {:.4e} s, fiber {:.4e} s",
        d.dt_acoustic, d.dt_viscous, d.dt_force, d.dt_fiber
    );
    println!("  dt               {:.4e} s ({})", d.dt, d.binding.name());
    println!(
        "  steps            about {} (dt along the freely accelerating flow; a drag slows it: fewer)",
        d.steps_estimate
    );
    for (i, f) in d.fibers.iter().enumerate() {
        println!(
            "  fiber {i}          {} particles, spacing {:.4e} m, EI {:.4e} J m, EA {:.4e} N",
            f.particles, f.spacing, f.ei, f.ea
        );
        println!(
            "                   expected tension {:.4e} N/m, stretch {:.3e}; dt limits tension {:.4e} s, bending {:.4e} s",
            f.expected_tension, f.expected_stretch, f.dt_tension, f.dt_bending
        );
    }
    if d.mach > 0.1 {
        println!(
            "  warning: Mach {:.3} > 0.1: density errors ~ Ma^2 = {:.1} %; raise fluid.sound_speed",
            d.mach,
            100.0 * d.mach * d.mach
        );
    }
    if let Some(w) = c.pressure_offset_warning() {
        println!("  warning: {w}");
    }
    Ok(0)
}

fn cmd_bench(
    steps: u64,
    threads: Vec<usize>,
    repeat: usize,
    set: Vec<String>,
    case: Option<String>,
    from: Option<PathBuf>,
    json: bool,
) -> Result<i32> {
    let start = match (&case, &from) {
        (_, Some(dir)) => bench::Start::from_run(dir).map_err(anyhow::Error::msg)?,
        (None, None) => bench::Start::Rest(bench::reference_case(&set)?),
        (Some(spec), None) => bench::Start::Rest(load(spec, &set)?.case),
    };
    let case = start.case();
    let threads = if threads.is_empty() {
        vec![1, 2]
    } else {
        threads
    };
    let isa = fibersph::fluid::batch::Isa::detected().name();
    let mut results = Vec::new();
    for &t in &threads {
        let mut runs = Vec::new();
        for _ in 0..repeat.max(1) {
            runs.push(bench::measure(&start, steps, 20, t).map_err(anyhow::Error::msg)?);
        }
        runs.sort_by(|a, b| a.updates_per_s.total_cmp(&b.updates_per_s));
        let (lo, hi) = (runs[0].updates_per_s, runs[runs.len() - 1].updates_per_s);
        let med = runs[runs.len() / 2].clone();
        let ph = &med.phase_per_step_s;
        let mem_mb = med.peak_memory_bytes.map(|b| b as f64 / 1e6);
        if !json {
            println!(
                "fibersph-{} case={} threads={} isa={} particles={} steps={} wall_s={:.2} updates_per_s={:.3e} (min {:.3e}, max {:.3e}, {} runs)",
                fibersph::VERSION, case.name, t, isa, med.n_fluid, steps, med.wall_s, med.updates_per_s, lo, hi, runs.len()
            );
            println!(
                "  per step [us]: neighbors {:.1} ({} builds, {:.2} pairs/particle), density {:.1}, forces {:.1}, fiber {:.1}, integrate {:.1}; peak memory {}",
                ph.neighbors * 1e6, med.pair_list_builds, med.pairs_per_particle, ph.density * 1e6, ph.forces * 1e6,
                ph.fiber * 1e6, ph.integrate * 1e6,
                mem_mb.map_or("n/a".to_string(), |m| format!("{m:.1} MB")),
            );
        }
        results.push(serde_json::json!({
            "case": case.name, "threads": t, "isa": isa, "particles": med.n_fluid,
            "particles_total": med.n_total, "steps": steps, "wall_s": med.wall_s,
            "updates_per_s": med.updates_per_s, "updates_per_s_min": lo,
            "updates_per_s_max": hi, "runs": runs.len(), "phase_per_step_s": ph,
            "pair_list_builds": med.pair_list_builds,
            "pairs_per_particle": med.pairs_per_particle, "peak_memory_bytes": med.peak_memory_bytes,
        }));
    }
    if json {
        println!("{}", serde_json::to_string_pretty(&results)?);
    }
    Ok(0)
}

/// What became of one case of a study, for the command line: interruption and divergence
/// reported, with their exit code.
enum StudyCase {
    /// Finished earlier: kept.
    Kept,
    Ran(Box<run::RunReport>),
    /// Interrupted or diverged, reported; the exit code.
    Stopped(i32),
}

/// Runs one case of a study into `dir` ([`study::run_case`]), saying first what it does with
/// it, with a progress bar.
fn study_case(
    name: &str,
    dir: &Path,
    threads: usize,
    interrupt: &Arc<AtomicBool>,
    fresh: impl FnOnce() -> Result<case::Case, Error>,
) -> Result<StudyCase> {
    study_case_with(name, dir, threads, interrupt, Reporter::new(), fresh)
}

/// [`study_case`] with the given progress reporter.
fn study_case_with(
    name: &str,
    dir: &Path,
    threads: usize,
    interrupt: &Arc<AtomicBool>,
    mut rep: Reporter,
    fresh: impl FnOnce() -> Result<case::Case, Error>,
) -> Result<StudyCase> {
    let state = study::state_of(dir);
    eprintln!("{name}: {}", state.doing());
    let outcome = study::run_case(
        dir,
        state,
        threads,
        interrupt,
        &mut |p| rep.update(p),
        fresh,
    );
    rep.finish();
    Ok(match outcome? {
        study::Outcome::Kept => StudyCase::Kept,
        study::Outcome::Ran(r) => StudyCase::Ran(r),
        study::Outcome::Stopped(e) => StudyCase::Stopped(report(Err(e), dir)?),
    })
}

fn cmd_paper(
    quick: bool,
    out: Option<PathBuf>,
    t_end: Option<f64>,
    figures_only: bool,
    extra: Vec<String>,
    jobs: usize,
    threads: Option<usize>,
) -> Result<i32> {
    use fibersph::paper;
    if jobs == 0 {
        bail!("--jobs must be at least 1");
    }
    let out = out
        .unwrap_or_else(|| PathBuf::from("runs").join(if quick { "paper-quick" } else { "paper" }));
    let threads = set_threads(threads)?;
    let mut set = paper::overrides(quick, t_end);
    set.extend(extra);
    if !figures_only {
        let interrupt = interrupt_flag();
        let fresh = |name: &str| -> Result<case::Case, Error> { Ok(case::load(name, &set)?.case) };
        let said = |name: &str, outcome: &StudyCase| {
            if let StudyCase::Ran(r) = outcome {
                eprintln!(
                    "{name}: finished at t = {:.4} s, u_mean = {:.4} m/s ({:.0} s)",
                    r.t, r.last.u_mean, r.wall_s
                );
            }
        };
        let jobs = jobs.min(paper::CASES.len());
        if jobs == 1 {
            for name in paper::CASES {
                let outcome =
                    study_case(name, &out.join(name), threads, &interrupt, || fresh(name))?;
                said(name, &outcome);
                // Interrupted or diverged: said so; stop (a rerun resumes).
                if let StudyCase::Stopped(code) = outcome {
                    return Ok(code);
                }
            }
        } else {
            eprintln!(
                "{jobs} cases at a time, {} thread(s) each",
                (threads / jobs).max(1)
            );
            let outcomes =
                study::side_by_side(paper::CASES.len(), jobs, threads, &interrupt, |i, per| {
                    let name = paper::CASES[i];
                    let rep = Reporter::labelled(name);
                    let outcome =
                        study_case_with(name, &out.join(name), per, &interrupt, rep, || {
                            fresh(name)
                        });
                    if let Ok(o) = &outcome {
                        said(name, o);
                    }
                    outcome
                })?;
            for outcome in outcomes.into_iter().flatten() {
                if let StudyCase::Stopped(code) = outcome? {
                    return Ok(code);
                }
            }
            // A case not started (interrupted before its turn) leaves no figures either.
            if interrupt.load(Ordering::SeqCst) {
                return Ok(130);
            }
        }
    }
    let files = paper::figures_and_table(&out, quick)?;
    println!("paper study in {}:", out.display());
    for f in files {
        println!("  {}", f.display());
    }
    Ok(0)
}

fn cmd_analyze(
    dir: &Path,
    smoothing_length: f64,
    u_min: f64,
    u_break: Option<f64>,
    thickness: Option<f64>,
) -> Result<i32> {
    if !(smoothing_length > 0.0 && smoothing_length.is_finite()) {
        anyhow::bail!("--smoothing-length must be a positive time in s, got {smoothing_length}");
    }
    let opt = fibersph::analysis::Options {
        smoothing_length,
        u_min,
        u_break,
        thickness,
        ..Default::default()
    };
    let r = fibersph::analysis::analyze(dir, &opt)?;
    println!(
        "analysed {} ({} samples, t = {:.4} s, u_mean = {:.4} m/s)",
        dir.display(),
        r.samples,
        r.t_last,
        r.u_last
    );
    if let Some(d) = &r.drag {
        let show = |name: &str, f: &Option<fibersph::analysis::fit::PowerFit>| {
            match f {
            Some(f) => println!(
                "  {name:<22} D = {:.4e} U^{:.3} (± {:.3}), R² = {:.4}, {} points, U = {:.3}-{:.3} m/s",
                f.alpha, f.beta, f.beta_se, f.r2, f.n, f.u_min, f.u_max
            ),
            None => println!("  {name:<22} (too few points)"),
        }
        };
        show("drag fit", &d.fit);
        if let Some(b) = d.u_break {
            println!(
                "  breakpoint             U = {b:.3} m/s ({})",
                if d.u_break_detected {
                    "largest jump of C_D"
                } else {
                    "given"
                }
            );
        }
        show("below the breakpoint", &d.fit_below);
        show("above the breakpoint", &d.fit_above);
        show("drag per unit length", &d.fit_per_length);
        println!(
            "  final                  drag {:.4e} N/m, C_D {:.4}, profile length {:.4e} m",
            d.final_drag, d.final_drag_coefficient, d.final_profile_length
        );
    }
    for m in &r.modes {
        println!(
            "  mode {:<10} from t = {:.4} s (u_mean = {:.4} m/s){}",
            m.mode.name(),
            m.t_start,
            m.u_start,
            m.frequency_hz
                .map_or(String::new(), |f| format!(", {f:.2} Hz")),
        );
    }
    if let Some(o) = r.shedding_onset {
        println!(
            "  shedding onset         t = {:.4} s, u_mean = {:.4} m/s",
            o.t, o.u
        );
    }
    println!(
        "  wrote {}/summary.json and {} figures in {}/figures/ (SVG, PNG, and the CSV of each)",
        dir.display(),
        r.figures.len(),
        dir.display()
    );
    Ok(0)
}

fn cmd_validate(which: ValidateCase) -> Result<i32> {
    match which {
        ValidateCase::Poiseuille {
            set,
            threads,
            tolerance,
        } => {
            let loaded = load("poiseuille", &set)?;
            set_threads(threads)?;
            let case = loaded.case;
            let mut rep = Reporter::new();
            let t_end = case.time.t_end;
            let mut step = 0u64;
            if let Some(tol) = tolerance {
                if !(tol.is_finite() && tol > 0.0) {
                    bail!("--tolerance must be a positive number, got {tol}");
                }
            }
            let checks: Vec<(f64, f64)> = validate::POISEUILLE_CHECKS
                .iter()
                .map(|&(t, tol)| (t, tolerance.unwrap_or(tol)))
                .collect();
            let checks = on_pool(|| {
                validate::poiseuille(&case, &checks, &mut |t| {
                    step += 1;
                    if step.is_multiple_of(200) {
                        rep.update(&Progress {
                            t,
                            t_end,
                            step,
                            dt: 0.0,
                            dt_limit: case::DtLimit::Fixed,
                            sample: None,
                        });
                    }
                })
            })?;
            rep.finish();
            println!(
                "Poiseuille flow (Morris 1997), L2 error of the binned u_x(y) / (F L^2 / 8 nu)"
            );
            println!(
                "{:>12} {:>12} {:>10} {:>10} {:>8}",
                "t target [s]", "t [s]", "L2 / V0", "tolerance", "result"
            );
            let mut ok = true;
            for c in &checks {
                let tt = if c.t_target.is_infinite() {
                    "steady".to_string()
                } else {
                    format!("{:.4}", c.t_target)
                };
                println!(
                    "{:>12} {:>12.5} {:>10.4} {:>10} {:>8}",
                    tt,
                    c.t,
                    c.l2_rel,
                    c.tolerance,
                    if c.passed() { "pass" } else { "FAIL" }
                );
                ok &= c.passed();
            }
            println!("{}", if ok { "passed" } else { "FAILED" });
            Ok(if ok { 0 } else { 1 })
        }
        ValidateCase::Timestep {
            case,
            set,
            dt,
            out,
            window,
            tolerance,
            threads,
        } => cmd_validate_timestep(&case, set, dt, &out, window, tolerance, threads),
        ValidateCase::Resolution {
            case,
            dx,
            t_end,
            set,
            out,
            threads,
        } => cmd_validate_resolution(&case, &dx, t_end, set, &out, threads),
        ValidateCase::Compare {
            reference,
            runs,
            window,
        } => cmd_validate_compare(&reference, &runs, window),
        ValidateCase::AddedMass {
            set,
            case,
            out,
            from,
            tolerance,
            threads,
        } => cmd_validate_added_mass(&case, set, &out, from.as_deref(), tolerance, threads),
        ValidateCase::Channel {
            set,
            out,
            from,
            tolerance,
            check_from,
            profile_tolerance,
            threads,
        } => cmd_validate_channel(
            set,
            &out,
            from.as_deref(),
            (tolerance, check_from, profile_tolerance),
            threads,
        ),
    }
}

/// Whether `dir` holds a run of a case other than `case` ([`study::holds_another_case`]);
/// says so on stderr.
fn holds_another_case(dir: &Path, case: &case::Case) -> bool {
    let other = study::holds_another_case(dir, case);
    if other {
        eprintln!(
            "error: {} holds a run of another case; choose another --out or remove it",
            dir.display()
        );
    }
    other
}

/// `fibersph validate channel`: runs (or takes) the channel without a fiber and compares it
/// with the exact start-up solution ([`fibersph::validate::channel`]).
fn cmd_validate_channel(
    set: Vec<String>,
    out: &Path,
    from: Option<&Path>,
    (tolerance, check_from, profile_tolerance): (f64, Option<f64>, f64),
    threads: Option<usize>,
) -> Result<i32> {
    use fibersph::validate::channel::{compare, Tolerances};
    for (name, v) in [
        ("--tolerance", tolerance),
        ("--profile-tolerance", profile_tolerance),
    ] {
        if !(v > 0.0 && v.is_finite()) {
            anyhow::bail!("{name} must be a positive fraction, got {v}");
        }
    }
    let dir = match from {
        Some(d) => d.to_path_buf(),
        None => {
            let threads = set_threads(threads)?;
            let mut own: Vec<String> = ["time.t_end=1.5", "output.vtk_every=0"]
                .iter()
                .map(|s| s.to_string())
                .collect();
            // One profile bin per particle spacing, from the case as the user sets it.
            let probe = load("channel", &[own.clone(), set.clone()].concat())?.case;
            let bins = (probe.domain.height / probe.domain.dx).round() as u64;
            own.push(format!("output.profile_bins={bins}"));
            own.extend(set);
            let case = load("channel", &own)?.case;
            if !case.fiber.is_empty() {
                anyhow::bail!("the channel validation runs without a fiber");
            }
            if let Some(code) =
                run_validation_case("channel", out, threads, &interrupt_flag(), &case)?
            {
                return Ok(code);
            }
            out.to_path_buf()
        }
    };
    let rep = compare(&dir, |tol: &mut Tolerances| {
        tol.wall_force = tolerance;
        tol.profile = profile_tolerance;
        if let Some(t) = check_from {
            tol.wall_force_from = t;
        }
    })?;
    print!("{}", fibersph::validate::channel::table(&rep));
    write_report(&dir.join("channel.json"), &rep, rep.passed)
}

/// Runs `case` into `out` for the validation `name` ([`study_case`]: a finished run of the
/// same case is kept, an interrupted one resumed), stopping when `interrupt` is set.
/// `Some(code)` when the caller must stop with that exit code: `out` holds another case, or
/// the run was interrupted or diverged.
fn run_validation_case(
    name: &str,
    out: &Path,
    threads: usize,
    interrupt: &Arc<AtomicBool>,
    case: &case::Case,
) -> Result<Option<i32>> {
    if holds_another_case(out, case) {
        return Ok(Some(2));
    }
    Ok(
        match study_case(name, out, threads, interrupt, || Ok(case.clone()))? {
            StudyCase::Stopped(code) => Some(code),
            _ => None,
        },
    )
}

/// Writes a validation's report to `path` as JSON, says so, and gives the exit code: 0 when
/// it `passed`, 1 otherwise.
fn write_report(path: &Path, report: &impl serde::Serialize, passed: bool) -> Result<i32> {
    fibersph::output::write_atomic(path, serde_json::to_string_pretty(report)?.as_bytes())
        .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    println!("written: {}", path.display());
    Ok(if passed { 0 } else { 1 })
}

/// `fibersph validate added-mass`: runs (or takes) the rigid plate across the channel and
/// compares its early drag with the added mass ([`fibersph::validate::added_mass`]).
fn cmd_validate_added_mass(
    case_name: &str,
    set: Vec<String>,
    out: &Path,
    from: Option<&Path>,
    tolerance: f64,
    threads: Option<usize>,
) -> Result<i32> {
    use fibersph::validate::added_mass::{compare, table, unsuitable, WINDOW};
    if !(tolerance > 0.0 && tolerance.is_finite()) {
        bail!("--tolerance must be a positive fraction, got {tolerance}");
    }
    let dir = match from {
        Some(d) => d.to_path_buf(),
        None => {
            let threads = set_threads(threads)?;
            let mut own: Vec<String> = [
                "fiber.0.constraint=rigid",
                "porous.enabled=false",
                "time.t_end=0.012",
                "output.sample_every=2e-4",
                "output.vtk_every=0",
            ]
            .iter()
            .map(|s| s.to_string())
            .collect();
            own.extend(set);
            let case = load(case_name, &own)?.case;
            if let Some(why) = unsuitable(&case) {
                bail!("{case_name}: {why}");
            }
            if case.time.t_end < WINDOW.1 {
                bail!(
                    "time.t_end = {} s ends before the comparison window ({} – {} s)",
                    case.time.t_end,
                    WINDOW.0,
                    WINDOW.1
                );
            }
            if let Some(code) =
                run_validation_case("added-mass", out, threads, &interrupt_flag(), &case)?
            {
                return Ok(code);
            }
            out.to_path_buf()
        }
    };
    let rep = compare(&dir, WINDOW, tolerance)?;
    print!("{}", table(&rep));
    write_report(&dir.join("added_mass.json"), &rep, rep.passed)
}

/// The column heads of [`print_differences`].
fn print_differences_header() {
    println!(
        "{:>10} {:>7} {:>10} {:>9} {:>11} {:>9} {:>10}",
        "variant", "t [s]", "u [m/s]", "du", "drag [N/m]", "ddrag", "end / L"
    );
}

/// One line per mark: the variant's u_mean and mean drag, their differences from the
/// reference, and the fiber end's distance over L.
fn print_differences(d: &[fibersph::validate::timestep::Difference]) {
    for x in d {
        println!(
            "{:>10} {:>7.3} {:>10.5} {:>+8.2}% {:>11.4} {:>+8.2}% {:>10.4}",
            x.variant,
            x.t,
            x.u,
            100.0 * x.du(),
            x.drag,
            100.0 * x.ddrag(),
            x.end_shift
        );
    }
}

/// The largest differences of each variant from the reference `what`.
fn print_largest(what: &str, window: f64, summary: &[(String, (f64, f64, f64))]) {
    println!("largest differences from {what} (u_mean, drag over {window} s, fiber end / L):");
    for (name, (du, dd, de)) in summary {
        println!(
            "  {name:>10}: {:.2} %, {:.2} %, {:.4}",
            100.0 * du,
            100.0 * dd,
            de
        );
    }
}

/// `fibersph validate compare`: runs against a reference run (see
/// [`fibersph::validate::timestep::compare`]).
fn cmd_validate_compare(reference: &Path, runs: &[PathBuf], window: f64) -> Result<i32> {
    use fibersph::analysis::Table;
    use fibersph::validate::timestep::{compare, worst};
    if !(window > 0.0 && window.is_finite()) {
        anyhow::bail!("--window must be a positive time in s, got {window}");
    }
    let case = load(&reference.join("case.toml").to_string_lossy(), &[])?.case;
    let Some(fiber) = case.fiber.first() else {
        anyhow::bail!(
            "{}: the comparison needs a case with a fiber (it compares the fiber's end)",
            reference.join("case.toml").display()
        );
    };
    let reference_table = Table::read(&reference.join("series.csv"))?;
    let t_last = reference_table.col("t")?.last().copied().unwrap_or(0.0);
    let marks: Vec<f64> = (1..)
        .map(|k| k as f64 * window)
        .take_while(|t| *t <= t_last + 0.5 * window)
        .collect();
    println!(
        "runs against {} (fiber length {} m, marks every {window} s)",
        reference.display(),
        fiber.length
    );
    print_differences_header();
    let mut summary = Vec::new();
    for run in runs {
        let name = run
            .file_name()
            .map_or_else(|| run.display().to_string(), |n| n.to_string_lossy().into());
        let d = compare(
            &name,
            &reference_table,
            &Table::read(&run.join("series.csv"))?,
            &marks,
            window,
            fiber.length,
        )?;
        print_differences(&d);
        summary.push((name, worst(&d)));
    }
    print_largest(&reference.display().to_string(), window, &summary);
    Ok(0)
}

/// `fibersph validate timestep` (see [`fibersph::validate::timestep`]).
fn cmd_validate_timestep(
    spec: &str,
    set: Vec<String>,
    dt: f64,
    out: &Path,
    window: f64,
    tolerance: f64,
    threads: Option<usize>,
) -> Result<i32> {
    use fibersph::analysis::Table;
    use fibersph::validate::timestep::{compare, worst, NUDGE};
    let threads = set_threads(threads)?;
    let mut base: Vec<String> = [
        "domain.dx=2e-3",
        "domain.length=0.2",
        "time.t_end=0.5",
        "output.vtk_every=0",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    base.extend(set);
    let reference = load(spec, &base)?.case;
    let Some(fiber) = reference.fiber.first() else {
        eprintln!("error: {spec}: the time-step study needs a case with a fiber");
        return Ok(2);
    };
    let fiber_length = fiber.length;
    let with = |extra: &str| -> Result<case::Case> {
        let mut s = base.clone();
        s.push(extra.to_string());
        Ok(load(spec, &s)?.case)
    };
    let mut nudged = reference.clone();
    nudged.fiber[0].center[0] += NUDGE;
    let variants = [
        ("auto", reference.clone()),
        ("scatter", nudged),
        (
            "cfl-half",
            with(&format!("time.cfl={}", 0.5 * reference.time.cfl))?,
        ),
        ("dt-fixed", with(&format!("time.dt={dt}"))?),
    ];
    let interrupt = interrupt_flag();
    for (name, case) in &variants {
        if let Some(code) = run_validation_case(name, &out.join(name), threads, &interrupt, case)? {
            return Ok(code);
        }
    }
    let table = |name: &str| Table::read(&out.join(name).join("series.csv"));
    let reference_table = table("auto")?;
    let t_end = reference.time.t_end;
    let marks: Vec<f64> = (1..)
        .map(|k| k as f64 * window)
        .take_while(|t| *t <= t_end + 1e-9)
        .collect();
    println!(
        "time-step study of {spec} (dx = {} m, to t = {t_end} s): each run against dt = auto",
        reference.domain.dx
    );
    print_differences_header();
    let mut all = Vec::new();
    let mut summary = Vec::new();
    for (name, _) in &variants[1..] {
        let d = compare(
            name,
            &reference_table,
            &table(name)?,
            &marks,
            window,
            fiber_length,
        )?;
        print_differences(&d);
        summary.push((name.to_string(), worst(&d)));
        all.extend(d);
    }
    print_largest("dt = auto", window, &summary);
    let fixed = summary.iter().find(|s| s.0 == "dt-fixed").map(|s| s.1);
    let scatter = summary.iter().find(|s| s.0 == "scatter").map(|s| s.1);
    let ok = fixed.is_some_and(|(du, dd, _)| du < tolerance && dd < tolerance);
    if let (Some(_), Some(s)) = (fixed, scatter) {
        println!(
            "dt = {dt:e} s against auto: {} the {:.0} % asked; the scatter alone (fiber moved \
             {NUDGE:e} m) gives {:.2} % / {:.2} %",
            if ok { "within" } else { "NOT within" },
            100.0 * tolerance,
            100.0 * s.0,
            100.0 * s.1
        );
    }
    let json = serde_json::json!({
        "case": spec,
        "window_s": window,
        "tolerance": tolerance,
        "dt_fixed_s": dt,
        "differences": all,
        "within_tolerance": ok,
    });
    let path = out.join("timestep.json");
    std::fs::write(
        &path,
        serde_json::to_string_pretty(&json).expect("serialisable"),
    )
    .map_err(|e| fibersph::Error::io(&path, e))?;
    println!("wrote {}", path.display());
    Ok(if ok { 0 } else { 1 })
}

/// `fibersph validate resolution`: the case at each spacing, then the study
/// ([`fibersph::validate::resolution`]).
fn cmd_validate_resolution(
    spec: &str,
    dx: &[f64],
    t_end: f64,
    set: Vec<String>,
    out: &Path,
    threads: Option<usize>,
) -> Result<i32> {
    use fibersph::validate::resolution::study;
    if dx.is_empty() {
        anyhow::bail!("--dx: give at least one spacing in m");
    }
    if let Some(bad) = dx.iter().find(|d| !(**d > 0.0 && d.is_finite())) {
        anyhow::bail!("--dx: every spacing must be a positive length in m, got {bad}");
    }
    if !(t_end > 0.0 && t_end.is_finite()) {
        anyhow::bail!("--t-end must be a positive time in s, got {t_end}");
    }
    let threads = set_threads(threads)?;
    // Every case is checked before any runs.
    let mut cases = Vec::new();
    for &h in dx {
        let mut s = vec![
            format!("domain.dx={h}"),
            format!("time.t_end={t_end}"),
            "output.vtk_every=0".to_string(),
        ];
        s.extend(set.iter().cloned());
        let case = load(spec, &s)?.case;
        let dir = out.join(format!("dx-{:.0}um", h * 1e6));
        if holds_another_case(&dir, &case) {
            return Ok(2);
        }
        cases.push((dir, case));
    }
    if dx.len() < 3 {
        eprintln!("note: fewer than three spacings: no order of convergence or extrapolation");
    }
    let interrupt = interrupt_flag();
    for (dir, case) in &cases {
        let name = dir
            .file_name()
            .map_or(String::new(), |n| n.to_string_lossy().into_owned());
        if let StudyCase::Stopped(code) =
            study_case(&name, dir, threads, &interrupt, || Ok(case.clone()))?
        {
            return Ok(code);
        }
    }
    let dirs: Vec<PathBuf> = cases.iter().map(|c| c.0.clone()).collect();
    let st = study(&cases[0].1.name, &dirs)?;
    let table = st.markdown();
    println!("resolution study of {spec} to t = {t_end} s\n\n{table}");
    let md = out.join("resolution.md");
    let text = format!(
        "# Resolution study of {spec} to t = {t_end} s\n\nOrder, extrapolation and GCI from the \
         three finest runs (Celik et al. 2008); drag and wall force averaged over {} s about \
         the time u_mean crosses each velocity.\n\n{table}",
        fibersph::validate::resolution::WINDOW
    );
    std::fs::write(&md, text).map_err(|e| fibersph::Error::io(&md, e))?;
    let json = out.join("resolution.json");
    std::fs::write(
        &json,
        serde_json::to_string_pretty(&st).expect("serialisable"),
    )
    .map_err(|e| fibersph::Error::io(&json, e))?;
    println!("wrote {} and {}", md.display(), json.display());
    Ok(0)
}

fn main() {
    init_logging();
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run {
            case,
            out,
            set,
            threads,
        } => cmd_run(case, out, set, threads),
        Command::Resume { dir, threads } => cmd_resume(dir, threads),
        Command::Cases { action } => cmd_cases(action),
        Command::Check { case, set } => cmd_check(case, set),
        Command::Bench {
            steps,
            threads,
            repeat,
            set,
            case,
            from,
            json,
        } => cmd_bench(steps, threads, repeat, set, case, from, json),
        Command::Validate { which } => cmd_validate(which),
        Command::Paper {
            quick,
            out,
            t_end,
            figures_only,
            set,
            jobs,
            threads,
        } => cmd_paper(quick, out, t_end, figures_only, set, jobs, threads),
        Command::Analyze {
            dir,
            smoothing_length,
            u_min,
            u_break,
            thickness,
        } => cmd_analyze(&dir, smoothing_length, u_min, u_break, thickness),
    };
    match result {
        Ok(code) => std::process::exit(code),
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::exit(1);
        }
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn remaining_time_is_the_rate_so_far_carried_to_the_end() {
        // 0.1 s simulated in 60 s of wall time, 0.5 s to go: 300 s.
        assert_eq!(super::remaining(60.0, 0.1, 0.5), "left ~5m00s");
        assert_eq!(super::remaining(3600.0, 0.5, 0.6), "left ~1h12m");
        // Nothing to say before any progress, in the first second, or at the end.
        assert_eq!(super::remaining(60.0, 0.0, 0.5), "");
        assert_eq!(super::remaining(0.5, 0.1, 0.5), "");
        assert_eq!(super::remaining(60.0, 0.1, 0.0), "");
    }
}
