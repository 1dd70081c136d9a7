//! Post-processing of a run directory (`fibersph analyze`): drag smoothing (Eqs. 26–27),
//! power-law fits, drag coefficient and the thickness conversion (Eq. 28), bending modes,
//! the shedding onset, and the figures of the paper's kind. Reads only `case.toml`,
//! `series.csv` and `fiber.csv`, so it works on finished, interrupted and running runs.

pub mod fit;
pub mod modes;
pub mod plot;
pub mod smooth;

use crate::case::{self, Case, Constraint};
use crate::output::vtk::xml_attr;
use fit::PowerFit;
use modes::{EndSample, ModeCriteria, ModeSpan};
use plot::{Figure, Series, Style};
use serde::Serialize;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// Options of the analysis.
#[derive(Debug, Clone, Serialize)]
pub struct Options {
    /// h^t of Eq. (26) [s] (paper: 0.01 s).
    pub smoothing_length: f64,
    /// Velocities below this are left out of the fits [m/s] (paper: 0.2 m/s).
    pub u_min: f64,
    /// The breakpoint of the piecewise fit [m/s]; detected from the drag coefficient if None.
    pub u_break: Option<f64>,
    /// δ of Eq. (28) [m]; by default 2.1 µm for a rigid fiber and 1.6 µm otherwise (the
    /// paper's converted thicknesses).
    pub thickness: Option<f64>,
    pub modes: ModeCriteria,
    pub shedding: SheddingCriteria,
    /// Write the run's `figures/` (default); without, only `summary.json` (a study's record,
    /// whose figures are the study's combined ones).
    #[serde(skip)]
    pub figures: bool,
}

/// When the lift counts as shedding: its peak-to-peak (less trend) over `window` s exceeds
/// `fraction` of the mean smoothed drag there, for `min_duration` s.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct SheddingCriteria {
    pub window: f64,
    pub fraction: f64,
    pub min_duration: f64,
}

impl Default for SheddingCriteria {
    fn default() -> Self {
        Self {
            window: 0.05,
            fraction: 0.25,
            min_duration: 0.05,
        }
    }
}

impl Default for Options {
    fn default() -> Self {
        Self {
            smoothing_length: 0.01,
            u_min: 0.2,
            u_break: None,
            thickness: None,
            modes: ModeCriteria::default(),
            shedding: SheddingCriteria::default(),
            figures: true,
        }
    }
}

/// Why a run directory could not be analysed.
#[derive(Debug, thiserror::Error)]
pub enum AnalysisError {
    #[error("{0}: {1}")]
    Read(PathBuf, String),
    #[error("{0}: column '{1}' missing")]
    Column(PathBuf, String),
    #[error("{0}")]
    Write(String),
    /// A run directory's `case.toml` that does not load (the error names the file).
    #[error(transparent)]
    Case(#[from] crate::case::CaseError),
}

/// The columns of a CSV file with `name [unit]` headers, by name.
pub struct Table {
    pub path: PathBuf,
    columns: HashMap<String, Vec<f64>>,
    pub rows: usize,
}

impl Table {
    /// Reads a CSV file whose header cells are `name [unit]`; empty cells are NaN.
    pub fn read(path: &Path) -> Result<Self, AnalysisError> {
        let err = |e: String| AnalysisError::Read(path.to_path_buf(), e);
        let mut rd = csv::ReaderBuilder::new()
            .flexible(true)
            .from_path(path)
            .map_err(|e| err(e.to_string()))?;
        let names: Vec<String> = rd
            .headers()
            .map_err(|e| err(e.to_string()))?
            .iter()
            .map(|h| h.split('[').next().unwrap_or(h).trim().to_string())
            .collect();
        let mut cols: Vec<Vec<f64>> = vec![Vec::new(); names.len()];
        let mut rows = 0;
        for rec in rd.records() {
            // A row cut short by a running writer is skipped.
            let Ok(rec) = rec else { continue };
            if rec.len() != names.len() {
                continue;
            }
            for (k, cell) in rec.iter().enumerate() {
                cols[k].push(cell.trim().parse().unwrap_or(f64::NAN));
            }
            rows += 1;
        }
        Ok(Self {
            path: path.to_path_buf(),
            columns: names.into_iter().zip(cols).collect(),
            rows,
        })
    }

    /// Column `name`.
    pub fn col(&self, name: &str) -> Result<&[f64], AnalysisError> {
        self.columns
            .get(name)
            .map(|v| v.as_slice())
            .ok_or_else(|| AnalysisError::Column(self.path.clone(), name.to_string()))
    }

    /// Column `name` if present.
    pub fn get(&self, name: &str) -> Option<&[f64]> {
        self.columns.get(name).map(|v| v.as_slice())
    }

