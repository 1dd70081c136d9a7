//! Particle shifting (Lind, Xu, Stansby & Rogers 2012, J. Comput. Phys. 231, 1499; in the
//! velocity-scaled form of Skillen, Lind, Stansby & Rogers 2013, Comput. Methods Appl. Mech.
//! Engrg. 265, 163): after every step each fluid particle is moved down the gradient of the
//! particle concentration,
//!
//! δr_a = −A h |u_a| Δt ∇C_a,   ∇C_a = Σ_b V_b ∇_a W_ab,   V_b = m_b/ρ_b,
//!
//! which is zero on a regular lattice and points towards the crowded side of a disordered
//! neighbourhood, so the particles keep a near-regular arrangement under shear instead of
//! the disorder that h = dx otherwise lets grow (case key `fluid.shifting` = A; 0 = off, the
//! paper's scheme; A = 2 in Skillen et al.). The step is capped at 0.05 h per step. The sum
//! runs over every neighbour (fluid, fiber and wall particles, so a fluid particle is not
//! pushed into a fiber or a wall) and, at mirror walls, over the mirror images, which makes a
//! particle's neighbourhood complete at the wall. Only fluid particles move, and their density
//! and velocity are corrected to the new position to first order, as in Lind et al.:
//! ρ += δr·∇ρ, u += δr·∇u (the SPH gradients Σ_b V_b (φ_b − φ_a) ∇_a W_ab).

use super::rates::wall_y;
use super::FluidModel;
use crate::neighbors::min_image;
use crate::neighbors::pairs::{Band, PairBands, Window, INDEX};
use crate::particles::Particles;

/// The largest shift per step, as a fraction of h.
pub const MAX_STEP_OVER_H: f64 = 0.05;

/// The gradients the shifting needs, per particle: ∇C [1/m], ∇ρ [kg/m⁴] and ∇u (∂u/∂x, ∂u/∂y,
/// ∂v/∂x, ∂v/∂y) [1/s].
pub type Gradients = [f64; 8];

/// ∇C_a = Σ_b V_b ∇_a W_ab, ∇ρ_a = Σ_b V_b (ρ_b − ρ_a) ∇_a W_ab and ∇u_a = Σ_b V_b (u_b − u_a)
/// ⊗ ∇_a W_ab of every particle into `out` (over the pair list, with the mirror images of the
/// walls: an image has its particle's density and the no-slip velocity −u); `length` is the
/// period in x [m].
pub fn gradients(
    m: &FluidModel,
    pairs: &PairBands,
    p: &Particles,
    length: f64,
    out: &mut Vec<Gradients>,
) {
    out.clear();
    out.resize(p.len(), [0.0; 8]);
    let mut none = vec![(); pairs.len()];
    let (x, y, rho, vx, vy) = (&p.x, &p.y, &p.rho, &p.vx, &p.vy);
    let volume = |i: usize| p.mass[i] * p.inv_rho[i];
    let support = m.kernel.support();
    // The pair's terms for a (with the partner's volume) from ∇_a W = (gx, gy) and the
    // differences partner − a of ρ, u, v.
    let terms = |v: f64, gx: f64, gy: f64, dr: f64, du: f64, dv: f64| -> Gradients {
        [
            v * gx,
            v * gy,
            v * dr * gx,
            v * dr * gy,
            v * du * gx,
            v * du * gy,
            v * dv * gx,
            v * dv * gy,
        ]
    };
    pairs.sweep(out, &mut none, |band: &Band, w: &mut Window<Gradients>| {
        for a in band.start..band.end {
            let mut acc = [0.0; 8];
            let va = volume(a);
            for &e in band.partners(a) {
                let b = (e & INDEX) as usize;
                let dx = min_image(x[a] - x[b], length);
                let dy = y[a] - y[b];
                let r = (dx * dx + dy * dy).sqrt();
                if r >= support || r == 0.0 {
                    continue;
                }
                // ∇_a W_ab = f r_ab; ∇_b W_ba = −f r_ab; the differences change sign too,
                // so b's difference terms have a's sign and its ∇C term the opposite.
                let f = m.kernel.dw_dr(r) / r;
                let (gx, gy) = (f * dx, f * dy);
                let (dr, du, dv) = (rho[b] - rho[a], vx[b] - vx[a], vy[b] - vy[a]);
                let ta = terms(volume(b), gx, gy, dr, du, dv);
                let tb = terms(va, gx, gy, dr, du, dv);
                let rb = &mut w[b];
                rb[0] -= tb[0];
                rb[1] -= tb[1];
                for k in 2..8 {
                    rb[k] += tb[k];
                }
                for k in 0..8 {
                    acc[k] += ta[k];
                }
            }
            if let Some(walls) = &m.mirror {
                for &e in band.images(a) {
                    let b = (e & INDEX) as usize;
                    let dx = min_image(x[a] - x[b], length);
                    let dy = y[a] - (2.0 * wall_y(e, walls) - y[b]);
                    let r = (dx * dx + dy * dy).sqrt();
                    if r >= support || r == 0.0 {
                        continue;
                    }
                    let f = m.kernel.dw_dr(r) / r;
                    let (dr, du, dv) = (rho[b] - rho[a], -vx[b] - vx[a], -vy[b] - vy[a]);
                    let t = terms(volume(b), f * dx, f * dy, dr, du, dv);
                    for k in 0..8 {
                        acc[k] += t[k];
                    }
                }
            }
            let ra = &mut w[a];
            for k in 0..8 {
                ra[k] += acc[k];
            }
        }
    });
}

/// The shift δr_a [m] of a fluid particle with speed `speed` [m/s] over a step `dt` [s], for
/// coefficient `a` and smoothing length `h` [m], from its concentration gradient `grad`.
#[inline]
pub fn shift(a: f64, h: f64, speed: f64, dt: f64, grad: [f64; 2]) -> [f64; 2] {
    let k = a * h * speed * dt;
    let (sx, sy) = (-k * grad[0], -k * grad[1]);
    let len = sx.hypot(sy);
    let cap = MAX_STEP_OVER_H * h;
    if len > cap {
        [sx * cap / len, sy * cap / len]
    } else {
        [sx, sy]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shift_points_down_the_gradient_and_is_capped() {
        let h = 1e-3;
        let s = shift(2.0, h, 1.0, 1e-6, [100.0, -50.0]);
        assert!((s[0] + 2.0 * h * 1e-6 * 100.0).abs() < 1e-18);
        assert!((s[1] - 2.0 * h * 1e-6 * 50.0).abs() < 1e-18);
        let big = shift(2.0, h, 10.0, 1e-3, [1e4, 0.0]);
        assert!((big[0] + MAX_STEP_OVER_H * h).abs() < 1e-15 && big[1] == 0.0);
        assert_eq!(shift(2.0, h, 0.0, 1e-6, [1e4, 1e4]), [0.0, 0.0]);
    }
}
