//! Parameter sweeps (`fibersph sweep SPEC.toml`): one base case, overrides for every case,
//! and axes whose every combination is one case, each run in a directory of its own with
//! the keep/resume rules of [`crate::study`]. The spec:
//!
//! ```toml
//! base = "demo"               # a built-in case or a case file
//! [set]                       # overrides for every case, as --set
//! "time.t_end" = 0.5
//! [axes]                      # the grid: every combination, the first axis slowest
//! "fiber.0.ei" = [1.4e-3, 2.8e-3]
//! "body_force.g_x" = { from = 1.0, to = 4.0, count = 3, scale = "log" }
//! [reconfiguration]           # optional: columns at chosen flow velocities
//! velocities = [0.5, 1.0]     # u_mean [m/s]
//! rigid_cd = 2.0              # C_D of the rigid fiber, for R (optional)
//! fit_from_cauchy = 1.0       # the Vogel fit over the points with Ca at least this
//! ```
//!
//! An axis is a list of values (numbers, strings, booleans, arrays: anything a `--set` takes)
//! or a range `{ from, to, count, scale = "linear" | "log" }` (count ≥ 1; from and to both
//! included; log needs both > 0). Every case is validated before any runs, and an error names
//! the spec file, the axis and the value. `sweep.csv` has one row per case.

use crate::case::{self, Case, CaseError};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// One axis of the grid: a case key and its values.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    pub key: String,
    pub values: Vec<toml::Value>,
}

/// The `[reconfiguration]` section: at each u_mean U of `velocities` [m/s] `sweep.csv` gives
/// the fiber's smoothed drag D (Eq. 26), the Cauchy number Ca = ρU²L³/EI and, with
/// `rigid_cd`, the reconfiguration number R = D / (½ρU²L C_D,rigid) (Alben, Shelley & Zhang
/// 2002; Gosselin et al. 2010: R ∝ Ca^(V/2) with V the Vogel exponent).
#[derive(Debug, Clone, PartialEq)]
pub struct Reconfiguration {
    pub velocities: Vec<f64>,
    pub rigid_cd: Option<f64>,
    /// The Vogel exponent is fitted over the points with Ca ≥ this [-] (default 1: the
    /// reconfiguration regime; below it a fiber bends little and R ≈ 1).
    pub fit_from_cauchy: f64,
}

/// A sweep spec ([module docs](self)).
#[derive(Debug, Clone, PartialEq)]
pub struct Spec {
    /// The base case: a built-in name or a case file (relative to the working directory).
    pub base: String,
    /// `key=value` overrides for every case, in the spec's order.
    pub set: Vec<String>,
    /// The axes in the spec's order (the first varies slowest).
    pub axes: Vec<Axis>,
    /// The columns at chosen velocities, if asked for.
    pub reconfiguration: Option<Reconfiguration>,
}

/// Why a spec was refused; every variant names the spec file.
#[derive(Debug, thiserror::Error)]
pub enum SpecError {
    #[error("{file}: {message}")]
    Spec { file: String, message: String },
    /// A case of the grid that the case validation refuses.
    #[error("{file}: case {index} ({point}): {source}")]
    Case {
        file: String,
        index: usize,
        /// The point's axis values, `key = value, ...`, the refused axis first.
        point: String,
        source: Box<CaseError>,
    },
}

/// One case of the grid: its index and its value on each axis.
#[derive(Debug, Clone, PartialEq)]
pub struct Point {
    pub index: usize,
    pub values: Vec<toml::Value>,
}

/// A case's value as `--set` takes it (TOML: strings quoted, arrays bracketed).
fn value_text(v: &toml::Value) -> String {
    v.to_string()
}

impl Spec {
    /// Reads the spec text `text` of file `file` (the name errors give).
    pub fn parse(text: &str, file: &str) -> Result<Spec, SpecError> {
        let fail = |message: String| SpecError::Spec {
            file: file.to_string(),
            message,
        };
        let table: toml::Table = text
            .parse()
            .map_err(|e: toml::de::Error| fail(e.to_string()))?;
        for key in table.keys() {
            if !["base", "set", "axes", "reconfiguration"].contains(&key.as_str()) {
                return Err(fail(format!(
                    "unknown key `{key}` (allowed: base, [set], [axes], [reconfiguration])"
                )));
            }
        }
        let base = match table.get("base") {
            Some(toml::Value::String(s)) if !s.is_empty() => s.clone(),
            Some(v) => {
                return Err(fail(format!(
                    "`base` = {v}: must be a built-in case name or a case file, as a string"
                )))
            }
            None => {
                return Err(fail(
                    "`base` missing: the case every point starts from".into(),
                ))
            }
        };
        let section = |name: &str| -> Result<toml::Table, SpecError> {
            match table.get(name) {
                None => Ok(toml::Table::new()),
                Some(toml::Value::Table(t)) => Ok(t.clone()),
                Some(v) => Err(fail(format!("`{name}` = {v}: must be a table, [{name}]"))),
            }
        };
        let set: Vec<String> = section("set")?
            .iter()
            .map(|(k, v)| format!("{k}={}", value_text(v)))
            .collect();
        let mut axes = Vec::new();
        for (key, v) in section("axes")? {
            let values = match &v {
                toml::Value::Array(vals) => vals.clone(),
                toml::Value::Table(range) => {
                    range_values(range).map_err(|m| fail(format!("axis `{key}` = {v}: {m}")))?
                }
                _ => {
                    return Err(fail(format!(
                        "axis `{key}` = {v}: must be a list of values or a range \
                         {{ from, to, count, scale }}"
                    )))
                }
            };
            if values.is_empty() {
                return Err(fail(format!(
                    "axis `{key}` is empty: give at least one value"
                )));
            }
            if section("set")?.contains_key(&key) {
                return Err(fail(format!("`{key}` is both an axis and in [set]")));
            }
            axes.push(Axis { key, values });
        }
        if axes.is_empty() {
            return Err(fail(
                "[axes] has no axis: a sweep needs at least one".into(),
            ));
        }
        let reconfiguration = match table.get("reconfiguration") {
            None => None,
            Some(_) => {
                let r = section("reconfiguration")?;
                Some(reconfiguration(&r).map_err(|m| fail(format!("[reconfiguration]: {m}")))?)
            }
        };
        Ok(Spec {
            base,
            set,
            axes,
            reconfiguration,
        })
    }

