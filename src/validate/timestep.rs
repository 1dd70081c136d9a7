//! The time-step study of the coupled case (`fibersph validate timestep`): the same case with
//! dt = "auto", with a smaller acoustic number, and with the paper's fixed dt, each compared
//! with the auto run; beside them the auto run with the fiber moved by a billionth of a metre,
//! whose difference from the auto run is the run-to-run scatter of the (unsteady) flow itself.

use crate::analysis::{AnalysisError, Table};
use crate::case::{self, Case, CaseError};
use std::path::Path;

/// The study's own overrides, before the user's: the case at dx = 2 mm in a 0.2 m channel to
/// t = 0.5 s, no snapshots (four runs of about ten minutes on two cores).
pub const OVERRIDES: [&str; 4] = [
    "domain.dx=2e-3",
    "domain.length=0.2",
    "time.t_end=0.5",
    "output.vtk_every=0",
];

/// The names of the four runs, the reference first: dt = "auto"; the same with the first fiber
/// moved by [`NUDGE`] (the scatter); half the acoustic number; the fixed dt asked.
pub const VARIANTS: [&str; 4] = ["auto", "scatter", "cfl-half", "dt-fixed"];

/// The four cases of the study of `spec` with the user's overrides `set` and the fixed time
/// step `dt` [s], in the order of [`VARIANTS`]. The case must have a fiber.
pub fn variants(
    spec: &str,
    set: &[String],
    dt: f64,
) -> Result<Vec<(&'static str, Case)>, CaseError> {
    let mut base: Vec<String> = OVERRIDES.iter().map(|s| s.to_string()).collect();
    base.extend(set.iter().cloned());
    let loaded = case::load(spec, &base)?;
    let reference = loaded.case;
    if reference.fiber.is_empty() {
        return Err(CaseError::Unsuitable {
            source_name: loaded.source_name,
            why: "the time-step study needs a case with a fiber".into(),
        });
    }
    let with = |extra: String| -> Result<Case, CaseError> {
        let mut s = base.clone();
        s.push(extra);
        Ok(case::load(spec, &s)?.case)
    };
    let mut nudged = reference.clone();
    nudged.fiber[0].center[0] += NUDGE;
    let half = with(format!("time.cfl={}", 0.5 * reference.time.cfl))?;
    let fixed = with(format!("time.dt={dt}"))?;
    Ok(VARIANTS
        .into_iter()
        .zip([reference, nudged, half, fixed])
        .collect())
}

/// The marks of a comparison: every `window` [s] up to `t_last` [s] (with a tolerance of
/// `slack` [s] for a run that ends just short of it).
pub fn marks(window: f64, t_last: f64, slack: f64) -> Vec<f64> {
    (1..)
        .map(|k| k as f64 * window)
        .take_while(|t| *t <= t_last + slack)
        .collect()
}

/// The outcome of the study: every variant against the auto run at every mark, and the
/// verdict on the fixed dt.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Study {
    pub case: String,
    pub window_s: f64,
    pub tolerance: f64,
    pub dt_fixed_s: f64,
    pub differences: Vec<Difference>,
    /// Whether the fixed-dt run's largest |du| and |ddrag| both lie below `tolerance`.
    pub within_tolerance: bool,
    /// Each variant's largest |du|, |ddrag| and end shift ([`worst`]).
    #[serde(skip)]
    pub worst: Vec<Worst>,
}

/// Compares the finished runs `out/<variant>` of [`VARIANTS`] with `out/auto` at every
/// `window` up to `t_end` [s]; the verdict is the fixed-dt run's against `tolerance` [-].
pub fn study(
    spec: &str,
    out: &Path,
    t_end: f64,
    window: f64,
    tolerance: f64,
    dt: f64,
    fiber_length: f64,
) -> Result<Study, AnalysisError> {
    let table = |name: &str| Table::read(&out.join(name).join("series.csv"));
    let reference = table(VARIANTS[0])?;
    let others = VARIANTS[1..]
        .iter()
        .map(|name| Ok((name.to_string(), table(name)?)))
        .collect::<Result<Vec<_>, AnalysisError>>()?;
    let marks = marks(window, t_end, 1e-9);
    let (differences, worst_of) = compare_all(&reference, &others, &marks, window, fiber_length)?;
    let fixed = worst_of.iter().find(|s| s.0 == "dt-fixed").map(|s| s.1);
    Ok(Study {
        case: spec.to_string(),
        window_s: window,
        tolerance,
        dt_fixed_s: dt,
        within_tolerance: fixed.is_some_and(|(du, dd, _)| du < tolerance && dd < tolerance),
        differences,
        worst: worst_of,
    })
}

