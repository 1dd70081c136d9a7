//! The channel started from rest (`fibersph validate channel`): the paper's 0.4 m × 0.09 m
//! channel without a fiber, driven by the body force g(t) of Eq. (2), against the exact
//! laminar start-up solution.
//!
//! Without a fiber and at these speeds the flow stays laminar and uniform in x: an
//! accelerating plug with a Stokes layer at each wall. The exact solution solves
//!
//! u_t = g(t) + ν u_yy,   u(0, t) = u(H, t) = 0,   u(y, 0) = 0.
//!
//! With u = Σ_n a_n(t) sin(k_n y), k_n = nπ/H, n odd (the even modes are not forced, since
//! 1 = Σ_{n odd} (4/nπ) sin(k_n y) on (0, H)), each mode obeys a_n' = (4/nπ) g(t) − λ_n a_n,
//! λ_n = ν k_n², so a_n(t) = (4/nπ) ∫₀ᵗ g(s) e^{−λ_n (t−s)} ds, which for a piecewise-linear
//! g (the case's `body_force.g_x`) is exact segment by segment:
//!
//! over [t₀, t₀ + τ] with g = g₀ + g₁ (s − t₀):
//! a_n(t₀ + τ) = a_n(t₀) e^{−λτ} + (4/nπ) [g₀ E₁ + g₁ E₂],
//! E₁ = (1 − e^{−λτ})/λ,   E₂ = (τ − E₁)/λ.
//!
//! From the modes: the velocity u(y, t), the bulk mean U(t) = Σ a_n 2/(nπ), and the wall
//! shear stress τ_w = μ u_y(0) = μ Σ a_n k_n. The shear series converges only as 1/n (the
//! modes with λ_n t ≫ 1 are quasi-steady, a_n ≈ (4/nπ) g/λ_n), so the modes beyond the last
//! summed one are added in that quasi-steady form: μ g (4H/(νπ²)) Σ_{n > N, odd} 1/n².
//! The force of the fluid on both walls of a channel of length L_x is 2 L_x τ_w [N per m of
//! depth].

use crate::analysis::{AnalysisError, Table};
use crate::boundary::body_force::Schedule;
use crate::case::{self, Case, CaseError};
use serde::Serialize;
use std::f64::consts::PI;
use std::path::Path;

/// The exact laminar start-up flow between two walls.
#[derive(Debug, Clone)]
pub struct StartupFlow {
    /// Distance between the walls H [m].
    pub height: f64,
    /// Kinematic viscosity ν [m²/s].
    pub nu: f64,
    /// The driving acceleration g(t) [m/s²].
    pub g: Schedule,
    /// Number of odd modes summed.
    pub modes: usize,
}

/// The modes a_n of [`StartupFlow`] at one time.
#[derive(Debug, Clone)]
pub struct StartupState<'a> {
    flow: &'a StartupFlow,
    /// a_n [m/s] for n = 1, 3, 5, … .
    a: Vec<f64>,
    /// g(t) [m/s²].
    g: f64,
}

/// E₁ = (1 − e^{−x})/λ and E₂ = (τ − E₁)/λ for x = λτ, without cancellation for small x.
fn e12(lambda: f64, tau: f64) -> (f64, f64) {
    let x = lambda * tau;
    if x < 1e-3 {
        // Taylor series to the terms that matter at x < 1e-3 (relative error < 1e-13).
        let e1 = tau * (1.0 - x / 2.0 + x * x / 6.0 - x * x * x / 24.0);
        let e2 = tau * tau * (0.5 - x / 6.0 + x * x / 24.0 - x * x * x / 120.0);
        (e1, e2)
    } else {
        let e1 = -(-x).exp_m1() / lambda;
        (e1, (tau - e1) / lambda)
    }
}

impl StartupFlow {
    /// The start-up flow of a case: its height, viscosity and g_x(t), 20,000 modes.
    pub fn of_case(case: &Case) -> Self {
        Self {
            height: case.domain.height,
            nu: case.fluid.viscosity / case.fluid.density,
            g: case.body_force.g_x.clone(),
            modes: 20_000,
        }
    }

    /// k_n = nπ/H of the i-th odd mode (n = 2i + 1).
    fn k(&self, i: usize) -> f64 {
        (2 * i + 1) as f64 * PI / self.height
    }