    /// Reads the spec file `path`.
    pub fn load(path: &Path) -> Result<Spec, SpecError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| SpecError::Spec {
            file: file.clone(),
            message: e.to_string(),
        })?;
        Spec::parse(&text, &file)
    }

    /// The grid's points, the first axis varying slowest.
    pub fn points(&self) -> Vec<Point> {
        let n: usize = self.axes.iter().map(|a| a.values.len()).product();
        (0..n)
            .map(|index| {
                let mut rest = index;
                let mut values = vec![toml::Value::Boolean(false); self.axes.len()];
                for (k, axis) in self.axes.iter().enumerate().rev() {
                    let m = axis.values.len();
                    values[k] = axis.values[rest % m].clone();
                    rest /= m;
                }
                Point { index, values }
            })
            .collect()
    }

    /// The overrides of `point`: the spec's `[set]`, then its axis values.
    pub fn overrides(&self, point: &Point) -> Vec<String> {
        let mut o = self.set.clone();
        for (axis, v) in self.axes.iter().zip(&point.values) {
            o.push(format!("{}={}", axis.key, value_text(v)));
        }
        o
    }

    /// The point's axis values as `key = value, ...`.
    pub fn describe(&self, point: &Point) -> String {
        self.describe_except(point, None)
    }

    /// [`Spec::describe`] without the axis `skip`.
    fn describe_except(&self, point: &Point, skip: Option<usize>) -> String {
        self.axes
            .iter()
            .zip(&point.values)
            .enumerate()
            .filter(|(j, _)| Some(*j) != skip)
            .map(|(_, (a, v))| format!("{} = {}", a.key, value_text(v)))
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// The directory name of `point`: its index and values, e.g.
    /// `003-fiber.0.ei=0.0028-body_force.g_x=2.0` (characters other than letters, digits and
    /// `.=+-_` replaced by `_`).
    pub fn dir_name(&self, point: &Point) -> String {
        let mut s = format!("{:03}", point.index);
        for (a, v) in self.axes.iter().zip(&point.values) {
            let _ = write!(s, "-{}={}", a.key, value_text(v));
        }
        sanitized(&s, ".=+-_")
    }

    /// Every case of the grid, validated (the first refused one is the error, naming the
    /// spec file `file`, the axis and the value).
    pub fn cases(&self, file: &str) -> Result<Vec<(Point, Case)>, SpecError> {
        let mut out = Vec::new();
        for point in self.points() {
            let case = case::load(&self.base, &self.overrides(&point)).map_err(|source| {
                // The refused axis first, when the error names one.
                let key = source.key().map(|k| k.replace('[', ".").replace(']', ""));
                let mut parts: Vec<(usize, String)> = self
                    .axes
                    .iter()
                    .zip(&point.values)
                    .map(|(a, v)| {
                        let first = key.as_deref() == Some(a.key.as_str());
                        (
                            usize::from(!first),
                            format!("{} = {}", a.key, value_text(v)),
                        )
                    })
                    .collect();
                parts.sort_by_key(|p| p.0);
                SpecError::Case {
                    file: file.to_string(),
                    index: point.index,
                    point: parts
                        .into_iter()
                        .map(|p| p.1)
                        .collect::<Vec<_>>()
                        .join(", "),
                    source: Box::new(source),
                }
            })?;
            out.push((point, case.case));
        }
        Ok(out)
    }
}

/// The `[reconfiguration]` section ([`Reconfiguration`]).
fn reconfiguration(t: &toml::Table) -> Result<Reconfiguration, String> {
    for k in t.keys() {
        if !["velocities", "rigid_cd", "fit_from_cauchy"].contains(&k.as_str()) {
            return Err(format!(
                "unknown key `{k}` (allowed: velocities, rigid_cd, fit_from_cauchy)"
            ));
        }
    }
    let positive = |v: &toml::Value| match v {
        toml::Value::Float(f) if *f > 0.0 && f.is_finite() => Some(*f),
        toml::Value::Integer(i) if *i > 0 => Some(*i as f64),
        _ => None,
    };
    let velocities = match t.get("velocities") {
        Some(toml::Value::Array(vs)) if !vs.is_empty() => vs
            .iter()
            .map(|v| positive(v).ok_or(format!("velocities: {v} is not a positive speed [m/s]")))
            .collect::<Result<Vec<f64>, String>>()?,
        Some(v) => {
            return Err(format!(
                "velocities = {v}: a non-empty list of speeds [m/s]"
            ))
        }
        None => return Err("velocities missing: the u_mean [m/s] of the columns".into()),
    };
    let rigid_cd = match t.get("rigid_cd") {
        None => None,
        Some(v) => Some(positive(v).ok_or(format!("rigid_cd = {v}: must be positive"))?),
    };
    let fit_from_cauchy = match t.get("fit_from_cauchy") {
        None => 1.0,
        Some(v) => positive(v).ok_or(format!(
            "fit_from_cauchy = {v}: must be a positive Cauchy number [-]"
        ))?,
    };
    Ok(Reconfiguration {
        velocities,
        rigid_cd,
        fit_from_cauchy,
    })
}

