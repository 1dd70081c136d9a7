//! The added mass of a plate across the channel (`fibersph validate added-mass`): a reference
//! for the fluid's force on a fiber, the one quantity the start-up channel cannot check.
//!
//! A rigid plate of length L stands across the middle of a channel of height H (walls at
//! y = 0 and H, periodic in x with period L_x, area A = L_x H) filled with fluid at rest, and
//! the body force g(t) starts the fluid. While the fluid has moved a small fraction of L the
//! flow is the potential flow u = U(t) ∇Φ, Φ = x + φ, with ∂Φ/∂n = 0 on the walls and on the
//! plate, U the mean velocity (momentum / ρA). Its kinetic energy is ½ ρ U² (A + J) with
//! J = ∫|∇φ|² dA; the body force does the work ρ g U A and the fixed plate none, so
//! U' = g A/(A + J). The fluid's momentum ρ U A changes by ρ g A minus the force F on the
//! plate, so
//!
//!   F = ρ J dU/dt:  the plate's added mass is m_a = ρ J [kg per m of depth].
//!
//! J is the extra length of channel that the plate's blockage is worth, times H. By the
//! symmetry about y = H/2 it is twice that of a half channel of width H/2 with a barrier of
//! height L/2 across it, whose conformal map (the Schwarz–Christoffel map of the half
//! channel with the barrier onto the plain strip) gives
//!
//!   J = −(2H²/π) ln cos(π L / (2H)),
//!
//! which tends to π L²/4 (the unbounded plate, Lamb's added mass ρ π L²/4) as L/H → 0 and
//! grows without bound as the plate closes the channel. A test checks it against a direct
//! finite-volume solve of the Laplace problem.
//!
//! The vortices that the plate's edges shed add a force of order ρ U² L, which is small while
//! the fluid has moved little (at the paper's g ≈ 0.8 m/s², 10 ms in: U = 8 mm/s, a
//! displacement of 0.04 mm, and ρ U² L ≈ 0.002 N/m against ρ J U' ≈ 0.7 N/m for L = 3.3 cm);
//! the viscous skin friction on a plate across the flow is smaller still. The comparison runs
//! over a window after the start-up's acoustic transient (the pressure field crosses H in
//! H/c ≈ 1 ms) and well before that. The porous layer (which damps u_y) is not in the theory:
//! the case must switch it off.

use crate::analysis::{AnalysisError, Table};
use crate::case::{Case, Constraint};
use serde::Serialize;
use std::f64::consts::PI;
use std::path::Path;

/// J [m²] of a plate of length `length` across the middle of a channel of height `height`
/// [m] (the added mass is ρ J per m of depth); infinite when the plate closes the channel.
pub fn added_area(length: f64, height: f64) -> f64 {
    let c = (PI * length / (2.0 * height)).cos();
    if c <= 0.0 {
        return f64::INFINITY;
    }
    -(2.0 * height * height / PI) * c.ln()
}

/// The plate length [m] whose [`added_area`] is `j` [m²] in a channel of height `height`:
/// the length of plate that a measured force corresponds to.
pub fn length_of(j: f64, height: f64) -> f64 {
    let c = (-PI * j / (2.0 * height * height)).exp();
    2.0 * height / PI * c.acos()
}

/// The window of the comparison [s]: after the acoustic start-up, before the edge vortices
/// count (see the module notes).
pub const WINDOW: (f64, f64) = (2e-3, 10e-3);

