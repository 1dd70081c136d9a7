//! The resolution study (`fibersph validate resolution`): one case run at several particle
//! spacings, each run's numbers side by side — u_mean at the paper's caption times, the fiber
//! drag and the wall force where u_mean crosses 0.5, 1.0 and 1.5 m/s, the drag exponent of
//! the U-shaped mode — with the observed order of convergence and the Richardson-extrapolated
//! value of each from the three finest runs.
//!
//! The order and the extrapolation follow the procedure of Celik, Ghia, Roache, Freitas,
//! Coleman & Raad 2008 (J. Fluids Eng. 130, 078001), which allows refinement ratios that
//! differ (the paper's channel, 0.4 m × 0.09 m, takes dx = 10/k mm: 2, 10/7 ≈ 1.43 and 1 mm
//! have the ratios 1.4 and 1.43). With h1 < h2 < h3 and the values φ1, φ2, φ3, ε21 = φ2 − φ1,
//! ε32 = φ3 − φ2, r21 = h2/h1, r32 = h3/h2, the order p solves
//!
//! p = [ln(ε32/ε21) + ln((r21^p − 1)/(r32^p − 1))] / ln r21
//!
//! (by fixed-point iteration), φ_ext = (r21^p φ1 − φ2)/(r21^p − 1), and the fine-grid
//! convergence index GCI = 1.25 |(φ1 − φ2)/φ1| / (r21^p − 1). Where ε32/ε21 < 0 the values
//! oscillate and where p ≤ 0 they move apart with refinement: neither is extrapolated.

use super::timestep::{at, window_mean};
use crate::analysis::{self, AnalysisError, Table};
use serde::Serialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The velocities at which the fiber drag and the wall force are compared [m/s].
pub const VELOCITIES: [f64; 3] = [0.5, 1.0, 1.5];

/// The window, centred on the time u_mean crosses a velocity, over which the drag and the
/// wall force are averaged [s].
pub const WINDOW: f64 = 0.05;

/// What the three finest values of one quantity say about its convergence.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Convergence {
    /// The differences shrink monotonically: the observed order p [-], the extrapolated value
    /// and the fine-grid convergence index (a relative uncertainty of the finest value) [-].
    Monotone {
        order: f64,
        extrapolated: f64,
        gci_fine: f64,
    },
    /// The differences change sign (ε32/ε21 < 0).
    Oscillatory,
    /// The differences grow with refinement (p ≤ 0).
    Divergent,
    /// The two finest values are equal.
    Converged,
    /// Fewer than three values.
    Insufficient,
}

/// Order, extrapolation and GCI from spacings `h` and values `phi`, both finest first
/// (h[0] < h[1] < h[2]).
pub fn richardson(h: [f64; 3], phi: [f64; 3]) -> Convergence {
    let (e21, e32) = (phi[1] - phi[0], phi[2] - phi[1]);
    if e21 == 0.0 {
        return Convergence::Converged;
    }
    let ratio = e32 / e21;
    if !ratio.is_finite() {
        return Convergence::Insufficient;
    }
    if ratio < 0.0 {
        return Convergence::Oscillatory;
    }
    let (r21, r32) = (h[1] / h[0], h[2] / h[1]);
    let mut p = ratio.ln() / r21.ln();
    for _ in 0..200 {
        if !(p > 0.0 && p.is_finite()) {
            return Convergence::Divergent;
        }
        let q = ((r21.powf(p) - 1.0) / (r32.powf(p) - 1.0)).ln();
        let next = (ratio.ln() + q) / r21.ln();
        let done = (next - p).abs() < 1e-12 * p.abs().max(1.0);
        p = next;
        if done {
            break;
        }
    }
    if !(p > 0.0 && p.is_finite()) {
        return Convergence::Divergent;
    }
    let rp = r21.powf(p);
    Convergence::Monotone {
        order: p,
        extrapolated: (rp * phi[0] - phi[1]) / (rp - 1.0),
        gci_fine: 1.25 * ((phi[0] - phi[1]) / phi[0]).abs() / (rp - 1.0),
    }
}

