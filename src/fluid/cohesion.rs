//! Interparticle force, Eq. (13), after Tartakovsky & Meakin (2005):
//!
//! F^I_ab = s_ab (m_a+m_b)/2 · cos(1.5π r_ab/(kh)) · r_ab/|r_ab|  for r_ab ≤ kh, else 0,
//!
//! repulsive for r < kh/3, attractive for kh/3 < r < kh. It enters Eq. (12) as F^I_ab/m_a.
//! s_ab = 5 m/s² and k = 2 in the paper. Which partners it acts between is a case choice
//! (`cohesion.with_walls`): by default fluid–fluid and fluid–wall pairs, so that wall particles
//! continue the fluid lattice and a fluid particle next to a wall feels the same balanced
//! neighbourhood as one in the bulk (the force is then zero at rest on the lattice).
//! With `cohesion.with_fibers` the fiber particles are partners too (fluid–fiber and
//! fiber–fiber pairs); by default they are not.
//!
//! cos(1.5π s), s = r/(kh) ≤ 1, is evaluated branch-free by a polynomial, so that the
//! vectorised pair loops ([`crate::fluid::batch`]) can run it lane by lane: with t = πs/2 ∈
//! [0, π/2], cos t by a degree-7 polynomial in u = t² (Chebyshev fit on [0, π²/4], evaluated in
//! Estrin's form) and cos 3t = cos t (4 cos² t − 3). The absolute error is below 5e-14 (tested);
//! a table lookup, the earlier form, cost a gather of four coefficients per pair and stopped
//! vectorisation.

use super::term::{Pair, PairTerm, Side, Slot};
use crate::boundary::mirror::MirrorWalls;

/// cos t ≈ Σ C_k u^k, u = t² ∈ [0, π²/4] (the Chebyshev interpolant of degree 7 in u, in
/// monomial form; error of cos 3t from it ≈ 2e-14).
const COS_POLY: [f64; 8] = [
    0.9999999999999978,
    -0.49999999999988765,
    0.041666666665752965,
    -0.0013888888859885274,
    2.4801582743212075e-05,
    -2.7556928357152094e-07,
    2.085811962999527e-09,
    -1.1005743363110966e-11,
];

/// Eq. (13) for one strength s_ab [m/s²] and range kh [m].
#[derive(Debug, Clone)]
pub struct Cohesion {
    /// s_ab [m/s²].
    pub strength: f64,
    /// kh [m].
    pub range: f64,
    /// π/(2 kh) [1/m]: t = πs/2 = r · this.
    half_pi_over_range: f64,
}

impl Cohesion {
    /// Eq. (13) with strength `s` [m/s²] and range `kh` [m] (> 0).
    pub fn new(strength: f64, range: f64) -> Self {
        assert!(range > 0.0, "cohesion range must be positive");
        Self {
            strength,
            range,
            half_pi_over_range: 0.5 * std::f64::consts::PI / range,
        }
    }

    /// cos(1.5π r/(kh)) for r ≤ kh, 0 beyond.
    #[inline(always)]
    pub fn shape(&self, r: f64) -> f64 {
        let t = r * self.half_pi_over_range;
        let u = t * t;
        let u2 = u * u;
        let k = &COS_POLY;
        let lo = (k[0] + k[1] * u) + u2 * (k[2] + k[3] * u);
        let hi = (k[4] + k[5] * u) + u2 * (k[6] + k[7] * u);
        let c = lo + (u2 * u2) * hi;
        let cos3 = c * (4.0 * c * c - 3.0);
        if r <= self.range {
            cos3
        } else {
            0.0
        }
    }

    /// Force scalar on a due to b: F^I_ab = `coef · r_ab` [N per m of depth] with
    /// coef = s (m_a+m_b)/2 · cos(1.5π r/(kh)) / r; takes m_a + m_b, r and 1/r.
    #[inline(always)]
    pub fn force_coef(&self, mass_sum: f64, r: f64, inv_r: f64) -> f64 {
        self.strength * 0.5 * mass_sum * self.shape(r) * inv_r
    }
}

impl PairTerm for Cohesion {
    const SLOT: Slot = Slot::Interparticle;

    /// F^I_ab scaled by the pair's factor (the product of its sides').
    #[inline(always)]
    fn force(&self, p: &Pair, a: &Side, b: &Side) -> [f64; 2] {
        let c = self.force_coef(a.mass + b.mass, p.r, p.inv_r) * (a.cohesion * b.cohesion);
        [c * p.dx, c * p.dy]
    }