    /// The table cut to its first `rows` rows (all of them if it has fewer): a file that a
    /// running writer keeps appending to, read twice, read as the first time.
    pub fn truncated(mut self, rows: usize) -> Self {
        let rows = rows.min(self.rows);
        for c in self.columns.values_mut() {
            c.truncate(rows);
        }
        self.rows = rows;
        self
    }
}

/// The fiber ends' columns of `series.csv` at the run's own row rate, beside a series thinned
/// for a record ([`end_columns`]): the ends of a fiber that swings at 25 Hz, read every 10 ms,
/// lose their peaks, and the modes and the swing of a record would then not be its run's.
pub const ENDS_FILE: &str = "ends.csv";

/// The columns of [`ENDS_FILE`], in its order: what the modes, the swing and Fig. 7 read.
pub const END_COLUMNS: [&str; 6] = ["t", "u_mean", "end1_x", "end1_y", "end2_x", "end2_y"];

/// [`ENDS_FILE`] of run directory `dir` if it has one (a record's case), else None: the
/// ends are then those of `series.csv`.
pub fn ends_table(dir: &Path) -> Result<Option<Table>, AnalysisError> {
    let path = dir.join(ENDS_FILE);
    if !path.is_file() {
        return Ok(None);
    }
    let tab = Table::read(&path)?;
    for c in END_COLUMNS {
        tab.col(c)?;
    }
    Ok(Some(tab))
}

/// The [`END_COLUMNS`] of a `series.csv` text (header `name [unit]`), every row, each value
/// to 7 significant digits (0.1 µm on a 0.1 m channel, 1 µs on a 4 s run): the content of
/// [`ENDS_FILE`]. An error names the row or the missing column.
pub fn end_columns(series: &str) -> Result<String, String> {
    let mut lines = series.lines();
    let header = lines.next().ok_or("an empty series")?;
    let cells: Vec<&str> = header.split(',').collect();
    let names: Vec<&str> = cells
        .iter()
        .map(|c| c.split(" [").next().unwrap_or(c).trim())
        .collect();
    let idx: Vec<usize> = END_COLUMNS
        .iter()
        .map(|want| {
            names
                .iter()
                .position(|n| n == want)
                .ok_or_else(|| format!("no column {want} in the header {header:?}"))
        })
        .collect::<Result<_, _>>()?;
    let mut out = String::with_capacity(series.len() / 3);
    out.push_str(&idx.iter().map(|&k| cells[k]).collect::<Vec<_>>().join(","));
    out.push('\n');
    for (n, line) in lines.enumerate() {
        let row: Vec<&str> = line.split(',').collect();
        if row.len() != cells.len() {
            // A row cut short by a writer still running (the last one) is left out.
            continue;
        }
        for (j, &k) in idx.iter().enumerate() {
            if j > 0 {
                out.push(',');
            }
            let cell = row[k].trim();
            if !cell.is_empty() {
                let v: f64 = cell
                    .parse()
                    .map_err(|e| format!("row {}: {} {cell:?}: {e}", n + 1, END_COLUMNS[j]))?;
                out.push_str(&format!("{v:.6e}"));
            }
        }
        out.push('\n');
    }
    Ok(out)
}

/// The width of the velocity bins of [`Report::end_swing`] [m/s].
pub const SWING_BIN: f64 = 0.5;

/// The ends' largest swing over a range of u_mean.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SwingBin {
    /// The bin [m/s].
    pub u_from: f64,
    pub u_to: f64,
    /// The largest per-end peak-to-peak of y over the mode window, less its trend, over the
    /// fiber length [-] (the `flapping` criterion flaps above `flap_amplitude`, 0.2).
    pub swing_over_length: f64,
    /// The smallest distance between the two ends over the bin, over the fiber length [-]
    /// (the `closed` criterion closes below `closed_gap`, 0.1).
    pub min_gap_over_length: f64,
}

/// The ends' swing of `ends` binned by u_mean ([`Report::end_swing`]).
pub fn swing_by_velocity(ends: &[EndSample], length: f64, window: f64) -> Vec<SwingBin> {
    // The largest swing and the smallest gap per bin index ⌊u/SWING_BIN⌋, in the order of
    // the bins.
    let mut bins: std::collections::BTreeMap<u64, (f64, f64)> = std::collections::BTreeMap::new();
    for (e, w) in ends.iter().zip(modes::swing(ends, window)) {
        if e.u.is_finite() && e.u >= 0.0 {
            let gap = (e.end2.0 - e.end1.0).hypot(e.end2.1 - e.end1.1) / length;
            let v = bins
                .entry((e.u / SWING_BIN) as u64)
                .or_insert((w / length, gap));
            *v = (v.0.max(w / length), v.1.min(gap));
        }
    }
    bins.into_iter()
        .map(|(k, (swing_over_length, min_gap_over_length))| SwingBin {
            u_from: k as f64 * SWING_BIN,
            u_to: (k + 1) as f64 * SWING_BIN,
            swing_over_length,
            min_gap_over_length,
        })
        .collect()
}

/// The drag analysis of a run with a fiber in a fluid.
#[derive(Debug, Clone, Serialize)]
pub struct DragAnalysis {
    /// D = αU^β over U ≥ u_min.
    pub fit: Option<PowerFit>,
    /// The breakpoint [m/s] (given, or the largest jump of the smoothed C_D).
    pub u_break: Option<f64>,
    pub u_break_detected: bool,
    pub fit_below: Option<PowerFit>,
    pub fit_above: Option<PowerFit>,
    /// The same fits for the drag per unit profile length.
    pub fit_per_length: Option<PowerFit>,
    /// δ of Eq. (28) used for the converted drag [m].
    pub thickness: f64,
    /// The smoothed drag [N/m], C_D [-] and profile length [m] at the end of the run.
    pub final_drag: f64,
    pub final_drag_coefficient: f64,
    pub final_profile_length: f64,
}

/// Onset of vortex shedding, from the lift (drag_y).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Onset {
    pub t: f64,
    pub u: f64,
}

/// What `analyze` found (also written, with the run's own summary, to `summary.json`).
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    pub options: Options,
    pub samples: usize,
    pub t_last: f64,
    pub u_last: f64,
    pub drag: Option<DragAnalysis>,
    pub modes: Vec<ModeSpan>,
    pub shedding_onset: Option<Onset>,
    /// The ends' swing against u_mean: per bin of [`SWING_BIN`] m/s, the largest of
    /// [`modes::swing`] over the bin's samples, over the fiber length (empty without a fiber).
    pub end_swing: Vec<SwingBin>,
    /// The figures written (file stems in `figures/`).
    pub figures: Vec<String>,
    /// The smoothed drag of every sample [N/m] (Eq. 26; empty without a fiber), for callers
    /// that draw more figures from it; not written to `summary.json`.
    #[serde(skip)]
    pub drag_smoothed: Vec<f64>,
    /// The smoothed drag per unit profile length of every sample [N/m²] (D/L_y, the quantity
    /// the paper's Figs. 10–11 plot; empty without a fiber); not written to `summary.json`.
    #[serde(skip)]
    pub drag_per_length_smoothed: Vec<f64>,
}