    /// The modes at time `t` [s] (t ≥ 0).
    pub fn at(&self, t: f64) -> StartupState<'_> {
        // Segments on which g is linear: the schedule's nodes inside (0, t).
        let mut nodes = vec![0.0];
        if let Schedule::Table(pts) = &self.g {
            nodes.extend(pts.iter().map(|p| p[0]).filter(|&s| s > 0.0 && s < t));
        }
        nodes.push(t.max(0.0));
        let mut a = vec![0.0; self.modes];
        for w in nodes.windows(2) {
            let (t0, t1) = (w[0], w[1]);
            let tau = t1 - t0;
            if tau <= 0.0 {
                continue;
            }
            let g0 = self.g.at(t0);
            let g1 = (self.g.at(t1) - g0) / tau;
            for (i, ai) in a.iter_mut().enumerate() {
                let n = (2 * i + 1) as f64;
                let lambda = self.nu * self.k(i).powi(2);
                let (e1, e2) = e12(lambda, tau);
                *ai = *ai * (-lambda * tau).exp() + 4.0 / (n * PI) * (g0 * e1 + g1 * e2);
            }
        }
        StartupState {
            flow: self,
            a,
            g: self.g.at(t),
        }
    }
}

impl StartupState<'_> {
    /// u_x(y) [m/s], y ∈ [0, H].
    pub fn u(&self, y: f64) -> f64 {
        let f = self.flow;
        self.a
            .iter()
            .enumerate()
            .map(|(i, a)| a * (f.k(i) * y).sin())
            .sum()
    }

    /// The bulk mean velocity (1/H)∫u dy [m/s].
    pub fn mean(&self) -> f64 {
        self.a
            .iter()
            .enumerate()
            .map(|(i, a)| a * 2.0 / ((2 * i + 1) as f64 * PI))
            .sum()
    }

    /// The velocity gradient at the wall ∂u/∂y (y = 0) [1/s], with the quasi-steady tail of
    /// the modes beyond the last one summed.
    pub fn wall_gradient(&self) -> f64 {
        let f = self.flow;
        let summed: f64 = self.a.iter().enumerate().map(|(i, a)| a * f.k(i)).sum();
        // Σ_{n odd > N} 1/n² ≈ 1/(2N) for the first omitted n = N + 2 (midpoint rule).
        let last = (2 * self.a.len() - 1) as f64;
        let tail = self.g * 4.0 * f.height / (f.nu * PI * PI) / (2.0 * last);
        summed + tail
    }
}

/// How the channel run is judged (the tolerances of `fibersph validate channel`).
#[derive(Debug, Clone, Serialize)]
pub struct Tolerances {
    /// Largest relative error of the wall force [-] (default 0.05) …
    pub wall_force: f64,
    /// … from this time on [s] (the Stokes layer thinner than about a particle spacing before
    /// is not resolved; default 0.3 s at dx ≤ 1 mm, 0.5 s at coarser dx: √(νt) = 1.1 dx and
    /// 0.7 dx there).
    pub wall_force_from: f64,
    /// Largest RMS profile error over the bins, divided by the exact bulk speed [-]
    /// (default 0.03) …
    pub profile: f64,
    /// … at these times [s] (default 0.5 and 1.0 s, those within the run).
    pub profile_times: Vec<f64>,
}

impl Tolerances {
    /// The defaults for a run at particle spacing `dx` [m] to `t_end` [s].
    pub fn defaults(dx: f64, t_end: f64) -> Self {
        Self {
            wall_force: 0.05,
            wall_force_from: if dx <= 1.0000001e-3 { 0.3 } else { 0.5 },
            profile: 0.03,
            profile_times: [0.5, 1.0]
                .into_iter()
                .filter(|&t| t <= t_end + 0.5e-3)
                .collect(),
        }
    }
}

/// The wall force at one time.
#[derive(Debug, Clone, Serialize)]
pub struct WallForceCheck {
    /// [s]
    pub t: f64,
    /// The SPH force of the fluid on both walls, x, mean over the sample interval [N/m].
    pub sph: f64,
    /// The exact one over the same interval [N/m].
    pub exact: f64,
    /// (sph − exact)/exact [-].
    pub rel_error: f64,
    /// The SPH u_mean [m/s] and the exact bulk mean.
    pub u_mean: f64,
    pub u_mean_exact: f64,
    /// Whether this time is held to the tolerance.
    pub checked: bool,
    pub passed: bool,
}

