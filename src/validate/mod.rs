//! Validation against analytic references. `fibersph validate poiseuille` runs the Morris et al.
//! (1997) transient Poiseuille flow and compares the binned velocity profile with the series
//! solution (docs/method.md §3(c)):
//!
//! u(y,t) = F y(L−y)/(2ν) − Σ_{n≥0} 4FL²/(νπ³(2n+1)³) sin((2n+1)πy/L) exp(−(2n+1)²π²νt/L²).
//!
//! [`channel`]: the paper's channel started from rest against the exact start-up solution
//! (`fibersph validate channel`); [`added_mass`]: the force on a rigid plate across it in
//! the first milliseconds against its potential-flow added mass (`fibersph validate
//! added-mass`); [`timestep`]: the time-step study.

pub mod added_mass;
pub mod channel;
pub mod resolution;
pub mod timestep;

use crate::case::Case;
use crate::particles::Kind;
use crate::sim::Simulation;
use crate::Divergence;
use std::f64::consts::PI;

/// The transient Poiseuille solution between walls at y = 0 and y = `l` [m], body force `f`
/// [m/s²], kinematic viscosity `nu` [m²/s], at time `t` [s] (∞ for the steady profile).
pub fn poiseuille_u(y: f64, t: f64, f: f64, nu: f64, l: f64) -> f64 {
    let steady = f * y * (l - y) / (2.0 * nu);
    if t.is_infinite() {
        return steady;
    }
    let mut sum = 0.0;
    for n in 0..200 {
        let k = (2 * n + 1) as f64;
        let decay = (-k * k * PI * PI * nu * t / (l * l)).exp();
        let term = 4.0 * f * l * l / (nu * PI.powi(3) * k.powi(3)) * (k * PI * y / l).sin() * decay;
        sum += term;
        if decay < 1e-18 {
            break;
        }
    }
    steady - sum
}

/// One comparison time.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ProfileCheck {
    /// Requested time [s] (∞ = steady state, compared at the end of the run).
    pub t_target: f64,
    /// Time of the compared state [s].
    pub t: f64,
    /// L2 error of the binned profile over the steady centreline velocity [-].
    pub l2_rel: f64,
    /// The tolerance it is held to [-].
    pub tolerance: f64,
}

/// The table `fibersph validate poiseuille` prints: each check's times, error, tolerance and
/// verdict, then "passed" or "FAILED".
pub fn poiseuille_table(checks: &[ProfileCheck]) -> String {
    let mut s = String::from(
        "Poiseuille flow (Morris 1997), L2 error of the binned u_x(y) / (F L^2 / 8 nu)\n",
    );
    s += &format!(
        "{:>12} {:>12} {:>10} {:>10} {:>8}\n",
        "t target [s]", "t [s]", "L2 / V0", "tolerance", "result"
    );
    for c in checks {
        let tt = if c.t_target.is_infinite() {
            "steady".to_string()
        } else {
            format!("{:.4}", c.t_target)
        };
        s += &format!(
            "{:>12} {:>12.5} {:>10.4} {:>10} {:>8}\n",
            tt,
            c.t,
            c.l2_rel,
            c.tolerance,
            if c.passed() { "pass" } else { "FAIL" }
        );
    }
    let ok = checks.iter().all(|c| c.passed());
    s += if ok { "passed\n" } else { "FAILED\n" };
    s
}

impl ProfileCheck {
    pub fn passed(&self) -> bool {
        self.l2_rel < self.tolerance
    }
}

/// L2 error (over bins) of the binned SPH u_x against the bin-averaged exact solution at the
/// same particles, divided by the steady centreline velocity FL²/(8ν).
pub fn profile_error(sim: &Simulation, bins: usize, t_exact: f64) -> f64 {
    let case = sim.case();
    profile_error_for(
        sim,
        bins,
        t_exact,
        case.fluid.viscosity / case.fluid.density,
    )
}

/// [`profile_error`] against the solution for kinematic viscosity `nu` [m²/s].
pub fn profile_error_for(sim: &Simulation, bins: usize, t_exact: f64, nu: f64) -> f64 {
    let case = sim.case();
    let l = case.domain.height;
    let f = case.body_force.g_x.at(sim.time());
    let v0 = f * l * l / (8.0 * nu);
    let mut sph = vec![0.0; bins];
    let mut exact = vec![0.0; bins];
    let mut cnt = vec![0usize; bins];
    let p = &sim.particles;
    for i in 0..p.len() {
        if p.kind[i] != Kind::Fluid {
            continue;
        }
        let b = crate::sim::profile_bin(p.y[i], l, bins);
        sph[b] += p.vx[i];
        exact[b] += poiseuille_u(p.y[i], t_exact, f, nu, l);
        cnt[b] += 1;
    }
    let (mut e2, mut used) = (0.0, 0usize);
    for b in 0..bins {
        if cnt[b] > 0 {
            let d = (sph[b] - exact[b]) / cnt[b] as f64;
            e2 += d * d;
            used += 1;
        }
    }
    (e2 / used.max(1) as f64).sqrt() / v0
}

/// The Poiseuille checks of the built-in `poiseuille` case (Morris et al. 1997, L = 1 mm):
/// (time [s], tolerance on the L2 error over FL²/(8ν)), ∞ = the steady profile at the end.
/// Reached: 0.0002 / 0.0002 / 0.0008 / 0.0018 / 0.0028; the tolerances are about three times
/// that, so that a 3 % error in the viscosity fails (it gives 0.0007 / 0.0019 / 0.0075 /
/// 0.0158 / 0.0240 against the nominal solution).
pub const POISEUILLE_CHECKS: [(f64, f64); 5] = [
    (0.0225, 0.001),
    (0.045, 0.001),
    (0.1125, 0.0025),
    (0.225, 0.005),
    (f64::INFINITY, 0.008),
];

