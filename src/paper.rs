//! `fibersph paper`: the paper's study (Sec. III): its four cases, then the figure set and a
//! table that puts every number of the paper (docs/method.md §3(f)) beside ours.
//!
//! The cases run in turn into `<out>/<case>/`; a case that finished is kept, one that was
//! interrupted is resumed, so the command can be stopped and started again. `--quick` runs
//! them at dx = 2 mm to a shorter end time (a check in minutes, not the paper's resolution).

use crate::analysis::{self, plot, zip, AnalysisError, Report, Table};
use crate::case::Case;
use plot::{Figure, Series, Style};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The paper's cases, in the order of its figures.
pub const CASES: [&str; 4] = [
    "paper-rigid-2.0",
    "paper-flex-3.3",
    "paper-flex-5.0",
    "paper-flex-8.0",
];

/// Resolution [m] and end time [s] of `--quick`.
pub const QUICK_DX: f64 = 2e-3;
pub const QUICK_T_END: f64 = 1.2;

/// The `--set` overrides of a study (none at the paper's resolution).
pub fn overrides(quick: bool, t_end: Option<f64>) -> Vec<String> {
    let mut o = Vec::new();
    if quick {
        o.push(format!("domain.dx={QUICK_DX}"));
        o.push(format!("time.t_end={}", t_end.unwrap_or(QUICK_T_END)));
    } else if let Some(t) = t_end {
        o.push(format!("time.t_end={t}"));
    }
    o
}

/// Where a case of the study stands (kept here for the callers of `paper::state_of`).
pub use crate::study::{state_of, CaseState};

/// One analysed case of the study.
struct CaseRun {
    name: String,
    case: Case,
    series: Table,
    /// Its analysis; the cases all have a fiber, so `report.drag_smoothed` is the smoothed
    /// drag of every sample.
    report: Report,
}

/// The paper's (t, u_mean) caption values (docs/method.md §3(f)).
pub const CAPTIONS: [(&str, &[(f64, f64)]); 3] = [
    (
        "paper-flex-3.3",
        &[
            (0.1, 0.091),
            (0.3, 0.335),
            (0.5, 0.616),
            (1.0, 1.403),
            (1.3, 1.988),
            (1.5, 2.428),
        ],
    ),
    (
        "paper-flex-5.0",
        &[
            (1.0, 1.497),
            (1.5, 2.671),
            (2.0, 3.644),
            (3.0, 5.103),
            (3.8, 6.573),
            (3.85, 6.586),
        ],
    ),
    (
        "paper-flex-8.0",
        &[
            (1.0, 1.609),
            (1.3, 2.198),
            (1.6, 2.780),
            (1.7, 2.992),
            (1.8, 3.271),
            (1.85, 3.455),
        ],
    ),
];

/// The paper's (t [s], u_mean [m/s]) captions of case `name` (empty for a case without).
pub fn captions(name: &str) -> &'static [(f64, f64)] {
    CAPTIONS.iter().find(|c| c.0 == name).map_or(&[], |c| c.1)
}

/// Flapping onset velocities of the paper [m/s].
const FLAPPING: [(&str, f64); 3] = [
    ("paper-flex-3.3", 5.5),
    ("paper-flex-5.0", 3.1),
    ("paper-flex-8.0", 1.8),
];