impl Study {
    /// The study as text: the differences, the largest of each variant, the verdict.
    pub fn text(&self) -> String {
        let mut s = differences_header();
        s += &differences_lines(&self.differences);
        s += &largest("dt = auto", self.window_s, &self.worst);
        let get = |n: &str| self.worst.iter().find(|w| w.0 == n).map(|w| w.1);
        if let (Some(_), Some(sc)) = (get("dt-fixed"), get("scatter")) {
            s +=
                &format!(
                "dt = {:e} s against auto: {} the {:.0} % asked; the scatter alone (fiber moved \
                 {NUDGE:e} m) gives {:.2} % / {:.2} %\n",
                self.dt_fixed_s,
                if self.within_tolerance { "within" } else { "NOT within" },
                100.0 * self.tolerance,
                100.0 * sc.0,
                100.0 * sc.1
            );
        }
        s
    }
}

/// The column heads of [`differences_lines`].
pub fn differences_header() -> String {
    format!(
        "{:>10} {:>7} {:>10} {:>9} {:>11} {:>9} {:>10}\n",
        "variant", "t [s]", "u [m/s]", "du", "drag [N/m]", "ddrag", "end / L"
    )
}

/// One line per mark: the variant's u_mean and mean drag, their differences from the
/// reference, and the fiber end's distance over L.
pub fn differences_lines(d: &[Difference]) -> String {
    d.iter()
        .map(|x| {
            format!(
                "{:>10} {:>7.3} {:>10.5} {:>+8.2}% {:>11.4} {:>+8.2}% {:>10.4}\n",
                x.variant,
                x.t,
                x.u,
                100.0 * x.du(),
                x.drag,
                100.0 * x.ddrag(),
                x.end_shift
            )
        })
        .collect()
}

/// The largest differences of each variant from the reference `what`.
pub fn largest(what: &str, window: f64, worst: &[Worst]) -> String {
    let mut s =
        format!("largest differences from {what} (u_mean, drag over {window} s, fiber end / L):\n");
    for (name, (du, dd, de)) in worst {
        s += &format!(
            "  {name:>10}: {:.2} %, {:.2} %, {:.4}\n",
            100.0 * du,
            100.0 * dd,
            de
        );
    }
    s
}

/// How far the "scatter" variant moves the first fiber along x [m].
pub const NUDGE: f64 = 1e-9;

/// One variant against the reference at one time.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Difference {
    pub variant: String,
    /// The time compared [s].
    pub t: f64,
    /// u_mean at t (linear between samples), reference and variant [m/s].
    pub u_ref: f64,
    pub u: f64,
    /// Mean drag_x over (t − window, t], reference and variant [N/m].
    pub drag_ref: f64,
    pub drag: f64,
    /// Distance between the two runs' first fiber end at t (linear between samples), over
    /// the fiber length [-].
    pub end_shift: f64,
}

impl Difference {
    /// (u − u_ref)/u_ref [-].
    pub fn du(&self) -> f64 {
        (self.u - self.u_ref) / self.u_ref
    }
    /// (drag − drag_ref)/drag_ref [-].
    pub fn ddrag(&self) -> f64 {
        (self.drag - self.drag_ref) / self.drag_ref
    }
}

/// The time average of an interval-mean column `v` (row k holds the mean over
/// (t_{k−1}, t_k]) over (t1 − window, t1]: each row weighted by its overlap with the window,
/// so runs sampled at slightly different times average over the same interval.
pub(crate) fn window_mean(t: &[f64], v: &[f64], t1: f64, window: f64) -> f64 {
    let t0 = t1 - window;
    let (mut s, mut w) = (0.0, 0.0);
    for k in 1..t.len() {
        let overlap = t[k].min(t1) - t[k - 1].max(t0);
        if overlap > 0.0 && v[k].is_finite() {
            s += overlap * v[k];
            w += overlap;
        }
    }
    if w > 0.0 {
        s / w
    } else {
        f64::NAN
    }
}

/// Column `v` at time `t1`, linear between the two rows around it.
pub(crate) fn at(t: &[f64], v: &[f64], t1: f64) -> f64 {
    match t.iter().position(|&ti| ti >= t1) {
        Some(0) => v[0],
        Some(k) => {
            let f = (t1 - t[k - 1]) / (t[k] - t[k - 1]);
            v[k - 1] + f * (v[k] - v[k - 1])
        }
        None => *v.last().unwrap_or(&f64::NAN),
    }
}