/// The values of a range table `{ from, to, count, scale }`.
fn range_values(t: &toml::Table) -> Result<Vec<toml::Value>, String> {
    for k in t.keys() {
        if !["from", "to", "count", "scale"].contains(&k.as_str()) {
            return Err(format!(
                "unknown range key `{k}` (allowed: from, to, count, scale)"
            ));
        }
    }
    let num = |k: &str| -> Result<f64, String> {
        match t.get(k) {
            Some(toml::Value::Float(f)) if f.is_finite() => Ok(*f),
            Some(toml::Value::Integer(i)) => Ok(*i as f64),
            Some(v) => Err(format!("`{k}` = {v}: must be a finite number")),
            None => Err(format!("`{k}` missing")),
        }
    };
    let (from, to) = (num("from")?, num("to")?);
    let count = match t.get("count") {
        Some(toml::Value::Integer(n)) if (1..=10_000).contains(n) => *n as usize,
        Some(v) => return Err(format!("`count` = {v}: allowed range [1, 10000]")),
        None => return Err("`count` missing".into()),
    };
    let log = match t.get("scale").map(|v| v.as_str()) {
        None | Some(Some("linear")) => false,
        Some(Some("log")) => true,
        Some(_) => return Err("`scale`: allowed \"linear\" or \"log\"".into()),
    };
    if log && !(from > 0.0 && to > 0.0) {
        return Err(format!(
            "a log range needs from > 0 and to > 0 (got {from}, {to})"
        ));
    }
    Ok((0..count)
        .map(|k| {
            // The last value is `to` exactly (a single one is `from`).
            let s = k as f64 / (count - 1).max(1) as f64;
            toml::Value::Float(if count > 1 && k + 1 == count {
                to
            } else if log {
                from * (to / from).powf(s)
            } else {
                from + (to - from) * s
            })
        })
        .collect())
}

/// What `sweep.csv` says of one case, read from its directory.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    pub index: usize,
    pub dir: PathBuf,
    /// `run.json`'s status ("finished", "diverged", "interrupted"), or "not started".
    pub status: String,
    /// Wall time of the run [s] (NaN if not started).
    pub wall_s: f64,
    /// Time reached [s] and u_mean there [m/s], from the last row of `series.csv` (NaN if none).
    pub t: f64,
    pub u_mean: f64,
    /// The drag fit D = αU^β over the run (finished fiber cases; `fibersph analyze`'s fit).
    pub alpha: Option<f64>,
    pub beta: Option<f64>,
    /// The bending modes in order, each with the u_mean at its start, e.g.
    /// `straight@0.00;u-shape@0.40` (finished fiber cases; empty otherwise).
    pub modes: String,
    /// The Cauchy number ρ U² L³ / EI of the first fiber at the u_mean reached [-] (fiber
    /// cases with EI > 0).
    pub cauchy: Option<f64>,
    /// At each velocity of the spec's `[reconfiguration]`: the smoothed drag [N/m] where
    /// u_mean first reaches it (None if it never did), Ca and R there.
    pub at: Vec<AtVelocity>,
}

/// A case at one velocity U of `[reconfiguration]`.
#[derive(Debug, Clone, PartialEq)]
pub struct AtVelocity {
    /// The smoothed fiber drag (Eq. 26) at the first sample with u_mean ≥ U [N/m].
    pub drag: Option<f64>,
    /// ρU²L³/EI [-].
    pub cauchy: Option<f64>,
    /// The drag coefficient D / (½ρU²L) [-].
    pub cd: Option<f64>,
    /// D / (½ρU²L C_D,rigid) [-].
    pub r: Option<f64>,
}

/// Reads the row of `case`'s run in `dir` ([`Row`]); a finished case with a fiber is
/// analysed (`fibersph analyze`: `summary.json` and `figures/` in its directory) for the
/// drag fit and the modes.
pub fn row_of(spec: &Spec, index: usize, dir: &Path, case: &Case) -> Row {
    let has_fiber = !case.fiber.is_empty();
    let mut u_col = Vec::new();
    let run: Option<serde_json::Value> = std::fs::read_to_string(dir.join("run.json"))
        .ok()
        .and_then(|s| serde_json::from_str(&s).ok());
    let status = run
        .as_ref()
        .and_then(|v| v["status"].as_str().map(str::to_string))
        .unwrap_or_else(|| "not started".into());
    let wall_s = run
        .as_ref()
        .and_then(|v| v["wall_s"].as_f64())
        .unwrap_or(f64::NAN);
    let (mut t, mut u_mean) = (f64::NAN, f64::NAN);
    if let Ok(series) = crate::analysis::Table::read(&dir.join("series.csv")) {
        if let (Ok(ts), Ok(us)) = (series.col("t"), series.col("u_mean")) {
            t = ts.last().copied().unwrap_or(f64::NAN);
            u_mean = us.last().copied().unwrap_or(f64::NAN);
            u_col = us.to_vec();
        }
    }
    let (mut alpha, mut beta, mut modes) = (None, None, String::new());
    let mut smoothed = Vec::new();
    if has_fiber && status == "finished" {
        if let Ok(r) = crate::analysis::analyze(dir, &Default::default()) {
            smoothed = r.drag_smoothed.clone();
            if let Some(f) = r.drag.as_ref().and_then(|d| d.fit.as_ref()) {
                (alpha, beta) = (Some(f.alpha), Some(f.beta));
            }
            modes = r
                .modes
                .iter()
                .map(|m| format!("{}@{:.2}", m.mode.name(), m.u_start))
                .collect::<Vec<_>>()
                .join(";");
        }
    }
    let rho = case.fluid.density;
    let cauchy_at = |u: f64| {
        case.fiber.first().and_then(|f| {
            let ca = rho * u * u * f.length.powi(3) / f.ei;
            (f.ei > 0.0 && ca.is_finite()).then_some(ca)
        })
    };
    let cauchy = cauchy_at(u_mean);
    let rigid_cd = spec.reconfiguration.as_ref().and_then(|r| r.rigid_cd);
    let at = spec
        .reconfiguration
        .as_ref()
        .map_or(&[][..], |r| &r.velocities[..])
        .iter()
        .map(|&u| {
            let drag = u_col
                .iter()
                .position(|&v| v >= u)
                .and_then(|i| smoothed.get(i).copied());
            let cd = match (drag, case.fiber.first()) {
                (Some(d), Some(f)) => Some(d / (0.5 * rho * u * u * f.length)),
                _ => None,
            };
            let r = cd.zip(rigid_cd).map(|(cd, rigid)| cd / rigid);
            AtVelocity {
                drag,
                cauchy: cauchy_at(u),
                cd,
                r,
            }
        })
        .collect();
    Row {
        index,
        dir: dir.to_path_buf(),
        status,
        wall_s,
        t,
        u_mean,
        alpha,
        beta,
        modes,
        cauchy,
        at,
    }
}

