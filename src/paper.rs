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
    /// Its [`analysis::ENDS_FILE`] (a record's case), None where the ends are the series'.
    ends: Option<Table>,
    /// Its analysis; the cases all have a fiber, so `report.drag_smoothed` is the smoothed
    /// drag of every sample.
    report: Report,
    /// Its `run.json` (None if missing or unreadable).
    run: Option<serde_json::Value>,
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

/// The velocities from which the paper's 5.0 and 8.0 cm fibers are closed [m/s] (Sec. III B:
/// the drag coefficient nearly constant "after velocity of about 6.6 m/s for the fiber of
/// length 5.0 cm and about 3.5 m/s for the fiber of length 8.0 cm").
const CLOSED: [(&str, f64); 2] = [("paper-flex-5.0", 6.6), ("paper-flex-8.0", 3.5)];

/// Analyses every case directory under `out` that has a `series.csv`, then writes the
/// combined figures to `<out>/figures/` and `<out>/paper_comparison.md`. Returns the files
/// written.
///
/// In a record ([`write_record`]: `out` holds [`RECORD_FILE`]) the cases get no `figures/` of
/// their own and the table says so.
pub fn figures_and_table(out: &Path, quick: bool) -> Result<Vec<PathBuf>, AnalysisError> {
    Ok(analysed_figures_and_table(out, quick)?.0)
}