/// Compares the `series.csv` table `other` (variant `name`) with `reference` at the times
/// `marks` [s]: u_mean, the drag averaged over `window` [s] before each mark (drag_x rows are
/// interval means, so this is the time average), and the first fiber end over
/// `fiber_length` [m]. Marks beyond either run are left out.
pub fn compare(
    name: &str,
    reference: &Table,
    other: &Table,
    marks: &[f64],
    window: f64,
    fiber_length: f64,
) -> Result<Vec<Difference>, AnalysisError> {
    fn cols(tab: &Table) -> Result<[&[f64]; 5], AnalysisError> {
        Ok([
            tab.col("t")?,
            tab.col("u_mean")?,
            tab.col("drag_x")?,
            tab.col("end1_x")?,
            tab.col("end1_y")?,
        ])
    }
    let (a, b) = (cols(reference)?, cols(other)?);
    // A run ends within a sample interval of its t_end: a mark counts as reached if the
    // last row lies within half an interval of it.
    let last = |c: &[&[f64]; 5]| {
        let t = &c[0];
        let n = t.len();
        let half = if n >= 2 {
            0.5 * (t[n - 1] - t[n - 2])
        } else {
            0.0
        };
        t.last().copied().unwrap_or(0.0) + half
    };
    let mut out = Vec::new();
    for &m in marks {
        if m > last(&a) || m > last(&b) {
            continue;
        }
        let (ea, eb) = (
            (at(a[0], a[3], m), at(a[0], a[4], m)),
            (at(b[0], b[3], m), at(b[0], b[4], m)),
        );
        out.push(Difference {
            variant: name.to_string(),
            t: m,
            u_ref: at(a[0], a[1], m),
            u: at(b[0], b[1], m),
            drag_ref: window_mean(a[0], a[2], m, window),
            drag: window_mean(b[0], b[2], m, window),
            end_shift: (ea.0 - eb.0).hypot(ea.1 - eb.1) / fiber_length,
        });
    }
    Ok(out)
}

/// A variant's name and its largest differences ([`worst`]).
pub type Worst = (String, (f64, f64, f64));

/// [`compare`] for each `(name, table)` of `others`: every difference, variant after variant,
/// and each variant's [`worst`].
pub fn compare_all(
    reference: &Table,
    others: &[(String, Table)],
    marks: &[f64],
    window: f64,
    fiber_length: f64,
) -> Result<(Vec<Difference>, Vec<Worst>), AnalysisError> {
    let mut differences = Vec::new();
    let mut worst_of = Vec::new();
    for (name, table) in others {
        let d = compare(name, reference, table, marks, window, fiber_length)?;
        worst_of.push((name.clone(), worst(&d)));
        differences.extend(d);
    }
    Ok((differences, worst_of))
}

/// The largest |du| and |ddrag| [-] and end shift over a variant's differences.
pub fn worst(d: &[Difference]) -> (f64, f64, f64) {
    d.iter().fold((0.0f64, 0.0f64, 0.0f64), |w, x| {
        (
            w.0.max(x.du().abs()),
            w.1.max(x.ddrag().abs()),
            w.2.max(x.end_shift),
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(dir: &std::path::Path, name: &str, f: impl Fn(f64) -> (f64, f64, f64)) -> Table {
        let mut s = String::from("t [s],u_mean [m/s],drag_x [N/m],end1_x [m],end1_y [m]\n");
        for k in 0..=500 {
            let t = k as f64 * 1e-3;
            let (u, d, e) = f(t);
            s += &format!("{t},{u},{d},{e},0.03\n");
        }
        let p = dir.join(name);
        std::fs::write(&p, s).unwrap();
        Table::read(&p).unwrap()
    }

    #[test]
    fn marks_reach_the_end_within_the_slack() {
        let m = marks(0.1, 0.5, 1e-9);
        assert_eq!(m.len(), 5);
        assert!((m[4] - 0.5).abs() < 1e-12);
        // A run that stopped 1 ms short of 0.5 s reaches it with half a window of slack only.
        assert_eq!(marks(0.1, 0.499, 1e-9).len(), 4);
        assert_eq!(marks(0.1, 0.499, 0.05).len(), 5);
    }

    #[test]
    fn compares_at_marks_with_window_means() {
        let dir = std::env::temp_dir().join(format!("fibersph-dt-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let a = table(&dir, "a.csv", |t| {
            (t, 10.0 + (t * 1e3).rem_euclid(2.0), 0.1)
        });
        // 2 % faster, the drag 5 % higher, the end 0.3 mm downstream.
        let b = table(&dir, "b.csv", |t| {
            (1.02 * t, 1.05 * (10.0 + (t * 1e3).rem_euclid(2.0)), 0.1003)
        });
        let d = compare("b", &a, &b, &[0.1, 0.5, 0.6], 0.1, 0.03).unwrap();
        assert_eq!(d.len(), 2, "0.6 s lies beyond both runs");
        for x in &d {
            assert!((x.du() - 0.02).abs() < 1e-9);
            assert!((x.ddrag() - 0.05).abs() < 1e-9);
            assert!(
                (x.drag_ref - 10.5).abs() < 1e-9,
                "window mean {}",
                x.drag_ref
            );
            assert!((x.end_shift - 0.01).abs() < 1e-9);
        }
        let (du, dd, de) = worst(&d);
        assert!((du - 0.02).abs() < 1e-9 && (dd - 0.05).abs() < 1e-9 && (de - 0.01).abs() < 1e-9);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
