//! Weakly compressible SPH fluid: the terms of Eqs. (9), (11), (12) and (13), each in its own
//! module, composed in [`rates`] into one pair loop per fluid particle.

pub mod batch;
pub mod cohesion;
pub mod continuity;
pub mod eos;
pub mod momentum;
pub mod rates;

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
    /// Dynamic viscosity μ [Pa s], the same for every particle (μ_a = μ_b = μ in Eq. 12).
    pub mu: f64,
    /// The 0.01h² regularisation of the viscous term of Eq. (12) [m²].
    pub eta2: f64,
    /// The interparticle force of Eq. (13), if switched on.
    pub cohesion: Option<Cohesion>,
    /// Mirror-image walls at y = 0 and y = H, if the case uses them.
    pub mirror: Option<crate::boundary::walls::MirrorWalls>,
    /// The instruction set of the pair loops ([`batch`]; the results do not depend on it).
    pub isa: batch::Isa,
}

impl FluidModel {
    /// Model for smoothing length `h` [m].
    pub fn new(h: f64, rho0: f64, c: f64, mu: f64, cohesion: Option<Cohesion>) -> Self {
        Self {
            kernel: CubicSpline::new(h),
            rho0,
            c2: c * c,
            mu,
            eta2: 0.01 * h * h,
            cohesion,
            mirror: None,
            isa: batch::Isa::detected(),
        }
    }
}