/// The result of [`compare`].
#[derive(Debug, Clone, Serialize)]
pub struct AddedMassReport {
    /// Particle spacing [m].
    pub dx: f64,
    /// Plate length, channel height and length [m].
    pub length: f64,
    pub height: f64,
    pub channel_length: f64,
    /// The comparison window [s].
    pub window: (f64, f64),
    /// The fluid's mean acceleration over the window, from u_mean [m/s²].
    pub du_dt: f64,
    /// What the inviscid theory makes of the body force: g A/(A + J), mean over the window
    /// [m/s²] (the walls' friction lowers the measured one a little).
    pub du_dt_inviscid: f64,
    /// J [m²] and the added mass ρ J [kg/m].
    pub added_area: f64,
    pub added_mass: f64,
    /// The mean drag over the window [N/m]: the SPH run's and ρ J dU/dt.
    pub drag_sph: f64,
    pub drag_reference: f64,
    /// The unbounded plate's reference ρ (π L²/4) dU/dt [N/m], for scale.
    pub drag_unbounded: f64,
    /// (SPH − reference) / reference [-].
    pub rel_error: f64,
    /// The plate length whose added mass the SPH drag is [m], and its excess over L in dx.
    pub effective_length: f64,
    pub excess_over_dx: f64,
    /// Allowed |rel_error| [-].
    pub tolerance: f64,
    pub passed: bool,
}

/// Why a case is not the one the theory is for, if it is not: one rigid fiber across the
/// middle of the channel (angle 90°, centre at H/2), mirror or particle walls, no porous layer.
pub fn unsuitable(case: &Case) -> Option<String> {
    let [f] = case.fiber.as_slice() else {
        return Some(format!(
            "the added-mass reference is for exactly one fiber (the case has {})",
            case.fiber.len()
        ));
    };
    if f.constraint != Constraint::Rigid {
        return Some("the fiber must be held rigid (fiber.0.constraint = \"rigid\")".into());
    }
    if (f.angle - 90.0).abs() > 1e-9 {
        return Some(format!(
            "the plate must stand across the flow (fiber.0.angle = 90, not {})",
            f.angle
        ));
    }
    let h = case.domain.height;
    if (f.center[1] - 0.5 * h).abs() > 1e-9 * h {
        return Some(format!(
            "the plate must sit on the midline (fiber.0.center y = {} m, not {})",
            0.5 * h,
            f.center[1]
        ));
    }
    if case.porous.enabled {
        return Some(
            "the theory has no porous layer: switch it off (porous.enabled = false)".into(),
        );
    }
    if !case.fluid.enabled {
        return Some("the case has no fluid (fluid.enabled = false)".into());
    }
    None
}

/// Compares the run in `dir` (its `case.toml` and `series.csv`) with the added-mass force
/// over `window` [s], held to `tolerance` (relative).
pub fn compare(
    dir: &Path,
    window: (f64, f64),
    tolerance: f64,
) -> Result<AddedMassReport, AnalysisError> {
    let case = crate::analysis::run_case_of(dir)?;
    if let Some(why) = unsuitable(&case) {
        return Err(AnalysisError::Read(dir.join("case.toml"), why));
    }
    let series = Table::read(&dir.join("series.csv"))?;
    let (t, u, drag) = (
        series.col("t")?,
        series.col("u_mean")?,
        series.col("drag_x")?,
    );
    let (ta, tb) = window;
    let err = |what: String| AnalysisError::Read(series.path.clone(), what);
    // The rows nearest the window's ends (within half a row spacing); rows are means over
    // (t[i−1], t[i]], so the window's drag is the mean of rows ia+1 ..= ib.
    let near = |target: f64| {
        let i = crate::analysis::nearest(t.len(), |k| t[k], target)?;
        let spacing = if i > 0 {
            t[i] - t[i - 1]
        } else {
            t.get(1)? - t[0]
        };
        ((t[i] - target).abs() <= 0.5 * spacing + 1e-12).then_some(i)
    };
    let (Some(ia), Some(ib)) = (near(ta), near(tb)) else {
        return Err(err(format!(
            "the series does not cover the window {ta}–{tb} s (rows from {} to {} s)",
            t.first().copied().unwrap_or(0.0),
            t.last().copied().unwrap_or(0.0)
        )));
    };
    if ib < ia + 2 {
        return Err(err(format!(
            "fewer than two rows in the window {ta}–{tb} s: output.sample_every too coarse"
        )));
    }
    let (t0, t1) = (t[ia], t[ib]);
    let du_dt = (u[ib] - u[ia]) / (t1 - t0);
    let drag_sph = drag[ia + 1..=ib].iter().sum::<f64>() / (ib - ia) as f64;
    let (l, h, lx) = (case.fiber[0].length, case.domain.height, case.domain.length);
    let j = added_area(l, h);
    let rho = case.fluid.density;
    let g = &case.body_force.g_x;
    let g_mean = (g.integral(t1) - g.integral(t0)) / (t1 - t0);
    let a = lx * h;
    let drag_reference = rho * j * du_dt;
    let effective_length = length_of(drag_sph / (rho * du_dt), h);
    let rel_error = (drag_sph - drag_reference) / drag_reference;
    Ok(AddedMassReport {
        dx: case.domain.dx,
        length: l,
        height: h,
        channel_length: lx,
        window: (t0, t1),
        du_dt,
        du_dt_inviscid: g_mean * a / (a + j),
        added_area: j,
        added_mass: rho * j,
        drag_sph,
        drag_reference,
        drag_unbounded: rho * PI * l * l / 4.0 * du_dt,
        rel_error,
        effective_length,
        excess_over_dx: (effective_length - l) / case.domain.dx,
        tolerance,
        passed: rel_error.abs() <= tolerance,
    })
}