/// [`figures_and_table`], returning the analysed cases too.
fn analysed_figures_and_table(
    out: &Path,
    quick: bool,
) -> Result<(Vec<PathBuf>, Vec<CaseRun>), AnalysisError> {
    let record = out.join(RECORD_FILE).is_file();
    let opt = analysis::Options {
        figures: !record,
        ..Default::default()
    };
    let mut runs = Vec::new();
    for name in CASES {
        let dir = out.join(name);
        if !dir.join("series.csv").is_file() {
            continue;
        }
        let report = analysis::analyze(&dir, &opt)?;
        let case = analysis::run_case_of(&dir)?;
        // The rows the analysis saw: a running case's series has grown since.
        let series = Table::read(&dir.join("series.csv"))?.truncated(report.samples);
        let ends = analysis::ends_table(&dir)?;
        let run = std::fs::read_to_string(dir.join("run.json"))
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok());
        runs.push(CaseRun {
            name: name.to_string(),
            case,
            series,
            ends,
            report,
            run,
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
        let tab = r.ends.as_ref().unwrap_or(&r.series);
        let u = tab.col("u_mean")?;
        for (end, col) in [("end 1", "end1_y"), ("end 2", "end2_y")] {
            f7 = f7.with(Series::new(
                format!("{} {end}", r.name),
                zip(u, tab.col(col)?),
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
        .filter(|r| FIG9_CASES.contains(&r.name.as_str()))
    {
        let delta = converted_thickness(r);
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
    let table = comparison(&runs, quick, record);
    let path = out.join("paper_comparison.md");
    crate::output::write_atomic(&path, table.as_bytes())
        .map_err(|e| AnalysisError::Write(format!("{}: {e}", path.display())))?;
    written.push(path);
    Ok((written, runs))
}

/// Steps, wall time and builds of a `run.json`, as the table's cells: the wall time summed over
/// the run's segments (its start and every resume), with "+ ?" where a segment's was not
/// recorded (older builds; the last segment's is `wall_s`).
fn run_summary(run: Option<&serde_json::Value>) -> (String, String, String) {
    let Some(run) = run else {
        return ("–".into(), "–".into(), "–".into());
    };
    let steps = run
        .get("steps")
        .and_then(|v| v.as_u64())
        .map_or("–".into(), |n| n.to_string());
    let segments = run
        .get("segments")
        .and_then(|v| v.as_array())
        .cloned()
        .unwrap_or_default();
    let last_wall = run.get("wall_s").and_then(|v| v.as_f64());
    let (mut wall, mut unknown) = (0.0, 0usize);
    for (i, seg) in segments.iter().enumerate() {
        match seg.get("wall_s").and_then(|v| v.as_f64()) {
            Some(w) => wall += w,
            None if i + 1 == segments.len() && last_wall.is_some() => {
                wall += last_wall.unwrap_or(0.0)
            }
            None => unknown += 1,
        }
    }
    if segments.is_empty() {
        wall = last_wall.unwrap_or(0.0);
    }
    let wall = format!(
        "{:.2}{}",
        wall / 3600.0,
        if unknown > 0 {
            format!(" + ? ({unknown} of {} parts not recorded)", segments.len())
        } else {
            String::new()
        }
    );
    let mut builds: Vec<String> = segments
        .iter()
        .filter_map(|seg| {
            seg.get("git_hash")
                .and_then(|v| v.as_str())
                .map(String::from)
        })
        .collect();
    builds.dedup();
    if builds.is_empty() {
        if let Some(h) = run.get("git_hash").and_then(|v| v.as_str()) {
            builds.push(h.to_string());
        }
    }
    let builds = if builds.is_empty() {
        "–".to_string()
    } else {
        builds.join(", ")
    };
    (steps, wall, builds)
}

/// The case keys a run changed when it was resumed (`fibersph resume --set`), as a table
/// cell: "from t = T s: KEY=VALUE, …" per change, leaving out the end time and the outputs
/// (they do not change the physics); "none" if there were none.
fn run_changes(run: Option<&serde_json::Value>) -> String {
    let changes = run
        .and_then(|r| r.get("changes"))
        .and_then(|c| c.as_array())
        .cloned()
        .unwrap_or_default();
    let cells: Vec<String> = changes
        .iter()
        .filter_map(|c| {
            let t = c.get("t")?.as_f64()?;
            let keys: Vec<&str> = c
                .get("set")?
                .as_array()?
                .iter()
                .filter_map(|k| k.as_str())
                .filter(|k| !k.starts_with("time.t_end=") && !k.starts_with("output."))
                .collect();
            (!keys.is_empty()).then(|| format!("from t = {t:.3} s: {}", keys.join(", ")))
        })
        .collect();
    if cells.is_empty() {
        "none".into()
    } else {
        cells.join("; ")
    }
}

/// The file that marks a folder as a study's record ([`write_record`]).
pub const RECORD_FILE: &str = "record.json";

/// The row interval of a record's `series.csv` [s].
pub const RECORD_EVERY: f64 = 0.01;

/// Writes the record of the study in `study` (its `<case>/` run directories) into `record`:
/// the study's own figures and table first (`study/figures/`; the flow fields of Figs. 13–15
/// need its snapshots), then per case `case.toml`, `run.json`, `summary.json`, `series.csv`
/// thinned to [`RECORD_EVERY`] ([`crate::output::series::thin`]: the impulses kept),
/// [`analysis::ENDS_FILE`] (the fiber ends at every row: the modes and the swing of the record
/// are its run's, not those of the thinned rows) and `fiber.csv` at the output times nearest to the mode changes and the end; the flow-field
/// PNGs of Figs. 13–15, [`RECORD_FILE`], and the figures and table of the record (from the
/// record alone, as `fibersph paper --figures-only --out RECORD` writes them again).
/// A case already in `record` that the study does not hold is kept as it was; [`RECORD_FILE`]
/// names each case's study, build and date (`sources`), so a record can be written again from
/// a study of some of its cases. A rewritten case's flow-field PNGs are the study's or none.
/// Returns the files of the record's figures and table.
pub fn write_record(study: &Path, record: &Path) -> Result<Vec<PathBuf>, AnalysisError> {
    let werr =
        |p: &Path, e: &dyn std::fmt::Display| AnalysisError::Write(format!("{}: {e}", p.display()));
    if let (Ok(a), Ok(b)) = (study.canonicalize(), record.canonicalize()) {
        if a == b {
            return Err(AnalysisError::Write(format!(
                "{}: the record must be another folder than the study",
                record.display()
            )));
        }
    }
    let quick_study = CASES.iter().any(|n| {
        analysis::run_case_of(&study.join(n)).is_ok_and(|c| c.domain.dx > 1.0e-3 * (1.0 + 1e-9))
    });
    // The study's own figures and table, and its cases' analyses (their mode changes).
    let (_, runs) = analysed_figures_and_table(study, quick_study)?;
    let mut kept = Vec::new();
    for r in &runs {
        let name = r.name.as_str();
        let src = study.join(name);
        let dst = record.join(name);
        std::fs::create_dir_all(&dst).map_err(|e| werr(&dst, &e))?;
        for f in ["case.toml", "run.json", "summary.json"] {
            if src.join(f).is_file() {
                std::fs::copy(src.join(f), dst.join(f)).map_err(|e| werr(&dst.join(f), &e))?;
            }
        }
        let series = src.join("series.csv");
        let text = std::fs::read_to_string(&series).map_err(|e| werr(&series, &e))?;
        let thin =
            crate::output::series::thin(&text, RECORD_EVERY).map_err(|e| werr(&series, &e))?;
        let path = dst.join("series.csv");
        crate::output::write_atomic(&path, thin.as_bytes()).map_err(|e| werr(&path, &e))?;
        if r.case.fiber.is_empty() {
            let _ = std::fs::remove_file(dst.join(analysis::ENDS_FILE));
        } else {
            let ends = analysis::end_columns(&text).map_err(|e| werr(&series, &e))?;
            let path = dst.join(analysis::ENDS_FILE);
            crate::output::write_atomic(&path, ends.as_bytes()).map_err(|e| werr(&path, &e))?;
        }
        let mut want: Vec<f64> = r.report.modes.iter().map(|m| m.t_start).collect();
        want.push(r.report.t_last);
        if src.join("fiber.csv").is_file() {
            fiber_rows_at(&src.join("fiber.csv"), &dst.join("fiber.csv"), &want)?;
        }
        kept.push(name);
    }
    let (from, to) = (study.join("figures"), record.join("figures"));
    std::fs::create_dir_all(&to).map_err(|e| werr(&to, &e))?;
    let is_field = |n: &str| {
        ["fig13_", "fig14_", "fig15_"]
            .iter()
            .any(|p| n.starts_with(p))
            && n.ends_with(".png")
    };
    // A rewritten case's flow fields are the new run's or none: a field of the run it
    // replaces is removed.
    let stem = |name: &str| format!("_{}_", name.replace('.', "_"));
    if let Ok(entries) = std::fs::read_dir(&to) {
        for entry in entries.flatten() {
            let n = entry.file_name().to_string_lossy().into_owned();
            if is_field(&n) && kept.iter().any(|c| n.contains(&stem(c))) {
                std::fs::remove_file(entry.path()).map_err(|e| werr(&entry.path(), &e))?;
            }
        }
    }
    if let Ok(entries) = std::fs::read_dir(&from) {
        for entry in entries.flatten() {
            let n = entry.file_name().to_string_lossy().into_owned();
            if is_field(&n) {
                std::fs::copy(entry.path(), to.join(&n)).map_err(|e| werr(&to.join(&n), &e))?;
            }
        }
    }
    // Each case's source: this study for the cases written now, the earlier record's for the
    // others kept in the folder (a record may be written again from a study of some cases).
    let written = crate::output::runinfo::now_utc();
    let git_hash = crate::output::runinfo::git_hash();
    let old: serde_json::Value = std::fs::read_to_string(record.join(RECORD_FILE))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .unwrap_or_default();
    let mut sources = serde_json::Map::new();
    let mut cases = Vec::new();
    for name in CASES {
        if !record.join(name).join("series.csv").is_file() {
            continue;
        }
        cases.push(name);
        let source = if kept.contains(&name) {
            serde_json::json!({
                "study": study.display().to_string(),
                "written": written,
                "git_hash": git_hash,
            })
        } else if let Some(s) = old["sources"].get(name) {
            s.clone()
        } else {
            // A record from before the per-case sources: its study, when it lists the case.
            let listed = old["cases"]
                .as_array()
                .is_some_and(|c| c.iter().any(|c| c == name));
            match listed {
                true => serde_json::json!({
                    "study": old["study"],
                    "written": old["written"],
                    "git_hash": old["git_hash"],
                }),
                false => serde_json::json!({ "study": null }),
            }
        };
        sources.insert(name.to_string(), source);
    }
    let marker = serde_json::json!({
        "written_by": format!("fibersph {} paper --out {} --record {}", crate::VERSION, study.display(), record.display()),
        "written": written,
        "git_hash": git_hash,
        "study": study.display().to_string(),
        "series_every_s": RECORD_EVERY,
        "cases": cases,
        "written_now": kept,
        "sources": sources,
    });
    let path = record.join(RECORD_FILE);
    let text = serde_json::to_string_pretty(&marker).expect("json");
    crate::output::write_atomic(&path, text.as_bytes()).map_err(|e| werr(&path, &e))?;
    figures_and_table(record, quick_study)
}

/// Copies the header of `fiber.csv` at `src` and its rows at the output times nearest to each
/// of `want` [s] into `dst` (two passes over the file: its times, then the rows).
fn fiber_rows_at(src: &Path, dst: &Path, want: &[f64]) -> Result<(), AnalysisError> {
    use std::io::BufRead;
    let werr =
        |p: &Path, e: &dyn std::fmt::Display| AnalysisError::Write(format!("{}: {e}", p.display()));
    let open = || -> Result<std::io::Lines<std::io::BufReader<std::fs::File>>, AnalysisError> {
        Ok(std::io::BufReader::new(std::fs::File::open(src).map_err(|e| werr(src, &e))?).lines())
    };
    let first_cell = |line: &str| line.split(',').next().unwrap_or("").to_string();
    let mut times: Vec<(String, f64)> = Vec::new();
    for line in open()?.skip(1) {
        let line = line.map_err(|e| werr(src, &e))?;
        let cell = first_cell(&line);
        if times.last().is_some_and(|(c, _)| *c == cell) {
            continue;
        }
        if let Ok(t) = cell.parse::<f64>() {
            times.push((cell, t));
        }
    }
    let chosen: std::collections::HashSet<String> = want
        .iter()
        .filter_map(|&w| {
            analysis::nearest(times.len(), |k| times[k].1, w).map(|k| times[k].0.clone())
        })
        .collect();
    let mut out = String::new();
    for (i, line) in open()?.enumerate() {
        let line = line.map_err(|e| werr(src, &e))?;
        if i == 0 || chosen.contains(&first_cell(&line)) {
            out.push_str(&line);
            out.push('\n');
        }
    }
    crate::output::write_atomic(dst, out.as_bytes()).map_err(|e| werr(dst, &e))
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

/// The cases of Fig. 9, whose drag the paper converts to a soap film by Eq. (28).
const FIG9_CASES: [&str; 2] = ["paper-rigid-2.0", "paper-flex-3.3"];

/// The film thickness δ [m] of Eq. (28) that the case's analysis used (the flexible fiber's
/// 1.6 µm where it has no drag analysis).
fn converted_thickness(r: &CaseRun) -> f64 {
    r.report.drag.as_ref().map_or(1.6e-6, |d| d.thickness)
}

/// The flow velocities [m/s] at which the table gives the converted drag of Eq. (28).
const EQ28_SPEEDS: [f64; 4] = [0.5, 1.0, 1.5, 2.0];

/// Each flapping span of a run: its frequency and amplitude (half the peak-to-peak swing of an
/// end's y, over the fiber's length) and the velocities it spans.
fn flapping_spans(r: &CaseRun) -> String {
    let modes = &r.report.modes;
    let spans: Vec<String> = modes
        .iter()
        .enumerate()
        .filter(|(_, m)| m.mode == analysis::modes::Mode::Flapping)
        .map(|(k, m)| {
            let u_end = modes.get(k + 1).map_or(r.report.u_last, |n| n.u_start);
            let f = m
                .frequency_hz
                .map_or("frequency not found".into(), |f| format!("{f:.1} Hz"));
            let a = m.amplitude.map_or("amplitude not found".into(), |a| {
                format!("{:.2} L", a / r.case.fiber[0].length)
            });
            format!("{f}, {a} (u = {:.2}–{u_end:.2} m/s)", m.u_start)
        })
        .collect();
    if spans.is_empty() {
        "no flapping span".into()
    } else {
        spans.join("; ")
    }
}

fn comparison(runs: &[CaseRun], quick: bool, record: bool) -> String {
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
    if record {
        let _ = writeln!(
            s,
            "This folder is a record of a study (`{RECORD_FILE}` names each case's study, build and date): each case's \
             `case.toml`, `run.json`, `summary.json`, `series.csv` thinned to one row per {} ms \
             (values at their times, forces as means over the kept intervals), `ends.csv` (the \
             fiber ends at every row of the run, from which the modes and the swing are read) \
             and `fiber.csv` at the mode changes and the end. `fibersph paper --figures-only --out` this folder \
             writes the table and the figures again from it; the flow fields of Figs. 13–15 \
             are the study's (its snapshots are not kept).\n",
            RECORD_EVERY * 1e3
        );
    }
    let _ = writeln!(s, "## Cases\n\n| case | dx [mm] | t reached [s] | u_mean at the end [m/s] | steps | wall time [h] | builds (git) | changed on resuming |\n|---|---|---|---|---|---|---|---|");
    for r in runs {
        let (steps, wall, builds) = run_summary(r.run.as_ref());
        // The series' last step: `run.json` holds a running case's steps at its start only.
        let steps = r
            .series
            .get("step")
            .and_then(|s| s.last())
            .map_or(steps, |n| format!("{n:.0}"));
        // Where a case stopped short of its end, the table says why.
        let stopped = match r.run.as_ref().and_then(|v| v["status"].as_str()) {
            Some(st @ ("diverged" | "interrupted" | "running")) => format!(" ({st})"),
            _ => String::new(),
        };
        let _ = writeln!(
            s,
            "| {} | {} | {:.3}{stopped} | {:.3} | {steps} | {wall} | {builds} | {} |",
            r.name,
            r.case.domain.dx * 1e3,
            r.report.t_last,
            r.report.u_last,
            run_changes(r.run.as_ref())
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
                if d.u_break_detected { "largest jump of the smoothed C_D along the rising u_mean" } else { "given" }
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
        let show = |pick: fn(&analysis::UShapeFit) -> &Option<analysis::fit::PowerFit>| {
            fit.as_ref()
                .map_or("no U-shaped span".into(), |f| fmt_fit(pick(f)))
        };
        let _ = writeln!(
            s,
            "| {} | β in the U-shaped mode, drag per unit profile length D/L_y (the quantity of Figs. 10–11) | 4/3 | {} |",
            r.name,
            show(|f| &f.per_length)
        );
        let _ = writeln!(
            s,
            "| {} | β in the U-shaped mode, drag D (Alben et al.'s quantity) | (4/3 in Alben et al.) | {} |",
            r.name,
            show(|f| &f.drag)
        );
    }
    // Above about 3 m/s the 5.0 and 8.0 cm fibers close and their drag goes as U² (Sec. III B,
    // Figs. 11(c)-(d)); the drag coefficient is nearly constant once closed (Fig. 12).
    for (name, u_closed) in CLOSED {
        let Some(r) = runs.iter().find(|r| r.name == name) else {
            continue;
        };
        let u = r.series.get("u_mean").unwrap_or(&[]);
        let above = if r.report.u_last < 3.5 {
            format!(
                "not reached (the run reached u = {:.2} m/s)",
                r.report.u_last
            )
        } else {
            fmt_fit(&analysis::fit::power_law(
                u,
                &r.report.drag_per_length_smoothed,
                3.0,
                f64::INFINITY,
            ))
        };
        let _ = writeln!(
            s,
            "| {name} | β above 3 m/s, D/L_y (Fig. 11: \"proportional to U²\") | 2 | {above} |"
        );
        let in_closed = match r.report.span_range(analysis::modes::Mode::Closed) {
            None => "no closed span".to_string(),
            Some((lo, hi)) => fmt_fit(&analysis::fit::power_law(
                u,
                &r.report.drag_per_length_smoothed,
                lo,
                hi,
            )),
        };
        let _ = writeln!(
            s,
            "| {name} | β in the closed mode, D/L_y (C_D nearly constant from u ≈ {u_closed} m/s, Fig. 12) | 2 | {in_closed} |"
        );
    }
    let _ = writeln!(
        s,
        "\n## Converted drag, Eq. (28) (Fig. 9)\n\nD* = D δ/δ0 (δ0 = 1 m) per unit profile \
         length, smoothed, at the first row where u_mean reaches U. The paper matched δ to \
         Alben et al.'s soap-film data (δ = 2.1 µm rigid, 1.6 µm for 3.3 cm) and states only \
         that the converted drag \"agree[s] very well\" with them; neither their points nor the \
         paper's curve are given as numbers, so this is ours for a reader who has them.\n\n\
         | case | δ [µm] | U [m/s] | D*/L_y [mN/m] | D/L_y [N/m², per unit depth] |\n|---|---|---|---|---|"
    );
    for r in runs
        .iter()
        .filter(|r| FIG9_CASES.contains(&r.name.as_str()))
    {
        let delta = converted_thickness(r);
        let (Some(u), Some(ly)) = (r.series.get("u_mean"), r.series.get("profile_length")) else {
            continue;
        };
        for target in EQ28_SPEEDS {
            let row = (0..u.len().min(r.report.drag_smoothed.len()))
                .find(|&i| u[i] >= target && ly[i] > 0.0)
                .map(|i| r.report.drag_smoothed[i] / ly[i]);
            let _ = match row {
                Some(d) => writeln!(
                    s,
                    "| {} | {:.1} | {target} | {:.3} | {d:.1} |",
                    r.name,
                    delta * 1e6,
                    d * delta * 1e3
                ),
                None => writeln!(
                    s,
                    "| {} | {:.1} | {target} | not reached | |",
                    r.name,
                    delta * 1e6
                ),
            };
        }
    }
    let _ = writeln!(
        s,
        "\n## Events (Sec. III A)\n\n| case | event | paper [m/s] | ours |\n|---|---|---|---|"
    );
    // The first span of a mode: its velocity and time, or how far the run got.
    let first = |r: &CaseRun, mode: analysis::modes::Mode| {
        r.report.modes.iter().find(|m| m.mode == mode).map_or(
            format!("not seen (run reached u = {:.2} m/s)", r.report.u_last),
            |m| format!("u = {:.2} m/s (t = {:.3} s)", m.u_start, m.t_start),
        )
    };
    let events = FLAPPING
        .iter()
        .map(|&(n, u)| {
            (
                n,
                "flapping onset",
                format!("{u}"),
                analysis::modes::Mode::Flapping,
            )
        })
        .chain(CLOSED.iter().map(|&(n, u)| {
            (
                n,
                "closed from",
                format!("≈ {u}"),
                analysis::modes::Mode::Closed,
            )
        }));
    for (name, event, paper, mode) in events {
        if let Some(r) = runs.iter().find(|r| r.name == name) {
            let _ = writeln!(s, "| {name} | {event} | {paper} | {} |", first(r, mode));
        }
    }
    for r in runs {
        let c = r.report.options.shedding;
        let ours = r.report.shedding_onset.map_or(
            format!(
                "not detected (the lift's peak-to-peak over {:.0} ms below {} of the drag)",
                c.window * 1e3,
                c.fraction
            ),
            |o| {
                format!(
                    "u = {:.2} m/s (t = {:.3} s; lift criterion of `analyze`)",
                    o.u, o.t
                )
            },
        );
        // The paper: all three flexible fibers shed from about 1.5 m/s (Sec. III A); the
        // rigid fiber's drag transition at 1.6-1.7 m/s "happens when vortex shedding appears".
        let paper = if r.name == "paper-rigid-2.0" {
            "≈ 1.6–1.7 (at the drag transition)"
        } else {
            "≈ 1.5"
        };
        let _ = writeln!(
            s,
            "| {} | vortex shedding onset | {paper} | {ours} |",
            r.name
        );
    }
    // Per u_mean bin of the ends' track: the swing (the flapping criterion) and the ends'
    // smallest distance (the closed one).
    type BinRow = (&'static str, &'static str, fn(&analysis::SwingBin) -> f64);
    let per_bin: [BinRow; 2] = [
        (
            "the ends' swing, largest peak-to-peak / L per u_mean bin [m/s] (flapping above 0.2)",
            "\"swing slightly\" in the U shape, \"flap with large amplitude\" at the onset",
            |b| b.swing_over_length,
        ),
        (
            "the ends' smallest distance / L per u_mean bin [m/s] (closed below 0.1)",
            "\"the two ends of the fiber may combine together\"",
            |b| b.min_gap_over_length,
        ),
    ];
    for (quantity, paper, value) in per_bin {
        for r in runs.iter().filter(|r| r.name.starts_with("paper-flex")) {
            let bins: Vec<String> = r
                .report
                .end_swing
                .iter()
                .map(|b| format!("{:.1}–{:.1}: {:.2}", b.u_from, b.u_to, value(b)))
                .collect();
            let ours = if bins.is_empty() {
                "no end points".to_string()
            } else {
                bins.join("; ")
            };
            let _ = writeln!(s, "| {} | {quantity} | {paper} | {ours} |", r.name);
        }
    }
    for r in runs.iter().filter(|r| r.name.starts_with("paper-flex")) {
        let _ = writeln!(
            s,
            "| {} | flapping: frequency of the ends' y, amplitude (half peak-to-peak) / L, per span | \
             not stated (Fig. 6(b): \"flap with large amplitude\") | {} |",
            r.name,
            flapping_spans(r)
        );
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
        "\n## Where ours differs, and where the evidence is\n\n\
         Each case is one run; the spread of a pair of runs whose fiber is moved by 1e-9 m is 2 % in \
         the drag (means over 50 ms) and 0.1 % in u_mean over 0.1–0.3 s for the 8.0 cm fiber at \
         dx = 1 mm (docs/performance.md, \"Fiber sub-steps\"); over the whole 4 s it has not \
         been measured. The sections named are those \
         of the repository's docs/fluid-fidelity.md.\n\n\
         * u_mean against the captions and the fibers' drag: the momentum budget of each caption \
         interval, `python3 docs/scripts/caption_budget.py <case folder>` (\"What the captions say \
         about the paper's drag\").\n\
         * The walls' share of it: `fibersph validate channel` against the exact start-up flow \
         (\"At the paper's resolution, dx = 1 mm\", \"A wall image from the wall's momentum balance\").\n\
         * A short fiber's swing counted as flapping from the shedding onset, the rigid fiber's \
         transition: \"The rigid 2.0 and the 3.3 cm cases from rest with the defaults, dx = 1 mm\".\n\
         * The 5.0 cm fiber not closing, the drag above 3 m/s, the 8.0 cm run's blow where its ends \
         meet: \"What remains\"; the held midpoint (a pin or a clamp): \"The held midpoint\"."
    );
    let _ = writeln!(
        s,
        "\nFigures: `figures/` (fig02, fig06 shapes, fig07–fig12, and the vorticity fields fig13–fig15 at \
         the caption times reached; SVG with the CSV of each); per case: `<case>/figures/` \
         (fiber shapes of Fig. 6, smoothing, fits, lift, flow fields)."
    );
    s
}