/// Runs a Poiseuille case (walls, constant g_x) to its end and checks the profile at each
/// `(time [s], tolerance)` of `checks` (time ∞ = steady state at the end; tolerance as a
/// fraction of FL²/(8ν)). `progress(t)` is called after every step.
pub fn poiseuille(
    case: &Case,
    checks: &[(f64, f64)],
    progress: &mut dyn FnMut(f64),
) -> Result<Vec<ProfileCheck>, Divergence> {
    let bins = if case.output.profile_bins > 0 {
        case.output.profile_bins as usize
    } else {
        case.fluid_lattice().1
    };
    let mut sim = Simulation::new(case);
    let mut out = Vec::new();
    let mut pending: Vec<(f64, f64)> = checks.iter().copied().filter(|c| c.0.is_finite()).collect();
    pending.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut next = 0;
    while sim.time() + 0.5 * sim.dt() < case.time.t_end {
        sim.step()?;
        progress(sim.time());
        while next < pending.len() && sim.time() >= pending[next].0 - 1e-6 * sim.dt() {
            out.push(ProfileCheck {
                t_target: pending[next].0,
                t: sim.time(),
                l2_rel: profile_error(&sim, bins, sim.time()),
                tolerance: pending[next].1,
            });
            next += 1;
        }
    }
    for &(_, tolerance) in checks.iter().filter(|c| c.0.is_infinite()) {
        out.push(ProfileCheck {
            t_target: f64::INFINITY,
            t: sim.time(),
            l2_rel: profile_error(&sim, bins, f64::INFINITY),
            tolerance,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn series_matches_reference_table() {
        // docs/method.md §3(c): L = 1 mm, ν = 1e-6, F = 1e-4.
        let (f, nu, l) = (1e-4, 1e-6, 1e-3);
        let table = [
            (0.0225, 2.024e-6, 2.233e-6),
            (0.045, 3.518e-6, 4.235e-6),
            (0.1125, 6.370e-6, 8.250e-6),
            (0.225, 8.385e-6, 1.110e-5),
            (f64::INFINITY, 9.375e-6, 1.250e-5),
        ];
        for (t, q, c) in table {
            let uq = poiseuille_u(l / 4.0, t, f, nu, l);
            let uc = poiseuille_u(l / 2.0, t, f, nu, l);
            assert!((uq - q).abs() < 2e-9, "t = {t}: u(L/4) = {uq}, table {q}");
            assert!((uc - c).abs() < 2e-9, "t = {t}: u(L/2) = {uc}, table {c}");
        }
        assert!(poiseuille_u(0.3e-3, 0.0, f, nu, l).abs() < 1e-10);
    }
}

/// The large-deflection elastica of a cantilever clamped at s = 0 with a dead load P normal to
/// its undeformed axis at the tip, α = PL²/EI (Bisshopp & Drucker 1945; docs/method.md §3(d)):
/// shooting on θ'' = −α cos θ, θ(0) = 0, θ'(1) = 0, in s/L. Returns (v/L, Δ/L, θ_tip): tip
/// deflection normal to the axis, tip shortening 1 − x_tip/L, tip rotation [rad].
pub fn elastica(alpha: f64) -> (f64, f64, f64) {
    // Integrate (θ, θ', x, y) from s = 0 to 1 with RK4 for a guess of θ'(0).
    let shoot = |k0: f64| {
        let n = 2000;
        let ds = 1.0 / n as f64;
        let f = |s: [f64; 4]| [s[1], -alpha * s[0].cos(), s[0].cos(), s[0].sin()];
        let mut s = [0.0, k0, 0.0, 0.0];
        for _ in 0..n {
            let k1 = f(s);
            let add = |s: [f64; 4], k: [f64; 4], h: f64| {
                [
                    s[0] + h * k[0],
                    s[1] + h * k[1],
                    s[2] + h * k[2],
                    s[3] + h * k[3],
                ]
            };
            let k2 = f(add(s, k1, 0.5 * ds));
            let k3 = f(add(s, k2, 0.5 * ds));
            let k4 = f(add(s, k3, ds));
            for i in 0..4 {
                s[i] += ds / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
        }
        s
    };
    // θ'(0) lies in [0, α] (the moment at the clamp is at most PL); bisect on θ'(1) = 0.
    let (mut lo, mut hi) = (0.0, alpha);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if shoot(mid)[1] > 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    let s = shoot(0.5 * (lo + hi));
    (s[3], 1.0 - s[2], s[0])
}

#[cfg(test)]
mod elastica_tests {
    #[test]
    fn elastica_matches_reference_table() {
        // docs/method.md §3(d): (α, v/L, Δ/L, θ_tip).
        let table = [
            (0.1, 0.03330, 0.00067, 0.04995),
            (0.5, 0.16214, 0.01592, 0.24453),
            (1.0, 0.30172, 0.05643, 0.46135),
            (1.5, 0.41098, 0.10794, 0.63954),
            (2.0, 0.49346, 0.16064, 0.78175),
        ];
        for (a, v, d, t) in table {
            let (v2, d2, t2) = super::elastica(a);
            assert!((v2 - v).abs() < 2e-5, "α = {a}: v/L {v2} vs {v}");
            assert!((d2 - d).abs() < 2e-5, "α = {a}: Δ/L {d2} vs {d}");
            assert!((t2 - t).abs() < 2e-5, "α = {a}: θ {t2} vs {t}");
        }
    }
}
