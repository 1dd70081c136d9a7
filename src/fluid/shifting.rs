//! Particle shifting: after every step each fluid particle is moved down the gradient of the
//! particle concentration, ∇C_a = Σ_b V_b ∇_a W_ab (V_b = m_b/ρ_b), which is zero on a regular
//! lattice and points towards the crowded side of a disordered neighbourhood, so the particles
//! keep a near-regular arrangement under shear instead of the disorder that h = dx otherwise
//! lets grow. Two strengths, both options (0 = off, the paper's scheme), which add:
//!
//! * δr_a = −A h |u_a| Δt ∇C_a (case key `fluid.shifting` = A): Lind, Xu, Stansby & Rogers
//!   2012 (J. Comput. Phys. 231, 1499) in the velocity-scaled form of Skillen, Lind, Stansby &
//!   Rogers 2013 (Comput. Methods Appl. Mech. Engrg. 265, 163); A = 2 there.
//! * δr_a = −2 p_b Δt²/ρ_a ∇C_a (case key `fluid.background_pressure` = p_b [Pa]): the
//!   background-pressure part of the transport velocity of Adami, Hu & Adams 2013 (J. Comput.
//!   Phys. 241, 292), ũ_a − u_a = −(Δt p_b/m_a) Σ_b (V_a² + V_b²) ∇_a W_ab, over one step and
//!   in its equal-volume form (V_a = V_b: Σ_b (V_a² + V_b²) ∇_a W_ab = 2 V_a ∇C_a). With p_b =
//!   ρ0 c² (their value) and Δt at the acoustic limit it is ≈ −0.125 h² ∇C per step, some 20–500
//!   times the Skillen shift at the paper's speeds, and it does not vanish where the flow is
//!   slow. The momentum equation is not changed (the extra stress ρu(ũ − u) of Adami et al.
//!   is left out).
//!
//! The step is capped at 0.05 h per step. The sum runs over every neighbour (fluid, fiber and
//! wall particles, so a fluid particle is not pushed into a fiber or a wall) and, at mirror
//! walls, over the mirror images, which makes a particle's neighbourhood complete at the wall.
//! Only fluid particles move. Their density is corrected to the new position to first order,
//! ρ += δr·∇ρ (the SPH gradient Σ_b V_b (ρ_b − ρ_a) ∇_a W_ab), and their velocity by the
//! Skillen part of the shift only, u += δr_A·∇u, as in Lind et al.: corrected by the whole
//! shift of the background pressure, the start-up channel's profile overshoots at the edge of
//! the wall layer and the run diverges (docs/fluid-fidelity.md).

use super::rates::wall_y;
use super::FluidModel;
use crate::boundary::mirror::image_y;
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
/// period in x [m]. With `velocity` false the velocity gradient is left at zero (it is used
/// only by the Skillen part of the shift), and the pass does half the work. Only the
/// particles the shift moves (`weight` above zero, [`shift_weights`]) are summed: a pair of
/// two particles it does not move is skipped and their entries are left partial. The entries
/// of the particles it moves are the same to the bit as those of a pass over every pair.
pub fn gradients(
    m: &FluidModel,
    pairs: &PairBands,
    p: &Particles,
    length: f64,
    weight: &[f64],
    velocity: bool,
    out: &mut Vec<Gradients>,
) {
    if velocity {
        gradients_first::<8>(m, pairs, p, length, weight, out)
    } else {
        gradients_first::<4>(m, pairs, p, length, weight, out)
    }
}

/// The factor on the shift of every particle into `out`: the wall band's
/// ([`WallBand::factor`]) and, with a fiber clearance `clearance` > 0 [m]
/// (`fluid.shifting_fiber_clearance`), the larger of that and the bulk's, 0 within
/// `clearance` of the nearest fiber particle and rising linearly to 1 over the next 2h
/// ([`clearance_factor`]). Only fluid particles are shifted; the others get 0. `length` is
/// the period in x [m]; `fiber` is scratch for the fiber particles' positions (kept between
/// calls, so that a step allocates nothing).
pub fn shift_weights(
    band: WallBand,
    clearance: f64,
    p: &Particles,
    length: f64,
    fiber: &mut Vec<(f64, f64)>,
    out: &mut Vec<f64>,
) {
    use crate::particles::Kind;
    use rayon::prelude::*;
    out.resize(p.len(), 0.0);
    // The fiber particles and the box around them (x relative to the first one, across the
    // period) beyond which no fluid particle is within reach.
    let reach = clearance + 2.0 * band.h;
    fiber.clear();
    if clearance > 0.0 {
        fiber.extend(
            (0..p.len())
                .filter(|&i| p.kind[i] == Kind::Fiber)
                .map(|i| (p.x[i], p.y[i])),
        );
    }
    let fiber = &fiber[..];
    let x0 = fiber.first().map_or(0.0, |f| f.0);
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for &(x, y) in fiber {
        let rx = min_image(x - x0, length);
        lo = [lo[0].min(rx), lo[1].min(y)];
        hi = [hi[0].max(rx), hi[1].max(y)];
    }
    let (x, y, kind) = (&p.x, &p.y, &p.kind);
    out.par_iter_mut()
        .enumerate()
        .with_min_len(4096)
        .for_each(|(i, w)| {
            if kind[i] != Kind::Fluid {
                *w = 0.0;
                return;
            }
            let wall = band.factor(y[i]);
            if clearance <= 0.0 {
                *w = wall;
                return;
            }
            let rx = min_image(x[i] - x0, length);
            let outside = rx < lo[0] - reach
                || rx > hi[0] + reach
                || y[i] < lo[1] - reach
                || y[i] > hi[1] + reach;
            let bulk = if outside {
                1.0
            } else {
                let d2 = fiber
                    .iter()
                    .map(|&(fx, fy)| {
                        let dx = min_image(x[i] - fx, length);
                        let dy = y[i] - fy;
                        dx * dx + dy * dy
                    })
                    .fold(f64::INFINITY, f64::min);
                clearance_factor(clearance, band.h, d2.sqrt())
            };
            *w = wall.max(bulk);
        });
}

