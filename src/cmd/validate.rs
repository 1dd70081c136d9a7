//! `fibersph validate …`: each validation's runs through [`super::run_study`], its
//! comparison from the library, its table and JSON report, and the exit code (0 passed,
//! 1 failed, 2 a directory holding another case).

use super::progress::Reporter;
use super::{interrupt_flag, load, run_study, set_threads};
use crate::ValidateCase;
use anyhow::{bail, Result};
use fibersph::case;
use fibersph::pool::on_pool;
use fibersph::run::Progress;
use fibersph::{study, validate};
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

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
