//! `fibersph sweep SPEC.toml`: every case of the grid validated, then run (kept, resumed or
//! started, `jobs` at a time; a diverged case is reported and the others go on) and
//! `sweep.csv` written; or one case of it (`--only`, a task of a cluster job array), or
//! `sweep.csv` from what is there (`--collect`), or the Slurm job array (`--emit slurm`).

use super::{interrupt_flag, set_threads, Say};
use anyhow::{bail, Context, Result};
use fibersph::case::Case;
use fibersph::study::{self, Outcome};
use fibersph::sweep::{self, Point, Spec};
use fibersph::Error;
use std::path::{Path, PathBuf};

/// What `fibersph sweep` does.
pub enum What {
    /// Run the cases (all, or only the one of this index).
    Run { only: Option<usize> },
    /// Build sweep.csv from the case directories.
    Collect,
    /// Write the Slurm job array.
    Slurm {
        partition: Option<String>,
        time: Option<String>,
    },
}

/// The sweep of the spec file `spec_path` into `out` (default runs/<spec's stem>); the exit
/// code: 0 every case run finished, 3 some diverged (the rest ran), 130 interrupted.
pub fn sweep(
    spec_path: &Path,
    out: Option<PathBuf>,
    jobs: usize,
    threads: Option<usize>,
    what: What,
) -> Result<i32> {
    if jobs == 0 {
        bail!("--jobs must be at least 1");
    }
    let file = spec_path.display().to_string();
    let spec = Spec::load(spec_path)?;
    // Every case is validated before any runs.
    let cases = spec.cases(&file)?;
    let out = out.unwrap_or_else(|| {
        let stem = spec_path
            .file_stem()
            .map_or("sweep".into(), |s| s.to_string_lossy());
        PathBuf::from("runs").join(stem.as_ref())
    });
    let dirs: Vec<(String, PathBuf)> = cases
        .iter()
        .map(|(p, _)| {
            let name = spec.dir_name(p);
            (name.clone(), out.join(name))
        })
        .collect();
    match what {
        What::Collect => {
            collect(&spec, &cases, &dirs, &out)?;
            Ok(0)
        }
        What::Slurm { partition, time } => {
            std::fs::create_dir_all(&out)?;
            let abs = |p: &Path| {
                std::fs::canonicalize(p).with_context(|| format!("locating {}", p.display()))
            };
            let exe = std::env::current_exe().context("locating the fibersph binary")?;
            let text = sweep::slurm_script(
                &exe,
                &abs(spec_path)?,
                &abs(&out)?,
                cases.len(),
                threads.unwrap_or(1),
                partition.as_deref(),
                time.as_deref(),
            )
            .map_err(anyhow::Error::msg)?;
            let path = out.join("sweep.sbatch");
            std::fs::write(&path, text)?;
            println!(
                "written: {} ({} tasks; submit with `sbatch {}`, then `fibersph sweep {} \
                 --out {} --collect`)",
                path.display(),
                cases.len(),
                path.display(),
                file,
                out.display()
            );
            Ok(0)
        }
        What::Run { only } => {
            let pick: Vec<usize> = match only {
                None => (0..cases.len()).collect(),
                Some(i) if i < cases.len() => vec![i],
                Some(i) => bail!(
                    "--only {i}: the sweep {file} has {} cases (indices 0 to {})",
                    cases.len(),
                    cases.len() - 1
                ),
            };
            run(
                &spec,
                &file,
                &cases,
                &dirs,
                &pick,
                &out,
                jobs,
                threads,
                only.is_none(),
            )
        }
    }
}