/// The power-law fits over the U-shaped mode ([`Report::ushape_fit`]).
#[derive(Debug, Clone)]
pub struct UShapeFit {
    /// The velocity range of the fit [m/s].
    pub range: (f64, f64),
    /// D = αU^β of the drag itself [N/m] (Alben et al.'s quantity).
    pub drag: Option<PowerFit>,
    /// D/L_y = αU^β of the drag per unit profile length [N/m²], the quantity of the paper's
    /// Figs. 10–11 (their captions), from which it reads β = 4/3.
    pub per_length: Option<PowerFit>,
}

impl Report {
    /// The power-law fits of the smoothed drag, and of the smoothed drag per unit profile
    /// length, over the U-shaped mode (Sec. III B, the paper's β = 4/3): from u_mean =
    /// max(the mode's start, 0.2 m/s) to the next mode's start; `u` is the run's u_mean
    /// column. A fit is None with too few points; the whole is None without a U-shaped span.
    pub fn ushape_fit(&self, u: &[f64]) -> Option<UShapeFit> {
        let (start, hi) = self.span_range(modes::Mode::UShape)?;
        let lo = start.max(0.2);
        Some(UShapeFit {
            range: (lo, hi),
            drag: fit::power_law(u, &self.drag_smoothed, lo, hi),
            per_length: fit::power_law(u, &self.drag_per_length_smoothed, lo, hi),
        })
    }

    /// The u_mean range [m/s] of the first span in `mode`: from its start to the next span's
    /// start (infinite for the last span); None if the run never was in `mode`.
    pub fn span_range(&self, mode: modes::Mode) -> Option<(f64, f64)> {
        let spans = &self.modes;
        let k = spans.iter().position(|m| m.mode == mode)?;
        let hi = spans.get(k + 1).map_or(f64::INFINITY, |n| n.u_start);
        Some((spans[k].u_start, hi))
    }

    /// What `fibersph analyze` prints of the run in `dir`: the samples, the fits, the
    /// breakpoint, the final drag, the modes, the shedding onset, the files written.
    pub fn text(&self, dir: &Path) -> String {
        use std::fmt::Write as _;
        let mut text = String::new();
        macro_rules! out {
            ($($a:tt)*) => {{
                let _ = writeln!(text, $($a)*);
            }};
        }
        out!(
            "analysed {} ({} samples, t = {:.4} s, u_mean = {:.4} m/s)",
            dir.display(),
            self.samples,
            self.t_last,
            self.u_last
        );
        if let Some(d) = &self.drag {
            let show = |name: &str, f: &Option<fit::PowerFit>| {
                match f {
                Some(f) => format!(
                    "  {name:<22} D = {:.4e} U^{:.3} (± {:.3}), R² = {:.4}, {} points, U = {:.3}-{:.3} m/s",
                    f.alpha, f.beta, f.beta_se, f.r2, f.n, f.u_min, f.u_max
                ),
                None => format!("  {name:<22} (too few points)"),
            }
            };
            out!("{}", show("drag fit", &d.fit));
            if let Some(b) = d.u_break {
                out!(
                    "  breakpoint             U = {b:.3} m/s ({})",
                    if d.u_break_detected {
                        "largest jump of C_D"
                    } else {
                        "given"
                    }
                );
            }
            out!("{}", show("below the breakpoint", &d.fit_below));
            out!("{}", show("above the breakpoint", &d.fit_above));
            out!("{}", show("drag per unit length", &d.fit_per_length));
            out!(
                "  final                  drag {:.4e} N/m, C_D {:.4}, profile length {:.4e} m",
                d.final_drag,
                d.final_drag_coefficient,
                d.final_profile_length
            );
        }
        for m in &self.modes {
            out!(
                "  mode {:<10} from t = {:.4} s (u_mean = {:.4} m/s){}",
                m.mode.name(),
                m.t_start,
                m.u_start,
                m.frequency_hz
                    .map_or(String::new(), |f| format!(", {f:.2} Hz")),
            );
        }
        if let Some(o) = self.shedding_onset {
            out!(
                "  shedding onset         t = {:.4} s, u_mean = {:.4} m/s",
                o.t,
                o.u
            );
        }
        out!(
            "  wrote {}/summary.json and {} figures in {}/figures/ (SVG, PNG, and the CSV of each)",
            dir.display(),
            self.figures.len(),
            dir.display()
        );
        text
    }
}

/// The case of run directory `dir`, from its `case.toml` ([`case::parse_run_case`]).
pub fn run_case_of(dir: &Path) -> Result<Case, AnalysisError> {
    let case_path = dir.join("case.toml");
    let source_name = case_path.to_string_lossy();
    let text = std::fs::read_to_string(&case_path).map_err(|e| case::CaseError::Read {
        source_name: source_name.to_string(),
        message: e.to_string(),
    })?;
    Ok(case::parse_run_case(&text, &source_name, &[])?)
}