/// One run's numbers.
#[derive(Debug, Clone, Serialize)]
pub struct RunNumbers {
    /// The run directory.
    pub dir: PathBuf,
    /// Particle spacing [m].
    pub dx: f64,
    /// The last time of its series [s].
    pub t_last: f64,
    /// u_mean [m/s] at each caption time (None beyond the run).
    pub u_mean: Vec<Option<f64>>,
    /// When u_mean first reaches each of [`VELOCITIES`] [s] (None if it does not).
    pub t_at: Vec<Option<f64>>,
    /// The fiber drag drag_x and the wall force wall_force_x, averaged over [`WINDOW`] about
    /// that time [N/m].
    pub drag: Vec<Option<f64>>,
    pub wall_force: Vec<Option<f64>>,
    /// β of D = α U^β over the U-shaped mode [-] (None without one or with too few points).
    pub beta_ushape: Option<f64>,
    /// β of D/L_y = α U^β over the same range [-]: the quantity of the paper's Figs. 10–11.
    pub beta_ushape_per_length: Option<f64>,
}

/// The first time column `u` reaches `level`, linear between the rows around it.
fn crossing(t: &[f64], u: &[f64], level: f64) -> Option<f64> {
    let k = u.iter().position(|&v| v >= level)?;
    if k == 0 {
        return Some(t[0]);
    }
    let f = (level - u[k - 1]) / (u[k] - u[k - 1]);
    Some(t[k - 1] + f * (t[k] - t[k - 1]))
}

/// Reads run directory `dir` (its `case.toml` and `series.csv`; analyses it for the modes,
/// which writes its `summary.json` and `figures/`) at the caption times `times` [s].
pub fn numbers(dir: &Path, times: &[f64]) -> Result<RunNumbers, AnalysisError> {
    let case = crate::analysis::run_case_of(dir)?;
    let series = Table::read(&dir.join("series.csv"))?;
    let t = series.col("t")?;
    let u = series.col("u_mean")?;
    let drag = series.col("drag_x")?;
    let wall = series.col("wall_force_x")?;
    let t_last = t.last().copied().unwrap_or(0.0);
    // A run ends within a sample interval of its t_end: a time counts as reached within half
    // an interval of the last row.
    let half = if t.len() >= 2 {
        0.5 * (t[t.len() - 1] - t[t.len() - 2])
    } else {
        0.0
    };
    let reached = |ti: f64| ti <= t_last + half;
    let u_mean = times
        .iter()
        .map(|&ti| reached(ti).then(|| at(t, u, ti)))
        .collect();
    let t_at: Vec<Option<f64>> = VELOCITIES.iter().map(|&v| crossing(t, u, v)).collect();
    let mean_about = |col: &[f64], tc: Option<f64>| {
        tc.filter(|&tc| reached(tc + 0.5 * WINDOW))
            .map(|tc| window_mean(t, col, tc + 0.5 * WINDOW, WINDOW))
    };
    let report = analysis::analyze(dir, &analysis::Options::default())?;
    let fit = report.ushape_fit(u);
    let beta_ushape = fit.as_ref().and_then(|f| f.drag.as_ref()).map(|f| f.beta);
    let beta_ushape_per_length = fit.and_then(|f| f.per_length).map(|f| f.beta);
    Ok(RunNumbers {
        dir: dir.to_path_buf(),
        dx: case.domain.dx,
        t_last,
        u_mean,
        drag: t_at.iter().map(|&tc| mean_about(drag, tc)).collect(),
        wall_force: t_at.iter().map(|&tc| mean_about(wall, tc)).collect(),
        t_at,
        beta_ushape,
        beta_ushape_per_length,
    })
}

/// One quantity across the runs.
#[derive(Debug, Clone, Serialize)]
pub struct Metric {
    pub name: String,
    pub unit: &'static str,
    /// The paper's value, where it gives one.
    pub paper: Option<f64>,
    /// One per run, coarsest first.
    pub values: Vec<Option<f64>>,
    pub convergence: Convergence,
}

/// The study: the runs (coarsest first) and every quantity across them.
#[derive(Debug, Clone, Serialize)]
pub struct Study {
    pub case: String,
    pub runs: Vec<RunNumbers>,
    pub metrics: Vec<Metric>,
}