    /// An image carries the walls' factor ([`MirrorWalls::cohesion`]: 1 with
    /// `cohesion.with_walls`, else 0).
    #[inline(always)]
    fn image(&self, img: &mut Side, _d: f64, walls: &MirrorWalls) {
        img.cohesion = walls.cohesion;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use std::f64::consts::PI;

    #[test]
    fn polynomial_matches_cos() {
        let kh = 2e-3;
        let c = Cohesion::new(5.0, kh);
        let mut worst: f64 = 0.0;
        for i in 0..=100_000 {
            let r = i as f64 / 100_000.0 * kh;
            let exact = (1.5 * PI * r / kh).cos();
            worst = worst.max((c.shape(r) - exact).abs());
        }
        assert!(worst < 5e-14, "max error {worst}");
        // Repulsive below kh/3, attractive between kh/3 and kh.
        assert!(c.shape(0.3 * kh) > 0.0 && c.shape(0.34 * kh) < 0.0);
    }

    fn side(mass: f64, cohesion: f64) -> Side {
        Side {
            mass,
            inv_rho: 1e-3,
            p_over_rho2: 0.0,
            visc_vx: 0.0,
            visc_vy: 0.0,
            cohesion,
        }
    }

    /// Eq. (13)'s size and sign between two particles of different masses and factors, off
    /// the axes: F^I_ab = s (m_a+m_b)/2 · cos(1.5π r/(kh)) · r_ab/r times the product of the
    /// factors (reached 2.6e-14 of the size, the polynomial's cos; tolerance 1e-13), repulsive at r = 0.2 kh, attractive
    /// at 0.5 kh, b feeling the opposite; a factor 0 on either side switches the pair off.
    #[test]
    fn force_has_its_size_sign_and_the_sides_factors() {
        let (s, kh) = (5.0, 4e-3);
        let c = Cohesion::new(s, kh);
        let k = crate::kernel::CubicSpline::new(2e-3);
        let (a, b) = (side(1.0e-3, 1.0), side(3.0e-3, 0.5));
        for frac in [0.2, 0.5, 0.9] {
            let r = frac * kh;
            let (dx, dy) = (r * 0.6, r * 0.8);
            let pair = Pair::new(&k, 4e-8, &a, &b, dx, dy, dx * dx + dy * dy);
            let f = c.force(&pair, &a, &b);
            let size = s * 0.5 * (1.0e-3 + 3.0e-3) * (1.5 * PI * frac).cos() * 0.5;
            let want = [size * 0.6, size * 0.8];
            for q in 0..2 {
                assert!(
                    (f[q] - want[q]).abs() <= 1e-13 * size.abs(),
                    "r = {frac} kh: {f:?} against {want:?}"
                );
            }
            // Along r_ab (away from b) below kh/3, towards b above.
            assert_eq!(f[0] > 0.0, frac < 1.0 / 3.0, "r = {frac} kh: {f:?}");
            let back = Pair::new(&k, 4e-8, &b, &a, -dx, -dy, dx * dx + dy * dy);
            let g = c.force(&back, &b, &a);
            assert!((f[0] + g[0]).abs() <= 1e-18 && (f[1] + g[1]).abs() <= 1e-18);
            assert_eq!(c.force(&pair, &a, &side(3.0e-3, 0.0)), [0.0, 0.0]);
            assert_eq!(c.force(&pair, &side(1.0e-3, 0.0), &b), [0.0, 0.0]);
        }
    }

    /// A mirror image carries the walls' factor, whatever its fluid particle's.
    #[test]
    fn image_carries_the_walls_factor() {
        let c = Cohesion::new(5.0, 4e-3);
        for walls_factor in [0.0, 1.0] {
            let walls = MirrorWalls {
                height: 0.09,
                g_y: 0.0,
                cohesion: walls_factor,
                curvature: 0.0,
            };
            let mut img = side(1e-3, 1.0);
            c.image(&mut img, 1e-3, &walls);
            assert_eq!(img.cohesion, walls_factor);
        }
    }

    #[test]
    fn zero_beyond_range() {
        let c = Cohesion::new(5.0, 1e-3);
        assert!(c.shape(1e-3).abs() < 1e-12);
        assert_eq!(c.shape(1.2e-3), 0.0);
        assert_eq!(c.shape(1.999e-3), 0.0);
    }
}