/// Analyses run directory `dir`: writes `figures/` and merges the results into
/// `summary.json` (keeping what the run wrote there).
pub fn analyze(dir: &Path, opt: &Options) -> Result<Report, AnalysisError> {
    let case = run_case_of(dir)?;
    let series = Table::read(&dir.join("series.csv"))?;
    let fig_dir = dir.join("figures");
    if opt.figures {
        std::fs::create_dir_all(&fig_dir)
            .map_err(|e| AnalysisError::Write(format!("{}: {e}", fig_dir.display())))?;
    }
    let t = series.col("t")?;
    let u = series.col("u_mean")?;
    let mut figures = Vec::new();
    let mut save = |f: Figure, stem: &str| -> Result<(), AnalysisError> {
        if opt.figures {
            f.write(&fig_dir, stem).map_err(AnalysisError::Write)?;
            figures.push(stem.to_string());
        }
        Ok(())
    };
    save(
        Figure::new("Mean flow velocity (Fig. 2)", "t [s]", "u_mean [m/s]").with(Series::new(
            &case.name,
            zip(t, u),
            Style::Line,
        )),
        "u_mean",
    )?;
    let mut report = Report {
        options: opt.clone(),
        samples: series.rows,
        t_last: t.last().copied().unwrap_or(f64::NAN),
        u_last: u.last().copied().unwrap_or(f64::NAN),
        drag: None,
        modes: Vec::new(),
        shedding_onset: None,
        end_swing: Vec::new(),
        figures: Vec::new(),
        drag_smoothed: Vec::new(),
        drag_per_length_smoothed: Vec::new(),
    };
    let fiber = case.fiber.first();
    if let (Some(fc), Some(drag)) = (fiber, series.get("drag_x")) {
        let ly = series.col("profile_length")?;
        // The drag column holds means over the intervals since the previous rows: smoothed
        // from the intervals' middles to the rows' times, where u_mean and the shape are.
        let middles = smooth::interval_middles(t);
        let ds = smooth::smooth_at(t, &middles, drag, opt.smoothing_length);
        save(
            Figure::new("Smoothed and raw drag (Fig. 8)", "t [s]", "drag_x [N/m]")
                .with(Series::new(
                    "raw (interval means)",
                    zip(t, drag),
                    Style::Line,
                ))
                .with(Series::new(
                    format!("smoothed, Eq. 26, h_t = {} s", opt.smoothing_length),
                    zip(t, &ds),
                    Style::Line,
                )),
            "drag_smoothing",
        )?;
        let per_len: Vec<f64> = ds.iter().zip(ly).map(|(d, l)| d / l).collect();
        let analysis = drag_analysis(&case, t, u, &ds, ly, &per_len, opt);
        let cd = drag_coefficient(&case, u, &ds, ly);
        let fit_line = |f: &Option<PowerFit>, name: &str| -> Option<Series> {
            f.map(|f| {
                Series::new(
                    format!("{name}: β = {:.3} ± {:.3}", f.beta, f.beta_se),
                    f.curve(40),
                    Style::Dashed,
                )
            })
        };
        let keep = |v: &[f64]| -> Vec<(f64, f64)> {
            zip(u, v).into_iter().filter(|p| p.0 >= opt.u_min).collect()
        };
        let mut lin = Figure::new(
            "Drag against velocity (Fig. 10)",
            "u_mean [m/s]",
            "smoothed drag_x [N/m]",
        )
        .with(Series::new(&case.name, keep(&ds), Style::Points));
        let mut log = Figure::new(
            "Drag against velocity, log–log (Figs. 10–11)",
            "u_mean [m/s]",
            "smoothed drag_x [N/m]",
        )
        .log_log()
        .with(Series::new(&case.name, keep(&ds), Style::Points));
        for (f, name) in [
            (&analysis.fit, "fit"),
            (&analysis.fit_below, "below break"),
            (&analysis.fit_above, "above break"),
        ] {
            if let Some(s) = fit_line(f, name) {
                lin = lin.with(s.clone());
                log = log.with(s);
            }
        }
        save(lin, "drag_vs_u")?;
        save(log, "drag_vs_u_loglog")?;
        // Eq. (28): D* = D δ/δ0 with δ0 = 1 m (the 2D drag is per metre of depth).
        let converted: Vec<f64> = ds.iter().map(|d| d * analysis.thickness / 1.0).collect();
        save(
            Figure::new(
                "Drag per unit profile length, converted (Fig. 9, Eq. 28)",
                "u_mean [m/s]",
                &format!(
                    "D* / L_y [N/m] (D* = D δ/δ0 [N], δ = {:.1} µm)",
                    analysis.thickness * 1e6
                ),
            )
            .with(Series::new(
                &case.name,
                keep(
                    &converted
                        .iter()
                        .zip(ly)
                        .map(|(d, l)| d / l)
                        .collect::<Vec<_>>(),
                ),
                Style::Points,
            )),
            "drag_per_length_converted",
        )?;
        save(
            Figure::new(
                "Drag coefficient (Fig. 12)",
                "u_mean [m/s]",
                "C_D = D / (½ ρ L_y u²) [-]",
            )
            .with(Series::new(&case.name, keep(&cd), Style::Points)),
            "drag_coefficient",
        )?;
        // Modes and end points.
        let ends = match ends_table(dir)? {
            Some(tab) => end_samples(&tab)?,
            None => end_samples(&series)?,
        };
        let center = (fc.center[0], fc.center[1]);
        report.modes = modes::spans(&ends, fc.length, center, &opt.modes);
        report.end_swing = swing_by_velocity(&ends, fc.length, opt.modes.window);
        save(
            Figure::new(
                "End-point y against velocity (Fig. 7)",
                "u_mean [m/s]",
                "y [m]",
            )
            .with(Series::new(
                "end 1",
                ends.iter().map(|e| (e.u, e.end1.1)).collect(),
                Style::Line,
            ))
            .with(Series::new(
                "end 2",
                ends.iter().map(|e| (e.u, e.end2.1)).collect(),
                Style::Line,
            )),
            "end_y_vs_u",
        )?;
        if let Some(lift) = series.get("drag_y") {
            // The lift smoothed as the drag is (Eq. 26): the acoustic ringing of the weakly
            // compressible fluid (c / L_x = 250 Hz and its overtones in the paper's channel)
            // swings the 1 ms means of the lift by more than the shedding does.
            let ls = smooth::smooth_at(t, &middles, lift, opt.smoothing_length);
            report.shedding_onset = modes::shedding_onset(
                t,
                &ls,
                &ds,
                opt.shedding.window,
                opt.shedding.fraction,
                opt.shedding.min_duration,
            )
            .map(|(t_on, i)| Onset { t: t_on, u: u[i] });
            save(
                Figure::new("Lift on the fiber", "t [s]", "drag_y [N/m]")
                    .with(Series::new(
                        "drag_y (interval means)",
                        zip(t, lift),
                        Style::Line,
                    ))
                    .with(Series::new(
                        format!("smoothed, Eq. 26, h_t = {} s", opt.smoothing_length),
                        zip(t, &ls),
                        Style::Line,
                    )),
                "lift",
            )?;
        }
        let shapes = fiber_shapes(&dir.join("fiber.csv"), &report.modes, report.t_last)?;
        if !shapes.is_empty() {
            let mut f = Figure::new("Fiber shapes (Fig. 6)", "x [m]", "y [m]");
            f.equal_axes = true;
            for s in shapes {
                f = f.with(s);
            }
            save(f, "fiber_shapes")?;
        }
        report.drag = Some(analysis);
        report.drag_smoothed = ds;
        report.drag_per_length_smoothed = per_len;
    }
    // Flow fields: the last snapshot and the one nearest to the middle of the run.
    let snaps = fluid_snapshots(dir);
    let mut chosen: Vec<usize> = Vec::new();
    if let Some(last) = snaps.len().checked_sub(1) {
        let mid_t = 0.5 * snaps[last].0;
        let mid = nearest(snaps.len(), |k| snaps[k].0, mid_t).unwrap_or(last);
        if mid != last && snaps[mid].0 > 0.0 {
            chosen.push(mid);
        }
        chosen.push(last);
    }
    for k in chosen.into_iter().filter(|_| opt.figures) {
        let (ts, file) = &snaps[k];
        // A snapshot from an older build without vorticity is skipped.
        match flow_field(dir, &case, *ts, file) {
            Ok(f) => save(f, &format!("flow_field_t{:.3}", ts).replace('.', "_"))?,
            Err(AnalysisError::Column(..)) => {}
            Err(e) => return Err(e),
        }
    }
    report.figures = figures;
    write_summary(dir, &report)?;
    Ok(report)
}

