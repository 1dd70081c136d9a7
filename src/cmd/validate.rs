//! `fibersph validate …`: each validation's runs through [`super::run_study`], its
//! comparison from the library, its table and JSON report, and the exit code (0 passed,
//! 1 failed, 2 a directory holding another case).

use super::progress::Reporter;
use super::{interrupt_flag, load, run_study, set_threads};
use anyhow::{bail, Result};
use clap::Subcommand;
use fibersph::case;
use fibersph::pool::on_pool;
use fibersph::run::Progress;
use fibersph::{study, validate};
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

#[derive(Subcommand)]
pub enum ValidateCase {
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
        /// Compare these run directories of one case (comma-separated; any spacings, each
        /// run at least to the caption times it is to give) instead of running; the report
        /// goes to --out.
        #[arg(long, value_delimiter = ',', conflicts_with_all = ["dx", "t_end", "set"])]
        from: Vec<PathBuf>,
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

pub fn validate(which: ValidateCase) -> Result<i32> {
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
            let ok = checks.iter().all(|c| c.passed());
            print!("{}", validate::poiseuille_table(&checks));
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
        ValidateCase::Resolution { from, out, .. } if !from.is_empty() => {
            cmd_validate_resolution_from(&from, &out)
        }
        ValidateCase::Resolution {
            case,
            dx,
            t_end,
            set,
            out,
            threads,
            ..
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
            let case = fibersph::validate::channel::case_for(&set)?;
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

/// Runs `case` into `out` for the validation `name` ([`super::run_study`]: a finished run of
/// the same case is kept, an interrupted one resumed), stopping when `interrupt` is set.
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
    run_study(
        &[(name.to_string(), out.to_path_buf())],
        1,
        threads,
        interrupt,
        |_| Ok(case.clone()),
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
    use fibersph::validate::added_mass::{case_for, compare, table, WINDOW};
    if !(tolerance > 0.0 && tolerance.is_finite()) {
        bail!("--tolerance must be a positive fraction, got {tolerance}");
    }
    let dir = match from {
        Some(d) => d.to_path_buf(),
        None => {
            let threads = set_threads(threads)?;
            let case = case_for(case_name, &set)?;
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

/// `fibersph validate compare`: runs against a reference run (see
/// [`fibersph::validate::timestep::compare`]).
fn cmd_validate_compare(reference: &Path, runs: &[PathBuf], window: f64) -> Result<i32> {
    use fibersph::analysis::Table;
    use fibersph::validate::timestep::{
        compare_all, differences_header, differences_lines, largest, marks,
    };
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
    let marks = marks(window, t_last, 0.5 * window);
    println!(
        "runs against {} (fiber length {} m, marks every {window} s)",
        reference.display(),
        fiber.length
    );
    let others = runs
        .iter()
        .map(|run| {
            let name = run
                .file_name()
                .map_or_else(|| run.display().to_string(), |n| n.to_string_lossy().into());
            Ok((name, Table::read(&run.join("series.csv"))?))
        })
        .collect::<Result<Vec<_>>>()?;
    let (differences, summary) =
        compare_all(&reference_table, &others, &marks, window, fiber.length)?;
    print!("{}", differences_header());
    print!("{}", differences_lines(&differences));
    print!(
        "{}",
        largest(&reference.display().to_string(), window, &summary)
    );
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
    use fibersph::validate::timestep::{study, variants};
    let threads = set_threads(threads)?;
    let variants = variants(spec, &set, dt)?;
    let reference = &variants[0].1;
    let interrupt = interrupt_flag();
    for (name, case) in &variants {
        if let Some(code) = run_validation_case(name, &out.join(name), threads, &interrupt, case)? {
            return Ok(code);
        }
    }
    let t_end = reference.time.t_end;
    let st = study(
        spec,
        out,
        t_end,
        window,
        tolerance,
        dt,
        reference.fiber[0].length,
    )?;
    println!(
        "time-step study of {spec} (dx = {} m, to t = {t_end} s): each run against dt = auto",
        reference.domain.dx
    );
    print!("{}", st.text());
    write_report(&out.join("timestep.json"), &st, st.within_tolerance)
}

/// `fibersph validate resolution --from`: the study of existing runs of one case (no runs).
fn cmd_validate_resolution_from(dirs: &[PathBuf], out: &Path) -> Result<i32> {
    let st = validate::resolution::study_of_runs(dirs)?;
    // The shortest run's end, to the millisecond (its last row is within a sample of it).
    let t_last = st
        .runs
        .iter()
        .map(|r| r.t_last)
        .fold(f64::INFINITY, f64::min);
    let t_end = (t_last * 1e3).round() / 1e3;
    println!(
        "resolution study of the runs of {} (the shortest to t = {t_end:.3} s)\n\n{}",
        st.case,
        st.markdown()
    );
    std::fs::create_dir_all(out)?;
    let [md, json] = st.write(out, &st.case, t_end)?;
    println!("wrote {} and {}", md.display(), json.display());
    Ok(0)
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
    let cases = fibersph::validate::resolution::cases(spec, dx, t_end, &set, out)?;
    for (dir, case) in &cases {
        if holds_another_case(dir, case) {
            return Ok(2);
        }
    }
    if dx.len() < 3 {
        eprintln!("note: fewer than three spacings: no order of convergence or extrapolation");
    }
    let named: Vec<(String, PathBuf)> = cases
        .iter()
        .map(|(dir, _)| {
            let name = dir
                .file_name()
                .map_or(String::new(), |n| n.to_string_lossy().into_owned());
            (name, dir.clone())
        })
        .collect();
    if let Some(code) = run_study(&named, 1, threads, &interrupt_flag(), |i| {
        Ok(cases[i].1.clone())
    })? {
        return Ok(code);
    }
    let dirs: Vec<PathBuf> = cases.iter().map(|c| c.0.clone()).collect();
    let st = study(&cases[0].1.name, &dirs)?;
    println!(
        "resolution study of {spec} to t = {t_end} s\n\n{}",
        st.markdown()
    );
    let [md, json] = st.write(out, spec, t_end)?;
    println!("wrote {} and {}", md.display(), json.display());
    Ok(0)
}
