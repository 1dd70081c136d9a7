//! The laminar viscous term of Eq. (12), Morris et al. (1997):
//!
//! du_a/dt ⊃ Σ_b m_b (μ_a + μ_b) (r_ab · ∇_a W_ab) / (ρ_a ρ_b (r_ab² + 0.01h²)) u_ab
//!
//! With ∇_a W_ab = f r_ab it is a scalar times u_ab, antisymmetric in (a, b) after
//! multiplying by m_a. μ_a = μ_b = μ for every particle.
//!
//! At a mirror wall (no slip) the image of fluid particle b moves at −v_b; with
//! `walls.image_velocity = "balance"` its streamwise velocity is further lowered by (f/ν) d²
//! (d its particle's distance from the wall, [`MirrorWalls::curvature`]), the curvature of the
//! exact profile at a wall under a body force.

use super::term::{Pair, PairTerm, Side, Slot};
use crate::boundary::mirror::MirrorWalls;

/// The viscous term of Eq. (12) for one dynamic viscosity.
#[derive(Debug, Clone, Copy)]
pub struct Viscous {
    /// μ_a + μ_b = 2μ [Pa s].
    mu_sum: f64,
}

impl Viscous {
    /// The term for dynamic viscosity `mu` [Pa s].
    pub fn new(mu: f64) -> Self {
        Self { mu_sum: 2.0 * mu }
    }
}

/// Viscous-term scalar: the acceleration of a due to b is `coef · u_ab` [m/s²], with
/// `mu_sum` = μ_a + μ_b, `inv_rho_ab` = 1/(ρ_a ρ_b) and `inv_reg` = 1/(r² + 0.01h²) (times m_a
/// when `mb` is m_a m_b).
#[inline(always)]
pub fn viscous_coef(mb: f64, mu_sum: f64, inv_rho_ab: f64, r2: f64, inv_reg: f64, f: f64) -> f64 {
    mb * mu_sum * f * r2 * inv_rho_ab * inv_reg
}

impl PairTerm for Viscous {
    const SLOT: Slot = Slot::Viscous;

    #[inline(always)]
    fn force(&self, p: &Pair, a: &Side, b: &Side) -> [f64; 2] {
        let c = viscous_coef(
            p.mm,
            self.mu_sum,
            a.inv_rho * b.inv_rho,
            p.r2,
            p.inv_reg,
            p.f,
        );
        [c * (a.visc_vx - b.visc_vx), c * (a.visc_vy - b.visc_vy)]
    }

    /// No slip: −v_b, less (f/ν) d² along the wall (`d` = wall_y − y_b).
    #[inline(always)]
    fn image(&self, img: &mut Side, d: f64, walls: &MirrorWalls) {
        img.visc_vx = -img.visc_vx - walls.curvature * d * d;
        img.visc_vy = -img.visc_vy;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernel::CubicSpline;

    fn side(vx: f64) -> Side {
        Side {
            mass: 1e-3,
            inv_rho: 1e-3,
            p_over_rho2: 0.0,
            visc_vx: vx,
            visc_vy: 0.0,
            cohesion: 1.0,
        }
    }

    /// Eq. (12)'s viscous term between two particles, a above b: its size written out, along
    /// x and along y (either component's u_ab read as a sum fails it).
    #[test]
    fn viscosity_slows_the_faster_particle_by_morris_size() {
        let h = 1e-3;
        let k = CubicSpline::new(h);
        // u_ab = 1 m/s along x, b moving too (u_a + u_b would be 1.5).
        let (a, b) = (side(1.25), side(0.25));
        let (dx, dy) = (0.0, 1e-3);
        let p = Pair::new(&k, 0.01 * h * h, &a, &b, dx, dy, dx * dx + dy * dy);
        let mu = 1e-3;
        let f = Viscous::new(mu).force(&p, &a, &b);
        // m_a m_b 2μ r |dW/dr| / (ρ² (r² + 0.01h²)) u_ab, against u_ab (a is slowed).
        let size = 1e-6 * 2.0 * mu * 1e-3 * (-k.dw_dr(1e-3)) * 1e-6 / (1.01e-6);
        assert!(
            f[0] < 0.0 && (f[0] + size).abs() < 1e-12 * size,
            "{f:?} {size}"
        );
        assert_eq!(f[1], 0.0);
        // Along y, b moving too: against u_ab = 0.75 m/s, not u_a + u_b (1.25).
        let (mut a, mut b) = (side(0.0), side(0.0));
        a.visc_vy = 1.0;
        b.visc_vy = 0.25;
        let f = Viscous::new(mu).force(&p, &a, &b);
        assert!(
            f[0] == 0.0 && (f[1] + 0.75 * size).abs() < 1e-12 * size,
            "{f:?} {size}"
        );
    }

    #[test]
    fn the_image_moves_against_its_particle() {
        let mut walls = MirrorWalls {
            height: 0.09,
            g_y: 0.0,
            cohesion: 1.0,
            curvature: 0.0,
        };
        let mut img = side(1.5);
        img.visc_vy = 0.2;
        Viscous::new(1e-3).image(&mut img, 1e-3, &walls);
        assert_eq!((img.visc_vx, img.visc_vy), (-1.5, -0.2));
        walls.curvature = 1e6;
        let mut img = side(1.5);
        Viscous::new(1e-3).image(&mut img, 1e-3, &walls);
        assert!((img.visc_vx - (-1.5 - 1.0)).abs() < 1e-12);
    }
}
