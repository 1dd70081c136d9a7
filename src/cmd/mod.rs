//! The commands' handlers (compiled into the binary only): each parses nothing, calls the
//! library and prints what it returns, and gives the exit code (see `main.rs`).

pub mod progress;
pub mod sweep;
pub mod validate;

use crate::CasesAction;
use anyhow::{bail, Context, Result};
use fibersph::case::{self, LoadedCase};
use fibersph::output::runinfo;
use fibersph::pool::on_pool;
use fibersph::run::{self, Progress, RunConfig};
use fibersph::{bench, study, Error};
use progress::Reporter;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// Sets up the global thread pool with `threads` (default: all cores); the count.
pub fn set_threads(threads: Option<usize>) -> Result<usize> {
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

/// The case `spec` with the overrides `set`.
pub fn load(spec: &str, set: &[String]) -> Result<LoadedCase> {
    Ok(case::load(spec, set)?)
}

/// `fibersph run`: the case (default `demo`) into `out` (default runs/<case>-<UTC stamp>).
pub fn run(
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
    refuse_a_run_directory(&out_dir)?;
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

/// A new run is not written into a directory that holds one: its files would be overwritten
/// and mixed with the old run's (a divergence snapshot, checkpoints, snapshots past the new
/// end). The message says how to continue or branch the old run instead.
fn refuse_a_run_directory(dir: &Path) -> Result<()> {
    if !dir.join("case.toml").exists() && !dir.join("run.json").exists() {
        return Ok(());
    }
    let info = std::fs::read_to_string(dir.join("run.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok());
    let state = match info {
        Some(i) => format!(
            " (status {}, t = {} s of {} s)",
            i["status"].as_str().unwrap_or("unknown"),
            i["t"],
            i["t_end"]
        ),
        None => String::new(),
    };
    let d = dir.display();
    bail!(
        "{d} already holds a run{state}; a new run there would overwrite it. Continue it with \
         `fibersph resume {d}` (with `--set time.t_end=...` to run on), branch it with \
         `fibersph resume {d} --out NEW [--set KEY=VALUE]`, or choose another --out \
         (or remove the directory)"
    )
}

/// The flag a first Ctrl-C or SIGTERM sets (the run then checkpoints and stops); a second one
/// exits at once with code 130.
pub fn interrupt_flag() -> Arc<AtomicBool> {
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

/// `fibersph resume`: the run in `dir` from its newest valid checkpoint, with the keys of
/// `set` changed, into `out` if given (a branch).
pub fn resume(
    dir: PathBuf,
    set: Vec<String>,
    out: Option<PathBuf>,
    threads: Option<usize>,
) -> Result<i32> {
    let threads = set_threads(threads)?;
    let mut rep = Reporter::new();
    let (out_dir, from) = match out {
        Some(out) => (out, Some(dir)),
        None => (dir, None),
    };
    let cfg = RunConfig {
        out_dir: out_dir.clone(),
        threads,
        interrupt: Some(interrupt_flag()),
    };
    let how = run::Continuation { set, from };
    let result = on_pool(|| run::resume_with(&cfg, &how, &mut |p| rep.update(p)));
    rep.finish();
    report(result, &out_dir)
}

/// Says how a run ended (the summary on stdout, or the interruption or divergence on
/// stderr) and gives the exit code: 0, 130 interrupted, 3 diverged.
pub fn report(result: Result<run::RunReport, Error>, out_dir: &Path) -> Result<i32> {
    match result {
        Ok(r) => {
            tracing::info!(
                "finished: {} steps in {:.1} s ({:.3e} particle updates/s)",
                r.steps,
                r.wall_s,
                r.particle_updates_per_s
            );
            print!("{}", r.summary());
            Ok(0)
        }
        Err(e @ Error::Interrupted { .. }) => {
            eprintln!("{e}");
            Ok(130)
        }
        Err(Error::Diverged(d)) => {
            eprintln!("error: {d}");
            eprintln!("{}", run::divergence_hint(out_dir, &d));
            Ok(3)
        }
        Err(e) => Err(e.into()),
    }
}

/// `fibersph cases [show NAME]`.
pub fn cases(action: Option<CasesAction>) -> Result<i32> {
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
        Some(CasesAction::Keys { markdown }) => match markdown {
            true => print!("{}", case::keys::markdown()),
            false => print!("{}", case::keys::text()),
        },
    }
    Ok(0)
}

/// `fibersph check`: the case is valid, and its derived quantities.
pub fn check(spec: String, set: Vec<String>) -> Result<i32> {
    let loaded = load(&spec, &set)?;
    println!("{}: valid", loaded.source_name);
    print!("{}", loaded.case.check_text());
    Ok(0)
}

/// `fibersph bench`: each thread count's median rate, as text or JSON.
pub fn bench(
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
    let threads = if threads.is_empty() {
        vec![1, 2]
    } else {
        threads
    };
    let results = bench::measure_all(&start, steps, &threads, repeat, &mut |m| {
        if !json {
            print!("{}", m.text());
        }
    })
    .map_err(anyhow::Error::msg)?;
    if json {
        let all: Vec<_> = results.iter().map(|m| m.json()).collect();
        println!("{}", serde_json::to_string_pretty(&all)?);
    } else if let Some(best) = results
        .iter()
        .max_by(|a, b| a.median.updates_per_s.total_cmp(&b.median.updates_per_s))
    {
        print!(
            "{}",
            bench::paper_projection(best.median.updates_per_s, &set)?.text()
        );
    }
    Ok(0)
}

/// The command line's [`study::Observer`]: what a study does with each case on stderr, a bar
/// (or, side by side, labelled log lines) while it runs, the end of each run.
pub struct Say;

impl study::Observer for Say {
    fn progress(&self, name: &str, alone: bool) -> Box<dyn FnMut(&Progress) + Send> {
        let mut rep = if alone {
            Reporter::new()
        } else {
            Reporter::labelled(name)
        };
        Box::new(move |p| rep.update(p))
    }
    fn starting(&self, name: &str, state: study::CaseState) {
        eprintln!("{name}: {}", state.doing());
    }
    fn ended(&self, name: &str, outcome: &study::Outcome) {
        if let study::Outcome::Ran(r) = outcome {
            eprintln!(
                "{name}: finished at t = {:.4} s, u_mean = {:.4} m/s ({:.0} s)",
                r.t, r.last.u_mean, r.wall_s
            );
        }
    }
}

/// Runs the study's `cases` (name, directory) [`study::run_cases`], `jobs` at a time, and
/// gives the exit code to stop with, if any: the stopped case's (reported), or 130 when
/// interrupted before a case started.
pub fn run_study(
    cases: &[(String, PathBuf)],
    jobs: usize,
    threads: usize,
    interrupt: &Arc<AtomicBool>,
    fresh: impl Fn(usize) -> Result<case::Case, Error> + Sync,
) -> Result<Option<i32>> {
    Ok(
        match study::run_cases(cases, jobs, threads, interrupt, &Say, fresh)? {
            study::Ended::Finished => None,
            study::Ended::Stopped(i, e) => Some(report(Err(e), &cases[i].1)?),
            study::Ended::Interrupted => Some(130),
        },
    )
}

/// `fibersph paper`: the four cases (kept, resumed or run; `jobs` at a time), then the
/// figures and the comparison table; with `record`, nothing run: the record of the study in
/// `out` written there.
#[allow(clippy::too_many_arguments)]
pub fn paper(
    quick: bool,
    out: Option<PathBuf>,
    t_end: Option<f64>,
    figures_only: bool,
    record: Option<PathBuf>,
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
    // Neither the record nor the figures alone run anything: a folder without a case would
    // give an empty table.
    let no_study = || {
        !paper::CASES
            .iter()
            .any(|n| out.join(n).join("series.csv").is_file())
    };
    let what = "a folder per case with its series.csv, written by `fibersph paper --out DIR` \
                or `--record`";
    if let Some(record) = record {
        if no_study() {
            bail!("{}: no case of the study there ({what})", out.display());
        }
        let files = paper::write_record(&out, &record)?;
        println!("record of {} in {}:", out.display(), record.display());
        for f in files {
            println!("  {}", f.display());
        }
        return Ok(0);
    }
    let threads = set_threads(threads)?;
    let mut set = paper::overrides(quick, t_end);
    set.extend(extra);
    if figures_only && no_study() {
        bail!(
            "--figures-only: {}: no case of the study there to draw from ({what})",
            out.display()
        );
    }
    if !figures_only {
        let interrupt = interrupt_flag();
        let cases: Vec<(String, PathBuf)> = paper::CASES
            .iter()
            .map(|n| (n.to_string(), out.join(n)))
            .collect();
        let jobs = jobs.min(cases.len());
        if jobs > 1 {
            eprintln!(
                "{jobs} cases at a time, {} thread(s) each",
                (threads / jobs).max(1)
            );
        }
        let fresh = |i: usize| Ok(case::load(paper::CASES[i], &set)?.case);
        // A diverged case does not stop the others (resumed unchanged it would only diverge
        // again at the same step); an interruption stops the study (a rerun resumes).
        let outcomes = study::run_each(&cases, jobs, threads, &interrupt, &Say, fresh)?;
        let mut diverged = Vec::new();
        for ((name, dir), o) in cases.iter().zip(outcomes) {
            match o {
                Some(study::Outcome::Stopped(e @ Error::Diverged(_))) => {
                    eprint!("{name}: ");
                    report(Err(e), dir)?;
                    diverged.push(name.as_str());
                }
                Some(study::Outcome::Stopped(e)) => return report(Err(e), dir),
                None => return Ok(130),
                Some(_) => {}
            }
        }
        if !diverged.is_empty() {
            write_paper_outputs(&out, quick)?;
            eprintln!(
                "{} diverged; the figures and the table hold the study as far as it went \
                 (its Cases rows say where each case stopped). Go on with each as its hint \
                 says, then run `fibersph paper` again: finished cases are kept",
                diverged.join(", ")
            );
            return Ok(3);
        }
    }
    write_paper_outputs(&out, quick)?;
    Ok(0)
}

/// The study's figures and `paper_comparison.md` from the case folders in `out`, listed.
fn write_paper_outputs(out: &Path, quick: bool) -> Result<()> {
    let files = fibersph::paper::figures_and_table(out, quick)?;
    println!("paper study in {}:", out.display());
    for f in files {
        println!("  {}", f.display());
    }
    Ok(())
}

/// `fibersph analyze`: the post-processing of a run directory.
pub fn analyze(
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
    print!("{}", r.text(dir));
    Ok(0)
}