/// The fluid snapshots of a run, (t [s], file), from `vtk/fluid.pvd` (empty if none).
pub fn fluid_snapshots(dir: &Path) -> Vec<(f64, PathBuf)> {
    let Ok(text) = std::fs::read_to_string(dir.join("vtk").join("fluid.pvd")) else {
        return Vec::new();
    };
    text.lines()
        .filter_map(|l| {
            let t: f64 = xml_attr(l, "timestep")?.parse().ok()?;
            Some((t, dir.join("vtk").join(xml_attr(l, "file")?)))
        })
        .collect()
}

/// The flow field of snapshot `file` at time `t` (the paper's Figs. 13–15): the SPH
/// vorticity of the fluid particles averaged over square bins of 1.5 dx and then over each
/// bin's 3 × 3 neighbourhood (the particle values carry particle-scale noise that hides the
/// vortices), in seven colour classes (the legend
/// is the colour scale, set by the 95th percentile of |ω| away from the wall layers), arrows
/// of the velocity relative to the mean flow, and the first fiber drawn on top from
/// `fiber.csv` at the nearest time.
pub fn flow_field(dir: &Path, case: &Case, t: f64, file: &Path) -> Result<Figure, AnalysisError> {
    let d = crate::output::vtk::read_vtp(file)
        .map_err(|e| AnalysisError::Read(file.to_path_buf(), e))?;
    let (_, pts) = d
        .get("Points")
        .ok_or_else(|| AnalysisError::Column(file.to_path_buf(), "Points".into()))?;
    let (_, w) = d
        .get("vorticity")
        .ok_or_else(|| AnalysisError::Column(file.to_path_buf(), "vorticity".into()))?;
    let h = case.domain.height;
    let xc = case
        .fiber
        .first()
        .map_or(0.5 * case.domain.length, |f| f.center[0]);
    // A window 1.6 channel heights long from just upstream of the fiber.
    let (x0, x1) = (xc - 0.35 * h, xc + 1.25 * h);
    let side = 1.5 * case.domain.dx;
    let (nx, ny) = (
        ((x1 - x0) / side).ceil() as usize,
        (h / side).ceil() as usize,
    );
    let (_, vel) = d
        .get("velocity")
        .ok_or_else(|| AnalysisError::Column(file.to_path_buf(), "velocity".into()))?;
    let mut sum = vec![0.0; nx * ny];
    let mut cnt = vec![0usize; nx * ny];
    let (mut su, mut sv) = (vec![0.0; nx * ny], vec![0.0; nx * ny]);
    let u_mean = (0..w.len()).map(|i| vel[3 * i]).sum::<f64>() / w.len().max(1) as f64;
    let period = case.domain.length;
    for i in 0..w.len() {
        let (mut x, y) = (pts[3 * i], pts[3 * i + 1]);
        if x < x0 {
            x += period;
        }
        if !((x0..x1).contains(&x) && (0.0..h).contains(&y) && w[i].is_finite()) {
            continue;
        }
        let (ix, iy) = (
            ((x - x0) / side) as usize,
            ((y / side) as usize).min(ny - 1),
        );
        let k = iy * nx + ix.min(nx - 1);
        sum[k] += w[i];
        cnt[k] += 1;
        su[k] += vel[3 * i] - u_mean;
        sv[k] += vel[3 * i + 1];
    }
    // One 3 × 3 box filter over the bins (particle-weighted): structures of a few dx show,
    // particle-scale noise does not.
    let cells: Vec<(f64, f64, f64)> = (0..nx * ny)
        .filter(|&k| cnt[k] > 0)
        .map(|k| {
            let (ix, iy) = (k % nx, k / nx);
            let (mut s, mut c) = (0.0, 0usize);
            for jy in iy.saturating_sub(1)..=(iy + 1).min(ny - 1) {
                for jx in ix.saturating_sub(1)..=(ix + 1).min(nx - 1) {
                    s += sum[jy * nx + jx];
                    c += cnt[jy * nx + jx];
                }
            }
            (
                x0 + (ix as f64 + 0.5) * side,
                (iy as f64 + 0.5) * side,
                s / c as f64,
            )
        })
        .collect();
    let layer = 3.0 * case.domain.dx;
    let mags: Vec<f64> = cells
        .iter()
        .filter(|c| c.1 > layer && c.1 < h - layer)
        .map(|c| c.2.abs())
        .collect();
    let scale = positive_quantile(mags, 0.95);
    let edges = [
        -5.0 / 7.0,
        -3.0 / 7.0,
        -1.0 / 7.0,
        1.0 / 7.0,
        3.0 / 7.0,
        5.0 / 7.0,
    ];
    let mut classes: Vec<Vec<(f64, f64)>> = vec![Vec::new(); 7];
    for c in &cells {
        let k = edges.iter().filter(|&&e| c.2 / scale >= e).count();
        classes[k].push((c.0, c.1));
    }
    let mut fig = Figure::new(
        &format!("Vorticity, t = {t:.3} s (Figs. 13-15)"),
        "x [m]",
        "y [m]",
    );
    fig.limits = Some(((x0, x1), (0.0, h)));
    fig.legend_upper_right = true;
    for (k, c) in classes.into_iter().enumerate() {
        let lo = if k == 0 {
            f64::NEG_INFINITY
        } else {
            edges[k - 1] * scale
        };
        let hi = if k == 6 {
            f64::INFINITY
        } else {
            edges[k] * scale
        };
        fig = fig.with(
            Series::new(
                format!("ω in [{lo:.0}, {hi:.0}) 1/s"),
                c,
                Style::Cells(side),
            )
            .colored(plot::diverging((k as f64 - 3.0) / 3.0)),
        );
    }
    // Arrows of the velocity relative to the mean flow, every fourth bin in x and y (over
    // 4 × 4 bins), the 95th percentile of their length drawn 0.9 arrow spacings long.
    let step = 4;
    let mut arrows: Vec<(f64, f64, f64, f64)> = Vec::new();
    for by in (0..ny).step_by(step) {
        for bx in (0..nx).step_by(step) {
            let (mut u, mut v, mut c) = (0.0, 0.0, 0usize);
            for iy in by..(by + step).min(ny) {
                for ix in bx..(bx + step).min(nx) {
                    let k = iy * nx + ix;
                    u += su[k];
                    v += sv[k];
                    c += cnt[k];
                }
            }
            if c > 0 {
                let (xm, ym) = (
                    x0 + (bx as f64 + 0.5 * step as f64) * side,
                    (by as f64 + 0.5 * step as f64) * side,
                );
                arrows.push((xm, ym, u / c as f64, v / c as f64));
            }
        }
    }
    let u_ref = positive_quantile(arrows.iter().map(|a| a.2.hypot(a.3)).collect(), 0.95);
    let len = 0.9 * step as f64 * side / u_ref;
    let mut segs = Vec::new();
    for (x, y, u, v) in arrows {
        let (ex, ey) = (x + u * len, y + v * len);
        let (hx, hy) = (-(u * len) * 0.3, -(v * len) * 0.3);
        segs.extend_from_slice(&[(x, y), (ex, ey)]);
        // Two barbs at the tip, ±25° off the shaft.
        let (c, s) = (0.906, 0.423);
        segs.extend_from_slice(&[(ex, ey), (ex + c * hx - s * hy, ey + s * hx + c * hy)]);
        segs.extend_from_slice(&[(ex, ey), (ex + c * hx + s * hy, ey - s * hx + c * hy)]);
    }
    fig = fig.with(
        Series::new(
            format!(
                "u − u_mean (arrow of {:.2} m/s = {:.1} mm)",
                u_ref,
                0.9 * step as f64 * side * 1e3
            ),
            segs,
            Style::Segments,
        )
        .colored((40, 40, 40)),
    );
    let fiber_path = dir.join("fiber.csv");
    if fiber_path.is_file() {
        // Only a shape of about the snapshot's time: a record's fiber.csv holds the mode
        // changes only.
        if let Some((_, line)) = first_fiber_at(&Table::read(&fiber_path)?, t, SHAPE_OFFSET)? {
            fig = fig.with(Series::new("fiber", line, Style::Line).colored((0, 0, 0)));
        }
    }
    Ok(fig)
}