/// Analyses every case directory under `out` that has a `series.csv`, then writes the
/// combined figures to `<out>/figures/` and `<out>/paper_comparison.md`. Returns the files
/// written.
pub fn figures_and_table(out: &Path, quick: bool) -> Result<Vec<PathBuf>, AnalysisError> {
    let mut runs = Vec::new();
    for name in CASES {
        let dir = out.join(name);
        if !dir.join("series.csv").is_file() {
            continue;
        }
        let report = analysis::analyze(&dir, &analysis::Options::default())?;
        let case = analysis::run_case_of(&dir)?;
        let series = Table::read(&dir.join("series.csv"))?;
        runs.push(CaseRun {
            name: name.to_string(),
            case,
            series,
            report,
        });
    }
    let fig_dir = out.join("figures");
    std::fs::create_dir_all(&fig_dir)
        .map_err(|e| AnalysisError::Write(format!("{}: {e}", fig_dir.display())))?;
    let mut written = Vec::new();
    let mut save = |f: Figure, stem: &str| -> Result<(), AnalysisError> {
        f.write(&fig_dir, stem).map_err(AnalysisError::Write)?;
        written.push(fig_dir.join(format!("{stem}.svg")));
        Ok(())
    };
    let u_min = analysis::Options::default().u_min;
    // Fig. 2: u_mean(t) of all cases.
    let mut f2 = Figure::new("Mean flow velocity (Fig. 2)", "t [s]", "u_mean [m/s]");
    for r in &runs {
        f2 = f2.with(Series::new(
            &r.name,
            zip(r.series.col("t")?, r.series.col("u_mean")?),
            Style::Line,
        ));
    }
    for (name, pts) in CAPTIONS {
        if runs.iter().any(|r| r.name == name) {
            f2 = f2.with(Series::new(
                format!("{name}, paper captions"),
                pts.to_vec(),
                Style::Points,
            ));
        }
    }
    save(f2, "fig02_u_mean")?;
    // Fig. 6: shapes of each flexible fiber at each mode change and at the end.
    for r in runs.iter().filter(|r| r.name.starts_with("paper-flex")) {
        let shapes = analysis::fiber_shapes(
            &out.join(&r.name).join("fiber.csv"),
            &r.report.modes,
            r.report.t_last,
        )?;
        if shapes.is_empty() {
            continue;
        }
        let mut f = Figure::new(
            &format!("Fiber shapes, {} (Fig. 6)", r.name),
            "x [m]",
            "y [m]",
        );
        f.equal_axes = true;
        for s in shapes {
            f = f.with(s);
        }
        save(f, &format!("fig06_{}", r.name).replace('.', "_"))?;
    }
    // Fig. 7: end-point y against u for the flexible fibers.
    let mut f7 = Figure::new(
        "End-point y against velocity (Fig. 7)",
        "u_mean [m/s]",
        "y [m]",
    );
    for r in runs.iter().filter(|r| r.name.starts_with("paper-flex")) {
        let u = r.series.col("u_mean")?;
        for (end, col) in [("end 1", "end1_y"), ("end 2", "end2_y")] {
            f7 = f7.with(Series::new(
                format!("{} {end}", r.name),
                zip(u, r.series.col(col)?),
                Style::Line,
            ));
        }
    }
    save(f7, "fig07_end_y")?;
    // Fig. 8: smoothed against raw drag of the 3.3 cm fiber.
    if let Some(r) = runs.iter().find(|r| r.name == "paper-flex-3.3") {
        let t = r.series.col("t")?;
        save(
            Figure::new(
                "Smoothed and raw drag, L = 3.3 cm (Fig. 8)",
                "t [s]",
                "drag_x [N/m]",
            )
            .with(Series::new(
                "raw",
                zip(t, r.series.col("drag_x")?),
                Style::Line,
            ))
            .with(Series::new(
                "smoothed (Eq. 26)",
                zip(t, &r.report.drag_smoothed),
                Style::Line,
            )),
            "fig08_smoothing",
        )?;
    }
    // Fig. 9: converted drag per unit profile length (Eq. 28), rigid 2.0 and flexible 3.3.
    let mut f9 = Figure::new(
        "Drag per unit profile length, converted by Eq. 28 (Fig. 9)",
        "u_mean [m/s]",
        "D* / L_y [N/m] (D* = D δ/δ0 [N], the drag on a film of thickness δ)",
    );
    for r in runs
        .iter()
        .filter(|r| r.name == "paper-rigid-2.0" || r.name == "paper-flex-3.3")
    {
        let delta = r.report.drag.as_ref().map_or(1.6e-6, |d| d.thickness);
        let (u, ly) = (r.series.col("u_mean")?, r.series.col("profile_length")?);
        let pts = (0..u.len())
            .filter(|&i| u[i] >= u_min)
            .map(|i| (u[i], r.report.drag_smoothed[i] * delta / ly[i]))
            .collect();
        f9 = f9.with(Series::new(
            format!("{} (δ = {:.1} µm)", r.name, delta * 1e6),
            pts,
            Style::Points,
        ));
    }
    save(f9, "fig09_drag_per_length")?;
    // Figs. 10-11: drag against velocity, linear and log-log, with the fits.
    let mut f10 = Figure::new(
        "Drag against velocity (Figs. 10-11)",
        "u_mean [m/s]",
        "smoothed drag_x [N/m]",
    );
    let mut f11 = Figure::new(
        "Drag against velocity, log-log (Figs. 10-11)",
        "u_mean [m/s]",
        "smoothed drag_x [N/m]",
    )
    .log_log();
    let mut f12 = Figure::new(
        "Drag coefficient (Fig. 12)",
        "u_mean [m/s]",
        "C_D = D / (½ ρ L_y u²) [-]",
    );
    for r in &runs {
        let (u, ly) = (r.series.col("u_mean")?, r.series.col("profile_length")?);
        let pts: Vec<(f64, f64)> = (0..u.len())
            .filter(|&i| u[i] >= u_min)
            .map(|i| (u[i], r.report.drag_smoothed[i]))
            .collect();
        f10 = f10.with(Series::new(&r.name, pts.clone(), Style::Points));
        f11 = f11.with(Series::new(&r.name, pts, Style::Points));
        if let Some(fit) = r.report.drag.as_ref().and_then(|d| d.fit) {
            f11 = f11.with(Series::new(
                format!("{} fit: β = {:.2}", r.name, fit.beta),
                fit.curve(30),
                Style::Dashed,
            ));
        }
        let cd = analysis::drag_coefficient(&r.case, u, &r.report.drag_smoothed, ly);
        f12 = f12.with(Series::new(
            &r.name,
            (0..u.len())
                .filter(|&i| u[i] >= u_min)
                .map(|i| (u[i], cd[i]))
                .collect(),
            Style::Points,
        ));
    }
    save(f10, "fig10_drag")?;
    save(f11, "fig11_drag_loglog")?;
    save(f12, "fig12_drag_coefficient")?;
    // Figs. 13-15: flow fields of the flexible fibers at the caption times reached.
    for (fig_no, (name, pts)) in [13, 14, 15].into_iter().zip(CAPTIONS) {
        let Some(r) = runs.iter().find(|r| r.name == name) else {
            continue;
        };
        let dir = out.join(name);
        let snaps = analysis::fluid_snapshots(&dir);
        for &(t, _) in pts {
            let Some((ts, file)) =
                analysis::nearest(snaps.len(), |k| snaps[k].0, t).map(|k| &snaps[k])
            else {
                continue;
            };
            if (ts - t).abs() > 0.03 {
                continue;
            }
            let fig = analysis::flow_field(&dir, &r.case, *ts, file)?;
            save(
                fig,
                &format!("fig{fig_no}_{name}_t{t:.2}").replace('.', "_"),
            )?;
        }
    }
    // Fig. 6 and the per-case figures stay in each case's figures/ folder.
    let table = comparison(&runs, quick);
    let path = out.join("paper_comparison.md");
    crate::output::write_atomic(&path, table.as_bytes())
        .map_err(|e| AnalysisError::Write(format!("{}: {e}", path.display())))?;
    written.push(path);
    Ok(written)
}

