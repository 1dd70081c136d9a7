//! `fibersph sweep SPEC.toml`: every case of the grid validated, then run (kept, resumed or
//! started, `jobs` at a time; a diverged case is reported and the others go on), then
//! `sweep.csv`.

use super::{interrupt_flag, set_threads, Say};
use anyhow::{bail, Result};
use fibersph::study::{self, Outcome};
use fibersph::sweep::{self, Spec};
use fibersph::Error;
use std::path::{Path, PathBuf};

/// Runs the sweep of the spec file `spec` into `out` (default runs/<spec's stem>); the exit
/// code: 0 every case finished, 3 some diverged (the rest ran), 130 interrupted.
pub fn sweep(
    spec_path: &Path,
    out: Option<PathBuf>,
    jobs: usize,
    threads: Option<usize>,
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
    std::fs::create_dir_all(&out)?;
    let threads = set_threads(threads)?;
    let dirs: Vec<(String, PathBuf)> = cases
        .iter()
        .map(|(p, _)| {
            let name = spec.dir_name(p);
            (name.clone(), out.join(name))
        })
        .collect();
    let jobs = jobs.min(dirs.len());
    eprintln!(
        "sweep {}: {} cases of {} ({} axes) into {}, {jobs} at a time on {} thread(s) each",
        file,
        dirs.len(),
        spec.base,
        spec.axes.len(),
        out.display(),
        (threads / jobs).max(1)
    );
    for ((p, case), (_, dir)) in cases.iter().zip(&dirs) {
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
    let interrupt = interrupt_flag();
    let outcomes = study::run_each(&dirs, jobs, threads, &interrupt, &Say, |i| {
        Ok::<_, Error>(cases[i].1.clone())
    })?;
    let mut diverged = 0;
    let mut interrupted = false;
    for ((name, _), o) in dirs.iter().zip(&outcomes) {
        match o {
            Some(Outcome::Stopped(Error::Diverged(d))) => {
                diverged += 1;
                eprintln!("{name}: diverged: {d}");
            }
            Some(Outcome::Stopped(e)) => {
                interrupted = true;
                eprintln!("{name}: {e}");
            }
            None => interrupted = true,
            _ => {}
        }
    }
    let points: Vec<_> = cases.iter().map(|(p, _)| p.clone()).collect();
    let rows: Vec<_> = cases
        .iter()
        .zip(&dirs)
        .map(|((p, case), (_, dir))| sweep::row_of(p.index, dir, !case.fiber.is_empty()))
        .collect();
    let csv = out.join("sweep.csv");
    std::fs::write(&csv, sweep::csv_text(&spec, &points, &rows))?;
    let done = rows.iter().filter(|r| r.status == "finished").count();
    println!(
        "sweep: {done} of {} cases finished, {diverged} diverged; written: {}",
        rows.len(),
        csv.display()
    );
    Ok(if interrupted {
        130
    } else if diverged > 0 {
        3
    } else {
        0
    })
}