/// The points (a_i, b_i).
pub(crate) fn zip(a: &[f64], b: &[f64]) -> Vec<(f64, f64)> {
    a.iter().copied().zip(b.iter().copied()).collect()
}

/// C_D = D/(½ ρ L_y u²) per sample (NaN where u or L_y is zero).
pub fn drag_coefficient(case: &Case, u: &[f64], drag: &[f64], ly: &[f64]) -> Vec<f64> {
    let rho = case.fluid.density;
    u.iter()
        .zip(drag)
        .zip(ly)
        .map(|((u, d), l)| {
            let q = 0.5 * rho * l * u * u;
            if q > 0.0 {
                d / q
            } else {
                f64::NAN
            }
        })
        .collect()
}

/// The drag analysis of the first fiber of `case`: `ds` its smoothed drag, `ly` its profile
/// length and `per_len` = ds/ly per sample.
fn drag_analysis(
    case: &Case,
    t: &[f64],
    u: &[f64],
    ds: &[f64],
    ly: &[f64],
    per_len: &[f64],
    opt: &Options,
) -> DragAnalysis {
    let fit = fit::power_law(u, ds, opt.u_min, f64::INFINITY);
    let cd = drag_coefficient(case, u, ds, ly);
    // The jump window: the samples in 5 smoothing lengths (at least 5).
    let span = t.last().copied().unwrap_or(0.0) - t.first().copied().unwrap_or(0.0);
    let per_s = if span > 0.0 {
        (t.len() - 1) as f64 / span
    } else {
        1.0
    };
    let window = ((5.0 * opt.smoothing_length * per_s).round() as usize).max(5);
    let (u_break, detected) = match opt.u_break {
        Some(b) => (Some(b), false),
        None => (
            fit::largest_jump(
                u,
                &fit::on_rising_velocity(u, &cd),
                opt.u_min,
                f64::INFINITY,
                window,
            ),
            true,
        ),
    };
    let (fit_below, fit_above) = match u_break {
        Some(b) => fit::piecewise(u, ds, opt.u_min, f64::INFINITY, b),
        None => (None, None),
    };
    let rigid = case.fiber.first().map(|f| f.constraint) == Some(Constraint::Rigid);
    let thickness = opt.thickness.unwrap_or(if rigid { 2.1e-6 } else { 1.6e-6 });
    let last = |v: &[f64]| {
        v.iter()
            .rev()
            .copied()
            .find(|x| x.is_finite())
            .unwrap_or(f64::NAN)
    };
    DragAnalysis {
        fit,
        u_break,
        u_break_detected: detected,
        fit_below,
        fit_above,
        fit_per_length: fit::power_law(u, per_len, opt.u_min, f64::INFINITY),
        thickness,
        final_drag: last(ds),
        final_drag_coefficient: last(&cd),
        final_profile_length: last(ly),
    }
}