/// The velocity profile at one time.
#[derive(Debug, Clone, Serialize)]
pub struct ProfileCheck {
    /// [s]
    pub t: f64,
    /// RMS over the bins of (u_bin − u_exact(y_bin)) / U_exact [-], with y_bin the mean
    /// height of the bin's particles.
    pub rms_rel: f64,
    /// u_max/u_mean from the bins (largest bin mean over the SPH mean) and exact [-].
    pub peak_over_mean: f64,
    pub peak_over_mean_exact: f64,
    /// The first bin: its height, SPH and exact u_x [m, m/s].
    pub first_y: f64,
    pub first_u: f64,
    pub first_u_exact: f64,
    /// RMS of u_y [m/s] within `near_wall` of either wall and in the rest (the core).
    pub v_rms_wall: f64,
    pub v_rms_core: f64,
    /// Whether this time is held to the tolerance.
    pub checked: bool,
    pub passed: bool,
    /// Per bin: y [m], SPH u_x, exact u_x [m/s], v_rms [m/s].
    pub bins: Vec<[f64; 4]>,
}

/// The whole comparison (`channel.json`).
#[derive(Debug, Clone, Serialize)]
pub struct ChannelReport {
    pub dx: f64,
    pub t_end: f64,
    pub tolerances: Tolerances,
    /// The width of the near-wall band of the v_rms figures [m] (8 mm).
    pub near_wall: f64,
    pub wall_force: Vec<WallForceCheck>,
    pub profiles: Vec<ProfileCheck>,
    /// The largest |relative error| of the checked wall forces [-].
    pub wall_force_worst: f64,
    pub passed: bool,
}

/// The spacing of the wall-force table [s].
pub const EVERY: f64 = 0.05;