/// `sweep.csv`: one line per case, the axis values in the spec's order.
pub fn csv_text(spec: &Spec, points: &[Point], rows: &[Row]) -> String {
    let mut s = String::from("index");
    for a in &spec.axes {
        let _ = write!(s, ",{}", csv_cell(&a.key));
    }
    s.push_str(",status,dir,wall_s [s],t [s],u_mean [m/s],alpha,beta,modes,cauchy [-]");
    let with_r = spec
        .reconfiguration
        .as_ref()
        .is_some_and(|c| c.rigid_cd.is_some());
    if let Some(r) = &spec.reconfiguration {
        for u in &r.velocities {
            let _ = write!(s, ",drag@{u} [N/m],cauchy@{u} [-],cd@{u} [-]");
            if with_r {
                let _ = write!(s, ",R@{u} [-]");
            }
        }
    }
    s.push('\n');
    let num = |v: f64| {
        if v.is_finite() {
            format!("{v:.6e}")
        } else {
            String::new()
        }
    };
    let opt = |v: Option<f64>| v.map(num).unwrap_or_default();
    for (p, r) in points.iter().zip(rows) {
        let _ = write!(s, "{}", p.index);
        for v in &p.values {
            let _ = write!(s, ",{}", csv_cell(&value_text(v)));
        }
        let dir = r.dir.file_name().map(|d| d.to_string_lossy().to_string());
        let _ = write!(
            s,
            ",{},{},{},{},{},{},{},{},{}",
            r.status,
            csv_cell(&dir.unwrap_or_default()),
            num(r.wall_s),
            num(r.t),
            num(r.u_mean),
            opt(r.alpha),
            opt(r.beta),
            csv_cell(&r.modes),
            opt(r.cauchy)
        );
        for a in &r.at {
            let _ = write!(s, ",{},{},{}", opt(a.drag), opt(a.cauchy), opt(a.cd));
            if with_r {
                let _ = write!(s, ",{}", opt(a.r));
            }
        }
        s.push('\n');
    }
    s
}

/// The Vogel exponent of a sweep: the least-squares line through ln y = ln k + s ln Ca over
/// its reconfiguration points with Ca ≥ `from_cauchy`, y = R (with `rigid_cd`) or C_D
/// (without; the same slope). R ∝ Ca^(V/2), so V = 2s (Gosselin et al. 2010; Alben et al.
/// 2002 predict s = −1/3 at large Ca, V = −2/3: D ∝ U^(4/3)).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct VogelFit {
    /// "R" or "C_D".
    pub quantity: &'static str,
    /// s [-].
    pub slope: f64,
    /// V = 2s [-].
    pub vogel: f64,
    /// k [-].
    pub prefactor: f64,
    /// Standard error of s [-].
    pub slope_se: f64,
    pub r2: f64,
    /// Points used, and their Ca range [-].
    pub n: usize,
    pub cauchy_min: f64,
    pub cauchy_max: f64,
    pub from_cauchy: f64,
}

/// What [`figures`] wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct Figures {
    /// The stems written into the figures directory (`.svg`, `.png`, `.csv` each).
    pub written: Vec<String>,
    /// The Vogel fit (also `reconfiguration.json`), where three or more points reach the
    /// fit's Ca.
    pub vogel: Option<VogelFit>,
}