/// The convergence of `values` (one per run of spacings `dx`): from the three finest runs
/// that have a value.
fn convergence_of(dx: &[f64], values: &[Option<f64>]) -> Convergence {
    let mut have: Vec<(f64, f64)> = dx
        .iter()
        .zip(values)
        .filter_map(|(&h, v)| v.filter(|v| v.is_finite()).map(|v| (h, v)))
        .collect();
    have.sort_by(|a, b| a.0.total_cmp(&b.0));
    have.dedup_by(|a, b| a.0 == b.0);
    if have.len() < 3 {
        return Convergence::Insufficient;
    }
    richardson(
        [have[0].0, have[1].0, have[2].0],
        [have[0].1, have[1].1, have[2].1],
    )
}

/// The runs of the study of `spec`: one per spacing in `dx` [m], each to `t_end` [s] without
/// snapshots and with the user's `set` after, in `out/dx-<µm>um`. Every case is loaded (and so
/// checked) before any runs.
pub fn cases(
    spec: &str,
    dx: &[f64],
    t_end: f64,
    set: &[String],
    out: &Path,
) -> Result<Vec<(PathBuf, crate::case::Case)>, crate::case::CaseError> {
    dx.iter()
        .map(|&h| {
            let mut s = vec![
                format!("domain.dx={h}"),
                format!("time.t_end={t_end}"),
                "output.vtk_every=0".to_string(),
            ];
            s.extend(set.iter().cloned());
            let case = crate::case::load(spec, &s)?.case;
            Ok((out.join(format!("dx-{:.0}um", h * 1e6)), case))
        })
        .collect()
}

/// Reads the runs in `dirs` of case `name` (the paper's captions are those of `name`) and
/// puts their numbers side by side.
pub fn study(name: &str, dirs: &[PathBuf]) -> Result<Study, AnalysisError> {
    let captions = crate::paper::captions(name);
    let times: Vec<f64> = captions.iter().map(|c| c.0).collect();
    let mut runs = dirs
        .iter()
        .map(|d| numbers(d, &times))
        .collect::<Result<Vec<_>, _>>()?;
    runs.sort_by(|a, b| b.dx.total_cmp(&a.dx));
    let dx: Vec<f64> = runs.iter().map(|r| r.dx).collect();
    let mut metrics = Vec::new();
    let mut push = |name: String, unit, paper, values: Vec<Option<f64>>| {
        let convergence = convergence_of(&dx, &values);
        metrics.push(Metric {
            name,
            unit,
            paper,
            values,
            convergence,
        });
    };
    for (k, &(tc, uc)) in captions.iter().enumerate() {
        let values = runs.iter().map(|r| r.u_mean[k]).collect();
        push(format!("u_mean at t = {tc} s"), "m/s", Some(uc), values);
    }
    for (k, v) in VELOCITIES.iter().enumerate() {
        let values = runs.iter().map(|r| r.t_at[k]).collect();
        push(format!("t at u_mean = {v} m/s"), "s", None, values);
        let values = runs.iter().map(|r| r.drag[k]).collect();
        push(
            format!("fiber drag at u_mean = {v} m/s"),
            "N/m",
            None,
            values,
        );
        let values = runs.iter().map(|r| r.wall_force[k]).collect();
        push(
            format!("wall force at u_mean = {v} m/s"),
            "N/m",
            None,
            values,
        );
    }
    // The paper reads 4/3 from the drag per unit profile length (Figs. 10–11); Alben et
    // al.'s 4/3 is of the drag itself.
    let flexible = name.starts_with("paper-flex");
    let values = runs.iter().map(|r| r.beta_ushape_per_length).collect();
    push(
        "β of D/L_y in the U-shaped mode".into(),
        "-",
        flexible.then_some(4.0 / 3.0),
        values,
    );
    let values = runs.iter().map(|r| r.beta_ushape).collect();
    push("β of D in the U-shaped mode".into(), "-", None, values);
    Ok(Study {
        case: name.to_string(),
        runs,
        metrics,
    })
}