/// The case of `fibersph validate channel`: the built-in `channel` to t = 1.5 s without
/// snapshots, one profile bin per particle spacing (of the case as `set` makes it), then the
/// user's `set`; refused with a fiber.
pub fn case_for(set: &[String]) -> Result<Case, CaseError> {
    let mut own: Vec<String> = ["time.t_end=1.5", "output.vtk_every=0"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let probe = case::load("channel", &[own.clone(), set.to_vec()].concat())?.case;
    let bins = (probe.domain.height / probe.domain.dx).round() as u64;
    own.push(format!("output.profile_bins={bins}"));
    own.extend(set.iter().cloned());
    let loaded = case::load("channel", &own)?;
    if !loaded.case.fiber.is_empty() {
        return Err(CaseError::Unsuitable {
            source_name: loaded.source_name,
            why: "the channel validation runs without a fiber".into(),
        });
    }
    Ok(loaded.case)
}
/// The near-wall band of the v_rms figures [m].
pub const NEAR_WALL: f64 = 8e-3;

/// Compares the run in `dir` (its `case.toml`, `series.csv` and `profile.csv`) with the exact
/// start-up solution, held to [`Tolerances::defaults`] for the run's dx and end as `adjust`
/// changes them.
pub fn compare(
    dir: &Path,
    adjust: impl FnOnce(&mut Tolerances),
) -> Result<ChannelReport, AnalysisError> {
    let case = crate::analysis::run_case_of(dir)?;
    if !case.fiber.is_empty() {
        return Err(AnalysisError::Read(
            dir.join("case.toml"),
            "the start-up solution is for the channel without a fiber".into(),
        ));
    }
    let series = Table::read(&dir.join("series.csv"))?;
    let (t, wf, um) = (
        series.col("t")?,
        series.col("wall_force_x")?,
        series.col("u_mean")?,
    );
    let t_last = t.last().copied().unwrap_or(0.0);
    let mut tol = Tolerances::defaults(case.domain.dx, t_last);
    adjust(&mut tol);
    let flow = StartupFlow::of_case(&case);
    let mu = case.fluid.viscosity;
    let lx = case.domain.length;
    let force = |s: f64| 2.0 * lx * mu * flow.at(s).wall_gradient();

    let mut wall_force = Vec::new();
    let mut k = 1;
    loop {
        let target = k as f64 * EVERY;
        if target > t_last + 0.5e-3 {
            break;
        }
        k += 1;
        let Some(i) = nearest(t, target) else { break };
        if i == 0 {
            continue;
        }
        // The series row is the mean over (t[i−1], t[i]]: Simpson's rule for the exact one.
        let (t0, t1) = (t[i - 1], t[i]);
        let exact = (force(t0) + 4.0 * force(0.5 * (t0 + t1)) + force(t1)) / 6.0;
        let rel = (wf[i] - exact) / exact;
        // By the target time: the nearest row may fall a step short of it.
        let checked = target >= tol.wall_force_from - 1e-9;
        wall_force.push(WallForceCheck {
            t: t[i],
            sph: wf[i],
            exact,
            rel_error: rel,
            u_mean: um[i],
            u_mean_exact: flow.at(t[i]).mean(),
            checked,
            passed: !checked || rel.abs() <= tol.wall_force,
        });
    }

    let mut profiles = Vec::new();
    let ppath = dir.join("profile.csv");
    if ppath.is_file() {
        let prof = Table::read(&ppath)?;
        let (pt, py, pu, pc) = (
            prof.col("t")?,
            prof.col("y")?,
            prof.col("u_x")?,
            prof.col("count")?,
        );
        let ym = prof.get("y_mean");
        let vr = prof.get("v_rms");
        // Every 0.25 s, the checked times and the end.
        let mut targets: Vec<f64> = [0.25, 0.5, 0.75, 1.0, 1.25, 1.5, t_last]
            .into_iter()
            .chain(tol.profile_times.iter().copied())
            .filter(|&s| s <= t_last + 0.5e-3)
            .collect();
        targets.sort_by(f64::total_cmp);
        targets.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
        for target in targets {
            let Some(j) = nearest(pt, target) else {
                continue;
            };
            let tj = pt[j];
            if profiles.last().is_some_and(|p: &ProfileCheck| p.t == tj) {
                // The end falls on the last regular time.
                if let Some(last) = profiles.last_mut() {
                    last.checked |= tol.profile_times.iter().any(|&s| (s - target).abs() < 1e-9);
                    last.passed = !last.checked || last.rms_rel <= tol.profile;
                }
                continue;
            }
            let rows: Vec<usize> = (0..pt.len()).filter(|&r| pt[r] == tj).collect();
            let st = flow.at(tj);
            let bulk = st.mean();
            let (mut e2, mut n) = (0.0, 0usize);
            let (mut vw, mut nw, mut vc, mut nc) = (0.0, 0.0, 0.0, 0.0);
            let mut bins = Vec::new();
            let (mut peak, mut usum, mut cnt) = (f64::MIN, 0.0, 0.0);
            for &r in &rows {
                if pc[r] <= 0.0 || !pu[r].is_finite() {
                    continue;
                }
                let y = ym.map_or(py[r], |c| c[r]);
                let ue = st.u(y);
                let v = vr.map_or(f64::NAN, |c| c[r]);
                e2 += (pu[r] - ue).powi(2);
                n += 1;
                peak = peak.max(pu[r]);
                usum += pu[r] * pc[r];
                cnt += pc[r];
                let near = y < NEAR_WALL || y > case.domain.height - NEAR_WALL;
                if near {
                    vw += v * v * pc[r];
                    nw += pc[r];
                } else {
                    vc += v * v * pc[r];
                    nc += pc[r];
                }
                bins.push([y, pu[r], ue, v]);
            }
            if n == 0 {
                continue;
            }
            let rms = (e2 / n as f64).sqrt() / bulk;
            let first = bins[0];
            let checked = tol.profile_times.iter().any(|&s| (s - target).abs() < 1e-9);
            let umax_exact = st.u(0.5 * case.domain.height);
            profiles.push(ProfileCheck {
                t: tj,
                rms_rel: rms,
                peak_over_mean: peak / (usum / cnt),
                peak_over_mean_exact: umax_exact / bulk,
                first_y: first[0],
                first_u: first[1],
                first_u_exact: first[2],
                v_rms_wall: (vw / nw).sqrt(),
                v_rms_core: (vc / nc).sqrt(),
                checked,
                passed: !checked || rms <= tol.profile,
                bins,
            });
        }
    }
    let worst = wall_force
        .iter()
        .filter(|c| c.checked)
        .map(|c| c.rel_error.abs())
        .fold(0.0, f64::max);
    let any_checked = wall_force.iter().any(|c| c.checked);
    let passed = any_checked
        && wall_force.iter().all(|c| c.passed)
        && profiles.iter().all(|c| c.passed)
        && tol
            .profile_times
            .iter()
            .all(|&s| profiles.iter().any(|p| p.checked && (p.t - s).abs() < 0.01));
    Ok(ChannelReport {
        dx: case.domain.dx,
        t_end: t_last,
        tolerances: tol,
        near_wall: NEAR_WALL,
        wall_force,
        profiles,
        wall_force_worst: worst,
        passed,
    })
}

/// "pass" or "FAIL" for a checked row, nothing for one not held to a tolerance.
fn verdict(checked: bool, passed: bool) -> &'static str {
    match (checked, passed) {
        (false, _) => "",
        (true, true) => "pass",
        (true, false) => "FAIL",
    }
}