/// `s` with every character other than a letter, a digit or one of `keep` replaced by `_`.
fn sanitized(s: &str, keep: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || keep.contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// The sweep's figures, into `dir` (created):
/// - `reconfiguration`: R (or C_D without `rigid_cd`) against Ca on log axes, a series per
///   velocity of `[reconfiguration]`, with the fitted power law (the Vogel exponent, also in
///   `reconfiguration.json`) and Alben et al.'s Ca^(−1/3) through the fit's middle;
/// - `beta-<axis>` for each numeric axis: the drag exponent β of the finished fiber cases
///   against that axis, one line per combination of the other axes' values.
///
/// A figure with nothing to show is not written.
pub fn figures(spec: &Spec, points: &[Point], rows: &[Row], dir: &Path) -> Result<Figures, String> {
    use crate::analysis::plot::{Figure, Series, Style};
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let mut written = Vec::new();
    let mut vogel = None;
    if let Some(rc) = &spec.reconfiguration {
        let with_r = rc.rigid_cd.is_some();
        let (quantity, label) = if with_r {
            ("R", "R = D / (½ρU²L C_D,rigid) [-]")
        } else {
            ("C_D", "C_D = D / (½ρU²L) [-]")
        };
        let per_u: Vec<(f64, Vec<(f64, f64)>)> = rc
            .velocities
            .iter()
            .enumerate()
            .map(|(k, &u)| {
                let pts = rows
                    .iter()
                    .filter_map(|r| {
                        let a = r.at.get(k)?;
                        Some((a.cauchy?, if with_r { a.r? } else { a.cd? }))
                    })
                    .collect();
                (u, pts)
            })
            .collect();
        let (ca, y): (Vec<f64>, Vec<f64>) = per_u.iter().flat_map(|p| p.1.iter().copied()).unzip();
        if !ca.is_empty() {
            let fit = crate::analysis::fit::power_law(&ca, &y, rc.fit_from_cauchy, f64::INFINITY);
            let mut fig = Figure::new(
                &format!("Reconfiguration: {} against the Cauchy number", quantity),
                "Ca = ρU²L³/EI [-]",
                label,
            )
            .log_log();
            // R falls with Ca: the legend where the small-Ca points are not.
            fig.legend_upper_right = true;
            for (u, pts) in &per_u {
                fig = fig.with(Series::new(
                    format!("U = {} m/s", u),
                    pts.clone(),
                    Style::Markers,
                ));
            }
            if let Some(f) = fit {
                let v = VogelFit {
                    quantity,
                    slope: f.beta,
                    vogel: 2.0 * f.beta,
                    prefactor: f.alpha,
                    slope_se: f.beta_se,
                    r2: f.r2,
                    n: f.n,
                    cauchy_min: f.u_min,
                    cauchy_max: f.u_max,
                    from_cauchy: rc.fit_from_cauchy,
                };
                fig = fig.with(Series::new(
                    format!(
                        "fit over Ca ≥ {}: slope {:.3} ± {:.3}, V = {:.3}",
                        rc.fit_from_cauchy, v.slope, v.slope_se, v.vogel
                    ),
                    f.curve(40),
                    Style::Line,
                ));
                // Ca^(-1/3) through the geometric middle of the fitted range.
                let cm = (f.u_min * f.u_max).sqrt();
                let ym = f.alpha * cm.powf(f.beta);
                fig = fig.with(Series::new(
                    "Ca^(−1/3), V = −2/3 (Alben et al. 2002)",
                    [f.u_min, f.u_max]
                        .iter()
                        .map(|&c| (c, ym * (c / cm).powf(-1.0 / 3.0)))
                        .collect(),
                    Style::Dashed,
                ));
                let json = serde_json::to_string_pretty(&v).map_err(|e| e.to_string())?;
                let path = dir.join("reconfiguration.json");
                crate::output::write_atomic(&path, json.as_bytes())
                    .map_err(|e| format!("{}: {e}", path.display()))?;
                vogel = Some(v);
            }
            fig.write(dir, "reconfiguration")?;
            written.push("reconfiguration".to_string());
        }
    }
    for (k, axis) in spec.axes.iter().enumerate() {
        let x_of = |p: &Point| {
            p.values[k]
                .as_float()
                .or(p.values[k].as_integer().map(|i| i as f64))
        };
        if points.iter().any(|p| x_of(p).is_none()) {
            continue; // not a numeric axis
        }
        // One line per combination of the other axes.
        let mut lines: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
        for (p, r) in points.iter().zip(rows) {
            let Some(beta) = r.beta else { continue };
            let others = spec.describe_except(p, Some(k));
            let name = if others.is_empty() {
                "β".to_string()
            } else {
                others
            };
            let x = x_of(p).unwrap_or(f64::NAN);
            match lines.iter_mut().find(|l| l.0 == name) {
                Some(l) => l.1.push((x, beta)),
                None => lines.push((name, vec![(x, beta)])),
            }
        }
        if lines.is_empty() {
            continue;
        }
        let xs: Vec<f64> = points.iter().filter_map(x_of).collect();
        let (lo, hi) = xs
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                (a.min(x), b.max(x))
            });
        let mut fig = Figure::new(
            &format!("Drag exponent β against {}", axis.key),
            &axis.key,
            "β in D = αU^β [-]",
        );
        fig.log_x = lo > 0.0 && hi / lo >= 4.0;
        for (name, mut pts) in lines {
            pts.sort_by(|a, b| a.0.total_cmp(&b.0));
            fig = fig.with(Series::new(name, pts, Style::LineMarkers));
        }
        let stem = format!("beta-{}", sanitized(&axis.key, "._-"));
        fig.write(dir, &stem)?;
        written.push(stem);
    }
    Ok(Figures { written, vogel })
}