/// Runs the cases `pick` of the sweep; writes sweep.csv if `csv`.
#[allow(clippy::too_many_arguments)]
fn run(
    spec: &Spec,
    file: &str,
    cases: &[(Point, Case)],
    dirs: &[(String, PathBuf)],
    pick: &[usize],
    out: &Path,
    jobs: usize,
    threads: Option<usize>,
    csv: bool,
) -> Result<i32> {
    std::fs::create_dir_all(out)?;
    let threads = set_threads(threads)?;
    for &i in pick {
        let ((p, case), (_, dir)) = (&cases[i], &dirs[i]);
        if study::holds_another_case(dir, case) {
            bail!(
                "{} holds a run of another case than case {} ({}): move it away or choose \
                 another --out",
                dir.display(),
                p.index,
                spec.describe(p)
            );
        }
    }
    let jobs = jobs.min(pick.len());
    eprintln!(
        "sweep {file}: {} of {} cases of {} ({} axes) into {}, {jobs} at a time on {} thread(s) each",
        pick.len(),
        cases.len(),
        spec.base,
        spec.axes.len(),
        out.display(),
        (threads / jobs).max(1)
    );
    let chosen: Vec<(String, PathBuf)> = pick.iter().map(|&i| dirs[i].clone()).collect();
    let interrupt = interrupt_flag();
    let outcomes = study::run_each(&chosen, jobs, threads, &interrupt, &Say, |k| {
        Ok::<_, Error>(cases[pick[k]].1.clone())
    })?;
    let mut diverged = 0;
    let mut interrupted = false;
    for ((name, dir), o) in chosen.iter().zip(&outcomes) {
        match o {
            Some(Outcome::Stopped(Error::Diverged(d))) => {
                diverged += 1;
                eprintln!("{name}: diverged: {d}");
                eprintln!("{}", fibersph::run::divergence_hint(dir, d));
            }
            Some(Outcome::Stopped(e)) => {
                interrupted = true;
                eprintln!("{name}: {e}");
            }
            None => interrupted = true,
            _ => {}
        }
    }
    if csv {
        collect(spec, cases, dirs, out)?;
    }
    Ok(if interrupted {
        130
    } else if diverged > 0 {
        3
    } else {
        0
    })
}

/// Writes `out/sweep.csv` and `out/figures/` ([`sweep::figures`]) from the case directories
/// as they are, and says how many finished.
fn collect(
    spec: &Spec,
    cases: &[(Point, Case)],
    dirs: &[(String, PathBuf)],
    out: &Path,
) -> Result<()> {
    std::fs::create_dir_all(out)?;
    let points: Vec<Point> = cases.iter().map(|(p, _)| p.clone()).collect();
    let rows: Vec<_> = cases
        .iter()
        .zip(dirs)
        .map(|((p, case), (_, dir))| sweep::row_of(spec, p.index, dir, case))
        .collect();
    let csv = out.join("sweep.csv");
    std::fs::write(&csv, sweep::csv_text(spec, &points, &rows))?;
    let count = |s: &str| rows.iter().filter(|r| r.status == s).count();
    println!(
        "sweep: {} of {} cases finished, {} diverged, {} not started; written: {}",
        count("finished"),
        rows.len(),
        count("diverged"),
        count("not started"),
        csv.display()
    );
    let dir = out.join("figures");
    let figs = sweep::figures(spec, &points, &rows, &dir).map_err(anyhow::Error::msg)?;
    if figs.written.is_empty() {
        println!("sweep: no finished fiber case with a drag fit or a reconfiguration point yet: no figures");
    } else {
        println!(
            "written: {}/{{{}}}.svg (with .png and .csv)",
            dir.display(),
            figs.written.join(",")
        );
    }
    match (&figs.vogel, &spec.reconfiguration) {
        (Some(v), _) => println!(
            "sweep: {} ∝ Ca^{:.3} (± {:.3}, {} points, Ca {:.3e} to {:.3e}): Vogel exponent V = {:.3}; \
             written: {}",
            v.quantity,
            v.slope,
            v.slope_se,
            v.n,
            v.cauchy_min,
            v.cauchy_max,
            v.vogel,
            dir.join("reconfiguration.json").display()
        ),
        (None, Some(r)) => println!(
            "sweep: fewer than three reconfiguration points with Ca ≥ {}: no Vogel exponent",
            r.fit_from_cauchy
        ),
        (None, None) => {}
    }
    Ok(())
}