/// [`study`] of existing run directories: runs of one case that differ only in `domain.dx`,
/// `time.t_end` and the `output` keys (a run of the study itself, or a longer run at one of the
/// spacings, such as the paper's study's). An error names a directory whose case differs
/// otherwise.
pub fn study_of_runs(dirs: &[PathBuf]) -> Result<Study, AnalysisError> {
    let Some(first) = dirs.first() else {
        return Err(AnalysisError::Write("no run directories given".into()));
    };
    let reference = crate::analysis::run_case_of(first)?;
    for d in &dirs[1..] {
        let mut c = crate::analysis::run_case_of(d)?;
        c.domain.dx = reference.domain.dx;
        c.time.t_end = reference.time.t_end;
        c.output = reference.output.clone();
        if c != reference {
            return Err(AnalysisError::Read(
                d.clone(),
                format!(
                    "its case.toml differs from that of {} in more than domain.dx, \
                     time.t_end and output.*: not one case at several spacings",
                    first.display()
                ),
            ));
        }
    }
    study(&reference.name, dirs)
}

impl Study {
    /// Writes `resolution.md` (the table with a heading that names `spec` and `t_end` [s])
    /// and `resolution.json` into `out`; gives their paths.
    pub fn write(&self, out: &Path, spec: &str, t_end: f64) -> Result<[PathBuf; 2], crate::Error> {
        let md = out.join("resolution.md");
        let text = format!(
            "# Resolution study of {spec} to t = {t_end} s\n\nOrder, extrapolation and GCI from the \
             three finest runs (Celik et al. 2008); drag and wall force averaged over {WINDOW} s \
             about the time u_mean crosses each velocity.\n\n{}",
            self.markdown()
        );
        crate::output::write_atomic(&md, text.as_bytes()).map_err(|e| crate::Error::io(&md, e))?;
        let json = out.join("resolution.json");
        let body = serde_json::to_string_pretty(self).expect("serialisable");
        crate::output::write_atomic(&json, body.as_bytes())
            .map_err(|e| crate::Error::io(&json, e))?;
        Ok([md, json])
    }