/// A CSV cell, quoted where it holds a comma or a quote.
fn csv_cell(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// A word for a shell: single-quoted (a quote inside closed, escaped and reopened).
fn shell_word(s: &str) -> String {
    format!("'{}'", s.replace('\'', "'\\''"))
}

/// The Slurm job array of a sweep of `cases` cases (`fibersph sweep --emit slurm`): one task
/// per case, each running `exe sweep SPEC --out OUT --only $SLURM_ARRAY_TASK_ID` on its
/// task's CPUs (`threads` asked for per task). A requeued or resubmitted task resumes its
/// case from its checkpoint (Slurm's TERM, sent 120 s before the time limit, makes the run
/// write one), and a finished one is kept. `time` is a Slurm time limit (`HH:MM:SS` or
/// `D-HH:MM:SS`); the paths should be absolute. The error says what is wrong with `time`.
pub fn slurm_script(
    exe: &Path,
    spec: &Path,
    out: &Path,
    cases: usize,
    threads: usize,
    partition: Option<&str>,
    time: Option<&str>,
) -> Result<String, String> {
    if let Some(t) = time {
        let (days, hms) = t.split_once('-').map_or((None, t), |(d, r)| (Some(d), r));
        let fields: Vec<&str> = hms.split(':').collect();
        let two_digits = |f: &&str| f.len() == 2 && f.bytes().all(|b| b.is_ascii_digit());
        let ok = days.is_none_or(|d| !d.is_empty() && d.bytes().all(|b| b.is_ascii_digit()))
            && fields.len() == 3
            && fields.iter().all(two_digits)
            && fields[1] < "60"
            && fields[2] < "60";
        if !ok {
            return Err(format!(
                "--time {t}: expected HH:MM:SS or D-HH:MM:SS (e.g. 04:00:00)"
            ));
        }
    }
    let name = spec
        .file_stem()
        .map_or("sweep".into(), |s| s.to_string_lossy().to_string());
    let mut s = String::from("#!/bin/bash\n");
    let _ = writeln!(s, "#SBATCH --job-name=fibersph-{name}");
    let _ = writeln!(s, "#SBATCH --array=0-{}", cases.saturating_sub(1));
    let _ = writeln!(s, "#SBATCH --ntasks=1");
    let _ = writeln!(s, "#SBATCH --cpus-per-task={}", threads.max(1));
    let _ = writeln!(s, "#SBATCH --output={}/slurm-%A_%a.out", out.display());
    if let Some(p) = partition {
        let _ = writeln!(s, "#SBATCH --partition={p}");
    }
    if let Some(t) = time {
        let _ = writeln!(s, "#SBATCH --time={t}");
    }
    s.push_str("#SBATCH --requeue\n#SBATCH --signal=B:TERM@120\n");
    let _ = writeln!(
        s,
        "# One case of the sweep {} per task; `fibersph sweep ... --collect` builds sweep.csv.",
        spec.display()
    );
    let _ = writeln!(
        s,
        "exec {} sweep {} --out {} --only \"$SLURM_ARRAY_TASK_ID\" --threads \"${{SLURM_CPUS_PER_TASK:-1}}\"",
        shell_word(&exe.to_string_lossy()),
        shell_word(&spec.to_string_lossy()),
        shell_word(&out.to_string_lossy())
    );
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    const SPEC: &str = r#"
base = "channel"
[set]
"time.t_end" = 0.01
[axes]
"fluid.viscosity" = [0.004, 0.008]
"body_force.g_x" = { from = 1.0, to = 4.0, count = 3, scale = "log" }
"#;

    #[test]
    fn the_grid_is_every_combination_in_the_specs_order() {
        let s = Spec::parse(SPEC, "s.toml").unwrap();
        assert_eq!(s.base, "channel");
        assert_eq!(s.set, vec!["time.t_end=0.01".to_string()]);
        // The spec's order, not the alphabet's.
        assert_eq!(s.axes[0].key, "fluid.viscosity");
        let g: Vec<f64> = s.axes[1]
            .values
            .iter()
            .map(|v| v.as_float().unwrap())
            .collect();
        assert_eq!(g.len(), 3);
        assert_eq!((g[0], g[2]), (1.0, 4.0));
        assert!((g[1] - 2.0).abs() < 1e-12, "log midpoint {}", g[1]);
        let p = s.points();
        assert_eq!(p.len(), 6);
        // The first axis slowest.
        assert_eq!(
            s.describe(&p[0]),
            "fluid.viscosity = 0.004, body_force.g_x = 1.0"
        );
        assert_eq!(
            s.describe(&p[2]),
            "fluid.viscosity = 0.004, body_force.g_x = 4.0"
        );
        assert_eq!(
            s.describe(&p[3]),
            "fluid.viscosity = 0.008, body_force.g_x = 1.0"
        );
        assert_eq!(
            s.overrides(&p[4]),
            [
                "time.t_end=0.01",
                "fluid.viscosity=0.008",
                "body_force.g_x=2.0"
            ]
        );
        assert_eq!(
            s.dir_name(&p[5]),
            "005-fluid.viscosity=0.008-body_force.g_x=4.0"
        );
        let lin = Spec::parse(
            "base = \"channel\"\n[axes]\n\"time.t_end\" = { from = 0.1, to = 0.3, count = 3 }\n",
            "s.toml",
        )
        .unwrap();
        let v: Vec<f64> = lin.axes[0]
            .values
            .iter()
            .map(|v| v.as_float().unwrap())
            .collect();
        assert!((v[1] - 0.2).abs() < 1e-15 && v[2] == 0.3, "{v:?}");
        let one = Spec::parse(
            "base = \"channel\"\n[axes]\n\"time.t_end\" = { from = 0.3, to = 0.5, count = 1 }\n",
            "s.toml",
        )
        .unwrap();
        assert_eq!(one.axes[0].values, vec![toml::Value::Float(0.3)]);
    }

    #[test]
    fn bad_specs_are_refused_naming_the_file_the_axis_and_the_value() {
        let refused = |text: &str, needle: &str| {
            let e = Spec::parse(text, "bad.toml")
                .and_then(|s| s.cases("bad.toml").map(|_| ()))
                .unwrap_err()
                .to_string();
            assert!(e.starts_with("bad.toml: "), "{e}");
            assert!(e.contains(needle), "`{needle}` not in: {e}");
        };
        refused("base = \"channel\"\n[axis]\n", "unknown key `axis`");
        refused("[axes]\n\"time.t_end\" = [0.1]\n", "`base` missing");
        refused(
            "base = \"channel\"\n[axes]\n\"time.t_end\" = []\n",
            "axis `time.t_end` is empty",
        );
        refused("base = \"channel\"\n", "[axes] has no axis");
        refused(
            "base = \"channel\"\n[axes]\n\"time.t_end\" = { from = 0.0, to = 1.0, count = 3, scale = \"log\" }\n",
            "a log range needs from > 0",
        );
        refused(
            "base = \"channel\"\n[axes]\n\"time.t_end\" = { from = 0.1, to = 1.0 }\n",
            "`count` missing",
        );
        refused(
            "base = \"channel\"\n[set]\n\"time.t_end\" = 0.1\n[axes]\n\"time.t_end\" = [0.2]\n",
            "both an axis and in [set]",
        );
        // A value the case validation refuses: the case, the axis and the value, then the
        // case error with its allowed range.
        refused(
            "base = \"channel\"\n[axes]\n\"fluid.viscosity\" = [0.004, -1.0]\n",
            "case 1 (fluid.viscosity = -1.0): ",
        );
        refused(
            "base = \"channel\"\n[axes]\n\"time.t_end\" = [0.1]\n\"fluid.viscosty\" = [0.004]\n",
            "viscosty",
        );
        refused(
            "base = \"no-such-case\"\n[axes]\n\"time.t_end\" = [0.1]\n",
            "no-such-case",
        );
        let axes = "base = \"channel\"\n[axes]\n\"time.t_end\" = [0.1]\n";
        refused(&format!("{axes}[reconfiguration]\n"), "velocities missing");
        refused(
            &format!("{axes}[reconfiguration]\nvelocities = [0.5, -1.0]\n"),
            "[reconfiguration]: velocities: -1.0 is not a positive speed",
        );
        refused(
            &format!("{axes}[reconfiguration]\nvelocities = [0.5]\nrigid_cd = 0\n"),
            "rigid_cd = 0: must be positive",
        );
        refused(
            &format!("{axes}[reconfiguration]\nvelocities = [0.5]\nfit_from_cauchy = -1.0\n"),
            "fit_from_cauchy = -1.0: must be a positive Cauchy number",
        );
        let ok = Spec::parse(
            &format!("{axes}[reconfiguration]\nvelocities = [0.5, 1]\nrigid_cd = 2\n"),
            "s.toml",
        )
        .unwrap();
        assert_eq!(
            ok.reconfiguration,
            Some(Reconfiguration {
                velocities: vec![0.5, 1.0],
                rigid_cd: Some(2.0),
                fit_from_cauchy: 1.0,
            })
        );
    }

    #[test]
    fn the_slurm_array_has_one_task_per_case() {
        let s = slurm_script(
            Path::new("/opt/bin/fibersph"),
            Path::new("/home/a b/grid.toml"),
            Path::new("/scratch/grid"),
            6,
            4,
            Some("long"),
            Some("1-02:30:00"),
        )
        .unwrap();
        assert!(s.starts_with("#!/bin/bash\n"));
        for line in [
            "#SBATCH --job-name=fibersph-grid",
            "#SBATCH --array=0-5",
            "#SBATCH --cpus-per-task=4",
            "#SBATCH --output=/scratch/grid/slurm-%A_%a.out",
            "#SBATCH --partition=long",
            "#SBATCH --time=1-02:30:00",
            "#SBATCH --requeue",
            "exec '/opt/bin/fibersph' sweep '/home/a b/grid.toml' --out '/scratch/grid' --only \"$SLURM_ARRAY_TASK_ID\" --threads \"${SLURM_CPUS_PER_TASK:-1}\"",
        ] {
            assert!(s.lines().any(|l| l == line), "`{line}` not in:\n{s}");
        }
        let one = |t: &str| {
            slurm_script(
                Path::new("f"),
                Path::new("s"),
                Path::new("o"),
                1,
                1,
                None,
                Some(t),
            )
        };
        assert!(one("04:00:00").is_ok());
        for bad in ["4:00:00", "04:61:00", "04:00", "x-04:00:00", "-04:00:00"] {
            let e = one(bad).unwrap_err();
            assert!(e.contains(bad) && e.contains("HH:MM:SS"), "{e}");
        }
        assert_eq!(shell_word("it's"), "'it'\\''s'");
    }

    #[test]
    fn the_example_sweep_validates() {
        let file = "cases/sweeps/lengths-rigidities.toml";
        let text = include_str!("../cases/sweeps/lengths-rigidities.toml");
        let s = Spec::parse(text, file).unwrap();
        let cases = s.cases(file).unwrap();
        assert_eq!(cases.len(), 9);
        let (p, c) = &cases[7];
        assert_eq!(s.describe(p), "fiber.0.length = 0.08, fiber.0.ei = 0.0028");
        assert_eq!((c.fiber[0].length, c.fiber[0].ei), (0.08, 2.8e-3));
        assert_eq!(c.domain.dx, 2e-3);
    }

    #[test]
    fn csv_cells_with_commas_are_quoted() {
        let s = Spec::parse(
            "base = \"demo\"\n[axes]\n\"fiber.0.center\" = [[0.1, 0.045]]\n",
            "s.toml",
        )
        .unwrap();
        let p = s.points();
        assert_eq!(s.dir_name(&p[0]), "000-fiber.0.center=_0.1__0.045_");
        let row = Row {
            index: 0,
            dir: PathBuf::from("out/000"),
            status: "not started".into(),
            wall_s: f64::NAN,
            t: f64::NAN,
            u_mean: f64::NAN,
            alpha: None,
            beta: None,
            modes: String::new(),
            cauchy: None,
            at: Vec::new(),
        };
        let text = csv_text(&s, &p, &[row]);
        let mut lines = text.lines();
        assert_eq!(
            lines.next().unwrap(),
            "index,fiber.0.center,status,dir,wall_s [s],t [s],u_mean [m/s],alpha,beta,modes,cauchy [-]"
        );
        assert_eq!(
            lines.next().unwrap(),
            "0,\"[0.1, 0.045]\",not started,000,,,,,,,"
        );
    }

    #[test]
    fn the_figures_fit_the_vogel_exponent_over_the_reconfiguration_regime() {
        // Two lengths × three rigidities; R = 1 below Ca = 1 and 0.8 Ca^(−1/3) above (Alben
        // et al.'s law): the fit over Ca ≥ 1 must give V = −2/3 exactly, and the points
        // below must not enter it (over all of them the slope would be about −0.2).
        let s = Spec::parse(
            "base = \"paper-flex-3.3\"\n[axes]\n\"fiber.0.length\" = [0.033, 0.08]\n\
             \"fiber.0.ei\" = [1.4e-3, 2.8e-3, 5.6e-3]\n\
             [reconfiguration]\nvelocities = [0.1, 1.0]\nrigid_cd = 2.0\n",
            "s.toml",
        )
        .unwrap();
        let points = s.points();
        let law = |ca: f64| {
            if ca < 1.0 {
                1.0
            } else {
                0.8 * ca.powf(-1.0 / 3.0)
            }
        };
        let rows: Vec<Row> = points
            .iter()
            .map(|p| {
                let l = p.values[0].as_float().unwrap();
                let ei = p.values[1].as_float().unwrap();
                let at = [0.1, 1.0]
                    .iter()
                    .map(|&u| {
                        let ca = 1000.0 * u * u * l.powi(3) / ei;
                        AtVelocity {
                            drag: Some(1.0),
                            cauchy: Some(ca),
                            cd: Some(2.0 * law(ca)),
                            r: Some(law(ca)),
                        }
                    })
                    .collect();
                Row {
                    index: p.index,
                    dir: PathBuf::from(format!("{:03}", p.index)),
                    status: "finished".into(),
                    wall_s: 1.0,
                    t: 1.0,
                    u_mean: 1.0,
                    alpha: Some(1.0),
                    // β falls with the length and the softness.
                    beta: Some(2.0 - 10.0 * l - 100.0 * (5.6e-3 - ei)),
                    modes: String::new(),
                    cauchy: None,
                    at,
                }
            })
            .collect();
        let above = rows
            .iter()
            .flat_map(|r| &r.at)
            .filter(|a| a.cauchy.unwrap() >= 1.0)
            .count();
        assert!(
            (3..12).contains(&above),
            "{above} of 12 points above Ca = 1"
        );
        let dir = std::env::temp_dir().join(format!("fibersph-sweep-figs-{}", std::process::id()));
        let f = figures(&s, &points, &rows, &dir).unwrap();
        let v = f.vogel.clone().unwrap();
        assert_eq!((v.quantity, v.n), ("R", above));
        assert!((v.vogel + 2.0 / 3.0).abs() < 1e-9, "V = {}", v.vogel);
        assert!((v.prefactor - 0.8).abs() < 1e-9, "k = {}", v.prefactor);
        assert!(v.cauchy_min >= 1.0);
        let json: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(dir.join("reconfiguration.json")).unwrap(),
        )
        .unwrap();
        assert!((json["vogel"].as_f64().unwrap() + 2.0 / 3.0).abs() < 1e-9);
        assert_eq!(
            f.written,
            ["reconfiguration", "beta-fiber.0.length", "beta-fiber.0.ei"]
        );
        for stem in &f.written {
            assert!(dir.join(format!("{stem}.svg")).is_file(), "{stem}");
        }
        // β against the length: one line per rigidity, two points each, as given.
        let csv = std::fs::read_to_string(dir.join("beta-fiber.0.length.csv")).unwrap();
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(lines.len(), 1 + 6, "{csv}");
        assert!(lines[1].starts_with("fiber.0.ei = 0.0014,3.3"), "{csv}");
        let beta: f64 = lines[2].split(',').nth(2).unwrap().parse().unwrap();
        assert!((beta - (2.0 - 0.8 - 100.0 * 4.2e-3)).abs() < 1e-9, "{csv}");
        // Without rigid_cd the same slope, of C_D.
        let mut s2 = s.clone();
        s2.reconfiguration.as_mut().unwrap().rigid_cd = None;
        let rows2: Vec<Row> = rows
            .iter()
            .cloned()
            .map(|mut r| {
                r.at.iter_mut().for_each(|a| a.r = None);
                r
            })
            .collect();
        let v2 = figures(&s2, &points, &rows2, &dir).unwrap().vogel.unwrap();
        assert_eq!(v2.quantity, "C_D");
        assert!((v2.vogel + 2.0 / 3.0).abs() < 1e-9 && (v2.prefactor - 1.6).abs() < 1e-9);
        // No finished case: no figure, no fit.
        let empty: Vec<Row> = rows
            .iter()
            .cloned()
            .map(|mut r| {
                r.beta = None;
                r.at.clear();
                r
            })
            .collect();
        let none = figures(&s, &points, &empty, &dir.join("none")).unwrap();
        assert!(none.written.is_empty() && none.vogel.is_none());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