/// The report as text: the wall-force table, the profile table, the verdict.
pub fn table(r: &ChannelReport) -> String {
    use std::fmt::Write;
    let mut o = String::new();
    let tol = &r.tolerances;
    let _ = writeln!(
        o,
        "channel start-up flow at dx = {} m to t = {:.3} s, against the exact laminar solution",
        r.dx, r.t_end
    );
    let _ = writeln!(
        o,
        "wall force (both walls, x) [N/m], within {:.1} % from t = {} s:",
        100.0 * tol.wall_force,
        tol.wall_force_from
    );
    let _ = writeln!(
        o,
        "{:>7} {:>10} {:>10} {:>8} {:>10} {:>10} {:>6}",
        "t [s]", "SPH", "exact", "error", "u_mean", "exact", ""
    );
    for c in &r.wall_force {
        let _ = writeln!(
            o,
            "{:>7.3} {:>10.4} {:>10.4} {:>+7.1}% {:>10.4} {:>10.4} {:>6}",
            c.t,
            c.sph,
            c.exact,
            100.0 * c.rel_error,
            c.u_mean,
            c.u_mean_exact,
            verdict(c.checked, c.passed)
        );
    }
    let _ = writeln!(
        o,
        "profile (bins of dx; RMS error over the bulk speed, within {:.1} % at t = {:?} s); \
         u_y RMS within {} mm of a wall and in the core:",
        100.0 * tol.profile,
        tol.profile_times,
        1e3 * r.near_wall
    );
    let _ = writeln!(
        o,
        "{:>7} {:>8} {:>11} {:>11} {:>22} {:>10} {:>10} {:>6}",
        "t [s]",
        "RMS",
        "umax/umean",
        "exact",
        "first bin u (exact)",
        "v_rms wall",
        "v_rms core",
        ""
    );
    for p in &r.profiles {
        let _ = writeln!(
            o,
            "{:>7.3} {:>7.2}% {:>11.4} {:>11.4} {:>8.4} at {:.2} mm ({:.4}) {:>10.4} {:>10.4} {:>6}",
            p.t,
            100.0 * p.rms_rel,
            p.peak_over_mean,
            p.peak_over_mean_exact,
            p.first_u,
            1e3 * p.first_y,
            p.first_u_exact,
            p.v_rms_wall,
            p.v_rms_core,
            verdict(p.checked, p.passed)
        );
    }
    let _ = writeln!(
        o,
        "largest checked wall-force error {:.1} %: {}",
        100.0 * r.wall_force_worst,
        if r.passed { "passed" } else { "FAILED" }
    );
    o
}

