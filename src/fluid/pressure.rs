//! The pressure term of Eq. (12), in its symmetric form:
//!
//! du_a/dt ⊃ − Σ_b m_b (P_a/ρ_a² + P_b/ρ_b²) ∇_a W_ab
//!
//! (the "·" before ∇W in the paper's Eq. (10) is a typo for a plain product). With ∇_a W_ab =
//! f r_ab it is a scalar times r_ab, antisymmetric in (a, b) after multiplying by m_a.
//!
//! At a mirror wall the image of fluid particle b carries b's pressure corrected for the
//! hydrostatic difference across the wall (g_y ≠ 0): p(y') = p_b + ρ_b g_y (y' − y_b).

use super::term::{Pair, PairTerm, Side, Slot};
use crate::boundary::mirror::MirrorWalls;

/// The pressure term of Eq. (12).
#[derive(Debug, Clone, Copy, Default)]
pub struct Pressure;

/// Pressure-term scalar: the acceleration of a due to b is `coef · r_ab` [m/s²], with
/// P_a/ρ_a² and P_b/ρ_b² precomputed per particle (times m_a when `mb` is m_a m_b).
#[inline(always)]
pub fn pressure_coef(mb: f64, pa_over_rho2: f64, pb_over_rho2: f64, f: f64) -> f64 {
    -mb * (pa_over_rho2 + pb_over_rho2) * f
}

impl PairTerm for Pressure {
    const SLOT: Slot = Slot::Pressure;

    #[inline(always)]
    fn force(&self, p: &Pair, a: &Side, b: &Side) -> [f64; 2] {
        let c = pressure_coef(p.mm, a.p_over_rho2, b.p_over_rho2, p.f);
        [c * p.dx, c * p.dy]
    }

    /// p'/ρ_b² = p_b/ρ_b² + 2 g_y d/ρ_b at the image, `d` = wall_y − y_b (the image is 2d
    /// from b).
    #[inline(always)]
    fn image(&self, img: &mut Side, d: f64, walls: &MirrorWalls) {
        img.p_over_rho2 += 2.0 * walls.g_y * d * img.inv_rho;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernel::CubicSpline;

    fn side(p: f64) -> Side {
        Side {
            mass: 1e-3,
            inv_rho: 1e-3,
            p_over_rho2: p * 1e-6,
            visc_vx: 0.0,
            visc_vy: 0.0,
            cohesion: 1.0,
        }
    }

    #[test]
    fn pressure_pushes_the_pair_apart_and_conserves_momentum() {
        let k = CubicSpline::new(1e-3);
        let (a, b) = (side(100.0), side(300.0));
        let (dx, dy) = (0.8e-3, 0.3e-3);
        let p = Pair::new(&k, 1e-8, &a, &b, dx, dy, dx * dx + dy * dy);
        let fa = Pressure.force(&p, &a, &b);
        // Along r_ab = r_a − r_b, away from b, of size m_a m_b (P_a/ρ² + P_b/ρ²) |∇W|.
        let size = 1e-6 * (400.0 * 1e-6) * (-k.dw_dr(p.r));
        assert!((fa[0] - size * dx / p.r).abs() < 1e-12 * size);
        assert!((fa[1] - size * dy / p.r).abs() < 1e-12 * size);
        let pb = Pair::new(&k, 1e-8, &b, &a, -dx, -dy, dx * dx + dy * dy);
        let fb = Pressure.force(&pb, &b, &a);
        assert_eq!([fa[0] + fb[0], fa[1] + fb[1]], [0.0, 0.0]);
    }

    #[test]
    fn the_image_adds_the_hydrostatic_difference() {
        let walls = MirrorWalls {
            height: 0.09,
            g_y: -9.81,
            cohesion: 1.0,
            curvature: 0.0,
        };
        let mut img = side(100.0);
        Pressure.image(&mut img, -2e-3, &walls);
        // The image 4 mm below b, under g_y = −9.81: ρ g 4 mm ≈ 39.2 Pa more.
        let p_img = img.p_over_rho2 * 1e6;
        assert!(
            (p_img - (100.0 + 1e3 * 9.81 * 4e-3)).abs() < 1e-9,
            "{p_img}"
        );
    }
}
