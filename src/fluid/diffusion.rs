//! Density diffusion (δ-SPH, Molteni & Colagrossi 2009, Comput. Phys. Commun. 180, 861): a
//! term added to the continuity equation (9) that removes the grid-scale density (and so
//! pressure) noise of weakly compressible SPH,
//!
//! dρ_a/dt += δ h c Σ_b ψ_ab · ∇_a W_ab V_b,   ψ_ab = 2 (ρ_b − ρ_a) r_ba / |r_ab|²,  V_b = m_b/ρ_b.
//!
//! With ∇_a W_ab = (dW/dr) r_ab / r, ψ_ab · ∇_a W_ab = 2 (ρ_b − ρ_a) (−(dW/dr)/r): a
//! diffusion of density with the coefficient δ h c (δ = 0.1 is the usual choice and the
//! default; 0, the paper's scheme, switches it off; case key `fluid.density_diffusion`). The pair quantity q_ab
//! = 2δhc (ρ_b − ρ_a)(−(dW/dr)/r) is antisymmetric, so a gains V_b q_ab and b gains −V_a q_ab,
//! and Σ V_a dρ_a/dt (the total volume change, to first order the mass) is unchanged pair by
//! pair. Without gravity along the walls' normal (the paper's channel has none) the
//! Molteni–Colagrossi form needs no hydrostatic correction. A mirror image carries the density
//! of its fluid particle (no flux through a wall).
//!
//! **Next to a fiber** the term acts between fluid particles only, as DualSPHysics does next
//! to its dynamic boundary particles: a pair with a fiber (or wall) particle in it gets no
//! flux. A fiber particle's density is not its own (by default it is the fluid's around it,
//! [`crate::fiber::pressure`], averaged over both faces of a fiber one particle thick, and
//! overwritten every step), so a flux to it would take mass out of the fluid on one face and
//! put mass into the fluid on the other that no particle pays for: the fluid's mass would not
//! be conserved. (Measured on the 3.3 cm case at dx = 2 mm, the flux kept or not: u_mean and
//! the fiber's impulse within 0.2 % to 1.5 s, inside the run-to-run spread;
//! docs/fluid-fidelity.md, "δ-SPH next to the fiber".)
//!
//! On the paper's channel at dx = 1 mm, h = dx, c = 100 m/s the coefficient is δhc = 0.01 m²/s:
//! grid-scale noise decays in ≈ 10 µs, while the explicit step stays far below the diffusive
//! limit ≈ 0.1 h²/(δhc) = 1e-5 s (the acoustic step is 2.5e-6 s).

use super::density_term::{DensityPair, DensitySide, DensityTerm, Weight};

/// δ-SPH's term: v_ab = q_ab between fluid particles ([`pair`]), zero for a pair with a fiber
/// or wall particle in it; a gains V_b v_ab, b gains −V_a v_ab. A mirror image carries the
/// density (and the volume) of its fluid particle: no flux through a wall.
#[derive(Debug, Clone, Copy)]
pub struct Diffusion {
    /// 2δhc [m³/s] ([`coefficient`]).
    pub coef: f64,
}

impl Diffusion {
    /// The term with pair coefficient `coef` = 2δhc [m³/s].
    pub fn new(coef: f64) -> Self {
        Diffusion { coef }
    }
}

impl DensityTerm for Diffusion {
    const WEIGHT: Weight = Weight::Volume;
    const ANTISYMMETRIC: bool = true;

    #[inline(always)]
    fn value(&self, p: &DensityPair, a: &DensitySide, b: &DensitySide, fluid_pair: bool) -> f64 {
        // Between fluid particles only: see "Next to a fiber" above.
        (fluid_pair as u8 as f64) * pair(self.coef, a.rho, b.rho, p.f)
    }
}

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
    /// Fluid at rest and uniform density round one particle 3 % dense: as a fluid particle
    /// its neighbours gain density from it (the diffusion is on), as a fiber particle they
    /// gain nothing and it loses nothing (no flux through a fiber).
    #[test]
    fn no_flux_to_or_from_a_fiber_particle() {
        use crate::fluid::{rates, FluidModel};
        use crate::neighbors::pairs::PairBands;
        use crate::neighbors::CellGrid;
        use crate::particles::{Kind, Particles, PermuteScratch};
        let (dx, rho0, c) = (1e-3, 1000.0, 100.0);
        let rates_with = |middle: Kind| {
            let mut m = FluidModel::new(dx, rho0, c, 1e-3, None);
            m.diffusion = coefficient(0.1, dx, c);
            let mut p = Particles::default();
            for i in 0..20 {
                for j in 0..20 {
                    let (x, y) = ((i as f64 + 0.5) * dx, (j as f64 + 0.5) * dx);
                    let (kind, rho) = if (i, j) == (10, 10) {
                        (middle, 1.03 * rho0)
                    } else {
                        (Kind::Fluid, rho0)
                    };
                    p.push(kind, x, y, rho0 * dx * dx, rho, 1.0);
                }
            }
            let mut pairs = PairBands::new(m.kernel.support(), 0.2 * dx);
            let mut grid = CellGrid::new(20.0 * dx, 0.0, 20.0 * dx, pairs.cutoff(), 1);
            let perm = grid.sort(&p.x, &p.y).unwrap().to_vec();
            p.permute(&perm, &mut PermuteScratch::default());
            for i in 0..p.len() {
                p.refresh_derived(i);
            }
            pairs.build(&grid, &p, &p.x, &p.y, None);
            let mut out = Vec::new();
            rates::compute_density_rates(&m, &pairs, &p, 20.0 * dx, 0.0, &mut out);
            let dense = (0..p.len()).find(|&i| p.rho[i] > rho0).unwrap();
            let next = (0..p.len())
                .find(|&i| (p.x[i] - p.x[dense] - dx).abs() < 1e-9 && p.y[i] == p.y[dense])
                .unwrap();
            (
                out[dense],
                out[next],
                out.iter().map(|d| d.abs()).sum::<f64>(),
            )
        };
        let (own, next, _) = rates_with(Kind::Fluid);
        // The size of the fluid case is that of `smooths_and_conserves` (≈ −9e5 kg/(m³ s)).
        assert!(own < -1e5 && next > 1e4, "fluid: {own}, neighbour {next}");
        let (own, next, all) = rates_with(Kind::Fiber);
        // At rest Eq. (9) gives exactly zero; so must the diffusion, everywhere.
        assert_eq!((own, next, all), (0.0, 0.0, 0.0));
    }

    #[test]
    fn smooths_and_conserves() {
        let h = 1e-3;
        let k = CubicSpline::new(h);
        let coef = coefficient(0.1, h, 100.0);
        // 2δhc written out: δ = 0.1, h = 1 mm, c = 100 m/s.
        assert!((coef - 2.0e-2).abs() < 1e-15, "{coef}");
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