/// The bulk's factor on the shift at distance `d` [m] from the nearest fiber particle for a
/// clearance `clearance` [m] and smoothing length `h` [m]: 0 within the clearance, rising
/// linearly to 1 over the next 2h.
#[inline]
pub fn clearance_factor(clearance: f64, h: f64, d: f64) -> f64 {
    ((d - clearance) / (2.0 * h)).clamp(0.0, 1.0)
}

/// The layers next to the walls y = 0 and y = `height` where the shift acts
/// (`fluid.shifting_band`): `width` [m] (0 = everywhere) and the smoothing length `h` [m] of
/// the fall-off.
#[derive(Debug, Clone, Copy)]
pub struct WallBand {
    pub width: f64,
    pub h: f64,
    pub height: f64,
}

impl WallBand {
    /// The factor on the shift of a particle at height `y` ([`band_factor`] at its distance
    /// from the nearer wall).
    #[inline]
    pub fn factor(self, y: f64) -> f64 {
        band_factor(self.width, self.h, y.min(self.height - y))
    }

    /// Whether the shift moves a particle at height `y` (its factor is above zero).
    #[inline]
    pub fn holds(self, y: f64) -> bool {
        self.factor(y) > 0.0
    }
}

/// [`gradients`] for the first `N` entries of [`Gradients`] (4: ∇C and ∇ρ; 8: all), the
/// rest left at zero.
fn gradients_first<const N: usize>(
    m: &FluidModel,
    pairs: &PairBands,
    p: &Particles,
    length: f64,
    weight: &[f64],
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
            let a_within = weight[a] > 0.0;
            for &e in band.partners(a) {
                let b = (e & INDEX) as usize;
                if !a_within && weight[b] <= 0.0 {
                    continue;
                }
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
                for k in 2..N {
                    rb[k] += tb[k];
                }
                for k in 0..N {
                    acc[k] += ta[k];
                }
            }
            if let (true, Some(walls)) = (a_within, &m.mirror) {
                for &e in band.images(a) {
                    let b = (e & INDEX) as usize;
                    let dx = min_image(x[a] - x[b], length);
                    let dy = y[a] - image_y(wall_y(e, walls), y[b]);
                    let r = (dx * dx + dy * dy).sqrt();
                    if r >= support || r == 0.0 {
                        continue;
                    }
                    let f = m.kernel.dw_dr(r) / r;
                    let (dr, du, dv) = (rho[b] - rho[a], -vx[b] - vx[a], -vy[b] - vy[a]);
                    let t = terms(volume(b), f * dx, f * dy, dr, du, dv);
                    for k in 0..N {
                        acc[k] += t[k];
                    }
                }
            }
            let ra = &mut w[a];
            for k in 0..N {
                ra[k] += acc[k];
            }
        }
    });
}

/// The shift δr_a [m] of a fluid particle with speed `speed` [m/s] and density `rho`
/// [kg/m³] over a step `dt` [s], for the Skillen coefficient `a`, the background pressure
/// `pb` [Pa] and the smoothing length `h` [m], from its concentration gradient `grad` [1/m];
/// with the part of it that is the Skillen shift (the fraction of δr by which the velocity
/// is corrected), in [0, 1].
#[inline]
pub fn shift(
    a: f64,
    pb: f64,
    h: f64,
    speed: f64,
    rho: f64,
    dt: f64,
    grad: [f64; 2],
) -> ([f64; 2], f64) {
    let ks = a * h * speed * dt;
    let kt = 2.0 * pb * dt * dt / rho;
    let k = ks + kt;
    if k <= 0.0 {
        return ([0.0, 0.0], 0.0);
    }
    let (sx, sy) = (-k * grad[0], -k * grad[1]);
    let len = sx.hypot(sy);
    let cap = MAX_STEP_OVER_H * h;
    let s = if len > cap {
        [sx * cap / len, sy * cap / len]
    } else {
        [sx, sy]
    };
    (s, ks / k)
}

