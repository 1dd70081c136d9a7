//! Weakly compressible SPH fluid: the terms of Eqs. (9), (11), (12) and (13) and the optional
//! density diffusion (δ-SPH), each in its own module. The terms of the momentum equation are
//! [`term::PairTerm`]s — [`pressure`], [`viscosity`], [`cohesion`] — listed by the scheme of
//! [`momentum`]; the terms of the continuity equation are
//! [`density_term::DensityTerm`]s — [`continuity`] (Eq. 9), [`diffusion`] (δ-SPH) — listed by
//! the density scheme of [`continuity`]. The pair loops of [`rates`] and [`batch`] are generic
//! over both.

pub mod batch;
pub mod cohesion;
pub mod continuity;
pub mod density_term;
pub mod diffusion;
pub mod eos;
pub mod momentum;
pub mod pressure;
pub mod rates;
pub mod shifting;
pub mod term;
pub mod viscosity;

use crate::kernel::CubicSpline;
pub use cohesion::Cohesion;

/// Material and discretisation constants that the fluid terms need.
#[derive(Debug, Clone)]
pub struct FluidModel {
    pub kernel: CubicSpline,
    /// Reference density ρ0 [kg/m³].
    pub rho0: f64,
    /// Speed of sound squared c² [m²/s²] (Eq. 11).
    pub c2: f64,
    /// Uniform pressure offset P0 of the equation of state [Pa] ([`eos`]; 0 = the paper's).
    pub p0: f64,
    /// Dynamic viscosity μ [Pa s], the same for every particle (μ_a = μ_b = μ in Eq. 12).
    pub mu: f64,
    /// The 0.01h² regularisation of the viscous term of Eq. (12) [m²].
    pub eta2: f64,
    /// The interparticle force of Eq. (13), if switched on.
    pub cohesion: Option<Cohesion>,
    /// The density-diffusion coefficient 2δhc of δ-SPH [m³/s] ([`diffusion`]); 0 = off.
    pub diffusion: f64,
    /// Mirror-image walls at y = 0 and y = H, if the case uses them.
    pub mirror: Option<crate::boundary::mirror::MirrorWalls>,
    /// The instruction set of the pair loops ([`batch`]; the results do not depend on it).
    pub isa: batch::Isa,
    /// The mass [kg per m of depth] of every fluid particle, when all have the same one and
    /// the Eq. (13) factor 1 (the built-in lattices): the batch loop of a fluid–fluid pair
    /// then reads neither ([`batch`]). Set by [`FluidModel::set_particles`].
    pub fluid_mass: Option<f64>,
}

impl FluidModel {
    /// Model for smoothing length `h` [m].
    pub fn new(h: f64, rho0: f64, c: f64, mu: f64, cohesion: Option<Cohesion>) -> Self {
        Self {
            kernel: CubicSpline::new(h),
            rho0,
            c2: c * c,
            p0: 0.0,
            mu,
            eta2: 0.01 * h * h,
            cohesion,
            diffusion: 0.0,
            mirror: None,
            isa: batch::Isa::detected(),
            fluid_mass: None,
        }
    }

    /// Records whether the fluid particles of `p` share one mass and the Eq. (13) factor 1
    /// ([`FluidModel::fluid_mass`]); neither changes during a run.
    pub fn set_particles(&mut self, p: &crate::particles::Particles) {
        use crate::particles::Kind;
        let mut fluid = (0..p.len())
            .filter(|&i| p.kind[i] == Kind::Fluid)
            .map(|i| (p.mass[i], p.cohesion[i]));
        self.fluid_mass = match fluid.next() {
            Some((m0, 1.0)) if fluid.all(|(m, c)| m.to_bits() == m0.to_bits() && c == 1.0) => {
                Some(m0)
            }
            _ => None,
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::particles::{Kind, Particles};

    #[test]
    fn fluid_mass_only_when_every_fluid_particle_shares_it() {
        let mut m = FluidModel::new(1e-3, 1000.0, 100.0, 1e-3, None);
        let mut p = Particles::default();
        p.push(Kind::Fluid, 0.0, 0.0, 1e-3, 1000.0, 1.0);
        p.push(Kind::Wall, 0.0, 0.0, 5e-3, 1000.0, 0.0);
        p.push(Kind::Fluid, 0.0, 0.0, 1e-3, 1000.0, 1.0);
        m.set_particles(&p);
        assert_eq!(m.fluid_mass, Some(1e-3), "walls and fibers do not count");
        p.mass[2] = 1e-3 * (1.0 + f64::EPSILON);
        m.set_particles(&p);
        assert_eq!(m.fluid_mass, None, "one fluid mass differs");
        p.mass[2] = 1e-3;
        p.cohesion[0] = 0.5;
        m.set_particles(&p);
        assert_eq!(m.fluid_mass, None, "an Eq. (13) factor other than 1");
        m.set_particles(&Particles::default());
        assert_eq!(m.fluid_mass, None, "no fluid");
    }
}