/// The value of `col` at the sample nearest to `t` (None if the run ends before t − 1 ms).
fn at_time(s: &Table, col: &str, t: f64) -> Option<f64> {
    let (ts, v) = (s.get("t")?, s.get(col)?);
    let i = analysis::nearest(ts.len(), |k| ts[k], t)?;
    ((ts[i] - t).abs() <= 1.0e-3).then_some(v[i])
}

fn fmt_fit(f: &Option<analysis::fit::PowerFit>) -> String {
    match f {
        Some(f) => format!(
            "{:.2} ± {:.2} (U = {:.2}–{:.2} m/s, R² = {:.3})",
            f.beta, f.beta_se, f.u_min, f.u_max, f.r2
        ),
        None => "too few points".to_string(),
    }
}

fn comparison(runs: &[CaseRun], quick: bool) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# fibersph against Yang, Liu & Peng (2014)\n");
    let _ = writeln!(
        s,
        "Written by `fibersph paper{}` (fibersph {}). {} Every number of ours comes from the \
         run directories beside this file (`series.csv`, `summary.json`); the paper's numbers \
         are those collected in docs/method.md §3(f).\n",
        if quick { " --quick" } else { "" },
        crate::VERSION,
        if quick {
            format!(
                "Quick study: dx = {} mm (the paper: 1 mm), so the numbers are a check, not the \
                 paper's resolution.",
                QUICK_DX * 1e3
            )
        } else {
            "The paper's resolution (dx = 1 mm).".to_string()
        }
    );
    let _ = writeln!(s, "## Cases\n\n| case | dx [mm] | t reached [s] | u_mean at the end [m/s] |\n|---|---|---|---|");
    for r in runs {
        let _ = writeln!(
            s,
            "| {} | {} | {:.3} | {:.3} |",
            r.name,
            r.case.domain.dx * 1e3,
            r.report.t_last,
            r.report.u_last
        );
    }
    let _ = writeln!(s, "\n## Mean velocity at the figure-caption times (Figs. 13–15)\n\n| case | t [s] | paper u [m/s] | ours [m/s] | difference |\n|---|---|---|---|---|");
    for (name, pts) in CAPTIONS {
        let Some(r) = runs.iter().find(|r| r.name == name) else {
            continue;
        };
        for &(t, u) in pts {
            match at_time(&r.series, "u_mean", t) {
                Some(v) => {
                    let _ = writeln!(
                        s,
                        "| {name} | {t} | {u} | {v:.3} | {:+.1} % |",
                        100.0 * (v / u - 1.0)
                    );
                }
                None => {
                    let _ = writeln!(s, "| {name} | {t} | {u} | not reached | |");
                }
            }
        }
    }
    let _ = writeln!(s, "\n## Drag exponents, D = αU^β (Figs. 10–11)\n\n| case | quantity | paper | ours |\n|---|---|---|---|");
    if let Some(d) = runs
        .iter()
        .find(|r| r.name == "paper-rigid-2.0")
        .and_then(|r| r.report.drag.as_ref())
    {
        let _ = writeln!(
            s,
            "| paper-rigid-2.0 | β, all U ≥ 0.2 m/s | 2.10 | {} |",
            fmt_fit(&d.fit)
        );
        let _ = writeln!(
            s,
            "| paper-rigid-2.0 | drag transition (breakpoint) | ≈ 1.7 m/s (text), 1.6 (caption) | {} |",
            d.u_break.map_or("none".into(), |b| format!(
                "{b:.2} m/s ({})",
                if d.u_break_detected { "largest jump of the smoothed C_D" } else { "given" }
            ))
        );
        let _ = writeln!(
            s,
            "| paper-rigid-2.0 | β below the breakpoint | 1.96 | {} |",
            fmt_fit(&d.fit_below)
        );
        let _ = writeln!(
            s,
            "| paper-rigid-2.0 | β above the breakpoint | 1.98 | {} |",
            fmt_fit(&d.fit_above)
        );
    }
    for r in runs.iter().filter(|r| r.name.starts_with("paper-flex")) {
        let fit = r.report.ushape_fit(r.series.get("u_mean").unwrap_or(&[]));
        let _ = writeln!(
            s,
            "| {} | β in the U-shaped mode | 4/3 | {} |",
            r.name,
            if let Some((_, fit)) = &fit {
                fmt_fit(fit)
            } else {
                "no U-shaped span".into()
            }
        );
    }
    let _ = writeln!(
        s,
        "\n## Events (Sec. III A)\n\n| case | event | paper [m/s] | ours |\n|---|---|---|---|"
    );
    for (name, u_paper) in FLAPPING {
        let Some(r) = runs.iter().find(|r| r.name == name) else {
            continue;
        };
        let ours = r
            .report
            .modes
            .iter()
            .find(|m| m.mode == analysis::modes::Mode::Flapping)
            .map_or(
                format!("not seen (run reached u = {:.2} m/s)", r.report.u_last),
                |m| format!("u = {:.2} m/s (t = {:.3} s)", m.u_start, m.t_start),
            );
        let _ = writeln!(s, "| {name} | flapping onset | {u_paper} | {ours} |");
    }
    for r in runs.iter().filter(|r| r.name.starts_with("paper-flex")) {
        let ours = r
            .report
            .shedding_onset
            .map_or("not detected".to_string(), |o| {
                format!(
                    "u = {:.2} m/s (t = {:.3} s; lift criterion of `analyze`)",
                    o.u, o.t
                )
            });
        let _ = writeln!(s, "| {} | vortex shedding onset | ≈ 1.5 | {ours} |", r.name);
    }
    for r in runs.iter().filter(|r| r.name.starts_with("paper-flex")) {
        let modes: Vec<String> = r
            .report
            .modes
            .iter()
            .map(|m| format!("{} from u = {:.2}", m.mode.name(), m.u_start))
            .collect();
        let _ = writeln!(
            s,
            "| {} | mode sequence | U-shape → flapping → closed | {} |",
            r.name,
            modes.join(", ")
        );
    }
    let _ = writeln!(
        s,
        "\nFigures: `figures/` (fig02, fig06 shapes, fig07–fig12, and the vorticity fields fig13–fig15 at \
         the caption times reached; SVG with the CSV of each); per case: `<case>/figures/` \
         (fiber shapes of Fig. 6, smoothing, fits, lift, flow fields)."
    );
    s
}