fn end_samples(series: &Table) -> Result<Vec<EndSample>, AnalysisError> {
    let (t, u) = (series.col("t")?, series.col("u_mean")?);
    let (x1, y1) = (series.col("end1_x")?, series.col("end1_y")?);
    let (x2, y2) = (series.col("end2_x")?, series.col("end2_y")?);
    Ok((0..t.len())
        .filter(|&i| x1[i].is_finite() && x2[i].is_finite())
        .map(|i| EndSample {
            t: t[i],
            u: u[i],
            end1: (x1[i], y1[i]),
            end2: (x2[i], y2[i]),
        })
        .collect())
}

/// The largest offset [s] between a mode change and the `fiber.csv` time that
/// [`fiber_shapes`] shows for it: a shape farther from the change is another mode's (a record
/// keeps the shapes at its own run's mode changes only).
pub const SHAPE_OFFSET: f64 = 0.05;

/// The first fiber's shape at the output time nearest to the start of each mode span (if
/// within [`SHAPE_OFFSET`] of it) and at the end (from `fiber.csv`; none if the file is
/// missing).
pub fn fiber_shapes(
    path: &Path,
    spans: &[ModeSpan],
    t_last: f64,
) -> Result<Vec<Series>, AnalysisError> {
    if !path.is_file() {
        return Ok(Vec::new());
    }
    let f = Table::read(path)?;
    let mut wanted: Vec<(&str, f64, f64)> = spans
        .iter()
        .map(|s| (s.mode.name(), s.t_start, SHAPE_OFFSET))
        .collect();
    wanted.push(("end of run", t_last, f64::INFINITY));
    let mut out: Vec<Series> = Vec::new();
    for (label, want, max_offset) in wanted {
        let Some((at, pts)) = first_fiber_at(&f, want, max_offset)? else {
            continue;
        };
        if out
            .iter()
            .any(|s| s.name.ends_with(&format!("t = {at:.3} s")))
        {
            continue;
        }
        out.push(Series::new(
            format!("{label}, t = {at:.3} s"),
            pts,
            Style::Line,
        ));
    }
    Ok(out)
}

/// A fiber's shape at one output time: (t [s], particle positions [m] in chain order).
type Shape = (f64, Vec<(f64, f64)>);

/// The first fiber's particle positions in `fiber.csv` (as `table`) at the output time
/// nearest to `want` [s]; None for an empty file or where that time is more than
/// `max_offset` [s] from `want`.
fn first_fiber_at(
    table: &Table,
    want: f64,
    max_offset: f64,
) -> Result<Option<Shape>, AnalysisError> {
    let (t, fib, x, y) = (
        table.col("t")?,
        table.col("fiber")?,
        table.col("x")?,
        table.col("y")?,
    );
    let near = nearest(t.len(), |i| t[i], want).filter(|&k| (t[k] - want).abs() <= max_offset);
    Ok(near.map(|k| {
        let at = t[k];
        let pts = (0..t.len())
            .filter(|&i| t[i] == at && fib[i] == 0.0)
            .map(|i| (x[i], y[i]))
            .collect();
        (at, pts)
    }))
}

/// The index of the value of `t` (increasing, a series' time column) nearest `target`, if it
/// lies within `tolerance` of it (a binary search: the rows either side).
pub fn row_near(t: &[f64], target: f64, tolerance: f64) -> Option<usize> {
    let i = t.partition_point(|&s| s < target);
    let best = [i.checked_sub(1), (i < t.len()).then_some(i)]
        .into_iter()
        .flatten()
        .min_by(|&a, &b| (t[a] - target).abs().total_cmp(&(t[b] - target).abs()))?;
    ((t[best] - target).abs() <= tolerance).then_some(best)
}

/// The index in 0..n whose `value` is nearest to `want` (the first of equals); None if n = 0.
pub fn nearest(n: usize, value: impl Fn(usize) -> f64, want: f64) -> Option<usize> {
    (0..n).min_by(|&a, &b| (value(a) - want).abs().total_cmp(&(value(b) - want).abs()))
}