    /// The study as a Markdown table: one row per quantity that some run reached, one column
    /// per run, then the observed order, the extrapolated value, its GCI and the paper's
    /// value; the quantities no run reached are named below it.
    pub fn markdown(&self) -> String {
        let mut s = String::new();
        let _ = write!(s, "| quantity | unit |");
        for r in &self.runs {
            let _ = write!(s, " dx = {:.3} mm |", r.dx * 1e3);
        }
        let _ = writeln!(s, " order p | extrapolated | GCI | paper |");
        let _ = write!(s, "|---|---|");
        for _ in &self.runs {
            let _ = write!(s, "---|");
        }
        let _ = writeln!(s, "---|---|---|---|");
        let num = |v: Option<f64>| v.map_or("–".to_string(), |v| format!("{v:.4}"));
        let (shown, unreached): (Vec<&Metric>, Vec<&Metric>) = self
            .metrics
            .iter()
            .partition(|m| m.values.iter().any(Option::is_some));
        for m in shown {
            let _ = write!(s, "| {} | {} |", m.name, m.unit);
            for v in &m.values {
                let _ = write!(s, " {} |", num(*v));
            }
            let (p, ext, gci) = match m.convergence {
                Convergence::Monotone {
                    order,
                    extrapolated,
                    gci_fine,
                } => (
                    format!("{order:.2}"),
                    format!("{extrapolated:.4}"),
                    format!("{:.1} %", 100.0 * gci_fine),
                ),
                Convergence::Oscillatory => ("oscillatory".into(), "–".into(), "–".into()),
                Convergence::Divergent => ("diverging".into(), "–".into(), "–".into()),
                Convergence::Converged => ("converged".into(), num(m.values[0]), "0 %".into()),
                Convergence::Insufficient => ("–".into(), "–".into(), "–".into()),
            };
            let _ = writeln!(s, " {p} | {ext} | {gci} | {} |", num(m.paper));
        }
        if !unreached.is_empty() {
            let names: Vec<&str> = unreached.iter().map(|m| m.name.as_str()).collect();
            let _ = writeln!(s, "\nNot reached by any run: {}.", names.join("; "));
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn richardson_recovers_order_and_limit_with_unequal_ratios() {
        // φ = 3 + 0.7 h^p on the paper's spacings (ratios 1.4 and 1.43).
        for p in [1.0, 1.5, 2.0] {
            let h = [1.0, 10.0 / 7.0, 2.0];
            let phi = h.map(|h: f64| 3.0 + 0.7 * h.powf(p));
            match richardson(h, phi) {
                Convergence::Monotone {
                    order,
                    extrapolated,
                    gci_fine,
                } => {
                    assert!((order - p).abs() < 1e-9, "p = {p}: order {order}");
                    assert!((extrapolated - 3.0).abs() < 1e-9, "limit {extrapolated}");
                    // |φ1 − φ_ext| / φ1 · 1.25: the GCI is 1.25 × the exact relative error.
                    let exact = 1.25 * (phi[0] - 3.0).abs() / phi[0];
                    assert!((gci_fine - exact).abs() < 1e-9, "GCI {gci_fine} vs {exact}");
                }
                c => panic!("p = {p}: {c:?}"),
            }
        }
    }

    #[test]
    fn richardson_flags_oscillation_divergence_and_convergence() {
        let h = [1.0, 1.4, 2.0];
        assert_eq!(richardson(h, [1.0, 1.1, 1.05]), Convergence::Oscillatory);
        // The differences grow as h falls: 0.2 then 0.1.
        assert_eq!(richardson(h, [1.0, 1.2, 1.3]), Convergence::Divergent);
        assert_eq!(richardson(h, [1.0, 1.0, 1.3]), Convergence::Converged);
    }

    #[test]
    fn convergence_uses_the_three_finest_values() {
        // The coarsest (h = 4) is off the curve; the three finest follow 2 + h².
        let dx = [4.0, 2.0, 10.0 / 7.0, 1.0];
        let v = [Some(100.0), Some(6.0), Some(2.0 + 100.0 / 49.0), Some(3.0)];
        match convergence_of(&dx, &v) {
            Convergence::Monotone {
                order,
                extrapolated,
                ..
            } => {
                assert!((order - 2.0).abs() < 1e-9 && (extrapolated - 2.0).abs() < 1e-9);
            }
            c => panic!("{c:?}"),
        }
        assert_eq!(
            convergence_of(&dx, &[None, Some(1.0), None, Some(2.0)]),
            Convergence::Insufficient
        );
    }

    #[test]
    fn crossing_interpolates() {
        let t = [0.0, 1.0, 2.0];
        let u = [0.0, 1.0, 3.0];
        assert_eq!(crossing(&t, &u, 2.0), Some(1.5));
        assert_eq!(crossing(&t, &u, 4.0), None);
    }

    /// Runs of another case, or of the same case with another setting than the spacing, the
    /// end time and the outputs, are refused by name before anything is read.
    #[test]
    fn a_study_of_runs_takes_one_case_at_several_spacings() {
        let base = std::env::temp_dir().join(format!("fibersph-res-{}", std::process::id()));
        let write = |name: &str, set: &[&str]| {
            let set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
            let case = crate::case::load("demo", &set).unwrap().case;
            let d = base.join(name);
            std::fs::create_dir_all(&d).unwrap();
            std::fs::write(d.join("case.toml"), case.to_toml()).unwrap();
            d
        };
        let coarse = write("coarse", &[]);
        let fine = write(
            "fine",
            &["domain.dx=1e-3", "time.t_end=4", "output.vtk_every=0.05"],
        );
        let other = write("other", &["domain.dx=1e-3", "fiber.0.ea=100"]);
        let err = study_of_runs(&[coarse.clone(), other.clone()])
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("other") && err.contains("not one case"),
            "{err}"
        );
        // The same case at another spacing gets past the check (and fails on the missing
        // series.csv, not on the case).
        let err = study_of_runs(&[coarse, fine]).unwrap_err().to_string();
        assert!(err.contains("series.csv"), "{err}");
        assert!(study_of_runs(&[]).is_err());
        let _ = std::fs::remove_dir_all(&base);
    }
}
