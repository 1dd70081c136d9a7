//! Density diffusion (δ-SPH, Molteni & Colagrossi 2009, Comput. Phys. Commun. 180, 861): a
//! term added to the continuity equation (9) that removes the grid-scale density (and so
//! pressure) noise of weakly compressible SPH,
//!
//! dρ_a/dt += δ h c Σ_b ψ_ab · ∇_a W_ab V_b,   ψ_ab = 2 (ρ_b − ρ_a) r_ba / |r_ab|²,  V_b = m_b/ρ_b.
//!
//! With ∇_a W_ab = (dW/dr) r_ab / r, ψ_ab · ∇_a W_ab = 2 (ρ_b − ρ_a) (−(dW/dr)/r): a
//! diffusion of density with the coefficient δ h c (δ = 0.1 is the usual choice; 0, the
//! paper's scheme, switches it off; case key `fluid.density_diffusion`). The pair quantity q_ab
//! = 2δhc (ρ_b − ρ_a)(−(dW/dr)/r) is antisymmetric, so a gains V_b q_ab and b gains −V_a q_ab,
//! and Σ V_a dρ_a/dt (the total volume change, to first order the mass) is unchanged pair by
//! pair. Without gravity along the walls' normal (the paper's channel has none) the
//! Molteni–Colagrossi form needs no hydrostatic correction. A mirror image carries the density
//! of its fluid particle (no flux through a wall).
//!
//! On the paper's channel at dx = 1 mm, h = dx, c = 100 m/s the coefficient is δhc = 0.01 m²/s:
//! grid-scale noise decays in ≈ 10 µs, while the explicit step stays far below the diffusive
//! limit ≈ 0.1 h²/(δhc) = 1e-5 s (the acoustic step is 2.5e-6 s).

/// The pair coefficient 2δhc [m³/s] of δ-SPH for δ (`delta`, dimensionless), smoothing length
/// `h` [m] and sound speed `c` [m/s].
pub fn coefficient(delta: f64, h: f64, c: f64) -> f64 {
    2.0 * delta * h * c
}

/// q_ab [kg/(m³ s) per unit volume of the partner]: `coef` = 2δhc, the densities of a and b,
/// `f` = (dW/dr)/r at the pair's distance. a gains V_b q, b gains −V_a q.
#[inline(always)]
pub fn pair(coef: f64, rho_a: f64, rho_b: f64, f: f64) -> f64 {
    coef * (rho_b - rho_a) * (-f)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernel::CubicSpline;

    /// On a lattice, a density bump diffuses: the denser particle loses, its neighbours gain,
    /// and the volume-weighted sum of the rates is zero.
    #[test]
    fn smooths_and_conserves() {
        let h = 1e-3;
        let k = CubicSpline::new(h);
        let coef = coefficient(0.1, h, 100.0);
        let rho = |i: i32, j: i32| if i == 0 && j == 0 { 1001.0 } else { 1000.0 };
        let m = 1e-3;
        let mut rates = std::collections::HashMap::new();
        for i in -3..=3 {
            for j in -3..=3 {
                rates.insert((i, j), 0.0);
            }
        }
        for i in -3i32..=3 {
            for j in -3i32..=3 {
                for di in -2i32..=2 {
                    for dj in -2i32..=2 {
                        let (p, q) = (i + di, j + dj);
                        if (di, dj) == (0, 0) || p.abs() > 3 || q.abs() > 3 {
                            continue;
                        }
                        let r = ((di * di + dj * dj) as f64).sqrt() * h;
                        let f = k.dw_dr(r) / r;
                        let qab = pair(coef, rho(i, j), rho(p, q), f);
                        *rates.get_mut(&(i, j)).unwrap() += m / rho(p, q) * qab;
                    }
                }
            }
        }
        assert!(rates[&(0, 0)] < 0.0, "the bump loses density");
        assert!(
            rates[&(1, 0)] > 0.0 && rates[&(1, 1)] > 0.0,
            "its neighbours gain"
        );
        assert_eq!(rates[&(3, 3)], 0.0, "beyond the support nothing changes");
        let volume: f64 = rates.iter().map(|(&(i, j), d)| m / rho(i, j) * d).sum();
        // The bump's rate is ≈ 3e5 kg/(m³ s); the sum cancels to rounding.
        assert!(volume.abs() < 1e-12 * rates[&(0, 0)].abs() * m, "{volume}");
        // The size: the bump's rate is δhc times the SPH Laplacian of ρ, ≈ −δhc·Δρ·Σ(2|W'|/r)V.
        let lap: f64 = [(1.0, 4.0), (2f64.sqrt(), 4.0)]
            .iter()
            .map(|&(s, n)| n * 2.0 * (-k.dw_dr(s * h)) / (s * h) * h * h)
            .sum();
        let expect = -0.5 * coef * 1.0 * lap;
        assert!(
            (rates[&(0, 0)] - expect).abs() < 1e-9 * expect.abs(),
            "{} vs {expect}",
            rates[&(0, 0)]
        );
    }
}