/// The index of the value of `t` (increasing) nearest `target`, if within 1 ms of it.
fn nearest(t: &[f64], target: f64) -> Option<usize> {
    crate::analysis::row_near(t, target, 1e-3 + 1e-9)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ramp() -> StartupFlow {
        StartupFlow {
            height: 0.09,
            nu: 4e-6,
            g: Schedule::Table(vec![[0.0, 0.8], [3.0, 9.8]]),
            modes: 20_000,
        }
    }

    /// A direct solve of u_t = g + ν u_yy by Crank–Nicolson on a fine grid: the series
    /// solution's bulk mean and wall gradient agree with it.
    #[test]
    fn series_matches_a_direct_1d_solve() {
        let f = ramp();
        // Half the channel (symmetric), cells of 5 µm, a no-slip wall at y = 0 and a
        // symmetry plane at y = H/2.
        let m = 9000;
        let dy = 0.5 * f.height / m as f64;
        let dt = 2.5e-4;
        let r = f.nu * dt / (dy * dy);
        // Unknowns u_1..u_m at y = i dy (u_0 = 0); u_{m+1} = u_{m−1} (symmetry).
        let mut u = vec![0.0; m + 1];
        let mut t = 0.0;
        let (mut sub, mut diag, mut sup, mut rhs) = (
            vec![0.0; m + 1],
            vec![0.0; m + 1],
            vec![0.0; m + 1],
            vec![0.0; m + 1],
        );
        let mut checked = 0;
        for target in [0.1, 0.3, 0.75, 1.5] {
            while t < target - 1e-12 {
                let gm = 0.5 * (f.g.at(t) + f.g.at(t + dt));
                for i in 1..=m {
                    let um = u[i - 1];
                    let up = if i == m { u[m - 1] } else { u[i + 1] };
                    rhs[i] = u[i] + 0.5 * r * (um - 2.0 * u[i] + up) + dt * gm;
                    sub[i] = -0.5 * r;
                    diag[i] = 1.0 + r;
                    sup[i] = -0.5 * r;
                }
                sub[m] = -r;
                // Thomas algorithm on rows 1..=m (u_0 = 0 drops out).
                for i in 2..=m {
                    let w = sub[i] / diag[i - 1];
                    diag[i] -= w * sup[i - 1];
                    rhs[i] -= w * rhs[i - 1];
                }
                u[m] = rhs[m] / diag[m];
                for i in (1..m).rev() {
                    u[i] = (rhs[i] - sup[i] * u[i + 1]) / diag[i];
                }
                t += dt;
            }
            // Trapezoidal mean over the half channel; one-sided second-order wall gradient.
            let mean = (u[1..m].iter().sum::<f64>() + 0.5 * u[m]) / m as f64;
            let grad = (-3.0 * u[0] + 4.0 * u[1] - u[2]) / (2.0 * dy);
            let s = f.at(t);
            let (em, eg) = (s.mean(), s.wall_gradient());
            // Reached: at most 1.3e-7 (mean) and 1.6e-5 (gradient, at t = 0.1 s) relative,
            // the grid's error; tolerances 1e-6 and 5e-5. A 0.1 % error in ν moves the
            // gradient by 5e-4 (it goes as 1/√ν) and fails.
            assert!((mean - em).abs() / em < 1e-6, "t {t}: mean {mean} vs {em}");
            assert!(
                (grad - eg).abs() / eg < 5e-5,
                "t {t}: gradient {grad} vs {eg}"
            );
            assert!(s.u(0.0).abs() < 1e-9 * em, "no slip");
            checked += 1;
        }
        assert_eq!(checked, 4);
    }

    /// Before the Stokes layers meet, the core is a plug u = ∫g dt and each wall sees the
    /// half-space problem, whose exact solution for constant g is u = g t (1 − 4 i²erfc(η)),
    /// η = y/(2√(νt)), with the wall gradient ∂u/∂y = 2 g √(t/(πν)).
    #[test]
    fn early_times_follow_the_half_space_solution() {
        let f = StartupFlow {
            g: Schedule::Constant(2.0),
            ..ramp()
        };
        for t in [0.05, 0.2, 0.5] {
            let s = f.at(t);
            let exact = 2.0 * 2.0 * (t / (PI * f.nu)).sqrt();
            let rel = (s.wall_gradient() - exact).abs() / exact;
            // Reached ≤ 2.3e-8 (the other wall, 90 mm away, is felt at e^{−(H/2√(νt))²});
            // tolerance 1e-6. Without the tail of the omitted modes the error is 1e-4.
            assert!(
                rel < 1e-6,
                "t {t}: {} vs {exact} ({rel:e})",
                s.wall_gradient()
            );
            // The plug: u(H/2) = g t.
            assert!((s.u(0.045) - 2.0 * t).abs() < 1e-6, "plug at t {t}");
        }
    }
}