/// The `q`-quantile of `values` (sorted, the element at ⌊q·n⌋), or 1 if that is not positive
/// or there are none: a colour or arrow scale that never divides by zero.
fn positive_quantile(mut values: Vec<f64>, q: f64) -> f64 {
    values.sort_by(f64::total_cmp);
    values
        .get(((values.len() as f64) * q) as usize)
        .copied()
        .filter(|s| *s > 0.0)
        .unwrap_or(1.0)
}

/// Merges the report into `summary.json` (its keys replace those of an earlier analysis;
/// what the run wrote stays).
fn write_summary(dir: &Path, report: &Report) -> Result<(), AnalysisError> {
    let path = dir.join("summary.json");
    let mut obj = std::fs::read_to_string(&path)
        .ok()
        .and_then(|s| serde_json::from_str::<serde_json::Value>(&s).ok())
        .and_then(|v| v.as_object().cloned())
        .unwrap_or_default();
    let v = serde_json::to_value(report).expect("serialisable");
    for (k, val) in v.as_object().expect("a struct").clone() {
        obj.insert(k, val);
    }
    let text = serde_json::to_string_pretty(&serde_json::Value::Object(obj)).expect("json");
    crate::output::write_atomic(&path, text.as_bytes())
        .map_err(|e| AnalysisError::Write(format!("{}: {e}", path.display())))
}

#[cfg(test)]
mod tests {
    /// A shape is shown for a mode change only if `fiber.csv` has one near it: a record that
    /// keeps the shapes at another run's mode changes must not label a closed fiber as the
    /// start of its flapping.
    #[test]
    fn a_mode_change_without_a_shape_near_it_shows_none() {
        use super::modes::{Mode, ModeSpan};
        let dir = std::env::temp_dir().join(format!("fibersph-shapes-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("fiber.csv");
        let mut csv = String::from("t [s],fiber [-],index [-],x [m],y [m]\n");
        for t in [0.0, 0.5, 1.0] {
            for i in 0..3 {
                csv.push_str(&format!(
                    "{t},0,{i},{},{}\n",
                    0.1 + t * 0.01,
                    0.04 + 0.005 * i as f64
                ));
            }
        }
        std::fs::write(&path, csv).unwrap();
        let span = |mode, t_start| ModeSpan {
            mode,
            t_start,
            u_start: t_start,
            frequency_hz: None,
            amplitude: None,
        };
        let spans = [
            span(Mode::Straight, 0.0),
            span(Mode::UShape, 0.52),
            span(Mode::Flapping, 0.8),
        ];
        let names: Vec<String> = super::fiber_shapes(&path, &spans, 1.0)
            .unwrap()
            .into_iter()
            .map(|s| s.name)
            .collect();
        assert_eq!(
            names,
            [
                "straight, t = 0.000 s",
                "u-shape, t = 0.500 s",
                "end of run, t = 1.000 s"
            ]
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// A series read while its run appends to it, cut to the rows of an earlier read: every
    /// column the same length as that read's, and the rows themselves unchanged.
    #[test]
    fn a_table_cut_to_an_earlier_reads_rows() {
        let dir = std::env::temp_dir().join(format!("fibersph-table-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("series.csv");
        std::fs::write(&path, "t [s],u_mean [m/s]\n0.0,0.0\n0.1,0.5\n").unwrap();
        let first = super::Table::read(&path).unwrap();
        std::fs::write(
            &path,
            "t [s],u_mean [m/s]\n0.0,0.0\n0.1,0.5\n0.2,0.9\n0.3,1.2\n",
        )
        .unwrap();
        let later = super::Table::read(&path).unwrap().truncated(first.rows);
        assert_eq!(later.rows, 2);
        assert_eq!(later.col("t").unwrap(), &[0.0, 0.1]);
        assert_eq!(later.col("u_mean").unwrap(), first.col("u_mean").unwrap());
        // More rows than the table has: all of them.
        let all = super::Table::read(&path).unwrap().truncated(10);
        assert_eq!((all.rows, all.col("t").unwrap().len()), (4, 4));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn row_near_finds_the_nearest_row_within_the_tolerance() {
        let t = [0.0, 0.1, 0.2, 0.3];
        assert_eq!(super::row_near(&t, 0.14, 0.05), Some(1));
        assert_eq!(super::row_near(&t, 0.16, 0.05), Some(2));
        assert_eq!(super::row_near(&t, 0.35, 0.05), Some(3));
        assert_eq!(super::row_near(&t, 0.36, 0.05), None);
        assert_eq!(super::row_near(&t, -1.0, f64::INFINITY), Some(0));
        assert_eq!(super::row_near(&[], 0.0, 1.0), None);
    }

    #[test]
    fn end_columns_keeps_the_ends_of_every_row_and_names_what_is_missing() {
        let series =
            "t [s],u_mean [m/s],drag_x [N/m],end1_x [m],end1_y [m],end2_x [m],end2_y [m]\n\
                      0.001,0.25,3.0,0.05,0.045123456789,0.05,0.054876543211\n\
                      0.002,0.5,3.1,0.05,,0.05,0.055\n\
                      0.003,0.75";
        let ends = super::end_columns(series).unwrap();
        assert_eq!(
            ends,
            "t [s],u_mean [m/s],end1_x [m],end1_y [m],end2_x [m],end2_y [m]\n\
             1.000000e-3,2.500000e-1,5.000000e-2,4.512346e-2,5.000000e-2,5.487654e-2\n\
             2.000000e-3,5.000000e-1,5.000000e-2,,5.000000e-2,5.500000e-2\n"
        );
        let err = super::end_columns("t [s],u_mean [m/s],end1_x [m]\n0,0,0\n").unwrap_err();
        assert!(err.contains("no column end1_y"), "{err}");
        let err = super::end_columns(
            "t [s],u_mean [m/s],end1_x [m],end1_y [m],end2_x [m],end2_y [m]\n0,0,0,x,0,0\n",
        )
        .unwrap_err();
        assert!(err.contains("row 1: end1_y \"x\""), "{err}");
    }
}