/// The factor on the shift of a particle at distance `d` [m] from the nearer wall for a band
/// of width `band` [m] (`fluid.shifting_band`; 0 = everywhere) and smoothing length `h` [m]:
/// 1 within the band, falling linearly to 0 over the next 2h.
#[inline]
pub fn band_factor(band: f64, h: f64, d: f64) -> f64 {
    if band <= 0.0 {
        1.0
    } else {
        (1.0 - (d - band) / (2.0 * h)).clamp(0.0, 1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_band_holds_the_shift_next_to_the_walls() {
        let h = 1e-3;
        assert_eq!(band_factor(0.0, h, 0.04), 1.0);
        assert_eq!(band_factor(5e-3, h, 1e-3), 1.0);
        assert_eq!(band_factor(5e-3, h, 5e-3), 1.0);
        assert!((band_factor(5e-3, h, 6e-3) - 0.5).abs() < 1e-12);
        assert_eq!(band_factor(5e-3, h, 7e-3), 0.0);
        assert_eq!(band_factor(5e-3, h, 0.04), 0.0);
    }

    #[test]
    fn the_fiber_clearance_keeps_the_shift_out_of_a_fibers_neighbourhood() {
        use crate::particles::{Kind, Particles};
        let h = 1e-3;
        assert_eq!(clearance_factor(5e-3, h, 4e-3), 0.0);
        assert_eq!(clearance_factor(5e-3, h, 5e-3), 0.0);
        assert!((clearance_factor(5e-3, h, 6e-3) - 0.5).abs() < 1e-12);
        assert_eq!(clearance_factor(5e-3, h, 7e-3), 1.0);
        // A fiber particle at (0.099, 0.045) in a 0.1 m period and fluid around it, across
        // the period too; a band of 2 mm at the walls (height 0.09 m).
        let mut p = Particles::default();
        p.push(Kind::Fiber, 0.099, 0.045, 1e-3, 1000.0, 1.0);
        for (x, y) in [
            (0.099, 0.0475),
            (0.001, 0.045),
            (0.003, 0.045),
            (0.099, 0.06),
            (0.05, 0.001),
            (0.05, 0.045),
        ] {
            p.push(Kind::Fluid, x, y, 1e-3, 1000.0, 1.0);
        }
        let band = WallBand {
            width: 2e-3,
            h,
            height: 0.09,
        };
        let (mut w, mut scratch) = (Vec::new(), Vec::new());
        shift_weights(band, 3e-3, &p, 0.1, &mut scratch, &mut w);
        // The fiber itself, 2.5 mm from it, 2 mm from it across the period: nothing; 4 mm
        // across the period: half; far off, in the band and in the bulk: full.
        let want = [0.0, 0.0, 0.0, 0.5, 1.0, 1.0, 1.0];
        for (i, (got, want)) in w.iter().zip(want).enumerate() {
            assert!(
                (got - want).abs() < 1e-9,
                "particle {i}: {got} against {want}"
            );
        }
        // Without a clearance, the band alone.
        shift_weights(band, 0.0, &p, 0.1, &mut scratch, &mut w);
        assert_eq!(w, vec![0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0]);
    }

    #[test]
    fn shift_points_down_the_gradient_and_is_capped() {
        let (h, rho) = (1e-3, 1000.0);
        let (s, fa) = shift(2.0, 0.0, h, 1.0, rho, 1e-6, [100.0, -50.0]);
        assert!((s[0] + 2.0 * h * 1e-6 * 100.0).abs() < 1e-18);
        assert!((s[1] - 2.0 * h * 1e-6 * 50.0).abs() < 1e-18);
        assert_eq!(fa, 1.0);
        let (big, _) = shift(2.0, 0.0, h, 10.0, rho, 1e-3, [1e4, 0.0]);
        assert!((big[0] + MAX_STEP_OVER_H * h).abs() < 1e-15 && big[1] == 0.0);
        assert_eq!(
            shift(2.0, 0.0, h, 0.0, rho, 1e-6, [1e4, 1e4]),
            ([0.0, 0.0], 0.0)
        );
    }

    #[test]
    fn background_pressure_shift_is_the_transport_correction_over_a_step() {
        // p_b = ρ0 c² = 1e7 Pa, Δt = 2.5e-6 s: δr = −2 p_b Δt²/ρ ∇C = −1.25e-7 m² · ∇C, and
        // at rest (|u| = 0) only this part acts; the Skillen part adds to it.
        let (h, rho, dt) = (1e-3, 1000.0, 2.5e-6);
        let (s, fa) = shift(0.0, 1e7, h, 0.0, rho, dt, [100.0, -40.0]);
        assert!(
            (s[0] + 1.25e-5).abs() < 1e-18 && (s[1] - 5e-6).abs() < 1e-18,
            "{s:?}"
        );
        assert_eq!(fa, 0.0);
        let (both, fa) = shift(2.0, 1e7, h, 1.0, rho, dt, [100.0, 0.0]);
        let ks = 2.0 * h * 1.0 * dt;
        assert!((both[0] + (ks + 1.25e-7) * 100.0).abs() < 1e-18);
        assert!((fa - ks / (ks + 1.25e-7)).abs() < 1e-15);
    }
}