/// The report as text.
pub fn table(r: &AddedMassReport) -> String {
    format!(
        "Added mass of a rigid plate across the channel (L = {l} m, H = {h} m, dx = {dx} m)\n\
         \x20 window                      {t0:.4} – {t1:.4} s\n\
         \x20 dU/dt, SPH (u_mean)         {a:.4} m/s^2   (inviscid g A/(A+J): {ai:.4})\n\
         \x20 J = -(2H^2/pi) ln cos(pi L/2H) {j:.4e} m^2  (unbounded pi L^2/4: {ju:.4e})\n\
         \x20 drag, SPH                   {fs:.4} N/m\n\
         \x20 drag, rho J dU/dt           {fr:.4} N/m   (unbounded plate: {fu:.4})\n\
         \x20 SPH / reference - 1         {e:+.2} %   (tolerance {tol:.1} %)\n\
         \x20 plate length of the SPH drag {le:.5} m = L {ex:+.2} dx\n\
         {res}\n",
        l = r.length,
        h = r.height,
        dx = r.dx,
        t0 = r.window.0,
        t1 = r.window.1,
        a = r.du_dt,
        ai = r.du_dt_inviscid,
        j = r.added_area,
        ju = PI * r.length * r.length / 4.0,
        fs = r.drag_sph,
        fr = r.drag_reference,
        fu = r.drag_unbounded,
        e = 100.0 * r.rel_error,
        tol = 100.0 * r.tolerance,
        le = r.effective_length,
        ex = r.excess_over_dx,
        res = if r.passed { "passed" } else { "FAILED" },
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// J by a finite-volume solve: the potential Φ in the channel −X < x < X, 0 < y < H,
    /// Φ = 0 at x = −X and 2X at x = X, ∂Φ/∂n = 0 on the walls and on both faces of the plate
    /// (the cell faces on x = 0 within |y − H/2| < L/2 closed), cells of side `d`; from the
    /// flux Q through the channel J = H ΔL with ΔL = 2X (H/Q − 1), the plate's extra length.
    /// Conjugate gradients on the (symmetric, positive definite) five-point system.
    fn j_direct(length: f64, height: f64, d: f64) -> f64 {
        let x_half = 2.0 * height;
        let (nx, ny) = (
            (2.0 * x_half / d).round() as usize,
            (height / d).round() as usize,
        );
        let closed = |j: usize| ((j as f64 + 0.5) * d - 0.5 * height).abs() < 0.5 * length;
        let mid = nx / 2;
        let id = |i: usize, j: usize| i * ny + j;
        // y = A x, with the Dirichlet ends as half cells (coefficient 2).
        let apply = |x: &[f64], y: &mut [f64]| {
            for i in 0..nx {
                for j in 0..ny {
                    let p = id(i, j);
                    let mut s = 0.0;
                    let mut link = |q: usize| s += x[p] - x[q];
                    if i + 1 < nx && !(i + 1 == mid && closed(j)) {
                        link(id(i + 1, j));
                    }
                    if i > 0 && !(i == mid && closed(j)) {
                        link(id(i - 1, j));
                    }
                    if j + 1 < ny {
                        link(id(i, j + 1));
                    }
                    if j > 0 {
                        link(id(i, j - 1));
                    }
                    if i == 0 || i + 1 == nx {
                        s += 2.0 * x[p];
                    }
                    y[p] = s;
                }
            }
        };
        let n = nx * ny;
        let mut b = vec![0.0; n];
        for j in 0..ny {
            b[id(nx - 1, j)] = 2.0 * 2.0 * x_half;
        }
        let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
        let mut x = vec![0.0; n];
        let mut r = b.clone();
        let mut p = r.clone();
        let mut ap = vec![0.0; n];
        let mut rr = dot(&r, &r);
        let stop = 1e-24 * dot(&b, &b);
        for _ in 0..20 * n {
            if rr < stop {
                break;
            }
            apply(&p, &mut ap);
            let alpha = rr / dot(&p, &ap);
            for k in 0..n {
                x[k] += alpha * p[k];
                r[k] -= alpha * ap[k];
            }
            let rr_new = dot(&r, &r);
            for k in 0..n {
                p[k] = r[k] + rr_new / rr * p[k];
            }
            rr = rr_new;
        }
        assert!(rr < stop, "CG did not converge");
        // The flux out through x = X (per unit gradient and cell face: 2 (2X − Φ)/d · d).
        let q: f64 = (0..ny)
            .map(|j| 2.0 * (2.0 * x_half - x[id(nx - 1, j)]))
            .sum();
        height * 2.0 * x_half * (height / q - 1.0)
    }

    #[test]
    fn the_closed_form_matches_a_direct_laplace_solve() {
        // The edge singularity makes the error first order in d: extrapolate from two grids.
        let h = 0.09;
        for length in [0.02, 0.036] {
            let coarse = j_direct(length, h, h / 90.0);
            let fine = j_direct(length, h, h / 180.0);
            let extrapolated = 2.0 * fine - coarse;
            let exact = added_area(length, h);
            let rel = (extrapolated - exact) / exact;
            assert!(
                rel.abs() < 2e-3,
                "L = {length}: direct {coarse:.5e} / {fine:.5e} → {extrapolated:.5e}, closed form \
                 {exact:.5e} ({:+.3} %)",
                100.0 * rel
            );
            // And the grid error is first order towards the closed form: halving d halves it.
            let halving = (coarse - exact) / (fine - exact);
            assert!(
                (1.7..2.3).contains(&halving),
                "L = {length}: error ratio {halving}"
            );
        }
    }

    #[test]
    fn limits_and_inverse() {
        let h = 0.09;
        // A short plate: Lamb's unbounded added area π L²/4, to O((L/H)²).
        let l = 1e-3;
        let j = added_area(l, h);
        assert!((j / (PI * l * l / 4.0) - 1.0).abs() < 1e-3, "{j}");
        // Blockage raises it: 6 % at L/H = 0.37.
        assert!(added_area(0.033, h) > 1.05 * PI * 0.033f64.powi(2) / 4.0);
        assert_eq!(added_area(h, h), f64::INFINITY);
        for l in [0.005, 0.02, 0.033, 0.08] {
            assert!((length_of(added_area(l, h), h) - l).abs() < 1e-12, "{l}");
        }
    }
}
